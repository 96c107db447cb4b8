"""The material section of the demo report: a colour + normal + height set synthesized as one.

The bundled "cobbles" material (``samples/material``, CC0, drawn by
``samples/make_samples.py``) is synthesized as a set (one provenance for all
maps: whole stones placed by :func:`synth.compose.cells.synthesize_cells`, or a
method through :func:`synth.compose.material.synthesize_material`), written
next to the report (``material-color.png``, ``material-normal.png``,
``material-height.png`` at 16 bit), checked bit for bit against the exemplar
at the recorded source, and rendered on a sphere and a cylinder with the
synthesized normal map (tangent space, OpenGL green, ``render(normal_map=)``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["material_section", "MATERIAL_FILES"]

#: The files the section writes next to the report.
MATERIAL_FILES = ("material-color.png", "material-normal.png", "material-height.png")
#: The method the demo synthesizes the cobbles with: whole-cell placement
#: (:func:`synth.compose.cells.synthesize_cells`). A pixel cut between two copies of
#: irregular stones crosses stones (their mortar networks meet at points), so graph cut
#: (the default) and quilting cut straight through stones on every setting tried, and
#: pixel-fast leaves fragments (issue 24; ``benchmarks/demo_material_sweep.py``).
DEMO_MATERIAL_METHOD = "cells"
_WHY = {
    "cells": "The stones are placed whole: copies of the exemplar are laid window by window as graph "
             "cut lays patches, but the cut between copies runs over whole stones (a minimum cut "
             "choosing which stones stay), and gaps get single stones or mortar. Graph cut, the "
             "toolkit's default, is not used here: any pixel seam between two copies of these "
             "irregular stones runs through stones. ",
    "pixel-fast": "Pixel-fast is used here: graph cut's patches and quilting's blocks on this 128 px set "
                  "of irregular stones leave straight cuts through stones (their seams flag is raised). "
                  "Pixel-fast leaves no straight cut, but some of its stones are fragments or lose part "
                  "of their mortar (the height map shows it most), which no detector flags. ",
}


def material_section(out_dir, *, size, seed: int = 0, render_size: int = 160,
                     method: str = "graphcut") -> str:
    """Synthesize the bundled material, write its maps into ``out_dir``; return the HTML section.

    Parameters
    ----------
    out_dir : str or Path
        Existing folder (the report's).
    size : (int, int) or None
        Output (height, width) of the maps; None: twice the material's side.
    seed : int
    render_size : int
        Side of the sphere and cylinder views.
    method : str
        A method of :data:`synth.METHODS`, or ``"cells"``
        (:func:`synth.compose.cells.synthesize_cells`).

    Returns
    -------
    str
        An HTML ``<section>`` for :func:`texsynth.report.build_report`'s ``extra_sections``.
    """
    import synth

    from ..bundled import load_material
    from ..material_set import write_image_set
    from .html import display_zoom, escape, figure

    out_dir = Path(out_dir)
    maps = load_material()
    images = {n: img for n, (img, _) in maps.items()}
    if size is None:
        size = (2 * images["color"].shape[0], 2 * images["color"].shape[1])
    # Height enters matching and cuts (the stones' shapes), the normals follow it.
    weights = {"color": 1, "height": 0.5}
    if method == "cells":
        from synth.compose.cells import synthesize_cells

        m = synthesize_cells(images, size, seed=seed, weights=weights)
    else:
        m = synth.synthesize_material(images, size, method=method, seed=seed, weights=weights, tileable=True)
    src = m.result.source
    exact = all(np.array_equal(m.maps[n], images[n][src[..., 0], src[..., 1]]) for n in images)
    files = write_image_set([(out_dir / f"material-{n}.png", m.maps[n], maps[n][1]) for n in images])
    from render.scene import render

    views = {shape: render(m.maps["color"], shape, size=render_size, normal_map=m.maps["normal"],
                           supersample=2)
             for shape in ("sphere", "cylinder")}
    zoom = display_zoom(images["color"].shape)
    h, w = size
    figs = [
        figure(images["color"], "exemplar colour", "exemplar: colour", zoom=zoom),
        figure(images["normal"], "exemplar normal map", "exemplar: normal map", zoom=zoom),
        figure(images["height"], "exemplar height", "exemplar: height (16 bit)", zoom=zoom),
        figure(m.maps["color"], "synthesized colour", f"set: colour {w}×{h}", zoom=zoom),
        figure(m.maps["normal"], "synthesized normal map", f"set: normal map {w}×{h}", zoom=zoom),
        figure(m.maps["height"], "synthesized height", f"set: height {w}×{h}", zoom=zoom),
    ]
    figs += [figure(v, f"material on a {s}", f"{s}, shaded with the set's normal map")
             for s, v in views.items()]
    verdict = ("every map is bit-exact at the recorded source" if exact
               else "MISMATCH: a map differs from the exemplar at the recorded source")
    return (
        '<section id="material"><h2>Material set: colour + normal map + height</h2>'
        '<p class="lead">A material is several maps aligned pixel for pixel. The bundled "cobbles" set '
        "(drawn procedurally by <code>samples/make_samples.py</code>, CC0) was synthesized as one: "
        + (f"{escape(method)} ran once on the weighted stack (colour 1, height 0.5, normal 0) and every map was "
           if method != "cells" else "the stones were found in the height map, placed whole, and every map was ")
        + "read through its provenance, so the stones of the colour, the normals and the height coincide. "
        f"{escape(_WHY.get(method, ''))}{escape(_cells_counts(m.result.diagnostics) if method == 'cells' else '')}"
        f"Check: {escape(verdict)}. Files: {', '.join(escape(p.name) for p in files)}. The views shade the "
        "synthesized colour with the synthesized normal map (tangent space, OpenGL green); the set "
        "is tileable, so the sphere and cylinder show no wrap seam.</p>"
        f'<div class="row">{"".join(figs)}</div></section>'
    )


def _cells_counts(diag: dict) -> str:
    """How often each exemplar stone recurs in the output, from the run's diagnostics."""
    used, placed = diag["exemplar_stones"], diag["stones"]
    slivers = f" (its {diag['slivers']} thin slivers are left out)" if diag["slivers"] else ""
    return f"Each of the exemplar's {used} stones{slivers} recurs {placed / used:.1f} times on average here. "
