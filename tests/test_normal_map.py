"""Tangent-space normal maps (render/normal_map.py and render(normal_map=...)).

References and error budgets:

* Displaced surfaces Q = P + F n. With the orthogonal parameterisations of
  ``mapping`` (P_u . P_v = 0) the exact normal of Q in the frame (T, B, n) is
  (-F_u / (a_u |P_u|), -F_v / (a_v |P_v|), 1) / norm with (a_u, a_v) = (1, 1)
  on the plane, (1 + F, 1) on the unit cylinder (n_u = P_u, n_v = 0) and
  (1 + F, 1 + F) on the unit sphere (n_u = P_u, n_v = P_v): expand
  Q_u x Q_v and use P_u x n = -|P_u| B, n x P_v = -|P_v| T. It is checked
  against the finite-difference normal of conftest.displaced_normal (error ~1e-9).
* A map baked at texel centres and read bilinearly: per component the
  bilinear error is at most (h_u^2 / 8) max|m_uu| + (h_v^2 / 8) max|m_vv|;
  renormalising a unit vector perturbed by e turns it by at most asin|e|.
* Bump versus the map baked from the same height (plane): both normals are
  positive combinations of the same four texel normals (the central difference
  of the bilinear height is the bilinear interpolation of the texel central
  differences), with weights that differ by the texel normals' lengths; both
  lie in the spherical hull of the four, so they differ by at most its
  diameter, and not at all at texel centres.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mapping.cylinder as mcyl
import mapping.plane as mplane
import mapping.sphere as msph
from mapping.filtering import sample
from render.intersect import cast
from render.normal_map import decode, encode, from_height, green_convention, perturb, tangent_frame
from render.scene import View, render
from render.shading import Light

from conftest import angle, displaced_normal, raster, wave

MODS = {"plane": mplane, "cylinder": mcyl, "sphere": msph}
MATERIALS = Path(__file__).resolve().parents[1].parent / "shared" / "materials"


def _exact_tangent_normal(shape, F, Fu, Fv, u, v):
    """Closed-form tangent-space normal of Q = P + F n (module docstring)."""
    mod = MODS[shape]
    pu, pv = mod.tangents(u, v)
    lu, lv = np.linalg.norm(pu, axis=-1), np.linalg.norm(pv, axis=-1)
    f = F(u, v)
    au = 1.0 if shape == "plane" else 1.0 + f
    av = 1.0 + f if shape == "sphere" else 1.0
    m = np.stack([-Fu(u, v) / (au * lu), -Fv(u, v) / (av * lv), np.ones_like(f)], axis=-1)
    return m / np.linalg.norm(m, axis=-1, keepdims=True)


def _grid(shape, n=41):
    g = np.linspace(0.0, 1.0, n)
    u, v = np.meshgrid(g, g, indexing="ij")
    if shape == "sphere":
        v = 0.15 + 0.7 * v  # away from the poles, where |P_u| -> 0
    return u, v


def _bake(fn, h, w):
    """Encode a tangent-normal function at mapping.filtering's texel centres."""
    return encode(raster(fn, h, w))


def _bilinear_bound(exact_m, H, W, vlo, vhi):
    """Angle bound for a bilinearly read H x W map of ``exact_m`` over v in [vlo, vhi].

    max |m_uu|, |m_vv| over the band plus a texel, by second differences on a fine grid
    (x 1.25: the grid maximum may miss the true one by a little); float32 storage adds ~1e-7.
    """
    d = 1e-3
    gu, gv = np.meshgrid(np.linspace(0, 1, 301), np.linspace(vlo - 1 / H, vhi + 1 / H, 301))
    muu = np.abs(exact_m(gu + d, gv) - 2 * exact_m(gu, gv) + exact_m(gu - d, gv)).max() / d**2
    mvv = np.abs(exact_m(gu, gv + d) - 2 * exact_m(gu, gv) + exact_m(gu, gv - d)).max() / d**2
    e = 2 * 1.25 * (muu / W**2 + mvv / H**2) / 8  # decoded = 2 x encoded
    return np.arcsin(min(1.0, np.sqrt(3) * e)) + 1e-6


