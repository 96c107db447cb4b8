"""Analytic ray casting of the three scene surfaces, with ray differentials.

Surfaces (the same as ``mapping``):

* ``"plane"``: the plane z = 0, infinite and two-sided; (u, v) from
  ``mapping.plane.inverse`` (texture coordinates may leave [0, 1]: the filter's
  wrap mode decides what happens there).
* ``"cylinder"``: x^2 + y^2 = 1, 0 <= z <= 1 (x = cos 2 pi u, y = sin 2 pi u,
  z = v). Open: it has no caps, so through its open ends a ray sees the inner
  wall, which is shaded two-sided (normal turned towards the viewer).
* ``"sphere"``: the unit sphere at the origin, with ``mapping.sphere``'s
  (u, v) convention.

Per pixel the result holds the hit mask, the ray parameter t, the point, the
outward unit normal, the normal facing the viewer, (u, v) via ``mapping``'s
inverse, the surface tangents P_u, P_v and the screen-space derivatives
du/dx, du/dy, dv/dx, dv/dy that texture filters need.

The derivatives are computed analytically from ray differentials (Igehy 1999):
a pixel step moves the ray direction by dD; intersecting the moved ray with the
tangent plane at P gives

    dP = t (dD - D (dD . N) / (D . N)),

and (du, dv) follow from dP = P_u du + P_v dv, solved in least squares with the
first fundamental form [[P_u.P_u, P_u.P_v], [P_u.P_v, P_v.P_v]]. This is exact to
first order and has no trouble at the u seam. ``derivatives="difference"``
instead differences neighbouring pixels' (u, v) (the u difference wrapped into
[-0.5, 0.5] for the periodic surfaces, one-sided at silhouettes); it is kept as a
cross-check.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mapping import SURFACES, surface

__all__ = ["Hits", "SHAPES", "intersect", "cast", "tangents"]

#: The shapes a ray can hit: the surfaces of :mod:`mapping`.
SHAPES = SURFACES

#: Shapes whose u coordinate is periodic (u = 0 and u = 1 are the same points).
PERIODIC_U = {"plane": False, "cylinder": True, "sphere": True}


@dataclass
class Hits:
    """Per-pixel intersection data (arrays of shape (H, W) or (H, W, 3)).

    Where ``mask`` is False (the ray missed) t is +inf and every other field
    is 0.
    """

    shape: str
    mask: np.ndarray
    t: np.ndarray
    point: np.ndarray
    normal: np.ndarray        # outward unit normal (P_u x P_v direction made outward)
    shading_normal: np.ndarray  # the normal turned to face the viewer (two-sided surfaces)
    backface: np.ndarray      # True where the ray hit the surface from the inside / below
    u: np.ndarray
    v: np.ndarray
    dpdu: np.ndarray
    dpdv: np.ndarray
    dudx: np.ndarray
    dudy: np.ndarray
    dvdx: np.ndarray
    dvdy: np.ndarray
    direction: np.ndarray     # unit ray direction per pixel


def tangents(shape: str, u, v):
    """Surface tangents (P_u, P_v), each (..., 3), from ``mapping``.

    Uses ``mapping.<shape>.tangents(u, v)``; when the module does not offer it,
    falls back to central differences of ``forward`` (step 1e-6, error ~1e-12).
    """
    mod = surface(shape)
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    fn = getattr(mod, "tangents", None)
    if fn is not None:
        pu, pv = fn(u, v)
        return (np.broadcast_to(np.asarray(pu, np.float64), u.shape + (3,)),
                np.broadcast_to(np.asarray(pv, np.float64), u.shape + (3,)))
    h = 1e-6
    pu = (mod.forward(u + h, v) - mod.forward(u - h, v)) / (2 * h)
    pv = (mod.forward(u, v + h) - mod.forward(u, v - h)) / (2 * h)
    return pu, pv


def _dot(a, b):
    """Row-wise dot product of (N, 3) arrays."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _solve_quadratic(a, b, c):
    """Both roots of a t^2 + b t + c = 0 (NaN where none), numerically stable."""
    disc = b * b - 4.0 * a * c
    ok = (disc >= 0.0) & (a != 0.0)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    # q has the sign of b so b + sign(b) sqrt(disc) never cancels.
    q = -0.5 * (b + np.where(b >= 0.0, sq, -sq))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = np.where(ok, q / np.where(a != 0, a, 1.0), np.nan)
        r2 = np.where(ok & (q != 0), c / np.where(q != 0, q, 1.0), r1)
    return np.minimum(r1, r2), np.maximum(r1, r2)


def _implicit(shape, p):
    """Implicit function f (zero on the surface) and its gradient."""
    if shape == "plane":
        return p[..., 2], np.broadcast_to(np.array([0.0, 0.0, 1.0]), p.shape)
    if shape == "cylinder":
        g = p.copy()
        g[..., 2] = 0.0
        return p[..., 0] ** 2 + p[..., 1] ** 2 - 1.0, 2.0 * g
    return np.einsum("...k,...k->...", p, p) - 1.0, 2.0 * p


