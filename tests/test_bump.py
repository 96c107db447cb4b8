"""Bump mapping (Blinn 1978) against the exact normal of the displaced surface P + F n.

The reference normal is computed by fine central differences (step 1e-5) of the
displaced surface Q(u, v) = P(u, v) + F(u, v) n(u, v), whose own error is
~1e-9 rad here. Error budget of the bump normal (see render/bump.py):

* plane: Blinn's formula is exact (n_u = n_v = 0), so the only error is the
  central difference of step h for F_u, F_v: |dF| <= h^2 / 6 max|F'''|.
* sphere: the dropped terms F n_u = F P_u, F n_v = F P_v make the exact normal
  n + g / (1 + F) instead of n + g, an angle error of
  atan|g| - atan(|g| / (1 + F)) <= |g| |F| / (1 - |F|), i.e. O(F).
"""
from __future__ import annotations

import numpy as np
import pytest

import mapping.plane as mplane
import mapping.sphere as msph
from render.bump import bump_normals, height_field, height_gradient, luminance, perturb_normal

from conftest import TWO_PI, angle, displaced_normal, raster, wave

def _grid(n=41, lo=0.0, hi=1.0):
    g = np.linspace(lo, hi, n)
    return np.meshgrid(g, g, indexing="ij")


# ------------------------------------------------------------------------ closed forms

def test_perturb_normal_closed_forms():
    n = np.array([0.0, 0.0, 1.0])
    # Slope s in u on the unit-speed plane tilts the normal to (-s, 0, 1).
    for s in (0.1, 1.0, 3.0):
        out = perturb_normal(n, [1.0, 0, 0], [0, 1.0, 0], s, 0.0)
        np.testing.assert_allclose(out, np.array([-s, 0, 1]) / np.hypot(s, 1), atol=1e-15)
    # Stretched parameterisation P = (a u, b v, 0): F_u is per unit u, so the slope is F_u / a.
    a, b, fu, fv = 3.0, 0.5, 0.6, -0.2
    out = perturb_normal(n, [a, 0, 0], [0, b, 0], fu, fv)
    exact = np.array([-fu / a, -fv / b, 1.0])
    np.testing.assert_allclose(out, exact / np.linalg.norm(exact), atol=1e-15)
    # Unit length always, and no change for a flat height field.
    np.testing.assert_allclose(perturb_normal(n, [a, 0, 0], [0, b, 0], 0.0, 0.0), n, atol=0)


def test_perturbation_follows_the_given_normal_when_tangents_are_flipped():
    """P = (u, -v, 0) has P_u x P_v = -z; displacing along +z still tilts the normal correctly."""
    n = np.array([0.0, 0.0, 1.0])
    fu, fv = 0.3, 0.7
    out = perturb_normal(n, [1.0, 0, 0], [0, -1.0, 0], fu, fv)
    # Q = (u, -v, F): Q_u x Q_v turned to +z is (-F_u, F_v, 1).
    exact = np.array([-fu, fv, 1.0])
    np.testing.assert_allclose(out, exact / np.linalg.norm(exact), atol=1e-15)


# ---------------------------------------------------------------------------- plane

def test_plane_bump_matches_displaced_surface_to_the_difference_error():
    u, v = _grid()
    F, Fu, Fv, third = wave(0.01)
    n = mplane.normal(u, v)
    pu, pv = mplane.tangents(u, v)
    exact = displaced_normal(mplane, F, u, v)
    for h in (1e-2, 5e-3, 1e-4):
        got = bump_normals(n, pu, pv, u, v, F, scale=1.0, step=h)
        err = angle(got, exact).max()
        bound = h * h / 6 * third + 1e-8
        assert err <= bound, (h, err, bound)
    # The error really is the O(h^2) of the central difference: halving h quarters it.
    e1 = angle(bump_normals(n, pu, pv, u, v, F, step=1e-2), exact).max()
    e2 = angle(bump_normals(n, pu, pv, u, v, F, step=5e-3), exact).max()
    assert 3.5 < e1 / e2 < 4.5
    # With the exact derivatives the formula is exact on the plane (no neglected terms).
    exact_blinn = perturb_normal(n, pu, pv, Fu(u, v), Fv(u, v))
    assert angle(exact_blinn, exact).max() < 1e-8


