"""Stability suite (quick part): the main failure modes reproduced and detected, a
clean case not flagged, and the seed stability of a clean case.

The full sweep, with every failure mode and its detection, is
``benchmarks/stability.py``; docs/failures.md explains the cases.
"""
from __future__ import annotations

import numpy as np
import pytest

import synth
from conftest import ROOT, sample, shared_texture
from synth import metrics
from texsynth.io import read_rgb

MATERIALS = ROOT.parent / "shared" / "materials"


def metal_grid(n=64):
    """A crop of the Nexuiz floor_holes plate (an 8 px grid of bars); skips without ../shared."""
    path = MATERIALS / "floor_holes" / "color.png"
    if not path.exists():
        pytest.skip(f"{path} not available")
    return np.ascontiguousarray(read_rgb(path)[:n, :n])


def raised(result):
    return {k for k, v in result.flags.items() if v}


def run(ex, size, method, seed=0, **params):
    return synth.synthesize(ex, (size, size), method=method, seed=seed, **params)


def test_efros_leung_large_window_locks_into_a_verbatim_copy():
    # A window of 23 on a 48x48 exemplar leaves only the 26x26 centres away from
    # the border as candidates; the growth locks into one copy of that region.
    ex = shared_texture("brick", crop=48)
    r = run(ex, 48, "efros-leung", window=23)
    s = r.diagnostics["failure_scores"]
    assert s["verbatim_share"] > 0.8
    assert "verbatim" in raised(r)


