"""``texsynth seamless``: keep a photo, rebuild a band along its wrap borders so that it tiles."""
from __future__ import annotations

import argparse
import sys

from ..clitools import (
    add_common,
    check_output_arg,
    read_image_arg,
    transparent_pixels,
    warn_flags,
    write_image_arg,
)

from synth.spec import SPECS

#: Every method that fills holes can rebuild the band.
METHOD_CHOICES = tuple(m for m, spec in SPECS.items() if spec.mask)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "seamless",
        help="make a photo tile: rebuild a band along its wrap borders, keep the rest",
        description=(
            "Make PHOTO tile seamlessly while keeping it: the photo is rolled by half its size, the "
            "band across its wrap borders (now a central cross) is filled as a hole from the rest of "
            "the photo with toroidal neighbourhoods, and the result is rolled back. The output has "
            "the photo's size and is bit-identical outside the band; check it with 'texsynth tiling'."
        ),
    )
    p.add_argument("photo", metavar="PHOTO", help="photo (PNG, JPEG, BMP, TIFF; grey, RGB or RGBA)")
    add_common(p)
    p.add_argument("--band", type=int, default=None, metavar="N",
                   help="width in pixels of the rebuilt band across each wrap border, >= 1; wider than "
                        "half the smaller side is clamped with a warning (default: max(2, smaller side / 8))")
    p.add_argument("--method", choices=METHOD_CHOICES, default="pixel-fast",
                   help="hole-filling method (default: %(default)s)")
    p.add_argument("--blend", choices=("auto", "none"), default="auto",
                   help="auto: spread the step where the band meets the photo into the band by "
                        "gradient-domain blending (synth.steps.blend); none: the band's pixels stay exact "
                        "copies (default: %(default)s)")
    p.add_argument("--alpha-as-data", action="store_true",
                   help="treat alpha as ordinary data; by default pixels with alpha 0 are never copied "
                        "(default: off)")
    p.set_defaults(run=run)


def tiles_already(photo) -> bool:
    """Whether ``photo`` already tiles on a plane: no seam a person sees at its left/right and
    top/bottom wrap borders at any scale (:func:`mapping.tiling.seam_at`, which lets a border run
    along the texture's own joints). Most game material maps do."""
    from mapping.tiling import MIN_SIDE, seam_at, tiling_scores

    if min(photo.shape[:2]) < MIN_SIDE:
        return False
    scores = tiling_scores(photo)
    return not (seam_at(scores, "u") or seam_at(scores, "v"))


def run(args: argparse.Namespace) -> int:
    from synth.compose.seamless import check_band, make_tileable

    photo, depth = read_image_arg(args.photo, what="photo")
    channels = 1 if photo.ndim == 2 else photo.shape[2]
    out_path = check_output_arg(args.output, inputs=[args.photo], channels=channels, bit_depth=depth)
    band = check_band(args.band, photo.shape[:2])   # a ParameterError names --band
    hide = transparent_pixels(photo, args, what="photo")
    if not args.quiet and tiles_already(photo):
        # Rebuilding the band of a photo that tiles can only blur or break what was there.
        print(f"texsynth: warning: {args.photo} already tiles (no seam at its wrap borders): "
              "it may serve as it is; the band is rebuilt anyway", file=sys.stderr)
    result = make_tileable(photo, band, method=args.method, seed=args.seed, exemplar_mask=hide,
                           progress=not args.quiet, blend=args.blend)
    write_image_arg(str(out_path), result.image, bit_depth=depth, inputs=[args.photo])
    warn_flags(result, quiet=args.quiet)
    if not args.quiet:
        d = result.diagnostics
        print(f"wrote {out_path} (band {band} px, {args.method}, wrap seam ratio "
              f"{d['wrap_seam_before']:.2f} -> {d['wrap_seam_after']:.2f}, {result.elapsed:.2f} s)",
              file=sys.stderr)
    return 0
