"""Peak memory of a CLI synthesis per output pixel, this tree against a baseline tree (issue 24).

Issue 24 asks for at most 150 bytes of peak RSS per output pixel at 1024-4096
for every method (Efros-Leung is exempt: it is only for small outputs), with
exemplars up to 1024 px. It measures the whole process as a user runs it, so
each case here is one fresh ``python -m texsynth.cli synth EXEMPLAR -o OUT
--method M --size N --seed 1 -q`` process, and its peak RSS is the child's own
``ru_maxrss`` (``os.wait4``; this process imports no NumPy, as a forked
child's count starts at its parent's size): interpreter, libraries and the run's arrays. A
byte is 1/2**20 MiB, so 150 B/px at 1024x1024 is 150 MiB.

With ``--baseline DIR`` (a checkout of an earlier commit, e.g. ``git archive
main | tar -x -C DIR``) every case also runs from that tree, alternating with
this one, so the CPU-time ratio is from one run on the same (shared) machine,
and the output files' hashes say whether the bytes changed. The process floor
(``import texsynth.cli`` alone) is measured for each tree too.

Exemplars (scikit-image's CC0 photographs, grey): ``grass512`` (512 px),
``brick400`` (a 400 px crop), ``gravel1024`` (``gravel`` upscaled 2x); and from the
``../shared/materials`` colour maps (RGB; their cases are skipped when ../shared is absent)
``concrete1024c``, the concrete upscaled to 1024 px, and ``bark256c``, the second bark set's
256 px map.

Usage::

    python benchmarks/bench_memory.py [--baseline DIR] [--quick] [--cases M:EX:SIZE[t],...]

The default cases are every method from ``grass512`` at 1024 and 2048,
pixel-fast from it at 4096, every method from ``gravel1024`` at 1024 and
2048 and from ``concrete1024c`` at 1024 and at 2048 tileable (issue 24's
exemplars up to 1024 px), and every method from ``bark256c`` at 1024 (16 times the
exemplar's pixels: the detectors' references and structure scores run on a second thread);
``--quick`` runs the three methods from ``grass512`` at 1024 only. ``--repeat N`` runs each
case N times per tree and reports the largest peak (it varies with the threads' timing).
Prints a table and writes ``benchmarks/results/memory.json`` (``memory_quick.json``).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"
GOAL = 150.0
MATERIALS = ROOT.parent / "shared" / "materials"
#: As bench_scale.MATERIAL_EXEMPLARS (not imported: this process imports no NumPy).
MATERIAL_EXEMPLARS = {"concrete1024c": "concrete", "bark256c": "bark2"}

DEFAULT = ("graphcut:grass512:1024", "pixel-fast:grass512:1024", "quilting:grass512:1024",
           "graphcut:grass512:2048", "pixel-fast:grass512:2048", "quilting:grass512:2048",
           "pixel-fast:grass512:4096",
           "graphcut:gravel1024:1024", "pixel-fast:gravel1024:1024", "quilting:gravel1024:1024",
           "graphcut:gravel1024:2048", "pixel-fast:gravel1024:2048", "quilting:gravel1024:2048",
           "graphcut:concrete1024c:1024", "pixel-fast:concrete1024c:1024", "quilting:concrete1024c:1024",
           "graphcut:concrete1024c:2048t", "pixel-fast:concrete1024c:2048t", "quilting:concrete1024c:2048t",
           "graphcut:bark256c:1024", "pixel-fast:bark256c:1024", "quilting:bark256c:1024")
QUICK = DEFAULT[:3]


def _child(tree: Path, args: list[str]) -> dict:
    """One fresh process from ``tree``: wall and CPU seconds, peak RSS (MiB), exit status."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    t = time.perf_counter()
    p = subprocess.Popen([sys.executable, *args], cwd=tree, env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    err = p.stderr.read().decode(errors="replace")
    _, status, ru = os.wait4(p.pid, 0)
    return {"wall_s": time.perf_counter() - t, "cpu_s": ru.ru_utime + ru.ru_stime,
            "rss_mib": ru.ru_maxrss / 1024, "rc": os.waitstatus_to_exitcode(status),
            "error": err.strip().splitlines()[-1] if err.strip() else ""}


def run_case(tree: Path, case: str, exemplars: Path, work: Path) -> dict:
    method, ex, size = case.split(":")
    n = int(size.rstrip("t"))
    out = work / f"{tree.name}_{method}_{ex}_{size}.png"
    args = ["-m", "texsynth.cli", "synth", str(exemplars / f"{ex}.png"), "-o", str(out), "--method", method,
            "--size", str(n), "--seed", "1", "-q"] + (["--tileable"] if size.endswith("t") else [])
    r = _child(tree, args)
    r.update(case=case, method=method, exemplar=ex, size=n, tileable=size.endswith("t"),
             bytes_per_px=r["rss_mib"] * 2**20 / n**2)
    if r["rc"] == 0:
        r["hash"] = hashlib.sha1(out.read_bytes()).hexdigest()[:16]
        out.unlink()
    return r


def write_exemplars(names, folder: Path) -> None:
    """The exemplars as PNG files, written by a child process: a forked child's
    ``ru_maxrss`` starts at its parent's RSS, so this process imports no NumPy."""
    code = ("import sys; from bench_scale import exemplar; from texsynth.io import write_image\n"
            "for n in sys.argv[2:]:\n"
            "    img = exemplar(n)\n"
            "    write_image(f'{sys.argv[1]}/{n}.png', img if img.ndim == 3 else img[..., None])\n")
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{ROOT / 'benchmarks'}")
    subprocess.run([sys.executable, "-c", code, str(folder), *names], check=True, env=env)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, help="a checkout of the code to compare against")
    ap.add_argument("--quick", action="store_true", help="the three methods at 1024 only")
    ap.add_argument("--cases", help="comma-separated METHOD:EXEMPLAR:SIZE[t] (t: tileable)")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each case per tree (default: 1); "
                    "the table gives the largest peak")
    args = ap.parse_args()
    cases = args.cases.split(",") if args.cases else list(QUICK if args.quick else DEFAULT)
    # bench_scale.available, without importing bench_scale (and so NumPy) here.
    skipped = [c for c in cases if c.split(":")[1] in MATERIAL_EXEMPLARS
               and not (MATERIALS / MATERIAL_EXEMPLARS[c.split(":")[1]] / "color.png").is_file()]
    if skipped:
        print("skipped (no ../shared/materials): " + ", ".join(skipped), file=sys.stderr)
    cases = [c for c in cases if c not in skipped]
    trees = [("after", ROOT)] + ([("before", args.baseline.resolve())] if args.baseline else [])
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / ("memory_quick.json" if args.quick else "memory.json")
    rows: list[dict] = []
    floors = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        write_exemplars(sorted({c.split(":")[1] for c in cases}), tmp)
        for label, tree in trees:
            floors[label] = _child(tree, ["-c", "import texsynth.cli"])["rss_mib"]
        for case in cases:
            # The baseline first, then this tree, case by case (and run by run).
            for label, tree in [t for _ in range(max(1, args.repeat)) for t in trees[::-1]]:
                r = run_case(tree, case, tmp, tmp)
                r["tree"] = label
                rows.append(r)
                print(f"[bench_memory] {label:6s} {case:28s} {r['bytes_per_px']:6.1f} B/px "
                      f"{r['cpu_s']:6.1f} s CPU {r.get('hash', r['error'])}", file=sys.stderr, flush=True)
                path.write_text(json.dumps({"rows": rows, "floor_mib": floors, "goal_bytes_per_px": GOAL,
                                            "load_avg": os.getloadavg()}, indent=1))
    print("process floor (import texsynth.cli): " + ", ".join(f"{k} {v:.1f} MiB" for k, v in floors.items()))
    print("| case | before B/px | after B/px | CPU after/before | same bytes |")
    print("|---|---|---|---|---|")
    for case in cases:
        # Each tree's run with the largest peak (a failed run first).
        by = {}
        for r in rows:
            if r["case"] == case:
                k = by.get(r["tree"])
                if k is None or (r["rc"], r["bytes_per_px"]) > (k["rc"], k["bytes_per_px"]):
                    by[r["tree"]] = r
        a, b = by["after"], by.get("before")
        cell = lambda r: "error" if r is None or r["rc"] else f"{r['bytes_per_px']:.0f}"  # noqa: E731
        ratio = f"{a['cpu_s'] / b['cpu_s']:.2f}" if b and not (a["rc"] or b["rc"]) else "-"
        same = ("yes" if a.get("hash") == b.get("hash") else "NO") if b else "-"
        print(f"| {case} | {cell(b) if b else '-'} | {cell(a)} | {ratio} | {same} |")
    ok = [r for r in rows if r["tree"] == "after" and not r["rc"]]
    over = list(dict.fromkeys(r["case"] for r in ok if r["bytes_per_px"] > GOAL))
    print(f"goal <= {GOAL:.0f} B/px: " + ("met by every case" if not over else "missed by " + ", ".join(over)))
    print(f"wrote {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")


if __name__ == "__main__":
    main()
