"""A one-object scene: a texture on a plane, a cylinder or a sphere, shaded.

Coordinates: world z is up. The sphere is the unit sphere at the origin, the
cylinder is the open unit cylinder 0 <= z <= 1 around the z axis, the plane is
z = 0 (see :mod:`render.intersect`). The camera orbits the object's centre:
``azimuth`` is measured counter-clockwise from +x seen from above (the u = 0
seam of the cylinder and the sphere lies at azimuth 0), ``elevation`` above the
horizon. Lights given as a 3-vector are directions in *view* space (x right,
y up, z towards the viewer), so the default (-1, 1, 1) lights the object from
the upper left whatever the view.
"""
from __future__ import annotations

from dataclasses import dataclass
from numbers import Real

import numpy as np

from texcore import as_image, check_memory, parse_size, restore_layout
from texcore.params import ParameterError

from .bump import height_field, height_gradient, perturb_normal
from .camera import Camera
from .intersect import SHAPES, PERIODIC_U, intersect
from .normal_map import CONVENTIONS, decode, mirrored_repeat, perturb
from .shading import MODELS, Light, shade

__all__ = ["render", "View", "default_view", "default_repeat", "FILTERS", "WRAPS"]

FILTERS = ("nearest", "bilinear", "mipmap", "ripmap")
WRAPS = ("repeat", "clamp", "mirror")

#: Object centre each shape's camera orbits around.
#: Rays per band: bounds the per-pixel intermediates (~1 KB each) to ~250 MB.
_BAND_PIXELS = 1 << 18

_CENTRE = {"plane": (0.5, 0.5, 0.0), "cylinder": (0.0, 0.0, 0.5), "sphere": (0.0, 0.0, 0.0)}


@dataclass
class View:
    """An orbit camera around the object's centre.

    Parameters
    ----------
    azimuth, elevation : float
        Degrees; azimuth counter-clockwise from +x seen from +z, elevation in (-90, 90).
    distance : float
        From the centre, > 0; > 1 for the sphere (a camera inside the closed sphere
        would see only its inside). The open cylinder may be looked into from any
        distance: its inner wall is shaded two-sided.
    fov : float
        Vertical field of view, degrees.
    """

    azimuth: float = -60.0
    elevation: float = 20.0
    distance: float = 3.6
    fov: float = 40.0

    def camera(self, shape: str, size) -> Camera:
        if not -90.0 < float(self.elevation) < 90.0:
            raise ValueError(f"view elevation must be in (-90, 90) degrees, got {self.elevation!r}")
        if not float(self.distance) > 0:
            raise ValueError(f"view distance must be > 0, got {self.distance!r}")
        if shape == "sphere" and not float(self.distance) > 1.0:
            raise ValueError(f"view distance {self.distance!r} puts the camera inside the sphere (radius 1); "
                             "use a distance > 1")
        az, el = np.radians(float(self.azimuth)), np.radians(float(self.elevation))
        c = np.asarray(_CENTRE[shape], float)
        eye = c + float(self.distance) * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        return Camera(position=tuple(eye), look_at=tuple(c), up=(0.0, 0.0, 1.0), fov=self.fov, size=size)


def default_view(shape: str) -> View:
    """The view each shape is shown from unless told otherwise.

    Sphere and cylinder: from azimuth -60 degrees, so the u = 0 seam is in sight
    (a third of the way to the right limb) and a bad wrap shows; slightly from
    above. Plane: from the -y side at 50 degrees elevation, texture upright.
    """
    if shape == "sphere":
        return View(azimuth=-60.0, elevation=20.0, distance=3.6, fov=38.0)
    if shape == "cylinder":
        return View(azimuth=-60.0, elevation=25.0, distance=3.9, fov=38.0)
    if shape == "plane":
        return View(azimuth=-90.0, elevation=50.0, distance=2.2, fov=45.0)
    raise ValueError(f"shape must be one of {', '.join(SHAPES)}; got {shape!r}")


def default_repeat(shape: str) -> tuple[int, int]:
    """Texture repeats (in u, in v) that keep a square texture's texels roughly square.

    Sphere: the equator is 2 pi long and a meridian pi, so 2 x 1. Cylinder: 2 pi
    around, 1 high, so 6 x 1. Plane: 1 x 1 (the unit square).
    """
    return {"plane": (1, 1), "cylinder": (6, 1), "sphere": (2, 1)}[shape]


