"""Tests of the fast multiresolution pixel synthesizer (synth.pixel_fast)."""
from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from conftest import STOCHASTIC, copied_exactly, sample, shared_texture

import synth
from synth import pixel_fast
from texcore.params import ClampWarning


def _coherence(out, ex, patch=7):
    """Mean RMS distance from each output patch to its nearest exemplar patch."""
    from synth.metrics import patch_coherence

    return patch_coherence(out, ex, patch=patch)["mean"]


@pytest.mark.parametrize("name", ["pebbles", "gravel"])
def test_every_pixel_is_an_exact_exemplar_copy(name):
    ex = sample(name)
    res = pixel_fast(ex, (80, 72), seed=3)
    assert res.method == "pixel-fast"
    assert res.image.shape == (80, 72) + ex.shape[2:]
    assert res.image.dtype == np.float32
    assert res.source.dtype == np.int32 and res.source.shape == (80, 72, 2)
    assert res.source[..., 0].min() >= 0 and res.source[..., 0].max() < ex.shape[0]
    assert res.source[..., 1].min() >= 0 and res.source[..., 1].max() < ex.shape[1]
    assert copied_exactly(res, ex)
    assert res.seam_cost is not None and res.seam_cost.shape == (80, 72, 2)


def test_same_seed_same_bytes_and_seeds_differ():
    ex = sample("pebbles")
    a = pixel_fast(ex, 64, seed=7)
    b = pixel_fast(ex, 64, seed=7)
    c = pixel_fast(ex, 64, seed=8)
    assert a.image.tobytes() == b.image.tobytes()
    assert np.array_equal(a.source, b.source)
    assert not np.array_equal(a.source, c.source)
    g = pixel_fast(ex, 64, seed=np.random.default_rng(7))
    assert g.image.shape == a.image.shape


def test_constant_exemplar_gives_constant_output():
    ex = np.full((40, 40, 3), 0.25, np.float32)
    res = pixel_fast(ex, (50, 60))
    assert np.all(res.image == np.float32(0.25))
    assert copied_exactly(res, ex)


@pytest.mark.parametrize("channels", [None, 1, 3, 4])
def test_gray_rgb_rgba_shapes(channels):
    rng = np.random.default_rng(0)
    shape = (36, 40) if channels is None else (36, 40, channels)
    ex = rng.random(shape, dtype=np.float32)
    res = pixel_fast(ex, (45, 50), seed=1)
    assert res.image.shape == (45, 50) + shape[2:]
    assert copied_exactly(res, ex)


def test_channel_axis_first_and_uint8_input():
    rng = np.random.default_rng(1)
    ex = rng.integers(0, 256, (3, 32, 32), dtype=np.uint8)
    res = pixel_fast(ex, 40, channel_axis=0)
    hwc = np.moveaxis(ex, 0, -1).astype(np.float32) / 255
    assert res.image.shape == (3, 40, 40)  # the caller's channel axis comes back
    res.image = np.moveaxis(res.image, 0, -1)
    assert copied_exactly(res, hwc)


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (2, 2), (3, 5, 3), (6, 6, 4)])
def test_tiny_exemplars(shape):
    ex = np.random.default_rng(2).random(shape, dtype=np.float32)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = pixel_fast(ex, (9, 11), window=7, candidates=4, levels=6)
    # The window (and the levels, where the pyramid is shorter) are clamped to
    # the exemplar with one warning each, recorded in the diagnostics.
    assert sorted(w.message.name for w in caught if w.category is ClampWarning) == sorted(
        res.diagnostics["clamped"])
    assert "window" in res.diagnostics["clamped"]
    assert res.image.shape == (9, 11) + shape[2:]
    assert copied_exactly(res, ex)
    assert all(w <= min(shape[:2]) and w % 2 == 1 for w in res.diagnostics["windows"])


def test_output_smaller_than_exemplar_and_one_pixel():
    ex = sample("pebbles")
    assert pixel_fast(ex, (1, 1)).image.shape == (1, 1, 3)
    assert pixel_fast(ex, (5, 200)).image.shape == (5, 200, 3)


