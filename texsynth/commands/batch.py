"""``texsynth batch``: many synth jobs from a folder or a manifest, resumable, on a Dask cluster."""
from __future__ import annotations

import os
from pathlib import Path
import sys

from ..clitools import UsageError, parse_wh
from ..material_set import add_in_size_option, in_size_shape
from ..spec_options import add_method_options, merged_options
from .synth import method_specs

SCHEDULER_ENV = "TEXSYNTH_SCHEDULER"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "batch",
        help="synthesize every image of a folder or every job of a manifest, resumably, in parallel",
        description=(
            "Run many 'texsynth synth' jobs. JOBS is a folder (one job per image; files sharing a stem with a "
            "map suffix such as brick_normal.png or bark/normal.png form one material set) or a manifest "
            "(.toml or .csv, one job per row; see docs/batch.md). Each job writes OUTDIR/<job>/ with the "
            "outputs synth would write, a thumbnail and diagnostics.json, all or nothing; the batch writes "
            "batch.json, batch.csv and an index.html contact sheet. A rerun skips unchanged jobs (same input "
            "bytes and parameters). Jobs run on a local Dask cluster, or on an existing one with --scheduler. "
            "Exit status: 0 when every job succeeded, 1 when one failed, 2 for a bad manifest or option "
            "(nothing is run), 130 when interrupted (finished jobs are kept)."
        ),
    )
    p.add_argument("jobs", metavar="JOBS", help="a folder of images, or a manifest (.toml or .csv)")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                   help="output folder, created if missing (required)")
    g = p.add_argument_group("defaults", "for every job; a manifest's row overrides them, and they override "
                             "the defaults at the top of a TOML manifest")
    g.add_argument("--method", choices=tuple(method_specs()), default=None,
                   help="synthesis method (default: graphcut)")
    g.add_argument("--size", metavar="WxH", default=None,
                   help="output size WIDTHxHEIGHT or N (default: twice the exemplar in each direction)")
    add_in_size_option(g, "each exemplar (and its maps)")
    g.add_argument("--tileable", action="store_const", const=True, default=None,
                   help="make the outputs tile seamlessly (default: off)")
    g.add_argument("--seed", type=int, default=None, metavar="N",
                   help="random seed, the first of the variants (default: 0)")
    g.add_argument("--variants", type=int, default=None, metavar="N",
                   help="N outputs per job, seeds SEED .. SEED+N-1, in folders <job>-s<seed> (default: 1)")
    add_method_options(p, method_specs())
    r = p.add_argument_group("running")
    r.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local Dask cluster, one job each; 0 runs the jobs one by one "
                        "in this process, without Dask (default: the cores this process may use)")
    r.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="submit to the Dask scheduler at ADDRESS (tcp://host:8786) instead of a local cluster; "
                        "workers need texsynth installed, not the files: inputs are shipped as bytes and "
                        f"outputs come back (default: ${SCHEDULER_ENV} when set, else a local cluster)")
    r.add_argument("--shared-inputs", action="store_true",
                   help="the workers read the inputs from the same paths (a shared file system) instead of "
                        "getting their bytes from this process (default: off)")
    r.add_argument("--retries", type=int, default=1, metavar="N",
                   help="extra tries of a job whose worker died or whose task raised (default: %(default)s)")
    r.add_argument("--force", action="store_true", help="redo every job, even unchanged ones (default: off)")
    r.add_argument("--dry-run", action="store_true",
                   help="check the jobs and list what would run or be skipped; write nothing (default: off)")
    r.add_argument("-v", "--verbose", action="store_true", help="a line per finished job on stderr (default: off)")
    r.add_argument("-q", "--quiet", action="store_true",
                   help="nothing on stderr but errors (default: off; the progress bar also hides when stderr "
                        "is not a terminal)")
    p.set_defaults(run=run)


def _job_line(rec: dict) -> str:
    if rec["status"] == "failed":
        return f"{rec['name']}: failed: {rec.get('error')}"
    t = rec.get("time_s")
    flags = ", ".join(rec.get("flags") or []) or "no failure flagged"
    tiles = {True: "tiles", False: "does not tile", None: "tiling n/a"}[rec.get("tiles")]
    what = "unchanged, skipped" if rec["status"] == "skipped" else f"{t:.1f} s" if t is not None else "done"
    return f"{rec['name']}: {rec['status']} ({rec['method']} {rec.get('size')}, {what}; {flags}; {tiles})"


