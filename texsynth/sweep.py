"""Parameter sweeps: run every method over exemplars and settings, time and score each run.

A sweep is a list of :class:`Setting` (method, label, parameters, output size).
:func:`run_sweep` runs each setting on each exemplar with one seed, measures the
wall time, scores the output with :func:`synth.metrics.evaluate`, runs the failure
detectors, and returns one flat, JSON-friendly record per run. The Rust
``texture-synthesis`` peer can be added to the sweep (see :mod:`texsynth.peer`).

Output sizes are chosen per method so that the default sweep finishes in a couple
of minutes on two cores: Efros-Leung grows the output one pixel at a time and runs
at a smaller size. Every record carries its size and the time per output
megapixel, so runs of different sizes can be compared.
"""
from __future__ import annotations

import csv
import io
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Mapping

import numpy as np

import synth
from texcore.arrays import parse_size
from texcore.progress import progress_bar

from .io import atomic_write_text

__all__ = [
    "Setting",
    "BASE_FIELDS",
    "FLAG_NAMES",
    "default_settings",
    "evaluate_result",
    "flags_for",
    "run_case",
    "run_peer_case",
    "run_sweep",
    "record_columns",
    "write_json",
    "write_csv",
]

#: Columns every record has, in CSV order; metric columns follow, then flags.
BASE_FIELDS = (
    "exemplar", "method", "setting", "params", "height", "width", "seed",
    "time_s", "s_per_mpx", "error",
)
#: Failure-detector flags (synth.detect), one ``flag_<name>`` column each.
FLAG_NAMES = synth.detect.FLAGS


@dataclass(frozen=True)
class Setting:
    """One point of a sweep: a method, its parameters and an output size.

    Attributes
    ----------
    method : str
        A name from :data:`synth.METHODS`, or ``"texture-synthesis"`` (the peer).
    label : str
        Short human label of the parameters, e.g. ``"window=7"``.
    params : dict
        Keyword arguments for :func:`synth.synthesize`.
    size : (int, int)
        Output ``(height, width)``.
    """

    method: str
    label: str
    params: dict = field(default_factory=dict, hash=False)
    size: tuple[int, int] = (128, 128)


#: Output side of the quick sweep (the default sweep's sides are in the specs).
_QUICK_SIDE = 24


def setting_label(method: str, params: Mapping) -> str:
    """Short label of a setting: ``name=value`` pairs, choices by value alone.

    >>> setting_label("graphcut", {"patch": 32, "placement": "entire", "k": 0.01})
    'patch=32 entire k=0.01'
    """
    spec = synth.spec.spec_for(method)
    return " ".join(str(v) if spec.param(k).kind == "choice" else f"{k}={v}" for k, v in params.items())


def default_settings(
    methods: Iterable[str] | None = None,
    *,
    quick: bool = False,
    size=None,
) -> list[Setting]:
    """The bench's sweep of each method's main parameters, from the method specs
    (:attr:`synth.spec.MethodSpec.sweep` and ``quick``).

    Parameters
    ----------
    methods : iterable of str, optional
        Restrict to these methods (names from :data:`synth.METHODS`); all by default.
    quick : bool
        A tiny sweep (one setting per method, 24x24 outputs) for smoke tests.
    size : int or (height, width), optional
        One output size for every method, replacing the per-method defaults
        (Efros-Leung 48x48, the others 128x128).

    Returns
    -------
    list of Setting

    Examples
    --------
    >>> [s.label for s in default_settings(["quilting"])]
    ['block=16', 'block=24', 'block=32']
    """
    chosen = list(synth.METHODS) if methods is None else list(methods)
    unknown = [m for m in chosen if m not in synth.METHODS]
    if unknown:
        raise ValueError(f"unknown method(s) {', '.join(unknown)}; choose from {', '.join(synth.METHODS)}")
    fixed = parse_size(size) if size is not None else None
    out = []
    for method in synth.METHODS:  # the specs' sweeps, in the methods' order
        if method not in chosen:
            continue
        spec = synth.SPECS[method]
        side = _QUICK_SIDE if quick else spec.sweep_side
        for params in spec.quick if quick else spec.sweep:
            out.append(Setting(method, setting_label(method, params), dict(params), fixed or (side, side)))
    return out


