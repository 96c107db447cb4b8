"""Does the progress bar move steadily? The longest wait between updates, per method (issue 24).

For graph cut, quilting and pixel-fast at 4096x4096 (``--quick``: 1024) from a
256 px exemplar (the ../shared/materials ``concrete`` colour map's corner, or
scikit-image's CC0 ``gravel`` when ../shared is absent), each in a fresh
subprocess, every progress bar the library opens (:func:`texcore.progress.progress_bar`,
the synthesis' own and the detectors' ``checking for failures``) is recorded:
its creation, each ``update`` and its close, with the time since the call
began. The gaps between consecutive events, from the call's start to its
return, are what a user watches with nothing moving; the table gives the
longest one, its share of the run and the events on either side of it
(``start``/``end`` are the call's own), the time to the first update and from
the last update to the return.

A bar that only appears after its ``delay`` (the detectors' bar: 1 s) counts
from its creation: its updates are still events.

Usage: ``python benchmarks/bench_progress.py [--quick] [--methods a,b] [--size N]``.
Prints the table and writes ``benchmarks/results/progress.json``
(``progress_quick.json``).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
MATERIALS = ROOT.parent / "shared" / "materials"
OUT = ROOT / "benchmarks" / "results"
METHODS = ("graphcut", "quilting", "pixel-fast")


def exemplar(side: int = 256) -> tuple[str, np.ndarray]:
    path = MATERIALS / "concrete" / "color.png"
    if path.is_file():
        from texsynth.io import read_rgb

        return f"concrete{side}c", np.ascontiguousarray(read_rgb(path)[:side, :side])
    import skimage.data

    return f"gravel{side}", np.ascontiguousarray(skimage.data.gravel()[:side, :side].astype(np.float32) / 255)


class _Recorder(tqdm):
    """A tqdm that draws nothing and notes the time of every event (creation, update, close)."""

    events: list = []
    t0 = 0.0

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **{**kwargs, "disable": True})
        self.desc = kwargs.get("desc", "")  # a disabled tqdm keeps none
        self._note("open")

    def _note(self, what):
        _Recorder.events.append((time.perf_counter() - _Recorder.t0, self.desc, what))

    def update(self, n=1):
        self._note("update")

    def close(self):
        if not getattr(self, "_closed_once", False):
            self._closed_once = True
            self._note("close")
        super().close()


def gaps(events: list, total: float) -> dict:
    """The longest interval between consecutive events (the call's start and end included)."""
    marks = [(0.0, "start")] + [(t, f"{d} {w}") for t, d, w in events] + [(total, "end")]
    updates = [t for t, _, w in events if w == "update"]
    i = max(range(1, len(marks)), key=lambda j: marks[j][0] - marks[j - 1][0])
    longest = marks[i][0] - marks[i - 1][0]
    return {
        "wall_s": total, "updates": len(updates), "longest_gap_s": longest,
        "longest_gap_share": longest / total if total > 0 else 0.0,
        "gap_from": marks[i - 1][1], "gap_to": marks[i][1],
        "gap_at_s": marks[i - 1][0],
        "first_update_s": updates[0] if updates else total,
        "after_last_update_s": total - updates[-1] if updates else total,
    }


def worker(spec: dict) -> dict:
    import warnings

    warnings.simplefilter("ignore")
    import synth
    import texcore.progress

    texcore.progress.tqdm = _Recorder  # every bar: progress_bar looks tqdm up at each call
    name, ex = exemplar(spec["exemplar_side"])
    fn = {"graphcut": synth.graphcut, "quilting": synth.quilt, "pixel-fast": synth.pixel_fast}[spec["method"]]
    fn(ex[:96, :96], 128, seed=0)  # imports and first-call initialisation, as a CLI run has done by then
    _Recorder.events = []
    _Recorder.t0 = time.perf_counter()
    fn(ex, spec["size"], seed=1, progress=True)
    total = time.perf_counter() - _Recorder.t0
    events = list(_Recorder.events)
    return {**spec, "exemplar": name, **gaps(events, total),
            "events": [(round(t, 4), d, w) for t, d, w in events if w != "update"],
            "update_times": [round(t, 4) for t, _, w in events if w == "update"]}


def table(rows: list[dict]) -> str:
    lines = ["| method | case | wall | updates | longest gap | share of run | between | first update | "
             "after last update |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['method']} | - | error: {r['error']} | | | | | | |")
            continue
        lines.append(
            f"| {r['method']} | {r['exemplar']} -> {r['size']} | {r['wall_s']:.1f} s | {r['updates']} | "
            f"{r['longest_gap_s']:.2f} s | {100 * r['longest_gap_share']:.1f} % | "
            f"{r['gap_from']} -> {r['gap_to']} | {r['first_update_s']:.2f} s | {r['after_last_update_s']:.2f} s |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1024x1024 outputs instead of 4096x4096")
    ap.add_argument("--size", type=int, default=None, help="output side (default 4096, 1024 with --quick)")
    ap.add_argument("--exemplar-side", type=int, default=256, help="exemplar crop side (default 256)")
    ap.add_argument("--methods", default=",".join(METHODS), help=f"of {', '.join(METHODS)}")
    ap.add_argument("--out", default=None, help="JSON name under benchmarks/results/")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        print(json.dumps(worker(json.loads(a.worker))))
        return 0
    size = a.size or (1024 if a.quick else 4096)
    rows = []
    for m in a.methods.split(","):
        spec = {"method": m, "size": size, "exemplar_side": a.exemplar_side}
        proc = subprocess.run([sys.executable, __file__, "--worker", json.dumps(spec)], capture_output=True,
                              text=True, env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=3600)
        if proc.returncode != 0:
            rows.append({**spec, "error": (proc.stderr.strip().splitlines() or ["?"])[-1]})
        else:
            rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
        print(f"  {m}: done", file=sys.stderr, flush=True)
    print(table(rows))
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / (a.out or ("progress_quick.json" if a.quick else "progress.json"))
    path.write_text(json.dumps({"size": size, "rows": rows}, indent=1))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
