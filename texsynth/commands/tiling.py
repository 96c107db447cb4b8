"""``texsynth tiling``: does a texture tile? Scores in texture space and on a cylinder and a sphere.

Exit status: 0 when it tiles, 1 when it does not, 2 on bad input.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from ..clitools import UsageError, print_json, read_image_arg

#: A JPEG failing by at most this many times the z limit gets the compression note.
JPEG_NEAR = 2.0

_CHECKS = ("u", "v", "cylinder_seam", "sphere_seam")


def _is_jpeg(path) -> bool:
    try:
        with open(path, "rb") as fh:
            return fh.read(3) == b"\xff\xd8\xff"
    except OSError:
        return False


def jpeg_note(path, scores: dict, tiles: bool) -> str | None:
    """Why a JPEG that narrowly fails may tile as PNG; ``None`` when that does not apply.

    JPEG smooths neighbouring pixels inside its 8x8 blocks, which start at the
    image's top-left corner and do not wrap: the wrap pair (last and first
    column or row) never shares a block, so it keeps its step while the interior
    pairs it is measured against get smoother, and its z rises (pebbles quilted
    with ``--tileable``: sphere seam z 2.4 as PNG, 3.8 as JPEG). A failure far
    beyond the limit is a real seam and gets no note.
    """
    if tiles or not _is_jpeg(path):
        return None
    from mapping.tiling import visible_seam

    limit = scores["thresholds"]["z"]
    failing = [r["z"] for key in _CHECKS for r in scores[key]["scales"] if visible_seam(r, limit)]
    if not failing or max(failing) > JPEG_NEAR * limit:
        return None
    return (f"{Path(path).name} is a JPEG and fails narrowly (worst z={max(failing):.1f}, limit {limit:g}): "
            "JPEG smooths pixels inside its 8x8 blocks, which do not wrap around the borders, so the wrap "
            "seam keeps its step while the interior it is compared with gets smoother. Compression may be "
            "what breaks the wrap: save tileable textures as PNG and check that file.")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "tiling",
        help="measure how well a texture tiles (wrap-around borders, cylinder/sphere seams, poles)",
        description=(
            "Measure how well TEXTURE tiles: the jumps across its left/right and top/bottom "
            "wrap-around borders against the interior's neighbour jumps (at 1, 2, 4x scale), "
            "the discontinuity across the u = 0 seam when mapped on a cylinder and a sphere, "
            "and the pinching at the sphere's poles. A border or seam fails when its jump is "
            "more than 3 interior spreads (p95 - median) above the interior median, larger "
            "than every interior jump and more than 1.5x their median, unless it runs along a "
            "joint of the texture's own period. A JPEG that fails narrowly gets a note: its 8x8 compression "
            "blocks do not wrap, which alone can push a tileable texture over the limit; check the PNG. "
            "Exit status 0 when it tiles, 1 when it does not, 2 on bad input."
        ),
    )
    p.add_argument("texture", metavar="TEXTURE", nargs="?", default=None,
                   help="texture image (gray or colour), at least 16x16 (or --wang DIR)")
    p.add_argument("--wang", metavar="DIR", default=None,
                   help="check a tile set written by 'texsynth wang' instead: every legal adjacency (each "
                        "pair of tiles whose shared edge or corner colours agree), by the same rule as a "
                        "wrap border; exit 0 only if all hold (default: off)")
    p.add_argument("--json", action="store_true",
                   help="print the scores and the verdict as JSON instead of text (default: off)")
    p.add_argument("--strict-poles", action="store_true",
                   help="also fail when the texture pinches into a swirl at the sphere's poles "
                        "(default: off; reported as a note, since almost every texture pinches)")
    p.add_argument("--scales", type=int, default=3, metavar="N",
                   help="number of scales (1, 2, 4, ...) for the border and seam scores, 1 to 6 "
                        "(default: %(default)s)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from mapping.tiling import tiling_scores, verdict

    if not 1 <= args.scales <= 6:
        raise UsageError(f"--scales must be between 1 and 6, got {args.scales}")
    if (args.texture is None) == (args.wang is None):
        raise UsageError("give a TEXTURE or --wang DIR (one of them)")
    if args.wang is not None:
        return run_wang(args)
    image, _ = read_image_arg(args.texture, what="texture")
    scores = tiling_scores(image, scales=args.scales)
    tiles, reasons = verdict(scores, strict_poles=args.strict_poles)
    note = jpeg_note(args.texture, scores, tiles)
    if args.json:
        print_json({"texture": str(args.texture), "tiles": tiles, "reasons": reasons, "scores": scores,
                    "note": note})
    else:
        h, w = scores["shape"]
        print(f"{args.texture} ({w}x{h})")
        for line in reasons:
            print(f"  {line}")
        print(f"verdict: {'tiles' if tiles else 'does not tile'}")
        if note:
            print(f"note: {note}")
    return 0 if tiles else 1


def run_wang(args: argparse.Namespace) -> int:
    """``--wang DIR``: the table of every legal adjacency of a tile set."""
    from mapping.wang import check_set

    from .wang import load_set

    meta, tiles, _, _ = load_set(args.wang)
    res = check_set(tiles, meta["kind"], int(meta["colors"]), scales=args.scales)
    if args.json:
        print_json({"set": str(args.wang), **res})
        return 0 if res["all_ok"] else 1
    arrow = {"h": "left of", "v": "above"}
    print(f"{args.wang}: {meta['kind']} set, {meta['colors']} colours, {len(tiles)} tiles of {meta['tile']} px, "
          f"{res['count']} legal adjacencies (limit z {res['thresholds']['z']:g})")
    print(f"  {'pair':<22} {'z':>6} {'worst z':>8} {'jump/median':>12}  verdict")
    for r in res["pairs"]:
        pair = f"{r['a']:>3} {arrow[r['direction']]:<7} {r['b']:>3}"
        print(f"  {pair:<22} {r['z']:>6.2f} {r['worst_z']:>8.2f} {r['ratio']:>12.2f}  "
              f"{'ok' if r['ok'] else 'FAIL: visible seam'}")
    bad = sum(not r["ok"] for r in res["pairs"])
    said = "every adjacency is seamless" if not bad else f"{bad} of {res['count']} adjacencies show a seam"
    print(f"verdict: {said} (worst z={res['worst_z']:.2f})")
    return 0 if res["all_ok"] else 1