# ------------------------------------------------------------------ decode / encode

def test_decode_is_the_inverse_of_encode_and_renormalises():
    rng = np.random.default_rng(0)
    m = rng.normal(size=(200, 3))
    m[:, 2] = np.abs(m[:, 2]) + 0.1
    m /= np.linalg.norm(m, axis=-1, keepdims=True)
    for conv in ("opengl", "directx"):
        np.testing.assert_allclose(decode(encode(m, convention=conv), convention=conv), m, atol=1e-6)
    # A filtered (shortened) vector: the mean of two unit normals comes back unit, in the mean's direction.
    c = (encode(m[:1]) + encode(m[1:2])) / 2
    got = decode(c)
    np.testing.assert_allclose(np.linalg.norm(got, axis=-1), 1.0, atol=1e-15)
    mean = (m[0] + m[1]) / 2
    np.testing.assert_allclose(got[0], mean / np.linalg.norm(mean), atol=1e-6)
    # Opposite normals averaged away: the unperturbed normal, not NaN.
    np.testing.assert_array_equal(decode([0.5, 0.5, 0.5]), [0.0, 0.0, 1.0])
    # DirectX stores -y; x and z are the same.
    gl, dx = decode([0.7, 0.8, 0.9]), decode([0.7, 0.8, 0.9], convention="directx")
    np.testing.assert_array_equal(dx * [1, -1, 1], gl)
    np.testing.assert_array_equal(decode([0.7, 0.8, 0.9, 0.1]), gl)  # alpha (a height) ignored
    with pytest.raises(ValueError, match="3 \\(RGB\\)"):
        decode([0.5, 0.5])
    with pytest.raises(ValueError, match="convention"):
        decode([0.5, 0.5, 1.0], convention="vulkan")


# ----------------------------------------------------------------------- the frame

@pytest.mark.parametrize("shape", ["plane", "cylinder", "sphere"])
def test_tangent_frame_is_orthonormal_right_handed_and_follows_u_and_v(shape):
    u, v = _grid(shape, 21)
    mod = MODS[shape]
    pu, pv = mod.tangents(u, v)
    t, b, n = tangent_frame(mod.normal(u, v), pu, pv)
    frame = np.stack([t, b, n], axis=-2)
    np.testing.assert_allclose(frame @ np.swapaxes(frame, -1, -2), np.broadcast_to(np.eye(3), frame.shape),
                               atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(frame), 1.0, atol=1e-14)
    # T along P_u and B along P_v (orthogonal parameterisations): x is +u, y is +v.
    np.testing.assert_allclose(t, pu / np.linalg.norm(pu, axis=-1, keepdims=True), atol=1e-14)
    np.testing.assert_allclose(b, pv / np.linalg.norm(pv, axis=-1, keepdims=True), atol=1e-14)


def test_tangent_frame_handedness_and_degenerate_tangents():
    n = np.array([0.0, 0.0, 1.0])
    # P_v against N x T (a mirrored parameterisation): B follows P_v, the frame is left-handed.
    t, b, _ = tangent_frame(n, [1.0, 0, 0], [0, -2.0, 0])
    np.testing.assert_array_equal(b, [0.0, -1.0, 0.0])
    # P_u = 0 (a pole): T is built from P_v; both 0: still an orthonormal frame.
    t, b, _ = tangent_frame(n, [0.0, 0, 0], [0, 3.0, 0])
    np.testing.assert_allclose(np.stack([t, b]), [[1.0, 0, 0], [0, 1.0, 0]], atol=1e-15)
    t, b, _ = tangent_frame(n, [0.0, 0, 0], [0, 0, 0])
    np.testing.assert_allclose([t @ t, b @ b, t @ b, t @ n, b @ n], [1, 1, 0, 0, 0], atol=1e-15)
    # Sphere poles through render: finite, unit.
    out = perturb([[0.0, 0, 1]], [[0.0, 0, 0]], [[-np.pi, 0, 0]], [[0.6, 0.0, 0.8]])
    np.testing.assert_allclose(np.linalg.norm(out), 1.0, atol=1e-15)


