"""
Fill a hole
===========

Every method fills holes: pass ``mask`` (True where the image is to be synthesized) and
``None`` as the size. The known pixels come back bit-identical, with ``source`` pointing at
themselves; the hole is copied from known pixels only, and the step where the fill meets
the known pixels is blended in the gradient domain (``blend="auto"``; blended pixels get
``source = -1``). The command line takes the mask as an image:
``texsynth synth photo.png --mask hole.png -o filled.png``.

Exact Efros-Leung grows the hole from its border and is the slowest; pixel-fast and
quilting fill it in a fraction of a second.
"""

import time

import matplotlib.pyplot as plt
import numpy as np
from skimage import data

import synth

# A 192 px crop of scikit-image's gravel photo (CC0) with a round hole (14 % of it).
photo = data.gravel()[200:392, 200:392].astype(np.float32) / 255
yy, xx = np.mgrid[:192, :192]
hole = (yy - 96) ** 2 + (xx - 96) ** 2 < 40**2

fills = {}
for name, method in [("pixel-fast", synth.pixel_fast), ("quilting", synth.quilt)]:
    t = time.perf_counter()
    res = method(photo, None, mask=hole, seed=0)
    fills[name] = res
    known = np.array_equal(res.image[~hole], photo[~hole])
    raised = [f for f, v in res.flags.items() if v] or ["none"]
    print(f"{name:10s} {time.perf_counter() - t:5.2f} s  known pixels kept: {known}  "
          f"flags: {', '.join(raised)}")

# %%
# The input (the hole shown white), then each fill, and where pixel-fast's fill was
# blended (white: ``source == -1``, the pixels the gradient-domain correction changed).

shown = photo.copy()
shown[hole] = 1.0
blended = (fills["pixel-fast"].source[..., 0] < 0).astype(np.float32)
fig, axes = plt.subplots(1, 4, figsize=(12, 3.4))
panels = [(shown, "input with hole"), (fills["pixel-fast"].image, "pixel-fast"),
          (fills["quilting"].image, "quilting"), (blended, "pixel-fast: blended pixels")]
for ax, (image, title) in zip(axes, panels):
    ax.imshow(image, cmap="gray", vmin=0, vmax=1)
    ax.set_title(title)
    ax.axis("off")
fig.tight_layout()
plt.show()
