"""Failure detectors on constructed results whose failure is known by construction."""
from __future__ import annotations

import json

import numpy as np
import pytest

import synth
from conftest import crop_source, sample, shared_texture, shuffle_source, skimage_photo, tile_source
from synth import detect as D
from synth.result import SynthesisResult


def _grid(h, w):
    return np.mgrid[0:h, 0:w]


def result_from_source(ex, src, method="test", **params):
    img = np.ascontiguousarray(ex[src[..., 0], src[..., 1]])
    return SynthesisResult(img, src.astype(np.int32), method, params=params)


def crop(ex, h, w, y0, x0):
    return result_from_source(ex, crop_source(h, w, y0, x0), "crop")


def tiling(ex, n):
    return result_from_source(ex, tile_source(ex.shape, n, n), "tile")


def block_shuffle(ex, out_hw, block, seed=0):
    return result_from_source(ex, shuffle_source(ex.shape, out_hw, block, seed), "shuffle")


def pixel_permutation(ex, out_hw, seed=0):
    rng = np.random.default_rng(seed)
    h, w = ex.shape[:2]
    src = np.stack([rng.integers(0, h, out_hw), rng.integers(0, w, out_hw)], -1)
    return result_from_source(ex, src, "permutation")


def raised(flags):
    return {k for k, v in flags.items() if v}


def test_verbatim_crop_is_scored_but_not_flagged_when_the_output_fits():
    # An output smaller than the exemplar may rightly be a crop of it: one copy, no failure.
    ex = sample("pebbles")
    r = crop(ex, 64, 64, 10, 20)
    assert raised(D.detect_failures(r, ex)) == set()
    s = D.failure_scores(r, ex)
    assert s["verbatim_share"] == 1.0 and s["coherence_sample"] == 0.0 and s["seam_edges"] == 0
    assert s["output_fits"] == 1


def test_one_copy_in_a_larger_output_is_flagged_verbatim_only():
    ex = sample("pebbles")  # 96x96
    yy, xx = _grid(128, 128)
    src = np.stack([yy % 96, xx % 96], -1)  # one 96x96 copy, then a wrap of it elsewhere
    src[:96, 96:] = np.stack([yy[:96, 96:] - 90, xx[:96, 96:] - 60], -1) % 96
    s = D.failure_scores(result_from_source(ex, src), ex)
    assert s["output_fits"] == 0 and s["verbatim_share"] > 0.5
    assert "verbatim" in raised(D.detect_failures(result_from_source(ex, src), ex))
    assert "of the largest copy possible" in D.explain_flags({"verbatim": True}, s)


def test_white_noise_output_is_flagged_garbage():
    ex = sample("pebbles")
    rng = np.random.default_rng(0)
    noise = rng.random((128, 128, 3), dtype=np.float32)
    src = np.stack([rng.integers(0, 96, (128, 128)), rng.integers(0, 96, (128, 128))], -1)
    r = SynthesisResult(noise, src.astype(np.int32), "noise")
    s = D.failure_scores(r, ex)
    # Uniform noise is at least sqrt(1/12) = 0.29 (RMS) from any patch, less a
    # little for the nearest-neighbour search, while held-out pebbles content
    # is explained to better than 0.1: a ratio of about 3 or more.
    assert s["coherence_reference"] < 0.1
    assert s["coherence_sample"] > 0.25
    assert D.detect_failures(r, ex)["garbage"]


def test_block_shuffle_of_brick_is_flagged_seams():
    ex = shared_texture("brick")
    r = block_shuffle(ex, (192, 192), 16)
    flags = D.detect_failures(r, ex)
    assert flags["seams"]
    # The blocks themselves are exact copies: no garbage, nothing repeated at scale.
    assert not flags["garbage"] and not flags["verbatim"] and not flags["repetition"]


def test_tiling_is_flagged_repetition():
    ex = sample("gravel")
    r = tiling(ex, 4)
    s = D.failure_scores(r, ex)
    assert s["repeated_share"] == 1.0 and s["large_copies"] == 16
    assert D.detect_failures(r, ex)["repetition"]
    # One crop is one copy: verbatim, not repeated.
    assert D.failure_scores(crop(ex, 90, 90, 3, 3), ex)["repeated_share"] == 0.0


def test_stochastic_synthesis_stand_in_is_not_flagged():
    # For a texture of independent pixels every permutation of its pixels is a
    # perfect new sample of the same texture: nothing may be flagged.
    rng = np.random.default_rng(4)
    ex = rng.random((64, 64, 3), dtype=np.float32)
    r = pixel_permutation(ex, (160, 160))
    s = D.failure_scores(r, ex)
    assert raised(D.detect_failures(r, ex)) == set()
    assert s["garbage_ratio"] == pytest.approx(1.0, abs=0.15)
    assert s["seam_ratio"] == pytest.approx(1.0, abs=0.05)
    # The same for block copies of it: copies explain the texture exactly.
    r = block_shuffle(ex, (160, 160), 8, seed=1)
    assert raised(D.detect_failures(r, ex)) == set()


