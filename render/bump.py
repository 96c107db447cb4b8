"""Bump mapping (Blinn 1978): normals perturbed by a height field F(u, v).

Derivation (and the normalisation). Displace the surface along its unit normal,
P' = P + F n, where N = P_u x P_v is the unnormalised normal and n = N / |N|.
Then P'_u = P_u + F_u n + F n_u and likewise for v. For small F the terms
F n_u, F n_v are dropped (Blinn's approximation), and with n x n = 0

    N' = P'_u x P'_v ~ N + F_u (n x P_v) + F_v (P_u x n).

The cross products take the *unit* normal n. Written with the unnormalised
N, as Blinn does, that is

    N' = N + (F_u (N x P_v) + F_v (P_u x N)) / |N|,

and dividing by |N| gives the form used here for a unit normal n:

    n' ~ n + (F_u (n x P_v) + F_v (P_u x n)) / |P_u x P_v|,   then n' / |n'|.

Using the formula with N unnormalised but without the 1 / |N| (or with a unit
n but without the 1 / |P_u x P_v|) scales the bumps by |P_u x P_v|, which is not
even constant over a sphere; ``tests/test_bump.py`` checks the difference.

Neglected terms: F n_u and F n_v. On a plane n_u = n_v = 0 and the formula is
exact (up to the finite differences for F_u, F_v). On the unit sphere n_u = P_u,
n_v = P_v, so the exact displaced normal is n + g / (1 + F) with g the
perturbation above: the angle error is at most |g| |F| / (1 - |F|), i.e. O(F).
The central differences add O(h^2 F''') to F_u and F_v.

Where F comes from an image (e.g. the luminance of a texture), F_u and F_v are
central differences one texel apart in texture space, read through the texture
sampler with ``wrap="repeat"`` so that they wrap across the u = 0 seam.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from texcore.colour import luminance

__all__ = ["height_field", "height_gradient", "perturb_normal", "bump_normals", "luminance"]


def height_field(source, *, scale: float = 1.0) -> tuple[Callable, float | tuple[float, float]]:
    """Make a height function F(u, v) = scale * h(u, v) and its natural step.

    Parameters
    ----------
    source : array (H, W[, C]) or callable
        An image (its luminance, bilinearly interpolated with wrap-around, via
        ``mapping.filtering.sample``), or a function ``h(u, v) -> array``.
    scale : float
        Height in world units per unit of ``h`` (for images: per unit of luminance).

    Returns
    -------
    F : callable (u, v) -> ndarray
    step : float or (float, float)
        Step for central differences: one texel, (1 / W, 1 / H) in (u, v), for
        an image; 1e-4 for a function.

    Examples
    --------
    >>> F, h = height_field(lambda u, v: np.sin(2 * np.pi * u), scale=0.1)
    >>> round(float(F(np.array(0.25), np.array(0.0))), 6), h
    (0.1, 0.0001)
    """
    scale = float(scale)
    if not np.isfinite(scale):
        raise ValueError(f"bump scale must be finite, got {scale!r}")
    if callable(source):
        return (lambda u, v: scale * np.asarray(source(u, v), np.float64)), 1e-4
    from texcore.arrays import as_image
    from mapping.filtering import sample

    img, _ = as_image(source, name="height image")
    lum = luminance(img).astype(np.float32)

    def F(u, v):
        u = np.asarray(u, np.float64)
        v = np.asarray(v, np.float64)
        s = np.asarray(sample(lum, u, v, filter="bilinear", wrap="repeat"), np.float64)
        return scale * s.reshape(u.shape)

    return F, (1.0 / lum.shape[1], 1.0 / lum.shape[0])


def height_gradient(F: Callable, u, v, *, step=1e-4):
    """(F_u, F_v) by central differences of step ``step`` in texture space.

    ``step`` is one number or a pair (step in u, step in v). Error
    O(step^2 F'''); the function (or the wrapping sampler) takes care of
    the seam, so the difference across u = 0 is as good as anywhere else.

    Examples
    --------
    >>> fu, fv = height_gradient(lambda u, v: u * u + 3 * v, np.array(0.5), np.array(0.0))
    >>> round(float(fu), 9), round(float(fv), 9)
    (1.0, 3.0)
    """
    hu, hv = (step, step) if np.ndim(step) == 0 else tuple(step)
    if not (hu > 0 and hv > 0):
        raise ValueError(f"step must be > 0, got {step!r}")
    u = np.asarray(u, np.float64)
    v = np.asarray(v, np.float64)
    fu = (F(u + hu, v) - F(u - hu, v)) / (2.0 * hu)
    fv = (F(u, v + hv) - F(u, v - hv)) / (2.0 * hv)
    return fu, fv


def perturb_normal(normal, dpdu, dpdv, fu, fv) -> np.ndarray:
    """Blinn's perturbed unit normal from the unit normal and the tangents.

    Parameters
    ----------
    normal : (..., 3)
        Unit normal n of the unperturbed surface (its sign picks the side).
    dpdu, dpdv : (..., 3)
        Tangents P_u, P_v (the same parameterisation as F).
    fu, fv : (...)
        Height derivatives F_u, F_v.

    Returns
    -------
    (..., 3) unit normals ``n' ~ n + (F_u (n x P_v) + F_v (P_u x n)) / |P_u x P_v|``
    for the surface displaced by F along ``normal`` (the perturbation changes
    sign where P_u x P_v points against ``normal``).

    References
    ----------
    J. F. Blinn, "Simulation of wrinkled surfaces", SIGGRAPH 1978.

    Examples
    --------
    >>> n = np.array([0.0, 0.0, 1.0]); pu = np.array([1.0, 0, 0]); pv = np.array([0, 1.0, 0])
    >>> np.round(perturb_normal(n, pu, pv, 1.0, 0.0), 4)   # slope 1 in u tilts by 45 degrees
    array([-0.7071,  0.    ,  0.7071])
    """
    n = np.asarray(normal, np.float64)
    pu = np.asarray(dpdu, np.float64)
    pv = np.asarray(dpdv, np.float64)
    fu = np.asarray(fu, np.float64)[..., None]
    fv = np.asarray(fv, np.float64)[..., None]
    cross = np.cross(pu, pv)
    area = np.linalg.norm(cross, axis=-1, keepdims=True)
    # Degenerate parameterisation (the sphere's poles): no perturbation there.
    ok = area > 1e-12
    # P_u x P_v may point against n (e.g. a latitude running north to south);
    # the displacement is along n either way, so the perturbation takes that sign.
    sign = np.where(np.einsum("...k,...k->...", cross, n)[..., None] < 0, -1.0, 1.0)
    d = sign * (fu * np.cross(n, pv) + fv * np.cross(pu, n)) / np.where(ok, area, 1.0)
    out = n + np.where(ok, d, 0.0)
    length = np.linalg.norm(out, axis=-1, keepdims=True)
    return out / np.where(length > 0, length, 1.0)


def bump_normals(normal, dpdu, dpdv, u, v, height, *, scale: float = 1.0,
                 step=None) -> np.ndarray:
    """Perturbed unit normals at texture coordinates (u, v) for a height source.

    ``height`` is an image or a function of (u, v) (see :func:`height_field`);
    F = scale * height. ``normal`` is the outward unit normal; pass the
    viewer-facing one to bump the side that is seen.

    Examples
    --------
    >>> n = np.array([[0.0, 0.0, 1.0]]); pu = np.array([[1.0, 0, 0]]); pv = np.array([[0, 1.0, 0]])
    >>> out = bump_normals(n, pu, pv, np.array([0.0]), np.array([0.0]), lambda u, v: u, scale=1.0)
    >>> np.round(out, 4)
    array([[-0.7071,  0.    ,  0.7071]])
    """
    F, h = height_field(height, scale=scale)
    fu, fv = height_gradient(F, u, v, step=h if step is None else step)
    return perturb_normal(normal, dpdu, dpdv, fu, fv)
