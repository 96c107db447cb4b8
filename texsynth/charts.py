"""Speed-versus-accuracy charts of sweep records (matplotlib, Agg backend).

Two panels share a log time axis: patch coherence error (garbage, seams) and
patch completeness error (missing content, low variety), both lower-is-better.
Each method and setting is one marker (averaged over exemplars); the Pareto
front, the settings no other setting beats on both time and error, is joined by
a dashed line and ringed.
"""
from __future__ import annotations

import io
import math
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import synth  # noqa: E402

from .io import atomic_write_bytes  # noqa: E402

__all__ = ["metric_key", "pareto_front", "aggregate", "speed_accuracy_figure", "speed_accuracy_chart",
           "chart_png_bytes", "METHOD_STYLE"]

#: Colours and markers handed to the methods in the order of synth.METHODS.
_PALETTE = (("#d62728", "o"), ("#ff7f0e", "s"), ("#2ca02c", "^"), ("#1f77b4", "D"), ("#9467bd", "v"),
            ("#8c564b", "X"), ("#e377c2", "p"), ("#17becf", "h"))
#: Colour and marker of each method (the peer in black).
METHOD_STYLE = {**dict(zip(synth.METHODS, _PALETTE)), "texture-synthesis": ("#111111", "*")}


def metric_key(records: list[dict], word: str) -> str | None:
    """The record key of a metric family, e.g. ``"coherence"`` -> ``"coherence_mean"``.

    Prefers the key containing ``word`` and ``mean``; ``None`` if no record has one.
    """
    keys = []
    for rec in records:
        keys += [k for k in rec if word in k and k not in keys and not k.startswith("flag_")]
    if not keys:
        return None
    means = [k for k in keys if "mean" in k]
    return min(means or keys, key=len)