def _jsonable(value):
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    return value


def _probe_provenance_keys(result, exemplar) -> set[str]:
    """Metric keys that depend on the provenance map.

    Scored (cheap metrics only) with two unrelated stand-in provenance maps: the
    keys whose values change, or that only appear with provenance, are the ones
    a result without provenance cannot have.
    """
    from synth import metrics

    h, w = result.image.shape[:2]
    eh, ew = exemplar.shape[:2]
    rng = np.random.default_rng(0)
    values = []
    for src in (
        np.zeros((h, w, 2), np.int32),
        np.dstack([rng.integers(0, eh, (h, w)), rng.integers(0, ew, (h, w))]).astype(np.int32),
    ):
        stand_in = synth.SynthesisResult(image=result.image, source=src, method=result.method)
        values.append(_jsonable(metrics.evaluate(stand_in, exemplar, full=False)))
    a, b = values
    return {k for k in set(a) | set(b) if a.get(k) != b.get(k)}


def evaluate_result(result, exemplar: np.ndarray, *, full: bool = True,
                    evaluate: Callable | None = None) -> dict:
    """Every metric of :func:`synth.metrics.evaluate`, JSON-friendly.

    For a result without provenance (``result.source is None``, the peer) the
    metrics that need provenance are present with the value ``None``.

    Parameters
    ----------
    result : SynthesisResult
    exemplar : ndarray
    full : bool
        Passed to :func:`synth.metrics.evaluate`.
    evaluate : callable, optional
        Used instead of :func:`synth.metrics.evaluate` (same signature), e.g.
        :func:`texsynth.plan.budget_evaluate` to bound the scoring time.

    Returns
    -------
    dict
        Flat ``{metric name: float | int | None}``.

    References
    ----------
    See :mod:`synth.metrics` (Simakov et al. 2008; Kwatra et al. 2003, 2005).
    """
    from synth import metrics

    evaluate = evaluate or metrics.evaluate
    if result.source is not None:
        return _jsonable(evaluate(result, exemplar, full=full))
    blank = _probe_provenance_keys(result, exemplar)
    try:
        scores = _jsonable(evaluate(result, exemplar, full=full))
    except (TypeError, AttributeError, ValueError, IndexError):
        # This evaluate() insists on provenance: score with a stand-in instead.
        h, w = result.image.shape[:2]
        stand_in = synth.SynthesisResult(
            image=result.image, source=np.zeros((h, w, 2), np.int32), method=result.method
        )
        scores = _jsonable(evaluate(stand_in, exemplar, full=full))
    return {**{k: None for k in sorted(blank)}, **{k: v for k, v in scores.items() if k not in blank}}


def flags_for(result, exemplar: np.ndarray) -> dict:
    """Failure flags of a result: its own, else :func:`synth.detect.detect_failures`.

    Flags are ``None`` when they cannot be computed (no provenance, detector
    not available).
    """
    flags = dict(result.flags or {})
    if not flags and result.source is not None:
        from synth.detect import detect_failures

        flags = dict(detect_failures(result, exemplar))
    return {name: (None if flags.get(name) is None else bool(flags[name])) for name in FLAG_NAMES} | {
        k: bool(v) for k, v in flags.items() if k not in FLAG_NAMES and v is not None
    }


def _record(name, method, label, params, size, seed, elapsed, metrics, flags, error):
    h, w = size
    rec = {
        "exemplar": name,
        "method": method,
        "setting": label,
        "params": _jsonable(params),
        "height": int(h),
        "width": int(w),
        "seed": int(seed),
        "time_s": None if elapsed is None else float(elapsed),
        "s_per_mpx": None if elapsed is None else float(elapsed) / (h * w / 1e6),
        "error": error,
    }
    for k, v in metrics.items():
        rec.setdefault(k, v)
    for k, v in flags.items():
        rec[f"flag_{k}"] = v
    return rec


