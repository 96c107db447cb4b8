"""The seams detector on blended outputs: Kwatra's M generalised to the final image (synth.steps.seams)."""
import cv2
import numpy as np
import pytest
from conftest import sample

import synth
from synth.steps.blend import blend_seams
from synth.detect import THRESHOLDS, failure_scores, flags_from_scores
from synth.metrics import seam_visibility
from synth.result import SynthesisResult
from synth.steps.seams import seam_costs_from_source


@pytest.mark.parametrize("method, kw", [
    ("graphcut", {"blend": "none"}),
    ("graphcut", {"blend": "none", "tileable": True}),
    ("quilting", {}),
    ("pixel-fast", {}),
    ("efros-leung", {"window": 7}),
])
def test_visible_cost_is_kwatras_on_unblended_outputs(method, kw):
    ex = sample("pebbles")[:48, :48] if method == "efros-leung" else sample("pebbles")
    size = 40 if method == "efros-leung" else 120
    r = synth.synthesize(ex, size, method=method, seed=3, **kw)
    assert (r.source >= 0).all()
    assert np.array_equal(r.image, ex[r.source[..., 0], r.source[..., 1]])  # copies: O = A, B
    tileable = bool(r.params.get("tileable", False))
    m = seam_costs_from_source(r.source, ex, tileable=tileable)
    assert m.any()
    # ||(B(t) - A(s)) - (A(t) - A(s))|| is ||B(t) - A(t)|| up to float32 rounding
    # of the differences (values in [0, 1]: a few ulps of 1).
    np.testing.assert_allclose(seam_costs_from_source(r.source, ex, tileable=tileable, image=r.image),
                               m, rtol=0, atol=1e-6)
    a = seam_visibility(r.source, ex, tileable=tileable)
    b = seam_visibility(r.source, ex, tileable=tileable, image=r.image)
    assert b["seam_edges"] == a["seam_edges"]
    assert b["ratio"] == pytest.approx(a["ratio"], rel=1e-5)


def stripes_of_copies(ex, size, shift, width):
    """Provenance of vertical strips of ``width`` columns, alternately copy 0 and copy ``shift`` rows down."""
    yy, xx = np.mgrid[0:size, 0:size]
    src = np.stack([yy, xx], -1).astype(np.int32)
    odd = (xx // width) % 2 == 1
    src[..., 0] = np.where(odd, yy + shift, yy)
    return src


def judged(img, src, ex):
    r = SynthesisResult(img, src, "test")
    scores = failure_scores(r, ex, blended=True)
    return scores, flags_from_scores(scores)


def test_blend_of_copies_differing_by_a_smooth_offset_is_not_flagged():
    # Detail periodic in rows (period 16) on a ramp: copies 16 rows apart have
    # the same detail and differ by the ramp's rise over 16 rows, a constant.
    rng = np.random.default_rng(0)
    detail = cv2.GaussianBlur(np.tile(rng.random((16, 96), dtype=np.float32), (8, 1)), (0, 0), 1.0)[16:112]
    ex = (0.3 * (detail - detail.mean()) / detail.std() * 0.1 + 0.2
          + np.linspace(0, 0.6, 96, dtype=np.float32)[:, None])
    ex = np.clip(ex, 0, 1).astype(np.float32)
    src = stripes_of_copies(ex, 64, 16, 16)
    cut = ex[src[..., 0], src[..., 1]]
    before, flags_cut = judged(cut, src, ex)
    assert flags_cut["seams"]  # the offset steps along every seam
    out, _, n = blend_seams(cut[..., None], src, ex[..., None], scale=8.0)
    assert n > 0
    after, flags_blend = judged(out[..., 0], src, ex)
    assert after["seam_edges"] == before["seam_edges"]  # the cut's seams, located from its provenance
    assert not flags_blend["seams"] and after["seam_ratio"] < 0.5 * before["seam_ratio"]


def test_blend_of_unrelated_copies_stays_flagged():
    # Pebbles cut between unrelated places: the mismatch is pebble edges that
    # end at the seam, detail the blend leaves alone (measured: 3.2 -> 1.6).
    ex = sample("pebbles")
    src = stripes_of_copies(ex, 64, 27, 16)
    src[..., 1] = np.where((np.mgrid[0:64, 0:64][1] // 16) % 2 == 1, src[..., 1] + 23, src[..., 1])
    cut = ex[src[..., 0], src[..., 1]]
    before, flags_cut = judged(cut, src, ex)
    out, _, n = blend_seams(cut, src, ex, scale=8.0)
    after, flags_blend = judged(out, src, ex)
    assert n > 0 and flags_cut["seams"] and flags_blend["seams"]
    assert THRESHOLDS["seams"] < after["seam_ratio"] < before["seam_ratio"]
