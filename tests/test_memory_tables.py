"""Memory from large exemplars (issue 24): the same numbers with fewer copies, and int8 tables."""
from __future__ import annotations

import numpy as np
import pytest

from synth import pixel_fast
from synth.methods.pixel_fast import core, levels, search
from synth.methods.pixel_fast.appearance import neighbourhoods, projected_neighbourhoods
from synth.methods.pixel_fast.codes import Codes, quantized
from synth.steps.period import autocorrelation
from texcore.arrays import as_image


def _autocorrelation_whole(gray):
    """The whole-array formula the strips replace (fftshift and crop of the linear one)."""
    g = np.asarray(gray, np.float64)
    g = g - g.mean()
    h, w = g.shape
    s = (2 * h, 2 * w)
    F = np.fft.rfft2(g, s)
    full = np.fft.irfft2(np.conj(F) * F, s)
    dy = np.arange(-(h // 2), h - h // 2)
    dx = np.arange(-(w // 2), w - w // 2)
    a = full[np.ix_(dy % s[0], dx % s[1])]
    a /= np.maximum(np.outer(h - np.abs(dy), w - np.abs(dx)), 1).astype(np.float64)
    return a / a[h // 2, w // 2]


@pytest.mark.parametrize("shape", [(150, 70), (64, 200), (9, 5)])
def test_autocorrelation_in_strips_is_the_whole_array_transform_bit_for_bit(shape):
    g = np.random.default_rng(1).random(shape)
    assert np.array_equal(autocorrelation(g), _autocorrelation_whole(g))


def test_as_image_returns_a_read_only_view_of_a_float32_image_in_range():
    img = np.random.default_rng(0).random((6, 5, 3), dtype=np.float32)
    out, _ = as_image(img)
    assert np.shares_memory(out, img) and not out.flags.writeable
    assert img.flags.writeable  # the caller's array keeps its own flag
    with pytest.raises(ValueError):
        out[0, 0, 0] = 0.5
    # Values within the tolerance outside [0, 1] are still clipped, into a copy.
    img[0, 0, 0] = -1e-7
    out, _ = as_image(img)
    assert not np.shares_memory(out, img) and out[0, 0, 0] == 0.0 and out.flags.writeable
    # Converted input is a fresh, writable array.
    out, _ = as_image((img.clip(0, 1) * 255).astype(np.uint8))
    assert out.flags.writeable


@pytest.mark.parametrize("shape,window", [((23, 31, 4), 7), ((4, 9, 2), 5)])
def test_projected_neighbourhoods_from_strips_are_the_mirrored_windows(shape, window):
    img = np.random.default_rng(2).random(shape, dtype=np.float32)
    mu, axes, _, feat = projected_neighbourhoods(img, window, 6, chunk=64)
    want = neighbourhoods(img, window) @ axes - mu @ axes
    assert np.allclose(feat, want, atol=1e-5)
    # Int8 codes: the float32 projections, each within half a step of its column
    # (the scale is twice the sample's largest magnitude, so nothing clips here).
    _, _, _, codes = projected_neighbourhoods(img, window, 6, dtype=np.int8, chunk=64)
    assert isinstance(codes, Codes) and codes.q.dtype == np.int8
    err = np.abs(codes.rows(np.arange(len(codes))) - want)
    assert (err <= codes.scale / 2 + 1e-6).all()
    # From an int8 image with a scale per channel: the projections of the decoded values.
    q = quantized(img)
    _, axes_q, _, feat_q = projected_neighbourhoods(q.q.reshape(img.shape), window, 6, scale=q.scale, chunk=64)
    dec = q.rows(np.arange(len(q))).reshape(img.shape)
    mu_d, axes_d, _, feat_d = projected_neighbourhoods(dec, window, 6, chunk=64)
    assert np.allclose(feat_q, feat_d, atol=1e-5) and np.allclose(axes_q, axes_d, atol=1e-6)


def test_int8_features_of_a_period_the_even_sample_aliases_do_not_clip():
    # 8 px stripes, 256 px wide: the PCA's even sample (every 8th pixel) sees one phase,
    # whose projections are zero on some axes; the codes' scales come from pixels drawn at
    # random, so every pixel's features stay within half a step.
    img = np.tile(((np.arange(256) % 8) < 4).astype(np.float32)[None, :, None], (256, 1, 1))
    img += np.float32(0.1) * (np.arange(256) % 3 == 0)[:, None, None]
    mu, axes, _, codes = projected_neighbourhoods(img, 7, 12, dtype=np.int8)
    n = img.shape[0] * img.shape[1]
    want = np.concatenate([neighbourhoods(img, 7, np.arange(i, min(i + 8192, n))) @ axes
                           for i in range(0, n, 8192)]) - mu @ axes
    err = np.abs(codes.rows(np.arange(n)) - want)
    assert (err <= codes.scale / 2 + 1e-6).all()


def test_quantized_keeps_every_value_within_half_a_step():
    a = np.random.default_rng(4).normal(size=(1000, 5)).astype(np.float32) * np.array([1, 10, 0.1, 3, 0], np.float32)
    c = quantized(a, chunk=128)
    back = c.rows(np.arange(1000))
    assert c.q.dtype == np.int8 and np.abs(c.q).max() <= 127
    assert (np.abs(back - a) <= c.scale / 2 + 1e-7).all()
    # The largest magnitude of each (nonzero) column is a code of +-127: the whole range is used.
    assert (np.abs(c.q[:, :4]).max(axis=0) == 127).all() and (back[:, 4] == 0).all()
    assert np.array_equal(c.rows(np.array([[3, 4], [5, 6]]), dims=2), back[[[3, 4], [5, 6]], :2])


def test_compact_tables_rule():
    # A 1024 px exemplar at 1024 and 2048 (tables 128 MiB), 512 and 400 px at 1024.
    assert levels._compact_tables(1024, 1024, 1024, 1024) and levels._compact_tables(1024, 1024, 2048, 2048)
    assert levels._compact_tables(512, 512, 1024, 1024) and levels._compact_tables(400, 400, 1024, 1024)
    # Small tables, or small beside the output, stay float32 (the same bytes as before).
    assert not levels._compact_tables(300, 300, 1024, 1024) and not levels._compact_tables(128, 128, 512, 512)
    assert not levels._compact_tables(512, 512, 2048, 2048) and not levels._compact_tables(1024, 1024, 4096, 4096)


def test_int8_tables_copy_exactly_and_match_as_well(monkeypatch):
    import cv2

    rng = np.random.default_rng(3)
    # A smooth random texture (blurred noise), so neighbourhoods are matchable.
    ex = cv2.GaussianBlur(rng.random((64, 64, 3), dtype=np.float32), (0, 0), 1.5)
    ex = (ex - ex.min()) / (ex.max() - ex.min())
    monkeypatch.setattr(search, "_EXHAUSTIVE_PAIRS", 0)  # a compact level never runs the full search
    ref = pixel_fast(ex, 96, seed=1)
    kinds = []
    init = levels._Level.__init__

    def spy(self, *args, **kwargs):
        init(self, *args, **kwargs)
        kinds.append((type(self.feat), type(self.flat), self.set_norm))
        # The features are the projections of the decoded vectors, which the
        # output's neighbourhoods are gathered from, within half a step of each
        # column's codes.
        vec = self.flat.rows(np.arange(len(self.flat))).reshape(self.h, self.w, -1)
        want = neighbourhoods(vec, self.window) @ self.axes - self.mu_proj
        err = np.abs(self.feat.rows(np.arange(len(self.feat))) - want)
        assert (err <= self.feat.scale / 2 + 1e-5).all()

    monkeypatch.setattr(levels._Level, "__init__", spy)
    monkeypatch.setattr(levels, "_COMPACT_MIN", 0)
    monkeypatch.setattr(levels, "_COMPACT_TABLES", 0)
    small = pixel_fast(ex, 96, seed=1)
    # Both the projected features and the compared vectors as int8 codes, and no
    # stored norms (issue 24: 32 of 128 bytes per exemplar pixel).
    assert kinds and all(k == (Codes, Codes, None) for k in kinds)
    ys, xs = small.source[..., 0], small.source[..., 1]
    assert np.array_equal(small.image, ex[ys, xs])
    # The codes' rounding changes near-ties only: the match error stays within
    # 10 % of the float32 tables' with the same search.
    assert small.diagnostics["match_error"] <= 1.1 * ref.diagnostics["match_error"]


def test_upsampling_draws_its_moves_in_bands_as_one_call_would():
    # 600 columns: bands of 109 rows (64k pixels), so three bands and a short one.
    S = np.random.default_rng(0).integers(0, 40, size=(160, 300, 2)).astype(np.int32)
    oh, ow, jitter = 319, 600, 0.3
    rng = np.random.default_rng(9)
    got = core._upsampled(S, oh, ow, 80, 80, jitter, rng)
    # The formula with every draw in one call (the float64 plane and the int64 moves whole).
    ref_rng = np.random.default_rng(9)
    up = np.repeat(np.repeat(S, 2, axis=0), 2, axis=1)[:oh, :ow] * 2
    up[..., 0] += (np.arange(oh) % 2)[:, None]
    up[..., 1] += (np.arange(ow) % 2)[None, :]
    moved = ref_rng.random((oh, ow)) < jitter
    up = up + ref_rng.integers(-1, 2, size=(oh, ow, 2)) * moved[..., None]
    assert np.array_equal(got, np.clip(up, 0, 79))
    assert rng.random() == ref_rng.random()  # the stream is left where one call leaves it
