"""Issue 23's recall rules of ``structure``: a washed-out output (fine detail blurred away) and cuts out of a
periodic exemplar's phase. One failing and one clean small case each."""
from __future__ import annotations

import cv2
import numpy as np

from synth import detect as D
from synth.result import SynthesisResult


def _result(ex, src, **params):
    img = np.ascontiguousarray(ex[src[..., 0], src[..., 1]])
    return SynthesisResult(img, src.astype(np.int32), "test", params=params)


def _grain(n=96, seed=0):
    """Soft blobs with fine grain on them (the calibration half's smoke, in small)."""
    rng = np.random.default_rng(seed)
    blobs = cv2.GaussianBlur(rng.random((n, n), dtype=np.float32), (0, 0), 4)
    blobs = (blobs - blobs.min()) / np.ptp(blobs)
    grain = 0.15 * rng.random((n, n), dtype=np.float32)
    return np.dstack([0.7 * blobs + grain, 0.4 * blobs + grain, 0.2 + 0.2 * blobs]).clip(0, 1).astype(np.float32)


def _copies(ex, out, block, seed=1):
    """Blocks copied whole from random exemplar positions (no cut optimisation: a stand-in synthesis)."""
    rng = np.random.default_rng(seed)
    h, w = ex.shape[:2]
    yy, xx = np.mgrid[0:out, 0:out]
    oy = rng.integers(0, h - block + 1, (out // block + 1, out // block + 1))
    ox = rng.integers(0, w - block + 1, (out // block + 1, out // block + 1))
    return np.stack([oy[yy // block, xx // block] + yy % block, ox[yy // block, xx // block] + xx % block], -1)


def test_a_blurred_output_is_flagged_structure_and_the_same_output_unblurred_is_not():
    ex = _grain()
    clean = _result(ex, _copies(ex, 160, 48))
    s_clean = D.failure_scores(clean, ex)
    # Copies of the exemplar's own pixels keep its grain (the ratio's definition: 1).
    assert 0.9 < s_clean["fine_contrast"] < 1.1
    assert not D._washed(s_clean)
    blurred = SynthesisResult(cv2.GaussianBlur(clean.image, (0, 0), 3), clean.source, "test")
    s_blur = D.failure_scores(blurred, ex)
    assert s_blur["fine_contrast"] < D.FINE_CONTRAST
    assert D.flags_from_scores(s_blur)["structure"]
    assert D._structure_kind(s_blur) == "structure_blurred"
    assert "blurred" in D.explain_flags({"structure": True}, s_blur)
    # Washed out is a loss, not foreign content: the appearance rule of garbage stays off.
    assert not D._foreign(dict(s_blur, appearance_ratio=10.0))


def _checker(n=64, cell=8):
    yy, xx = np.mgrid[0:n, 0:n]
    g = 0.3 + 0.4 * ((yy // cell + xx // cell) % 2)
    return np.dstack([g, g, g]).astype(np.float32)


def _periodic_copies(ex, out, block, shift):
    """Whole-exemplar blocks; ``shift`` px sideways every other block column (0: every cut in phase)."""
    h, w = ex.shape[:2]
    yy, xx = np.mgrid[0:out, 0:out]
    jog = shift * ((xx // block) % 2)
    return np.stack([yy % h, (xx % block + jog) % w], -1)


def test_cuts_out_of_a_periodic_exemplars_phase_are_flagged_structure_and_in_phase_cuts_are_not():
    ex = _checker()  # 64 px, period 16 both ways
    kept = D.failure_scores(_result(ex, _periodic_copies(ex, 128, 32, 0)), ex)
    assert kept["self_similarity"] < D.PERIODIC
    assert kept["phase_jog_share"] == 0.0 and kept["phase_cut_edges"] > 0
    assert not D.flags_from_scores(kept)["structure"]
    jogged = D.failure_scores(_result(ex, _periodic_copies(ex, 128, 32, 8)), ex)
    # Half a period sideways at the three block columns' cuts (3 x 128 edges; the checkerboard inverts there);
    # the row wrap at 64 (128 edges) is a whole period: 384 of 512.
    assert jogged["phase_jog_share"] == 0.75
    assert D.flags_from_scores(jogged)["structure"]
    # Judged however little coarse content the exemplar has (the trial's 32 px plate: 0.29).
    assert D.flags_from_scores(dict(jogged, structure_content=0.1))["structure"]
    assert D._structure_kind(jogged) == "structure_phase"


def test_phase_is_not_judged_for_an_exemplar_that_is_not_periodic():
    ex = _grain()
    s = D.failure_scores(_result(ex, _copies(ex, 128, 32)), ex)
    assert s["self_similarity"] >= D.PERIODIC and s["phase_jog_share"] == -1.0


def test_a_fine_grid_shifted_a_pixel_is_no_foreign_content():
    # An 8 px grid of holes aliases at the half-resolution scale differently at each phase of its
    # 2 px blocks: a copy of the exemplar shifted by a pixel moved its histograms 9-14x its
    # halves' difference (garbage for floor_holes' own copies at 512 tileable). The yardstick
    # spans the exemplar's own phases now: about 1.
    from synth.detect.appearance import appearance_scores

    yy, xx = np.mgrid[0:256, 0:256]
    rng = np.random.default_rng(0)
    ex = np.where((yy % 8 - 3.5) ** 2 + (xx % 8 - 3.5) ** 2 < 6, 0.15, 0.6) + 0.02 * rng.random((256, 256))
    ex = ex.astype(np.float32)[..., None]
    tiled = np.tile(ex, (2, 2, 1))
    for shift in ((1, 0), (0, 1), (1, 1), (3, 5)):
        assert appearance_scores(np.roll(tiled, shift, (0, 1)), ex)["appearance_ratio"] < 0.8 * D.APPEARANCE
    # Content organised otherwise still stands out: diagonal slots (2.1; the rule reads
    # orientation, not pitch: holes on a 12 px pitch score 0.9).
    other = np.where((xx + yy) % 8 < 3, 0.15, 0.6).astype(np.float32)[..., None]
    assert appearance_scores(np.tile(other, (2, 2, 1)), ex)["appearance_ratio"] > D.APPEARANCE