def _wrap_checks(img):
    """For columns then rows: (is the wrap-around jump, last line to first, within
    the 95th percentile of the interior jumps; its rank among them in [0, 1])."""
    img = img if img.ndim == 3 else img[..., None]
    img = img.astype(np.float64)
    out = []
    for axis in (1, 0):
        a = np.moveaxis(img, axis, 0)  # lines along the first axis
        interior = ((a[1:] - a[:-1]) ** 2).sum(-1).mean(axis=1)
        wrap = ((a[0] - a[-1]) ** 2).sum(-1).mean()
        out.append((bool(wrap <= np.percentile(interior, 95)), float((interior < wrap).mean())))
    return out


# The ../shared case repeats the gravel check at a larger size: slow (CI's second step).
@pytest.mark.parametrize("source", ["gravel", pytest.param("shared", marks=pytest.mark.slow)])
def test_tileable_wrap_seam_looks_like_an_interior_line(source):
    # The criterion: the wrap line's mean squared jump is no larger than
    # the 95th percentile of the interior lines' jumps. A wrap line that truly
    # looks like any interior line is exchangeable with them: its rank is
    # uniform, so it still exceeds that percentile in 5% of runs per direction
    # (interior lines include seams too). Over 6 seeds x 2 directions the mean
    # rank is then 0.5 +- 0.083; require <= 0.75 (3 sigma), and the literal
    # criterion on at least 4 of the 6 seeds. The output's origin is a random
    # pixel of the torus, so a line broken by non-toroidal neighbourhoods would
    # lie anywhere inside: judge the wrap as synthesized too (origin undone).
    ex = sample("gravel") if source == "gravel" else shared_texture(STOCHASTIC[0])
    for frame in ("output", "synthesized"):
        passed, ranks = 0, []
        for seed in range(6):
            res = pixel_fast(ex, (96, 112), tileable=True, seed=seed)
            assert copied_exactly(res, ex)
            dy, dx = res.diagnostics["origin"]
            img = res.image if frame == "output" else np.roll(res.image, (-dy, -dx), axis=(0, 1))
            checks = _wrap_checks(img)
            passed += all(ok for ok, _ in checks)
            ranks += [r for _, r in checks]
        assert np.mean(ranks) <= 0.75, (frame, ranks)
        assert passed >= 4, (frame, ranks)


def _grid_phase(source, axis):
    """Parity p such that every pair (p + 2j, p + 2j + 1) along ``axis`` continues one copy."""
    a = np.moveaxis(source, axis, 1)
    step = np.array([0, 1]) if axis == 1 else np.array([1, 0])
    cont = (a[:, 1:] == a[:, :-1] + step).all(axis=(0, 2))
    phases = [p for p in (0, 1) if cont[p::2].all()]
    assert len(phases) == 1, cont
    return phases[0]


def test_tileable_wrap_falls_anywhere_on_the_synthesis_grid():
    # With no finest-level pass and no jitter the two children (2j, 2j + 1) of a coarse pixel
    # continue its copy, so the parity of the unbroken pairs shows where the synthesis grid lies.
    # Anchored at the output's origin, the wrap was always a pair straddling two coarse pixels (and
    # the coarsest level's blocks), where the surviving seams gather: the demo's pebbles failed the
    # tiling check at seed 0. A torus has no preferred origin, so tileable output picks a random one.
    ex = sample("pebbles")[:48, :48]
    kw = dict(levels=2, passes=0, jitter=0.0)
    seen = {0: set(), 1: set()}
    for seed in range(8):
        res = pixel_fast(ex, (64, 64), tileable=True, seed=seed, **kw)
        assert copied_exactly(res, ex)
        for axis in (0, 1):
            seen[axis].add(_grid_phase(res.source, axis))
            assert _grid_phase(res.source, axis) == res.diagnostics["origin"][axis] % 2
        # Output with borders keeps its grid at the origin: a shift would move its border seam inside.
        plain = pixel_fast(ex, (64, 64), seed=seed, **kw).source
        assert _grid_phase(plain, 0) == _grid_phase(plain, 1) == 0
    assert seen == {0: {0, 1}, 1: {0, 1}}, seen


