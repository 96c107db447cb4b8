"""The lecture's illumination model (Phong 1975, with Blinn's 1977 half vector).

    I = Ia Ka + sum over lights  Ip (Kd (N.L) + Ks (N.H)^n)       (Blinn-Phong)
    I = Ia Ka + sum over lights  Ip (Kd (N.L) + Ks (R.V)^n)       (Phong)

with N the unit normal, L the unit vector to the light, V the unit vector to
the eye, H = (L + V) / |L + V| and R = 2 (N.L) N - L. Negative dot products are
clamped to 0, and a light behind the surface (N.L <= 0) contributes nothing,
not even a highlight, so a surface facing away from every light is lit by the
ambient term alone. The texture colour is Kd; the specular colour is white
(Ks times 1 in every channel), as for plastic.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Light", "shade", "MODELS"]

MODELS = ("blinn", "phong")


@dataclass
class Light:
    """A light: directional (``direction`` towards the light) or a point (``position``).

    Parameters
    ----------
    direction : 3-vector, optional
        Direction from the surface towards a light at infinity.
    position : 3-vector, optional
        Position of a point light (exactly one of the two).
    intensity : float or per-channel sequence
        Ip.
    """

    direction: tuple | None = (-1.0, -1.0, 1.0)
    position: tuple | None = None
    intensity: float | tuple = 1.0

    def __post_init__(self):
        if (self.direction is None) == (self.position is None):
            raise ValueError("a Light needs exactly one of direction= or position=")
        vec = self.direction if self.direction is not None else self.position
        arr = np.asarray(vec, dtype=np.float64)
        if arr.shape != (3,) or not np.isfinite(arr).all():
            raise ValueError(f"light direction/position must be a finite 3-vector, got {vec!r}")
        if self.direction is not None and np.linalg.norm(arr) == 0:
            raise ValueError("light direction must not be the zero vector")
        if np.any(np.asarray(self.intensity, float) < 0):
            raise ValueError(f"light intensity must be >= 0, got {self.intensity!r}")

    def to_light(self, points: np.ndarray) -> np.ndarray:
        """Unit vectors L from ``points`` (..., 3) towards the light."""
        if self.direction is not None:
            d = np.asarray(self.direction, np.float64)
            return np.broadcast_to(d / np.linalg.norm(d), points.shape)
        d = np.asarray(self.position, np.float64) - points
        n = np.linalg.norm(d, axis=-1, keepdims=True)
        return d / np.where(n > 0, n, 1.0)


def _dot(a, b):
    return np.einsum("...k,...k->...", a, b)[..., None]


def _unit(a):
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    return a / np.where(n > 0, n, 1.0)


def shade(normal, to_eye, lights, *, kd, ka=None, ks: float = 0.3, shininess: float = 32.0,
          ia: float = 1.0, model: str = "blinn", points=None) -> np.ndarray:
    """Evaluate the illumination model per pixel (vectorised).

    Parameters
    ----------
    normal : (..., 3)
        Unit surface normals N (normalised again here for safety).
    to_eye : (..., 3) or (3,)
        Vectors from the surface towards the eye (V; normalised here).
    lights : Light or sequence of Light
        One or more lights (their contributions add).
    kd : float or (..., C)
        Diffuse reflectance, e.g. the filtered texture colour.
    ka : float or (..., C), optional
        Ambient reflectance; defaults to ``kd`` (the texture colour lit by Ia).
    ks : float
        Specular reflectance (white highlight), >= 0.
    shininess : float
        Phong exponent n, > 0.
    ia : float
        Ambient intensity Ia, >= 0.
    model : {"blinn", "phong"}
        (N.H)^n (Blinn-Phong, the default) or (R.V)^n (Phong).
    points : (..., 3), optional
        Surface points; needed for point lights.

    Returns
    -------
    ndarray (..., C) float64, not clipped (values above 1 are possible).

    References
    ----------
    B. T. Phong, "Illumination for computer generated pictures", CACM 18(6), 1975.
    J. F. Blinn, "Models of light reflection for computer synthesized pictures",
    SIGGRAPH 1977.

    Examples
    --------
    >>> n = np.array([[0.0, 0.0, 1.0]])
    >>> shade(n, n, Light(direction=(0, 0, 1)), kd=0.5, ka=0.1, ks=0.2, ia=1.0)
    array([[0.8]])
    """
    if model not in MODELS:
        raise ValueError(f"model must be one of {', '.join(MODELS)}; got {model!r}")
    if not shininess > 0:
        raise ValueError(f"shininess must be > 0, got {shininess!r}")
    if ks < 0 or ia < 0:
        raise ValueError(f"ks and ia must be >= 0, got ks={ks!r}, ia={ia!r}")
    if isinstance(lights, Light):
        lights = [lights]
    n = _unit(np.asarray(normal, np.float64))
    v = _unit(np.broadcast_to(np.asarray(to_eye, np.float64), n.shape))
    kd = np.asarray(kd, np.float64)
    if kd.ndim == 0 or kd.shape == n.shape[:-1]:
        kd = np.broadcast_to(kd[..., None] if kd.ndim else kd.reshape(1), n.shape[:-1] + (1,))
    ka = kd if ka is None else np.asarray(ka, np.float64)
    if ka.ndim and ka.shape == n.shape[:-1]:
        ka = ka[..., None]
    pts = n if points is None else np.asarray(points, np.float64)
    out = ia * ka + np.zeros(n.shape[:-1] + (kd.shape[-1],))
    for light in lights:
        if light.position is not None and points is None:
            raise ValueError("point lights need points=")
        L = light.to_light(pts)
        ndl = _dot(n, L)
        lit = ndl > 0.0
        if model == "blinn":
            spec = _dot(n, _unit(L + v))
        else:
            r = 2.0 * ndl * n - L
            spec = _dot(r, v)
        spec = np.where(lit, np.maximum(spec, 0.0) ** shininess, 0.0)
        ip = np.asarray(light.intensity, np.float64)
        out = out + ip * (kd * np.maximum(ndl, 0.0) + ks * spec)
    return out