def _ray_t(shape, o, d):
    """Nearest positive hit parameter per ray (inf for a miss)."""
    eps = 1e-9
    inf = np.full(d.shape[:-1], np.inf)
    if shape == "plane":
        dz = d[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -o[2] / dz
        return np.where((dz != 0) & (t > eps), t, inf)
    if shape == "cylinder":
        a = d[..., 0] ** 2 + d[..., 1] ** 2
        b = 2.0 * (o[0] * d[..., 0] + o[1] * d[..., 1])
        c = o[0] ** 2 + o[1] ** 2 - 1.0
        t0, t1 = _solve_quadratic(a, b, c + 0 * a)
        best = inf
        # The nearer root first; the farther one is the inner wall seen through an open end.
        for t in (t1, t0):
            z = o[2] + t * d[..., 2]
            ok = np.isfinite(t) & (t > eps) & (z >= 0.0) & (z <= 1.0)
            best = np.where(ok, t, best)
        return best
    a = np.einsum("...k,...k->...", d, d)
    b = 2.0 * (d @ o)
    c = float(o @ o) - 1.0
    t0, t1 = _solve_quadratic(a, b, c + 0 * a)
    best = inf
    for t in (t1, t0):
        best = np.where(np.isfinite(t) & (t > eps), t, best)
    return best


def _outward_normal(shape, p):
    if shape == "plane":
        return np.broadcast_to(np.array([0.0, 0.0, 1.0]), p.shape).copy()
    if shape == "cylinder":
        n = p.copy()
        n[..., 2] = 0.0
    else:
        n = p.copy()
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def _wrap_half(d):
    return d - np.round(d)


def _difference_derivatives(shape, mask, u, v):
    """(du/dx, du/dy, dv/dx, dv/dy) from neighbouring pixels' (u, v)."""
    out = []
    periodic = PERIODIC_U[shape]
    for arr, wrap in ((u, periodic), (v, False)):
        for axis in (1, 0):  # x = columns, y = rows
            fwd = np.zeros_like(arr)
            bwd = np.zeros_like(arr)
            okf = np.zeros(mask.shape, bool)
            okb = np.zeros(mask.shape, bool)
            sl_hi = [slice(None)] * 2
            sl_lo = [slice(None)] * 2
            sl_hi[axis] = slice(1, None)
            sl_lo[axis] = slice(None, -1)
            diff = arr[tuple(sl_hi)] - arr[tuple(sl_lo)]
            if wrap:
                diff = _wrap_half(diff)
            both = mask[tuple(sl_hi)] & mask[tuple(sl_lo)]
            fwd[tuple(sl_lo)] = diff
            okf[tuple(sl_lo)] = both
            bwd[tuple(sl_hi)] = diff
            okb[tuple(sl_hi)] = both
            n = okf.astype(float) + okb
            with np.errstate(invalid="ignore", divide="ignore"):
                val = np.where(n > 0, (fwd * okf + bwd * okb) / np.maximum(n, 1), 0.0)
            out.append(np.where(mask, val, 0.0))
    dudx, dudy, dvdx, dvdy = out
    return dudx, dudy, dvdx, dvdy


def intersect(shape: str, origin, dirs, dDdx=None, dDdy=None, *,
              derivatives: str = "analytic", max_derivative: float | None = None,
              compact: bool = False) -> Hits:
    """Intersect rays with one of the scene surfaces.

    Parameters
    ----------
    shape : {"plane", "cylinder", "sphere"}
    origin : (3,) array
        Common ray origin (a pinhole camera's eye).
    dirs : (H, W, 3) array
        Unit ray directions.
    dDdx, dDdy : (H, W, 3) arrays, optional
        Derivatives of the directions per pixel step (``Camera.rays``). Needed
        for ``derivatives="analytic"``; without them the derivatives are 0.
    derivatives : {"analytic", "difference"}
        Ray differentials (exact to first order) or neighbour differences.
    max_derivative : float, optional
        Clip ``|du/dx|`` etc. to this (near the sphere's poles du/dx grows without
        bound). Default: no clipping (only non-finite values become 0).
    compact : bool
        Return only the hit rays: every field except ``mask`` is then an
        array over ``mask``'s True entries, in C order (``x[mask]`` of the full
        field), which saves the renderer a scatter and a gather. Needs
        ``derivatives="analytic"``.

    Returns
    -------
    Hits

    References
    ----------
    H. Igehy, "Tracing ray differentials", SIGGRAPH 1999.

    Examples
    --------
    >>> from render.camera import Camera
    >>> cam = Camera(position=(0, -4, 0), look_at=(0, 0, 0), up=(0, 0, 1), fov=40, size=8)
    >>> hits = intersect("sphere", *cam.rays())
    >>> bool(hits.mask[4, 4]), round(float(hits.t[4, 4]), 3)
    (True, 3.025)
    """
    if shape not in SHAPES:
        raise ValueError(f"shape must be one of {', '.join(SHAPES)}; got {shape!r}")
    if derivatives not in ("analytic", "difference"):
        raise ValueError(f"derivatives must be 'analytic' or 'difference'; got {derivatives!r}")
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    d = np.asarray(dirs, dtype=np.float64)
    if d.ndim < 2 or d.shape[-1] != 3:
        raise ValueError(f"dirs must have shape (..., 3), got {d.shape}")
    t = _ray_t(shape, o, d)
    mask = np.isfinite(t)
    # All further work is on the hit rays only (compressed), then scattered back.
    dh = d[mask]
    th = t[mask]
    # One Newton step on f(o + t d) = 0 takes the root to the last bits of float64.
    ph = o + th[:, None] * dh
    f, g = _implicit(shape, ph)
    slope = _dot(g, dh)
    with np.errstate(divide="ignore", invalid="ignore"):
        th = th - np.where(slope != 0, f / np.where(slope != 0, slope, 1.0), 0.0)
    ph = o + th[:, None] * dh
    if shape == "plane":
        ph[:, 2] = 0.0  # exactly on z = 0
    if th.size:
        mod = surface(shape)
        nh = _outward_normal(shape, ph)
        uh, vh = mod.inverse(ph)
        uh = np.asarray(uh, np.float64).reshape(-1)
        vh = np.asarray(vh, np.float64).reshape(-1)
        puh, pvh = tangents(shape, uh, vh)
    else:
        nh = np.zeros((0, 3))
        uh = vh = np.zeros(0)
        puh = pvh = np.zeros((0, 3))
    dn = _dot(dh, nh)
    bh = dn > 0

    derivs_h = None
    if derivatives == "analytic" and dDdx is not None and dDdy is not None:
        e = _dot(puh, puh)
        fff = _dot(puh, pvh)
        gg = _dot(pvh, pvh)
        det = e * gg - fff * fff
        good = (det > 1e-300) & (np.abs(dn) > 1e-12)
        safe_det = np.where(good, det, 1.0)
        safe_dn = np.where(good, dn, 1.0)
        derivs_h = []
        for dD in (dDdx, dDdy):
            dDh = np.asarray(dD, np.float64)[mask]
            dP = th[:, None] * (dDh - dh * (_dot(dDh, nh) / safe_dn)[:, None])
            a1 = _dot(puh, dP)
            a2 = _dot(pvh, dP)
            derivs_h.append(np.where(good, (gg * a1 - fff * a2) / safe_det, 0.0))
            derivs_h.append(np.where(good, (e * a2 - fff * a1) / safe_det, 0.0))

    lim = np.inf if max_derivative is None else float(max_derivative)

    def clean(a):
        return np.clip(np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0), -lim, lim)

    if compact:
        if derivatives != "analytic":
            raise ValueError("compact=True needs derivatives='analytic'")
        if derivs_h is None:
            derivs_h = [np.zeros(th.shape)] * 4
        dudx, dvdx, dudy, dvdy = (clean(x) for x in derivs_h)
        return Hits(shape=shape, mask=mask, t=th, point=ph, normal=nh,
                    shading_normal=np.where(bh[:, None], -nh, nh), backface=bh, u=uh, v=vh,
                    dpdu=puh, dpdv=pvh, dudx=dudx, dudy=dudy, dvdx=dvdx, dvdy=dvdy, direction=dh)

    def full(vals, fill=0.0):
        out = np.full(mask.shape + vals.shape[1:], fill, dtype=vals.dtype)
        out[mask] = vals
        return out

    t = full(th, np.inf)
    p = full(ph)
    n_out = full(nh)
    backface = full(bh, False)
    n_shade = np.where(backface[..., None], -n_out, n_out)
    u = full(uh)
    v = full(vh)
    pu = full(puh)
    pv = full(pvh)
    zeros = np.zeros(mask.shape)
    if derivs_h is not None:
        dudx, dvdx, dudy, dvdy = (full(x) for x in derivs_h)
    elif derivatives == "difference":
        dudx, dudy, dvdx, dvdy = _difference_derivatives(shape, mask, u, v)
    else:
        dudx = dudy = dvdx = dvdy = zeros
    dudx, dudy, dvdx, dvdy = (clean(a) for a in (dudx, dudy, dvdx, dvdy))
    return Hits(shape=shape, mask=mask, t=t, point=p, normal=n_out, shading_normal=n_shade,
                backface=backface, u=u, v=v, dpdu=pu, dpdv=pv, dudx=dudx, dudy=dudy,
                dvdx=dvdx, dvdy=dvdy, direction=d)


def cast(camera, shape: str, *, offset=(0.5, 0.5), derivatives: str = "analytic") -> Hits:
    """Cast ``camera``'s primary rays (through ``offset`` in each pixel) at ``shape``.

    Examples
    --------
    >>> from render.camera import Camera
    >>> hits = cast(Camera(size=16), "cylinder")
    >>> hits.mask.shape
    (16, 16)
    """
    o, d, ddx, ddy = camera.rays(offset=offset)
    return intersect(shape, o, d, ddx, ddy, derivatives=derivatives)