# --------------------------------------------------------------------------- sphere

@pytest.mark.parametrize("amp", [0.02, 0.01, 0.005])
def test_sphere_bump_error_is_the_neglected_O_F_term(amp):
    u, v = _grid(61, 0.0, 1.0)
    v = 0.15 + 0.7 * v  # away from the poles, where P_u vanishes
    F, Fu, Fv, third = wave(amp)
    n = msph.normal(u, v)
    pu, pv = msph.tangents(u, v)
    exact = displaced_normal(msph, F, u, v)
    got = bump_normals(n, pu, pv, u, v, F, scale=1.0)  # function: step 1e-4
    err = angle(got, exact)
    # The perturbation g (exact derivatives) and the neglected-term prediction.
    area = np.linalg.norm(np.cross(pu, pv), axis=-1)
    g = (Fu(u, v)[..., None] * np.cross(n, pv) + Fv(u, v)[..., None] * np.cross(pu, n)) / area[..., None]
    gn = np.linalg.norm(g, axis=-1)
    f = F(u, v)
    predicted = np.abs(np.arctan(gn) - np.arctan(gn / (1 + f)))
    h = 1e-4
    fd = h * h / 6 * third / area.min() * TWO_PI  # difference error, generously
    np.testing.assert_allclose(err, predicted, atol=fd + 1e-8)
    bound = gn * np.abs(f) / (1 - np.abs(f)) + fd + 1e-8
    assert (err <= bound).all()
    # The bump itself is much larger than its error: the test is not vacuous.
    tilt = angle(got, n).max()
    assert tilt > 20 * err.max()


def test_sphere_bump_error_scales_like_F_squared():
    """Both g and F scale with the amplitude A, so the angle error goes like A^2 (relative: A)."""
    u, v = _grid(41)
    v = 0.2 + 0.6 * v
    errs = []
    for amp in (0.02, 0.01):
        F = wave(amp)[0]
        n = msph.normal(u, v)
        pu, pv = msph.tangents(u, v)
        errs.append(angle(bump_normals(n, pu, pv, u, v, F), displaced_normal(msph, F, u, v)).max())
    assert 3.5 < errs[0] / errs[1] < 4.5


def test_wrong_normalisation_is_far_off_on_the_sphere():
    """The formula with a unit n but without 1/|P_u x P_v| exaggerates the bumps ~2 pi^2 times."""
    u, v = _grid(31)
    v = 0.2 + 0.6 * v
    F, Fu, Fv, _ = wave(0.005)
    n = msph.normal(u, v)
    pu, pv = msph.tangents(u, v)
    exact = displaced_normal(msph, F, u, v)
    wrong = n + Fu(u, v)[..., None] * np.cross(n, pv) + Fv(u, v)[..., None] * np.cross(pu, n)
    right = perturb_normal(n, pu, pv, Fu(u, v), Fv(u, v))
    assert angle(wrong, exact).max() > 100 * angle(right, exact).max()


# ----------------------------------------------------------------------- image height