def _lights(light, cam: Camera, intensity: float):
    if isinstance(light, Light):
        return [light]
    if isinstance(light, (list, tuple)) and light and all(isinstance(x, Light) for x in light):
        return list(light)
    vec = np.asarray(light, dtype=np.float64)
    if vec.shape != (3,) or not np.isfinite(vec).all() or not np.any(vec):
        raise ParameterError("light", f"{{light}} must be a non-zero, finite view-space direction "
                             f"(x, y, z), got {light!r}")
    world = vec[0] * cam.right + vec[1] * cam.true_up - vec[2] * cam.forward
    return [Light(direction=tuple(world), intensity=intensity)]


def _check_range(name, value, lo, hi=None, *, open_lo=False):
    if not isinstance(value, Real) or not np.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if (value <= lo if open_lo else value < lo) or (hi is not None and value > hi):
        rng = f"{'(' if open_lo else '['}{lo}, {hi if hi is not None else 'inf'}{']' if hi is not None else ')'}"
        raise ValueError(f"{name} must be in {rng}, got {value!r}")


def _tangent_normals(nmap, u, v, filter, wrap, convention, hits, ru, rv):
    """Filtered, decoded tangent-space normals at the hit rays' (u, v).

    For ``wrap="mirror"`` ``nmap`` is the 2 x 2 period of ``normal_map.mirrored_repeat``.
    """
    from mapping.filtering import sample

    s = 0.5 if wrap == "mirror" else 1.0
    c = sample(nmap, u * s, v * s, filter=filter, wrap="repeat" if wrap == "mirror" else wrap,
               dudx=hits.dudx * ru * s, dudy=hits.dudy * ru * s,
               dvdx=hits.dvdx * rv * s, dvdy=hits.dvdy * rv * s)
    return decode(np.asarray(c).reshape(u.shape[0], nmap.shape[2]), convention=convention)


def _downsample(out, h, w, k, nc):
    """Box-filter k x k samples per pixel; with alpha (``nc`` colour channels) weight colour by alpha."""
    nch = out.shape[2]
    blocks = out.reshape(h, k, w, k, nch)
    mean = blocks.mean(axis=(1, 3))
    if nc is None:
        return mean
    alpha = blocks[..., nc:]
    weighted = (blocks[..., :nc] * alpha).mean(axis=(1, 3))
    a = mean[..., nc:]
    # Where no sample has any alpha the colour is just the plain mean (it is invisible anyway).
    mean[..., :nc] = np.where(a > 0, weighted / np.where(a > 0, a, 1.0), mean[..., :nc])
    return mean


