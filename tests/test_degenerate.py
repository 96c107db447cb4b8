"""Degenerate but valid input through the API of every method: a sensible result or
a clear ValueError, never a crash or a hang (every case is tiny, so bounded in time)."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

import synth
from texcore.arrays import as_image
from texcore.params import ClampWarning, TexsynthWarning

# Small settings per method, so each case runs in well under a second.
FAST = {
    "efros-leung": {"window": 5},
    "pixel-fast": {},
    "quilting": {"block": 8},
    "graphcut": {"patch": 8, "blend": "none"},  # unblended: every pixel an exact copy
}
METHODS = list(FAST)


def run(method, ex, size=(12, 12), **extra):
    return synth.synthesize(ex, size, method=method, seed=0, **{**FAST[method], **extra})


def assert_valid(result, ex, size):
    img = result.image
    ex_f, was_2d = as_image(ex)
    assert img.dtype == np.float32
    assert img.shape[:2] == tuple(size)
    assert (img.ndim == 2) == was_2d
    assert np.isfinite(img).all() and img.min() >= 0 and img.max() <= 1
    src = result.source
    assert src.shape == (*size, 2) and src.dtype == np.int32
    ok = src[..., 0] >= 0
    assert ok.all(), "default settings must copy every pixel"
    assert src[..., 0].max() < ex_f.shape[0] and src[..., 1].max() < ex_f.shape[1]
    np.testing.assert_array_equal(img.reshape(*size, -1), ex_f[src[..., 0], src[..., 1]])


def valid_or_value_error(method, ex, size=(12, 12), **extra):
    """Run; a ValueError must say what is wrong, and every warning must be one of
    the project's, each clamp recorded in the diagnostics (the one rule)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = run(method, ex, size, **extra)
        except ValueError as exc:
            assert str(exc), "a ValueError must say what is wrong"
            return None
    assert all(issubclass(w.category, TexsynthWarning) for w in caught), [str(w.message) for w in caught]
    clamps = [w.message.name for w in caught if issubclass(w.category, ClampWarning)]
    assert sorted(clamps) == sorted(result.diagnostics["clamped"])
    assert_valid(result, ex, size)
    return result


rng = np.random.default_rng(0)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("shape", [(1, 1), (2, 2), (1, 16), (16, 1), (3, 3, 3)])
def test_tiny_exemplars(method, shape):
    ex = rng.random(shape).astype(np.float32)
    valid_or_value_error(method, ex)


@pytest.mark.parametrize("method", METHODS)
def test_window_or_patch_as_large_as_exemplar(method):
    ex = rng.random((6, 6, 3)).astype(np.float32)
    big = {"efros-leung": {"window": 7}, "pixel-fast": {"window": 7},
           "quilting": {"block": 6}, "graphcut": {"patch": 6}}[method]
    valid_or_value_error(method, ex, **big)
    larger = {k: v * 3 + (1 if k == "window" else 0) for k, v in big.items()}
    valid_or_value_error(method, ex, **larger)


@pytest.mark.parametrize("method", METHODS)
def test_output_smaller_than_a_patch(method):
    ex = rng.random((16, 16, 3)).astype(np.float32)
    for size in [(1, 1), (3, 5)]:
        res = valid_or_value_error(method, ex, size)
        assert res is not None, "a small output is a valid request"


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("size", [(1, 24), (24, 1), (1, 1)])
def test_a_one_pixel_strip_from_a_large_exemplar_is_judged_without_error(method, size):
    # From a 256 px exemplar the detectors judge at half size: a 1 px strip has no window at that
    # scale, and OpenCV's resize refused its empty size (an internal error on the command line).
    ex = np.random.default_rng(0).random((256, 256, 3), dtype=np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TexsynthWarning)
        res = run(method, ex, size)
    assert_valid(res, ex, size)
    assert "failure_scores" in res.diagnostics


@pytest.mark.parametrize("method", METHODS)
def test_constant_image_gives_constant_output(method):
    ex = np.full((16, 16, 3), 0.25, np.float32)
    res = run(method, ex, (20, 20))
    assert np.all(res.image == np.float32(0.25))


@pytest.mark.parametrize("method", METHODS)
def test_gray_rgba_and_integer_inputs(method):
    gray = rng.random((16, 16)).astype(np.float32)
    assert_valid(run(method, gray), gray, (12, 12))
    rgba = rng.random((16, 16, 4)).astype(np.float32)
    rgba[:8, :, 3] = 0.0  # a transparent region
    res = run(method, rgba)
    assert res.image.shape == (12, 12, 4)
    assert_valid(res, rgba, (12, 12))
    u16 = rng.integers(0, 65536, (16, 16, 3), dtype=np.uint16)
    assert_valid(run(method, u16), u16, (12, 12))
    u8 = rng.integers(0, 256, (32, 32, 3), dtype=np.uint8)
    view = u8[::2, ::-2]  # non-contiguous, negative strides
    assert_valid(run(method, view), view, (12, 12))


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_is_a_value_error(method, bad):
    ex = rng.random((16, 16, 3)).astype(np.float32)
    ex[3, 4, 1] = bad
    with pytest.raises(ValueError, match="NaN or infinity"):
        run(method, ex)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("size", [0, (0, 5), (5, -1), (2.5, 3), "12x12"])
def test_bad_sizes_are_value_errors(method, size):
    ex = rng.random((16, 16, 3)).astype(np.float32)
    with pytest.raises(ValueError):
        run(method, ex, size)


@pytest.mark.parametrize("method", METHODS)
def test_memory_guard_names_size_and_memory(method, monkeypatch):
    # 16 GiB free, whatever the machine: a 30000x30000 output needs more.
    monkeypatch.setattr("texcore.memory.available_memory", lambda: 16 << 30)
    ex = rng.random((16, 16, 3)).astype(np.float32)
    with pytest.raises(ValueError, match=r"GiB"):
        run(method, ex, (30000, 30000))


def test_empty_and_wrong_dimensions():
    for bad in [np.zeros((0, 5, 3)), np.zeros((5,)), np.zeros((2, 2, 2, 2)), np.array([["a"]])]:
        with pytest.raises(ValueError):
            synth.synthesize(bad, 8, method="quilting")


def test_ambiguous_integer_types_are_refused():
    # An int64 array divided by its dtype's maximum would silently become black.
    with pytest.raises(ValueError, match="uint8 or uint16"):
        synth.synthesize(np.full((16, 16), 200).tolist(), 8, method="quilting")
    with pytest.raises(ValueError, match="uint8 or uint16"):
        synth.synthesize(np.full((16, 16), 200, np.int32), 8, method="graphcut")
