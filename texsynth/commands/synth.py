"""``texsynth synth``: synthesize a texture from an exemplar image."""
from __future__ import annotations

import json
import sys

import numpy as np

from ..clitools import (UsageError, add_common, check_output_arg, parse_wh, read_image_arg, transparent_pixels, warn,
                        warn_flags)
from ..guided import add_guide_options, guide_inputs
from ..material_set import (add_in_size_option, add_material_options, in_size_shape, large_exemplar_line,
                            material_inputs, read_exemplars, resize_map, write_image_set)
from ..spec_options import add_method_options, method_params

from synth.spec import SPECS


#: How bad arguments are treated: the same rule for every method (texcore.params).
ARGUMENT_RULE = (
    "Bad arguments, the same rule for every method: a wrong type or a value outside its "
    "mathematical range (an even --window, a negative --overlap) is an error; a value valid by "
    "itself but larger than the data allows (--window, --block or --patch larger than the "
    "exemplar, more --levels than its pyramid has) is clamped with one warning line and recorded "
    "in the --diagnostics file; an inconsistent pair (--overlap >= --block or --patch) is an error."
)


def _spec(method: str):
    return SPECS[method]


def method_specs() -> dict:
    """The specifications behind the method options (synth.spec.SPECS)."""
    return dict(SPECS)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "synth",
        help="synthesize a texture from an exemplar image",
        description=(
            "Synthesize a texture from an exemplar. Methods: graphcut (Kwatra et al. 2003, the default), "
            "quilting (Efros & Freeman 2001), efros-leung (exact pixel synthesis, Efros & Leung 1999; "
            "slow, use small sizes), pixel-fast (multiresolution k-coherence pixel synthesis). "
            "Method options left unset keep the method's own default. " + ARGUMENT_RULE
        ),
    )
    p.add_argument("input", metavar="INPUT", nargs="+",
                   help="exemplar image (PNG, JPEG, BMP, TIFF; grey, RGB or RGBA; 8 or 16 bit); several "
                        "exemplars: one output drawing from all of them")
    add_common(p)
    p.add_argument("--method", choices=SPECS, default="graphcut",
                   help="synthesis method (default: %(default)s)")
    p.add_argument("--size", metavar="WxH", default=None,
                   help="output size WIDTHxHEIGHT, e.g. 320x256; a single N means NxN "
                        "(default: twice the exemplar in each direction)")
    add_in_size_option(p, "INPUT (with its --with maps and --exemplar-mask)")
    p.add_argument("--tileable", action="store_true",
                   help="make the output tile seamlessly (wraps left-right and top-bottom) (default: off)")
    p.add_argument("--mask", metavar="MASK", default=None,
                   help="hole filling (" + ", ".join(m for m in SPECS if _spec(m).mask)
                        + "): white pixels of this image (same size as INPUT) are synthesized from the "
                        "rest of INPUT; the output has INPUT's size. An all-black mask selects nothing: "
                        "the output is INPUT unchanged, with a warning (default: none)")
    p.add_argument("--exemplar-mask", metavar="MASK", default=None,
                   help="white pixels of this image (same size as INPUT) are never copied ("
                        + ", ".join(m for m in SPECS if _spec(m).exemplar_mask)
                        + "); added to the transparent pixels of an RGBA input (default: none)")
    p.add_argument("--alpha-as-data", action="store_true",
                   help="treat alpha as ordinary data; by default pixels with alpha 0 are never copied "
                        "(default: off)")
    p.add_argument("--allow-large", action="store_true",
                   help="skip the guard against outputs needing more than half the free memory (default: off)")
    p.add_argument("--diagnostics", metavar="FILE.json", default=None,
                   help="also write parameters, diagnostics and failure flags to this .json file, atomically "
                        "(default: none)")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="with each warning, the measurements behind it (default: off)")
    add_material_options(p)
    add_guide_options(p)
    add_method_options(p, method_specs())
    p.set_defaults(run=run)


def exemplar_mask_params(args, exemplars, spec) -> dict:
    """``exemplar_mask`` from --exemplar-mask and the input's alpha (alpha 0 = never
    copied, unless --alpha-as-data)."""
    exemplar = exemplars[0]
    hide = None
    if args.exemplar_mask is not None:
        if not spec.exemplar_mask:
            with_mask = ", ".join(m for m in SPECS if _spec(m).exemplar_mask)
            raise UsageError(f"--exemplar-mask is not available with --method {args.method}; "
                             f"use --method {with_mask}")
        if len(exemplars) > 1:
            raise UsageError("--exemplar-mask takes one INPUT")
        mask, _ = read_image_arg(args.exemplar_mask, what="exemplar mask")
        if mask.shape[:2] != exemplar.shape[:2]:
            raise UsageError(
                f"exemplar mask is {mask.shape[1]}x{mask.shape[0]} but the input is "
                f"{exemplar.shape[1]}x{exemplar.shape[0]}; they must match")
        hide = (mask if mask.ndim == 2 else mask[..., :3].mean(axis=-1)) > 0.5
    if len(exemplars) == 1 and spec.exemplar_mask:
        transparent = transparent_pixels(exemplar, args)
        if transparent is not None:
            hide = transparent if hide is None else hide | transparent
    return {} if hide is None else {"exemplar_mask": hide}


