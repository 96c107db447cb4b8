"""Procedural textures: checkerboard, Perlin noise, fBm, periodic noise, solid textures."""
from __future__ import annotations

import numpy as np
import pytest

from mapping import procedural as P
from mapping import sphere

RNG = np.random.default_rng(99)


def test_checkerboard_values():
    assert P.checkerboard(0.0, 0.0) == 1.0
    assert P.checkerboard(0.126, 0.0) == 0.0  # floor(8 * 0.126) = 1
    assert P.checkerboard(0.126, 0.126) == 1.0
    assert P.checkerboard(0.99, 0.0) == 0.0  # square (7, 0)
    assert P.checkerboard(0.99, 0.99) == 1.0  # square (7, 7)
    u = RNG.random(1000)
    v = RNG.random(1000)
    assert np.array_equal(P.checkerboard(u + 1, v - 2), P.checkerboard(u, v))
    img = P.checkerboard_image(64)
    assert img.shape == (64, 64) and img.dtype == np.float32
    assert img.sum() == 64 * 64 / 2
    # 8 x 8 squares of 8 x 8 pixels; the bottom-left one (u, v near 0) is 1.
    assert np.all(img[-8:, :8] == 1) and np.all(img[-8:, 8:16] == 0)
    assert len(np.flatnonzero(np.diff(img[0]))) == 7
    assert P.checkerboard(0.3, 0.3, n=2) == 1.0 and P.checkerboard(0.6, 0.3, n=2) == 0.0
    with pytest.raises(ValueError):
        P.checkerboard(0, 0, n=0)


@pytest.mark.parametrize("dims", [2, 3])
def test_perlin_zero_at_lattice_points(dims):
    pts = RNG.integers(-300, 300, size=(dims, 500)).astype(np.float64)
    fn = P.perlin2 if dims == 2 else P.perlin3
    for seed in (0, 7):
        assert np.all(fn(*pts, seed=seed) == 0.0)


@pytest.mark.parametrize("dims", [2, 3])
def test_perlin_deterministic_per_seed_and_seeds_differ(dims):
    pts = RNG.uniform(-10, 10, size=(dims, 2000))
    fn = P.perlin2 if dims == 2 else P.perlin3
    a = fn(*pts, seed=3)
    assert np.array_equal(a, fn(*pts, seed=3))
    assert not np.allclose(a, fn(*pts, seed=4))
    assert np.abs(a).max() <= 1.0 + 1e-9
    assert 0.1 < a.std() < 0.5  # not degenerate
    g = np.random.default_rng(5)
    assert np.array_equal(fn(*pts, seed=np.random.default_rng(5)), fn(*pts, seed=g))


@pytest.mark.parametrize("dims", [2, 3])
def test_perlin_continuous_across_cell_borders(dims):
    fn = P.perlin2 if dims == 2 else P.perlin3
    # Points straddling integer lattice planes, and generic points: Lipschitz-like bound.
    base = RNG.uniform(-20, 20, size=(dims, 4000))
    base[0] = np.round(base[0])  # on a cell border in x
    for h in (1e-4, 1e-7):
        step = np.zeros_like(base)
        step[0] = h
        d = np.abs(fn(*(base + step)) - fn(*(base - step)))
        assert d.max() < 8 * 2 * h
    # C1: the derivative across the border agrees from both sides.
    h = 1e-5
    left = (fn(*base) - fn(*(base - np.eye(dims)[:, :1] * h))) / h
    right = (fn(*(base + np.eye(dims)[:, :1] * h)) - fn(*base)) / h
    assert np.max(np.abs(left - right)) < 1e-3


def test_periodic_noise_and_fbm():
    x = RNG.uniform(0, 5, 500)
    y = RNG.uniform(0, 5, 500)
    assert np.allclose(P.perlin2(x, y, period=(3, 5)), P.perlin2(x + 3, y - 5, period=(3, 5)), atol=1e-12)
    z = RNG.uniform(0, 5, 500)
    assert np.allclose(P.perlin3(x, y, z, period=2), P.perlin3(x + 2, y + 4, z - 2, period=2), atol=1e-12)
    f = P.fbm(x, y, octaves=4, period=(3, 2))
    assert np.allclose(f, P.fbm(x + 3, y + 2, octaves=4, period=(3, 2)), atol=1e-12)
    assert np.abs(f).max() <= 1
    t = P.turbulence(x, y, z, octaves=3)
    assert t.min() >= 0 and t.max() <= 1
    with pytest.raises(ValueError, match="lacunarity"):
        P.fbm(x, y, lacunarity=2.5, period=3)
    with pytest.raises(ValueError):
        P.fbm(x, y, octaves=0)
    img = P.periodic_noise((40, 56), period=(4, 3), seed=2, channels=3)
    assert img.shape == (40, 56, 3) and img.dtype == np.float32
    assert img.min() == 0.0 and img.max() == 1.0
    # Tileable: the wrap-around jump is an ordinary neighbour jump.
    d = np.mean((img[:, 1:] - img[:, :-1]) ** 2, axis=(0, 2))
    wrap = np.mean((img[:, 0] - img[:, -1]) ** 2)
    assert wrap < np.quantile(d, 0.99) * 1.2
    assert np.array_equal(img, P.periodic_noise((40, 56), period=(4, 3), seed=2, channels=3))


@pytest.mark.parametrize("fn", [P.marble, P.wood, P.stucco])
def test_solid_textures_have_no_seam_or_pole_pinching_on_the_sphere(fn):
    v = np.linspace(0.05, 0.95, 200)
    eps = 1e-7
    a = fn(sphere.forward(np.full_like(v, 1 - eps), v))
    b = fn(sphere.forward(np.full_like(v, eps), v))
    assert a.shape == (200, 3)
    assert a.min() >= 0 and a.max() <= 1
    # Across the seam the colour changes only by O(eps), as anywhere else.
    assert np.max(np.abs(a - b)) < 1e-4
    du = 1 / 512
    uu = np.linspace(0.1, 0.9, 50)
    inner = np.abs(fn(sphere.forward(uu[:, None] + du / 2, v)) - fn(sphere.forward(uu[:, None] - du / 2, v)))
    across = np.abs(fn(sphere.forward(du / 2, v)) - fn(sphere.forward(1 - du / 2, v)))
    assert np.mean(across) <= 2 * np.mean(inner) + 1e-12
    # No pinching: a tiny ring around the pole has (almost) one colour.
    ring = fn(sphere.forward(np.linspace(0, 1, 64, endpoint=False), 1 - 1e-6))
    assert np.ptp(ring, axis=0).max() < 1e-3


def test_solid_textures_deterministic_and_varied():
    p = RNG.normal(size=(3000, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    for fn in (P.marble, P.wood, P.stucco):
        c = fn(p, seed=1)
        assert np.array_equal(c, fn(p, seed=1))
        assert c.std(axis=0).min() > 0.01
    h = P.stucco_height(p)
    assert h.min() >= 0 and h.max() <= 1 and h.std() > 0.05
    with pytest.raises(ValueError):
        P.marble(np.zeros((4, 2)))
