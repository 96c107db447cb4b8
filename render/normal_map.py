"""Tangent-space normal maps: decode, the surface's tangent frame, perturb, derive from a height map.

A tangent-space normal map stores, per texel, a unit vector m = (x, y, z) in the
frame (T, B, N) of the surface, encoded as RGB = (m + 1) / 2:

* T, the tangent, is the unit vector along P_u = dP/du (the direction in which
  the texture's columns advance, u to the right in the image);
* B, the bitangent, is sign * (N x T), with sign = +1 where (N x T) . P_v > 0
  (Mikkelsen's reconstruction of the bitangent from the normal, the tangent and
  a handedness sign, as in MikkTSpace);
* N, the unit outward normal.

The world-space normal is then n' = x T + y B + z N. For the plane, the
cylinder and the sphere of ``mapping`` the parameterisations are orthogonal
(P_u . P_v = 0), so B is exactly the unit vector along P_v = dP/dv, which
points *up* the image (``mapping``'s v = 0 is the bottom row).

Green convention. OpenGL-style maps (the default, "+Y up", as Blender and
MikkTSpace bake them) have y along +v, i.e. green means "facing up the image".
DirectX-style maps ("+Y down", as 3ds Max and Unreal bake them) store -y; the
``convention="directx"`` decoder flips green back. The two differ only in the
sign of y, so a map read with the wrong convention is lit as if its bumps were
dents along v (and unchanged along u).

Filtering. Bilinear and mipmap filtering average the encoded vectors, and an
average of unit vectors is shorter than one (the footprint of a bumpy region
averages to a short, nearly flat vector): :func:`decode` renormalises after the
filter, which is the usual practice. Filtering the encoded RGB and decoding
afterwards is the same as decoding and then filtering, since the decoding is
affine.

Relation to bump mapping. For a height F(u, v) displaced along N (Blinn 1978,
:mod:`render.bump`), with P_u, P_v orthogonal, Blinn's normal is

    n' ~ N - (F_u / |P_u|) T - (F_v / |P_v|) B,

i.e. the tangent-space normal (-F_u / |P_u|, -F_v / |P_v|, 1) / norm:
slopes per world unit of length. :func:`from_height` bakes exactly that from a
height image with the bump's own central differences, for a surface on which
one copy of the texture is ``extent = (|P_u|, |P_v|)`` world units wide and
tall (constant on the plane; the sphere's |P_u| shrinks towards the poles, so
a single map matches the bump there only along one latitude).

References
----------
J. F. Blinn, "Simulation of wrinkled surfaces", SIGGRAPH 1978.
M. Peercy, J. Airey and B. Cabral, "Efficient bump mapping hardware", SIGGRAPH 1997
(tangent-space perturbed normals).
M. S. Mikkelsen, "Simulation of wrinkled surfaces revisited", MSc thesis,
University of Copenhagen, 2008 (the MikkTSpace tangent frame and bitangent sign).
"""
from __future__ import annotations

import numpy as np

__all__ = ["CONVENTIONS", "decode", "encode", "from_height", "green_convention", "mirrored_repeat", "perturb",
           "tangent_frame"]

#: Green-channel conventions: OpenGL (+Y along +v, up the image) and DirectX (+Y down).
CONVENTIONS = ("opengl", "directx")

#: |x|, |y| below this decode as 0: float32 filters mix equal texels with weights that sum to
#: 1 only to a few ulps (~5e-7 after decoding), while the smallest non-zero step of a 16-bit
#: map is 2 / 65535 = 3e-5. So a flat map stays exactly flat through any filter.
SNAP = 2e-6


def _check_convention(convention: str) -> None:
    if convention not in CONVENTIONS:
        raise ValueError(f"normal map convention must be one of {', '.join(CONVENTIONS)}; got {convention!r}")


def _unit_rows(a):
    length = np.linalg.norm(a, axis=-1, keepdims=True)
    return a / np.where(length > 0, length, 1.0), length[..., 0]


