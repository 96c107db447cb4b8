"""The detectors' cheaper passes give what their definitions give: seam costs at the copy breaks
only, the breaks from shifted slices, and copy labels from int32 keys."""
from __future__ import annotations

import threading

import cv2
import numpy as np
import pytest
from scipy import ndimage

from synth import metrics
from conftest import patchy_source
from synth.steps.seams import copy_breaks, seam_costs_from_source




def _breaks_by_roll(src, tileable):
    """copy_breaks' definition: the rolled neighbour's source is not this source plus the step."""
    src = src.astype(np.int64)
    out = np.zeros(src.shape[:2] + (2,), bool)
    for axis, (dy, dx) in enumerate(((0, 1), (1, 0))):
        t = np.roll(src, shift=(-dy, -dx), axis=(0, 1))
        out[..., axis] = (t[..., 0] - src[..., 0] != dy) | (t[..., 1] - src[..., 1] != dx)
    if not tileable:
        out[:, -1, 0] = False
        out[-1, :, 1] = False
    return out


def _costs_everywhere(src, ex, tileable, ex_tileable, img):
    """Kwatra's M (or M_vis with ``img``) at every edge, then zero off the breaks."""
    h, w = ex.shape[:2]
    src = src.astype(np.int64)
    out = np.zeros(src.shape[:2] + (2,), np.float32)

    def look(r, c):
        return ex[r % h, c % w] if ex_tileable else ex[np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)]

    for axis, (dy, dx) in enumerate(((0, 1), (1, 0))):
        t = np.roll(src, shift=(-dy, -dx), axis=(0, 1))
        a_s, b_t = look(src[..., 0], src[..., 1]), look(t[..., 0], t[..., 1])
        a_t, b_s = look(src[..., 0] + dy, src[..., 1] + dx), look(t[..., 0] - dy, t[..., 1] - dx)
        if img is None:
            cost = np.linalg.norm(a_s - b_s, axis=-1) + np.linalg.norm(a_t - b_t, axis=-1)
        else:
            step = np.roll(img, shift=(-dy, -dx), axis=(0, 1)) - img
            cost = np.linalg.norm(step - (a_t - a_s), axis=-1) + np.linalg.norm(step - (b_t - b_s), axis=-1)
        out[..., axis] = cost
    out[~_breaks_by_roll(src, tileable)] = 0.0
    return out


@pytest.mark.parametrize("dtype", [np.int16, np.int32, np.int64, np.uint8])
@pytest.mark.parametrize("shape", [(13, 9), (1, 7), (7, 1), (1, 1)])
def test_copy_breaks_match_their_definition(dtype, shape):
    src = patchy_source(*shape, 5, 6, 0, rects=10, max_side=7).astype(dtype)
    for tileable in (False, True):
        assert np.array_equal(copy_breaks(src, tileable=tileable), _breaks_by_roll(src, tileable))


@pytest.mark.parametrize("tileable", [False, True])
@pytest.mark.parametrize("ex_tileable", [False, True])
@pytest.mark.parametrize("blended", [False, True])
def test_seam_costs_at_the_breaks_equal_the_costs_everywhere(tileable, ex_tileable, blended):
    rng = np.random.default_rng(1)
    ex = rng.random((7, 8, 3), dtype=np.float32)
    src = patchy_source(19, 15, 7, 8, 2, rects=10, max_side=7).astype(np.int32)
    src[3, 4] = (-1, 9)  # shifted lookups off the exemplar: clamped or wrapped
    img = rng.random((19, 15, 3), dtype=np.float32) if blended else None
    got = seam_costs_from_source(src, ex, tileable=tileable, exemplar_tileable=ex_tileable, image=img)
    assert np.array_equal(got, _costs_everywhere(src, ex, tileable, ex_tileable, img))  # bit for bit
    assert (got[..., 0] > 0).sum() > 5 and (got[..., 1] > 0).sum() > 5


