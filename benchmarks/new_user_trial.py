"""Issue 23's new-user trial, rerun: the command line with its defaults on held-out exemplars, judged by eye.

A new user runs ``texsynth synth EXEMPLAR -o OUT --size N [--tileable] --seed 1
--method M`` (nothing else) for each method, and reads the warning lines. Each
case below is one such exemplar, written as a PNG under the results folder first
(as a user would hand over a file). The Rust peer runs once per case (its own
defaults, ``--tiling`` when tileable, 240 s at most) and our detectors judge its
output (it raises nothing itself). ``texsynth demo --seed 1``'s material section
is the last case.

The exemplars are kept out of ``benchmarks/verdict_labels.json`` where ../shared
has something of the kind (grass: it has no other grass; see ``CASES``).
What a person sees in each output (at 1:1 and shrunk, written down before the
warnings were read) is :data:`SEEN`; the ``agree`` column compares it with
the flags. Outputs, the exemplars, a contact sheet per case (``NAME-sheet.png``:
exemplar, each output shrunk to 256 px, then a 256 px 1:1 crop of each across
the centre, or the wrap corner when tileable) and ``new_user_trial.json`` land in
``--out`` (default ``benchmarks/results/new_user_trial/``; the JSON also under
``benchmarks/results/``).

Usage: ``python benchmarks/new_user_trial.py [--cases NAME,...] [--no-peer] [--out DIR] [--quick]``.
``--quick``: the periodic plate only, no peer.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
SHARED = ROOT.parent / "shared"
METHODS = ("graphcut", "quilting", "pixel-fast")
PEER = "texture-synthesis"


def _shared(rel: str, side: int) -> np.ndarray | None:
    """A ../shared image, cubic-resized to ``side`` when it is smaller (a soft, enlarged photo)."""
    p = SHARED / rel
    if not p.is_file():
        return None
    img = cv2.cvtColor(cv2.imread(str(p), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB).astype(np.float32) / 255
    if img.shape[0] != side:
        img = cv2.resize(img, (side, side), interpolation=cv2.INTER_CUBIC)
    return np.clip(img, 0, 1)


def _smoke() -> np.ndarray:
    from verdict_cases import smoke

    return smoke(400, seed=11)  # the labelled set's smoke is seed 5, 256 px


def _grass() -> np.ndarray:
    import skimage.data

    return skimage.data.grass().astype(np.float32) / 255


def _plate() -> np.ndarray:
    from stability import diamond_plate

    return diamond_plate(32, cell=8)


#: name: (how it is made, output side, tileable, what it stands for in issue 23's trial).
CASES = {
    "smoke400": (_smoke, 1024, False, "soft smoke-like image, 400 px (generated: verdict_cases.smoke seed 11)"),
    "grass512": (_grass, 1024, False, "skimage grass, 512 px (in the labelled set: ../shared has no other grass)"),
    "pool300": (lambda: _shared("textures/pool.png", 300), 2048, True,
                "water: GIMP pool.png 45 px enlarged (cubic) to 300 px"),
    "plate32": (_plate, 256, False, "periodic diamond plate, 32 px (8 px cells, period 16)"),
    "brick_green512": (lambda: _shared("materials/brick_green/color.png", 512), 2048, True,
                       "brick-wall colour map, Nexuiz brick_green 512 px"),
    "wood512": (lambda: _shared("textures/wood4.png", 512), 1024, False,
                "wooden planks: GIMP wood4.png 50 px enlarged (cubic) to 512 px"),
}


#: Extra runs: case -> (row name, method, extra options). Quilting's former default block on the plate:
#: the bytes of main before its default block kept the period (32 px there: one exemplar position).
EXTRA = {"plate32": [("quilting --block 32", "quilting", ["--block", "32"])]}


def cli(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "texsynth.cli", *args], capture_output=True, text=True, env=env)


def run_ours(name: str, ex_png: Path, side: int, tileable: bool, method: str, out: Path,
             row: str | None = None, extra: tuple = ()) -> dict:
    row = row or method
    tag = row.replace(" ", "").replace("--", "-")
    png, diag = out / f"{name}-{tag}.png", out / f"{name}-{tag}.json"
    t = time.perf_counter()
    p = cli("synth", str(ex_png), "-o", str(png), "--size", str(side), *(["--tileable"] if tileable else []),
            "--seed", "1", "--method", method, *extra, "--diagnostics", str(diag))
    wall = time.perf_counter() - t
    d = json.loads(diag.read_text()) if diag.is_file() else {}
    flags = sorted(k for k, v in (d.get("flags") or {}).items() if v)
    return {"case": name, "method": row, "file": png.name, "rc": p.returncode, "wall_s": round(wall, 1),
            "flags": flags, "warnings": [ln for ln in p.stderr.splitlines() if "warning" in ln]}


def run_peer_case(name: str, ex: np.ndarray, side: int, tileable: bool, out: Path) -> dict:
    from synth.detect import detect_failures
    from synth.result import SynthesisResult
    from texsynth.io import write_image
    from texsynth.peer import PeerError, run_peer

    try:
        r = run_peer(ex, side, seed=1, tiling=tileable, timeout=240)
    except PeerError as e:
        return {"case": name, "method": PEER, "rc": 1, "flags": [], "warnings": [], "error": str(e)[:200]}
    write_image(out / f"{name}-{PEER}.png", np.asarray(r.image, np.float32))
    res = SynthesisResult(image=r.image, source=None, method=PEER, params={"tileable": tileable},
                          diagnostics={}, elapsed=r.elapsed)
    flags = sorted(k for k, v in detect_failures(res, ex).items() if v)
    return {"case": name, "method": PEER, "file": f"{name}-{PEER}.png", "rc": 0, "wall_s": round(r.elapsed, 1),
            "flags": flags,
            "warnings": ["(our detectors on the peer's output)"]}


def run_demo(out: Path) -> list[dict]:
    """``texsynth demo --seed 1``; the material section's maps, and the flags its synthesis carries."""
    import synth
    from texsynth.bundled import load_material
    from texsynth.report.material import DEMO_MATERIAL_METHOD

    d = out / "demo"
    t = time.perf_counter()
    p = cli("demo", "-o", str(d), "--seed", "1", "--no-peer")
    wall = time.perf_counter() - t
    page = (d / "index.html").read_text() if (d / "index.html").is_file() else ""
    sec = page[page.find('<section id="material"'):]
    sec = sec[:sec.find("</section>")]
    # The page shows no flags for the set: the flags the same call carries, to compare.
    maps = {n: img for n, (img, _) in load_material().items()}
    side = 2 * maps["color"].shape[0]
    m = synth.synthesize_material(maps, (side, side), method=DEMO_MATERIAL_METHOD, seed=1,
                                  weights={"color": 1, "height": 0.5}, tileable=True, progress=False)
    flags = sorted(k for k, v in m.result.flags.items() if v)
    return [{"case": "demo-material", "method": DEMO_MATERIAL_METHOD, "rc": p.returncode, "wall_s": round(wall, 1),
             "flags": flags, "page_warns": "warning" in sec.lower(),
             "warnings": [ln for ln in p.stderr.splitlines() if "warning" in ln]}]


