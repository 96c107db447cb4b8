"""``texsynth synth``: synthesize a texture from an exemplar image."""
from __future__ import annotations

import json
import sys

import numpy as np

from ..clitools import (UsageError, add_common, check_output_arg, parse_wh, read_image_arg,
                        warn, write_image_arg)

# CLI option -> (keyword of the method's function, methods it applies to).
# Options left at None are not passed, so each method keeps its own default.
_METHOD_OPTIONS = {
    "exemplar_tileable": ("exemplar_tileable", {"efros-leung", "quilting"}),
    "window": ("window", {"efros-leung", "pixel-fast"}),
    "err_threshold": ("err_threshold", {"efros-leung"}),
    "max_err_threshold": ("max_err_threshold", {"efros-leung"}),
    "candidates": ("k", {"pixel-fast"}),
    "levels": ("levels", {"pixel-fast"}),
    "passes": ("passes", {"pixel-fast"}),
    "jitter": ("jitter", {"pixel-fast"}),
    "block": ("block", {"quilting"}),
    "overlap": ("overlap", {"quilting", "graphcut"}),
    "tolerance": ("tolerance", {"quilting"}),
    "patch": ("patch", {"graphcut"}),
    "placement": ("placement", {"graphcut"}),
    "k": ("k", {"graphcut"}),
    "refine": ("refine", {"graphcut"}),
    "gradient_cost": ("gradient_cost", {"graphcut"}),
    "feather": ("feather", {"graphcut"}),
    "backend": ("backend", {"graphcut"}),
}

METHOD_CHOICES = ("graphcut", "quilting", "efros-leung", "pixel-fast")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "synth",
        help="synthesize a texture from an exemplar image",
        description=(
            "Synthesize a texture from an exemplar. Methods: graphcut (Kwatra et al. 2003, the default), "
            "quilting (Efros & Freeman 2001), efros-leung (exact pixel synthesis, Efros & Leung 1999; "
            "slow, use small sizes), pixel-fast (multiresolution k-coherence pixel synthesis). "
            "Method options left unset keep the method's own default, listed in its docstring."
        ),
    )
    p.add_argument("input", metavar="INPUT", help="exemplar image (PNG, JPEG, BMP, TIFF; grey, RGB or RGBA; 8 or 16 bit)")
    add_common(p)
    p.add_argument("--method", choices=METHOD_CHOICES, default="graphcut",
                   help="synthesis method (default: %(default)s)")
    p.add_argument("--size", metavar="WxH", default=None,
                   help="output size, e.g. 256x256 (default: twice the exemplar in each direction)")
    p.add_argument("--tileable", action="store_true",
                   help="make the output tile seamlessly (wraps left-right and top-bottom) (default: off)")
    p.add_argument("--exemplar-tileable", action="store_true", default=None,
                   help="efros-leung, quilting: the exemplar itself tiles, so windows may wrap around it (default: off)")
    p.add_argument("--mask", metavar="MASK", default=None,
                   help="hole filling (efros-leung only): white pixels of this image (same size as INPUT) are "
                        "synthesized from the rest of INPUT; the output has INPUT's size (default: none)")
    p.add_argument("--allow-large", action="store_true",
                   help="skip the guard against outputs needing more than half the free memory (default: off)")
    p.add_argument("--diagnostics", metavar="FILE.json", default=None,
                   help="also write parameters, diagnostics and failure flags to this .json file, atomically "
                        "(default: none)")
    g = p.add_argument_group("efros-leung and pixel-fast")
    g.add_argument("--window", type=int, default=None, metavar="N",
                   help="odd neighbourhood side in pixels (default: 11 for efros-leung, 7 for pixel-fast)")
    g.add_argument("--err-threshold", type=float, default=None, metavar="E",
                   help="efros-leung: candidates within (1+E) of the best match (default: 0.1)")
    g.add_argument("--max-err-threshold", type=float, default=None, metavar="E",
                   help="efros-leung: a pixel is filled only if its match error is below E (default: 0.3)")
    g.add_argument("--candidates", type=int, default=None, metavar="K",
                   help="pixel-fast: k-coherence candidates per neighbour; 1 is plain coherence (default: 1)")
    g.add_argument("--levels", type=int, default=None, metavar="L",
                   help="pixel-fast: pyramid levels (default: as many as keep the coarsest exemplar level >= 12 px)")
    g.add_argument("--passes", type=int, default=None, metavar="N",
                   help="pixel-fast: correction passes per level (default: 2)")
    g.add_argument("--jitter", type=float, default=None, metavar="J",
                   help="pixel-fast: share of coordinates jittered after each upsampling, in [0, 1] (default: 0.1)")
    g = p.add_argument_group("quilting and graphcut")
    g.add_argument("--block", type=int, default=None, metavar="N",
                   help="quilting: block side in pixels (default: min(32, exemplar side))")
    g.add_argument("--overlap", type=int, default=None, metavar="N",
                   help="overlap in pixels (default: block/6 for quilting, patch/3 for graphcut)")
    g.add_argument("--tolerance", type=float, default=None, metavar="T",
                   help="quilting: blocks within (1+T) of the best overlap error are candidates (default: 0.1)")
    g.add_argument("--patch", type=int, default=None, metavar="N",
                   help="graphcut: patch side in pixels (default: min(64, half the exemplar side))")
    g.add_argument("--placement", choices=("random", "entire", "subpatch"), default=None,
                   help="graphcut: patch placement strategy (default: entire)")
    g.add_argument("--k", type=float, default=None, metavar="K",
                   help="graphcut: placement temperature, P ~ exp(-C/(k sigma^2)) (default: 0.1)")
    g.add_argument("--refine", type=int, default=None, metavar="N",
                   help="graphcut: refinement passes over the worst seams, stopping early when the seam cost stops falling (default: 2)")
    g.add_argument("--gradient-cost", action="store_true", default=None,
                   help="graphcut: gradient-normalised seam cost, eq. 5 of the paper (default: off)")
    g.add_argument("--feather", type=int, default=None, metavar="N",
                   help="graphcut: feather seams over N pixels (default: 0, exact copies)")
    g.add_argument("--backend", choices=("pymaxflow", "networkx"), default=None,
                   help="graphcut: min-cut engine; networkx is the slow reference (default: pymaxflow)")
    p.set_defaults(run=run)