def test_non_tileable_output_does_not_wrap():
    # The criterion above has teeth: without toroidal neighbourhoods the wrap
    # line is an unmatched seam, ranked at the top.
    ex = sample("gravel")
    ranks = [r for s in range(3) for _, r in _wrap_checks(pixel_fast(ex, (96, 112), seed=s).image)]
    assert np.mean(ranks) > 0.9, ranks


def test_much_more_coherent_than_random_pixels():
    # Random pixels from the same exemplar have the right histogram but no
    # structure: their 7x7 patches lie about as far from the exemplar's as two
    # unrelated patches do. A synthesis made of coherent copies with matched
    # seams has most patches (near-)identical to exemplar patches, so demanding
    # less than half of the noise's error leaves a wide margin.
    ex = sample("pebbles")
    res = pixel_fast(ex, 96, seed=0)
    rng = np.random.default_rng(0)
    noise = ex[rng.integers(0, ex.shape[0], (96, 96)), rng.integers(0, ex.shape[1], (96, 96))]
    ours, rand = _coherence(res.image, ex), _coherence(noise, ex)
    assert ours < 0.5 * rand, (ours, rand)


def test_k_coherence_path_and_diagnostics_are_json():
    ex = sample("brick")
    res = pixel_fast(ex, 64, candidates=3, kappa=0.5, passes=1, jitter=0.2, seed=5)
    assert copied_exactly(res, ex)
    d = res.diagnostics
    for key in ("levels", "passes", "windows", "candidates", "match_error", "coherent_fraction",
                "verbatim_fraction", "pca_variance"):
        assert key in d
    assert d["candidates"] == 3 and len(d["passes"]) == d["levels"]
    assert 0.0 <= d["coherent_fraction"] <= 1.0 and 0.0 <= d["pca_variance"] <= 1.0
    assert d["match_error"] >= 0
    json.dumps(res.params)
    json.dumps(d)
    again = pixel_fast(ex, 64, candidates=3, kappa=0.5, passes=1, jitter=0.2, seed=5)
    assert np.array_equal(again.source, res.source)


def test_no_passes_is_upsampled_random_init():
    ex = sample("pebbles")
    res = pixel_fast(ex, 48, passes=0, levels=1)
    assert copied_exactly(res, ex)


def test_dispatch_by_name():
    ex = sample("grass")
    res = synth.synthesize(ex, (40, 40), method="pixel-fast", seed=2)
    assert res.method == "pixel-fast" and res.image.shape == (40, 40)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"size": 0}, "size"),
        ({"size": (10, -1)}, "size"),
        ({"size": 2.5}, "size"),
        ({"window": 4}, "window"),
        ({"window": 0}, "window"),
        ({"candidates": 0}, "candidates must"),
        ({"levels": 0}, "levels"),
        ({"passes": -1}, "passes"),
        ({"jitter": 1.5}, "jitter"),
        ({"jitter": float("nan")}, "jitter"),
        ({"kappa": -1.0}, "kappa"),
        ({"pca_dims": 0}, "pca_dims"),
        ({"seed": -3}, "seed"),
    ],
)
def test_bad_parameters_raise(kwargs, match):
    ex = sample("pebbles")
    args = {"size": 16, **kwargs}
    size = args.pop("size")
    with pytest.raises(ValueError, match=match):
        pixel_fast(ex, size, **args)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_exemplar_raises(bad):
    ex = sample("pebbles").copy()
    ex[3, 4, 1] = bad
    with pytest.raises(ValueError, match="NaN or infinity"):
        pixel_fast(ex, 16)


def test_empty_exemplar_and_memory_guard(monkeypatch):
    with pytest.raises(ValueError, match="empty"):
        pixel_fast(np.zeros((0, 5), np.float32), 8)
    # A 30000 px output needs tens of GiB: refused on a machine with 16 GiB free
    # (fixed here, so the test does not depend on the machine it runs on).
    monkeypatch.setattr("texcore.memory.available_memory", lambda: 16 << 30)
    with pytest.raises(ValueError, match="memory"):
        pixel_fast(sample("gravel"), 30000)