# ---------------------------------------------------- against the displaced surface

@pytest.mark.parametrize("shape", ["plane", "cylinder", "sphere"])
def test_perturb_gives_the_exact_normal_of_the_displaced_surface(shape):
    u, v = _grid(shape)
    F, Fu, Fv, _ = wave(0.02)
    mod = MODS[shape]
    pu, pv = mod.tangents(u, v)
    m = _exact_tangent_normal(shape, F, Fu, Fv, u, v)
    got = perturb(mod.normal(u, v), pu, pv, m)
    exact = displaced_normal(mod, F, u, v)
    assert angle(got, exact).max() < 1e-8
    np.testing.assert_allclose(np.linalg.norm(got, axis=-1), 1.0, atol=1e-14)
    assert angle(got, mod.normal(u, v)).max() > 0.1  # the perturbation is real


@pytest.mark.parametrize("shape", ["plane", "cylinder", "sphere"])
def test_bilinear_normal_map_within_the_interpolation_error(shape):
    """A 64 x 64 map of the displaced surface, read bilinearly between texel centres."""
    H = W = 64
    F, Fu, Fv, _ = wave(0.01)
    exact_m = lambda uu, vv: _exact_tangent_normal(shape, F, Fu, Fv, uu, vv)  # noqa: E731
    nm = _bake(exact_m, H, W)
    rng = np.random.default_rng(1)
    u = rng.random(3000)
    v = rng.random(3000)
    if shape == "sphere":
        v = 0.15 + 0.7 * v
    mod = MODS[shape]
    pu, pv = mod.tangents(u, v)
    got = perturb(mod.normal(u, v), pu, pv, decode(sample(nm, u, v, filter="bilinear", wrap="repeat")))
    err = angle(got, displaced_normal(mod, F, u, v))
    bound = _bilinear_bound(exact_m, H, W, v.min(), v.max())
    assert err.max() <= bound, (err.max(), bound)
    # Not vacuous: the normals turn by much more than the bound.
    assert angle(got, mod.normal(u, v)).max() > 5 * bound


def test_render_with_a_normal_map_shades_the_displaced_sphere():
    """End to end: diffuse shading N.L of the map's normals versus the exact displaced normal."""
    H = W = 128
    F, Fu, Fv, _ = wave(0.03)
    exact_m = lambda uu, vv: _exact_tangent_normal("sphere", F, Fu, Fv, uu, vv)  # noqa: E731
    nm = _bake(exact_m, H, W)
    light = Light(direction=(0.3, -1.0, 0.6))
    view = View(azimuth=-80.0, elevation=10.0, distance=3.6, fov=36.0)
    kw = dict(size=96, repeat=(1, 1), filter="bilinear", ambient=0.0, kd=1.0, ks=0.0, light=light,
              view=view, supersample=1)
    white = np.ones((4, 4), np.float32)
    img = render(white, "sphere", normal_map=nm, **kw)
    hits = cast(view.camera("sphere", (96, 96)), "sphere")
    m = hits.mask & (hits.v > 0.15) & (hits.v < 0.85)
    L = np.array(light.direction) / np.linalg.norm(light.direction)
    exact = displaced_normal(msph, F, hits.u[m], hits.v[m])
    expected = np.clip(exact @ L, 0.0, 1.0)
    # |N1.L - N2.L| <= |N1 - N2| <= the angle; float32 output adds ~1e-7.
    err = np.abs(img[m] - expected)
    bound = _bilinear_bound(exact_m, H, W, 0.15, 0.85)
    assert err.max() <= bound + 1e-6, (err.max(), bound)
    flat = render(white, "sphere", **kw)
    assert np.abs(img[m] - flat[m]).max() > 0.1


# ------------------------------------------------------- bump versus the baked map

