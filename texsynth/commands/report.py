"""``texsynth report``: a self-contained HTML page comparing the methods."""
from __future__ import annotations

from pathlib import Path

from ..clitools import UsageError, add_common, add_peer_options, output_folder, parse_wh, warn
from .bench import load_exemplars, parse_methods

#: Files ``texsynth report`` writes into its folder.
REPORT_FILES = ("index.html", "report.json", "speed_accuracy.png", "speed_accuracy.svg")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "report",
        help="write a self-contained HTML page comparing the methods on exemplars",
        description=(
            "Run each method on each exemplar at the same size and seed and write DIR/index.html: one "
            "self-contained page (images embedded, no network) with the outputs, 2x2 tilings, provenance "
            "and seam maps, 3-D views with the tiling check (u/v wrap, cylinder and sphere seams, poles), "
            "metrics with times, failure flags and the speed-versus-accuracy chart. Each output is larger "
            "than its exemplar (unless --size says otherwise) and each method has a time budget: exact "
            "Efros-Leung runs on a downscaled exemplar, or is skipped, when it would take longer; the page "
            "and report.json say what was chosen. Also writes DIR/speed_accuracy.png/.svg and "
            "DIR/report.json. Prints the page's path."
        ),
    )
    p.add_argument("exemplars", nargs="*", metavar="EXEMPLAR", help="exemplar images (default: the bundled samples)")
    add_common(p, output=False)
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="output folder, created if missing (required)")
    p.add_argument("--size", metavar="WxH", default=None,
                   help="output size of every method (default: per exemplar, twice its side up to 512 px and "
                        "at least 1.25 times it, so that a verbatim copy is no answer)")
    p.add_argument("--budget", type=float, default=None, metavar="SECONDS",
                   help="time budget of each method on each exemplar; exact efros-leung runs on a downscaled "
                        "exemplar, or is skipped, when its estimate exceeds it (default: 20)")
    p.add_argument("--tileable", action="store_true",
                   help="synthesize tileable outputs (the tiling check then should pass) (default: off)")
    p.add_argument("--methods", metavar="M1,M2", default=None,
                   help="methods, comma-separated: efros-leung, pixel-fast, quilting, graphcut (default: all)")
    p.add_argument("--large-surface", action="store_true",
                   help="add a 'large surface' section per exemplar: 8x8 tiles of one repeated seamless tile "
                        "beside a corner tile set's hashed layout, with their repeat scores (default: off)")
    add_peer_options(p)
    p.set_defaults(run=run)


def run(args) -> int:
    from ..peer import find_peer
    from ..report import build_report

    from ..plan import DEFAULT_BUDGET_S

    methods = parse_methods(args.methods)
    size = parse_wh(args.size) if args.size is not None else None
    budget = DEFAULT_BUDGET_S if args.budget is None else args.budget
    if not budget > 0:
        raise UsageError(f"--budget must be more than 0 seconds, got {args.budget:g}")
    exemplars = load_exemplars(args.exemplars)
    peer = False if args.no_peer else None
    if args.peer:
        peer = find_peer(args.peer)
        if peer is None:
            raise UsageError(f"--peer {args.peer}: not found or not executable")
    with output_folder(args.output, inputs=args.exemplars, writes=REPORT_FILES) as out:
        extra = []
        if args.large_surface:
            from ..report import large_surface_section

            extra = [large_surface_section(n, ex, seed=args.seed) for n, ex in exemplars.items()]
        index = build_report(exemplars, size=size, methods=methods, seed=args.seed, out_dir=out,
                             progress=not args.quiet, peer=peer, tileable=args.tileable, budget_s=budget,
                             extra_sections=extra)
    warn_failed_runs(out / "report.json", quiet=args.quiet)
    print(index)
    return 0


def warn_failed_runs(records_json, *, quiet: bool) -> None:
    """One warning line per run that failed (the report shows them too)."""
    import json

    for r in json.loads(Path(records_json).read_text())["records"]:
        if r.get("error"):
            warn(f"{r['exemplar']}: {r['method']} {r.get('setting', '')}: {r['error']}", quiet=quiet)
        elif (r.get("plan") or {}).get("note"):
            warn(f"{r['exemplar']}: {r['plan']['note']}", quiet=quiet)
