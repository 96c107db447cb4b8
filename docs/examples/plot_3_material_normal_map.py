"""
A material set rendered with its normal map
===========================================

A material is several aligned maps (colour, tangent-space normal map, height). Synthesizing
each on its own would give maps that no longer line up. :func:`synth.synthesize_material`
runs the method once on a weighted stack of the maps and reads every map through the one
provenance, so each output pixel of every map is that map's pixel at the recorded source
(8 or 16 bit kept). Then :func:`render.render` shades the colour with the synthesized normal
map. On the command line:
``texsynth synth color.png --with normal=normal.png --with height=height.png -o out.png``
and ``texsynth render out.png --normal-map out-normal.png --shape sphere -o sphere.png``.
"""

import matplotlib.pyplot as plt
import numpy as np

import render
import synth
from texsynth.bundled import load_material

# The bundled procedural "cobbles" set (CC0): {name: (image, bit depth)}.
material = load_material()
maps = {name: image for name, (image, depth) in material.items()}
for name, (image, depth) in material.items():
    print(f"{name:7s} {image.shape} {depth}-bit")

out = synth.synthesize_material(maps, (192, 192), weights={"color": 1.0, "height": 0.5}, seed=0)
src = out.result.source
aligned = all(np.array_equal(out.maps[name][40, 50], maps[name][tuple(src[40, 50])])
              for name in maps if src[40, 50, 0] >= 0)
print("every map read through one provenance:", aligned)

flat = render.render(out.maps["color"], "sphere", size=(192, 192), repeat=(4, 2))
lit = render.render(out.maps["color"], "sphere", size=(192, 192), repeat=(4, 2), normal_map=out.maps["normal"])

# %%
# Top: the synthesized colour, normal and height maps (192 px from the 128 px set). Bottom:
# the colour on a sphere (repeated 4 x 2 times),
# without and with the synthesized normal map (OpenGL green, lit from the upper left).
#
# The cut is chosen on the colour and, at half the weight, the height; where two copies with
# different heights meet, the height map shows the join as a straight step (the panel at the
# top right). The exemplar is shown at the size of the outputs, so its cobbles look larger.

fig, axes = plt.subplots(2, 3, figsize=(9, 6.4))
for ax, name in zip(axes[0], ["color", "normal", "height"]):
    image = out.maps[name]
    ax.imshow(image, cmap="gray" if image.ndim == 2 else None)
    ax.set_title(f"synthesized {name}")
for ax, image, title in zip(axes[1], [flat, lit], ["colour only", "with its normal map"]):
    ax.imshow(np.clip(image, 0, 1))
    ax.set_title(title)
axes[1, 2].imshow(maps["color"])
axes[1, 2].set_title("exemplar colour")
for ax in axes.ravel():
    ax.axis("off")
fig.tight_layout()
plt.show()
