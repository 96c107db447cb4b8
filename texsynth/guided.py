"""Guide maps for ``texsynth synth`` (``--guide-exemplar``, ``--guide-target``).

Image analogies' guided synthesis with graph cut (:mod:`synth.methods.graphcut.guidance`): the
exemplar's guide says what each exemplar pixel is, the target guide says what
each output pixel should be; the output has the target guide's size.
"""
from __future__ import annotations

from .clitools import UsageError, parse_wh, read_image_arg

__all__ = ["add_guide_options", "guide_inputs"]


def add_guide_options(parser) -> None:
    g = parser.add_argument_group("guided synthesis (graphcut)")
    g.add_argument("--guide-exemplar", default=None, metavar="GUIDE.png",
                   help="a map of INPUT (same size): what each exemplar pixel is (default: none)")
    g.add_argument("--guide-target", default=None, metavar="GUIDE.png",
                   help="the same kind of map for the output, which gets its size (default: none)")
    g.add_argument("--guide-alpha", type=float, default=None, metavar="A",
                   help="weight of the texture (overlap) term in [0, 1]; 1 - A weighs the guide "
                        "(default: 0.5; "
                        "with guides --k defaults to 0.01 and --patch to min(16, INPUT side))")


def guide_inputs(args, exemplar, n_exemplars: int = 1):
    """``(params, size, paths)``: the guide for the method, the output size, the guide files.

    Everything is checked here, before any work: both guides or neither, graph
    cut only, one exemplar, the exemplar guide of INPUT's size, a --size that
    agrees with the target guide.
    """
    ge, gt = args.guide_exemplar, args.guide_target
    if ge is None and gt is None:
        if args.guide_alpha is not None:
            raise UsageError("--guide-alpha needs --guide-exemplar and --guide-target")
        return {}, None, []
    if ge is None or gt is None:
        raise UsageError("guided synthesis needs both --guide-exemplar and --guide-target")
    if args.method != "graphcut":
        raise UsageError(f"guided synthesis is available with --method graphcut, not {args.method}")
    if n_exemplars > 1:
        raise UsageError("guided synthesis takes one INPUT")
    if args.placement == "random":
        raise UsageError("guided synthesis needs --placement entire or subpatch, not random")
    alpha = 0.5 if args.guide_alpha is None else args.guide_alpha
    if not 0.0 <= alpha <= 1.0:
        raise UsageError(f"--guide-alpha must be in [0, 1], got {alpha}")
    g_ex, _ = read_image_arg(ge, what="--guide-exemplar")
    g_t, _ = read_image_arg(gt, what="--guide-target")
    if g_ex.shape[:2] != exemplar.shape[:2]:
        raise UsageError(f"--guide-exemplar is {g_ex.shape[1]}x{g_ex.shape[0]} but INPUT is "
                         f"{exemplar.shape[1]}x{exemplar.shape[0]}; they must match")
    size = g_t.shape[:2]
    if args.size is not None and parse_wh(args.size) != size:
        raise UsageError(f"--size {args.size} disagrees with --guide-target ({size[1]}x{size[0]}); "
                         "the output has the target guide's size (leave --size out)")
    from synth.methods.graphcut.guidance import make_guide

    guide = make_guide(exemplar.shape[:2], g_ex, g_t, alpha=alpha, tileable=args.tileable)
    params = {"guide": guide}
    # As synth.methods.graphcut.guidance.graphcut_transfer: the guide is followed at the scale of
    # a patch, and greedier placement follows it (see guided_graphcut).
    if args.k is None:
        params["k"] = 0.01
    if args.patch is None:
        params["patch"] = min(16, *exemplar.shape[:2])
    return params, size, [ge, gt]