def test_copy_labels_are_the_regions_of_one_offset():
    """Each label is one 4-connected region of one offset, whatever the key's integer type."""
    h, w = 6, 5
    src = patchy_source(23, 17, h, w, 3, rects=10, max_side=7)
    src[5, 5] = (-1, -1)  # no source
    labels, sizes, off = metrics.copy_components(src, (h, w))
    assert labels[5, 5] == 0 and sizes[0] == 1
    n = 0
    for o in np.unique(off.reshape(-1, 2), axis=0):
        mask = (off == o).all(-1) & (labels > 0)
        regions, k = ndimage.label(mask)  # 4-connected
        for r in range(1, k + 1):
            values = np.unique(labels[regions == r])
            assert values.size == 1  # one region, one label
        n += k
    assert n == labels.max() == sizes.size - 1


def _nearest_exact(q, db):
    """nearest_rows' definition: the RMS distance to the nearest row, every pair in float64."""
    q, db = q.astype(np.float64), db.astype(np.float64)
    d = ((q[:, None, :] - db[None]) ** 2).sum(-1)
    return np.sqrt(d.min(axis=1) / q.shape[1])


def _clustered_rows(rng, n, dim, centres=6, spread=0.02):
    """Rows around a few centres (coarse patches of a texture are far from uniform noise)."""
    c = rng.random((centres, dim), dtype=np.float32)
    return (c[rng.integers(0, centres, n)] + spread * rng.standard_normal((n, dim))).astype(np.float32)