def _height(h, w):
    """A smooth periodic height image in [0, 1]."""
    f = lambda u, v: (0.5 + 0.3 * np.sin(2 * np.pi * (2 * u + v)) * np.cos(2 * np.pi * v)  # noqa: E731
                      + 0.1 * np.cos(2 * np.pi * 3 * u))
    return raster(f, h, w).astype(np.float32)


def _reweighting_bound(nm, u, v):
    """Bound on the angle between bump and baked-map normals at (u, v) on the plane.

    With the four texel normals scaled to z = 1, a_k = (-p_k, -q_k, 1) of length l_k, the bump
    normal is A = sum w_k a_k (bilinear weights w_k) and the map's is A' = sum w'_k a_k with
    w'_k proportional to w_k / l_k. Both lie on the plane z = 1, so the angle between them is at
    most |A - A'| = |sum (w'_k - w_k)(a_k - c)| <= (max l / min l - 1) max_jk |a_j - a_k|.
    """
    H, W = nm.shape[:2]
    x = np.asarray(u) * W - 0.5
    y = (1.0 - np.mod(v, 1.0)) * H - 0.5
    j0, i0 = np.floor(x).astype(int), np.floor(y).astype(int)
    m = [decode(nm[np.mod(i0 + di, H), np.mod(j0 + dj, W)]) for di in (0, 1) for dj in (0, 1)]
    a = [mk / mk[..., 2:3] for mk in m]
    lengths = np.stack([np.linalg.norm(ak, axis=-1) for ak in a])
    spread = np.max([np.linalg.norm(aj - ak, axis=-1) for aj in a for ak in a], axis=0)
    return (lengths.max(0) / lengths.min(0) - 1.0) * spread


def test_bump_equals_the_normal_map_baked_from_the_same_height():
    H, W, scale, rep = 48, 64, 0.01, 2.0
    hgt = _height(H, W)
    nm = from_height(hgt, scale=scale, extent=(1 / rep, 1 / rep))
    rng = np.random.default_rng(2)
    u = rng.random(4000) * rep
    v = rng.random(4000) * rep
    # Plus the texel centres, where the two must agree to rounding.
    cu = (np.arange(W) + 0.5) / W
    cv = (H - np.arange(H) - 0.5) / H
    CU, CV = (a.ravel() for a in np.meshgrid(cu, cv))
    n = np.array([0.0, 0.0, 1.0])
    pu, pv = mplane.tangents(0, 0)
    from render.bump import bump_normals

    def both(uu, vv):
        bump = bump_normals(n, pu / rep, pv / rep, uu, vv, hgt, scale=scale)
        mapped = perturb(n, pu, pv, decode(sample(nm, uu, vv, filter="bilinear", wrap="repeat")))
        return bump, mapped

    b, m = both(CU, CV)
    assert angle(b, m).max() < 1e-5
    b, m = both(u, v)
    err = angle(b, m)
    bound = _reweighting_bound(nm, u, v) + 1e-5  # + float32 texels and height samples
    assert (err <= bound).all(), (err.max(), bound.max())
    # Not vacuous: the bumps tilt the normal far beyond the error allowed.
    assert angle(b, n).max() > 20 * bound.max()

    # The renderer: same rays, same bilinear filter; |Delta I| <= |Delta N| for diffuse shading.
    white = np.ones((4, 4), np.float32)
    kw = dict(size=64, repeat=(rep, rep), filter="bilinear", ambient=0.0, kd=1.0, ks=0.0, supersample=1)
    img_b = render(white, "plane", bump=hgt, bump_scale=scale, **kw)
    img_n = render(white, "plane", normal_map=nm, **kw)
    assert np.abs(img_b - img_n).max() <= bound.max()
    assert np.abs(img_b - render(white, "plane", **kw)).max() > 0.05


# ------------------------------------------------------------------- conventions