def _rgb8(img: np.ndarray) -> np.ndarray:
    img = np.asarray(img, np.float32)
    if img.ndim == 2:
        img = img[..., None]
    if img.shape[2] == 1:
        img = np.repeat(img, 3, 2)
    return (np.clip(img[..., :3], 0, 1) * 255 + 0.5).astype(np.uint8)


def sheet(name: str, ex: np.ndarray, outs: dict[str, np.ndarray], tileable: bool, path: Path) -> None:
    """Exemplar and each output shrunk to 256 px; below, a 256 px 1:1 crop of each (wrap corner if
    tileable; a 256 px output's centre at 2x)."""
    tiles_top, tiles_crop = [cv2.resize(_rgb8(ex), (256, 256), interpolation=cv2.INTER_AREA)], [
        np.full((256, 256, 3), 255, np.uint8)]
    for img in outs.values():
        a = _rgb8(img)
        tiles_top.append(cv2.resize(a, (256, 256), interpolation=cv2.INTER_AREA))
        h = a.shape[0]
        if h <= 256:  # a small output: its centre at 2x
            c = cv2.resize(a[h // 2 - 64:h // 2 + 64, h // 2 - 64:h // 2 + 64], (256, 256),
                           interpolation=cv2.INTER_NEAREST)
        elif tileable:
            c = np.roll(a, (128, 128), (0, 1))[:256, :256]
        else:
            c = a[h // 2 - 128:h // 2 + 128, h // 2 - 128:h // 2 + 128]
        tiles_crop.append(c)
    head = np.full((22, 256 * len(tiles_top), 3), 255, np.uint8)
    for i, label in enumerate(["exemplar", *outs]):
        cv2.putText(head, label[:30], (256 * i + 4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    img = np.vstack([head, np.hstack(tiles_top), np.hstack(tiles_crop)])
    cv2.imwrite(str(path), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))


#: What a person sees, by case and method (looked at 1:1 and shrunk before the warnings were read),
#: and the flags that would be right: (expected flags, what is seen). Filled in after looking.
#: A failure lists the flags that name it; a clean output, none. Judged 2026-12-24 00:05-00:40 UTC.
_SEAMS = {"seams", "structure"}
SEEN: dict[tuple[str, str], tuple[set, str]] = {
    ("smoke400", "graphcut"): (set(), "clean: soft masses continue (faint hairline outlines at 3x only)"),
    ("smoke400", "quilting"): (set(), "clean at 1:1 (faint straight block edges at 2x only)"),
    ("smoke400", "pixel-fast"): ({"seams", "structure", "garbage"},
                                 "a vertical smear with hard edges (~40x150 px) and short straight streaks at 1:1"),
    ("grass512", "graphcut"): (set(), "clean at 1:1 and shrunk"),
    ("grass512", "quilting"): (set(), "clean at 1:1 and shrunk"),
    ("grass512", "pixel-fast"): (set(), "clean at 1:1 and shrunk"),
    ("pool300", "graphcut"): ({"repetition", "verbatim"},
                              "a regular repeat of the same caustic motifs, plain shrunk (every ~70 px at 1:1)"),
    ("pool300", "quilting"): (set(), "clean at 1:1 across the wrap corner and the centre (a faint straight edge at 2x)"),
    ("pool300", "pixel-fast"): (set(), "clean at 1:1 (small hard-edged steps at 2x)"),
    ("plate32", "graphcut"): (set(), "every lozenge in phase (2x, 3x)"),
    ("plate32", "quilting"): (set(), "every lozenge in phase (2x, 3x; block 17 since it keeps the period)"),
    ("plate32", "quilting --block 32"): ({"structure"}, "main's default block: the lattice breaks along a grid of "
                                         "cuts every 27 px (crowded pairs, missing lozenges), plain at 2x and shrunk"),
    ("plate32", "pixel-fast"): (set(), "every lozenge in phase (2x, 3x)"),
    ("plate32", PEER): ({"structure", "garbage"}, "the lattice dissolved into a jumble of diagonal dashes"),
    ("brick_green512", "graphcut"): (set(), "courses and joints aligned over the whole (2x shrink) and at 1:1"),
    ("brick_green512", "quilting"): (set(), "courses and joints aligned, crisp"),
    ("brick_green512", "pixel-fast"): (set(), "courses aligned; 2-4 px steps in a few mortar lines at 1:1 (minor)"),
    ("wood512", "graphcut"): (set(), "grain continuous at 1:1 and shrunk"),
    ("wood512", "quilting"): (_SEAMS, "grain lines end at straight vertical block edges in a few places: "
                              "faint at 1:1, plain at 2x"),
    ("wood512", "pixel-fast"): (_SEAMS, "grain broken by straight vertical edges (one ~150 px long) at 1:1"),
    ("demo-material", "pixel-fast"): ({"structure"}, "cobbles 128 -> 256t: stones torn into jagged fragments and "
                                      "smears in several places, plain at 2x in colour and height"),
}


def agree(row: dict) -> str:
    key = (row["case"], row["method"])
    if key not in SEEN or row.get("error"):
        return "?"
    want = SEEN[key][0]
    got = set(row["flags"])
    if not want:
        return "yes" if not got else "FALSE ALARM"
    return "yes" if got & want else ("NO (missed)" if not got else "wrong flag")


def table(rows: list[dict]) -> str:
    order = {n: i for i, n in enumerate([*CASES, "demo-material"])}
    kind = {m: i for i, m in enumerate(["graphcut", "quilting", "quilting --block 32", "pixel-fast", PEER])}
    rows = sorted(rows, key=lambda r: (order.get(r["case"], 99), kind.get(r["method"], 9)))
    lines = ["| case | method | what I see | flags | agree? |", "|---|---|---|---|---|"]
    for r in rows:
        seen = SEEN.get((r["case"], r["method"]), (set(), "-"))[1]
        if r.get("error"):
            seen = "not run: " + r["error"].split(":")[0].replace("texture-synthesis ", "")
        lines.append(f"| {r['case']} | {r['method']} | {seen} | {', '.join(r['flags']) or '-'} | {agree(r)} |")
    n = [agree(r) for r in rows]
    lines.append(f"\nagreement: {sum(a == 'yes' for a in n)} of {sum(a != '?' for a in n)} judged")
    return "\n".join(lines)


def _sheets(rows: list[dict], out: Path) -> None:
    from texsynth.io import read_image

    for name, (_, _side, tileable, _) in CASES.items():
        ex_png = out / f"{name}-exemplar.png"
        files = {r["method"]: out / r.get("file", f"{name}-{r['method']}.png") for r in rows if r["case"] == name}
        got = {m: read_image(f) for m, f in sorted(files.items(), key=lambda mf: mf[0] == PEER) if f.is_file()}
        if ex_png.is_file() and got:
            back = read_image(ex_png)
            sheet(name, back[..., :3] if back.ndim == 3 else back, got, tileable, out / f"{name}-sheet.png")
    d = out / "demo"
    if (d / "material-color.png").is_file():
        from texsynth.bundled import load_material

        maps = load_material()
        sheet("demo", maps["color"][0], {n: read_image(d / f"material-{n}.png") for n in ("color", "height")},
              True, out / "demo-sheet.png")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=None, help="comma-separated case names and/or demo (default: all, then the demo)")
    ap.add_argument("--no-peer", action="store_true", help="leave the Rust peer out")
    ap.add_argument("--quick", action="store_true", help="the periodic plate only, no peer")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "new_user_trial"))
    ap.add_argument("--merge", action="store_true", help="keep the JSON's rows of the cases not run now")
    ap.add_argument("--table-only", action="store_true", help="redraw the sheets and reprint the table from the JSON")
    a = ap.parse_args(argv)
    from texsynth.io import read_image, write_image
    from texsynth.peer import find_peer

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    jpath = out / "new_user_trial.json"
    if a.table_only:
        rows = json.loads(jpath.read_text())["rows"]
        _sheets(rows, out)
        print(table(rows))
        return 0
    names = ["plate32"] if a.quick else (a.cases.split(",") if a.cases else list(CASES) + ["demo"])
    peer = not (a.no_peer or a.quick) and find_peer() is not None
    rows, made = [], {}
    for name in names:
        if name == "demo":
            continue
        make, side, tileable, _ = CASES[name]
        ex = make()
        if ex is None:
            print(f"{name}: exemplar absent, skipped")
            continue
        ex_png = out / f"{name}-exemplar.png"
        write_image(ex_png, ex)
        back = read_image(ex_png)
        made[name] = (back[..., :3] if back.ndim == 3 else back, side, tileable)
        runs = [(m, m, ()) for m in METHODS] + EXTRA.get(name, [])
        for row, m, extra in runs:
            rows.append(run_ours(name, ex_png, side, tileable, m, out, row, tuple(extra)))
            # No flags printed: judge the pictures first, then read the table.
            print(name, row, f"{rows[-1]['wall_s']} s", flush=True)
    if peer:  # after ours: minutes per output on the shared machine
        for name, (ex, side, tileable) in made.items():
            rows.append(run_peer_case(name, ex, side, tileable, out))
            print(name, PEER, rows[-1].get("wall_s", rows[-1].get("error")), flush=True)
    if "demo" in names:
        rows += run_demo(out)
    if a.merge and jpath.is_file():
        now = {(r["case"], r["method"]) for r in rows}
        rows = [r for r in json.loads(jpath.read_text())["rows"] if (r["case"], r["method"]) not in now] + rows
    _sheets(rows, out)
    doc = {"command": "texsynth synth EX -o OUT --size N [--tileable] --seed 1 --method M",
           "cases": {k: v[3] for k, v in CASES.items()}, "rows": rows}
    jpath.write_text(json.dumps(doc, indent=1))
    (ROOT / "benchmarks" / "results").mkdir(parents=True, exist_ok=True)
    (ROOT / "benchmarks" / "results" / "new_user_trial.json").write_text(json.dumps(doc, indent=1))
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
