"""Graph cut's whole-exemplar copies spread over a large exemplar (issue 24)."""
import numpy as np
from conftest import copied_exactly, rand_ex, sample

import synth.methods.graphcut.core as gc_module
import synth.methods.graphcut.wholepatch as wp
from synth.methods.graphcut.core import _Canvas
from synth.methods.graphcut.core import graphcut
from synth.steps.seams import seam_costs_from_source


def _fill(h=40, w=36, claim=(10, 8)):
    cv = _Canvas(rand_ex((h, w, 3), seed=1), 64, 64, False, True)
    return wp.WholePatchFill(cv, claim, (4, 4), k=0.1, sigma2=0.08, match=True,
                             rng=np.random.default_rng(0), spread=True)


def test_least_used_keeps_boxes_within_the_slack_of_the_least_used():
    f = _fill()
    h, w = f.uses.shape
    f.uses[:] = np.random.default_rng(2).integers(0, 3, (h, w))
    # A window 18 x 16 with the claim at (4, 4) less its covered first two rows: the claimed
    # pixels' box is rows 6-13 of the window, columns 4-11.
    claim = np.zeros((18, 16), bool)
    claim[6:14, 4:12] = True
    pad = (4, 4, 4, 4)
    ny, nx = h + pad[0] + pad[1] - 18 + 1, w + pad[2] + pad[3] - 16 + 1
    ok = np.ones((ny, nx), bool)
    ok[0] = False
    got = f._least_used(claim, pad, ok)
    mean = np.full((ny, nx), np.nan)
    for i in range(ny):
        for j in range(nx):
            y0, x0 = i - pad[0] + 6, j - pad[2] + 4
            if 0 <= y0 <= h - 8 and 0 <= x0 <= w - 8:
                mean[i, j] = f.uses[y0:y0 + 8, x0:x0 + 8].mean()
    inside = ok & ~np.isnan(mean)
    least = mean[inside].min()
    np.testing.assert_array_equal(got[inside], mean[inside] <= least + wp.REUSE_SLACK + 1e-9)
    assert not got[~ok].any() and got[inside].any()


def test_counts_follow_the_output_provenance(monkeypatch, no_detector):
    # Every output pixel is counted once, at the exemplar pixel it was copied from.
    monkeypatch.setattr(gc_module, "SPREAD_MIN_SIDE", 1)
    seen = {}
    run = wp.WholePatchFill.run

    def spy(self, backend, bar=None):
        n = run(self, backend, bar)
        seen["uses"], seen["src"] = self.uses.copy(), self.cv.src.copy()
        return n

    monkeypatch.setattr(wp.WholePatchFill, "run", spy)
    ex = np.kron(sample("pebbles"), np.ones((2, 2, 1), np.float32))  # 192 px: whole-exemplar patches
    graphcut(ex, 200, refine=0, seed=1)
    want = np.zeros(ex.shape[:2], np.float32)
    np.add.at(want, (seen["src"][..., 0].ravel(), seen["src"][..., 1].ravel()), 1)
    np.testing.assert_array_equal(seen["uses"], want)


def test_spread_uses_more_of_the_exemplar_and_only_changes_large_exemplars(monkeypatch, no_detector):
    ex = np.kron(sample("pebbles"), np.ones((2, 2, 1), np.float32))
    ref = graphcut(ex, 224, tileable=True, refine=0, blend="none", seed=3)  # below SPREAD_MIN_SIDE: the former bytes

    def coverage(r):
        used = np.zeros(ex.shape[:2], bool)
        used[r.source[..., 0], r.source[..., 1]] = True
        return used.mean()

    monkeypatch.setattr(gc_module, "SPREAD_MIN_SIDE", 1 << 30)
    off = graphcut(ex, 224, tileable=True, refine=0, blend="none", seed=3)
    np.testing.assert_array_equal(off.source, ref.source)
    monkeypatch.setattr(gc_module, "SPREAD_MIN_SIDE", 1)
    on = graphcut(ex, 224, tileable=True, refine=0, blend="none", seed=3)
    again = graphcut(ex, 224, tileable=True, refine=0, blend="none", seed=3)
    np.testing.assert_array_equal(on.image, again.image)
    assert (on.source >= 0).all() and copied_exactly(on, ex)
    np.testing.assert_allclose(on.seam_cost, seam_costs_from_source(on.source, ex, tileable=True),
                               rtol=1e-5, atol=1e-6)
    assert coverage(on) > coverage(off)
