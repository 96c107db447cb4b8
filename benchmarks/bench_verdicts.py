"""The flags against a person's verdicts at production sizes: a confusion table per flag on both halves.

The cases are ``benchmarks/verdict_cases.py``'s (1024 and 2048 outputs, every
method, the Rust peer, procedural failures), made once and cached; the labels
(``benchmarks/verdict_labels.json``) were given by eye from each output shrunk
and at 1:1 (``--sheets DIR`` writes the pictures they were judged from, and
``--contact docs/verdicts.png`` the gallery of docs/verdicts.md). The
exemplars are split into two halves (``HALVES``): the thresholds were set on
the calibration half, and the held-out half reports precision and recall.

A labelled failure class maps to the flag that should see it
(``EXPECTED``); ``clean`` means no flag. Per flag, on each half: true and false
positives, false negatives, true negatives, precision and recall; and the share
of clean outputs with no flag at all.

    python benchmarks/bench_verdicts.py [--cache DIR] [--rescore] [--sheets DIR] [--contact PNG]
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import verdict_cases as vc  # noqa: E402

import synth.detect as D  # noqa: E402

LABELS = ROOT / "benchmarks" / "verdict_labels.json"
RESULTS = ROOT / "benchmarks" / "results" / "verdicts.json"

#: Failure class (as labelled) -> the flag that should raise it.
EXPECTED = {
    "seams": "seams",            # straight or blocky seams, visible block edges
    "broken": "structure",       # broken elements: cut off, misaligned, jogging courses
    "washed": "structure",       # washed out / dissolved
    "verbatim": "verbatim",      # a large unchanged copy
    "lattice": "repetition",     # a visible repeat lattice
    "garbage": "garbage",        # content the exemplar does not have
}


#: The thresholds before this calibration (repetition's lattice rule is in the scores, not here).
BEFORE = {"STRUCTURE_TAIL": 1.25, "COARSE_CONTRAST": 0.75, "PIECES_SEEN": 0.2, "verbatim": 0.5}


#: The rules of the second calibration round (their thresholds), off in :func:`flags_first_round`.
SECOND_ROUND = ("APPEARANCE", "WHOLE_COPY")


def flags_first_round(scores: dict) -> dict:
    """The flags of the first calibration round: today's thresholds, without :data:`SECOND_ROUND`'s rules."""
    saved = {k: getattr(D, k) for k in SECOND_ROUND}
    try:
        for k in SECOND_ROUND:
            setattr(D, k, float("inf"))
        return D.flags_from_scores(scores)
    finally:
        for k, v in saved.items():
            setattr(D, k, v)


#: The rules of the sixth round (their thresholds and the value that turns each off), off in
#: :func:`flags_fifth_round`.
SIXTH_ROUND = {"FINE_CONTRAST": 0.0, "PHASE_JOGS": float("inf")}


def flags_fifth_round(scores: dict) -> dict:
    """The flags as the fifth round left them: today's, without :data:`SIXTH_ROUND`'s rules."""
    saved = {k: getattr(D, k) for k in SIXTH_ROUND}
    try:
        for k, off in SIXTH_ROUND.items():
            setattr(D, k, off)
        return D.flags_from_scores(scores)
    finally:
        for k, v in saved.items():
            setattr(D, k, v)


def flags_before(scores: dict) -> dict:
    """The flags with the thresholds of :data:`BEFORE` (and without the second round's rules)."""
    saved = (D.STRUCTURE_TAIL, D.COARSE_CONTRAST, D.PIECES_SEEN, dict(D.THRESHOLDS), D.STRUCTURE_TAIL_MIN_WIDTH)
    try:
        D.STRUCTURE_TAIL, D.COARSE_CONTRAST, D.PIECES_SEEN = (BEFORE["STRUCTURE_TAIL"], BEFORE["COARSE_CONTRAST"],
                                                             BEFORE["PIECES_SEEN"])
        D.THRESHOLDS["verbatim"] = BEFORE["verbatim"]
        D.STRUCTURE_TAIL_MIN_WIDTH = 0.0  # the fifth round's fine-element rule off: every tail judged
        saved6 = {k: getattr(D, k) for k in SIXTH_ROUND}
        try:
            for k, off in SIXTH_ROUND.items():
                setattr(D, k, off)
            return flags_first_round(scores)
        finally:
            for k, v in saved6.items():
                setattr(D, k, v)
    finally:
        D.STRUCTURE_TAIL, D.COARSE_CONTRAST, D.PIECES_SEEN = saved[:3]
        D.STRUCTURE_TAIL_MIN_WIDTH = saved[4]
        D.THRESHOLDS.clear()
        D.THRESHOLDS.update(saved[3])


def tail_spread(ex: np.ndarray) -> dict:
    """Per scale, the exemplar's own held-out 90th-percentile coarse distance over its held-out mean.

    The yardstick of :func:`flags_spread_tail`: a sparse exemplar (thin cracks on a flat ground) has
    heavy-tailed held-out distances, so a new sample of it reaches a high tail over the mean too.
    Read from :func:`synth.detect.structure.exemplar_structure` (cached), at the matched size.
    """
    from synth.detect import structure as st

    ex = ex if ex.ndim == 3 else ex[..., None]
    info = st.exemplar_structure(st.downscale(ex, st.matched_factor(ex.shape)))
    out = {}
    for s in st.SCALES:
        if s in info:
            floor = max(st.REFERENCE_FLOOR * info[s]["random_pairs"], 2 * st._LEVEL)
            out[s] = max(info[s]["heldout_tail"], floor) / max(info[s]["heldout"], floor)
    return out


def flags_spread_tail(scores: dict, spread: dict) -> dict:
    """A candidate of the third round, not adopted: the tail rule also needs the tail over the exemplar's own.

    At each scale the coarse tail counts only where it exceeds :func:`tail_spread` too (the worst 3 % of
    the output's coarse patches fit worse than the worst 10 % of the exemplar's own halves).
    """
    s = dict(scores)
    s["structure_tail"] = max((scores.get(f"structure_tail_s{k}", 0.0) for k, v in spread.items()
                               if scores.get(f"structure_tail_s{k}", 0.0) > v), default=0.0)
    return D.flags_from_scores(s)


def half_of(exemplar: str) -> str:
    """``calibration`` or ``held-out``: a fixed split of the exemplars (by a hash of the name)."""
    return "calibration" if hashlib.sha1(exemplar.encode()).digest()[0] % 2 == 0 else "held-out"


def load_labels() -> dict:
    return json.loads(LABELS.read_text()) if LABELS.is_file() else {}


def _scores_version() -> str:
    """A key of the detector code: cached scores are recomputed when it changes."""
    h = hashlib.sha1()
    for p in sorted((ROOT / "synth" / "detect").glob("*.py")) + [ROOT / "synth" / "metrics" / "provenance.py"]:
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


def score_all(cache: Path, rescore: bool) -> dict:
    """Failure scores and detector seconds of every cached case (themselves cached in ``cache``)."""
    exs = vc.exemplars()
    store = cache / "scores.json"
    version = _scores_version()
    old = json.loads(store.read_text()) if store.is_file() else {}
    if rescore or not old:
        old = {"version": version, "cases": {}}
    elif old.get("version") != version:
        print(f"note: scores cached by detector code {old.get('version')}, now {version}: "
              "pass --rescore for the current code's scores")
    out = old["cases"]
    for case in vc.cases():
        if case["exemplar"] not in exs:
            continue
        r = vc.load(cache, case)
        if r is None:
            continue
        sha = image_sha1(r.image)
        if out.get(case["id"], {}).get("image_sha1") == sha:
            continue  # scored on these bytes (a case made again with other bytes is scored again)
        ex = exs[case["exemplar"]]
        t = time.perf_counter()
        s = D.failure_scores(r, ex, blended=bool(r.params.get("blended", False)))
        out[case["id"]] = {"scores": s, "detect_seconds": time.perf_counter() - t,
                           "synth_seconds": r.elapsed, "image_sha1": sha}
        store.write_text(json.dumps(old))
    store.write_text(json.dumps(old))
    return out


def image_sha1(image) -> str:
    """The key of an output's bytes that a label was given on (``verdict_labels.json``'s ``image_sha1``)."""
    return hashlib.sha1(np.ascontiguousarray(image, np.float32).tobytes()).hexdigest()[:16]


def stale_labels(labels: dict, scored: dict) -> list[str]:
    """Cases whose cached output is not the one labelled: the methods changed its bytes since (or it
    was labelled before the hashes were kept). Their labels describe other pictures: they are
    left out of the tables until a person judges them again (``--sheets DIR --unlabelled``, then
    ``--pin``)."""
    return [cid for cid, lab in labels.items()
            if cid in scored and lab.get("image_sha1") != scored[cid].get("image_sha1")]


def pin_labels(labels: dict, scored: dict) -> int:
    """Record each labelled case's output hash in ``verdict_labels.json`` (after judging them)."""
    n = 0
    for cid, lab in labels.items():
        if cid in scored and lab.get("image_sha1") != scored[cid]["image_sha1"]:
            lab["image_sha1"] = scored[cid]["image_sha1"]
            n += 1
    LABELS.write_text(json.dumps(labels, indent=1, ensure_ascii=False) + "\n")
    return n


def confusion(rows: list[dict]) -> dict:
    """Per flag: tp, fp, fn, tn, precision, recall; ``clean_quiet``: clean outputs with no flag."""
    table = {}
    for flag in D.FLAGS:
        tp = fp = fn = tn = 0
        for r in rows:
            want = flag in r["expected"]
            got = r["flags"][flag]
            tp += want and got
            fp += got and not want
            fn += want and not got
            tn += not want and not got
        table[flag] = {"tp": tp, "fp": fp, "fn": fn, "tn": tn,
                       "precision": tp / (tp + fp) if tp + fp else None,
                       "recall": tp / (tp + fn) if tp + fn else None}
    clean = [r for r in rows if not r["expected"]]
    failed = [r for r in rows if r["expected"]]
    table["clean_quiet"] = (sum(not any(r["flags"].values()) for r in clean), len(clean))
    table["failures_seen"] = (sum(all(r["flags"][f] for f in r["expected"]) for r in failed), len(failed))
    return table


def print_confusion(name: str, t: dict) -> None:
    def pct(v):
        return "   -" if v is None else f"{100 * v:3.0f}%"

    print(f"\n== {name}: flags against the labels ==")
    print(f"{'flag':11s} {'TP':>3s} {'FP':>3s} {'FN':>3s} {'TN':>3s}  precision recall")
    for flag in D.FLAGS:
        c = t[flag]
        print(f"{flag:11s} {c['tp']:3d} {c['fp']:3d} {c['fn']:3d} {c['tn']:3d}  {pct(c['precision']):>9s} "
              f"{pct(c['recall']):>6s}")
    q, n = t["clean_quiet"]
    s, m = t["failures_seen"]
    print(f"clean outputs with no flag: {q}/{n}; failures raised by the right flag(s): {s}/{m}")


def _u8(img):
    a = np.asarray(img, np.float32)
    if a.ndim == 2 or a.shape[2] == 1:
        a = np.repeat(a.reshape(a.shape[0], a.shape[1], 1), 3, -1)
    return (np.clip(a[..., :3], 0, 1) * 255 + 0.5).astype(np.uint8)


def panels(img, side: int):
    """The output shrunk to ``side`` and a 1:1 ``side`` crop from its centre."""
    import cv2

    a = _u8(img)
    small = cv2.resize(a, (side, side), interpolation=cv2.INTER_AREA)
    y, x = (a.shape[0] - side) // 2, (a.shape[1] - side) // 2
    return small, a[y:y + side, x:x + side]


def write_sheets(folder: Path, cache: Path, ids: list[str], side: int = 400, per: int = 4) -> None:
    """Labelling pictures: ``per`` cases a sheet, each shrunk and at 1:1 side by side."""
    import cv2

    folder.mkdir(parents=True, exist_ok=True)
    by_id = {c["id"]: c for c in vc.cases()}
    for i in range(0, len(ids), per):
        rows = []
        for cid in ids[i:i + per]:
            r = vc.load(cache, by_id[cid])
            small, crop = panels(r.image, side)
            row = np.concatenate([small, np.full((side, 8, 3), 255, np.uint8), crop], 1)
            bar = np.full((24, row.shape[1], 3), 255, np.uint8)
            cv2.putText(bar, cid, (4, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
            rows.append(np.concatenate([bar, row], 0))
        cv2.imwrite(str(folder / f"sheet_{i // per:02d}.png"), np.concatenate(rows, 0)[..., ::-1])


def write_contact(path: Path, cache: Path, rows: list[dict], side: int = 96, cols: int = 6) -> None:
    """The gallery: each case shrunk and a 1:1 crop, its number and label under it."""
    import cv2
    from figures import save_palette_png

    by_id = {c["id"]: c for c in vc.cases()}
    cells = []
    for n, row in enumerate(rows, 1):
        r = vc.load(cache, by_id[row["id"]])
        small, crop = panels(r.image, side)
        pic = np.concatenate([small, np.full((side, 2, 3), 255, np.uint8), crop], 1)
        bar = np.full((16, pic.shape[1], 3), 255, np.uint8)
        text = f"{n} " + (",".join(row["label"]) or "clean")
        cv2.putText(bar, text[:30], (2, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (0, 0, 0), 1, cv2.LINE_AA)
        cell = np.concatenate([pic, bar], 0)
        cells.append(np.pad(cell, ((2, 2), (2, 2), (0, 0)), constant_values=255))
    while len(cells) % cols:
        cells.append(np.full_like(cells[0], 255))
    grid = np.concatenate([np.concatenate(cells[i:i + cols], 1) for i in range(0, len(cells), cols)], 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_palette_png(path, grid)


def _seventh_round(report: dict) -> list[str]:
    """docs/verdicts.md's section on the seventh round: the outputs made again and judged again."""
    def tally(half):
        c = report["halves"][half]["confusion"]
        return f"{c['clean_quiet'][0]} of {c['clean_quiet'][1]} clean quiet, {c['failures_seen'][0]} of " \
               f"{c['failures_seen'][1]} failures"

    return [
        "## The seventh round: the outputs made again, and judged again",
        "",
        "The cache of the earlier rounds was gone, and `verdict_cases.py` made every case again with the",
        "code of 2026-12-24: 36 of the 94 came out with other bytes than the ones labelled (the methods had",
        "changed since: the kept period, the masked SSD's rounding, the refinement's search), found by",
        "comparing each case's cell of the gallery with the previous gallery (a mean difference of more",
        "than 2.5 levels; the other 58 cells within 2.2, the palette's noise). The 36 were judged again by",
        "eye, shrunk and at 1:1 (six random 1:1 crops where the centre said little); the flags of four of",
        "them were seen first (the table changes that led here). 31 keep their label. Five changed: the",
        "three stone_blocks 1024 outputs, broken -> clean (the period is kept now: courses aligned, whole",
        "blocks); brick_red graph cut 2048t, broken -> clean (no jog in the centre, right of it where the",
        "jog was, or in six random crops); pink-marble graph cut 1024t, broken -> broken and lattice (the",
        "vein motif repeats in rows, plain shrunk). No threshold changed.",
        "",
        "Each label now records the hash of the output it was given on (`image_sha1` in",
        "`verdict_labels.json`). `bench_verdicts.py` leaves out of the tables, and lists, every case whose",
        "cached output is not the one labelled (`--sheets DIR --unlabelled` draws them; `--pin` records",
        "the hashes once they are judged again), so a change to a method can no longer make the tables",
        "judge pictures nobody looked at.",
        "",
        f"On today's outputs: calibration {tally('calibration')}; held-out {tally('held-out')}. The",
        "held-out misses are the pink-marble lattices (quilting's, and now graph cut's beside its broken",
        "veins, which `structure` misses too).",
        "",
    ]


def _sixth_round(report: dict) -> list[str]:
    """docs/verdicts.md's section on the sixth round: its rules, and the cases they changed (from ``report``)."""
    def names(f):
        return ", ".join(k for k in D.FLAGS if f[k]) or "-"

    def tally(half, key):
        c = report["halves"][half][key]
        return f"{c['clean_quiet'][0]} of {c['clean_quiet'][1]} clean quiet, {c['failures_seen'][0]} of " \
               f"{c['failures_seen'][1]} failures"

    changed = [f"`{r['id']}` ({r['half']}, {', '.join(r['label']) or 'clean'}): {names(r['flags_fifth_round'])} -> "
               f"{names(r['flags'])}" for r in report["rows"] if r["flags"] != r["flags_fifth_round"]]
    return [
        "## The sixth round: washed-out fine detail and out-of-phase cuts",
        "",
        "How this round worked. The calibration half's 14 misses were listed by class from a script that",
        "prints the calibration half only, and their pictures opened (shrunk and 1:1); the candidate scores",
        "were computed on the calibration half and the new user's trial (`benchmarks/new_user_trial.py`,",
        "whose exemplars are outside the verdict set but for grass, the held-out half's grass photo: its",
        "trial outputs were seen, so the held-out half was not wholly blind); the held-out tables were read",
        "once, after the thresholds were set and committed.",
        "",
        "The misses by class: washed (smoke blurred, 1), broken (brick_red graph cut 2048t jogging, the",
        "three concrete_cracks outputs, soft concrete graph cut and quilting, parque1 graph cut and",
        "pixel-fast, rock quilting: 9), lattice (ground1 graph cut 1024 and 1024t, quilting: 3), seams",
        "(bark graph cut: 1; rock quilting is broken and seamed).",
        "",
        f"* `structure` also rises when `fine_contrast` < `FINE_CONTRAST` ({D.FINE_CONTRAST})",
        "  (`synth.detect.detail`: the standard deviation of what a 1 px Gaussian blur removes, the output's",
        "  over the exemplar's, four 192 px windows of each). The blurred smoke keeps its large shapes (coarse",
        "  contrast 0.81, over `COARSE_CONTRAST`) and 0.19 of its fine detail; the blurred gravel and bark",
        "  0.01-0.02; every other calibration output 0.53 or more (quilting's broken cracks), its clean ones",
        "  0.91 or more, the trial's clean outputs 0.92-1.32. A washed-out output raises no appearance",
        "  `garbage` any more (the blurred smoke had it): a loss, not foreign content, as for the coarse",
        "  contrast. Cost: 0.002 CPU s for a grey 1024 output, 0.018 s for colour (5 % of the detectors' time",
        "  there).",
        f"* `structure` also rises when `phase_jog_share` > `PHASE_JOGS` ({D.PHASE_JOGS}), for a periodic exemplar",
        "  (`self_similarity` under `PERIODIC`) with a lattice (`synth.steps.period.find_lattice`): the share",
        "  of cut edges whose copies are not a lattice vector apart (`synth.steps.period.phase_jogs`),",
        "  judged whatever the coarse content. On the trial's 32 px diamond plate, quilting with a user's",
        "  block 32 cuts out of phase at every cut (1.0; content 0.29 kept `structure` off before); graph",
        "  cut, quilting and pixel-fast with their defaults 0.0. No exemplar of the verdict set is periodic",
        "  by that test but the generated smoke (0.07), which has no lattice, so the rule changes nothing",
        "  there; the failure suite (`stability.py --quick --no-spread`) keeps all 50 of its flags (17/20,",
        "  16/20, 10/10 before and after). Near-regular photos are left out on purpose: the brick_red",
        "  outputs have a lattice (32, 32), (32, -32), and the clean ones cut out of phase on 61-100 % of their",
        "  cut edges (along the mortar, where nobody sees it), as much as the jogging 2048t one (100 %); the",
        "  stone_blocks outputs separate (clean 0.0, broken 0.84-0.94) but are flagged by the tail already.",
        "  Cost: 0.01 CPU s at 256, 0.05 s at 1024 and over (sample windows), periodic exemplars only.",
        "",
        "Measured and not adopted: `fine_contrast` also separates the calibration half's broken cracks",
        "(concrete_cracks, 0.53-0.79) from its clean outputs (0.91 or more), but a rule there would sit 7 %",
        "from the cleanest calibration outputs and from the trial's clean grass quilting (0.92); a",
        "piece rule for parque1's scrambled slats (piece ratio 1.12-1.41, over `PIECES`) would need",
        "`PIECES` raised to 1.5 and a recognisability gate between crinklepaper (0.335, clean at 1.07-1.64)",
        "and parque1 (0.378): fitted to two exemplars, not a class. The seams false alarms (quilting on",
        "smoke 1.73, crinklepaper 1.64, the trial's water 1.92) overlap the labelled faint seams (smoke",
        "quilting 2048, 1.77): no threshold separates them.",
        "",
        # As that round measured them, on the outputs then labelled (the seventh round made them again).
        "With the sixth round: calibration 26 of 29 clean quiet, 25 of 38 failures (before: 26 of 29 clean",
        "quiet, 24 of 38 failures); held-out 12 of 12 clean quiet, 13 of 15 failures (before: the same).",
        "The trial agrees on 16 of 21 judged outputs (15 before: quilting --block 32 on the plate now",
        "raises `structure`). On today's outputs, the cases whose flags the sixth round's rules change:",
        "",
        *[f"* {c}" for c in changed],
        f"* calibration {tally('calibration', 'confusion')} with them, {tally('calibration', 'confusion_fifth_round')}"
        f" without; held-out {tally('held-out', 'confusion')} with them, {tally('held-out', 'confusion_fifth_round')}"
        " without.",
        "",
    ]


def write_docs(path: Path, report: dict, contact: str | None) -> None:
    """docs/verdicts.md (MyST Markdown): how the set was made, the confusion tables, every case and its label."""
    def pct(v):
        return "-" if v is None else f"{100 * v:.0f}%"

    sides = {}
    for r in report["rows"]:
        sides[r["exemplar"]] = r.get("exemplar_side", 0)
    under = sorted((n for n, v in sides.items() if v < D.APPEARANCE_MIN_SIDE), key=lambda n: (sides[n], n))
    small = ("here " + ", ".join(f"{n} ({sides[n]} px)" for n in under)) if under else "none here"
    lines = ["# Verdicts at production sizes: the labelled set behind the flags", "",
             "Every result carries failure flags (`synth.detect`), and `texsynth synth` prints one warning line",
             "for each. This page is the labelled set they were calibrated on: outputs at 1024 and 2048",
             "(tileable and not) of graph cut, quilting, pixel-fast and the Rust peer (`texture-synthesis`,",
             "which records no provenance, so only its image is judged), and procedural failures (blocks pasted",
             "without a cut, n x n repeats of the exemplar, blurred and foreign outputs), from scikit-image's",
             "photos, `../shared` textures, material colour maps and one normal map, and a generated smoke exemplar.",
             "Each was labelled by eye, shrunk and at 1:1, with the failure classes a person sees:",
             "`seams` (straight or blocky seams), `broken` (broken elements), `verbatim` (a large unchanged copy),",
             "`lattice` (a visible repeat lattice), `washed` (washed out / dissolved), `garbage`, or clean.",
             "", "Made by `benchmarks/verdict_cases.py` (cached), judged by `benchmarks/bench_verdicts.py`;",
             "labels in `benchmarks/verdict_labels.json`. A label maps to the flag that should raise it:",
             "seams -> `seams`, broken and washed -> `structure`, verbatim -> `verbatim`, lattice -> `repetition`,",
             "garbage -> `garbage`. The exemplars are split in two halves by a hash of their name",
             "(`half_of`): thresholds were set on the calibration half; the held-out half reports.", "",
             "## What the calibration half set", "",
             "Each threshold in the gap between the calibration half's clean outputs and its labelled failures:",
             "",
             f"* `structure` tail (`STRUCTURE_TAIL`) {D.STRUCTURE_TAIL} (was 1.25): clean 1024 px outputs reach 1.30,",
             "  broken ones start at 1.41;",
             f"* `structure` coarse contrast (`COARSE_CONTRAST`) {D.COARSE_CONTRAST} (was 0.75): blurred outputs keep",
             "  0.52-0.53, clean outputs of a material with one rare bright plank that they leave out 0.68-0.72;",
             f"* `structure` piece rule for recognisability >= `PIECES_SEEN` {D.PIECES_SEEN} (was 0.2): soft smoke",
             "  (0.20) cut along good seams reads as smoke;",
             f"* `verbatim` {D.THRESHOLDS['verbatim']} (was 0.5): clean outputs four times the exemplar's area keep",
             "  copies of up to 0.65 of it, which nobody sees;",
             "* `repetition`: a copy of half the exemplar or more counts as large for any content recognisable",
             "  at 0.1 or more (`synth.detect.visibility.LATTICE_SHARE`), so a 4x4 repeat of the 512 px brick photo",
             "  (0.14) is a lattice;",
             f"* `seams` kept at {D.THRESHOLDS['seams']}: block edges start at 2.2 here, but small outputs of 6 px graph",
             "  cut patches on brick, plainly seamed, score 1.5-2 (its one false alarm here: quilting on smoke, 1.73).",
             "",
             "## The second round: two new rules (issue 23's held-out misses)",
             "",
             "Designed and set on the calibration half only, which first got examples of the two failure classes",
             "it lacked (six new cases, labelled by eye at 1:1 and shrunk like the rest):",
             "",
             "* four `foreign-matched1` cases: gravel's graph cut histogram-matched per channel to bark, the soft",
             "  concrete, smoke and flesh (stones in the exemplar's colours: garbage that the colour-blind patch",
             "  match of `garbage_ratio` cannot see, 0.9 for three of them);",
             "* two `repeat` cases of exemplars recognisable under `SEEN` (soft concrete 0.17, stone blocks 0.15).",
             "",
             f"* `garbage` also rises when `appearance_ratio` > `APPEARANCE` {D.APPEARANCE}",
             "  (`synth.detect.appearance`: histograms of the structure tensor's orientation and coherence at full",
             "  and half resolution, L1 against the exemplar's, in units of the same distance between the",
             "  exemplar's halves), when the output keeps its large shapes (coarse contrast >= `COARSE_CONTRAST`:",
             "  a washed-out output is a loss, not foreign content). Clean calibration outputs reach 1.50 (quilting",
             "  on the brick wall), the matched foreign ones start at 2.03.",
             f"  Exemplars under {D.APPEARANCE_MIN_SIDE} px are not judged by it (`APPEARANCE_MIN_SIDE`, added after",
             f"  this round; {small}).",
             "  Rescored with it, parque1's three outputs lose their appearance ratios (0.52-1.26, all under",
             "  `APPEARANCE`): no flag changes; the third round's ground1 and rock outputs would score 0.30-0.87.",
             f"* `verbatim` also rises when one copy is the whole exemplar (`verbatim_share` >= `WHOLE_COPY`"
             f" {D.WHOLE_COPY})",
             "  of content recognisable at 0.1 or more: clean outputs keep at most 0.76, repeats 1.0.",
             "",
             "Tried on the calibration half and left out, since they did not separate its clean outputs from its",
             "failures: the share of cut edges out of the exemplar's period (`synth.steps.period.phase_jogs`; the",
             "clean graph cut of the brick wall at 1024t has 64 % of its cut edges a quarter period or more off",
             "the lattice, the jogging 2048t one 62 %), the longest straight seam and the costliest long seam",
             "between two copies (bark's visible graph-cut seam costs 1.56x the exemplar's steps, clean outputs'",
             "long seams up to 2.1x), a displacement histogram of reused exemplar regions, and the output's own",
             "autocorrelation lattice (it finds exact repeats, which are flagged already, and not the pink-marble",
             "motif lattice). Their misses stay (see the tables).",
             "",
             "What this round did not reach: the goal (held-out: no flag on >= 95 % of clean outputs, the right",
             "flag on >= 90 % of failures). Still missed on the held-out half: the structure false alarm on",
             "cracked pixel-fast 1024t (tail 1.45, over `STRUCTURE_TAIL`, and calibration failures start at",
             "1.41), the pink-marble quilting motif lattice, and the pink-marble graph cut's broken veins. The",
             "appearance rule costs precision: four calibration failures (block-pasted smoke, quilted soft concrete,",
             "blurred smoke, the peer's stone blocks) also get `garbage`, besides their right flag; none of the",
             "clean outputs does. It is weaker for small exemplars (their halves differ more). The cached",
             "`brick_red_graphcut_2048t` predates graph cut's period lock (issue 24), which keeps its courses now.",
             "",
             "Cost of the new rules: the whole-copy rule reads scores already there; the appearance score reads",
             "four 384 px windows of the output (the seam score's windows) and the exemplar once (cached by",
             "content): 0.16 CPU s cold, 0.09 s with the exemplar cached, the same at 1024, 2048 and 4096 (best",
             "of 7, from the 512 px grass photo). That is 1.5-2.5 points of the detectors' CPU share at 1024 from",
             "that photo (`benchmarks/bench_detect.py --photo grass --sizes 1024`, column `appear s`), where the",
             "share is 10-21 % in all: the issue's 10 % is not met there, before or after.",
             "",
             "## The third round: the calibration half gets the three held-out misses' classes; no rule adopted",
             "",
             "How this round worked. The three held-out misses were looked at first, at 1:1 and with their scores",
             "(which makes the held-out half a little less blind for this round's decisions; it is said here). Then",
             "the calibration half got cases of the classes it lacked, judged by eye at 1:1 and shrunk like the",
             "rest, each labelled with what was seen, which was not always what was sought. The new exemplars",
             "were named so that `half_of` puts them in the calibration half (the split stays the name hash);",
             "none is a held-out exemplar or a crop of one:",
             "",
             "* `ground1` (a 100 px photo of cracked dry mud, `../shared/textures`), the cracked clean outputs:",
             "  pixel-fast at 1024 and 1024t is clean, and its 1024t output raises `structure` (coarse tail 1.39,",
             "  at the 2 px scale): the calibration half's own copy of the cracked false alarm. Graph cut (1024",
             "  and 1024t) and quilting (1024) show the crack cells as diagonal streaks on a near-regular grid,",
             "  plain shrunk: motif lattices, the class of the pink-marble quilting miss. None raises a flag.",
             "* `concrete_cracks` (a 256 px crack-rich quarter of the concrete material's normal map): sought as",
             "  a cracked clean output, but all three methods at 1024t cut its long cracks into short dashes and",
             "  stubs: broken long thin elements, the class of the pink-marble veins. Their coarse tails are",
             "  0.29-0.31: the exemplar is mostly flat ground, its halves' distance is under the reference floor",
             "  (a quarter of its random-pair distance), so the floor is the yardstick and a broken crack, a few",
             "  patches, moves nothing. `structure` is blind to them.",
             "* `rock` (80 x 127 px stone wall photo) quilted at 1024: stones smeared into horizontal bands with",
             "  straight edges between them, broken and seamed; missed by both (seam ratio 1.15, tail 1.01).",
             "",
             "What separates the cracked clean outputs from the calibration failures, in the scores: the",
             "exemplar's own held-out coarse distances are heavy-tailed (their 90th percentile over their mean:",
             "cracked 1.87 and ground1 1.48 at the 2 px scale; the exemplars of the calibration failures that",
             "the tail rule catches 1.29-1.30), so a new sample of a sparse crack network reaches a high tail",
             "over the mean by itself. A rule built on it separates the calibration half: the tail counts only",
             "where it also exceeds that spread (`flags_spread_tail` here). Calibration: ground1's false alarm",
             "goes (tail over spread",
             "0.94, failures from 1.045: a 5 % gap on each side of the rule's 1). It was not adopted: on the",
             "held-out half it removes the cracked false alarm but loses three failures (brick pixel-fast",
             "1024t 0.97, stone-wall quilting 0.98, the pink-marble blocks 0.94), 12 of 12 clean and 10 of 15",
             "failures against today's 11 and 13. That decision read the held-out half, which the method keeps",
             "for reporting only: it is said here, and the candidate's numbers are in the tables below. The",
             "other measures tried either leave cracked pixel-fast",
             "inside the failures' range (its tail over its own coarse mean, 2.5, failures 1.9-2.7; its tail at",
             "4 px, 1.04, failures from 1.02) or, set in the calibration gap, lose held-out failures too: the",
             "output's coarse mean (ground1 0.41, failures from 0.53) loses the pink-marble blocks (0.23) and",
             "keeps the cracked alarm (0.58); the 90th percentile over the held-out 90th (ground1 0.70,",
             "failures from 0.81, cracked 0.60) loses brick pixel-fast (0.72) and the pink-marble blocks",
             "(0.57). `STRUCTURE_TAIL` stays: with ground1 (1.39) the calibration half has a clean",
             "output between its failures (1.36 and 1.41), and 1.40 would trade that false alarm for the peer's",
             "broken brick wall.",
             "",
             "Tried for the motif lattices (ground1 graph cut and quilting, held-out pink-marble quilting) and",
             "left, since none separates them from the clean outputs: exact copies at one offset",
             "in the source map (the largest share of pixels whose source recurs at one output offset: 2.1 % for",
             "the pink-marble quilting lattice, 2.3 % for its clean pixel-fast output; ground1 2.3 % and 2.2 %:",
             "the lattice is made of near copies, not exact ones), concentrated reuse of exemplar regions (the",
             "most reused 16 px region 2.6-3.4x the mean reuse in the quilting lattices, up to 11.4x in clean",
             "quilting outputs), the output's autocorrelation peaks (0.08 against 0.07 on pink marble), and",
             "spectral peak prominence (pink marble 25 against 26). `repeated_share` is higher on the clean",
             "outputs (0.34 against 0.21). For broken thin elements, line ends per length of the output's",
             "thin lines (top-hat ridges, skeletonized) over the exemplar's: pink-marble graph cut 0.91,",
             "concrete_cracks 1.10-1.22, clean outputs up to 1.34; not separating either.",
             "",
             "So the third round changes no flag and no threshold: it adds the cases (so that the tables",
             "below count these misses on the calibration half too) and the record of what did not work.",
             "Detector cost is unchanged (no new score; the spread candidate would read the exemplar numbers",
             "the structure score has cached).",
             "",
             "## The fourth round: clean regular outputs with today's defaults, and the tail at every scale",
             "",
             "The cached stone_blocks outputs were made before quilting and pixel-fast kept a regular",
             "exemplar's period, and are broken. With today's defaults all three methods keep every course",
             "and joint of stone_blocks at 1024 tileable (looked at 1:1 across the wrap corner and shrunk;",
             "cases 92-94, calibration half), and all three raised `structure`: their coarse tail at the 2 px",
             "scale is 1.39-1.43, over `STRUCTURE_TAIL` and as high as the broken outputs' 1.43-1.48, while at",
             "the 4 px scale they stay at 0.98-0.99 (its broken outputs 1.16-1.50). The tail now counts only",
             "where the tail at the coarsest scale (whole elements) is over `STRUCTURE_TAIL_COARSEST` (1.0) as",
             "well: set on the calibration half, whose lowest failure that the tail catches has 1.02 there",
             "(concrete_soft pixel-fast), a 3 % margin; the failure suite's broken diamond lattices show at 4 px",
             "only (2.2) and stay flagged, so its tables are unchanged. Calibration: 22 -> 25 of 29 clean",
             "outputs quiet, failures unchanged (24 of 38);",
             "held-out: unchanged (11 of 12, 13 of 15; cracked pixel-fast's false alarm has 1.04 at 4 px).",
             "",
             "## The fifth round: no tail for exemplars of fine elements; provenance scores tried, none adopted",
             "",
             "How this round worked. Designed on the calibration half; the held-out half reports. One",
             "caveat: the list of correlation widths that suggested the rule was printed for every case, held-out",
             "ones included (cracked 2.65, grass 3.0, brick 5.00), so the held-out half was not blind when the",
             "threshold was placed. It was placed in the middle of the calibration gap and not moved after:",
             "held-out brick, at 5.00, is 1 % over it, a fragile catch.",
             "",
             "What separates the cracked false alarm from the calibration failures with the same tail: the size",
             "of the exemplar's elements. The calibration half's own copy of it, clean pixel-fast ground1 1024t",
             "(tails 1.39 at 2 px and 1.23 at 4 px, inside the failures' ranges at both scales), has a correlation",
             "width of 4.36 px at the matched size (`synth.detect.pieces.correlation_width`), cracked 2.65; every",
             "calibration failure the tail catches has 5.57 px or more. A coarse patch spans 10 px at the 2 px",
             "scale and 20 px at 4 px, so a patch of a fine crack network holds several cells, and any new",
             "arrangement of them, which every synthesis makes, leaves coarse patches the exemplar lacks: the",
             "tail then measures a new arrangement, not broken elements. The tail is now judged only for exemplars",
             f"whose correlation width is at least `STRUCTURE_TAIL_MIN_WIDTH` ({D.STRUCTURE_TAIL_MIN_WIDTH} px, the middle of",
             "4.36 and 5.57), or that are periodic (`self_similarity` under `PERIODIC`: there a new arrangement",
             "is a phase break). The first version had no periodic exemption and lost the failure suite's 8 px",
             "metal grid and diamond plate lattices (3.0-3.6 px), broken along a few seams and seen by the tail",
             "only (second set 16 -> 13 of 20); with it the suite's flags are the same on all 50 cases",
             "(`stability.py --quick --no-spread`: 17/20, 16/20, 9/10 before and after). The mean, contrast,",
             "piece and staircase rules still judge fine-grained exemplars. Cost: none (both numbers are there).",
             "Calibration: 25 -> 26 of 29 clean outputs quiet, failures unchanged (24 of 38). Held-out: 11 -> 12 of",
             "12 clean quiet (cracked pixel-fast), failures unchanged (13 of 15); the foreign grass case loses",
             "its extra `structure` (it keeps `garbage`, its label).",
             "",
             "The question whether the exemplar's held-out distances are computed at the output's scale: they",
             "are; exemplar and output windows are downscaled by the same matched factor (1 for ground1, 2 for",
             "cracked). The halves search half the exemplar and the output all of it, which makes the reference",
             "larger, not smaller: not the cause. Other scores where ground1's false alarm lies outside the",
             "calibration failures' range leave cracked inside it (`garbage_ratio` 0.32 against 0.77 and more,",
             "cracked 0.65; the 2 px coarse mean 0.41 against 0.54 and more, cracked 0.58).",
             "",
             "Tried from the provenance (`benchmarks/verdict_provenance.py` prints them per case; the Rust peer",
             "has no provenance, so its outputs could only ever keep the output-only rules):",
             "",
             "* motif lattices, per exemplar region: for exemplar pixels on a 6 px grid, the share of their uses",
             "  with a partner at their most common output displacement (12 px bins), median over the pixels.",
             "  Calibration lattices (ground1 graph cut 1024 and 1024t, quilting) 0.070-0.088; calibration clean",
             "  outputs 0.070-0.250 (ground1 pixel-fast 0.070-0.086); only whole-exemplar repeats stand out",
             "  (0.75-0.88, flagged already). Held-out (reported): the pink-marble lattice 0.084, its clean",
             "  pixel-fast output 0.086. Also measured in scratch scripts and left: the share of pixels whose",
             "  source recurs within 6 px at one output vector (best of the 40 most common displacements;",
             "  ground1 lattices 0.067-0.072, clean period-kept stone_blocks 1024t 0.084-0.098, clean gravel",
             "  graph cut 0.32); the concentration of copy-pair displacements (each pair of copies with a shared",
             "  source counted once: ground1 lattices 1.84-1.97 times uniform, its clean pixel-fast 2.02); and,",
             "  from the image, the largest low-frequency peak of the blurred output's spectrum (24-256 px",
             "  wavelengths, over the radial mean: ground1 lattices 9.8-16.6, clean crinklepaper up to 18.5,",
             "  period-kept walls 36). The sources of the lattice outputs are as scattered as the clean ones':",
             "  the lattice is made of different exemplar regions of similar content, not of one region placed",
             "  on a grid. 0.7-0.9 s per 1024 output, too, which the detectors' budget does not have.",
             "* broken thin elements along provenance seams: the exemplar's thin lines (top-hat and black-hat",
             "  response 3 standard deviations over its mean, elongated components); at each seam edge, a line",
             "  that the copy on one side continues in the exemplar with none within 2 px on the other side ends",
             "  there; those ends per output area over the exemplar's own line ends per area. Calibration broken",
             "  cracks (concrete_cracks 1024t) 0.36-1.68, clean outputs up to 3.22 (period-kept stone_blocks",
             "  graph cut 1024t) and 1.40 (flesh quilting). Held-out (reported): pink-marble graph cut 0.92, its",
             "  clean pixel-fast 0.67. A first version (ridges over the exemplar's 90th or 95th ridge percentile,",
             "  the share of ridges arriving at a seam that end there, over the chance rate) gave 0.7-1.1 for",
             "  every case. Quilting's broken cracks are cut along the crack, not across it (the seams cross",
             "  lines 6 % of the time there), which a crossing count cannot see.",
             "",
             "Still missed on the held-out half: the pink-marble quilting motif lattice (`repetition`) and the",
             "pink-marble graph cut's broken veins (`structure`): 13 of 15 failures, under the 90 % goal.",
             ""]
    lines += _sixth_round(report)
    lines += _seventh_round(report)
    for half, h in report["halves"].items():
        t = h["confusion"]
        exs = sorted({r["exemplar"] for r in report["rows"] if r["half"] == half})
        lines += [f"## {half.capitalize()} half: {len(h['cases'])} cases", "",
                  f"Exemplars: {', '.join(exs)}.", "",
                  "| flag | TP | FP | FN | TN | precision | recall |", "|---|---:|---:|---:|---:|---:|---:|"]
        for flag in D.FLAGS:
            c = t[flag]
            lines.append(f"| {flag} | {c['tp']} | {c['fp']} | {c['fn']} | {c['tn']} | {pct(c['precision'])} "
                         f"| {pct(c['recall'])} |")
        q, n = t["clean_quiet"]
        f, m = t["failures_seen"]
        b = h.get("confusion_before")
        lines += ["", f"Clean outputs with no flag: {q} of {n}; labelled failures raised by the right flag(s): "
                  f"{f} of {m}."]
        if b:
            lines += [f"With the thresholds before the first calibration: {b['clean_quiet'][0]} of {b['clean_quiet'][1]} "
                      f"and {b['failures_seen'][0]} of {b['failures_seen'][1]} (repetition's lattice rule, a change "
                      "in the scores, counted in both)."]
        f1 = h.get("confusion_first_round")
        if f1:
            lines += [f"Without the second round's rules: {f1['clean_quiet'][0]} of {f1['clean_quiet'][1]} "
                      f"and {f1['failures_seen'][0]} of {f1['failures_seen'][1]}."]
        f5 = h.get("confusion_fifth_round")
        if f5:
            lines += [f"Without the sixth round's rules (as the fifth round left them): {f5['clean_quiet'][0]} of "
                      f"{f5['clean_quiet'][1]} and {f5['failures_seen'][0]} of {f5['failures_seen'][1]}."]
        sp = h.get("confusion_spread_tail")
        if sp:
            lines += [f"With the third round's spread-gated tail (not adopted): {sp['clean_quiet'][0]} of "
                      f"{sp['clean_quiet'][1]} and {sp['failures_seen'][0]} of {sp['failures_seen'][1]}."]
        lines += [""]
    lines += ["## The cases", ""]
    if contact:
        lines += [f"![Each case shrunk (left) and a 1:1 crop from its centre (right), numbered as below]({contact})",
                  ""]
    lines += ["| # | case | half | label | flags raised | note |", "|---:|---|---|---|---|---|"]
    for n, r in enumerate(report["rows"], 1):
        raised = ", ".join(f for f in D.FLAGS if r["flags"][f]) or "-"
        lines.append(f"| {n} | `{r['id']}` | {r['half']} | {', '.join(r['label']) or 'clean'} | {raised} "
                     f"| {r['note']} |")
    path.write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", type=Path, default=vc.CACHE, help="the cases' cache (default: %(default)s)")
    ap.add_argument("--rescore", action="store_true", help="recompute every case's scores (default: off)")
    ap.add_argument("--sheets", type=Path, default=None, help="write labelling pictures here (default: none)")
    ap.add_argument("--unlabelled", action="store_true",
                    help="with --sheets: only cases without a label or whose output changed since it was labelled")
    ap.add_argument("--pin", action="store_true",
                    help="record the cached outputs' hashes in the labels (after judging them again) and stop")
    ap.add_argument("--contact", type=Path, default=None, help="write the gallery PNG here (default: none)")
    ap.add_argument("--docs", type=Path, default=None, help="write the MyST page here (default: none)")
    ap.add_argument("--json", type=Path, default=RESULTS, help="results JSON (default: %(default)s)")
    args = ap.parse_args(argv)
    labels = load_labels()
    scored = score_all(args.cache, args.rescore)
    if args.pin:
        print(f"pinned {pin_labels(labels, scored)} labels to their cached outputs in {LABELS}")
        return 0
    stale = set(stale_labels(labels, scored))
    if args.sheets:
        ids = [c["id"] for c in vc.cases() if c["id"] in scored
               and not (args.unlabelled and c["id"] in labels and c["id"] not in stale)]
        write_sheets(args.sheets, args.cache, ids)
    exs = vc.exemplars()
    spreads = {name: tail_spread(ex) for name, ex in exs.items()}
    rows = []
    print(f"{'case':44s} {'half':11s} {'label':18s} {'flags':28s} {'det s':>6s} {'syn s':>6s}")
    for case in vc.cases():
        cid = case["id"]
        if cid not in scored or cid not in labels or cid in stale:
            continue
        s = scored[cid]["scores"]
        flags = D.flags_from_scores(s)
        label = labels[cid]["label"]
        row = {"id": cid, "exemplar": case["exemplar"], "half": half_of(case["exemplar"]), "label": label,
               "expected": sorted({EXPECTED[x] for x in label}), "flags": flags,
               "flags_before": flags_before(s), "flags_first_round": flags_first_round(s),
               "flags_fifth_round": flags_fifth_round(s),
               "flags_spread_tail": flags_spread_tail(s, spreads[case["exemplar"]]),
               "exemplar_side": int(min(exs[case["exemplar"]].shape[:2])),
               "note": labels[cid].get("note", ""), "detect_seconds": scored[cid]["detect_seconds"],
               "synth_seconds": scored[cid]["synth_seconds"]}
        rows.append(row)
        raised = ",".join(f for f in D.FLAGS if flags[f]) or "-"
        print(f"{cid:44s} {row['half']:11s} {','.join(label) or 'clean':18s} {raised:28s} "
              f"{row['detect_seconds']:6.1f} {row['synth_seconds']:6.1f}")
    if stale:
        print(f"\nnote: {len(stale)} cases left out, their outputs are not the ones labelled (judge them again: "
              f"--sheets DIR --unlabelled, then --pin): {', '.join(sorted(stale))}")
    report = {"labelled": len(rows), "stale": sorted(stale), "halves": {}}
    for half in ("calibration", "held-out"):
        sub = [r for r in rows if r["half"] == half]
        t = confusion(sub)
        report["halves"][half] = {"cases": [r["id"] for r in sub], "confusion": t}
        print_confusion(f"{half} half ({len(sub)} cases, exemplars "
                        f"{', '.join(sorted({r['exemplar'] for r in sub}))})", t)
        b = confusion([dict(r, flags=r["flags_before"]) for r in sub])
        report["halves"][half]["confusion_before"] = b
        f1 = confusion([dict(r, flags=r["flags_first_round"]) for r in sub])
        report["halves"][half]["confusion_first_round"] = f1
        print(f"without the second round's rules ({', '.join(SECOND_ROUND)}): clean outputs with no flag "
              f"{f1['clean_quiet'][0]}/{f1['clean_quiet'][1]}, failures raised by the right flag(s) "
              f"{f1['failures_seen'][0]}/{f1['failures_seen'][1]}")
        f5 = confusion([dict(r, flags=r["flags_fifth_round"]) for r in sub])
        report["halves"][half]["confusion_fifth_round"] = f5
        print(f"without the sixth round's rules ({', '.join(SIXTH_ROUND)}): clean outputs with no flag "
              f"{f5['clean_quiet'][0]}/{f5['clean_quiet'][1]}, failures raised by the right flag(s) "
              f"{f5['failures_seen'][0]}/{f5['failures_seen'][1]}")
        for r in sub:
            if r["flags"] != r["flags_fifth_round"]:
                def names(f):
                    return ",".join(k for k in D.FLAGS if f[k]) or "-"
                print(f"  changed by the sixth round: {r['id']} ({','.join(r['label']) or 'clean'}): "
                      f"{names(r['flags_fifth_round'])} -> {names(r['flags'])}")
        sp = confusion([dict(r, flags=r["flags_spread_tail"]) for r in sub])
        report["halves"][half]["confusion_spread_tail"] = sp
        print(f"with the spread-gated tail (a candidate, not adopted): clean outputs with no flag "
              f"{sp['clean_quiet'][0]}/{sp['clean_quiet'][1]}, failures raised by the right flag(s) "
              f"{sp['failures_seen'][0]}/{sp['failures_seen'][1]}")
        print(f"with the thresholds before this calibration ({BEFORE}): clean outputs with no flag "
              f"{b['clean_quiet'][0]}/{b['clean_quiet'][1]}, failures raised by the right flag(s) "
              f"{b['failures_seen'][0]}/{b['failures_seen'][1]}")
    report["rows"] = rows
    if args.contact:
        write_contact(args.contact, args.cache, rows)
    if args.docs:
        write_docs(args.docs, report, args.contact.name if args.contact else None)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=2, default=str))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