def _score(result, exemplar, full, evaluate=None):
    try:
        return (evaluate_result(result, exemplar, full=full, evaluate=evaluate), flags_for(result, exemplar),
                None)
    except ValueError as exc:  # a result the metrics refuse: keep the run's time, say why
        return {}, {}, f"metrics failed: {type(exc).__name__}: {exc}"


def run_case(
    name: str,
    exemplar: np.ndarray,
    setting: Setting,
    *,
    seed: int = 0,
    full_metrics: bool = True,
    evaluate: Callable | None = None,
) -> tuple[dict, "synth.SynthesisResult | None"]:
    """Run one setting on one exemplar, timed and scored (``evaluate``: see :func:`evaluate_result`).

    Returns
    -------
    record : dict
        See :func:`run_sweep`.
    result : SynthesisResult or None
        ``None`` when the method raised (the record's ``error`` says why).
    """
    t0 = time.perf_counter()
    try:
        result = synth.synthesize(exemplar, setting.size, method=setting.method, seed=seed, **setting.params)
    except ValueError as exc:  # a setting the method refuses must not end a long sweep (a bug still does)
        err = f"{type(exc).__name__}: {exc}"
        return _record(name, setting.method, setting.label, setting.params, setting.size, seed,
                       None, {}, {}, err), None
    elapsed = time.perf_counter() - t0
    metrics, flags, err = _score(result, exemplar, full_metrics, evaluate)
    params = {**setting.params, **{k: v for k, v in (result.params or {}).items() if k != "seed"}}
    return _record(name, setting.method, setting.label, params, setting.size, seed,
                   elapsed, metrics, flags, err), result


def run_peer_case(
    name: str,
    exemplar: np.ndarray,
    size,
    *,
    seed: int = 0,
    binary: str | None = None,
    full_metrics: bool = True,
    evaluate: Callable | None = None,
    tileable: bool = False,
) -> tuple[dict, "synth.SynthesisResult | None"]:
    """Run the ``texture-synthesis`` peer on one exemplar; like :func:`run_case`.

    ``tileable=True`` runs it in its tiling mode (``--tiling``).

    The peer's failure flags: ``garbage`` (read from the image alone); the
    others need provenance and are ``None``.
    """
    from texsynth.peer import PEER_METHOD, PeerError, run_peer

    size = parse_size(size)
    try:
        result = run_peer(exemplar, size, seed=seed, binary=binary, tiling=tileable)
    except (PeerError, ValueError) as exc:
        return _record(name, PEER_METHOD, "defaults", {}, size, seed, None, {}, {}, str(exc)), None
    metrics, _, err = _score(result, exemplar, full_metrics, evaluate)
    return _record(name, PEER_METHOD, "defaults", result.params, size, seed, result.elapsed,
                   metrics, _peer_flags(result, exemplar), err), result


def _peer_flags(result, exemplar) -> dict:
    # Only the garbage and structure detectors read the image alone; seams, verbatim
    # copying and repetition need provenance, which the peer does not give.
    flags = {n: None for n in FLAG_NAMES}
    try:
        from synth.detect import detect_failures

        found = detect_failures(result, exemplar)
        flags["garbage"] = bool(found["garbage"])
        flags["structure"] = bool(found.get("structure", False))
    except ValueError:  # an image the detectors cannot compare (e.g. another channel count)
        pass
    return flags


