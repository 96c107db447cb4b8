"""``texsynth demo``: the main job on a bundled sample, end to end."""
from __future__ import annotations

import sys
from pathlib import Path

from ..clitools import UsageError, add_common, add_peer_options, parse_wh


def register(subparsers) -> None:
    from ..bundled import DEFAULT_SAMPLE, sample_paths

    p = subparsers.add_parser(
        "demo",
        help="synthesize a bundled sample with every method and write a comparison report",
        description=(
            "Synthesize a bundled sample with each method (graph-cut, quilting, exact Efros-Leung, fast pixel "
            "synthesis), render the results on a sphere and a cylinder, synthesize the bundled colour + normal + "
            "height material as one set (material-color.png, material-normal.png, material-height.png) and "
            "render it with its normal map, "
            "and write a self-contained HTML "
            "comparison report (index.html, with report.json and the speed-versus-accuracy chart) into a "
            "folder. Needs nothing but the installed package."
        ),
    )
    add_common(p, output=False)
    p.add_argument("-o", "--output", default="texsynth-demo", metavar="DIR",
                   help="folder for the report and the images, created if missing (default: ./%(default)s)")
    p.add_argument("--sample", default=DEFAULT_SAMPLE, choices=sorted(sample_paths()),
                   help="bundled exemplar to use (default: %(default)s)")
    p.add_argument("--size", default="128x128", metavar="WxH",
                   help="output size of every method (default: %(default)s)")
    add_peer_options(p)
    p.set_defaults(run=run)


def demo_material_section(out: Path, size, seed: int) -> str:
    """The material part of the demo: the bundled colour + normal + height set, synthesized as one."""
    from ..material_report import material_section

    return material_section(out, size=size, seed=seed)


def run(args) -> int:
    import synth
    from ..bundled import load_sample
    from ..report import build_report
    from .report import warn_failed_runs

    from texcore.arrays import parse_size

    size = parse_size(parse_wh(args.size))
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise UsageError(f"output {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create output folder {out}: {exc.strerror or exc}") from None
    exemplar = load_sample(args.sample)
    peer = False if args.no_peer else (args.peer or None)
    index = build_report({args.sample: exemplar}, size=size, methods=list(synth.METHODS), seed=args.seed,
                         out_dir=out, progress=not args.quiet, peer=peer,
                         title=f"texsynth demo: {args.sample}",
                         extra_sections=[demo_material_section(out, size, args.seed)])
    warn_failed_runs(out / "report.json", quiet=args.quiet)
    print(f"report: {index.resolve()}")
    if not args.quiet:
        print(f"open it in a browser: file://{index.resolve()}", file=sys.stderr)
    return 0
