"""render/: camera, exact intersections, ray differentials, shading, the scene and the CLI."""
from __future__ import annotations

import numpy as np
import pytest

from render.camera import Camera
from render.intersect import cast, intersect
from render.shading import Light, shade

import mapping.cylinder as mcyl
import mapping.plane as mplane
import mapping.sphere as msph

MODS = {"plane": mplane, "cylinder": mcyl, "sphere": msph}

# Cameras that see each shape from several sides, including the u = 0 seam
# (azimuth 0), the poles, the cylinder's inner wall and a grazing plane.
CAMERAS = {
    "sphere": [
        Camera(position=(0.3, -4.0, 1.0), look_at=(0, 0, 0), fov=40, size=(40, 48)),
        Camera(position=(3.0, 0.0, 0.0), look_at=(0, 0, 0), fov=45, size=(40, 40)),      # seam in the middle
        Camera(position=(0.0, 0.01, 3.0), look_at=(0, 0, 0), up=(0, 1, 0), fov=45, size=(40, 40)),  # pole
    ],
    "cylinder": [
        Camera(position=(2.0, -4.0, 2.5), look_at=(0, 0, 0.5), fov=40, size=(40, 48)),   # inner wall visible
        Camera(position=(4.0, 0.0, 0.5), look_at=(0, 0, 0.5), fov=40, size=(40, 40)),    # seam
    ],
    "plane": [
        Camera(position=(0.5, -1.0, 1.5), look_at=(0.5, 0.5, 0), fov=50, size=(40, 48)),
        Camera(position=(0.0, -3.0, 0.3), look_at=(0.0, 0.0, 0.0), fov=30, size=(40, 40)),  # grazing
        Camera(position=(0.2, 0.3, -2.0), look_at=(0.0, 0.0, 0.0), fov=30, size=(20, 20)),  # from below
    ],
}


def _all_cases():
    return [(s, i) for s, cams in CAMERAS.items() for i in range(len(cams))]


def _implicit(shape, p):
    if shape == "plane":
        return p[..., 2]
    if shape == "cylinder":
        return p[..., 0] ** 2 + p[..., 1] ** 2 - 1.0
    return (p ** 2).sum(-1) - 1.0


# --------------------------------------------------------------------- camera

def test_camera_rays_unit_and_frame():
    cam = Camera(position=(1.0, 2.0, 3.0), look_at=(0.0, 0.0, 0.0), up=(0, 0, 1), fov=60, size=(5, 7))
    o, d, ddx, ddy = cam.rays()
    assert d.shape == (5, 7, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0, atol=1e-15)
    # Odd sizes: the centre pixel's ray is the optical axis.
    np.testing.assert_allclose(d[2, 3], cam.forward, atol=1e-15)
    # Row 0 is up, column 0 is left.
    assert d[0, 3] @ cam.true_up > 0 and d[2, 0] @ cam.right < 0
    # The top edge of the image is fov/2 above the axis.
    top = cam.directions(3.5, 0.0)
    angle = np.degrees(np.arccos(top @ cam.forward / np.linalg.norm(top)))
    assert angle == pytest.approx(30.0, abs=1e-12)
    # Frame orthonormal and right-handed.
    frame = np.stack([cam.right, cam.true_up, -cam.forward])
    np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(frame) == pytest.approx(1.0)


def test_camera_differentials_match_finite_differences():
    cam = Camera(position=(1.0, -3.0, 2.0), look_at=(0.1, 0.0, 0.2), fov=50, size=(6, 9))
    eps = 1e-5
    _, _, ddx, ddy = cam.rays()
    _, dxp, _, _ = cam.rays(offset=(0.5 + eps, 0.5))
    _, dxm, _, _ = cam.rays(offset=(0.5 - eps, 0.5))
    _, dyp, _, _ = cam.rays(offset=(0.5, 0.5 + eps))
    _, dym, _, _ = cam.rays(offset=(0.5, 0.5 - eps))
    np.testing.assert_allclose(ddx, (dxp - dxm) / (2 * eps), atol=1e-9)
    np.testing.assert_allclose(ddy, (dyp - dym) / (2 * eps), atol=1e-9)