def render(texture, shape: str = "sphere", *, size=(256, 256), filter: str = "mipmap",
           wrap: str = "repeat", repeat=None, bump=None, bump_scale: float = 0.02,
           normal_map=None, normal_convention: str = "opengl",
           light=(-1.0, 1.0, 1.0), light_intensity: float = 1.0, view: View | None = None,
           ambient: float = 0.25, kd: float = 0.85, ks: float = 0.25, shininess: float = 24.0,
           model: str = "blinn", background=0.0, supersample: int = 1,
           channel_axis: int | None = -1, allow_large: bool = False) -> np.ndarray:
    """Render ``texture`` mapped onto ``shape``, lit by the Phong / Blinn-Phong model.

    Parameters
    ----------
    texture : array (H, W[, C])
        Float in [0, 1] (or integer). The output has the same channels. With 2
        (gray + alpha) or 4 (RGBA) channels the last one is alpha: it is not
        shaded; the output alpha is the filtered texture alpha times the pixel's
        coverage (1 on an opaque object, 0 where the background shows), and the
        colour of partly covered pixels is the alpha-weighted mean of their
        samples (straight, not premultiplied, alpha).
    shape : {"plane", "cylinder", "sphere"}
    size : int or (height, width)
        Output size in pixels.
    filter : {"nearest", "bilinear", "mipmap", "ripmap"}
        Texture filter of ``mapping.filtering.sample``; the footprint comes from
        the analytic ray differentials.
    wrap : {"repeat", "clamp", "mirror"}
    repeat : (float, float), optional
        Texture repeats in u and v (default :func:`default_repeat`); u's must be a
        whole number on the cylinder and the sphere, where u is periodic.
    bump : array (H, W[, C]) or callable(u, v), optional
        Height field for Blinn bump mapping: an image (its luminance) or a
        function of the texture coordinates (after ``repeat``).
    bump_scale : float
        Height in world units per unit of luminance (the sphere has radius 1).
    normal_map : array (H', W', 3 or 4), optional
        Tangent-space normal map, RGB = (n + 1) / 2 (a fourth channel is ignored),
        looked up at the same (u, v) as the texture with the same filter and wrap
        (so its size need not match the texture's), decoded and renormalised,
        then expressed in the frame (P_u, P_v, n) of the surface (see
        :mod:`render.normal_map`); in mirrored copies (``wrap="mirror"``) the
        frame is mirrored with the texture. Exclusive with ``bump``.
    normal_convention : {"opengl", "directx"}
        Green up (+v, OpenGL, the default) or green down (DirectX).
    light : 3-vector or Light or list of Light
        A 3-vector is the direction towards a white directional light in view
        space (x right, y up, z towards the viewer); Lights are in world space.
    light_intensity : float
        Ip of the 3-vector light.
    view : View, optional
        Camera (default :func:`default_view`).
    ambient, kd, ks, shininess : float
        Ia (with Ka = the texture colour), the diffuse factor (Kd = kd * texture),
        the specular reflectance and exponent.
    model : {"blinn", "phong"}
    background : float or sequence
        Colour where no object is hit: one value, one per colour channel, or one
        per channel (then the last is the background's alpha; otherwise the
        background of a texture with alpha is transparent, alpha 0).
    supersample : int
        Rays per pixel side (1 to 8): renders ``supersample`` times larger and
        averages, which antialiases the silhouette.
    channel_axis : int or None
        Channel axis of ``texture`` (None: 2-D gray).
    allow_large : bool
        Skip the free-memory check (rays are cast in bands of about 2^18
        pixels, so memory is about 16 bytes per output sample plus the texture).

    Returns
    -------
    ndarray float32 (height, width[, C]) in [0, 1]

    References
    ----------
    J. F. Blinn and M. E. Newell, "Texture and reflection in computer generated
    images", CACM 1976; J. F. Blinn, "Simulation of wrinkled surfaces",
    SIGGRAPH 1978; B. T. Phong, CACM 1975; H. Igehy, SIGGRAPH 1999;
    M. S. Mikkelsen, "Simulation of wrinkled surfaces revisited", 2008.

    Examples
    --------
    >>> tex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> img = render(tex, "sphere", size=(24, 32))
    >>> img.shape, img.dtype
    ((24, 32, 3), dtype('float32'))
    """
    if shape not in SHAPES:
        raise ValueError(f"shape must be one of {', '.join(SHAPES)}; got {shape!r}")
    if filter not in FILTERS:
        raise ValueError(f"filter must be one of {', '.join(FILTERS)}; got {filter!r}")
    if wrap not in WRAPS:
        raise ValueError(f"wrap must be one of {', '.join(WRAPS)}; got {wrap!r}")
    if model not in MODELS:
        raise ValueError(f"model must be one of {', '.join(MODELS)}; got {model!r}")
    for name, val in (("ambient", ambient), ("kd", kd), ("ks", ks), ("light_intensity", light_intensity)):
        _check_range(name, val, 0.0)
    _check_range("shininess", shininess, 0.0, open_lo=True)
    _check_range("bump_scale", bump_scale, -1e6, 1e6)
    if normal_convention not in CONVENTIONS:
        raise ValueError(f"normal_convention must be one of {', '.join(CONVENTIONS)}; got {normal_convention!r}")
    if normal_map is not None and bump is not None:
        raise ValueError("bump and normal_map both replace the shading normal; give one of them")
    if not isinstance(supersample, int) or isinstance(supersample, bool) or not 1 <= supersample <= 8:
        raise ValueError(f"supersample must be an int in [1, 8], got {supersample!r}")
    tex, was_2d = as_image(texture, name="texture", channel_axis=channel_axis)
    h, w = parse_size(size)
    rep = default_repeat(shape) if repeat is None else repeat
    try:
        ru, rv = (float(r) for r in rep)
    except (TypeError, ValueError):
        raise ValueError(f"repeat must be a pair of numbers (in u, in v), got {repeat!r}") from None
    if not (ru > 0 and rv > 0 and np.isfinite(ru) and np.isfinite(rv)):
        raise ValueError(f"repeat must be positive, got {repeat!r}")
    if PERIODIC_U[shape] and ru != round(ru):
        raise ValueError(f"repeat in u must be a whole number on the {shape} (u wraps around), got {ru}")
    nch = tex.shape[2]
    # Gray + alpha and RGBA: the last channel is coverage, never lit.
    has_alpha = nch in (2, 4)
    nc = nch - 1 if has_alpha else nch
    bg_in = np.asarray(background, np.float64).reshape(-1)
    counts = sorted({1, nc, nch})
    if bg_in.size not in counts or not np.isfinite(bg_in).all():
        raise ValueError(f"background must be {' or '.join(map(str, counts))} numbers, got {background!r}")
    bg = np.zeros(nch)
    bg[:nc] = np.broadcast_to(bg_in[:nc], (nc,))
    if has_alpha and bg_in.size == nch:
        bg[-1] = bg_in[-1]
    nmap = None
    if normal_map is not None:
        nmap, nmap_2d = as_image(normal_map, name="normal map")
        if nmap_2d or nmap.shape[2] not in (3, 4):
            raise ValueError(f"normal map must be RGB (3 channels, or 4 with an ignored alpha), "
                             f"got {1 if nmap_2d else nmap.shape[2]} channel(s)")
        if (nmap[..., 0] == nmap[..., 1]).all() and (nmap[..., 1] == nmap[..., 2]).all():
            # What a grey image (or a gray + alpha PNG, decoded as RGBA) gives: never a normal map.
            raise ValueError("normal map is grey (R = G = B everywhere); a tangent-space normal map is RGB, "
                             "flat = (0.5, 0.5, 1)")
        if wrap == "mirror":
            nmap = mirrored_repeat(nmap)

    from mapping.filtering import sample

    view = default_view(shape) if view is None else view
    k = supersample
    H, W = h * k, w * k
    # The image itself (float64) is the only full-size array; rays go in bands.
    check_memory(H * W * nch * 8 * 2 + (H * W * 4), what=f"a {w}x{h} render (supersample {k})",
                 allow_large=allow_large)
    cam = view.camera(shape, (H, W))
    lights = _lights(light, cam, light_intensity)
    F = step = None
    if bump is not None and bump_scale != 0:
        F, step = height_field(bump, scale=bump_scale)
    out = np.empty((H, W, nch), np.float64)
    out[...] = np.clip(bg, 0, 1)
    band = max(k, (_BAND_PIXELS // W) // k * k)
    for r0 in range(0, H, band):
        r1 = min(H, r0 + band)
        o, d, ddx, ddy = cam.rays(rows=(r0, r1))
        hits = intersect(shape, o, d, ddx, ddy, compact=True)  # fields over the hit rays only
        m = hits.mask
        if not m.any():
            continue
        u = hits.u * ru
        v = hits.v * rv
        colour = sample(tex, u, v, filter=filter, wrap=wrap,
                        dudx=hits.dudx * ru, dudy=hits.dudy * ru,
                        dvdx=hits.dvdx * rv, dvdy=hits.dvdy * rv)
        colour = np.asarray(colour, np.float64).reshape(u.shape[0], nch)
        normal = hits.normal
        if F is not None:
            fu, fv = height_gradient(F, u, v, step=step)
            # Tangents with respect to the repeated coordinates u' = ru u, v' = rv v.
            normal = perturb_normal(normal, hits.dpdu / ru, hits.dpdv / rv, fu, fv)
        elif nmap is not None:
            normal = perturb(normal, hits.dpdu, hits.dpdv, _tangent_normals(
                nmap, u, v, filter, wrap, normal_convention, hits, ru, rv))
        normal = np.where(hits.backface[:, None], -normal, normal)
        block = out[r0:r1]
        lit = shade(normal, -hits.direction, lights, kd=kd * colour[:, :nc], ka=colour[:, :nc], ks=ks,
                    shininess=shininess, ia=ambient, model=model, points=hits.point)
        block[m] = np.concatenate([lit, colour[:, nc:]], axis=1) if has_alpha else lit
    # Clip before averaging: a display pixel averages displayed (saturated) samples.
    out = np.clip(out, 0.0, 1.0)
    if k > 1:
        out = _downsample(out, h, w, k, nc if has_alpha else None)
    img = np.clip(out, 0.0, 1.0).astype(np.float32)
    return restore_layout(img, was_2d)
