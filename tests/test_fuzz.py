"""Fuzzing: random and mutated bytes to the loader, random parameters to each method.
Only clean errors (ImageFileError / ValueError) or valid outputs are allowed."""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import synth
from texcore.params import TexsynthWarning
from texsynth.io import ImageFileError, read_image

PNG = (Path(__file__).resolve().parents[1] / "samples" / "brick.png").read_bytes()
FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _load(tmp_path, data, name):
    p = tmp_path / name
    p.write_bytes(data)
    try:
        img = read_image(p)
    except ImageFileError as exc:
        assert str(exc)
        return
    assert img.dtype == np.float32 and img.size > 0
    assert np.isfinite(img).all() and img.min() >= 0 and img.max() <= 1


@FUZZ
@given(data=st.binary(max_size=2000), ext=st.sampled_from([".png", ".jpg", ".bmp", ".tif"]))
def test_random_bytes(tmp_path, data, ext):
    _load(tmp_path, data, "f" + ext)


@FUZZ
@given(edits=st.lists(st.tuples(st.integers(0, len(PNG) - 1), st.integers(0, 255)), min_size=1, max_size=8),
       cut=st.integers(8, len(PNG)))
def test_mutated_png(tmp_path, edits, cut):
    data = bytearray(PNG)
    for pos, val in edits:
        data[pos] = val
    _load(tmp_path, bytes(data[:cut]), "m.png")


EX = np.random.default_rng(5).random((12, 12, 3)).astype(np.float32)
PARAMS = {
    "efros-leung": st.fixed_dictionaries({"window": st.integers(-3, 15), "err_threshold": st.floats(-1, 2),
                                          "max_err_threshold": st.floats(-1, 2)}),
    "pixel-fast": st.fixed_dictionaries({"window": st.integers(-3, 15), "candidates": st.integers(-1, 8)}),
    "quilting": st.fixed_dictionaries({"block": st.integers(-2, 20), "tolerance": st.floats(-1, 2)}),
    "graphcut": st.fixed_dictionaries({"patch": st.integers(-2, 20), "k": st.floats(-1, 2),
                                       "placement": st.sampled_from(["random", "entire", "subpatch", "bogus"])}),
}


@settings(max_examples=15, deadline=None)
@given(method=st.sampled_from(list(PARAMS)), data=st.data(),
       h=st.integers(-1, 14), w=st.integers(-1, 14), seed=st.integers(0, 2**31),
       tileable=st.booleans())
def test_random_parameters(method, data, h, w, seed, tileable):
    params = data.draw(PARAMS[method])
    try:
        with warnings.catch_warnings():
            # Windows and blocks larger than the 12x12 exemplar are clamped with a warning.
            warnings.simplefilter("ignore", TexsynthWarning)
            res = synth.synthesize(EX, (h, w), method=method, seed=seed, tileable=tileable, **params)
    except ValueError as exc:
        assert str(exc)
        return
    assert res.image.shape == (h, w, 3)
    assert np.isfinite(res.image).all()
    src = res.source
    np.testing.assert_array_equal(res.image, EX[src[..., 0], src[..., 1]])