@pytest.mark.parametrize("kwargs, match", [
    (dict(position=(0, 0, 0), look_at=(0, 0, 0)), "zero"),
    (dict(position=(0, 0, 5), look_at=(0, 0, 0), up=(0, 0, 1)), "parallel"),
    (dict(fov=0), "fov"),
    (dict(fov=180), "fov"),
    (dict(size=0), "at least"),
    (dict(position=(0, np.nan, 0)), "finite"),
])
def test_camera_rejects_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Camera(**kwargs)


# -------------------------------------------------------------- intersections

@pytest.mark.parametrize("shape, i", _all_cases())
def test_hit_points_lie_on_the_surface(shape, i):
    cam = CAMERAS[shape][i]
    hits = cast(cam, shape)
    m = hits.mask
    assert m.sum() > 50
    p = hits.point[m]
    assert np.abs(_implicit(shape, p)).max() < 1e-12
    if shape == "cylinder":
        assert p[:, 2].min() >= 0.0 and p[:, 2].max() <= 1.0
    # The point is on the ray: origin + t * direction.
    np.testing.assert_allclose(p, cam.origin + hits.t[m][:, None] * hits.direction[m], atol=1e-12)
    assert (hits.t[m] > 0).all() and np.isinf(hits.t[~m]).all()


@pytest.mark.parametrize("shape, i", _all_cases())
def test_normals_unit_outward_and_facing(shape, i):
    hits = cast(CAMERAS[shape][i], shape)
    m = hits.mask
    n, p = hits.normal[m], hits.point[m]
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-14)
    if shape == "sphere":
        exact = p
    elif shape == "cylinder":
        exact = p * [1, 1, 0]
    else:
        exact = np.broadcast_to([0.0, 0.0, 1.0], p.shape)
    np.testing.assert_allclose(n, exact, atol=1e-13)
    # Same as mapping's normal at the hit's (u, v), and P_u x P_v points the same way.
    np.testing.assert_allclose(n, MODS[shape].normal(hits.u[m], hits.v[m]), atol=1e-12)
    cross = np.cross(hits.dpdu[m], hits.dpdv[m])
    ok = np.linalg.norm(cross, axis=-1) > 1e-6
    assert ((cross * n).sum(-1)[ok] > 0).all()
    # The shading normal faces the viewer.
    assert ((hits.shading_normal[m] * hits.direction[m]).sum(-1) <= 0).all()


@pytest.mark.parametrize("shape, i", _all_cases())
def test_uv_consistent_with_mapping_inverse_and_forward(shape, i):
    hits = cast(CAMERAS[shape][i], shape)
    m = hits.mask
    u, v = MODS[shape].inverse(hits.point[m])
    np.testing.assert_array_equal(hits.u[m], u)
    np.testing.assert_array_equal(hits.v[m], v)
    np.testing.assert_allclose(MODS[shape].forward(u, v), hits.point[m], atol=1e-12)


def test_sphere_hit_distance_closed_form():
    # A ray from (0, -d, 0) at angle a off the centre line hits at t = d cos a - sqrt(1 - d^2 sin^2 a).
    d = 4.0
    a = np.linspace(0.0, np.arcsin(1 / d) * 0.999, 50)
    dirs = np.stack([np.sin(a), np.cos(a), np.zeros_like(a)], -1)
    hits = intersect("sphere", (0.0, -d, 0.0), dirs)
    assert hits.mask.all()
    np.testing.assert_allclose(hits.t, d * np.cos(a) - np.sqrt(1 - d * d * np.sin(a) ** 2), rtol=1e-13)
    # Just outside the silhouette: a miss.
    miss = intersect("sphere", (0.0, -d, 0.0), np.array([[np.sin(np.arcsin(1 / d) * 1.001), np.cos(np.arcsin(1 / d) * 1.001), 0.0]]))
    assert not miss.mask.any()


def test_cylinder_open_ends_and_inner_wall():
    # Straight down the axis: parallel to the wall, no hit (no caps).
    down = intersect("cylinder", (0.0, 0.0, 3.0), np.array([[0.0, 0.0, -1.0]]))
    assert not down.mask.any()
    # Above the top rim looking down at 45 degrees into the tube: hits the inner wall.
    d = np.array([[1.0, 0.0, -1.0]]) / np.sqrt(2)
    h = intersect("cylinder", (0.0, 0.0, 1.5), d)
    assert h.mask[0] and h.backface[0]
    np.testing.assert_allclose(h.point[0], [1.0, 0.0, 0.5], atol=1e-14)
    np.testing.assert_allclose(h.shading_normal[0], [-1.0, 0.0, 0.0], atol=1e-14)
    # From outside, horizontally, above the top: miss; at mid height: the outer wall.
    assert not intersect("cylinder", (3.0, 0.0, 1.2), np.array([[-1.0, 0.0, 0.0]])).mask.any()
    h = intersect("cylinder", (3.0, 0.0, 0.5), np.array([[-1.0, 0.0, 0.0]]))
    np.testing.assert_allclose(h.point[0], [1.0, 0.0, 0.5], atol=1e-15)
    assert not h.backface[0]


