"""``texsynth bench``: time and score every method over a parameter sweep."""
from __future__ import annotations

from pathlib import Path

from ..clitools import UsageError, add_common, add_peer_options, output_folder, parse_wh, read_image_arg, warn

_EPILOG = (
    "Writes DIR/bench.json (records and run settings), DIR/bench.csv (one row per run: method, setting, "
    "exemplar, size, seed, wall time, every metric of synth.metrics.evaluate, failure flags) and "
    "DIR/speed_accuracy.png/.svg. The default sweep takes a few minutes on two cores; --quick takes seconds."
)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "bench",
        help="time and score every method over a sweep of its parameters",
        description=(
            "Run every synthesis method over a sweep of its main parameters on a set of exemplars, record "
            "wall time and every quality metric, and chart speed against accuracy. The Rust "
            "texture-synthesis command line is included as a peer when it is found."
        ),
        epilog=_EPILOG,
    )
    p.add_argument("exemplars", nargs="*", metavar="EXEMPLAR",
                   help="exemplar images (default: the bundled samples)")
    add_common(p, output=False)
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="output folder, created if missing (required)")
    p.add_argument("--methods", metavar="M1,M2", default=None,
                   help="methods to run, comma-separated: efros-leung, pixel-fast, quilting, graphcut "
                        "(default: all)")
    p.add_argument("--size", metavar="WxH", default=None,
                   help="one output size for every method (default: per method, efros-leung 48x48, the others "
                        "128x128; --quick: 24x24)")
    p.add_argument("--quick", action="store_true",
                   help="a tiny sweep, one setting per method at 24x24, for smoke tests; with --size at most "
                        "128x128 (default: off)")
    add_peer_options(p)
    p.set_defaults(run=run)


#: The largest output area (as a square side) ``--quick`` accepts: exact Efros-Leung is
#: quadratic, so a large ``--size`` would turn the seconds-long smoke test into minutes or hours.
QUICK_MAX_SIDE = 128

#: Files ``texsynth bench`` writes into its folder.
BENCH_FILES = ("bench.json", "bench.csv", "speed_accuracy.png", "speed_accuracy.svg")


def parse_methods(value) -> list[str] | None:
    """``--methods a,b`` -> ``["a", "b"]``, checked against synth.METHODS."""
    import synth

    if value is None:
        return None
    names = [n.strip() for n in value.split(",") if n.strip()]
    bad = [n for n in names if n not in synth.METHODS]
    if bad or not names:
        raise UsageError(f"--methods: unknown method {', '.join(bad) or '(none)'}; choose from "
                         f"{', '.join(synth.METHODS)}")
    return list(dict.fromkeys(names))


def load_exemplars(paths) -> dict:
    """``{name: image}`` from the given files, or the bundled samples when none are given."""
    from ..bundled import sample_paths

    if not paths:
        paths = [str(p) for p in sample_paths().values()]
        if not paths:
            raise UsageError("no exemplars given and no bundled samples found")
    out = {}
    for path in paths:
        img, _ = read_image_arg(path, what="exemplar")
        name, n = Path(path).stem, 2
        while name in out:
            name, n = f"{Path(path).stem}-{n}", n + 1
        out[name] = img
    return out


def run(args) -> int:
    import synth

    from ..charts import speed_accuracy_chart
    from ..peer import find_peer, peer_version
    from ..sweep import default_settings, run_sweep, write_csv, write_json

    methods = parse_methods(args.methods)
    size = parse_wh(args.size) if args.size else None
    exemplars = load_exemplars(args.exemplars)
    peer = None
    if args.peer:
        peer = find_peer(args.peer)
        if peer is None:
            raise UsageError(f"--peer {args.peer}: not found or not executable")
    elif not args.no_peer:
        peer = find_peer()
        if peer is None:
            warn("texture-synthesis not found on PATH or in ~/.cargo/bin: peer columns skipped "
                 "(cargo install texture-synthesis-cli, or --peer PATH)", quiet=args.quiet)
    if args.quick and size is not None and size[0] * size[1] > QUICK_MAX_SIDE ** 2:
        raise UsageError(f"--quick is a smoke test that takes seconds, for sizes up to {QUICK_MAX_SIDE}x"
                         f"{QUICK_MAX_SIDE}; got --size {size[1]}x{size[0]}: drop --quick to bench that size")
    settings = default_settings(methods, quick=args.quick, size=size)
    _warn_slow(settings, exemplars, quiet=args.quiet)
    with output_folder(args.output, inputs=args.exemplars, writes=BENCH_FILES) as out:
        records = run_sweep(exemplars, settings, seed=args.seed, peer=peer, progress=not args.quiet)
        meta = {
            "size": args.size,
            "exemplars": {n: list(img.shape) for n, img in exemplars.items()},
            "methods": methods or list(synth.METHODS),
            "quick": bool(args.quick),
            "seed": args.seed,
            "settings": [{"method": s.method, "setting": s.label, "params": s.params, "size": list(s.size)}
                         for s in settings],
            "peer": peer_version(peer) if peer else None,
        }
        write_json(records, out / "bench.json", meta=meta)
        write_csv(records, out / "bench.csv")
        charts = speed_accuracy_chart(records, out / "speed_accuracy",
                                      title=f"Speed versus accuracy, mean over {len(exemplars)} exemplar(s)")
        failed = [r for r in records if r.get("error")]
        for r in failed:
            warn(f"{r['exemplar']}: {r['method']} {r['setting']}: {r['error']}", quiet=args.quiet)
        _print_summary(records)
        print(f"wrote {out / 'bench.json'}, {out / 'bench.csv'}, {charts[0]}, {charts[1]}")
        return 0


def _warn_slow(settings, exemplars, *, quiet: bool) -> None:
    """One warning per setting estimated to take over a minute per exemplar (exact Efros-Leung)."""
    from ..plan import estimate_seconds

    for s in settings:
        est = max(estimate_seconds(s.method, img.shape, s.size, s.params) for img in exemplars.values())
        if est > 60:
            warn(f"{s.method} {s.label} at {s.size[1]}x{s.size[0]}: estimated {est / 60:.0f} min per "
                 "exemplar (exact synthesis grows with output pixels x exemplar windows); a smaller --size is faster",
                 quiet=quiet)


def _print_summary(records) -> None:
    from ..charts import metric_key

    coh, comp = metric_key(records, "coherence"), metric_key(records, "completeness")
    rows = {}
    for r in records:
        if r.get("error"):
            continue
        rows.setdefault((r["method"], r["setting"], r["height"], r["width"]), []).append(r)
    print(f"{'method':<18} {'setting':<22} {'size':>8} {'time s':>8} {'s/MP':>8} "
          f"{'coherence':>10} {'complete':>9} flagged")
    for (m, s, h, w), rs in rows.items():
        def mean(k, rs=rs):
            vals = [r[k] for r in rs if k and isinstance(r.get(k), (int, float))]
            return f"{sum(vals) / len(vals):.4g}" if vals else "-"
        flagged = sum(any(r.get(k) for k in r if k.startswith("flag_")) for r in rs)
        print(f"{m:<18} {s:<22} {f'{w}x{h}':>8} {mean('time_s'):>8} {mean('s_per_mpx'):>8} "
              f"{mean(coh):>10} {mean(comp):>9} {flagged}/{len(rs)}")