def method_params(args) -> dict:
    """Keyword arguments for the chosen method from the options that were set."""
    params = {}
    for dest, (kw, methods) in _METHOD_OPTIONS.items():
        value = getattr(args, dest)
        if value is None:
            continue
        if args.method not in methods:
            flag = "--" + dest.replace("_", "-")
            raise UsageError(f"{flag} does not apply to --method {args.method} (it is for {', '.join(sorted(methods))})")
        params[kw] = value
    return params


def run(args) -> int:
    import synth  # imported here so `texsynth --help` stays fast
    from synth._validate import check_memory, parse_size

    exemplar, depth = read_image_arg(args.input)
    inputs = [args.input] + ([args.mask] if args.mask else [])
    channels = 1 if exemplar.ndim == 2 else exemplar.shape[2]
    out_path = check_output_arg(args.output, inputs=inputs, channels=channels)
    if args.diagnostics:
        check_output_arg(args.diagnostics, inputs=inputs + [args.output], extensions=(".json",))
    params = method_params(args)
    if args.mask is not None:
        if args.method != "efros-leung":
            raise UsageError("--mask (hole filling) is available with --method efros-leung only")
        if args.size is not None:
            raise UsageError("--size cannot be combined with --mask: the output has the input's size")
        mask, _ = read_image_arg(args.mask, what="mask")
        if mask.shape[:2] != exemplar.shape[:2]:
            raise UsageError(
                f"mask is {mask.shape[1]}x{mask.shape[0]} but the input is "
                f"{exemplar.shape[1]}x{exemplar.shape[0]}; they must match"
            )
        gray = mask if mask.ndim == 2 else mask[..., :3].mean(axis=-1)
        params["mask"] = gray > 0.5
        size = exemplar.shape[:2]
    elif args.size is not None:
        size = parse_size(parse_wh(args.size))
    else:
        size = (2 * exemplar.shape[0], 2 * exemplar.shape[1])
    # The methods check memory too; checking the output buffer here fails fast
    # before anything is loaded or allocated.
    check_memory(size[0] * size[1] * (channels * 4 + 16), what=f"a {size[1]}x{size[0]} output",
                 allow_large=args.allow_large)
    result = synth.synthesize(
        exemplar, size, method=args.method, seed=args.seed, tileable=args.tileable,
        progress=not args.quiet, allow_large=args.allow_large, **params,
    )
    write_image_arg(str(out_path), result.image, bit_depth=depth, inputs=inputs)
    if args.diagnostics:
        from ..io import atomic_write_text

        record = {"method": result.method, "params": result.params, "diagnostics": result.diagnostics,
                  "flags": result.flags, "elapsed": result.elapsed}
        try:
            atomic_write_text(args.diagnostics, json.dumps(record, indent=2, default=_jsonable))
        except OSError as exc:
            raise UsageError(f"diagnostics {args.diagnostics}: {exc.strerror or exc}") from None
    from synth.detect import describe_flags

    warn(describe_flags(result.flags, result.diagnostics.get("failure_scores")), quiet=args.quiet)
    if not args.quiet:
        print(f"wrote {out_path} ({result.image.shape[1]}x{result.image.shape[0]}, "
              f"{args.method}, {result.elapsed:.2f} s)", file=sys.stderr)
    return 0


def _jsonable(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)
