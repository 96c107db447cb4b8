"""Production sizes: banded passes give the full-size results, memory per output pixel is bounded,
the progress bar advances in small steps."""
from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

import synth
import synth.steps.bands as bands
from synth.steps import blend as _blend
from synth import metrics
from conftest import patchy_source
from synth.steps.seams import copy_breaks, seam_costs_from_source




@pytest.fixture
def tiny_bands(monkeypatch):
    """Bands of one to three rows, so every band boundary case is crossed."""
    monkeypatch.setattr(bands, "BAND_PIXELS", 23)


@pytest.mark.parametrize("tileable", [False, True])
def test_banded_passes_equal_full_passes(tiny_bands, tileable):
    ex = np.random.default_rng(1).random((9, 11, 3), dtype=np.float32)
    src = patchy_source(17, 10, 9, 11, 2).astype(np.int32)
    for fn, out, kw in ((seam_costs_from_source, np.empty((17, 10, 2), np.float32), {"exemplar": ex}),
                        (copy_breaks, np.empty((17, 10, 2), bool), {})):
        got = bands.banded(fn, src, tileable=tileable, out=out, **kw)
        assert np.array_equal(got, fn(src, tileable=tileable, **kw))  # bit for bit


@pytest.mark.parametrize("tileable", [False, True])
def test_banded_seam_divergence_is_bit_identical(tiny_bands, tileable):
    ex = np.random.default_rng(3).random((9, 11, 2), dtype=np.float32)
    src = patchy_source(15, 8, 9, 11, 4).astype(np.int32)
    valid = np.random.default_rng(5).random((9, 11)) > 0.2
    for v in (None, valid):
        want = _blend._divergence(*_blend.seam_residuals(src, ex, tileable=tileable, valid=v))
        got = _blend._seam_divergence(src, ex, tileable=tileable, valid=v, channels=[0, 1])
        assert np.array_equal(got, want)


@pytest.mark.parametrize("tileable", [False, True])
def test_banded_metrics_match_one_band(monkeypatch, tileable):
    ex = np.random.default_rng(6).random((9, 11), dtype=np.float32)
    src = patchy_source(14, 9, 9, 11, 7, invalid=True).astype(np.int32)
    monkeypatch.setattr(bands, "BAND_PIXELS", 1 << 30)
    sv = metrics.seam_visibility(src, ex, tileable=tileable)
    labels, sizes, off = metrics.copy_components(src, ex.shape, exemplar_tileable=tileable)
    monkeypatch.setattr(bands, "BAND_PIXELS", 23)
    sv2 = metrics.seam_visibility(src, ex, tileable=tileable)
    assert sv2["seam_edges"] == sv["seam_edges"] > 0
    # Per-band float64 sums of float32 costs: equal up to summation order.
    assert sv2["ratio"] == pytest.approx(sv["ratio"], rel=1e-12)
    l2, s2, o2 = metrics.copy_components(src, ex.shape, exemplar_tileable=tileable)
    assert np.array_equal(l2, labels) and np.array_equal(s2, sizes) and np.array_equal(o2, off)
    assert metrics.copy_components(src, ex.shape, offsets=False)[2] is None


def test_band_size_does_not_change_graphcut_output(monkeypatch):
    """Bands of a few rows and one band for the whole output give the same bytes
    (the blend, the seam costs and the detectors all run banded)."""
    import skimage.data

    ex = skimage.data.gravel()[:48, :48].astype(np.float32) / 255
    ex = np.clip(np.kron(ex, np.ones((2, 2), np.float32)), 0, 1)  # soft: the Poisson blend runs
    kw = dict(seed=4, tileable=True, blend="poisson")
    monkeypatch.setattr(bands, "BAND_PIXELS", 1 << 30)
    a = synth.graphcut(ex, 160, **kw)
    monkeypatch.setattr(bands, "BAND_PIXELS", 300)
    b = synth.graphcut(ex, 160, **kw)
    assert a.diagnostics["blended_pixels"] > 0
    assert np.array_equal(a.image, b.image) and np.array_equal(a.source, b.source)
    assert np.array_equal(a.seam_cost, b.seam_cost)
    assert a.flags == b.flags


@pytest.mark.parametrize("channels", [1, pytest.param(3, marks=pytest.mark.slow)])
def test_graphcut_peak_memory_per_output_pixel(channels):
    """Peak traced memory of a whole graph cut (placements, refinement, blend,
    detectors) stays under the production bound of 150 B per output pixel.

    What is full size and alive at once is the canvas (image 4C, provenance 8,
    coverage 1, seam costs 8 bytes per pixel), the blended image and its
    provenance (4C + 8) and the correction (4C), or at the end the copy labels
    and their keys (16): under 60 + 12C bytes per pixel. Everything else is a
    band of ``BAND_PIXELS`` rows, a window of the exemplar's size or the
    detectors' sampled patches (one 1536 x 4096 float32 ranking product, 25 MB):
    a fixed amount, at this size (0.56 Mpx, a 128 px exemplar) about 45-75
    bytes per output pixel; 150 leaves room for them and fails on any
    full-size temporary of 16 bytes per pixel or more that comes back per channel.
    """
    import skimage.data

    ex = skimage.data.gravel()[:64, :64].astype(np.float32) / 255
    ex = np.clip(np.kron(ex, np.ones((2, 2), np.float32)), 0, 1)
    if channels == 3:
        ex = np.ascontiguousarray(np.stack([ex, ex[::-1], ex[:, ::-1]], -1))
    n = 752
    synth.graphcut(ex[:40, :40], 64, seed=0)  # imports and caches outside the measurement
    tracemalloc.start()
    try:
        r = synth.graphcut(ex, n, seed=1, tileable=True, blend="poisson")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert r.diagnostics["blended_pixels"] > 0  # the blend's arrays were part of the peak
    assert peak / n**2 <= 150


def test_progress_advances_in_small_steps(monkeypatch):
    """The whole-exemplar fill advances the bar by the pixels each placement
    takes (at most a claim), so it moves from the first placement on."""
    import synth.methods.graphcut.core as gc

    steps = []

    class Bar:
        def __init__(self, total, desc, enabled):
            self.total, self.n = total, 0

        def update(self, k):
            steps.append(k)
            self.n += k

        def close(self):
            steps.append(("close", self.n, self.total))

        def set_postfix_str(self, s, refresh=True):
            pass

    monkeypatch.setattr(gc, "progress_bar", Bar)
    ex = np.random.default_rng(0).random((60, 60), dtype=np.float32)
    n = 240
    gc.graphcut(ex, n, seed=0, progress=True, refine=1)
    closed = steps.pop()
    assert closed[0] == "close" and closed[1] == closed[2]  # the bar ends full
    claim = round(60 / 3) ** 2
    fill = steps[:len(steps)]
    assert max(fill) <= max(claim, 1) and len(fill) >= n * n // claim