def test_efros_leung_small_window_on_a_checkerboard_grows_garbage():
    # A 5x5 window cannot see a whole 6x6 square, so squares merge into blobs
    # that no exemplar patch explains.
    yy, xx = np.mgrid[0:40, 0:40]
    ex = (((yy // 6) + (xx // 6)) % 2).astype(np.float32)
    r = run(ex, 40, "efros-leung", window=5)
    assert r.diagnostics["failure_scores"]["garbage_ratio"] > 2
    assert "garbage" in raised(r)


def test_graphcut_patch_too_small_on_brick_shows_seams():
    ex = shared_texture("brick", crop=48)
    r = run(ex, 112, "graphcut", patch=6, placement="random")
    assert r.diagnostics["failure_scores"]["seam_ratio"] > 1.5
    assert "seams" in raised(r)
    assert not {"verbatim", "repetition"} & raised(r)


def test_tiny_exemplar_large_output_is_repetition():
    # A 24x24 exemplar quilted to 128x128 (28x its area): the same blocks tile it.
    ex = np.ascontiguousarray(sample("brick")[:24, :24])
    r = run(ex, 128, "quilting")
    assert r.diagnostics["failure_scores"]["repeated_share"] > 0.5
    assert "repetition" in raised(r)


def _checkerboard(n=48, square=6):
    yy, xx = np.mgrid[0:n, 0:n]
    return (((yy // square) + (xx // square)) % 2).astype(np.float32)


def _near_constant(n=48):
    # Noise of one 8-bit level: no seam or copy of it can be seen.
    rng = np.random.default_rng(0)
    return (0.5 + 0.004 * rng.standard_normal((n, n))).astype(np.float32)


@pytest.mark.parametrize("case", ["leather graphcut", "checkerboard quilting", "near-constant quilting"])
def test_clean_case_is_not_flagged(case):
    if case == "leather graphcut":
        r = run(shared_texture("leather", crop=64), 128, "graphcut")
    elif case == "checkerboard quilting":
        # A periodic exemplar repeats itself: quilting it is a tiling, not a failure.
        r = run(_checkerboard(), 128, "quilting")
    else:
        r = run(_near_constant(), 128, "quilting")
    assert raised(r) == set()


# sqrt of the 99 % quantile of F(2, 9) (scipy.stats.f.ppf(0.99, 2, 9) = 8.02):
# see test_seed_spread_of_a_clean_case.
F_2_9_99 = 2.83


def test_seed_spread_of_a_clean_case():
    """Over 3 seeds a clean case is never flagged and its coherence barely moves.

    The bound on the spread comes from the output itself (batch means): the
    coherence of the whole output is the mean of its four quadrants', which are
    close to independent samples when a quadrant (64x64) is larger than the
    pieces the method copies. Then the standard error of one run's coherence
    is SE = s_q / 2 (s_q: the standard deviation of the quadrant means), and
    different seeds are independent runs with that same standard deviation.
    The sample variance of 3 seeds (2 degrees of freedom) over the pooled
    quadrant estimate (3 seeds x 3 = 9 degrees of freedom) then follows
    F(2, 9), so std_seeds <= sqrt(F_0.99(2, 9)) x SE = 2.83 SE fails by chance
    with probability 1 %. For this case SE is about 1-2 % of the mean, so the
    bound also says the spread is a few percent of the mean at most.
    """
    ex = shared_texture("leather", crop=64)
    side, h = 128, 64
    whole, quad_var, flagged = [], [], 0
    for seed in range(3):
        r = run(ex, side, "graphcut", seed=seed)
        flagged += any(r.flags.values())
        whole.append(metrics.patch_coherence(r.image, ex)["mean"])
        q = [metrics.patch_coherence(r.image[i:i + h, j:j + h], ex)["mean"]
             for i in (0, h) for j in (0, h)]
        quad_var.append(np.var(q, ddof=1))
    whole = np.array(whole)
    se = np.sqrt(np.mean(quad_var)) / 2
    assert flagged == 0
    assert whole.mean() > 0
    assert whole.std(ddof=1) <= F_2_9_99 * se
    assert se / whole.mean() < 0.05


def test_quilting_with_blocks_under_one_period_breaks_a_metal_grid():
    # Without the period lock (period=False) blocks smaller than one period break the grid;
    # with it (the default) every block keeps the grid's phase, whatever its size.
    ex = metal_grid()
    broken = run(ex, 192, "quilting", block=6, period=False)
    kept = run(ex, 192, "quilting", block=6)
    good = run(ex, 192, "quilting", period=False)
    assert "structure" in raised(broken)
    assert raised(good) == set() and raised(kept) == set()
    tail = {k: r.diagnostics["failure_scores"]["structure_tail"] for k, r in
            (("broken", broken), ("kept", kept), ("good", good))}
    assert tail["broken"] > max(tail["good"], tail["kept"])


def test_pixel_fast_breaking_the_bars_of_a_metal_grid_is_flagged():
    broken = run(metal_grid(), 192, "pixel-fast", period=False)
    assert "structure" in raised(broken)
    kept = run(metal_grid(), 192, "pixel-fast")  # the period lock keeps the bars whole
    assert kept.diagnostics["lattice"] is not None and raised(kept) == set()


@pytest.mark.parametrize("method", ["graphcut", "quilting"])
def test_white_noise_copies_are_invisible(method):
    # Graph cut and quilting continue copies of noise (verbatim share near 0.5
    # or above), but a copy of white noise cannot be recognised.
    ex = np.random.default_rng(7).random((64, 64), dtype=np.float32)
    r = run(ex, 192, method)
    assert raised(r) == set()


def test_pixel_fast_turning_the_blue_squares_wavy_is_flagged_structure():
    # Pixel-fast rebuilds the squares' straight edges as staircases along its cut
    # lines (benchmarks/stability.py, squares-pf); graph cut keeps them straight
    # (cut and smeared squares: seams, squares-gc). The squares' own edges are
    # straight runs (stub share about 0.02).
    ex = shared_texture("bluesquares", crop=64)
    pf, gc = run(ex, 256, "pixel-fast"), run(ex, 256, "graphcut")
    sp, sg = pf.diagnostics["failure_scores"], gc.diagnostics["failure_scores"]
    from synth.detect.staircases import staircase_scores

    itself = staircase_scores(ex, ex)["staircase_ratio"]
    assert sp["staircase_ratio"] > 1 > sg["staircase_ratio"]
    assert sp["staircase_ratio"] > 2 * max(sg["staircase_ratio"], itself)
    assert "structure" in raised(pf)
    assert "structure" not in raised(gc)