def test_directx_flip_mirrors_the_green_response():
    hgt = _height(32, 32)
    gl = from_height(hgt, scale=0.05)
    dx = from_height(hgt, scale=0.05, convention="directx")
    np.testing.assert_allclose(dx[..., 1], 1.0 - gl[..., 1], atol=1e-7)
    np.testing.assert_array_equal(dx[..., [0, 2]], gl[..., [0, 2]])
    # Read each with its own convention: the same picture.
    white = np.ones((4, 4), np.float32)
    for shape in ("plane", "sphere"):
        a = render(white, shape, size=48, normal_map=gl, filter="mipmap")
        b = render(white, shape, size=48, normal_map=dx, normal_convention="directx", filter="mipmap")
        np.testing.assert_allclose(a, b, atol=1e-6)
    # The same map read with the other convention: world normals mirrored in v (y on the plane), u unchanged.
    c = gl.reshape(-1, 3)
    n = np.array([0.0, 0.0, 1.0])
    pu, pv = mplane.tangents(0, 0)
    w_gl = perturb(n, pu, pv, decode(c))
    w_dx = perturb(n, pu, pv, decode(c, convention="directx"))
    np.testing.assert_allclose(w_dx, w_gl * [1, -1, 1], atol=1e-15)
    assert np.abs(w_gl[:, 1]).max() > 0.05


def test_flat_normal_map_gives_exactly_the_unperturbed_shading():
    tex = np.random.default_rng(4).random((16, 16, 3)).astype(np.float32)
    flat = np.zeros((8, 8, 3), np.float32)
    flat[..., :2] = 0.5
    flat[..., 2] = 1.0
    for shape in ("plane", "cylinder", "sphere"):
        for filt, wrap in (("nearest", "repeat"), ("bilinear", "clamp"), ("mipmap", "mirror"), ("ripmap", "repeat")):
            kw = dict(size=(24, 32), filter=filt, wrap=wrap, supersample=2)
            assert render(tex, shape, normal_map=flat, **kw).tobytes() == render(tex, shape, **kw).tobytes(), \
                (shape, filt, wrap)


def test_mirror_wrap_mirrors_the_tangent_frame():
    """wrap='mirror' shows the map, then its mirror image: the mirrored copy's x (or y) is reversed."""
    H, W = 16, 24
    nm = from_height(_height(H, W), scale=0.02, extent=(0.5, 0.5))
    # The mirror pattern as one texture repeated, built independently of mirrored_repeat:
    # copy (a, b) is mirrored in u if a is odd, in v if b is odd (v = 0 is the bottom row).
    m = decode(nm)
    tiled = np.empty((2 * H, 2 * W, 3), np.float32)
    for a in (0, 1):
        for b in (0, 1):
            c = m[:, ::-1] * [-1, 1, 1] if a else m
            c = c[::-1] * [1, -1, 1] if b else c
            tiled[(1 - b) * H:(2 - b) * H, a * W:(a + 1) * W] = encode(c)
    white = np.ones((4, 4), np.float32)
    kw = dict(size=64, filter="bilinear", supersample=1, ks=0.3)
    view = View(azimuth=-90.0, elevation=60.0, distance=2.6, fov=50.0)
    a = render(white, "plane", normal_map=nm, wrap="mirror", repeat=(2, 2), view=view, **kw)
    b = render(white, "plane", normal_map=tiled, wrap="repeat", repeat=(1, 1), view=view, **kw)
    np.testing.assert_allclose(a, b, atol=2e-6)
    c = render(white, "plane", normal_map=np.concatenate([np.concatenate([nm, nm], 1)] * 2), wrap="repeat",
               repeat=(1, 1), view=view, **kw)
    assert np.abs(a - c).max() > 0.05  # without the mirrored frame the copies would be lit wrongly


def test_normal_map_size_is_independent_of_the_texture():
    """Looked up by (u, v): a constant tilt looks the same at any map size, with any texture size."""
    tilt = encode([0.3, -0.2, 1.0])
    white = np.ones((8, 8), np.float32)
    kw = dict(size=32, filter="mipmap")
    a = render(white, "sphere", normal_map=np.broadcast_to(tilt, (4, 4, 3)), **kw)
    b = render(white, "sphere", normal_map=np.broadcast_to(tilt, (64, 32, 3)), **kw)
    np.testing.assert_allclose(a, b, atol=1e-6)  # float32 filter rounding only
    assert np.abs(a - render(white, "sphere", **kw)).max() > 0.05


