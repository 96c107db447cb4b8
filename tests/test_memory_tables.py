"""Memory from large exemplars (issue 24): the same numbers with fewer copies, and float16 tables."""
from __future__ import annotations

import numpy as np
import pytest

from synth import pixel_fast
from synth.methods.pixel_fast import levels, search
from synth.methods.pixel_fast.appearance import neighbourhoods, projected_neighbourhoods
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
    # A float16 table: the float32 projections, rounded once (a relative 2**-11).
    _, _, _, feat16 = projected_neighbourhoods(img, window, 6, dtype=np.float16, chunk=64)
    assert feat16.dtype == np.float16
    assert np.allclose(feat16.astype(np.float32), want, rtol=2**-10, atol=1e-4)


def test_half_tables_rule():
    # A 1024 px exemplar at 1024 and 2048 (tables 128 MiB), 512 and 400 px at 1024.
    assert levels._half_tables(1024, 1024, 1024, 1024) and levels._half_tables(1024, 1024, 2048, 2048)
    assert levels._half_tables(512, 512, 1024, 1024) and levels._half_tables(400, 400, 1024, 1024)
    # Small tables, or small beside the output, stay float32 (the same bytes as before).
    assert not levels._half_tables(300, 300, 1024, 1024) and not levels._half_tables(128, 128, 512, 512)
    assert not levels._half_tables(512, 512, 2048, 2048) and not levels._half_tables(1024, 1024, 4096, 4096)


def test_float16_tables_copy_exactly_and_match_as_well(monkeypatch):
    import cv2

    rng = np.random.default_rng(3)
    # A smooth random texture (blurred noise), so neighbourhoods are matchable.
    ex = cv2.GaussianBlur(rng.random((64, 64, 3), dtype=np.float32), (0, 0), 1.5)
    ex = (ex - ex.min()) / (ex.max() - ex.min())
    monkeypatch.setattr(search, "_EXHAUSTIVE_PAIRS", 0)  # a half level never runs the full search
    ref = pixel_fast(ex, 96, seed=1)
    dtypes = []
    init = levels._Level.__init__

    def spy(self, *args, **kwargs):
        init(self, *args, **kwargs)
        dtypes.append((self.feat.dtype, self.flat.dtype))
        # The features are the projections of the stored (rounded) vectors, which
        # the output's neighbourhoods are gathered from, rounded once more.
        vec = self.flat.astype(np.float32).reshape(self.h, self.w, -1)
        want = neighbourhoods(vec, self.window) @ self.axes - self.mu_proj
        assert np.allclose(self.feat.astype(np.float32), want, rtol=2**-10, atol=1e-4)

    monkeypatch.setattr(levels._Level, "__init__", spy)
    monkeypatch.setattr(levels, "_HALF_MIN", 0)
    monkeypatch.setattr(levels, "_HALF_TABLES", 0)
    half = pixel_fast(ex, 96, seed=1)
    # Both the projected features and the compared vectors in float16 (issue 24:
    # 64 of 128 bytes per exemplar pixel fewer).
    assert dtypes and all(d == (np.float16, np.float16) for d in dtypes)
    ys, xs = half.source[..., 0], half.source[..., 1]
    assert np.array_equal(half.image, ex[ys, xs])
    # float16 rounding (a relative 2**-11) changes near-ties only: the match error
    # stays within 10 % of the float32 tables' with the same search.
    assert half.diagnostics["match_error"] <= 1.1 * ref.diagnostics["match_error"]