def test_plane_from_below_is_backface():
    h = intersect("plane", (0.2, 0.3, -2.0), np.array([[0.0, 0.0, 1.0]]))
    np.testing.assert_allclose(h.point[0], [0.2, 0.3, 0.0], atol=0)
    assert h.backface[0]
    assert not intersect("plane", (0.0, 0.0, 1.0), np.array([[1.0, 0.0, 0.0]])).mask.any()


# ---------------------------------------------------------- ray differentials

def _uv_at(cam, shape, offset):
    h = cast(cam, shape, offset=offset)
    return h.mask, h.u, h.v, h.backface


@pytest.mark.parametrize("shape, i", _all_cases())
def test_analytic_derivatives_match_finite_ray_differences(shape, i):
    """du/dx etc. equal the change of (u, v) between rays a tiny step apart (u wrapped at the seam)."""
    cam = CAMERAS[shape][i]
    hits = cast(cam, shape)
    eps = 1e-4
    fields = {}
    ok = hits.mask.copy()
    for name, off_p, off_m in (("x", (0.5 + eps, 0.5), (0.5 - eps, 0.5)),
                               ("y", (0.5, 0.5 + eps), (0.5, 0.5 - eps))):
        mp, up, vp, bp = _uv_at(cam, shape, off_p)
        mm, um, vm, bm = _uv_at(cam, shape, off_m)
        du = up - um
        if shape != "plane":
            du = du - np.round(du)  # the seam: a jump of 1 in u is no change at all
        fields[name] = (du / (2 * eps), (vp - vm) / (2 * eps))
        ok &= mp & mm & (bp == hits.backface) & (bm == hits.backface)  # same sheet
    if shape == "sphere":
        ok &= np.abs(hits.point[..., 2]) < 0.98  # u is singular at the poles
    assert ok.sum() > 50
    for name, attr_u, attr_v in (("x", "dudx", "dvdx"), ("y", "dudy", "dvdy")):
        fu, fv = fields[name]
        au, av = getattr(hits, attr_u), getattr(hits, attr_v)
        scale = np.abs(au[ok]).max() + np.abs(av[ok]).max()
        np.testing.assert_allclose(au[ok], fu[ok], atol=1e-5 * scale)
        np.testing.assert_allclose(av[ok], fv[ok], atol=1e-5 * scale)


def test_difference_derivatives_agree_and_do_not_jump_at_the_seam():
    cam = CAMERAS["sphere"][1]  # seam down the middle of the image
    a = cast(cam, "sphere")
    b = cast(cam, "sphere", derivatives="difference")
    facing = -(a.normal * a.direction).sum(-1)
    # Away from the limb, where uv changes fast on screen and differences lose accuracy.
    ok = a.mask & (np.abs(a.point[..., 2]) < 0.9) & (facing > 0.5)
    # Interior pixels only (one-sided at the silhouette is first-order).
    inner = ok & np.roll(ok, 1, 0) & np.roll(ok, -1, 0) & np.roll(ok, 1, 1) & np.roll(ok, -1, 1)
    assert np.abs(a.u[inner] - 0.5).max() > 0.49  # the seam really is in view
    for attr in ("dudx", "dudy", "dvdx", "dvdy"):
        x, y = getattr(a, attr)[inner], getattr(b, attr)[inner]
        assert np.abs(x - y).max() < 0.05 * (np.abs(x).max() + 1e-12) + 1e-4, attr
    assert np.abs(b.dudx[inner]).max() < 0.1  # no seam spike of ~1


# ----------------------------------------------------------------------- shading