def _resize_inputs(args, exemplars, material, params) -> list:
    """``--in-size``: the exemplars and every input aligned with them (maps, the exemplar mask) resized
    alike, once their sizes have been checked against each other; ``params`` in place."""
    from texcore.resample import resize

    if args.mask is not None:
        raise UsageError("--in-size cannot be combined with --mask: a hole is filled in the image at its size")
    if "guide" in params:
        raise UsageError("--in-size cannot be combined with guided synthesis: resize the guides with INPUT")
    shapes = [in_size_shape(args.in_size, e.shape[:2]) for e in exemplars]
    material.resize(shapes[0])
    resized = [material.exemplar] + [resize_map(e, s) for e, s in zip(exemplars[1:], shapes[1:])]
    hide = params.get("exemplar_mask")
    if hide is not None:  # hidden where most of a resized pixel was
        params["exemplar_mask"] = resize(hide.astype(np.float32), *shapes[0]) > 0.5
    return resized


def run(args) -> int:
    import synth  # imported here so `texsynth --help` stays fast
    from texcore import check_memory, parse_size

    exemplars, depths = read_exemplars(args.input)
    exemplar, depth = exemplars[0], max(depths)
    material = material_inputs(args, exemplar, depth)
    guide_params, guide_size, guide_paths = guide_inputs(args, exemplar, len(exemplars))
    inputs = list(args.input) + [m for m in (args.mask, args.exemplar_mask) if m] \
        + material.input_paths() + guide_paths
    channels = 1 if exemplar.ndim == 2 else exemplar.shape[2]
    out_path = check_output_arg(args.output, inputs=inputs, channels=channels, bit_depth=depth)
    outputs = material.check_outputs(out_path, inputs)
    if args.diagnostics:
        check_output_arg(args.diagnostics, inputs=inputs + outputs, extensions=(".json",),
                         what="--diagnostics")
    params = {**method_params(args, method_specs(), args.method), **guide_params}
    params.update(exemplar_mask_params(args, exemplars, synth.SPECS[args.method]))
    if args.in_size is not None:
        exemplars = _resize_inputs(args, exemplars, material, params)
        exemplar = material.exemplar = exemplars[0]
    elif args.mask is None:
        warn(large_exemplar_line(exemplar.shape), quiet=args.quiet)
    if args.mask is not None:
        if len(exemplars) > 1:
            raise UsageError("--mask (hole filling) takes one INPUT")
        spec = synth.SPECS[args.method]
        if not spec.mask:
            with_mask = ", ".join(m for m in SPECS if synth.SPECS[m].mask)
            raise UsageError(f"--mask (hole filling) is not available with --method {args.method}; "
                             f"use --method {with_mask}")
        if args.size is not None:
            raise UsageError("--size cannot be combined with --mask: the output has the input's size")
        mask, _ = read_image_arg(args.mask, what="mask")
        if mask.shape[:2] != exemplar.shape[:2]:
            raise UsageError(
                f"mask is {mask.shape[1]}x{mask.shape[0]} but the input is "
                f"{exemplar.shape[1]}x{exemplar.shape[0]}; they must match"
            )
        # Only the boolean hole is kept: the decoded mask (4 B per pixel, 12 for a colour PNG)
        # would otherwise stay in this frame through the whole fill.
        params["mask"] = (mask if mask.ndim == 2 else mask[..., :3].mean(axis=-1)) > 0.5
        del mask
        size = exemplar.shape[:2]
    elif guide_size is not None:
        size = parse_size(guide_size)
    elif args.size is not None:
        size = parse_size(parse_wh(args.size))
    else:
        size = (2 * exemplar.shape[0], 2 * exemplar.shape[1])
    # The methods check memory too; checking the output buffer here fails fast
    # before anything is loaded or allocated.
    check_memory(size[0] * size[1] * (channels * 4 + 16), what=f"a {size[1]}x{size[0]} output",
                 allow_large=args.allow_large)
    common = {"method": args.method, "seed": args.seed, "tileable": args.tileable,
              "progress": not args.quiet, "allow_large": args.allow_large, **params}
    if material.extra:
        result, images = material.synthesize(size, **common)
    elif len(exemplars) > 1:
        result = synth.synthesize(None, size, exemplars=exemplars, **common)
        images = [result.image]
    else:
        result = synth.synthesize(exemplar, size, **common)
        images = [result.image]
    write_image_set(list(zip(outputs, images, material.depths())), inputs=inputs)
    if args.diagnostics:
        from ..io import atomic_write_text

        from synth.detect import explain_flags, result_warnings

        scores = result.diagnostics.get("failure_scores")
        record = {"method": result.method, "params": result.params, "diagnostics": result.diagnostics,
                  "flags": result.flags,
                  "warnings": result_warnings(result),
                  "measurements": explain_flags(result.flags, scores).splitlines(),
                  "elapsed": result.elapsed, **material.record(outputs)}
        try:
            atomic_write_text(args.diagnostics, json.dumps(record, indent=2, default=_jsonable))
        except OSError as exc:
            raise UsageError(f"--diagnostics {args.diagnostics}: {exc.strerror or exc}") from None
    warn_flags(result, quiet=args.quiet, verbose=getattr(args, "verbose", False))
    if not args.quiet:
        extra = f" and {', '.join(str(o) for o in outputs[1:])}" if len(outputs) > 1 else ""
        print(f"wrote {out_path}{extra} ({result.image.shape[1]}x{result.image.shape[0]}, "
              f"{args.method}, {result.elapsed:.2f} s)", file=sys.stderr)
    return 0


def _jsonable(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)