def run_sweep(
    exemplars: Mapping[str, np.ndarray],
    settings: list[Setting],
    *,
    seed: int = 0,
    peer: str | None = None,
    peer_size=None,
    full_metrics: bool = True,
    progress: bool = False,
    on_record: Callable[[dict], None] | None = None,
) -> list[dict]:
    """Run every setting on every exemplar and return one record per run.

    Parameters
    ----------
    exemplars : mapping of name to ndarray
        Float images in [0, 1].
    settings : list of Setting
        From :func:`default_settings` or hand-made.
    seed : int
        The same seed for every run.
    peer : str, optional
        Path of the ``texture-synthesis`` binary; adds one peer run per exemplar
        (its default settings).
    peer_size : int or (height, width), optional
        The peer's output size; the most common size of ``settings`` by default.
    full_metrics : bool
        Passed to :func:`synth.metrics.evaluate`.
    progress : bool
        A progress bar over the whole sweep (stderr, only on a terminal).
    on_record : callable, optional
        Called with each record as it is made (e.g. to print or save as it goes).

    Returns
    -------
    list of dict
        Flat records: ``exemplar, method, setting, params, height, width, seed,
        time_s, s_per_mpx, error``, every metric of :func:`synth.metrics.evaluate`,
        and ``flag_garbage, flag_seams, flag_verbatim, flag_repetition`` (``None``
        where unknown). A run that raised has ``error`` set and no metrics.

    References
    ----------
    Efros & Leung 1999; Efros & Freeman 2001; Kwatra et al. 2003 (the methods);
    Simakov et al. 2008 (the coherence and completeness measures).

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((24, 24), dtype=np.float32)
    >>> recs = run_sweep({"noise": ex}, default_settings(["quilting"], quick=True))  # doctest: +SKIP
    >>> recs[0]["method"], recs[0]["height"]                                         # doctest: +SKIP
    ('quilting', 24)
    """
    if peer is not None and peer_size is None:
        sizes = [s.size for s in settings] or [(128, 128)]
        peer_size = max(set(sizes), key=sizes.count)
    total = len(exemplars) * (len(settings) + (peer is not None))
    records: list[dict] = []
    with progress_bar(total, "bench", progress) as bar:
        for name, ex in exemplars.items():
            jobs = [(s.method, s.label) for s in settings] + ([("texture-synthesis", "defaults")] if peer else [])
            for i, (method, label) in enumerate(jobs):
                bar.set_postfix_str(f"{name}: {method} {label}")
                if i < len(settings):
                    rec, _ = run_case(name, ex, settings[i], seed=seed, full_metrics=full_metrics)
                else:
                    rec, _ = run_peer_case(name, ex, peer_size, seed=seed, binary=peer,
                                           full_metrics=full_metrics)
                records.append(rec)
                if on_record is not None:
                    on_record(rec)
                bar.update(1)
    return records


def record_columns(records: list[dict]) -> list[str]:
    """CSV columns: :data:`BASE_FIELDS`, then metrics (first-seen order), then flags."""
    cols = list(BASE_FIELDS)
    metric_cols, flag_cols = [], [f"flag_{n}" for n in FLAG_NAMES]
    for rec in records:
        for k in rec:
            if k in cols or k in metric_cols or k in flag_cols:
                continue
            (flag_cols if k.startswith("flag_") else metric_cols).append(k)
    return cols + metric_cols + flag_cols


def write_json(records: list[dict], path, *, meta: dict | None = None) -> Path:
    """Write ``{"meta": ..., "records": [...]}`` as indented JSON (NaN written as null), atomically.

    Examples
    --------
    >>> write_json([{"method": "quilting", "time_s": 0.1}], "/tmp/b.json").name   # doctest: +SKIP
    'b.json'
    """
    payload = {"meta": _jsonable(meta or {}), "records": _jsonable(records)}
    return atomic_write_text(Path(path), json.dumps(payload, indent=1, allow_nan=False) + "\n")


def write_csv(records: list[dict], path) -> Path:
    """Write one row per record, atomically; ``params`` as compact JSON, ``None`` as an empty cell."""
    cols = record_columns(records)
    fh = io.StringIO(newline="")
    writer = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
    writer.writeheader()
    for rec in records:
        row = {}
        for k in cols:
            v = rec.get(k)
            if k == "params":
                v = json.dumps(_jsonable(v or {}), sort_keys=True, separators=(",", ":"))
            elif isinstance(v, (dict, list)):
                v = json.dumps(_jsonable(v), separators=(",", ":"))
            row[k] = "" if v is None else v
        writer.writerow(row)
    return atomic_write_text(Path(path), fh.getvalue())