def test_image_height_field_derivatives_and_wrap():
    H = W = 128
    base = lambda u, v: 0.5 + 0.4 * np.sin(TWO_PI * u) * np.cos(TWO_PI * v)
    img = raster(base, H, W).astype(np.float32)
    F, step = height_field(img, scale=0.1)
    assert step == pytest.approx((1 / 128, 1 / 128))
    # Points across the whole square, including both sides of the u = 0 and v = 0 seams.
    u = np.concatenate([np.linspace(0, 1, 57), [0.0, 1e-9, 1 - 1e-9, 0.999]])
    v = np.concatenate([np.linspace(0, 1, 57), [0.5, 0.5, 0.5, 0.0]])
    fu, fv = height_gradient(F, u, v, step=step)
    efu = 0.1 * 0.4 * TWO_PI * np.cos(TWO_PI * u) * np.cos(TWO_PI * v)
    efv = -0.1 * 0.4 * TWO_PI * np.sin(TWO_PI * u) * np.sin(TWO_PI * v)
    # Bilinear reconstruction + central difference over two texels: O((2 pi / W)^2) relative.
    tol = 0.1 * 0.4 * TWO_PI * (TWO_PI / W) ** 2
    np.testing.assert_allclose(fu, efu, atol=tol)
    np.testing.assert_allclose(fv, efv, atol=tol)
    # Height values: bilinear error O((2 pi / W)^2) as well.
    np.testing.assert_allclose(F(u, v), 0.1 * base(u, v), atol=0.1 * 0.4 * (TWO_PI / W) ** 2)


def test_image_height_steps_follow_a_non_square_texture():
    """One texel in u is 1/W, in v 1/H: the v slope on a wide image is right."""
    H, W = 16, 64
    img = raster(lambda u, v: 0.2 + 0.6 * (0.5 - 0.5 * np.cos(TWO_PI * v)), H, W)
    F, step = height_field(img.astype(np.float32), scale=1.0)
    assert step == pytest.approx((1 / 64, 1 / 16))
    v = np.linspace(0.2, 0.8, 9)
    fu, fv = height_gradient(F, 0.3 + 0 * v, v, step=step)
    np.testing.assert_allclose(fu, 0.0, atol=1e-5)
    np.testing.assert_allclose(fv, 0.6 * np.pi * np.sin(TWO_PI * v), atol=0.6 * np.pi * (TWO_PI / H) ** 2)


def test_luminance_and_rgb_height():
    rgb = np.zeros((4, 4, 3), np.float32)
    rgb[..., 1] = 1.0
    assert luminance(rgb)[0, 0] == pytest.approx(0.7152)
    gray = np.full((4, 4), 0.25, np.float32)
    np.testing.assert_allclose(luminance(gray), 0.25)
    F, _ = height_field(rgb, scale=2.0)
    assert float(F(np.array(0.3), np.array(0.6))) == pytest.approx(2 * 0.7152, rel=1e-6)
    with pytest.raises(ValueError, match="finite"):
        height_field(gray, scale=np.inf)
    with pytest.raises(ValueError, match="step"):
        height_gradient(F, 0.0, 0.0, step=0.0)


# ----------------------------------------------------------------- bump in the renderer

def test_render_bump_has_no_seam_on_the_sphere():
    """A periodic bump image: shading is as smooth across u = 0 as anywhere else."""
    from render.scene import View, render

    H = W = 64
    img = raster(lambda u, v: 0.5 + 0.5 * np.sin(TWO_PI * 3 * u) * np.sin(TWO_PI * 2 * v), H, W)
    white = np.full((4, 4), 0.8, np.float32)
    view = View(azimuth=0.0, elevation=0.0, distance=3.5, fov=36.0)  # seam down the middle
    out = render(white, "sphere", size=(96, 96), bump=img.astype(np.float32), bump_scale=0.03,
                 view=view, repeat=(1, 1), filter="bilinear")
    # The seam is the centre column boundary (47 | 48); compare its jump with the neighbours'.
    band = out[30:66]
    jumps = np.abs(np.diff(band, axis=1))
    seam = jumps[:, 47].mean()
    others = np.concatenate([jumps[:, 40:46], jumps[:, 49:55]], axis=1).mean()
    assert seam < 2.0 * others + 1e-3
    flat = render(white, "sphere", size=(96, 96), view=view, filter="bilinear")
    assert np.abs(out - flat).max() > 0.05  # the bumps do show
