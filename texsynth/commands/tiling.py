"""``texsynth tiling``: does a texture tile? Scores in texture space and on a cylinder and a sphere.

Exit status: 0 when it tiles, 1 when it does not, 2 on bad input.
"""
from __future__ import annotations

import argparse

from ..clitools import UsageError, print_json, read_image_arg


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "tiling",
        help="measure how well a texture tiles (wrap-around borders, cylinder/sphere seams, poles)",
        description=(
            "Measure how well TEXTURE tiles: the jumps across its left/right and top/bottom "
            "wrap-around borders against the interior's neighbour jumps (at 1, 2, 4x scale), "
            "the discontinuity across the u = 0 seam when mapped on a cylinder and a sphere, "
            "and the pinching at the sphere's poles. A border or seam fails when its jump is "
            "more than 3 interior spreads (p95 - median) above the interior median and larger "
            "than every interior jump. Exit status 0 when it tiles, 1 when it does not, "
            "2 on bad input."
        ),
    )
    p.add_argument("texture", metavar="TEXTURE", help="texture image (gray or colour), at least 16x16")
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
    image, _ = read_image_arg(args.texture, what="texture")
    scores = tiling_scores(image, scales=args.scales)
    tiles, reasons = verdict(scores, strict_poles=args.strict_poles)
    if args.json:
        print_json({"texture": str(args.texture), "tiles": tiles, "reasons": reasons, "scores": scores})
    else:
        h, w = scores["shape"]
        print(f"{args.texture} ({w}x{h})")
        for line in reasons:
            print(f"  {line}")
        print(f"verdict: {'tiles' if tiles else 'does not tile'}")
    return 0 if tiles else 1
