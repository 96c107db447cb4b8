"""Surfaces: round trips, seams, poles, tangents, normals, and the lecture's closed forms."""
from __future__ import annotations

import numpy as np
import pytest

from mapping import cylinder, plane, sphere, surface

SURFACES = {"plane": plane, "cylinder": cylinder, "sphere": sphere}
RNG = np.random.default_rng(1234)


def _uv_grid(lo=1e-3, hi=1 - 1e-3, n=101):
    u, v = np.meshgrid(np.linspace(lo, hi, n), np.linspace(lo, hi, n))
    return u, v


def _points_on(name, n=5000):
    if name == "plane":
        return np.concatenate([RNG.uniform(-0.5, 1.5, (n, 2)), np.zeros((n, 1))], axis=1)
    if name == "cylinder":
        a = RNG.uniform(0, 2 * np.pi, n)
        return np.stack([np.cos(a), np.sin(a), RNG.uniform(0, 1, n)], axis=1)
    p = RNG.normal(size=(n, 3))
    return p / np.linalg.norm(p, axis=1, keepdims=True)


@pytest.mark.parametrize("name", list(SURFACES))
def test_inverse_of_forward_round_trip(name):
    mod = SURFACES[name]
    u, v = _uv_grid()
    u2, v2 = mod.inverse(mod.forward(u, v))
    assert u2.shape == u.shape and u2.dtype == np.float64
    assert np.max(np.abs(u2 - u)) < 1e-9
    assert np.max(np.abs(v2 - v)) < 1e-9


@pytest.mark.parametrize("name", list(SURFACES))
def test_forward_of_inverse_round_trip(name):
    mod = SURFACES[name]
    p = _points_on(name)
    if name == "sphere":  # away from the poles, where u is arbitrary
        p = p[np.abs(p[:, 2]) < 1 - 1e-6]
    q = mod.forward(*mod.inverse(p))
    assert np.max(np.abs(q - p)) < 1e-9


def test_sphere_round_trip_holds_near_poles_too():
    # atan2(z, rho) keeps full precision where asin(z) would lose half the digits.
    v = np.array([1e-7, 1e-5, 1 - 1e-5, 1 - 1e-7])
    u = np.full_like(v, 0.3)
    u2, v2 = sphere.inverse(sphere.forward(u, v))
    assert np.max(np.abs(v2 - v)) < 1e-12
    assert np.max(np.abs(u2 - u)) < 1e-9


@pytest.mark.parametrize("mod", [cylinder, sphere])
def test_seam_is_u_zero_and_u_in_half_open_interval(mod):
    z = 0.0 if mod is sphere else 0.5
    u, _ = mod.inverse(np.array([[1.0, 0.0, z], [1.0, -0.0, z], [1.0, -1e-300, z]]))
    assert np.all(u == 0.0) and not np.any(np.signbit(u))
    # forward(1, v) is the seam point: maps back to 0, never to 1.
    u1, _ = mod.inverse(mod.forward(np.array([1.0, 0.0]), np.array([0.5, 0.5])))
    assert np.all(u1 == 0.0)
    uu, _ = mod.inverse(_points_on("cylinder" if mod is cylinder else "sphere", 20000))
    assert uu.min() >= 0.0 and uu.max() < 1.0
    # Just below the seam u stays just below 1 (continuity from the inside).
    ub, _ = mod.inverse(mod.forward(1 - 1e-9, 0.5))
    assert abs(float(ub) - (1 - 1e-9)) < 1e-12


def test_poles_and_axis_defined():
    u, v = sphere.inverse(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [-0.0, 0.0, 2.0]]))
    assert u.tolist() == [0.0, 0.0, 0.0]
    assert v.tolist() == [1.0, 0.0, 1.0]
    u, v = cylinder.inverse(np.array([[0.0, 0.0, 0.25], [-0.0, -0.0, 0.5]]))
    assert u.tolist() == [0.0, 0.0] and v.tolist() == [0.25, 0.5]
    # The poles are reached at v = 0 and v = 1 for every u.
    p = sphere.forward(np.linspace(0, 1, 7), np.ones(7))
    assert np.allclose(p, [0, 0, 1], atol=1e-15)


def test_sphere_latitude_covers_once():
    v = np.linspace(0, 1, 1001)
    z = sphere.forward(np.zeros_like(v), v)[:, 2]
    assert np.all(np.diff(z) > 0)  # monotonic: each latitude once
    assert z[0] == -1.0 and z[-1] == 1.0
    # the lecture's z = sin(2 pi v) visits z = 0.5 twice for v in [0, 1/2]
    lz = np.sin(2 * np.pi * v)
    assert np.sum(np.diff(np.sign(lz - 0.5)) != 0) == 2


@pytest.mark.parametrize("name", list(SURFACES))
def test_tangents_match_finite_differences(name):
    mod = SURFACES[name]
    u, v = _uv_grid(0.02, 0.98, 23)
    pu, pv = mod.tangents(u, v)
    h = 1e-6
    fu = (mod.forward(u + h, v) - mod.forward(u - h, v)) / (2 * h)
    fv = (mod.forward(u, v + h) - mod.forward(u, v - h)) / (2 * h)
    assert pu.shape == u.shape + (3,)
    assert np.max(np.abs(pu - fu)) < 1e-6
    assert np.max(np.abs(pv - fv)) < 1e-6


