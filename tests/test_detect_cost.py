"""The detectors' cheaper passes give what their definitions give: seam costs at the copy breaks
only, the breaks from shifted slices, and copy labels from int32 keys."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from synth import metrics
from conftest import patchy_source
from synth.steps.seams import copy_breaks, seam_costs_from_source




def _breaks_by_roll(src, tileable):
    """copy_breaks' definition: the rolled neighbour's source is not this source plus the step."""
    src = src.astype(np.int64)
    out = np.zeros(src.shape[:2] + (2,), bool)
    for axis, (dy, dx) in enumerate(((0, 1), (1, 0))):
        t = np.roll(src, shift=(-dy, -dx), axis=(0, 1))
        out[..., axis] = (t[..., 0] - src[..., 0] != dy) | (t[..., 1] - src[..., 1] != dx)
    if not tileable:
        out[:, -1, 0] = False
        out[-1, :, 1] = False
    return out


def _costs_everywhere(src, ex, tileable, ex_tileable, img):
    """Kwatra's M (or M_vis with ``img``) at every edge, then zero off the breaks."""
    h, w = ex.shape[:2]
    src = src.astype(np.int64)
    out = np.zeros(src.shape[:2] + (2,), np.float32)

    def look(r, c):
        return ex[r % h, c % w] if ex_tileable else ex[np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)]

    for axis, (dy, dx) in enumerate(((0, 1), (1, 0))):
        t = np.roll(src, shift=(-dy, -dx), axis=(0, 1))
        a_s, b_t = look(src[..., 0], src[..., 1]), look(t[..., 0], t[..., 1])
        a_t, b_s = look(src[..., 0] + dy, src[..., 1] + dx), look(t[..., 0] - dy, t[..., 1] - dx)
        if img is None:
            cost = np.linalg.norm(a_s - b_s, axis=-1) + np.linalg.norm(a_t - b_t, axis=-1)
        else:
            step = np.roll(img, shift=(-dy, -dx), axis=(0, 1)) - img
            cost = np.linalg.norm(step - (a_t - a_s), axis=-1) + np.linalg.norm(step - (b_t - b_s), axis=-1)
        out[..., axis] = cost
    out[~_breaks_by_roll(src, tileable)] = 0.0
    return out


@pytest.mark.parametrize("dtype", [np.int16, np.int32, np.int64, np.uint8])
@pytest.mark.parametrize("shape", [(13, 9), (1, 7), (7, 1), (1, 1)])
def test_copy_breaks_match_their_definition(dtype, shape):
    src = patchy_source(*shape, 5, 6, 0, rects=10, max_side=7).astype(dtype)
    for tileable in (False, True):
        assert np.array_equal(copy_breaks(src, tileable=tileable), _breaks_by_roll(src, tileable))


@pytest.mark.parametrize("tileable", [False, True])
@pytest.mark.parametrize("ex_tileable", [False, True])
@pytest.mark.parametrize("blended", [False, True])
def test_seam_costs_at_the_breaks_equal_the_costs_everywhere(tileable, ex_tileable, blended):
    rng = np.random.default_rng(1)
    ex = rng.random((7, 8, 3), dtype=np.float32)
    src = patchy_source(19, 15, 7, 8, 2, rects=10, max_side=7).astype(np.int32)
    src[3, 4] = (-1, 9)  # shifted lookups off the exemplar: clamped or wrapped
    img = rng.random((19, 15, 3), dtype=np.float32) if blended else None
    got = seam_costs_from_source(src, ex, tileable=tileable, exemplar_tileable=ex_tileable, image=img)
    assert np.array_equal(got, _costs_everywhere(src, ex, tileable, ex_tileable, img))  # bit for bit
    assert (got[..., 0] > 0).sum() > 5 and (got[..., 1] > 0).sum() > 5


def test_copy_labels_are_the_regions_of_one_offset():
    """Each label is one 4-connected region of one offset, whatever the key's integer type."""
    h, w = 6, 5
    src = patchy_source(23, 17, h, w, 3, rects=10, max_side=7)
    src[5, 5] = (-1, -1)  # no source
    labels, sizes, off = metrics.copy_components(src, (h, w))
    assert labels[5, 5] == 0 and sizes[0] == 1
    n = 0
    for o in np.unique(off.reshape(-1, 2), axis=0):
        mask = (off == o).all(-1) & (labels > 0)
        regions, k = ndimage.label(mask)  # 4-connected
        for r in range(1, k + 1):
            values = np.unique(labels[regions == r])
            assert values.size == 1  # one region, one label
        n += k
    assert n == labels.max() == sizes.size - 1
