"""A picture of the main failure modes for the README: exemplar | output, labelled.

Runs a handful of the failure-mode cases of ``benchmarks/stability.py`` and draws
each as the exemplar (at its true scale relative to the output) next to the
output, titled with the method, the setting and the flags the detectors raised.

    python benchmarks/failure_gallery.py [--quick] [-o docs/failures.png]

The cases on an exemplar with a lattice run with ``period=False`` as in the stability
benchmark (their titles say so); the last row shows three of them with the default.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

#: Case ids of benchmarks/stability.py shown in the README picture.
GALLERY = [
    "el-garbage", "el-verbatim", "el-checker",
    "quilt-seams", "gc-seams", "gc-good",
    "gc-repetition", "quilt-repetition", "pf-brick",
    "quilt-gradient", "gc-photo", "gc-stripes",
]
#: Case ids of the stability benchmark's second set shown below them (structured textures, noise).
GALLERY_SECOND = ["grid-quilt6", "grid-pf", "grid-gc", "blocks-quilt6", "parquet-quilt6", "wnoise-gc"]
#: The last row: cases above made again with the default (period=True), which keeps the lattice
#: (the rows above use period=False, ``stability.FORMER_PERIOD``, the outputs their labels judge).
GALLERY_PERIOD = ["grid-quilt6", "grid-pf", "blocks-quilt6"]


def _rgb(img: np.ndarray) -> np.ndarray:
    img = np.asarray(img, np.float32)
    if img.ndim == 2:
        img = img[..., None]
    if img.shape[2] == 1:
        img = np.repeat(img, 3, axis=2)
    return np.clip(img[..., :3], 0, 1)


def side_by_side(exemplar: np.ndarray, output: np.ndarray, gap: int = 4) -> np.ndarray:
    """Exemplar (top-left, same pixel scale) | output, on a white canvas."""
    ex, out = _rgb(exemplar), _rgb(output)
    h = max(ex.shape[0], out.shape[0])
    canvas = np.ones((h, ex.shape[1] + gap + out.shape[1], 3), np.float32)
    canvas[:ex.shape[0], :ex.shape[1]] = ex
    canvas[:out.shape[0], ex.shape[1] + gap:] = out
    return canvas


def montage(entries, path, *, ncols: int = 3, cell_inches: float = 3.6, suptitle: str | None = None):
    """Save a grid of labelled exemplar | output panels.

    ``entries``: iterable of dicts with ``exemplar``, ``output`` and ``title``
    (and optionally ``color``, a matplotlib colour for the title).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    entries = list(entries)
    nrows = max(1, -(-len(entries) // ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(ncols * cell_inches * 1.25, nrows * cell_inches),
                             squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, e in zip(axes.ravel(), entries):
        ax.imshow(side_by_side(e["exemplar"], e["output"]), interpolation="nearest")
        ax.set_title(e["title"], fontsize=8, color=e.get("color", "black"), loc="left")
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.97 if suptitle else 1))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    _compact_png(path)
    return path


def _compact_png(path: Path) -> None:
    """Rewrite matplotlib's RGBA figure as a 256-colour PNG (under a third of the bytes)."""
    from figures import save_palette_png
    from PIL import Image

    with Image.open(path) as im:
        rgb = np.asarray(im.convert("RGB"))
    save_palette_png(path, rgb)


def title_of(row: dict) -> str:
    """Four-line label: failure mode; method, setting, size; visible; raised and the verdict."""
    raised = ", ".join(row["raised"]) or "none"
    kept = row["params"].get("period") is True
    visible = ", ".join(row["expected"]) or ("none (period kept)" if kept else "none (control)")
    return (f"{row['mode']}\n{row['method']} {row['setting']}, "
            f"{row['exemplar_shape'][0]}px -> {row['side']}px\n"
            f"visible: {visible}\nraised: {raised} | detected: {row['detected']}")


def main(argv=None) -> int:
    import stability as S

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smaller sizes (default: off)")
    ap.add_argument("-o", "--output", default=str(ROOT / "docs" / "failures.png"),
                    help="output PNG (default: %(default)s)")
    args = ap.parse_args(argv)
    exs, exs2 = S.exemplars(args.quick), S.second_exemplars(args.quick)
    by_id = {c["id"]: (c, exs) for c in S.cases(args.quick)}
    by_id.update({c["id"]: (c, exs2) for c in S.second_cases(args.quick)})
    period_cases, period_exs = S.period_cases(args.quick)
    by_period = {c["id"]: c for c in period_cases}
    entries = []
    for cid in GALLERY + GALLERY_SECOND + [f"{c}+period" for c in GALLERY_PERIOD]:
        if cid.endswith("+period"):
            case, exs = by_period[cid[:-len("+period")]], period_exs
        else:
            case, exs = by_id[cid]
        row, res = S.run_row(case, exs)
        entries.append({"exemplar": exs[case["exemplar"]], "output": res.image, "title": title_of(row),
                        "color": {"yes": "darkgreen", "partial": "darkorange"}.get(row["detected"],
                                                                                  "firebrick")})
        print(f"{cid:16s} raised={row['raised']} detected={row['detected']}")
    p = montage(entries, args.output, ncols=3,
                suptitle="Known failure modes: exemplar (left, same pixel scale) | output (right). "
                          "Title colour: green = detected, orange = partly, red = missed.\n"
                          "Lattice exemplars with period=False (the outputs the labels judge); "
                          "last row: the default, period=True, keeps the lattice")
    print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
