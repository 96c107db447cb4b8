"""
Speed against accuracy
======================

Each method trades time for quality through its parameters. Here a few settings of each
run on the bundled pebbles sample (96 px) to 128x128 (exact Efros-Leung, much slower, on a
48 px crop to 64x64), and each run is scored by patch coherence: the mean RMS distance of
every 7x7 output patch to its nearest exemplar patch (lower is better;
:func:`synth.metrics.patch_coherence`). Times are per output megapixel, on a log axis. This
is a miniature of ``texsynth bench -o DIR``, which sweeps the settings of every method's
specification and draws the same chart with its Pareto front (see the benchmarks page).
"""

import time

import matplotlib.pyplot as plt

import synth
from synth import metrics
from texsynth.bundled import load_sample

ex = load_sample("pebbles")
small = ex[:48, :48]
settings = [
    ("quilting", ex, 128, {"block": 8, "overlap": 3}),
    ("quilting", ex, 128, {"block": 16, "overlap": 5}),
    ("quilting", ex, 128, {"block": 32}),
    ("graphcut", ex, 128, {"patch": 32, "placement": "random", "refine": 0}),
    ("graphcut", ex, 128, {"patch": 32, "placement": "entire"}),
    ("graphcut", ex, 128, {}),
    ("pixel-fast", ex, 128, {"passes": 1}),
    ("pixel-fast", ex, 128, {}),
    ("pixel-fast", ex, 128, {"candidates": 4}),
    ("efros-leung", small, 64, {"window": 7}),
    ("efros-leung", small, 64, {"window": 11}),
]
# One small run of each method first, so that no timing below includes loading a module.
for method in synth.METHODS:
    synth.synthesize(small[:16, :16], (20, 20), method=method, seed=0)

rows = []
for method, exemplar, side, params in settings:
    t = time.perf_counter()
    res = synth.synthesize(exemplar, (side, side), method=method, seed=0, **params)
    seconds = time.perf_counter() - t
    coherence = metrics.patch_coherence(res.image, exemplar)["mean"]
    label = ", ".join(f"{k}={v}" for k, v in params.items()) or "defaults"
    raised = [f for f, v in res.flags.items() if v]
    rows.append((method, label + (" *" if raised else ""), seconds / (side * side / 1e6), coherence))
    print(f"{method:11s} {label:38s} {seconds:6.2f} s  coherence {coherence:.4f}  "
          f"flags: {', '.join(raised) or 'none'}")

# %%
# Lower left is better: fast and close to the exemplar. A star marks a run that raised a
# failure flag. Coherence rewards copying: on an exemplar this small, settings that copy
# large pieces score well even when the copies are visible (the ``verbatim`` and
# ``repetition`` flags say so), so read the chart with the flags and the pictures. The
# Efros-Leung points are on a smaller crop and are not directly comparable with the others.

colours = {"quilting": "tab:blue", "graphcut": "tab:orange", "pixel-fast": "tab:green",
           "efros-leung": "tab:red"}
fig, ax = plt.subplots(figsize=(7, 4.5))
for method, label, s_per_mpx, coherence in rows:
    ax.scatter(s_per_mpx, coherence, color=colours[method], s=40)
    ax.annotate(label, (s_per_mpx, coherence), fontsize=7, xytext=(4, 3), textcoords="offset points")
for method, colour in colours.items():
    ax.scatter([], [], color=colour, label=method)
ax.set_xscale("log")
ax.set_xlabel("seconds per output megapixel")
ax.set_ylabel("patch coherence (lower is better)")
ax.legend(fontsize=8)
fig.tight_layout()
plt.show()