def test_scores_and_flags_are_json_and_describe():
    ex = sample("gravel")
    r = tiling(ex, 2)
    flags = D.detect_failures(r, ex)
    scores = D.failure_scores(r, ex)
    json.dumps(flags)
    json.dumps(scores)
    assert set(flags) == set(D.FLAGS)
    assert all(isinstance(v, bool) for v in flags.values())
    assert r.diagnostics["failure_scores"] == scores  # kept with the result
    line = D.describe_flags(flags, r.diagnostics["failure_scores"])
    assert "repetition" in line and "\n" not in line
    assert "repetition" in D.describe_flags(flags)
    assert D.describe_flags({k: False for k in flags}) == ""
    assert D.describe_flags({}) == ""


def test_constant_exemplar_raises_no_copy_flags():
    ex = np.full((24, 24), 0.4, np.float32)
    assert raised(D.detect_failures(tiling(ex, 3), ex)) == set()


def test_hole_filling_known_pixels_are_not_verbatim_copies():
    ex = sample("gravel")
    H, W = ex.shape
    yy, xx = _grid(H, W)
    src = np.stack([yy, xx], -1)
    # Fill a hole from scattered single pixels elsewhere.
    rng = np.random.default_rng(0)
    hole = (slice(30, 60), slice(30, 60))
    src[hole] = np.stack([rng.integers(0, 30, (30, 30)), rng.integers(0, 96, (30, 30))], -1)
    r = result_from_source(ex, src, "efros-leung", hole_filling=True)
    assert not D.detect_failures(r, ex)["verbatim"]
    plain = result_from_source(ex, src, "efros-leung")
    assert D.failure_scores(plain, ex)["verbatim_share"] > 0.5  # without the hint it scores as a copy


def test_degenerate_inputs_do_not_crash():
    one = np.full((1, 1, 3), 0.5, np.float32)
    r = tiling(one, 5)
    assert set(D.detect_failures(r, one)) == set(D.FLAGS)
    row = np.random.default_rng(0).random((1, 9), dtype=np.float32)
    D.detect_failures(tiling(row, 3), row)
    tiny = np.random.default_rng(0).random((2, 2), dtype=np.float32)
    D.detect_failures(crop(tiny, 1, 2, 1, 0), tiny)
    # No provenance at all: only the image-based score is computed.
    ex = sample("pebbles")
    r = SynthesisResult(ex[:40, :40].copy(), None, "peer")
    flags = D.detect_failures(r, ex)
    assert not flags["verbatim"] and not flags["seams"]
    # Grayscale result against a grayscale exemplar; channels-first exemplar.
    g = sample("gravel")
    D.detect_failures(crop(g, 30, 30, 0, 0), g)
    c = crop(ex, 30, 30, 0, 0)
    assert D.failure_scores(c, np.moveaxis(ex, -1, 0))["verbatim_share"] == 1.0
    with pytest.raises(ValueError, match="channels"):
        D.detect_failures(c, g)


def test_work_is_bounded():
    # The garbage score samples a fixed number of patches: a 4x larger output
    # costs only the linear provenance passes more, not 4x the patch searches.
    ex = sample("pebbles")
    calls = []
    orig = D.nearest_ssd

    def counting(qv, qy, qx, dv, dy, dx):
        calls.append((qy.size, dy.size))
        return orig(qv, qy, qx, dv, dy, dx)

    D.nearest_ssd, saved = counting, D.nearest_ssd
    try:
        D.failure_scores(block_shuffle(ex, (512, 512), 32), ex)
    finally:
        D.nearest_ssd = saved
    assert all(q <= D.DETECT_QUERIES and d <= D.MAX_DATABASE for q, d in calls)


def test_lock_in_on_the_reachable_region_is_verbatim():
    # Efros-Leung with window w copies only from the centres at least w // 2 from
    # the border: a complete lock-in copies that interior region and no more.
    ex = sample("pebbles")  # 96x96
    r = crop(ex, 64, 64, 16, 16)  # all of the 64x64 interior of a window-33 search
    s = D.failure_scores(r, ex)
    assert s["verbatim_share"] == 1.0 and s["reachable_share"] == pytest.approx((64 / 96) ** 2)
    # Two disjoint halves of the interior: each is half of what was reachable.
    yy, xx = _grid(64, 64)
    src = np.stack([yy + 16, xx + 16], -1)
    src[:, 32:, 0] = (yy[:, 32:] + 40) % 64 + 16  # another offset on the right
    s = D.failure_scores(result_from_source(ex, src), ex)
    assert s["verbatim_share"] < 0.6


