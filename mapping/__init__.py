"""Texture mapping: parameterised surfaces, texture filtering, procedural textures, tileability.

Modules
-------
plane, cylinder, sphere
    ``forward(u, v) -> (..., 3)``, ``inverse(points) -> (u, v)``,
    ``tangents(u, v) -> (P_u, P_v)``, ``normal(u, v)``; float64, vectorised.
filtering
    ``sample(texture, u, v, *, filter=, wrap=, dudx=, dvdx=, dudy=, dvdy=)``,
    :class:`~mapping.filtering.MipMap`, :class:`~mapping.filtering.RipMap`,
    ``supersample_reference``. Orientation: u across columns (u = 0 at the left
    edge), v across rows with **v = 0 at the bottom row** of the image.
procedural
    checkerboard, Perlin noise (2-D, 3-D, periodic), fBm / turbulence, solid
    textures (marble, wood, stucco).
tiling
    ``tiling_scores(texture) -> dict`` and ``verdict(scores) -> (bool, reasons)``.
wang
    Wang and corner tile sets on the plane: hashed ``layout``, ``compose`` of any
    region, ``check_set`` of every adjacency, ``repeat_score``.

Submodules load lazily, so ``import mapping`` is cheap.
"""
from __future__ import annotations

import importlib

_SUBMODULES = ("plane", "cylinder", "sphere", "filtering", "procedural", "tiling", "wang")
SURFACES = ("plane", "cylinder", "sphere")

__all__ = [*_SUBMODULES, "SURFACES", "surface"]


def __getattr__(name):
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'mapping' has no attribute {name!r}")


def __dir__():
    return __all__


def surface(name: str):
    """The surface module called ``name`` (one of :data:`SURFACES`).

    Examples
    --------
    >>> surface("sphere").forward(0.0, 0.5).round(12)
    array([1., 0., 0.])
    """
    if name not in SURFACES:
        raise ValueError(f"unknown surface {name!r}; choose one of {', '.join(SURFACES)}")
    return importlib.import_module(f".{name}", __name__)
