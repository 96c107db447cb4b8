"""``texsynth transfer``: render a guide image in the texture of a style exemplar."""
from __future__ import annotations

import sys

from synth.spec import GRAPHCUT_TRANSFER, TRANSFER

from ..clitools import add_common, check_output_arg, read_image_arg, warn_flags, write_image_arg
from ..material_set import add_in_size_option, sized_exemplar
from ..spec_options import add_method_options, flag_aliases, method_params

#: --method -> the transfer's specification (its options derive from these).
TRANSFER_SPECS = {"quilting": TRANSFER, "graphcut": GRAPHCUT_TRANSFER}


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
    p.add_argument("-v", "--verbose", action="store_true",
                   help="with each warning, the measurements behind it (default: off)")
    p.add_argument("--method", choices=tuple(TRANSFER_SPECS), default="quilting",
                   help="quilting (Efros & Freeman) or graphcut (guide term in the placement cost) "
                        "(default: %(default)s)")
    add_in_size_option(p, "STYLE")
    p.add_argument("--allow-large", action="store_true",
                   help="skip the guard against outputs needing more than half the free memory "
                        "(default: off)")
    add_method_options(p, TRANSFER_SPECS)
    p.set_defaults(run=run, flag_aliases=flag_aliases(TRANSFER_SPECS))


def run(args) -> int:
    import synth

    params = method_params(args, TRANSFER_SPECS, args.method)
    inputs = [args.style, args.guide]
    style, depth = read_image_arg(args.style, what="style")
    guide, _ = read_image_arg(args.guide, what="guide")
    style, _ = sized_exemplar(style, args)
    channels = 1 if style.ndim == 2 else style.shape[2]
    check_output_arg(args.output, inputs=inputs, channels=channels, bit_depth=depth)
    common = {"seed": args.seed, "progress": not args.quiet, "allow_large": args.allow_large}
    if args.method == "quilting":
        result = synth.transfer(style, guide, **params, **common)
    else:
        from synth.methods.graphcut.guidance import graphcut_transfer

        result = graphcut_transfer(style, guide, **params, **common)
    write_image_arg(args.output, result.image, bit_depth=depth, inputs=inputs)
    warn_flags(result, quiet=args.quiet, verbose=getattr(args, "verbose", False))
    if not args.quiet:
        print(f"wrote {args.output} ({result.image.shape[1]}x{result.image.shape[0]}, "
              f"{args.method} transfer, {result.elapsed:.2f} s)", file=sys.stderr)
    return 0