def test_shading_normal_facing_light_and_viewer():
    n = np.array([[0.0, 0.0, 1.0]])
    ka, kd, ks, ia, ip = 0.3, np.array([[0.2, 0.5, 0.7]]), 0.4, 0.5, 0.9
    out = shade(n, n, Light(direction=(0, 0, 1), intensity=ip), kd=kd, ka=ka, ks=ks, ia=ia, shininess=7)
    np.testing.assert_allclose(out, ia * ka + ip * kd + ip * ks, atol=1e-15)


@pytest.mark.parametrize("model", ["blinn", "phong"])
def test_shading_back_facing_gives_ambient_only(model):
    n = np.array([[0.0, 0.0, 1.0]])
    # Light below the surface; the eye in the mirror direction (a highlight if the light were above).
    out = shade(n, (0.0, 0.6, 0.8), Light(direction=(0, -0.6, -0.8)), kd=0.9, ka=0.25, ks=1.0,
                ia=0.4, model=model)
    np.testing.assert_allclose(out, 0.4 * 0.25, atol=1e-15)
    # Grazing light (N.L = 0): no diffuse, no specular.
    out = shade(n, n, Light(direction=(1, 0, 0)), kd=0.9, ka=0.25, ks=1.0, ia=0.4, model=model)
    np.testing.assert_allclose(out, 0.1, atol=1e-15)


def test_phong_versus_blinn_known_configuration():
    # L at +40 degrees, V at -20 degrees from N in the xz plane: R.V = cos(20), N.H = cos(10).
    a, b, n_exp = np.radians(40.0), np.radians(20.0), 10.0
    n = np.array([0.0, 0.0, 1.0])
    L = (np.sin(a), 0.0, np.cos(a))
    V = np.array([-np.sin(b), 0.0, np.cos(b)])
    common = dict(kd=0.0, ka=0.0, ks=1.0, ia=0.0, shininess=n_exp)
    blinn = shade(n[None], V, Light(direction=L), model="blinn", **common)
    phong = shade(n[None], V, Light(direction=L), model="phong", **common)
    assert blinn.item() == pytest.approx(np.cos(np.radians(10.0)) ** n_exp, rel=1e-13)
    assert phong.item() == pytest.approx(np.cos(np.radians(20.0)) ** n_exp, rel=1e-13)
    # Mirror configuration: both peak at 1.
    for model in ("blinn", "phong"):
        out = shade(n[None], (-np.sin(a), 0.0, np.cos(a)), Light(direction=L), model=model, **common)
        assert out.item() == pytest.approx(1.0, rel=1e-13)


def test_shading_diffuse_cosine_and_two_lights_add():
    n = np.array([[0.0, 0.0, 1.0]])
    t = np.radians(60.0)
    l1 = Light(direction=(np.sin(t), 0.0, np.cos(t)), intensity=0.8)
    l2 = Light(direction=(0.0, 0.0, 1.0), intensity=0.5)
    out1 = shade(n, n, l1, kd=0.6, ka=0.0, ks=0.0, ia=0.0)
    assert out1.item() == pytest.approx(0.8 * 0.6 * 0.5, rel=1e-13)
    both = shade(n, n, [l1, l2], kd=0.6, ka=0.0, ks=0.0, ia=0.0)
    assert both.item() == pytest.approx(0.8 * 0.6 * 0.5 + 0.5 * 0.6, rel=1e-13)


def test_shading_point_light_and_clamped_negative_specular():
    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    pts = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    light = Light(direction=None, position=(0.0, 0.0, 2.0))
    out = shade(n, (0.0, 0.0, 1.0), light, kd=1.0, ka=0.0, ks=0.0, ia=0.0, points=pts)
    np.testing.assert_allclose(out[:, 0], [1.0, 2.0 / np.sqrt(13.0)], rtol=1e-13)
    with pytest.raises(ValueError, match="points"):
        shade(n, n, light, kd=1.0)
    # Phong with R.V < 0 (eye opposite the reflection): clamped, no negative highlight.
    out = shade(n[:1], (-0.8, 0.0, 0.6), Light(direction=(-0.8, 0, 0.6)), kd=0.0, ka=0.0, ks=1.0,
                ia=0.0, shininess=3, model="phong")
    assert out.item() == 0.0


def test_shading_rejects_bad_parameters():
    n = np.array([[0.0, 0.0, 1.0]])
    with pytest.raises(ValueError, match="model"):
        shade(n, n, Light(), kd=1.0, model="cook")
    with pytest.raises(ValueError, match="shininess"):
        shade(n, n, Light(), kd=1.0, shininess=0)
    with pytest.raises(ValueError, match="exactly one"):
        Light(direction=None, position=None)
    with pytest.raises(ValueError, match="zero"):
        Light(direction=(0, 0, 0))