def decode(rgb, *, convention: str = "opengl") -> np.ndarray:
    """Unit tangent-space normals from (filtered) normal-map colours.

    Parameters
    ----------
    rgb : array (..., 3) or (..., 4)
        Colours in [0, 1], RGB = (m + 1) / 2; a fourth channel (a height kept
        in the alpha channel, as id Tech and DarkPlaces maps do) is ignored.
    convention : {"opengl", "directx"}
        "directx" flips green (its +Y points down the image).

    Returns
    -------
    ndarray (..., 3) float64
        ``m / |m|`` with m = 2 RGB - 1 (green negated for DirectX); x and y within
        :data:`SNAP` (2e-6) of 0, the float32 filters' rounding, are 0. A vector
        of zero length (opposite normals averaged away) decodes as (0, 0, 1),
        the unperturbed normal.

    Examples
    --------
    >>> decode([0.5, 0.5, 1.0])
    array([0., 0., 1.])
    >>> np.round(decode([[0.5, 1.0, 0.5], [0.5, 1.0, 0.5]], convention="directx"), 3)
    array([[ 0., -1.,  0.],
           [ 0., -1.,  0.]])
    """
    _check_convention(convention)
    c = np.asarray(rgb, dtype=np.float64)
    if c.ndim < 1 or c.shape[-1] not in (3, 4):
        raise ValueError(f"a normal map needs 3 (RGB) or 4 (RGB + ignored alpha) channels, got shape {c.shape}")
    m = 2.0 * c[..., :3] - 1.0
    if convention == "directx":
        m[..., 1] = -m[..., 1]
    m[..., :2] = np.where(np.abs(m[..., :2]) < SNAP, 0.0, m[..., :2])
    m, length = _unit_rows(m)
    flat = np.zeros_like(m)
    flat[..., 2] = 1.0
    return np.where((length > 0)[..., None], m, flat)


def encode(normals, *, convention: str = "opengl") -> np.ndarray:
    """Normal-map colours (m + 1) / 2 (float32 in [0, 1]) of tangent-space normals.

    ``normals`` (..., 3) are normalised first; "directx" stores -y.

    Examples
    --------
    >>> encode([0.0, 0.0, 2.0])
    array([0.5, 0.5, 1. ], dtype=float32)
    """
    _check_convention(convention)
    m, length = _unit_rows(np.array(normals, dtype=np.float64))
    if m.shape[-1] != 3 or not (length > 0).all():
        raise ValueError("normals to encode must be non-zero 3-vectors")
    if convention == "directx":
        m[..., 1] = -m[..., 1]
    return np.clip((m + 1.0) / 2.0, 0.0, 1.0).astype(np.float32)