def _impl(step: str | None = None):
    """The module implementing pixel_fast (robust to it being renamed), or its
    ``step`` module beside it (``"levels"``, ``"search"``, ``"correct"``)."""
    import importlib
    name = pixel_fast.__module__
    return importlib.import_module(name if step is None else name.rsplit(".", 1)[0] + "." + step)


#: Settings of the modules that reproduce pixel-fast before appearance space,
#: block initialisation, the occurrence penalty and the coarse full search
#: (keyed by step module, None for the core).
_BEFORE = {("levels", "_APP_DIMS"): 0, (None, "_OCCURRENCE"): 0.0, (None, "_INIT_BLOCK"): 0.0,
           ("search", "_EXHAUSTIVE_PAIRS"): 0}


def test_deterministic_for_a_seed_on_a_structured_tileable_case():
    ex = sample("brick")[:64, :64]
    a = pixel_fast(ex, (72, 80), tileable=True, seed=11)
    b = pixel_fast(ex, (72, 80), tileable=True, seed=11)
    assert a.image.tobytes() == b.image.tobytes()
    assert np.array_equal(a.source, b.source)
    assert copied_exactly(a, ex)


def test_appearance_vectors_tell_structural_positions_apart():
    # Background pixels beside 1-px lines: left half horizontal lines, right half
    # vertical ones. Every background pixel has the same colour, so a colour-only
    # nearest neighbour cannot tell "just above a horizontal line" from "just left
    # of a vertical one" (six such classes: chance is about 1/6 and the colour
    # tie is broken by index). A 5x5 appearance vector encodes the position
    # relative to the lines, so its nearest neighbour is of the same class
    # except where its 5x5 window straddles the two halves (excluded).
    from synth.methods.pixel_fast.appearance import appearance_space
    ex = np.full((48, 48, 3), 0.8, np.float32)
    ex[::4, :24] = 0.2
    ex[:, 24::4] = 0.2
    yy, xx = np.mgrid[:48, :48]
    cls = np.where(xx < 24, yy % 4, 4 + xx % 4)
    keep = (ex[..., 0] > 0.5) & (np.abs(xx - 23.5) > 3) & (xx > 3) & (xx < 44) & (yy > 3) & (yy < 44)

    def nn_accuracy(feat):
        f = feat.reshape(48 * 48, -1)[keep.ravel()].astype(np.float64)
        c = cls.ravel()[keep.ravel()]
        d = ((f[:, None, :] - f[None, :, :]) ** 2).sum(-1)
        np.fill_diagonal(d, np.inf)
        return float((c[d.argmin(1)] == c).mean())

    assert nn_accuracy(appearance_space(ex)) > 0.95
    assert nn_accuracy(ex) < 0.5


def test_occurrence_penalty_is_flat_for_even_use_and_highest_where_overused():
    impl = _impl("search")
    ex = sample("gravel")[:32, :32]
    lev = _impl("levels")._Level(ex[..., None], 5, 1, 8)
    # Even use: the output tiles the exemplar exactly twice each way, so every
    # location is used as often as an even use gives and the penalty is the
    # weight everywhere.
    yy, xx = np.mgrid[:64, :64]
    S = np.stack([yy % 32, xx % 32], axis=-1).astype(np.int32)
    pen = impl._occurrence_penalty(S, lev, 0.5)
    assert np.allclose(pen, 0.5, rtol=1e-5)
    # Half of the output copying one 8x8 corner: that corner is over-used.
    S[:32] = np.stack([yy[:32] % 8, xx[:32] % 8], axis=-1)
    pen = impl._occurrence_penalty(S, lev, 0.5).reshape(32, 32)
    assert pen[2:6, 2:6].min() > pen[16:, 16:].max()
    assert impl._occurrence_penalty(S, lev, 0.0) is None