# ------------------------------------------------------------------------- scene

from render.scene import View, default_view, render  # noqa: E402


def _halves_texture():
    """Top half red, bottom half blue; left half of each with green added."""
    tex = np.zeros((16, 16, 3), np.float32)
    tex[:8, :, 0] = 1.0
    tex[8:, :, 2] = 1.0
    tex[:, :8, 1] = 0.5
    return tex


@pytest.mark.parametrize("shape", ["plane", "cylinder", "sphere"])
def test_render_shapes_dtype_range_and_background(shape):
    tex = _halves_texture()
    img = render(tex, shape, size=(40, 56), background=(0.1, 0.2, 0.3), filter="bilinear")
    assert img.shape == (40, 56, 3) and img.dtype == np.float32
    assert 0.0 <= img.min() and img.max() <= 1.0
    if shape != "plane":
        np.testing.assert_allclose(img[0, 0], [0.1, 0.2, 0.3], atol=1e-7)  # corner: a miss
    # Deterministic: same inputs, same bytes.
    assert render(tex, shape, size=(40, 56), background=(0.1, 0.2, 0.3), filter="bilinear").tobytes() == img.tobytes()


def test_render_gray_texture_stays_gray():
    tex = np.full((8, 8), 0.5, np.float32)
    img = render(tex, "sphere", size=24)
    assert img.shape == (24, 24)


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
def test_render_orientation_upright_and_not_mirrored(shape):
    """Image top = texture top (v = 1 up), and u increases to the right seen from outside."""
    tex = _halves_texture()
    view = View(azimuth=-90.0, elevation=0.0, distance=4.0 if shape == "sphere" else 5.0, fov=35.0)
    img = render(tex, shape, size=64, repeat=(1, 1), view=view, ambient=1.0, kd=0.0, ks=0.0,
                 filter="nearest")
    cols = np.flatnonzero(img[:, 32].sum(-1) > 0)
    top, bottom = img[cols[2], 32], img[cols[-3], 32]
    assert top[0] > 0.9 and top[2] < 0.1  # red on top
    assert bottom[2] > 0.9 and bottom[0] < 0.1  # blue below
    # Looking along +y at azimuth -90 the centre is u = 0.75; right of it is u > 0.75 (right
    # half of the texture, no green), left of it u < 0.75 (u in [0.5, 0.75): right half too);
    # so use a u ramp instead.
    ramp = np.zeros((4, 64), np.float32) + np.linspace(0, 1, 64, dtype=np.float32)
    out = render(ramp, shape, size=64, repeat=(1, 1), view=view, ambient=1.0, kd=0.0, ks=0.0,
                 filter="nearest")
    row = out[32]
    hit = np.flatnonzero(row > 0)
    seg = row[hit[3]:hit[-3]]
    assert (np.diff(seg) >= 0).all() and seg[-1] > seg[0] + 0.2


def test_render_light_from_upper_left():
    white = np.ones((4, 4), np.float32)
    img = render(white, "sphere", size=64, ks=0.0)
    iy, ix = np.unravel_index(np.argmax(img), img.shape)
    assert iy < 32 and ix < 32
    # A light given in view space from the right moves the bright side to the right.
    img = render(white, "sphere", size=64, ks=0.0, light=(1.0, 0.0, 0.3))
    assert np.unravel_index(np.argmax(img), img.shape)[1] > 32


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
@pytest.mark.parametrize("filt", ["bilinear", "mipmap", "ripmap"])
def test_render_seam_is_invisible_for_a_tileable_texture(shape, filt):
    """Seen with the u = 0 seam in the middle, a tileable texture looks exactly as the same
    texture rolled by half a period seen from the opposite side (where there is no seam):
    wrap, filter footprint and bump gradients are all seamless."""
    rng = np.random.default_rng(3)
    tex = rng.random((32, 32, 3)).astype(np.float32)  # periodic under wrap="repeat"
    rolled = np.roll(tex, 16, axis=1)                  # T'(u) = T(u - 1/2)
    kw = dict(size=48, repeat=(1, 1), filter=filt, bump_scale=0.01, ks=0.0)
    dist = 3.6 if shape == "sphere" else 4.6
    seam = render(tex, shape, view=View(azimuth=0.0, elevation=10.0, distance=dist), bump=tex, **kw)
    back = render(rolled, shape, view=View(azimuth=180.0, elevation=10.0, distance=dist), bump=rolled, **kw)
    np.testing.assert_allclose(seam, back, atol=2e-5)


