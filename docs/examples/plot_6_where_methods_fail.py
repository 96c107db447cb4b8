"""
Where methods fail
==================

Every result ends with five failure flags (``garbage``, ``seams``, ``structure``,
``verbatim``, ``repetition``), computed from its provenance map and samples of its patches,
and :func:`synth.detect.describe_flags` turns them into the one-line warning the command
line prints. Three known failures, reproduced on the bundled brick sample (a 64 px crop),
next to a run with sensible settings:

* quilting with blocks much smaller than a brick breaks and misaligns the bricks;
* graph cut with tiny patches placed at random is a mosaic with visible seams;
* exact Efros-Leung with a window of a third of the exemplar can lock in and copy one large
  piece verbatim. It is a matter of chance: on this exemplar seed 1 locks in, seed 0 does not
  (over seeds, 20-40 % of runs with an output no larger than the exemplar lock in).

The failure pages of the documentation measure the detectors on 40 cases, the ten of them on
regular exemplars again with the default ``period=True``, and a photo set
(``python benchmarks/stability.py``).
"""

import matplotlib.pyplot as plt

import synth
from synth import detect
from texsynth.bundled import load_sample

brick = load_sample("brick")[:64, :64]
cases = [
    ("graph cut, defaults", "graphcut", 128, {}),
    ("quilting, block=6", "quilting", 128, {"block": 6}),
    ("graph cut, patch=6, random", "graphcut", 128, {"patch": 6, "placement": "random"}),
    ("Efros-Leung, window=23, seed 1", "efros-leung", 64, {"window": 23, "seed": 1}),
]
results = []
for title, method, side, params in cases:
    params = {"seed": 0, **params}
    res = synth.synthesize(brick, (side, side), method=method, **params)
    results.append((title, res))
    raised = [f for f, v in res.flags.items() if v] or ["none"]
    print(f"{title}: flags {', '.join(raised)}")
    message = detect.describe_flags(res.flags, res.diagnostics["failure_scores"], method=method,
                                    at_largest=res.diagnostics["at_largest"])
    if message:
        print("   ", message)

# %%
# The exemplar, then each output with the flags it raised.

fig, axes = plt.subplots(1, 5, figsize=(13, 3.2), gridspec_kw={"width_ratios": [64, 128, 128, 128, 64]})
axes[0].imshow(brick, cmap="gray", vmin=0, vmax=1)
axes[0].set_title("exemplar", fontsize=9)
for ax, (title, res) in zip(axes[1:], results):
    ax.imshow(res.image, cmap="gray", vmin=0, vmax=1)
    raised = ", ".join(f for f, v in res.flags.items() if v) or "no flag"
    ax.set_title(f"{title}\n{raised}", fontsize=9)
for ax in axes:
    ax.axis("off")
fig.tight_layout()
plt.show()