def tangent_frame(normal, dpdu, dpdv) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The orthonormal frame (T, B, N) in which a tangent-space normal map is expressed.

    Parameters
    ----------
    normal : (..., 3)
        Unit normal N of the surface (outward; its sign decides the side).
    dpdu, dpdv : (..., 3)
        Tangents P_u, P_v of the parameterisation the map is applied with.

    Returns
    -------
    T, B, N : each (..., 3) float64, orthonormal
        T = P_u projected on the tangent plane and normalised; B = sign (N x T),
        sign = +1 where (N x T) . P_v >= 0 (MikkTSpace's handedness). Where
        P_u vanishes (the sphere's poles) T = B x N is built from P_v instead;
        where both vanish, T and B are an arbitrary frame around N.

    Examples
    --------
    >>> T, B, N = tangent_frame([0, 0, 1.0], [2.0, 0, 0], [0, 3.0, 0])
    >>> T, B
    (array([1., 0., 0.]), array([0., 1., 0.]))
    """
    n = np.asarray(normal, np.float64)
    pu = np.asarray(dpdu, np.float64)
    pv = np.asarray(dpdv, np.float64)
    n, pu, pv = np.broadcast_arrays(n, pu, pv)

    def dot(a, b):
        return np.einsum("...k,...k->...", a, b)[..., None]

    tu = pu - dot(pu, n) * n
    tv = pv - dot(pv, n) * n
    lu = np.linalg.norm(tu, axis=-1, keepdims=True)
    lv = np.linalg.norm(tv, axis=-1, keepdims=True)
    # A relative threshold: at the sphere's poles |P_u| ~ 1e-16 |P_v|, where P_u's
    # direction is still meaningful but an FD fallback tangent would not be.
    good_u = lu > 1e-9 * np.maximum(lv, 1e-300)
    good_v = lv > 0
    t_from_u = tu / np.where(good_u, lu, 1.0)
    b_from_v = tv / np.where(good_v, lv, 1.0)
    # Any unit vector orthogonal to n, for the fully degenerate case.
    helper = np.where(np.abs(n[..., :1]) < 0.9, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
    t_any = helper - dot(helper, n) * n
    t_any = t_any / np.linalg.norm(t_any, axis=-1, keepdims=True)
    t = np.where(good_u, t_from_u, np.where(good_v, np.cross(b_from_v, n), t_any))
    nxt = np.cross(n, t)
    sign = np.where(good_v & (dot(nxt, pv) < 0), -1.0, 1.0)
    return t, sign * nxt, n


def perturb(normal, dpdu, dpdv, tangent_normal) -> np.ndarray:
    """World-space normals from tangent-space normals: n' = x T + y B + z N.

    Parameters
    ----------
    normal : (..., 3)
        Unit outward normal N of the unperturbed surface.
    dpdu, dpdv : (..., 3)
        Surface tangents P_u, P_v (see :func:`tangent_frame`).
    tangent_normal : (..., 3)
        Unit tangent-space normals (x, y, z), e.g. from :func:`decode`.

    Returns
    -------
    ndarray (..., 3) float64
        Unit (to rounding: the frame is orthonormal and the input unit) world
        normals. A flat map, (0, 0, 1), returns ``normal`` bit for bit, so it
        shades exactly as no map at all.

    References
    ----------
    J. F. Blinn, "Simulation of wrinkled surfaces", SIGGRAPH 1978; M. S.
    Mikkelsen, "Simulation of wrinkled surfaces revisited", 2008.

    Examples
    --------
    >>> n = np.array([0.0, 0.0, 1.0]); pu = np.array([1.0, 0, 0]); pv = np.array([0, 1.0, 0])
    >>> s = np.sqrt(0.5)
    >>> perturb(n, pu, pv, [s, 0.0, s]).round(4)     # tilted towards +u
    array([0.7071, 0.    , 0.7071])
    >>> bool((perturb(n, pu, pv, [0.0, 0.0, 1.0]) == n).all())
    True
    """
    t, b, n = tangent_frame(normal, dpdu, dpdv)
    m = np.asarray(tangent_normal, np.float64)
    if m.shape[-1:] != (3,):
        raise ValueError(f"tangent_normal must have shape (..., 3), got {m.shape}")
    return m[..., 0:1] * t + m[..., 1:2] * b + m[..., 2:3] * n


def mirrored_repeat(rgb) -> np.ndarray:
    """The 2 x 2 period of a normal map under mirrored repeat, with its mirrored copies' frames.

    ``wrap="mirror"`` shows the map, then its mirror image, in u and in v. In a
    copy mirrored in u the image's columns run backwards, so the stored x (red)
    must be negated as well: a bump that faces +u in the map faces -u in the
    mirror image (likewise y, green, in v; for either green convention, since
    both just negate y). Flipping after filtering would be wrong within half a
    texel of each mirror line, where the filter mixes texels of both copies; so
    the period is built once here and read with ``wrap="repeat"`` at
    (u / 2, v / 2).

    Parameters
    ----------
    rgb : array (H, W, 3 or 4)
        Encoded normal map (alpha dropped).

    Returns
    -------
    ndarray (2 H, 2 W, 3) float32

    Examples
    --------
    >>> m = encode([[[0.6, 0.0, 0.8]]])            # one texel, tilted towards +u
    >>> np.round(decode(mirrored_repeat(m))[..., 0], 3)   # rows: v mirrored on top
    array([[ 0.6, -0.6],
           [ 0.6, -0.6]])
    """
    c = np.asarray(rgb, np.float32)[..., :3]
    fx = c[:, ::-1].copy()
    fx[..., 0] = 1.0 - fx[..., 0]
    fy = c[::-1].copy()
    fy[..., 1] = 1.0 - fy[..., 1]
    fxy = fx[::-1].copy()
    fxy[..., 1] = 1.0 - fxy[..., 1]
    # v = 0 is the bottom row, so the copies mirrored in v go on top.
    return np.ascontiguousarray(np.concatenate([np.concatenate([fy, fxy], axis=1),
                                                np.concatenate([c, fx], axis=1)]))


def from_height(height, *, scale: float = 1.0, extent=(1.0, 1.0), convention: str = "opengl") -> np.ndarray:
    """Bake a tangent-space normal map from a height image, with the bump mapper's differences.

    Parameters
    ----------
    height : array (H, W[, C])
        Height image (its luminance, as for ``render(bump=...)``).
    scale : float
        World units of height per unit of luminance (``bump_scale``).
    extent : (float, float)
        World length of one copy of the texture along u and along v, i.e.
        ``|P_u|`` and ``|P_v|`` with respect to the repeated texture coordinates: 1 x 1
        on the plane with ``repeat=(1, 1)``, (1 / ru, 1 / rv) with ``repeat=(ru, rv)``.
    convention : {"opengl", "directx"}

    Returns
    -------
    ndarray (H, W, 3) float32
        Colours (m + 1) / 2 of m = (-F_u / extent_u, -F_v / extent_v, 1) / norm,
        F_u and F_v the central differences one texel apart with wrap-around
        that :func:`render.bump.height_gradient` takes at the texel centres.
        On the plane, bump mapping with ``height`` and shading with this map give
        the same normals at texel centres; between them, the two interpolate
        the same four texel normals with slightly different weights.

    Examples
    --------
    >>> ramp = np.tile(0.5 + 0.5 * np.sin(2 * np.pi * (np.arange(8) + 0.5) / 8), (8, 1)).astype(np.float32)
    >>> nm = from_height(ramp, scale=0.05)
    >>> nm.shape, bool(np.allclose(nm[..., 1], 0.5, atol=1e-6))   # no slope along v
    ((8, 8, 3), True)
    """
    from .bump import height_field, height_gradient

    eu, ev = (float(e) for e in extent)
    if not (eu > 0 and ev > 0 and np.isfinite(eu) and np.isfinite(ev)):
        raise ValueError(f"extent must be two positive numbers, got {extent!r}")
    F, step = height_field(height, scale=scale)
    h, w = np.asarray(height).shape[:2]
    uu = (np.arange(w) + 0.5) / w
    vv = (h - np.arange(h) - 0.5) / h  # row 0 is the top of the image, v = 1
    U, V = np.meshgrid(uu, vv)
    fu, fv = height_gradient(F, U, V, step=step)
    m = np.stack([-fu / eu, -fv / ev, np.ones_like(fu)], axis=-1)
    return encode(m, convention=convention)


def green_convention(normal_map, height) -> tuple[str, float]:
    """Which green convention a normal map follows, judged against its height map.

    Correlates the decoded green (OpenGL reading) with -dh/dv, the y slope an
    OpenGL-style map of ``height`` would have (central differences with
    wrap-around). Positive: "opengl"; negative: "directx".

    Returns
    -------
    (convention, correlation)
        The correlation's magnitude says how much to trust it (a map that was
        not made from this height map correlates weakly).

    Examples
    --------
    >>> hgt = np.random.default_rng(0).random((32, 32)).astype(np.float32)
    >>> green_convention(from_height(hgt, scale=0.05, convention="directx"), hgt)[0]
    'directx'
    """
    nm = np.asarray(normal_map, np.float64)
    if nm.ndim != 3 or nm.shape[2] not in (3, 4):
        raise ValueError(f"normal map must be (H, W, 3) or (H, W, 4), got shape {nm.shape}")
    hgt = np.asarray(height, np.float64)
    if hgt.ndim == 3:
        hgt = hgt[..., :3].mean(axis=2) if hgt.shape[2] >= 3 else hgt[..., 0]
    if hgt.shape != nm.shape[:2]:
        raise ValueError(f"height {hgt.shape} and normal map {nm.shape[:2]} must have the same size")
    # Row index grows downwards, v upwards: dh/dv = (h[row - 1] - h[row + 1]) / 2.
    dhdv = (np.roll(hgt, 1, axis=0) - np.roll(hgt, -1, axis=0)) / 2.0
    y = 2.0 * nm[..., 1] - 1.0
    a, b = y.ravel() - y.mean(), -dhdv.ravel() + dhdv.mean()
    denom = np.sqrt((a * a).sum() * (b * b).sum())
    corr = float((a * b).sum() / denom) if denom > 0 else 0.0
    return ("opengl" if corr >= 0 else "directx"), corr