@pytest.mark.parametrize("kwargs, match", [
    (dict(shape="cube"), "shape"),
    (dict(filter="anisotropic"), "filter"),
    (dict(wrap="tile"), "wrap"),
    (dict(repeat=(1.5, 1)), "whole number"),
    (dict(repeat=(0, 1)), "positive"),
    (dict(light=(0, 0, 0)), "light"),
    (dict(ks=-1.0), "ks"),
    (dict(shininess=0.0), "shininess"),
    (dict(supersample=0), "supersample"),
    (dict(background=(0.1, 0.2)), "background"),
    (dict(view=View(elevation=90.0)), "elevation"),
    (dict(size=0), "at least"),
])
def test_render_rejects_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        render(np.zeros((4, 4), np.float32), **kwargs)


def test_render_supersample_averages_subpixels():
    tex = _halves_texture()
    big = render(tex, "sphere", size=32, supersample=1, filter="bilinear")
    ss = render(tex, "sphere", size=16, supersample=2, filter="bilinear")
    assert ss.shape == (16, 16, 3)
    # Supersampling at 16 px = the 32 px render box-filtered (same rays, same footprint ratio aside).
    np.testing.assert_allclose(ss, big.reshape(16, 2, 16, 2, 3).mean(axis=(1, 3)), atol=0.05)


def test_default_views_see_the_object():
    for shape in ("plane", "cylinder", "sphere"):
        cam = default_view(shape).camera(shape, (32, 32))
        assert cast(cam, shape).mask.mean() > 0.2


# --------------------------------------------------------------------------- CLI

def _cli(*argv):
    from texsynth.cli import main

    return main(list(argv))


def test_cli_render_writes_image(tmp_path):
    from texsynth.io import read_image

    out = tmp_path / "r.png"
    rc = _cli("render", "samples/pebbles.png", "-o", str(out), "--shape", "cylinder", "--size", "48x32",
              "--filter", "ripmap", "--bump", "samples/pebbles.png", "--bump-scale", "0.03", "-q")
    assert rc == 0
    img = read_image(out)
    assert img.shape == (32, 48, 3)
    rc = _cli("render", "samples/gravel.png", "-o", str(tmp_path / "g.png"), "--shape", "plane",
              "--size", "24x24", "--light", "0,1,1", "--model", "phong", "--background", "0.5",
              "--azimuth", "-80", "--elevation", "40", "--supersample", "1", "-q")
    assert rc == 0


@pytest.mark.parametrize("argv", [
    ["--size", "abc"],
    ["--light", "1,2"],
    ["--repeat", "2.5,1"],
    ["--shape", "torus"],
    ["--elevation", "100"],
    ["--supersample", "9"],
])
def test_cli_render_bad_usage_exits_2(tmp_path, argv, capsys):
    rc = _cli("render", "samples/pebbles.png", "-o", str(tmp_path / "x.png"), *argv)
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("texsynth: error:") and "Traceback" not in err


def test_cli_render_refuses_to_overwrite_input(tmp_path, capsys):
    import shutil

    src = tmp_path / "t.png"
    shutil.copy("samples/pebbles.png", src)
    assert _cli("render", str(src), "-o", str(src)) == 2
    assert _cli("render", str(tmp_path / "missing.png"), "-o", str(tmp_path / "o.png")) == 2


def test_cli_render_help_shows_defaults(capsys):
    import argparse

    from texsynth.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    render_parser = sub.choices["render"]
    for action in render_parser._actions:
        if action.option_strings and action.dest != "help":
            assert "default" in (action.help or "") or "required" in (action.help or ""), action.dest
    with pytest.raises(SystemExit):
        _cli("render", "--help")
    text = capsys.readouterr().out
    assert "(default: mipmap)" in text and "(default: 512x512)" in text


