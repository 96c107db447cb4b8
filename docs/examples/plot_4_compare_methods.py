"""
Graph cut, quilting and pixel-fast side by side
===============================================

The three fast methods on the bundled pebbles sample (96 px) to 160x160, each with its
defaults except quilting's block (16 with an overlap of 5: the paper's 32 px blocks copy
large regions of this small exemplar verbatim). Every result carries its provenance map
(``result.source``: the exemplar pixel each output pixel was copied from), its failure
flags and its time. Graph cut and quilting copy large patches, so their provenance is made of
big smooth pieces; pixel-fast copies pixel by pixel, with coherence, so its pieces are smaller.
"""

import matplotlib.pyplot as plt
import numpy as np

import synth
from synth import metrics
from texsynth.bundled import load_sample

ex = load_sample("pebbles")
runs = {
    "graph cut": synth.graphcut(ex, (160, 160), seed=0),
    "quilting": synth.quilt(ex, (160, 160), block=16, overlap=5, seed=0),
    "pixel-fast": synth.pixel_fast(ex, (160, 160), seed=0),
}
for name, res in runs.items():
    coherence = metrics.patch_coherence(res.image, ex)["mean"]
    raised = [f for f, v in res.flags.items() if v] or ["none"]
    print(f"{name:10s} {res.elapsed:5.2f} s  coherence {coherence:.4f}  flags: {', '.join(raised)}")


def provenance_colours(source, shape):
    """Exemplar row -> red, column -> green: each copied piece is one smooth gradient."""
    h, w = shape
    rgb = np.zeros(source.shape[:2] + (3,), np.float32)
    ok = source[..., 0] >= 0
    rgb[..., 0] = np.where(ok, source[..., 0] / (h - 1), 0)
    rgb[..., 1] = np.where(ok, source[..., 1] / (w - 1), 0)
    rgb[..., 2] = np.where(ok, 0.5, 0)
    return rgb


# %%
# Top: the outputs (the exemplar, at the same scale, on the left). Bottom: their provenance.

fig, axes = plt.subplots(2, 4, figsize=(12, 6.2), gridspec_kw={"width_ratios": [96, 160, 160, 160]})
axes[0, 0].imshow(ex)
axes[0, 0].set_title("exemplar")
axes[1, 0].imshow(provenance_colours(np.stack(np.mgrid[:96, :96], -1), ex.shape[:2]))
axes[1, 0].set_title("exemplar coordinates")
for col, (name, res) in enumerate(runs.items(), start=1):
    axes[0, col].imshow(res.image)
    axes[0, col].set_title(f"{name} ({res.elapsed:.2f} s)")
    axes[1, col].imshow(provenance_colours(res.source, ex.shape[:2]))
    axes[1, col].set_title(f"{name}: provenance")
for ax in axes.ravel():
    ax.axis("off")
fig.tight_layout()
plt.show()
