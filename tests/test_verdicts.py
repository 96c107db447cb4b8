"""The flags at production sizes (issue 23): the cases benchmarks/bench_verdicts.py calibrated them on.

The clean 1024 photo syntheses take minutes on the shared 2-core machine, so they are
``slow`` tests, run with ``TEXSYNTH_SLOW=1`` (or ``-m slow``); the rest is cheap (no synthesis).
"""
from __future__ import annotations

import os

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter
from skimage import data

import synth
from synth import detect as D
from synth.result import SynthesisResult

slow = pytest.mark.skipif(not os.environ.get("TEXSYNTH_SLOW"), reason="slow: set TEXSYNTH_SLOW=1")


def _photo(name: str) -> np.ndarray:
    return getattr(data, name)().astype(np.float32) / 255


def _smoke(n: int = 256, seed: int = 5) -> np.ndarray:
    """Soft red masses (blurred noise at three scales), as in benchmarks/verdict_cases.py."""
    rng = np.random.default_rng(seed)
    f = sum(gaussian_filter(rng.standard_normal((n, n)), s, mode="wrap") * s for s in (4, 10, 24))
    a = 1 / (1 + np.exp(-1.6 * (f - f.mean()) / f.std()))
    return np.dstack([0.1 + 0.8 * a, 0.08 + 0.25 * a ** 2, 0.1 + 0.1 * a]).clip(0, 1).astype(np.float32)


def _blocks(ex: np.ndarray, side: int, block: int, seed: int = 0) -> SynthesisResult:
    """Random exemplar blocks side by side, no overlap and no cut: straight block edges."""
    rng = np.random.default_rng(seed)
    h, w = ex.shape[:2]
    img = np.zeros((side, side) + ex.shape[2:], np.float32)
    src = np.zeros((side, side, 2), np.int32)
    for y in range(0, side, block):
        for x in range(0, side, block):
            sy, sx = int(rng.integers(0, h - block + 1)), int(rng.integers(0, w - block + 1))
            img[y:y + block, x:x + block] = ex[sy:sy + block, sx:sx + block]
            src[y:y + block, x:x + block] = np.stack(np.mgrid[sy:sy + block, sx:sx + block], -1)
    return SynthesisResult(img, src, "blocks")


def _repeat(ex: np.ndarray, n: int) -> SynthesisResult:
    h, w = ex.shape[:2]
    yy, xx = np.mgrid[0:n * h, 0:n * w]
    img = np.tile(ex, (n, n) + (1,) * (ex.ndim - 2))
    return SynthesisResult(img, np.stack([yy % h, xx % w], -1).astype(np.int32), "tile")


@pytest.mark.parametrize("block", [64, 128])
def test_straight_block_edges_in_soft_content_raise_seams(block):
    ex = _smoke()
    flags = D.detect_failures(_blocks(ex, 1024, block), ex)
    assert flags["seams"], flags


@pytest.mark.parametrize("photo", ["brick", "grass"])
def test_a_4x4_repeat_of_a_512_exemplar_at_2048_raises_repetition(photo):
    # The brick photo's content is little recognisable (0.14), so its copies counted as large
    # only above 1.15 exemplars: a 4x4 tiling was never a lattice (synth.detect.visibility.LATTICE_SHARE).
    ex = _photo(photo)
    r = _repeat(ex, 4)
    assert r.image.shape[:2] == (2048, 2048)
    flags = D.detect_failures(r, ex)
    assert flags["repetition"], r.diagnostics if hasattr(r, "diagnostics") else flags


def test_a_repeat_of_white_noise_stays_unflagged():
    # The lattice rule is for content a person can recognise: tiled noise reads as noise.
    ex = np.random.default_rng(0).random((128, 128), dtype=np.float32)
    assert not D.detect_failures(_repeat(ex, 4), ex)["repetition"]


def test_a_repeat_of_the_brick_photo_is_a_verbatim_copy():
    # Its recognisability (0.14) under SEEN scales a copy's weight down to 0.7, under the verbatim threshold;
    # a copy of the whole exemplar is still the exemplar, shown unchanged (synth.detect.WHOLE_COPY).
    ex = _photo("brick")
    s = D.failure_scores(_repeat(ex, 2), ex)
    assert D.visibility.LATTICE_SEEN <= s["recognisability"] < D.visibility.SEEN, s["recognisability"]
    assert s["verbatim_visible"] <= D.THRESHOLDS["verbatim"] and s["verbatim_share"] >= D.WHOLE_COPY, s
    assert D.flags_from_scores(s)["verbatim"]


