"""Pinhole camera: primary rays and their screen-space differentials.

Pixel (row i, column j) is the square [j, j+1) x [i, i+1) on the image plane; its
ray goes through the centre (j + 0.5, i + 0.5). Row 0 is the top of the image
(the camera's ``up`` points towards row 0) and column 0 is its left edge. The
screen coordinates used for derivatives are x = column (rightwards) and
y = row (downwards), so ``d/dx`` is "one pixel to the right" and ``d/dy`` is
"one pixel down".
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from texcore.arrays import parse_size

__all__ = ["Camera"]


def _unit(v, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f"{name} must be a finite 3-vector, got {v!r}")
    n = float(np.linalg.norm(v))
    if n == 0.0:
        raise ValueError(f"{name} must not be the zero vector")
    return v / n


@dataclass
class Camera:
    """A pinhole camera.

    Parameters
    ----------
    position : 3-vector
        Eye point (world units).
    look_at : 3-vector
        Point the optical axis goes through; must differ from ``position``.
    up : 3-vector
        Approximate up direction; must not be parallel to the viewing direction.
    fov : float
        Vertical field of view in degrees, in (0, 180).
    size : int or (height, width)
        Image size in pixels (an int means square).

    Attributes
    ----------
    forward, right, true_up : ndarray (3,)
        Orthonormal camera frame (``right = forward x up``, right-handed world).

    References
    ----------
    H. Igehy, "Tracing ray differentials", SIGGRAPH 1999 (the differentials
    returned by :meth:`rays`).

    Examples
    --------
    >>> cam = Camera(position=(0, -4, 0), look_at=(0, 0, 0), up=(0, 0, 1), fov=30, size=(4, 6))
    >>> o, d, ddx, ddy = cam.rays()
    >>> d.shape, bool(np.allclose(np.linalg.norm(d, axis=-1), 1))
    ((4, 6, 3), True)
    """

    position: tuple = (0.0, -4.0, 0.0)
    look_at: tuple = (0.0, 0.0, 0.0)
    up: tuple = (0.0, 0.0, 1.0)
    fov: float = 30.0
    size: tuple | int = (256, 256)
    forward: np.ndarray = field(init=False, repr=False)
    right: np.ndarray = field(init=False, repr=False)
    true_up: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self.size = parse_size(self.size)
        pos = np.asarray(self.position, dtype=np.float64)
        if pos.shape != (3,) or not np.isfinite(pos).all():
            raise ValueError(f"position must be a finite 3-vector, got {self.position!r}")
        self.forward = _unit(np.asarray(self.look_at, float) - pos, "look_at - position")
        up = _unit(self.up, "up")
        right = np.cross(self.forward, up)
        if np.linalg.norm(right) < 1e-9:
            raise ValueError("up must not be parallel to the viewing direction (look_at - position)")
        self.right = right / np.linalg.norm(right)
        self.true_up = np.cross(self.right, self.forward)
        fov = float(self.fov)
        if not 0.0 < fov < 180.0:
            raise ValueError(f"fov must be in (0, 180) degrees, got {self.fov!r}")
        self.fov = fov

    @property
    def origin(self) -> np.ndarray:
        return np.asarray(self.position, dtype=np.float64)

    @property
    def pixel_pitch(self) -> float:
        """Side of one pixel on the image plane at unit distance from the eye."""
        return 2.0 * np.tan(np.radians(self.fov) / 2.0) / self.size[0]

    def directions(self, x, y) -> np.ndarray:
        """Unnormalised ray directions through screen points (x = column, y = row, in pixels).

        ``forward + (x - w/2) s right - (y - h/2) s up`` with ``s`` the pixel pitch;
        pixel centres are at half-integers.
        """
        h, w = self.size
        s = self.pixel_pitch
        x = np.asarray(x, dtype=np.float64)[..., None]
        y = np.asarray(y, dtype=np.float64)[..., None]
        return self.forward + (x - w / 2.0) * s * self.right - (y - h / 2.0) * s * self.true_up

    def rays(self, offset=(0.5, 0.5), rows=None):
        """Primary rays through every pixel, and their screen-space differentials.

        Parameters
        ----------
        offset : (dx, dy)
            Position inside each pixel, in pixels from its top-left corner;
            (0.5, 0.5) is the centre (supersampling passes other offsets).
        rows : (start, stop), optional
            Only these image rows (for rendering in bands of bounded memory).

        Returns
        -------
        origin : ndarray (3,)
            The eye point, shared by all rays.
        dirs : ndarray (H, W, 3)  (H = stop - start with ``rows``)
            Unit directions D.
        dDdx, dDdy : ndarray (H, W, 3)
            Derivatives of the unit direction with respect to the screen x and y
            (per pixel): for d the unnormalised direction,
            dD = (d.d) dd - (d.dd) d) / |d|^3 (Igehy 1999, eq. 9-10 for a pinhole).
        """
        h, w = self.size
        r0, r1 = (0, h) if rows is None else (int(rows[0]), int(rows[1]))
        if not 0 <= r0 < r1 <= h:
            raise ValueError(f"rows must satisfy 0 <= start < stop <= {h}, got {rows!r}")
        s = self.pixel_pitch
        # d = forward + a right + b up with (right, up, forward) orthonormal, so
        # |d|^2 = 1 + a^2 + b^2, d.dd/dx = s a and d.dd/dy = -s b: the differentials
        # in closed form, without per-pixel dot products.
        a = ((np.arange(w, dtype=np.float64) + offset[0]) - w / 2.0) * s
        b = -((np.arange(r0, r1, dtype=np.float64) + offset[1]) - h / 2.0) * s
        A, B = np.meshgrid(a, b)
        dd = 1.0 + A * A + B * B
        inv = 1.0 / np.sqrt(dd)
        d = (self.forward + A[..., None] * self.right + B[..., None] * self.true_up)
        dirs = d * inv[..., None]
        # dD/dx = s (right - a d / |d|^2) / |d|,  dD/dy = -s (up - b d / |d|^2) / |d|
        dDdx = s * (self.right - (A / dd)[..., None] * d) * inv[..., None]
        dDdy = -s * (self.true_up - (B / dd)[..., None] * d) * inv[..., None]
        return self.origin, dirs, dDdx, dDdy
