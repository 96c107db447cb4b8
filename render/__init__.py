"""Ray casting, shading and bump mapping for one textured object.

Modules
-------
camera
    Pinhole camera, primary rays and their differentials.
intersect
    Analytic ray intersection with the plane, the cylinder and the sphere, with
    (u, v) and the screen-space derivatives du/dx, du/dy, dv/dx, dv/dy.
shading
    The Phong / Blinn-Phong illumination model.
bump
    Blinn's bump mapping from a height image or function.
normal_map
    Tangent-space normal maps (OpenGL or DirectX green) in the surface frame.
scene
    :func:`render`, the convenience used by the CLI, the report and the demo.
"""
from __future__ import annotations

from . import normal_map
from .bump import bump_normals, height_field, height_gradient, perturb_normal
from .camera import Camera
from .intersect import SHAPES, Hits, cast, intersect
from .scene import FILTERS, View, default_repeat, default_view, render
from .shading import Light, shade

__all__ = [
    "Camera", "Hits", "SHAPES", "intersect", "cast", "Light", "shade",
    "bump_normals", "height_field", "height_gradient", "perturb_normal", "normal_map",
    "render", "View", "default_view", "default_repeat", "FILTERS",
]