@pytest.mark.parametrize("nq", [40, 300, 700])
@pytest.mark.parametrize("kind", ["noise", "clustered"])
def test_nearest_rows_is_the_exact_nearest_distance(monkeypatch, nq, kind):
    """Pruned by the projection bound or not, each distance is the exact minimum up to the float32
    ranking's rounding, and a query that is a database row scores exactly 0."""
    from synth import _nearest as engine

    # Small blocks: the outward search crosses many blocks on both sides.
    monkeypatch.setattr(engine, "_ROWS_QBLOCK", 64)
    monkeypatch.setattr(engine, "_ROWS_FIRST", 96)
    monkeypatch.setattr(engine, "_ROWS_DBLOCK", 80)
    rng = np.random.default_rng(nq)
    dim = 75
    make = (lambda n: rng.random((n, dim), dtype=np.float32)) if kind == "noise" else (
        lambda n: _clustered_rows(rng, n, dim))
    db = make(1500)
    q = make(nq)
    copies = rng.choice(1500, nq // 4, replace=False)
    q[:copies.size] = db[copies]
    got = engine.nearest_rows(q, db)
    want = _nearest_exact(q, db)
    # A float32 ranking may pick a rival within its rounding bound (Higham, ~1e-6 of the squared norms).
    assert np.all(got >= want - 1e-12)
    assert np.allclose(got ** 2, want ** 2, rtol=0, atol=1e-5)
    assert np.all(got[:copies.size] == 0.0)


@pytest.mark.parametrize("nq", [40, 300])
def test_nearest_rows_split_over_threads_gives_the_same_picks(monkeypatch, nq):
    """Split over two threads (runs of database blocks, or of query blocks when pruned) the
    search picks the rows of one thread, ties included (rows repeated in the database)."""
    from synth import _nearest as engine

    monkeypatch.setattr(engine, "_ROWS_QBLOCK", 64)
    monkeypatch.setattr(engine, "_ROWS_DBLOCK", 80)
    rng = np.random.default_rng(nq + 1)
    db = _clustered_rows(rng, 1500, 48)
    db[750:] = db[:750]  # every row twice: ties across the halves the threads scan
    q = _clustered_rows(rng, nq, 48)
    mu = db.mean(axis=0)
    monkeypatch.setattr(engine, "worker_threads", lambda requested, cap: 1)
    one = engine._nearest_pick(q - mu, db - mu)
    monkeypatch.setattr(engine, "worker_threads", lambda requested, cap: 2)
    monkeypatch.setattr(engine, "_SPLIT_PAIRS", 0)
    calls = []
    split = engine._split
    monkeypatch.setattr(engine, "_split", lambda starts, pairs, fn: calls.append(len(starts)) or split(starts, pairs, fn))
    two = engine._nearest_pick(q - mu, db - mu)
    assert calls and calls[0] > 1
    np.testing.assert_array_equal(one, two)


def test_nearest_ssd_thin_search_gives_the_block_search_distances(monkeypatch):
    """The detectors' 512-query search (one candidate per query, pruned) gives the distances of the
    full block search: the same exact float64 minimum, zeros for verbatim copies."""
    from synth import _nearest as engine

    rng = np.random.default_rng(3)
    ex = rng.random((40, 44, 3), dtype=np.float32)
    yy, xx = np.mgrid[0:64, 0:64]
    out = ex[(yy // 16 * 7 + yy % 16) % 34, (xx // 16 * 5 + xx % 16) % 38].copy()  # copies of 16 px blocks
    out[40:] = rng.random((24, 64, 3), dtype=np.float32)  # and new content
    qv, dv = engine.patch_view(out, 7, False), engine.patch_view(ex, 7, False)
    pick = np.sort(rng.choice(58 * 58, 600, replace=False))
    qy, qx = pick // 58, pick % 58
    dy, dx = engine.grid(34, 38)
    thin = engine.nearest_ssd(qv, qy, qx, dv, dy, dx)
    monkeypatch.setattr(engine, "_ROWS_PRUNED", 10**6)  # the block search for every size
    full = engine.nearest_ssd(qv, qy, qx, dv, dy, dx)
    assert np.allclose(thin, full, rtol=1e-6, atol=1e-9)
    assert np.array_equal(thin == 0, full == 0) and (full == 0).sum() > 100


def test_gathers_and_projections_in_chunks_are_the_whole_ones(monkeypatch):
    # Patches gathered in chunks into their rows (indexing a patch view keeps the image's
    # layout, so flattening the whole gather copied it): the same bytes as in one piece. Projected
    # a few rows at a time: BLAS may round a product of other shape in the last bits, which the
    # pruned search's bound allows for (its picks stay exact).
    from synth import _nearest as engine

    rng = np.random.default_rng(4)
    img = rng.random((50, 47, 3), dtype=np.float32)
    img[3, 4] = -0.0
    view = engine.patch_view(img, 5, False)
    ys, xs = engine.grid(*view.shape[:2], 2)
    whole = view[ys, xs].reshape(len(ys), -1) + np.float32(0.0)
    axis = rng.standard_normal(whole.shape[1])
    proj = whole.astype(np.float64) @ axis
    monkeypatch.setattr(engine, "_GATHER_ROWS", 7)
    monkeypatch.setattr(engine, "_PROJECT_ROWS", 9)
    rows = engine.gather(view, ys, xs)
    assert rows.flags.c_contiguous and rows.tobytes() == whole.tobytes()
    np.testing.assert_allclose(engine._project(rows, axis), proj, rtol=1e-13, atol=1e-13)


def test_a_fill_is_judged_on_the_image_as_filled_without_a_copy_when_it_kept_the_known_pixels(monkeypatch):
    from synth import detect
    from synth.steps import bands

    monkeypatch.setattr(bands, "BAND_PIXELS", 64)  # several bands
    rng = np.random.default_rng(8)
    image = rng.random((40, 30, 3), dtype=np.float32)
    known = rng.random((40, 30)) > 0.3
    out = np.where(known[..., None], image, rng.random((40, 30, 3), dtype=np.float32))
    assert detect._as_filled(image, out, known) is out
    changed = out.copy()
    changed[35, 4] += 0.5  # a known pixel the fill changed: the judgement reads the input's
    known[35, 4] = True
    seen = detect._as_filled(image, changed, known)
    assert seen is not changed
    np.testing.assert_array_equal(seen, np.where(known[..., None], image, changed))


def test_appearance_maps_are_scipys_up_to_rounding():
    """The structure tensor from OpenCV's filters is scipy.ndimage's (reflected borders, the even
    window one pixel further back), to float32 rounding; the channel mean is NumPy's bit for bit."""
    from synth.detect import appearance as A

    rng = np.random.default_rng(0)
    img = rng.random((61, 70, 3), dtype=np.float32)
    for c in (1, 2, 3, 4):
        assert np.array_equal(A._gray(img[..., :c] if c < 4 else np.dstack([img, img[..., :1]])),
                              (img[..., :c] if c < 4 else np.dstack([img, img[..., :1]])).mean(axis=-1))
    g = A._gray(img)
    for s, (b, wgt, coh) in zip(A.SCALES, A._fields(g)):
        h, w = g.shape[0] // s * s, g.shape[1] // s * s
        small = g[:h, :w].reshape(h // s, s, w // s, s).mean((1, 3)) if s > 1 else g
        gy, gx = ndimage.sobel(small, 0), ndimage.sobel(small, 1)
        jxx, jyy, jxy = (ndimage.uniform_filter(a, A.TENSOR) for a in (gx * gx, gy * gy, gx * gy))
        tr = jxx + jyy
        want = np.sqrt((jxx - jyy) ** 2 + 4 * jxy ** 2) / np.maximum(tr, np.float32(1e-12))
        assert np.allclose(coh, want, rtol=0, atol=1e-4)
        assert np.allclose(wgt, tr * want, rtol=1e-4, atol=1e-6)
        ang = 0.5 * np.arctan2(2 * jxy, jxx - jyy)
        ref = ((ang + np.pi / 2) / np.pi * A.ORIENTATION_BINS).astype(np.int64).clip(0, A.ORIENTATION_BINS - 1)
        assert (b != ref).mean() < 1e-3  # only pixels on a bin edge may move


def _block_copies(ex, H, W, block, seed):
    """An output of ``block`` px copies of ``ex`` at random offsets, with its provenance, and a band
    of new content (noise) whose provenance points at the exemplar all the same (as a blend's does)."""
    rng = np.random.default_rng(seed)
    h, w = ex.shape[:2]
    src = np.zeros((H, W, 2), np.int32)
    for y in range(0, H, block):
        for x in range(0, W, block):
            oy, ox = rng.integers(0, h - block + 1), rng.integers(0, w - block + 1)
            yy, xx = np.mgrid[0:min(block, H - y), 0:min(block, W - x)]
            src[y:y + block, x:x + block] = np.stack([oy + yy, ox + xx], -1)
    out = ex[src[..., 0], src[..., 1]].copy()
    out[H // 3:H // 3 + 24] = rng.random((24, W, ex.shape[2]), dtype=np.float32)
    return out, src


@pytest.mark.parametrize("side, block", [(64, 24), (160, 40)])  # matched factor 1 and 2
def test_structure_scores_from_the_provenance_are_the_searched_scores(monkeypatch, side, block):
    """Rows the provenance shows to be copies score 0 without a search: every score is the one the
    search gives, for the copies, the new band, and sources off the matched size's grid (odd offsets)."""
    from synth.detect import structure

    searched_rows = []
    search = structure.nearest_rows
    monkeypatch.setattr(structure, "nearest_rows", lambda q, db: searched_rows.append(len(q)) or search(q, db))
    rng = np.random.default_rng(side)
    ex = np.clip(np.cumsum(rng.random((side, side, 3), dtype=np.float32) - 0.5, 1) / 8 + 0.5, 0, 1)
    ex = np.ascontiguousarray(ex, np.float32)
    out, src = _block_copies(ex, 2 * side + 8, 2 * side + 4, block, 1)
    structure._CACHE.clear()
    searched = structure.structure_scores(out, ex)
    n_searched = sum(searched_rows)
    shortcut = structure.structure_scores(out, ex, source=src)
    assert sum(searched_rows) - n_searched < 0.8 * n_searched  # the copies were not searched
    assert shortcut.keys() == searched.keys()
    for k in searched:
        assert shortcut[k] == pytest.approx(searched[k], rel=1e-9, abs=1e-12), k


@pytest.mark.parametrize("tileable", [False, True])
def test_garbage_scores_from_the_provenance_are_the_searched_scores(monkeypatch, tileable):
    import synth.detect as D

    searched_rows = []
    search = D.nearest_ssd
    monkeypatch.setattr(D, "nearest_ssd", lambda qv, qy, *a: searched_rows.append(qy.size) or search(qv, qy, *a))

    rng = np.random.default_rng(2)
    ex = rng.random((48, 52, 3), dtype=np.float32)
    out, src = _block_copies(ex, 96, 100, 20, 3)
    D._REFERENCE_CACHE.clear()
    searched = D._garbage_scores(out, ex, tileable=tileable, ex_tileable=False)
    shortcut = D._garbage_scores(out, ex, tileable=tileable, ex_tileable=False, source=src)
    assert searched_rows[-1] < 0.8 * D.DETECT_QUERIES  # the copies were not searched
    assert shortcut == searched  # the search gives copies exactly 0 too (synth._nearest)
    assert 0 < searched["coherence_sample"]


def test_window_sums_count_the_true_pixels_of_each_window():
    from synth.detect.structure import _window_sums

    rng = np.random.default_rng(5)
    m = rng.random((23, 31)) < 0.4
    for side in (1, 4, 23):
        want = [[m[y:y + side, x:x + side].sum() for x in range(31 - side + 1)] for y in range(23 - side + 1)]
        assert np.array_equal(_window_sums(m, side), want)


def test_one_call_box_filter_and_float64_std_are_the_per_channel_ones():
    from synth.detect import structure

    rng = np.random.default_rng(4)
    for c in (1, 3, 4, 5):
        img = rng.random((37, 41, c), dtype=np.float32)
        for s in (2, 4, 37):
            per_channel = np.stack([structure._box(img[..., k:k + 1], s)[..., 0] for k in range(c)], -1)
            box = structure._box(img, s)
            assert np.array_equal(box, per_channel)  # bit for bit
            if c <= 4:  # the valid part, moved to the front of the filter's buffer: no copy to read it
                full = cv2.blur(img, (s, s), anchor=(0, 0), borderType=cv2.BORDER_REPLICATE).reshape(img.shape)
                assert box.flags.c_contiguous and np.array_equal(box, full[:38 - s, :42 - s])
        want = np.sqrt(img.reshape(-1, c).astype(np.float64).var(axis=0).mean())
        assert structure._std(img) == pytest.approx(want, rel=1e-12)


def test_seam_costs_at_given_breaks_are_the_costs_there():
    rng = np.random.default_rng(5)
    ex = rng.random((7, 8, 3), dtype=np.float32)
    src = patchy_source(19, 15, 7, 8, 2, rects=10, max_side=7).astype(np.int32)
    full = seam_costs_from_source(src, ex, tileable=True)
    some = copy_breaks(src, tileable=True) & (rng.random((19, 15, 2)) < 0.5)
    got = seam_costs_from_source(src, ex, tileable=True, breaks=some)
    assert np.array_equal(got, np.where(some, full, 0))
    assert some.sum() > 5


@pytest.mark.parametrize("shape", [(37, 41, 3), (9, 30, 1), (64, 33, 2)])
def test_exemplar_histograms_from_strips_are_the_whole_maps(monkeypatch, shape):
    """Strips with a halo give the histograms of the whole image's maps and of its halves."""
    from synth.detect import appearance as A

    img = np.random.default_rng(6).random(shape, dtype=np.float32)
    gray = A._gray(img)
    fields = A._fields(gray)
    h, w = gray.shape
    parts = [(slice(None), slice(None)), (slice(0, h // 2), slice(None)), (slice(h // 2, None), slice(None)),
             (slice(None), slice(0, w // 2)), (slice(None), slice(w // 2, None))]
    want = [A._from_fields(fields, p) for p in parts]
    for rows in (5, 8, 1000):  # several strips (halo reaching past a strip's neighbour too), and one
        monkeypatch.setattr(A, "STRIP_ROWS", rows)
        got = A._exemplar_histograms(gray)
        for a, b in zip(got, want):
            for x, y in zip(a, b):
                np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-15)


def test_seam_baselines_in_bands_are_the_full_size_ones(monkeypatch):
    from synth.metrics import provenance as P
    from synth.steps import bands

    def full(ex, axis):  # the definition on the whole exemplar at once
        step = np.linalg.norm(np.diff(ex, axis=axis), axis=-1)
        if ex.shape[axis] < 3:
            return float(2.0 * step.mean())
        a = step[:-1] if axis == 0 else step[:, :-1]
        b = step[1:] if axis == 0 else step[:, 1:]
        return float((a + b).mean())

    monkeypatch.setattr(bands, "BAND_PIXELS", 40)  # several bands of a few rows
    rng = np.random.default_rng(7)
    for shape in [(2, 5, 3), (5, 2, 1), (23, 17, 3), (40, 3, 4)]:
        ex = rng.random(shape, dtype=np.float32)
        P._NEIGHBOUR_CACHE.clear()
        assert P.neighbour_baselines(ex) == (full(ex, 1), full(ex, 0))  # bit for bit
        assert P.neighbour_baselines(ex) == (full(ex, 1), full(ex, 0))  # cached


def test_unchanged_keeps_digests_only_inside_the_block():
    from texcore.cache import content_key, unchanged

    a = np.random.default_rng(8).random((16, 16, 3), dtype=np.float32)
    before = content_key(a, 1)
    with unchanged(a):
        assert content_key(a, 1) == before
        assert content_key(a[:], 1) == before  # a view with its layout
        assert content_key(a[:8], 1) == content_key(a[:8].copy(), 1)  # another layout: hashed
    a[0, 0, 0] += 1
    assert content_key(a, 1) != before  # outside the block the bytes are read again


def test_a_full_bounded_cache_takes_puts_from_several_threads():
    """The references' background thread and a method may fill one cache at once: eviction holds."""
    import sys
    import threading

    from texcore.cache import BoundedCache

    cache, errors = BoundedCache(limit=4), []

    def fill(base):
        try:
            for i in range(20000):
                cache.put((base, i), i)
        except Exception as exc:  # noqa: BLE001 - what the test looks for
            errors.append(exc)

    switch = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # threads switch often enough to meet inside an eviction
    try:
        threads = [threading.Thread(target=fill, args=(b,)) for b in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(switch)
    assert not errors and len(cache) <= 4


def _exemplar_caches():
    """The detectors' caches of exemplar work."""
    from synth import detect
    from synth.detect import appearance, pieces, staircases, structure
    from synth.metrics import provenance

    return (detect._REFERENCE_CACHE, structure._CACHE, pieces._CACHE, appearance._CACHE,
            provenance._NEIGHBOUR_CACHE, staircases._CACHE)


@pytest.mark.parametrize("ex_shape, out_side, tileable, ex_tileable", [
    ((140, 150, 3), 200, False, False),  # judged at the matched size, appearance rule on
    ((60, 40, 1), 80, True, False),      # a grey exemplar, a tileable output
    ((48, 48, 3), 5, False, True),       # an output smaller than the garbage patch (it clamps it)
])
def test_prepared_references_are_what_the_judgement_reads(ex_shape, out_side, tileable, ex_tileable):
    """prepare_references fills every exemplar cache the judgement reads: the judgement adds no
    entry and gives the scores it gives from empty caches."""
    from synth import detect
    from synth.result import SynthesisResult

    rng = np.random.default_rng(5)
    ex = rng.random(ex_shape, dtype=np.float32)
    src = np.stack([rng.integers(0, ex_shape[0], (out_side, out_side)),
                    rng.integers(0, ex_shape[1], (out_side, out_side))], -1).astype(np.int32)
    img = ex[src[..., 0], src[..., 1]]
    res = SynthesisResult(img, src, "test", params={"tileable": tileable, "exemplar_tileable": ex_tileable})
    caches = _exemplar_caches()
    for c in caches:
        c.clear()
    cold = detect.failure_scores(res, ex)
    for c in caches:
        c.clear()
    detect.prepare_references(ex, (out_side, out_side), tileable=tileable, exemplar_tileable=ex_tileable)
    prepared = [set(c) for c in caches]
    assert detect.failure_scores(res, ex) == cold
    assert [set(c) for c in caches] == prepared


def test_a_synthesis_judges_with_the_references_it_prepared_meanwhile():
    """run_method prepares the references in a background thread for an output of SPLIT_MIN_RATIO
    exemplars or more: the flags and scores are those judged from empty caches, and the judgement
    waits for the thread (its seconds recorded)."""
    import synth
    from synth import detect

    ex = np.random.default_rng(1).random((96, 96, 3), dtype=np.float32)
    side = int(np.ceil(96 * np.sqrt(detect.SPLIT_MIN_RATIO)))
    for c in _exemplar_caches():
        c.clear()
    res = synth.quilt(ex, side, block=24, seed=3)
    assert res.diagnostics["detect_reference_seconds"] > 0
    scores = res.diagnostics["failure_scores"]
    for c in _exemplar_caches():
        c.clear()
    assert detect.failure_scores(res, ex) == scores
    assert "detect_reference_seconds" not in synth.quilt(ex, side - 8, block=24, seed=3).diagnostics
    with detect.detectors(False):
        assert "detect_reference_seconds" not in synth.quilt(ex, side, block=24, seed=3).diagnostics


def test_a_fill_judges_with_the_structure_reference_it_prepared_meanwhile():
    """A hole fill prepares its image's references while it fills: the same scores as judged
    from empty caches, and the fill's structure reference is not computed again."""
    import synth
    from synth import detect
    from synth.detect import structure

    rng = np.random.default_rng(4)
    img = rng.random((120, 120, 3), dtype=np.float32)
    hole = np.zeros((120, 120), bool)
    hole[40:70, 30:90] = True
    for c in _exemplar_caches():
        c.clear()
    res = synth.synthesize(img, None, method="quilting", mask=hole, seed=2, blend="none")  # judged as is
    assert res.diagnostics["detect_reference_seconds"] > 0
    assert any(k[0] == "fill" for k in structure._CACHE)
    scores = res.diagnostics["failure_scores"]
    for c in _exemplar_caches():
        c.clear()
    assert detect.failure_scores(res, img) == scores


def test_a_failing_reference_thread_leaves_the_judgement_to_compute_them(monkeypatch):
    """The background work is a cache warm-up: if it raises, the judgement computes the references
    itself and the scores are the same."""
    import synth
    from synth import detect

    ex = np.random.default_rng(2).random((64, 64, 3), dtype=np.float32)
    side = int(np.ceil(64 * np.sqrt(detect.SPLIT_MIN_RATIO)))
    for c in _exemplar_caches():
        c.clear()
    expected = synth.quilt(ex, side, block=16, seed=1).diagnostics["failure_scores"]

    def broken(*a, **k):
        raise RuntimeError("no references today")

    monkeypatch.setattr(detect, "prepare_references", broken)
    for c in _exemplar_caches():
        c.clear()
    res = synth.quilt(ex, side, block=16, seed=1)
    assert res.diagnostics["failure_scores"] == expected
    assert res.diagnostics["detect_reference_seconds"] >= 0


def _structure_threads(monkeypatch) -> list:
    """Whether each call of the judgement's structure part ran off the main thread (the list)."""
    from synth import detect

    threads = []
    real = detect._structure_part

    def where(*a):
        threads.append(threading.current_thread() is not threading.main_thread())
        return real(*a)

    monkeypatch.setattr(detect, "_structure_part", where)
    return threads


@pytest.mark.parametrize("fill", [False, True])
def test_structure_scores_beside_the_others_are_the_in_line_ones(monkeypatch, fill):
    """The structure scores run on a second thread during the judgement of a fill or of an
    output of SPLIT_MIN_RATIO exemplars: the same scores, in the same order, as computed one
    after the other on the calling thread."""
    import synth
    from synth import detect

    rng = np.random.default_rng(6)
    ex = rng.random((96, 96, 3), dtype=np.float32)
    hole = np.zeros((96, 96), bool)
    hole[30:60, 20:70] = True
    side = int(np.ceil(96 * np.sqrt(detect.SPLIT_MIN_RATIO)))
    with detect.detectors(False):
        res = (synth.synthesize(ex, None, method="quilting", mask=hole, seed=1, blend="none") if fill
               else synth.quilt(ex, side, block=24, seed=1))
    threads = _structure_threads(monkeypatch)
    for c in _exemplar_caches():
        c.clear()
    beside = detect.failure_scores(res, ex)
    assert threads == [True]

    class InLine:
        def __init__(self, fn, *a, **k):
            self.value = fn(*a)

        def result(self):
            return self.value

    monkeypatch.setattr(detect, "beside", InLine)
    for c in _exemplar_caches():
        c.clear()
    in_line = detect.failure_scores(res, ex)
    assert list(beside.items()) == list(in_line.items())


def test_structure_scores_stay_in_line_from_an_exemplar_as_large_as_the_output(monkeypatch):
    """From an exemplar about as large as the output (its tables are the run's memory peak)
    the structure scores run on the calling thread, and no references are prepared ahead."""
    import synth
    from synth import detect

    ex = np.random.default_rng(8).random((96, 96, 3), dtype=np.float32)
    threads = _structure_threads(monkeypatch)
    res = synth.quilt(ex, 128, block=24, seed=1)
    assert threads == [False]
    assert "detect_reference_seconds" not in res.diagnostics
    assert not detect.split_work((128, 128), ex.shape, False) and detect.split_work((96, 96), ex.shape, True)


def test_a_failing_structure_thread_raises_in_the_judgement(monkeypatch):
    from synth import detect
    from synth.result import SynthesisResult

    ex = np.random.default_rng(7).random((48, 48), dtype=np.float32)
    res = SynthesisResult(ex[:32, :32], np.stack(np.mgrid[0:32, 0:32], -1).astype(np.int32), "crop")

    def broken(*a, **k):
        raise RuntimeError("structure")

    monkeypatch.setattr(detect, "structure_scores", broken)
    with pytest.raises(RuntimeError, match="structure"):
        detect.failure_scores(res, ex)


@pytest.mark.parametrize("band", [1 << 20, 97, 5])
def test_label_equal_is_scikit_images_labelling(monkeypatch, band):
    """texcore.regions.label_equal gives skimage.measure.label's labels (connectivity 1, the same
    numbering), whether the map is labelled whole or in bands of rows joined across their edges,
    and when the labels are written over the key itself."""
    from skimage.measure import label

    from texcore import regions

    monkeypatch.setattr(regions, "BAND_PIXELS", band)
    rng = np.random.default_rng(band)
    for trial in range(12):
        H, W = int(rng.integers(1, 90)), int(rng.integers(1, 90))
        if trial % 2:  # blocks of one value, as a patch method's copies
            key = np.kron(rng.integers(0, 9, (H // 5 + 1, W // 5 + 1)), np.ones((5, 5), np.int64))[:H, :W]
        else:
            key = rng.integers(0, 3, (H, W))
        key[rng.random((H, W)) < 0.05] = -1
        want = label(key, background=-1, connectivity=1)
        np.testing.assert_array_equal(regions.label_equal(key, -1), want)
        over = key.astype(np.int32)  # written over its own key, as the copy labels are
        assert regions.label_equal(over, -1, out=over) is over
        np.testing.assert_array_equal(over, want)
    assert regions.label_equal(np.zeros((0, 4), int), -1).shape == (0, 4)
    with pytest.raises(ValueError, match="int32"):
        regions.label_equal(np.zeros((3, 4), int), -1, out=np.zeros((3, 4), np.int64))


def test_stubs_are_the_short_vertical_runs_scipy_labels():
    """The staircase score's stubs (runs of at most STUB_RUN along axis 0) by run lengths, as
    scipy.ndimage.label with a vertical structure gives them."""
    from synth.detect import staircases as S

    rng = np.random.default_rng(3)
    vertical = np.array([[0, 1, 0], [0, 1, 0], [0, 1, 0]], bool)
    for shape in [(0, 5), (5, 0), (1, 1)] + [tuple(rng.integers(1, 60, 2)) for _ in range(10)]:
        e = rng.random(shape) < rng.random()
        lab, _ = ndimage.label(e, structure=vertical)
        length = np.bincount(lab.ravel(), minlength=1)
        length[0] = S.STUB_RUN + 1
        np.testing.assert_array_equal(S._stubs(e), length[lab] <= S.STUB_RUN)


@pytest.mark.parametrize("shape,dtype", [((33, 17, 3), np.float32), ((50, 2), np.float64), ((9, 9, 1), np.float32),
                                         ((20, 7, 4), np.float64), ((6, 5, 9), np.float32)])
def test_channel_norm_is_numpys_norm_over_the_last_axis_bit_for_bit(shape, dtype):
    # The seam costs and the neighbour baselines take it: the scores and outputs stay the same.
    from texcore.arrays import channel_norm

    x = (np.random.default_rng(11).standard_normal(shape) * 3).astype(dtype)
    got = channel_norm(x)
    assert got.dtype == np.linalg.norm(x, axis=-1).dtype
    assert got.tobytes() == np.linalg.norm(x, axis=-1).tobytes()