def test_periodic_exemplar_copies_are_not_flagged_but_one_way_periodic_are():
    yy, xx = _grid(48, 48)
    checker = (((yy // 6) + (xx // 6)) % 2).astype(np.float32)
    r = tiling(checker, 3)
    s = D.failure_scores(r, checker)
    # Each tile is one period of the pattern: no copy is large enough to be recognised.
    assert s["self_similarity"] < D.PERIODIC and s["recognisability"] < 0.05
    assert s["repeated_share"] == 0.0 and s["verbatim_share"] == 1.0
    assert not {"verbatim", "repetition"} & raised(D.detect_failures(r, checker))
    # A ramp is constant along y only: tiling it repeats a visible ramp.
    ramp = np.repeat((xx / 47.0).astype(np.float32)[..., None], 3, axis=2)
    s = D.failure_scores(tiling(ramp, 3), ramp)
    assert s["self_similarity"] > D.PERIODIC
    assert D.detect_failures(tiling(ramp, 3), ramp)["repetition"]


def _smooth_noise(n, seed=0):
    """Low-pass noise: blobs a few pixels wide, distinctive at a coarse scale (unlike white noise)."""
    from scipy.ndimage import gaussian_filter

    f = gaussian_filter(np.random.default_rng(seed).standard_normal((n, n)), 3, mode="wrap")
    return (0.5 + 0.3 * f / f.std()).clip(0, 1).astype(np.float32)


def test_noise_of_one_level_is_not_visible():
    rng = np.random.default_rng(0)
    ex = (0.5 + 0.004 * rng.standard_normal((32, 32))).astype(np.float32)
    assert raised(D.detect_failures(tiling(ex, 3), ex)) == set()
    # The same blobs with visible contrast: a 3x3 tiling of them is seen.
    ex = _smooth_noise(32)
    assert "repetition" in raised(D.detect_failures(tiling(ex, 3), ex))


def test_copy_flags_stay_off_for_white_noise_and_periodic_exemplars():
    yy, xx = _grid(32, 32)
    unrecognisable = {
        "white noise": np.random.default_rng(1).random((32, 32, 3), dtype=np.float32),
        "checkerboard": (((yy // 4) + (xx // 4)) % 2).astype(np.float32),
        "stripes": ((xx // 4) % 2).astype(np.float32),
    }
    for name, ex in unrecognisable.items():
        r = tiling(ex, 8)
        s = D.failure_scores(r, ex)
        flags = D.detect_failures(r, ex)
        # Scored as what it is, one copy repeated 64 times ...
        assert s["verbatim_share"] == 1.0, name
        # ... but nothing in it can be recognised as the same thing seen twice.
        assert not flags["verbatim"] and not flags["repetition"], name
        assert s["recognisability"] < 0.1, name


def test_copy_flags_are_on_for_a_distinctive_exemplar_tiled_8x():
    for ex in (np.ascontiguousarray(sample("pebbles")[:32, :32]), _smooth_noise(32, seed=3)):
        r = tiling(ex, 8)
        flags = D.detect_failures(r, ex)
        assert flags["verbatim"] and flags["repetition"]
        assert D.failure_scores(r, ex)["recognisability"] > 0.3


def _bar_grid(n=64, period=8, bar=3):
    """A metal grid: bright bars every ``period`` px both ways, shaded, on a dark ground, with grain."""
    yy, xx = _grid(n, n)
    bars = ((yy % period) < bar) | ((xx % period) < bar)
    g = np.where(bars, 0.75 - 0.05 * (yy % period), 0.15).astype(np.float32)
    g += 0.03 * np.random.default_rng(0).standard_normal((n, n)).astype(np.float32)
    return np.repeat(g.clip(0, 1)[..., None], 3, axis=2)


def test_structure_score_sees_a_grid_broken_by_tiny_quilting_blocks():
    import synth

    ex = _bar_grid()
    tiny = synth.quilt(ex, (160, 160), block=4, seed=0)
    default = synth.quilt(ex, (160, 160), seed=0)
    st = tiny.diagnostics["failure_scores"]
    sd = default.diagnostics["failure_scores"]
    assert st["structure_tail"] > sd["structure_tail"]
    assert st["structure_ratio"] > sd["structure_ratio"]
    assert not default.flags["structure"]


def test_structure_score_is_higher_for_shuffled_blocks_than_for_the_exemplar():
    ex = sample("pebbles")
    yy, xx = _grid(*ex.shape[:2])
    itself = result_from_source(ex, np.stack([yy, xx], -1), "identity")
    shuffled = block_shuffle(ex, (192, 192), 8)
    si, ss = D.failure_scores(itself, ex), D.failure_scores(shuffled, ex)
    # The exemplar is explained by itself better than by its own halves (the
    # reference), up to the strided database: well under 1.
    assert si["structure_ratio"] < 0.6
    assert ss["structure_ratio"] > si["structure_ratio"] and ss["structure_tail"] > si["structure_tail"]
    assert D.detect_failures(shuffled, ex)["structure"]
    assert not D.detect_failures(itself, ex)["structure"]


def test_structure_is_not_judged_on_white_noise():
    # Box-filtering 4x4 independent pixels divides their contrast by 4: no coarse structure.
    ex = np.random.default_rng(2).random((48, 48, 3), dtype=np.float32)
    r = block_shuffle(ex, (128, 128), 4)
    s = D.failure_scores(r, ex)
    assert s["structure_content"] == pytest.approx(0.25, abs=0.05)
    assert not D.detect_failures(r, ex)["structure"]


def test_pixel_scrambled_structure_is_lost():
    # Every pixel from the exemplar, none of its shapes: coarse contrast collapses.
    ex = _smooth_noise(48, seed=5)[..., None]
    r = pixel_permutation(ex, (128, 128))
    s = D.failure_scores(r, ex)
    assert s["coarse_contrast"] < 0.5
    assert D.detect_failures(r, ex)["structure"]


def test_warning_lines_say_what_to_try():
    every = {k: True for k in D.FLAGS}
    lines = D.warning_lines(every, {})
    assert len(lines) == len(D.FLAGS)
    for flag, line in zip(D.FLAGS, lines):
        assert f"({flag}): " in line and (": try " in line or ": use " in line), line
    assert "larger exemplar" in D.describe_flags({"repetition": True})
    assert "--method quilting or graphcut" in D.describe_flags({"structure": True}, {}, method="pixel-fast")
    assert "--window" in D.describe_flags({"verbatim": True}, {}, method="efros-leung")
    assert "--block" in D.describe_flags({"seams": True}, {}, method="quilting")


def test_out_of_phase_cuts_with_the_period_kept_do_not_ask_to_drop_no_period():
    """Pixel-fast on a 96 px high strip of scikit-image's brick wall (a stripes lattice, its period
    kept, the default) jogs its mortar lines at the cuts: the warning said "drop --no-period", an
    option the user had not given. With the period kept it names what does keep it; with
    ``period=False`` it still says to drop ``--no-period``."""
    import skimage.data

    ex = skimage.data.brick()[200:296].astype(np.float32) / 255
    with D.detectors(True):
        res = synth.pixel_fast(ex, (96, 512), seed=1, channel_axis=None)
    line, = D.result_warnings(res)
    assert "rows or cells jog" in line and "--no-period" not in line and "--method graphcut" in line, line
    jogs = {"structure": True}, {"phase_jog_share": 0.5}
    for method in ("quilting", "graphcut", "pixel-fast"):
        kept = D.describe_flags(*jogs, method=method, period=True)
        assert "--no-period" not in kept and ("default" in kept or "graphcut" in kept), kept
        assert "drop --no-period" in D.describe_flags(*jogs, method=method, period=False)


@pytest.mark.parametrize("method", sorted(synth.spec.SPECS))
def test_warnings_advise_only_the_methods_own_options(method):
    # What to try must be something the user can do: an option of this method (or one every
    # method has), never --method <this method>, never a larger option already at its largest.
    import re

    spec = synth.spec.spec_for(method)
    own = {p.cli_flag for p in spec.params} | {"--method", "--size", "--no-period"}
    sizes = [p.name for p in spec.params if p.name in ("block", "patch", "window")]
    base = {"structure_content": 0.8, "exemplar_std": 0.2, "self_similarity": 1.0}
    for largest in ((), sizes):
        for extra in _WARNING_SCORES:
            s = dict(base, **extra)
            for line in D.warning_lines(D.flags_from_scores(s), s, method=method, at_largest=largest):
                # Options of another method the line proposes count as that method's.
                named = [synth.spec.spec_for(m) for m in synth.spec.SPECS if m != method and m in line]
                allowed = own.union(*({p.cli_flag for p in o.params} for o in named))
                for option in re.findall(r"--[a-z][a-z-]*", line):
                    assert option in allowed, (method, line)
                assert f"--method {method}" not in line and f"or {method} " not in line, line
                for name in largest:
                    assert f"larger --{name}" not in line and f"--{name} of at least" not in line, line


def test_at_largest_names_the_options_the_exemplar_caps():
    from synth._method import at_largest

    assert at_largest({"block": 20, "overlap": 3}, (20, 48, 3)) == ["block"]
    assert at_largest({"block": 19}, (20, 48, 3)) == []
    assert at_largest({"patch": "whole"}, (512, 512, 3)) == ["patch"]
    assert at_largest({"patch": [64, 64]}, (128, 128, 3)) == []
    assert at_largest({"window": 5}, (6, 6, 3)) == ["window"]  # 7 would not fit
    assert at_largest({"window": 5}, (7, 7, 3)) == []
    ex = sample("pebbles")[:20, :20]
    r = synth.quilt(ex, (64, 64), seed=0)
    assert r.params["block"] == 20 and r.diagnostics["at_largest"] == ["block"]
    lines = D.warning_lines({"seams": True}, {}, method="quilting", at_largest=r.diagnostics["at_largest"])
    assert lines == ["visible block edges (seams): try --method graphcut"]
    assert D.warning_lines({"structure": True}, {"structure_ratio": 9.0}, method="graphcut",
                           at_largest=["patch"]) == [
        "texture elements broken (cut off or misaligned) (structure): use a larger exemplar"]


#: Scores that raise each kind of warning (structure has one wording per score that raises it).
_WARNING_SCORES = [
    {"garbage_ratio": 3.0}, {"seam_ratio": 3.0, "seam_edges": 100},
    {"structure_ratio": 1.5}, {"coarse_contrast": 0.4}, {"exemplar_nonstationarity": 2.0},
    {"piece_ratio": 0.5, "recognisability": 0.5, "correlation_width": 9.0},
    {"staircase_ratio": 3.0, "staircase_share": 0.1},
    {"fine_contrast": 0.2}, {"phase_jog_share": 0.9},
    {"verbatim_visible": 0.9, "verbatim_share": 0.9}, {"repeated_share": 0.9},
]


@pytest.mark.parametrize("method", [None, "graphcut", "quilting", "efros-leung", "pixel-fast",
                                    "texture-synthesis"])
def test_every_warning_line_is_one_short_line(method):
    # Issue 23: a warning a person reads at once; the numbers go to -v and --diagnostics.
    base = {"structure_content": 0.8, "exemplar_std": 0.2, "self_similarity": 1.0}
    kinds = set()
    for extra in _WARNING_SCORES:
        s = dict(base, **extra)
        flags = D.flags_from_scores(s)
        assert any(flags.values()), extra
        lines = D.warning_lines(flags, s, method=method)
        assert len(lines) == sum(flags.values())
        for line in lines:
            full = f"texsynth: warning: {line}"
            assert "\n" not in full and len(full) < 160, full
            assert not any(ch.isdigit() for ch in line), line  # measurements are for -v
            kinds.add(line.split(" (")[0])
        assert all(line.count(": ") >= 1 for line in D.explain_flags(flags, s).splitlines())
    assert len(kinds) == len(_WARNING_SCORES)  # each kind of failure has its own words


def test_seam_score_of_a_large_output_from_windows_matches_the_full_pass():
    # Above 0.6 Mpx the seam score reads four 384 px windows; it estimates the
    # mean seam cost per edge, whose spread over 590k pixels of 16 px blocks
    # (about 4,600 blocks) is a percent or two.
    ex = sample("pebbles")
    r = block_shuffle(ex, (1280, 1280), 16)
    s = D.failure_scores(r, ex)
    full = D._m.seam_visibility(r.source, ex)
    assert s["seam_ratio"] == pytest.approx(full["ratio"], rel=0.05)
    assert s["seam_edges"] == pytest.approx(full["seam_edges"], rel=0.05)


def test_structure_warning_names_the_score_that_raised_it():
    tail_only = {"structure_ratio": 0.5, "structure_tail": 1.6, "coarse_contrast": 0.95}
    assert "worst 3% of the output matches the exemplar 1.6x worse" in D.explain_flags(
        {"structure": True}, tail_only)
    mean = dict(tail_only, structure_ratio=1.3, structure_tail=1.1)
    assert "the output matches the exemplar 1.3x worse" in D.explain_flags({"structure": True}, mean)
    lost = dict(tail_only, coarse_contrast=0.4)
    assert "keep 40% of the exemplar's contrast" in D.explain_flags({"structure": True}, lost)


def test_warning_numbers_read_as_times_worse():
    # A flag is stated only above its threshold, so no "0.9x as far" can appear.
    import re

    for flag, key in (("garbage", "garbage_ratio"), ("seams", "seam_ratio")):
        line = D.explain_flags({flag: True}, {key: D.THRESHOLDS[flag] + 0.01})
        assert all(float(x) >= 1 for x in re.findall(r"(\d+\.\d)x", line)), line
    at = {"structure_ratio": D.THRESHOLDS["structure"] + 0.01, "structure_tail": 0.9, "coarse_contrast": 1}
    assert re.search(r"1\.0x worse", D.explain_flags({"structure": True}, at))


# Hole filling: the structure score judges the fill against the known part of the image.

def _photo_crop(name, side=256):
    data = pytest.importorskip("skimage.data")
    img = getattr(data, name)()
    o = (img.shape[0] - side) // 2
    return np.ascontiguousarray(img[o:o + side, o:o + side].astype(np.float32) / 255.0)


def _blob(shape, frac=0.18):
    H, W = shape
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    ang = np.arctan2(yy - 0.5 * H, xx - 0.47 * W)
    rho = np.hypot(yy - 0.5 * H, (xx - 0.47 * W) / 1.25) / (1 + 0.2 * np.sin(3 * ang))
    return rho < np.quantile(rho, frac)


def _hand_fill(img, hole, kind, block=16, seed=1):
    """A broken fill built by hand: white noise, or blocks of known pixels shuffled into the hole."""
    rng = np.random.default_rng(seed)
    H, W = hole.shape
    yy, xx = np.mgrid[0:H, 0:W]
    src = np.stack([yy, xx], -1).astype(np.int32)
    out = img.copy()
    if kind == "noise":
        ky, kx = np.nonzero(~hole)
        j = rng.integers(0, ky.size, int(hole.sum()))
        out[hole] = rng.random(int(hole.sum()), dtype=np.float32)
        src[hole] = np.stack([ky[j], kx[j]], -1)
    else:
        for y in range(0, H, block):
            for x in range(0, W, block):
                m = hole[y:y + block, x:x + block]
                if not m.any():
                    continue
                while True:
                    sy, sx = rng.integers(0, H - block), rng.integers(0, W - block)
                    if not hole[sy:sy + block, sx:sx + block].any():
                        break
                h, w = m.shape
                out[y:y + h, x:x + w][m] = img[sy:sy + h, sx:sx + w][m]
                src[y:y + h, x:x + w][m] = np.stack([yy[sy:sy + h, sx:sx + w],
                                                     xx[sy:sy + h, sx:sx + w]], -1)[m]
    return SynthesisResult(out, src, "hand", params={"mask": True})


@pytest.mark.parametrize("name", ["gravel", "grass"])
@pytest.mark.parametrize("method", ["pixel-fast", "quilting"])
def test_good_hole_fills_are_not_flagged_structure(name, method):
    img = _photo_crop(name)
    hole = _blob(img.shape)
    r = synth.synthesize(img, None, method=method, mask=hole, seed=0)
    s = r.diagnostics["failure_scores"]
    assert s["structure_fill"] == 1
    assert not r.flags["structure"], s
    assert not {"garbage", "verbatim", "repetition"} & {k for k, v in r.flags.items() if v}


def test_good_seamless_band_is_not_flagged_structure():
    r = synth.make_tileable(_photo_crop("grass"), 32)
    assert not r.flags["structure"], r.diagnostics["fill"]["failure_scores"]
    assert not r.flags["garbage"] and not r.flags["verbatim"] and not r.flags["repetition"]


@pytest.mark.parametrize("name,kind", [("gravel", "noise"), ("grass", "noise"), ("brick", "noise"),
                                       ("brick", "blocks")])
def test_broken_hole_fills_are_flagged_structure(name, kind):
    img = _photo_crop(name)
    hole = _blob(img.shape)
    r = _hand_fill(img, hole, kind)
    s = D.failure_scores(r, img)
    assert s["structure_fill"] == 1
    assert D.flags_from_scores(s)["structure"], s


def test_shuffled_blocks_of_a_stochastic_photo_are_flagged_seams():
    # Shuffled gravel blocks keep the coarse statistics (every block is gravel) but
    # their edges are unmatched: the seam score sees them.
    img = _photo_crop("gravel")
    flags = D.flags_from_scores(D.failure_scores(_hand_fill(img, _blob(img.shape), "blocks"), img))
    assert flags["seams"]


def test_fill_scores_ignore_what_the_hole_held():
    # A hole painted white (or zeros) in the input is no texture: neither the
    # structure reference nor the seam costs may read it.
    img = _photo_crop("gravel")
    hole = _blob(img.shape)
    r = synth.synthesize(img, None, method="quilting", mask=hole, seed=0)
    white = img.copy()
    white[hole] = 1.0
    a, b = D.failure_scores(r, img), D.failure_scores(r, white)
    keys = [k for k in a if k.startswith(("structure", "coarse", "seam", "exemplar", "recognis"))]
    assert {k: a[k] for k in keys} == {k: b[k] for k in keys}
    assert D.flags_from_scores(b) == D.flags_from_scores(a) == {k: False for k in D.FLAGS}
    # The true hidden content is new content of the same texture: about 1.
    truth = SynthesisResult(img, r.source, "truth", params={"mask": True})
    t = D.failure_scores(truth, white)
    assert 0.6 < t["structure_ratio"] < 1.25 and not D.flags_from_scores(t)["structure"]


# Photo scale: a 256-512 px exemplar is judged at the matched size (downscaled to <= 128 px).
def test_large_exemplars_are_judged_at_the_matched_size():
    from synth.detect import structure as S

    ex = skimage_photo("brick", 512)
    r = block_shuffle(ex[..., None], (768, 768), 64)
    full = S.structure_scores(r.image, ex[..., None])
    small = S.structure_scores(S.downscale(r.image, 4), S.downscale(ex[..., None], 4))
    assert S.matched_factor(ex.shape) == 4 and full["structure_factor"] == 4
    # The same windows, downscaled one at a time, as the whole output downscaled once.
    assert full["structure_ratio"] == pytest.approx(small["structure_ratio"], rel=0.1)
    assert S.matched_factor((128, 200)) == 1 and S.matched_factor((129, 129)) == 2


def test_structure_flag_stays_off_for_a_good_photo_synthesis():
    # Graph cut of a 256 px gravel crop to 512: whole stones, as a person sees it. Before
    # the matched size it was flagged (mean ratio about 0.9 against a 0.8 threshold).
    ex = skimage_photo("gravel", 256)
    r = synth.graphcut(ex, (512, 512), seed=0)
    s = r.diagnostics["failure_scores"]
    assert s["structure_factor"] == 2
    assert not r.flags["structure"], s


def test_structure_flag_sees_a_shuffled_brick_photo():
    # 48 px blocks of the brick photo in random order: mortar lines end at every block edge.
    ex = skimage_photo("brick", 384)
    r = block_shuffle(ex, (768, 768), 48)
    assert D.detect_failures(r, ex)["structure"], D.failure_scores(r, ex)


@pytest.mark.parametrize("method", ["graphcut", "quilting", "pixel-fast"])
def test_a_swatch_smaller_than_the_exemplar_raises_no_flag(method):
    # 128 px from the 512 px grass photo (a sixteenth of it, often one verbatim crop) was flagged
    # structure by every method, 64 px garbage too: its completeness and its orientation
    # histograms were held against the exemplar's halves, samples 8-32 times its size.
    ex = skimage_photo("grass", 512)
    for side in (64, 128):
        r = synth.synthesize(ex, (side, side), method=method, seed=0)
        assert not any(r.flags.values()), (side, r.flags)


def test_a_small_shuffled_brick_swatch_is_still_flagged():
    # The small-swatch rule drops the comparisons such a swatch cannot pass, not the flag: 32 px
    # blocks of the brick photo at 160 px (a tenth of it) still end mortar lines at every edge.
    ex = skimage_photo("brick", 512)
    r = block_shuffle(ex, (160, 160), 32)
    assert D.detect_failures(r, ex)["structure"] or D.detect_failures(r, ex)["seams"]


def _ramp(n=64):
    xx = np.mgrid[0:n, 0:n][1]
    return np.repeat((xx / (n - 1.0)).astype(np.float32)[..., None], 3, axis=2)


def test_nonstationarity_is_under_one_for_stationary_exemplars_and_about_1_6_for_a_ramp():
    from synth.detect import structure as S

    # Stationary: the nearest patch of the other half is a minimum over it, a random pair an
    # average, so the ratio is under 1 for any texture, white noise (nothing shared) included.
    for ex in (np.random.default_rng(3).random((64, 64, 3), dtype=np.float32), sample("pebbles"),
               _bar_grid()):
        info = S.exemplar_structure(np.asarray(ex if ex.ndim == 3 else ex[..., None], np.float32))
        assert max(S.nonstationarity(info[s]) for s in S.SCALES if s in info) < 1.0
    # A 64 px ramp at the 4 px scale (5x5 samples 4 px apart, 17 px span): left-half patches
    # start at x = 0..13, the nearest right-half one at x = 30, so the held-out distance is
    # the mean of (30 - x) / 63 = 0.373; random pairs of the 45 positions differ by 45 / 3 px
    # on average, 0.238. Ratio 1.57, up to the 192 sampled pairs (5% standard error).
    info = S.exemplar_structure(_ramp())
    assert S.nonstationarity(info[4]) == pytest.approx(1.57, rel=0.15)


def test_a_non_stationary_exemplar_is_flagged_structure_unless_the_output_is_a_crop():
    ramp = _ramp()
    shuffled = block_shuffle(ramp, (192, 192), 16)
    s = D.failure_scores(shuffled, ramp)
    assert s["exemplar_nonstationarity"] > D.NONSTATIONARY
    assert D.detect_failures(shuffled, ramp)["structure"]
    assert "not stationary" in D.explain_flags({"structure": True}, s)
    assert "not a uniform texture" in D.describe_flags({"structure": True}, s)
    assert not D.detect_failures(crop(ramp, 48, 48, 8, 8), ramp)["structure"]
    # A stationary exemplar's shuffle is judged by the other scores only.
    peb = sample("pebbles")
    assert D.failure_scores(block_shuffle(peb, (192, 192), 16), peb)["exemplar_nonstationarity"] < 1.0


def test_failure_check_has_its_own_progress_bar(monkeypatch):
    """The detectors take seconds at 4096: a synthesis with progress=True shows a bar that
    reaches its total over the score groups, and none without it."""
    import synth._finish as fin

    bars = []

    class Bar:
        def __init__(self, total, desc, enabled, delay=0.0):
            self.total, self.desc, self.enabled, self.n = total, desc, enabled, 0
            self.delay = delay
            bars.append(self)

        def update(self, k):
            self.n += k

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

    monkeypatch.setattr(fin, "progress_bar", Bar)
    ex = sample("pebbles")[:32, :32]
    for progress in (True, False):
        synth.quilt(ex, 48, block=12, seed=0, progress=progress)
        bar = bars[-1]
        assert bar.enabled is progress and bar.n == bar.total == D.SCORE_STEPS
        assert bar.delay == 1.0  # shown only once the detectors take more than a second (issue 23)
    # Without provenance the seam and copy groups are skipped, and the bar still ends full.
    r = synth.quilt(ex, 48, block=12, seed=0)
    r.source = None
    bar = Bar(D.SCORE_STEPS, "", True)
    D.failure_scores(r, ex, progress=bar)
    assert bar.n == D.SCORE_STEPS


def _checker_rgb(h, w, wave=0.0):
    """An 8 px checkerboard (0.2 / 0.8), its edges displaced by a sine of ``wave`` px (period 12 px)."""
    yy, xx = _grid(h, w)
    wy = yy + np.round(wave * np.sin(xx * np.pi / 6))
    wx = xx + np.round(wave * np.sin(yy * np.pi / 6))
    g = ((wy // 8 + wx // 8) % 2) * 0.6 + 0.2
    return np.repeat(g[..., None], 3, -1).astype(np.float32)


def test_staircase_ratio_sees_straight_edges_turned_wavy():
    # A checkerboard's edges are straight runs of 8 px: no stubs at all; a 1 px
    # wave turns them into staircases of one-pixel steps.
    ex = _checker_rgb(64, 64)
    straight = D.failure_scores(SynthesisResult(_checker_rgb(192, 192), None, "tile"), ex)
    wavy = D.failure_scores(SynthesisResult(_checker_rgb(192, 192, wave=1.0), None, "wavy"), ex)
    assert straight["exemplar_stub_share"] == 0.0
    assert straight["staircase_ratio"] == 0.0 and not D.flags_from_scores(straight)["structure"]
    assert wavy["staircase_ratio"] > D.STAIRCASES
    assert D.flags_from_scores(wavy)["structure"]


def test_staircase_rule_raises_structure_above_one_only():
    ex = _checker_rgb(64, 64)
    s = D.failure_scores(SynthesisResult(_checker_rgb(192, 192), None, "tile"), ex)
    assert not D.flags_from_scores(dict(s, staircase_ratio=0.9))["structure"]
    assert D.flags_from_scores(dict(s, staircase_ratio=1.1))["structure"]
    line = D.explain_flags(D.flags_from_scores(dict(s, staircase_ratio=3.0, staircase_share=0.06)),
                            dict(s, staircase_ratio=3.0, staircase_share=0.06))
    assert "6% of the output's edges are staircases, 3.0x" in line


def test_staircases_are_not_judged_for_exemplars_without_straight_edges():
    # Pebbles' outlines are curved and noise's edges are everywhere: stubs are
    # their own edges (stub share over 1/4), so staircases say nothing there.
    from synth.detect.staircases import STRAIGHT, staircase_scores

    for ex in (sample("pebbles"), np.random.default_rng(3).random((64, 64, 3), dtype=np.float32)):
        ex = ex if ex.ndim == 3 else ex[..., None]
        s = staircase_scores(ex, ex)
        assert s["exemplar_stub_share"] >= STRAIGHT
        assert s["staircase_ratio"] == -1.0


def test_phase_warning_says_what_keeps_the_period():
    # Cuts out of phase come from a --block or --patch off the period or --no-period (a fill);
    # Efros-Leung has neither, and graph cut keeps the period.
    s = {"structure_content": 0.8, "exemplar_std": 0.2, "self_similarity": 1.0, "phase_jog_share": 0.9}
    flags = D.flags_from_scores(s)
    assert "--no-period" in D.warning_lines(flags, s, method="pixel-fast")[0]
    assert "--method graphcut" in D.warning_lines(flags, s, method="efros-leung")[0]
