"""Content-matched quality (issue 23): an output that deletes rare content must lose, not win."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from synth.metrics import class_matched_quality, content_classes, patch_coherence


def _grey_with_rare_discs(n: int = 128, seed: int = 3):
    """A soft grey ground (two halves side by side) with ~4% of orange, grainy discs, and the ground alone."""
    rng = np.random.default_rng(seed)
    g = gaussian_filter(rng.standard_normal((n, 2 * n)), 2)
    g = 0.4 + 0.08 * g / g.std()
    ground = np.dstack([g, g, g]).astype(np.float32)
    yy, xx = np.mgrid[0:n, 0:2 * n]
    discs = np.zeros((n, 2 * n), bool)
    for _ in range(20):
        cy, cx, r = rng.integers(0, n), rng.integers(0, 2 * n), rng.integers(4, 8)
        discs |= (yy - cy) ** 2 + (xx - cx) ** 2 < r * r
    grain = rng.random((n, 2 * n)).astype(np.float32)
    rare = np.dstack([0.8 + 0.2 * grain, 0.35 + 0.3 * grain, 0.1 * grain]).astype(np.float32)
    img = np.where(discs[..., None], rare, ground)
    return img[:, :n], img[:, n:], ground[:, n:], discs


def test_deleting_the_rare_class_loses_on_class_matched_coherence():
    ex, other_half, deleted, discs = _grey_with_rare_discs()
    assert 0.01 < discs.mean() < 0.1
    keep = class_matched_quality(other_half, ex, max_queries=2048)
    gone = class_matched_quality(deleted, ex, max_queries=2048)
    # Plain coherence rewards leaving out the hard, rare content ...
    assert patch_coherence(deleted, ex, max_queries=2048)["mean"] < patch_coherence(
        other_half, ex, max_queries=2048)["mean"]
    # ... the class-matched score charges the missing share its completeness.
    assert gone["coherence_matched"] > 1.1 * keep["coherence_matched"]
    assert gone["completeness_matched"] > keep["completeness_matched"]
    rare = int(np.argmin(keep["exemplar_shares"]))
    assert gone["share_ratio"][rare] < 0.1 and 0.67 < keep["share_ratio"][rare] < 1.5
    assert gone["coherence"][rare] is None  # no output patch of that class: unknown, not 0


def test_classes_are_deterministic_and_the_exemplar_matches_itself():
    ex, *_ = _grey_with_rare_discs(64)
    a, b = content_classes(ex, k=3, seed=0), content_classes(ex, k=3, seed=0)
    assert np.array_equal(a, b) and a.shape == (3, 4)
    q = class_matched_quality(ex, ex, k=3)
    assert q["coherence_matched"] == 0.0 and q["completeness_matched"] == 0.0
    assert q["share_ratio"] == [1.0, 1.0, 1.0]
    assert sum(q["exemplar_shares"]) == pytest.approx(1.0)


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_a_bad_class_count_is_an_error(bad):
    ex, *_ = _grey_with_rare_discs(32)
    with pytest.raises(ValueError, match="k must be"):
        class_matched_quality(ex, ex, k=bad)