@pytest.mark.parametrize("name", list(SURFACES))
def test_normal_unit_outward_and_cross_of_tangents(name):
    mod = SURFACES[name]
    u, v = _uv_grid(0.02, 0.98, 23)
    n = mod.normal(u, v)
    assert np.allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-12)
    pu, pv = mod.tangents(u, v)
    c = np.cross(pu, pv)
    c /= np.linalg.norm(c, axis=-1, keepdims=True)
    assert np.max(np.abs(c - n)) < 1e-12
    p = mod.forward(u, v)
    if name == "plane":
        assert np.all(n[..., 2] == 1.0)
    else:
        radial = p.copy()
        if name == "cylinder":
            radial[..., 2] = 0
        assert np.all(np.sum(n * radial, axis=-1) > 0)


def test_broadcasting_and_scalars():
    for mod in SURFACES.values():
        p = mod.forward(0.25, np.linspace(0.1, 0.9, 5)[:, None] * np.ones((1, 3)))
        assert p.shape == (5, 3, 3)
        assert mod.forward(0.1, 0.2).shape == (3,)
        u, v = mod.inverse(p)
        assert u.shape == (5, 3)
    with pytest.raises(ValueError):
        sphere.inverse(np.zeros((4, 2)))


def test_surface_lookup():
    assert surface("cylinder") is cylinder
    with pytest.raises(ValueError):
        surface("torus")


# ---------------------------------------------------------------- the lecture's closed forms

def test_cylinder_lecture_inverse_is_half_angle_tangent_not_the_inverse():
    u = np.linspace(0.001, 0.999, 2001)
    p = cylinder.forward(u, 0.5)
    lu, lv = cylinder.lecture_inverse(p)
    assert np.allclose(lv, 0.5)
    x, y = p[:, 0], p[:, 1]
    # What it is: tan(psi / 2) = x / (1 + |y|), psi the angle from the nearer y half-axis.
    psi = np.arctan2(x, np.abs(y))
    assert np.max(np.abs(lu - np.tan(psi / 2))) < 1e-12
    assert np.max(np.abs(lu - x / (1 + np.abs(y)))) < 1e-12
    # Range [-1, 1], 2-to-1 (mirror in y), and far from the true u.
    assert lu.min() >= -1 - 1e-12 and lu.max() <= 1 + 1e-12
    lu_m, _ = cylinder.lecture_inverse(p * [1, -1, 1])
    assert np.allclose(lu_m, lu)
    err = np.max(np.abs(lu - u))
    assert err > 0.9  # measured: about 1.0 (at u = 0.5 the formula says -1)
    # It is the inverse of the rational parameterisation x = 2t/(1+t^2), y = (1-t^2)/(1+t^2).
    t = np.linspace(-1, 1, 101)
    q = np.stack([2 * t / (1 + t * t), (1 - t * t) / (1 + t * t), np.zeros_like(t)], axis=1)
    assert np.max(np.abs(cylinder.lecture_inverse(q)[0] - t)) < 1e-12
    # Defined (limit 0) on the y axis where the formula is 0/0.
    assert cylinder.lecture_inverse([0.0, 1.0, 0.0])[0] == 0.0


def test_sphere_lecture_inverse_is_stereographic_not_the_inverse():
    u, v = _uv_grid(0.01, 0.99, 61)
    p = sphere.forward(u, v)
    lu, lv = sphere.lecture_inverse(p)
    # What it is: (x, y) / (1 + |z|), the stereographic projection from the opposite pole.
    s = p[..., :2] / (1 + np.abs(p[..., 2:3]))
    # The literal formula loses digits near the poles (1 - sqrt(1 - r^2) cancels)
    # and near the equator (1 - r^2 recovers |z| only to about eps / |z|).
    away = np.abs(p[..., 2]) < 0.99
    assert np.max(np.abs(lu - s[..., 0])[away]) < 1e-7
    assert np.max(np.abs(lv - s[..., 1])[away]) < 1e-7
    mid = away & (np.abs(p[..., 2]) > 0.1)
    assert np.max(np.abs(lu - s[..., 0])[mid]) < 1e-13
    # 2-to-1: both hemispheres land on the same unit disc.
    m = sphere.lecture_inverse(p * [1, 1, -1])
    assert np.allclose(m[0], lu) and np.allclose(m[1], lv)
    assert np.max(lu ** 2 + lv ** 2) <= 1 + 1e-12
    # Far from inverting forward.
    assert max(np.max(np.abs(lu - u)), np.max(np.abs(lv - v))) > 0.9
    # The literal form loses digits near the pole; the stable form does not.
    q = np.array([1e-7, 0.0, np.sqrt(1 - 1e-14)])
    lit = sphere.lecture_inverse(q)[0]
    assert abs(lit - 1e-7 / (1 + q[2])) / (0.5e-7) > 1e-4
    assert sphere.lecture_inverse([0.0, 0.0, 1.0]) == (0.0, 0.0)


def test_stereographic_projection_round_trip_and_conformal():
    p = _points_on("sphere", 4000)
    u, v, hem = sphere.stereographic_inverse(p)
    assert u.min() >= 0 and u.max() <= 1 and v.min() >= 0 and v.max() <= 1
    q = sphere.stereographic_forward(u, v, hem)
    assert np.max(np.abs(q - p)) < 1e-12
    # Conformal: the Jacobian's two columns are orthogonal and of equal length.
    uu, vv = np.meshgrid(np.linspace(0.2, 0.8, 9), np.linspace(0.2, 0.8, 9))
    h = 1e-6
    ju = (sphere.stereographic_forward(uu + h, vv) - sphere.stereographic_forward(uu - h, vv)) / (2 * h)
    jv = (sphere.stereographic_forward(uu, vv + h) - sphere.stereographic_forward(uu, vv - h)) / (2 * h)
    assert np.max(np.abs(np.sum(ju * jv, -1))) < 1e-6
    assert np.allclose(np.linalg.norm(ju, axis=-1), np.linalg.norm(jv, axis=-1), rtol=1e-6)
