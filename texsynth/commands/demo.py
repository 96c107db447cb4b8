"""``texsynth demo``: the main job on a bundled sample, end to end."""
from __future__ import annotations

import sys
from pathlib import Path

from ..clitools import add_common, add_peer_options, output_folder, parse_wh


def register(subparsers) -> None:
    from ..bundled import DEFAULT_SAMPLE, sample_paths

    p = subparsers.add_parser(
        "demo",
        help="synthesize a bundled sample with every method and write a comparison report",
        description=(
            "Synthesize a bundled sample with each method (graph-cut, quilting, exact Efros-Leung, fast "
            "pixel synthesis) as tileable textures, render the results on a sphere and a cylinder, check "
            "that they tile (mapping.tiling: u/v wrap, cylinder and sphere seams, poles), synthesize the "
            "bundled colour + normal + height material as one set (material-color.png, material-normal.png, "
            "material-height.png) and render it with its normal map, and write a self-contained HTML "
            "comparison report (index.html, with report.json and the speed-versus-accuracy chart) into a "
            "folder. Needs nothing but the installed package; takes seconds."
        ),
    )
    add_common(p, output=False)
    p.add_argument("-o", "--output", default="texsynth-demo", metavar="DIR",
                   help="folder for the report, created if missing: index.html (every image is embedded in "
                        "the page), report.json and the speed-versus-accuracy chart (PNG, SVG) "
                        "(default: ./%(default)s)")
    p.add_argument("--sample", default=DEFAULT_SAMPLE, choices=sorted(sample_paths()),
                   help="bundled exemplar to use (default: %(default)s)")
    p.add_argument("--size", default=None, metavar="WxH",
                   help="output size of every method (default: twice the sample's side, 192x192)")
    add_peer_options(p)
    p.set_defaults(run=run)


def demo_material_section(out: Path, size, seed: int) -> str:
    """The material part of the demo: the bundled colour + normal + height set, synthesized as one."""
    from ..report.material import DEMO_MATERIAL_METHOD, material_section

    return material_section(out, size=size, seed=seed, method=DEMO_MATERIAL_METHOD)


def run(args) -> int:
    import synth
    from texcore.arrays import parse_size

    from ..bundled import load_sample
    from ..report import build_report
    from ..report.material import MATERIAL_FILES
    from .report import REPORT_FILES, warn_failed_runs

    size = parse_size(parse_wh(args.size)) if args.size is not None else None
    exemplar = load_sample(args.sample)
    peer = False if args.no_peer else (args.peer or None)
    with output_folder(args.output, writes=REPORT_FILES + MATERIAL_FILES) as out:
        # Tileable: the demo's job ends on a sphere and a cylinder, where a wrap seam would show.
        index = build_report({args.sample: exemplar}, size=size, methods=list(synth.METHODS), seed=args.seed,
                             out_dir=out, progress=not args.quiet, peer=peer, tileable=True,
                             title=f"texsynth demo: {args.sample} (tileable)",
                             extra_sections=[demo_material_section(out, size, args.seed)])
    warn_failed_runs(out / "report.json", quiet=args.quiet)
    print(f"report: {index.resolve()}")
    if not args.quiet:
        print(f"open it in a browser: file://{index.resolve()}", file=sys.stderr)
    return 0