@pytest.mark.slow
def test_new_algorithm_is_more_complete_on_a_structured_photo(monkeypatch):
    # Completeness (every exemplar patch found somewhere in the output) is what
    # the block initialisation and the occurrence penalty are for. On the brick
    # photo (96 -> 192) it measured 0.0024-0.0035 over 4 seeds, against
    # 0.0047-0.0080 before. The test asks only that all 3 new runs beat all 3 old
    # ones: if the change did nothing, that order would arise with probability
    # 1/20 (3 of 6 exchangeable values ranked lowest).
    from synth.metrics import patch_completeness
    ex = np.ascontiguousarray(sample("brick")[:96, :96])
    new = [patch_completeness(pixel_fast(ex, 192, seed=s).image, ex)["mean"] for s in range(3)]
    for (step, key), value in _BEFORE.items():
        monkeypatch.setattr(_impl(step), key, value)
    old = [patch_completeness(pixel_fast(ex, 192, seed=s).image, ex)["mean"] for s in range(3)]
    assert max(new) < min(old), (new, old)


def _random_level(seed: int):
    """The search module, a seeded generator and a level of a random 12x10 exemplar
    (window 5, k 1, 8 PCA dims), with its pixel count."""
    impl = _impl("search")
    rng = np.random.default_rng(seed)
    lev = _impl("levels")._Level(rng.random((12, 10, 3), dtype=np.float32), 5, 1, 8)
    return impl, rng, lev, lev.h * lev.w


def test_full_search_takes_the_biased_best_of_coherent_and_every_location():
    # The rule: the coherent candidate with the least distance wins unless some
    # exemplar location's distance times (1 + bias), times one plus its
    # occurrence penalty, is smaller. Checked against a float64 brute force; pairs whose two
    # options lie within float32 rounding of each other are not judged.
    impl, rng, lev, n = _random_level(3)
    m = 300
    fc = (lev.feat[rng.integers(0, n, m)]
          + 0.3 * rng.standard_normal((m, lev.feat.shape[1]))).astype(np.float32)
    cand = rng.integers(0, n, (m, 9))
    occ = (0.5 * rng.random(n)).astype(np.float32)
    f64 = lev.feat.astype(np.float64)
    full = ((fc[:, None, :].astype(np.float64) - f64[None]) ** 2).sum(-1)
    dist = np.take_along_axis(full, cand, axis=1) * (1 + occ[cand])
    got = impl._exhaustive_best(fc, lev, occ, dist.astype(np.float32), cand)
    biased = full * (1 + impl._FULL_BIAS) * (1 + occ[None, :])
    coh_best, all_best = dist.min(1), biased.min(1)
    want = np.where(coh_best <= all_best, cand[np.arange(m), dist.argmin(1)], biased.argmin(1))
    clear = np.abs(coh_best - all_best) > 1e-4 * (1 + all_best)
    assert clear.mean() > 0.9
    assert np.array_equal(got[clear], want[clear])
    # Both outcomes occur, so the test sees the bias at work.
    assert 0 < (coh_best[clear] <= all_best[clear]).mean() < 1


def test_an_exact_coherent_match_is_kept_however_often_its_source_is_used():
    # The occurrence penalty multiplies distances, so a coherent candidate that
    # matches exactly (distance 0, as on a flat background) stays at 0 and wins
    # against every location, however over-used its source. An added penalty
    # made an unused location with a near match win there instead, and the
    # full search scattered flat backgrounds into single-pixel copies.
    impl, rng, lev, n = _random_level(5)
    m = 50
    target = rng.integers(0, n, m)
    fc = lev.feat[target].copy()  # each pixel matches `target` (nearly) exactly
    cand = (target[:, None] + 1 + rng.integers(0, n - 1, (m, 9))) % n  # never `target`
    occ = np.zeros(n, np.float32)
    occ[cand] = 3.0  # the coherent sources are heavily over-used, `target` unused
    dist = np.zeros((m, 9), np.float32)
    dist[:, 1:] = 1.0
    got = impl._exhaustive_best(fc, lev, occ, dist * (1 + occ[cand]), cand)
    assert np.array_equal(got, cand[:, 0])


def test_full_search_only_at_the_levels_where_it_is_cheap():
    # 128 -> 512 in 4 levels (exemplar 16..128, output 64..512): pairs
    # 2**20, 2**24, 2**28, 2**32, so the two coarsest levels are searched in full.
    impl = _impl("search")
    sides = [(16, 64), (32, 128), (64, 256), (128, 512)]
    assert [impl._full_search(e, e, o, o) for e, o in sides] == [True, True, False, False]
    assert impl._full_search(1, 1, 1, 1)
    assert not impl._full_search(0, 5, 5, 5)