@pytest.mark.parametrize("shape", ["plane", "cylinder", "sphere"])
def test_compact_hits_equal_the_full_fields_over_the_mask(shape):
    cam = CAMERAS[shape][0]
    o, d, ddx, ddy = cam.rays()
    full = intersect(shape, o, d, ddx, ddy)
    comp = intersect(shape, o, d, ddx, ddy, compact=True)
    np.testing.assert_array_equal(full.mask, comp.mask)
    for name in ("t", "point", "normal", "shading_normal", "backface", "u", "v", "dpdu", "dpdv",
                 "dudx", "dudy", "dvdx", "dvdy", "direction"):
        np.testing.assert_array_equal(getattr(full, name)[full.mask], getattr(comp, name), err_msg=name)


# ------------------------------------------------------------------- alpha (issue 14)

def _opaque_rgba(h=16, w=16, alpha=1.0):
    tex = np.zeros((h, w, 4), np.float32)
    tex[..., :3] = np.random.default_rng(5).random((h, w, 3))
    tex[..., 3] = alpha
    return tex


def test_render_does_not_light_the_alpha_channel():
    """An opaque RGBA texture: alpha 1 on the object (whatever the light), 0 on the background."""
    tex = _opaque_rgba()
    img = render(tex, "sphere", size=48, ks=0.0, ambient=0.0, supersample=1, filter="bilinear")
    hit = cast(default_view("sphere").camera("sphere", (48, 48)), "sphere").mask
    assert hit.any() and (~hit).any()
    # 1 to the float32 filter's rounding (its bilinear weights sum to 1 within an ulp): 255 in a file.
    np.testing.assert_allclose(img[..., 3][hit], 1.0, atol=2e-7)
    np.testing.assert_array_equal(img[..., 3][~hit], 0.0)
    # The colour is shaded exactly as the RGB texture alone.
    rgb = render(tex[..., :3], "sphere", size=48, ks=0.0, ambient=0.0, supersample=1, filter="bilinear")
    np.testing.assert_array_equal(img[..., :3], rgb)


def test_render_alpha_is_texture_alpha_times_coverage():
    tex = _opaque_rgba(alpha=0.5)
    white = np.ones((8, 8, 2), np.float32)  # gray + alpha
    white[..., 1] = 0.5
    for t in (tex, white):
        img = render(t, "sphere", size=32, supersample=4, ambient=1.0, kd=0.0, ks=0.0, filter="bilinear")
        a = img[..., -1]
        assert a.max() == pytest.approx(0.5, abs=1e-6) and a.min() == 0.0
        edge = (a > 0) & (a < 0.5 - 1e-6)
        assert edge.sum() > 10  # antialiased silhouette: partial coverage
        # Coverage is a multiple of 1 / 16 (4 x 4 samples) of the texture alpha.
        np.testing.assert_allclose(np.round(a / 0.5 * 16), a / 0.5 * 16, atol=1e-4)
    # Straight alpha: with ambient-only shading of white, partly covered pixels stay white, not darkened.
    img = render(white, "sphere", size=32, supersample=4, ambient=1.0, kd=0.0, ks=0.0, filter="bilinear")
    np.testing.assert_allclose(img[..., 0][img[..., 1] > 0], 1.0, atol=1e-6)


def test_render_alpha_background():
    tex = _opaque_rgba()
    img = render(tex, "sphere", size=24, background=(0.2, 0.4, 0.6))
    np.testing.assert_allclose(img[0, 0], [0.2, 0.4, 0.6, 0.0], atol=1e-7)
    img = render(tex, "sphere", size=24, background=(0.2, 0.4, 0.6, 1.0))  # an opaque background
    np.testing.assert_allclose(img[0, 0], [0.2, 0.4, 0.6, 1.0], atol=1e-7)
    np.testing.assert_allclose(img[..., 3], 1.0, atol=2e-7)
    np.testing.assert_allclose(render(tex, "sphere", size=24, background=0.3)[0, 0], [0.3, 0.3, 0.3, 0.0],
                               atol=1e-7)
    with pytest.raises(ValueError, match="background must be 1 or 3 or 4"):
        render(tex, "sphere", size=24, background=(0.1, 0.2))