def pareto_front(x, y) -> list[int]:
    """Indices of the points not dominated in (x, y), both minimised, sorted by x.

    Examples
    --------
    >>> pareto_front([1, 2, 3, 4], [4, 2, 3, 1])
    [0, 1, 3]
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    order = sorted(range(len(x)), key=lambda i: (x[i], y[i]))
    front, best = [], math.inf
    for i in order:
        if y[i] < best:
            front.append(i)
            best = y[i]
    return front


def _time_axis(records):
    sizes = {(r.get("height"), r.get("width")) for r in records}
    if len(sizes) <= 1:
        return "time_s", "wall time (s, log scale)"
    return "s_per_mpx", "wall time per output megapixel (s/MP, log scale; sizes differ)"


def aggregate(records: list[dict], ykey: str, xkey: str = "time_s") -> list[dict]:
    """One point per (method, setting): the mean of ``xkey`` and ``ykey`` over exemplars.

    Records with an error or a missing value are left out.
    """
    groups = defaultdict(list)
    for r in records:
        x, y = r.get(xkey), r.get(ykey)
        if r.get("error") or x is None or y is None or not (x > 0) or not math.isfinite(y):
            continue
        groups[(r["method"], r["setting"])].append((x, y))
    return [
        {"method": m, "setting": s, "x": float(np.mean([p[0] for p in v])),
         "y": float(np.mean([p[1] for p in v])), "n": len(v)}
        for (m, s), v in groups.items()
    ]


def speed_accuracy_figure(records: list[dict], *, title: str | None = None):
    """A matplotlib Figure of the two speed-versus-accuracy panels.

    Each method and setting gets a number, drawn next to its markers and
    explained in the legend on the right (labels in the plot would overlap where
    settings cluster).

    References
    ----------
    Simakov, Caspi, Shechtman, Irani. Summarizing Visual Data Using Bidirectional
    Similarity. CVPR 2008 (coherence and completeness).

    Examples
    --------
    >>> recs = [{"method": "graphcut", "setting": "patch=32", "time_s": 0.2, "height": 64,
    ...          "width": 64, "coherence_mean": 0.01, "completeness_mean": 0.02}]
    >>> len(speed_accuracy_figure(recs).axes)
    2
    """
    xkey, xlabel = _time_axis(records)
    panels = [(metric_key(records, "coherence"), "patch coherence error"),
              (metric_key(records, "completeness"), "patch completeness error")]
    # Fixed margins: constrained layout costs more than the drawing itself.
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8), dpi=110)
    fig.subplots_adjust(left=0.06, right=0.74, bottom=0.14, top=0.87, wspace=0.24)
    ids: dict[tuple[str, str], int] = {}
    for r in records:
        ids.setdefault((r.get("method"), r.get("setting")), len(ids) + 1)
    plotted = set()
    for ax, (ykey, ylabel) in zip(axes, panels):
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"{ylabel} (lower is better)")
        if ykey:
            ax.set_title(ykey, fontsize=9, color="0.35", loc="left")
        ax.grid(True, which="both", alpha=0.25)
        pts = aggregate(records, ykey, xkey) if ykey else []
        if not pts:
            ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes, color="0.4")
            continue
        ax.set_xscale("log")
        for p in pts:
            colour, marker = METHOD_STYLE.get(p["method"], ("#7f7f7f", "P"))
            ax.scatter(p["x"], p["y"], c=colour, marker=marker, s=110 if marker == "*" else 50,
                       edgecolors="white", linewidths=0.6, zorder=3)
            ax.annotate(str(ids[(p["method"], p["setting"])]), (p["x"], p["y"]), textcoords="offset points",
                        xytext=(5, 3), fontsize=7.5, color=colour, fontweight="bold")
            plotted.add((p["method"], p["setting"]))
        front = pareto_front([p["x"] for p in pts], [p["y"] for p in pts])
        fx, fy = [pts[i]["x"] for i in front], [pts[i]["y"] for i in front]
        ax.plot(fx, fy, ls="--", c="0.35", lw=1.1, drawstyle="steps-post", zorder=2)
        ax.scatter(fx, fy, s=190, facecolors="none", edgecolors="0.2", linewidths=1.1, zorder=4)
        xs = [p["x"] for p in pts]
        ax.set_xlim(min(xs) / 1.6, max(xs) * 1.8)
    handles, labels = [], []
    for (method, setting), i in ids.items():
        if (method, setting) not in plotted:
            continue
        colour, marker = METHOD_STYLE.get(method, ("#7f7f7f", "P"))
        handles.append(plt.Line2D([], [], ls="", marker=marker, color=colour, markersize=8 if marker == "*" else 6))
        labels.append(f"{i:>2}  {method} · {setting}")
    if handles:
        handles.append(plt.Line2D([], [], ls="--", c="0.35", marker="o", markersize=10, mfc="none", mec="0.2"))
        labels.append("Pareto front (nothing is both\nfaster and better)")
        fig.legend(handles, labels, loc="center left", bbox_to_anchor=(0.755, 0.5), fontsize=8,
                   frameon=False, handletextpad=0.4, labelspacing=0.45)
    fig.suptitle(title or "Speed versus accuracy", fontsize=11)
    sizes = sorted({(r.get("height"), r.get("width")) for r in records if r.get("height")}, reverse=True)
    if len(sizes) > 1:
        listed = ", ".join(f"{w}x{h}" for h, w in sizes)
        fig.text(0.06, 0.01, f"Output sizes differ ({listed}): time is per output megapixel, and a smaller "
                 "output cannot hold all of the exemplar, so its completeness error is higher by construction.",
                 fontsize=7.5, color="0.35")
    return fig


def speed_accuracy_chart(records: list[dict], out_base, *, title: str | None = None) -> list[Path]:
    """Write the chart as ``<out_base>.png`` and ``<out_base>.svg``.

    Parameters
    ----------
    records : list of dict
        Sweep records (see :func:`texsynth.sweep.run_sweep`).
    out_base : str or Path
        Path without extension, e.g. ``DIR / "speed_accuracy"``.
    title : str, optional
        Figure title.

    Returns
    -------
    list of Path
        The PNG and the SVG.

    Examples
    --------
    >>> recs = [{"method": "quilting", "setting": "block=16", "time_s": 0.5, "height": 64,
    ...          "width": 64, "coherence_mean": 0.1, "completeness_mean": 0.2}]
    >>> [p.suffix for p in speed_accuracy_chart(recs, "/tmp/chart")]   # doctest: +SKIP
    ['.png', '.svg']
    """
    base = Path(out_base)
    if base.suffix.lower() in (".png", ".svg"):
        base = base.with_suffix("")
    fig = speed_accuracy_figure(records, title=title)
    try:
        paths = [base.with_name(base.name + ".png"), base.with_name(base.name + ".svg")]
        for path in paths:
            buf = io.BytesIO()
            fig.savefig(buf, format=path.suffix[1:])
            atomic_write_bytes(path, buf.getvalue())
    finally:
        plt.close(fig)
    return paths


def chart_png_bytes(records: list[dict], *, title: str | None = None, dpi: int = 90) -> bytes:
    """The chart as PNG bytes (for embedding in a report)."""
    fig = speed_accuracy_figure(records, title=title)
    try:
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return buf.getvalue()