def test_progress_bar_moves_within_levels_and_ends_full(monkeypatch):
    """The bar counts pixel passes: each correction pass of a level advances it
    by the level's output size, in steps as the pass's 2x2 subsets and their
    chunks finish (a finest pass at 4096 takes many seconds, issue 24), and the
    steps add up to the bar's total."""
    import synth.methods.pixel_fast.core as pf

    bars = []

    class Bar:
        def __init__(self, total, desc, enabled):
            self.total, self.steps = total, []
            bars.append(self)

        def update(self, k):
            self.steps.append(k)

        def close(self):
            pass

    monkeypatch.setattr(pf, "progress_bar", Bar)
    ex = np.random.default_rng(0).random((32, 32), dtype=np.float32)
    pf.pixel_fast(ex, (64, 64), levels=3, passes=2, seed=0, progress=True)
    (bar,) = bars
    assert sum(bar.steps) == bar.total
    assert all(k > 0 for k in bar.steps)
    # Coarse to fine: 16x16 four passes (the coarsest gets two more), 32x32 and 64x64 two each;
    # every pass ends on its own boundary, after at least one step per subset.
    ends = np.cumsum([16 * 16] * 4 + [32 * 32] * 2 + [64 * 64] * 2)
    reached = np.cumsum(bar.steps)
    assert set(ends) <= set(reached)
    assert bar.total == ends[-1] + 64 * 64  # and the match error of the diagnostics: one more finest step
    assert all(np.count_nonzero((reached > lo) & (reached <= hi)) >= 4 for lo, hi in zip(ends[:-1], ends[1:]))


def test_threads_split_the_correction_without_changing_a_byte(monkeypatch):
    """Each sub-pass pixel's candidates read the coordinates from before the pass and each
    chunk writes its own slice, so splitting over threads (in small chunks here, so that
    every level splits) gives the bytes of one thread, masks and holes included."""
    import synth.methods.pixel_fast.search as impl
    from texcore import blas

    ex = sample("pebbles")[:48, :48]
    hole = np.zeros((48, 48), bool)
    hole[10:30, 12:34] = True
    runs = {}
    monkeypatch.setattr(blas, "_THREADS", None)  # restored after the test
    pools = []
    monkeypatch.setattr(impl, "worker_pool", lambda n: pools.append(n) or blas.worker_pool(n))
    for threads in (1, 2):
        blas.set_threads(threads)
        monkeypatch.setattr(impl, "_SPLIT_MIN", 64)
        monkeypatch.setattr(impl, "_CHUNK", 97)
        runs[threads] = (pixel_fast(ex, 96, seed=3).image.tobytes(),
                         pixel_fast(ex, 80, seed=1, tileable=True, candidates=4).image.tobytes(),
                         pixel_fast(ex, None, mask=hole, seed=2).image.tobytes())
    assert runs[1] == runs[2]
    assert pools and set(pools) == {2}                 # the split ran on a pool of two


def test_pca_with_fewer_rows_than_dimensions_matches_the_covariance_path():
    # A large window on a small exemplar gives more dimensions than rows; the
    # Gram-matrix path must find the same axes and kept variance as
    # diagonalising the full covariance.
    from synth.methods.pixel_fast.appearance import pca

    rng = np.random.default_rng(3)
    x = (rng.random((60, 5)) @ rng.random((5, 300)) + 0.01 * rng.random((60, 300))).astype(np.float32)
    mu, axes, kept = pca(x, 4)
    xc = x.astype(np.float64) - x.mean(axis=0, dtype=np.float64)
    vals, vecs = np.linalg.eigh(xc.T @ xc / len(x))
    ref = vecs[:, ::-1][:, :4]
    assert axes.shape == (300, 4)
    # Same axes up to sign (the sign rule makes them equal), orthonormal.
    assert np.allclose(np.abs((ref.T @ axes).diagonal()), 1.0, atol=1e-4)
    assert np.allclose(axes.T @ axes, np.eye(4), atol=1e-4)
    assert kept == pytest.approx(vals[::-1][:4].sum() / vals.clip(0).sum(), rel=1e-4)
    assert np.allclose(mu, x.mean(axis=0), atol=1e-6)