def test_cli_render_rgba_texture_keeps_alpha(tmp_path):
    """Issue 14's reproduction: --ks 0 --ambient 0 on an opaque RGBA texture."""
    from texsynth.io import read_image, write_image

    src = tmp_path / "rgba.png"
    write_image(src, _opaque_rgba(32, 32))
    out = tmp_path / "r.png"
    assert _cli("render", str(src), "-o", str(out), "--size", "48x48", "--ks", "0", "--ambient", "0", "-q") == 0
    import cv2

    alpha = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)[..., 3]
    assert alpha[24, 24] == 255 and alpha[0, 0] == 0
    inner = cast(default_view("sphere").camera("sphere", (48, 48)), "sphere").mask
    inner = inner & np.roll(inner, 1, 0) & np.roll(inner, -1, 0) & np.roll(inner, 1, 1) & np.roll(inner, -1, 1)
    assert (alpha[inner] == 255).all()
    assert read_image(out).shape == (48, 48, 4)


# -------------------------------------------------------------- camera placement

def test_view_inside_the_sphere_is_refused():
    for d in (0.5, 1.0):
        with pytest.raises(ValueError, match="inside the sphere"):
            View(distance=d).camera("sphere", (8, 8))
    View(distance=1.05).camera("sphere", (8, 8))
    # The open cylinder may be looked into (its inner wall is shaded two-sided).
    img = render(np.ones((4, 4), np.float32), "cylinder", size=16, view=View(distance=0.5))
    assert img.max() > 0


def test_cli_render_distance_inside_sphere_exits_2(tmp_path, capsys):
    out = tmp_path / "x.png"
    assert _cli("render", "samples/pebbles.png", "-o", str(out), "--distance", "0.5") == 2
    err = capsys.readouterr().err
    assert err.startswith("texsynth: error:") and "inside the sphere" in err and err.count("\n") == 1
    assert not out.exists()


def test_cli_render_has_no_seed(tmp_path, capsys):
    """render draws no random numbers: no --seed (it would change nothing), said in --help."""
    out = tmp_path / "x.png"
    assert _cli("render", "samples/pebbles.png", "-o", str(out), "--seed", "3") == 2
    assert "--seed" in capsys.readouterr().err and not out.exists()
    with pytest.raises(SystemExit):
        _cli("render", "--help")
    assert "no --seed" in " ".join(capsys.readouterr().out.split())


# ------------------------------------------------------------------ normal maps (CLI)

def test_cli_render_normal_map(tmp_path):
    from texsynth.io import read_image, write_image

    from render.normal_map import from_height

    hgt = read_image("samples/pebbles.png")
    nm = tmp_path / "n.png"
    write_image(nm, from_height(hgt[:48, :64], scale=0.03), bit_depth=16)  # another size than the texture
    outs = {}
    for conv in ("opengl", "directx"):
        out = tmp_path / f"{conv}.png"
        assert _cli("render", "samples/pebbles.png", "-o", str(out), "--size", "40x40", "--normal-map", str(nm),
                    "--normal-convention", conv, "-q") == 0
        outs[conv] = read_image(out)
    flat = tmp_path / "flat.png"
    assert _cli("render", "samples/pebbles.png", "-o", str(flat), "--size", "40x40", "-q") == 0
    assert np.abs(outs["opengl"] - outs["directx"]).max() > 0.05
    assert np.abs(outs["opengl"] - read_image(flat)).max() > 0.05


@pytest.mark.parametrize("kind, needle", [
    ("gray", "needs RGB"), ("gray_alpha", "grey"), ("gray_rgb", "grey"), ("both", "--bump and --normal-map"),
    ("missing", "no such file"),
])
def test_cli_render_bad_normal_map_exits_2(tmp_path, capsys, kind, needle):
    from texsynth.io import write_image

    nm = tmp_path / "n.png"
    if kind == "gray":
        write_image(nm, np.full((8, 8), 0.5, np.float32))
    elif kind == "gray_alpha":  # read back as RGBA with R = G = B
        from PIL import Image  # installed with scikit-image (a declared dependency)

        Image.fromarray(np.full((8, 8, 2), 128, np.uint8), "LA").save(nm)
    elif kind == "gray_rgb":
        write_image(nm, np.full((8, 8, 3), 0.7, np.float32))
    elif kind == "both":
        write_image(nm, np.full((8, 8, 3), 0.5, np.float32))
    out = tmp_path / "x.png"
    extra = ["--bump", "samples/pebbles.png"] if kind == "both" else []
    assert _cli("render", "samples/pebbles.png", "-o", str(out), "--normal-map", str(nm), *extra) == 2
    err = capsys.readouterr().err
    assert err.startswith("texsynth: error:") and needle in err and err.count("\n") == 1, err
    assert not out.exists()