def run(args) -> int:
    from .. import batch

    if args.variants is not None and args.variants < 1:
        raise UsageError(f"--variants must be at least 1, got {args.variants}")
    if args.workers is not None and args.workers < 0:
        raise UsageError(f"--workers must be 0 or more, got {args.workers}")
    if args.retries < 0:
        raise UsageError(f"--retries must be 0 or more, got {args.retries}")
    if args.seed is not None and args.seed < 0:
        raise UsageError(f"--seed must be a non-negative int, got {args.seed}")
    if args.size is not None:
        parse_wh(args.size)  # the option's own message, before any file is read
    if args.in_size is not None:
        in_size_shape(args.in_size, (1, 1))
    scheduler = args.scheduler or os.environ.get(SCHEDULER_ENV) or None
    if scheduler and args.workers is not None:
        raise UsageError("--workers is for the local cluster; the cluster at --scheduler has its own workers")
    if not os.path.exists(args.jobs):
        raise UsageError(f"{args.jobs}: no such folder or manifest")
    options = {flag: uses for flag, uses in merged_options(method_specs()).items()
               if getattr(args, uses[0][1].name) is not None}
    jobs = batch.load_jobs(args.jobs, exclude=args.output, method=args.method, size=args.size, in_size=args.in_size,
                           tileable=args.tileable, seed=args.seed, variants=args.variants,
                           **{uses[0][1].name: getattr(args, uses[0][1].name) for uses in options.values()})
    methods = {j.method for j in jobs}
    for flag, uses in options.items():
        if not methods & {m for m, _ in uses}:
            raise UsageError(f"{flag} does not apply to the jobs' method ({', '.join(sorted(methods))}); "
                             f"it is for {', '.join(sorted(m for m, _ in uses))}")
    batch.check_out_dir(jobs, args.output)
    if args.dry_run:
        for job in jobs:
            stored = None if args.force else batch.stored_record(Path(args.output), job, job.key())
            state = "skip (unchanged)" if stored else ("fails: " + job.input_error if job.input_error else "run")
            print(f"{job.name}: {state}: texsynth {' '.join(job.synth_argv())}")
        return 0
    client = None
    if scheduler:
        client = _connect(scheduler)
    elif args.workers != 0:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise UsageError("texsynth batch runs on Dask: pip install 'texsynth[batch]' "
                             "(or --workers 0 to run the jobs one by one without it)") from None
    # After Ctrl-C the worker processes are stopped, and multiprocessing's resource tracker (a
    # process of its own, started with the cluster) would add a warning about the semaphores it
    # then cleans up: the CLI promises one line.
    os.environ.setdefault("PYTHONWARNINGS", "ignore::UserWarning:multiprocessing.resource_tracker")
    from texcore.progress import progress_bar

    bar = progress_bar(len(jobs), "batch", enabled=not args.quiet)

    def on_result(rec):
        bar.update(1)
        if args.quiet:
            return
        if rec["status"] == "failed":
            bar.write(f"texsynth: error: job {_job_line(rec)}", file=sys.stderr)
        elif args.verbose:
            bar.write(_job_line(rec), file=sys.stderr)

    try:
        records = batch.run_batch(jobs, args.output, client, workers=args.workers, retries=args.retries,
                                  resume=not args.force, shared_inputs=args.shared_inputs, on_result=on_result)
    except KeyboardInterrupt:
        bar.close()
        print(f"texsynth: batch interrupted; finished jobs are kept in {args.output} (rerun to do the rest)",
              file=sys.stderr)
        raise
    finally:
        bar.close()
        if client is not None:
            client.close()
    counts = {s: sum(r["status"] == s for r in records) for s in ("done", "skipped", "failed")}
    if not args.quiet:
        print(f"batch: {len(records)} jobs: {counts['done']} done, {counts['skipped']} skipped (unchanged), "
              f"{counts['failed']} failed; wrote {os.path.join(args.output, 'index.html')}", file=sys.stderr)
    return 1 if counts["failed"] else 0


def _connect(address: str):
    try:
        from distributed import Client
    except ImportError:
        raise UsageError("--scheduler needs Dask: pip install 'texsynth[batch]'") from None
    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise UsageError(f"--scheduler {address}: cannot connect ({exc})") from None
