"""
Make a photo tile
=================

A photo repeated on a wall shows its borders: the right edge does not continue into the
left one. :func:`synth.make_tileable` keeps the photo and rebuilds only a band across its
wrap borders, as a hole filled with toroidal neighbourhoods, so that the result tiles. The
pixels outside the band are bit for bit the photo's.

:mod:`mapping.tiling` measures the jumps across the wrap (a z-score against the image's own
neighbour steps; above 3 it does not tile). The command line does the same with
``texsynth seamless PHOTO -o OUT --band N`` and ``texsynth tiling OUT``.
"""

import matplotlib.pyplot as plt
import numpy as np
from skimage import data

import synth
from mapping import tiling

# 160 px crops of scikit-image's gravel and brick photos (CC0), as float32 in [0, 1].
photos = {
    "gravel": data.gravel()[100:260, 150:310].astype(np.float32) / 255,
    "brick": data.brick()[100:260, 150:310].astype(np.float32) / 255,
}
own = np.stack(np.mgrid[:160, :160], axis=-1)
tiles = {}
for name, photo in photos.items():
    result = synth.make_tileable(photo, band=20, seed=0)
    tiles[name] = result.image
    kept = np.all(result.source == own, axis=-1)
    print(f"{name}: {kept.mean():.0%} of the pixels kept bit for bit:",
          np.array_equal(result.image[kept], photo[kept]))
    for label, image in [("photo", photo), ("make_tileable", result.image)]:
        ok, reasons = tiling.verdict(tiling.tiling_scores(image))
        seams = [r.split(":")[0].removeprefix("FAIL ") for r in reasons if r.startswith("FAIL")]
        print(f"    {label:14s} tiles: {ok}" + (f"  (fails: {'; '.join(seams)})" if seams else ""))
    raised = [f for f, v in result.flags.items() if v] or ["none"]
    print(f"    flags of the band: {', '.join(raised)}")

# %%
# Each image tiled 2x2, so the wrap borders meet as a cross in the middle. On gravel the
# cross of hard edges disappears. On brick the rebuilt band breaks bricks where it crosses
# them, which is what its ``structure`` flag reports (the hole-filling page measures the
# bands of every method on three photos): look at the result before you use it.

fig, axes = plt.subplots(2, 2, figsize=(8, 8))
for row, name in enumerate(photos):
    for col, (image, title) in enumerate([(photos[name], "photo"), (tiles[name], "make_tileable")]):
        axes[row, col].imshow(np.tile(image, (2, 2)), cmap="gray", vmin=0, vmax=1)
        axes[row, col].set_title(f"{name}: {title}, tiled 2x2")
        axes[row, col].axis("off")
fig.tight_layout()
plt.show()