def test_a_repeat_of_white_noise_is_no_verbatim_copy():
    ex = np.random.default_rng(0).random((128, 128), dtype=np.float32)
    assert not D.detect_failures(_repeat(ex, 4), ex)["verbatim"]


def test_foreign_content_in_the_exemplar_colours_raises_garbage():
    # Gravel with grass's grey levels matches grass's small patches as well as grass's own halves do
    # (garbage_ratio under 1): only its organisation, round stones against blades, tells it apart.
    from skimage.exposure import match_histograms

    ex = _photo("grass")
    gravel = match_histograms(_photo("gravel"), ex).astype(np.float32)
    s = D.failure_scores(SynthesisResult(gravel, None, "foreign"), ex)
    assert s["garbage_ratio"] < D.THRESHOLDS["garbage"] and s["appearance_ratio"] > D.APPEARANCE, s
    assert D.flags_from_scores(s)["garbage"]
    # The exemplar's own quadrants, shuffled (straight block edges, but grass): no garbage.
    shuffled = np.block([[ex[256:, 256:], ex[256:, :256]], [ex[:256, 256:], ex[:256, :256]]])
    s = D.failure_scores(SynthesisResult(shuffled, None, "blocks"), ex)
    assert s["appearance_ratio"] < 1.0 and not D.flags_from_scores(s)["garbage"], s


@slow
@pytest.mark.slow
@pytest.mark.parametrize("photo", ["grass", "gravel"])
@pytest.mark.parametrize("method", ["graphcut", "quilting", "pixel-fast"])
def test_a_clean_photo_synthesis_at_1024_raises_no_flag(photo, method):
    ex = _photo(photo)
    r = synth.synthesize(ex, (1024, 1024), method=method, seed=1)
    assert not any(r.flags.values()), {k: v for k, v in r.flags.items() if v}


@pytest.mark.parametrize(("tail_s4", "flagged"), [(0.99, False), (1.02, True)])
def test_the_coarse_tail_counts_only_when_the_coarsest_scale_fits_worse(tail_s4, flagged):
    """A clean period-kept wall (stone_blocks 1024t) reaches the tail at 2 px only (1.39-1.43,
    4 px 0.98-0.99); the calibration failures the tail catches are over 1 at the coarsest."""
    scores = {"exemplar_std": 0.2, "structure_content": 1.0, "structure_tail": 1.43,
              "structure_tail_s2": 1.43, "structure_tail_s4": tail_s4}
    assert D.flags_from_scores(scores)["structure"] is flagged


@pytest.mark.parametrize(("width", "flagged"), [(4.36, False), (5.57, True), (-1.0, True)])
def test_the_coarse_tail_is_not_judged_for_an_exemplar_of_fine_elements(width, flagged):
    """A clean pixel-fast output of a fine crack network (ground1 1024t, correlation width 4.36 px) reaches
    the tail at both scales; the calibration failures the tail catches have elements 5.57 px or wider.
    A width of -1 (none measured) leaves the tail judged."""
    scores = {"exemplar_std": 0.2, "structure_content": 1.0, "structure_tail": 1.39,
              "structure_tail_s2": 1.39, "structure_tail_s4": 1.23, "correlation_width": width}
    assert D.flags_from_scores(scores)["structure"] is flagged


def test_the_coarse_tail_is_judged_for_a_periodic_exemplar_of_fine_elements():
    """A small lattice (an 8 px grid, correlation width 3.6 px) broken along a few seams shows in the tail only."""
    scores = {"exemplar_std": 0.2, "structure_content": 1.0, "structure_tail": 1.73, "structure_tail_s2": 1.2,
              "structure_tail_s4": 1.73, "correlation_width": 3.61, "self_similarity": 0.055}
    assert D.flags_from_scores(scores)["structure"]
    assert not D.flags_from_scores(dict(scores, self_similarity=0.45))["structure"]
