"""``texsynth transfer``: render a guide image in the texture of a style exemplar."""
from __future__ import annotations

import sys

from ..clitools import (
    UsageError,
    add_common,
    check_output_arg,
    read_image_arg,
    warn,
    write_image_arg,
)

TRANSFER_METHODS = ("quilting", "graphcut")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "transfer",
        help="texture transfer: render a guide image in the texture of a style exemplar",
        description=(
            "Texture transfer (Efros & Freeman 2001, section 3): the output has the guide's size and is "
            "pieced together from blocks of STYLE whose luminance follows the guide's. quilting: "
            "Efros-Freeman's block error alpha * overlap error + (1 - alpha) * correspondence error, "
            "minimum-error boundary cuts. graphcut: the same correspondence term added to the graph-cut "
            "placement cost (Kwatra et al. 2003), min-cut seams. Every output pixel is a copy of a STYLE "
            "pixel."
        ),
    )
    p.add_argument("style", metavar="STYLE", help="style exemplar (the texture to copy from)")
    p.add_argument("--guide", required=True, metavar="GUIDE",
                   help="guide image; the output has its size and follows its luminance (required)")
    add_common(p)
    p.add_argument("--method", choices=TRANSFER_METHODS, default="quilting",
                   help="quilting (Efros & Freeman) or graphcut (guide term in the placement cost) "
                        "(default: %(default)s)")
    p.add_argument("--alpha", type=float, default=None, metavar="A",
                   help="balance in [0, 1]: weight of the texture (overlap) term, 1 - A that of the guide; "
                        "small A follows the guide closely (default: quilting 0.1, or the paper's schedule "
                        "0.1 .. 0.9 over --iterations; graphcut 0.5)")
    p.add_argument("--iterations", type=int, default=None, metavar="N",
                   help="quilting: passes with blocks a third smaller each time, 1 to 16 (default: 1)")
    p.add_argument("--block", type=int, default=None, metavar="N",
                   help="block (quilting) or patch (graphcut) side in pixels; larger than the style: clamped "
                        "with a warning (default: min(16, style side))")
    p.add_argument("--overlap", type=int, default=None, metavar="N",
                   help="overlap in pixels (default: block/6 for quilting, patch/3 for graphcut)")
    p.add_argument("--tolerance", type=float, default=None, metavar="T",
                   help="quilting: candidates within (1+T) of the best block error (default: 0.1)")
    p.add_argument("--no-match-luminance", action="store_true",
                   help="compare the guide's luminance as it is, without first remapping it to the style's "
                        "mean and spread (default: remap)")
    p.add_argument("--allow-large", action="store_true",
                   help="skip the guard against outputs needing more than half the free memory "
                        "(default: off)")
    # Graph cut's "patch" is this command's --block (messages name the flag).
    p.set_defaults(run=run, flag_aliases={"patch": "--block"})


def _check(args):
    # Ranges and sizes are the library's to check (one rule: out of range is an
    # error, a block larger than the style is clamped with a warning).
    if args.method == "graphcut":
        for opt in ("iterations", "tolerance"):
            if getattr(args, opt) is not None:
                raise UsageError(f"--{opt} does not apply to --method graphcut (it is for quilting)")


def run(args) -> int:
    import synth

    _check(args)
    inputs = [args.style, args.guide]
    style, depth = read_image_arg(args.style, what="style")
    guide, _ = read_image_arg(args.guide, what="guide")
    channels = 1 if style.ndim == 2 else style.shape[2]
    check_output_arg(args.output, inputs=inputs, channels=channels, bit_depth=depth)
    common = {"seed": args.seed, "progress": not args.quiet, "allow_large": args.allow_large,
              "match_luminance": not args.no_match_luminance}
    if args.method == "quilting":
        params = {k: v for k, v in (("block", args.block), ("overlap", args.overlap), ("alpha", args.alpha),
                                    ("iterations", args.iterations), ("tolerance", args.tolerance))
                  if v is not None}
        result = synth.transfer(style, guide, **params, **common)
    else:
        from synth.guidance import graphcut_transfer

        params = {k: v for k, v in (("patch", args.block), ("overlap", args.overlap), ("alpha", args.alpha))
                  if v is not None}
        result = graphcut_transfer(style, guide, **params, **common)
    write_image_arg(args.output, result.image, bit_depth=depth, inputs=inputs)
    from synth.detect import describe_flags

    warn(describe_flags(result.flags, result.diagnostics.get("failure_scores"), method=result.method), quiet=args.quiet)
    if not args.quiet:
        print(f"wrote {args.output} ({result.image.shape[1]}x{result.image.shape[0]}, "
              f"{args.method} transfer, {result.elapsed:.2f} s)", file=sys.stderr)
    return 0