def test_neighbourhood_projection_in_chunks_is_the_whole_table_projected(monkeypatch):
    # pixel-fast never holds an exemplar's whole neighbourhood table (1.6 GB for a
    # 1000 px photo); built a chunk of pixels at a time, the PCA must be the one
    # of the whole table and every pixel's projection the same up to float32
    # rounding of one dot product, whatever the chunk (including a ragged last one).
    from synth.methods.pixel_fast.appearance import neighbourhoods, pca, projected_neighbourhoods

    rng = np.random.default_rng(4)
    img = rng.random((23, 31, 3), dtype=np.float32)
    wts = rng.random(5 * 5 * 3).astype(np.float32)
    table = neighbourhoods(img, 5) * wts
    mu, axes, kept = pca(table, 6, max_rows=100)
    rows = rng.integers(0, 23 * 31, 50)
    assert np.array_equal(neighbourhoods(img, 5, rows), neighbourhoods(img, 5)[rows])
    monkeypatch.setattr("synth.methods.pixel_fast.appearance._PCA_ROWS", 100)
    for chunk in (37, 1 << 16):
        m2, a2, k2, feat = projected_neighbourhoods(img, 5, 6, weights=wts, chunk=chunk)
        assert np.array_equal(m2, mu) and np.array_equal(a2, axes) and k2 == kept
        assert np.allclose(feat, table @ axes - mu @ axes, atol=1e-5)


def test_a_photo_sized_exemplar_never_holds_its_whole_neighbourhood_table():
    # The finest level's table of 7x7 appearance neighbourhoods of a 320 px
    # exemplar is 320**2 * 392 float32 = 161 MB; pixel-fast projects it in chunks,
    # so its whole traced peak stays under that table alone, and under the
    # memory guard's estimate (which must not refuse what fits).
    import tracemalloc

    impl = _impl()
    ex = np.random.default_rng(0).random((320, 320, 3), dtype=np.float32)
    table = 320 * 320 * impl._compared_len(7, 3) * 4
    tracemalloc.start()
    try:
        pixel_fast(ex, 96, seed=0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 0.6 * table, (peak, table)
    assert peak < impl._memory(96, 96, 3, 320, 320, 7, 1, 24)


def test_upsampling_draws_the_jitter_as_one_call():
    # _upsampled draws the jitter's doubles in row chunks (no float64 plane): the
    # stream must be the one of a single rng.random((oh, ow)), and the map the
    # one of the plain formulation (issue 24's memory work keeps the bytes).
    from synth.methods.pixel_fast import core as impl

    g = np.random.default_rng(1)
    oh, ow, lh, lw = 301, 260, 200, 150
    S = np.stack([g.integers(0, lh // 2, (151, 130)), g.integers(0, lw // 2, (151, 130))], -1).astype(np.int32)
    r1, r2 = np.random.default_rng(7), np.random.default_rng(7)
    up = np.repeat(np.repeat(S, 2, axis=0), 2, axis=1)[:oh, :ow] * 2
    up[..., 0] += (np.arange(oh) % 2)[:, None].astype(np.int32)
    up[..., 1] += (np.arange(ow) % 2)[None, :].astype(np.int32)
    moved = r1.random((oh, ow)) < 0.1
    up += r1.integers(-1, 2, size=(oh, ow, 2)).astype(np.int32) * moved[..., None].astype(np.int32)
    up[..., 0] = np.clip(up[..., 0], 0, lh - 1)
    up[..., 1] = np.clip(up[..., 1], 0, lw - 1)
    got = impl._upsampled(S, oh, ow, lh, lw, 0.1, r2)
    assert got.dtype == np.int32 and got.flags.c_contiguous
    np.testing.assert_array_equal(got, up)
    assert r1.random() == r2.random()  # the same number of draws