def test_render_normal_map_bad_input():
    tex = np.zeros((4, 4), np.float32)
    with pytest.raises(ValueError, match="RGB"):
        render(tex, normal_map=np.full((4, 4), 0.5, np.float32))
    with pytest.raises(ValueError, match="RGB"):
        render(tex, normal_map=np.full((4, 4, 2), 0.5, np.float32))
    with pytest.raises(ValueError, match="grey"):
        render(tex, normal_map=np.full((4, 4, 3), 0.5, np.float32))
    with pytest.raises(ValueError, match="one of them"):
        render(tex, normal_map=np.full((4, 4, 3), 0.5, np.float32), bump=tex)
    with pytest.raises(ValueError, match="normal_convention"):
        render(tex, normal_map=np.full((4, 4, 3), 0.5, np.float32), normal_convention="dx")


def test_from_height_and_green_convention():
    hgt = _height(32, 48)
    nm = from_height(hgt, scale=0.05)
    assert nm.shape == (32, 48, 3) and nm.dtype == np.float32
    conv, corr = green_convention(nm, hgt)
    assert conv == "opengl" and corr > 0.99
    conv, corr = green_convention(from_height(hgt, scale=0.05, convention="directx"), hgt)
    assert conv == "directx" and corr < -0.99
    with pytest.raises(ValueError, match="same size"):
        green_convention(nm, hgt[:16])
    with pytest.raises(ValueError, match="extent"):
        from_height(hgt, extent=(0, 1))


# ------------------------------------------------------------- the shared materials

def _materials():
    if not MATERIALS.is_dir():
        pytest.skip(f"{MATERIALS} not available")
    sets = sorted(d for d in MATERIALS.iterdir() if (d / "normal.png").exists() and (d / "height.png").exists())
    if not sets:
        pytest.skip("no material with a normal and a height map")
    return sets


def test_shared_normal_maps_follow_their_height_maps():
    """Every shipped normal map is consistent with its height map in one convention or the other."""
    from texsynth.io import read_image

    for d in _materials():
        nm, hgt = read_image(d / "normal.png"), read_image(d / "height.png")
        hgt = hgt if hgt.ndim == 2 else hgt[..., :3].mean(axis=2)
        conv, corr = green_convention(nm, hgt)
        assert abs(corr) > 0.3, (d.name, conv, corr)
        # red is never ambiguous: x = +u, with the height's slope (OpenGL and DirectX agree on it).
        dhdu = (np.roll(hgt, -1, axis=1) - np.roll(hgt, 1, axis=1)) / 2
        x = 2.0 * nm[..., 0] - 1.0
        assert np.corrcoef(x.ravel(), -dhdu.ravel())[0, 1] > 0.3, d.name


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
def test_normal_map_has_no_seam(shape):
    """Seen across the u = 0 seam, a periodic map shades as the map rolled by half a period seen
    from the opposite side, where there is no seam (the frame follows P_u across u = 0)."""
    nm = from_height(_height(32, 32), scale=0.03, extent=(1.0, 1.0))
    rolled = np.roll(nm, 16, axis=1)
    white = np.ones((4, 4), np.float32)
    kw = dict(size=48, repeat=(1, 1), filter="mipmap", ks=0.2)
    dist = 3.6 if shape == "sphere" else 4.6
    seam = render(white, shape, view=View(azimuth=0.0, elevation=10.0, distance=dist), normal_map=nm, **kw)
    back = render(white, shape, view=View(azimuth=180.0, elevation=10.0, distance=dist), normal_map=rolled, **kw)
    np.testing.assert_allclose(seam, back, atol=2e-5)
    assert np.abs(seam - render(white, shape, view=View(azimuth=0.0, elevation=10.0, distance=dist), **kw)).max() > 0.05
