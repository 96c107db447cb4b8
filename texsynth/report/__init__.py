"""A self-contained HTML comparison report of the synthesis methods.

One page, no network, no server: every image is an embedded PNG data URI and the
styles and the small load check are inline. Per exemplar it shows the exemplar;
each method's output at the same size and seed; a 2x2 tiling of each (seams
that would show when the texture repeats jump out there); the provenance map
(source row -> red, source column -> green) and the seam map; the texture on a
sphere and a cylinder (when :mod:`render.scene` is available) beside the verdict
of :mod:`mapping.tiling` (u/v wrap, cylinder and sphere seams, poles); the metric
table with times; the failure flags; and the speed-versus-accuracy chart.
:func:`large_surface_section` adds a large area covered by a repeated seamless
tile and by a Wang/corner tile set, side by side with their repeat scores.
Output sizes and per-method time budgets come from :mod:`texsynth.plan` (an
output larger than the exemplar; exact Efros-Leung downscaled or skipped when
it would not fit its budget), and the page says what was chosen.

Images are shown at their true pixel size; where they are enlarged, by whole
factors and with ``image-rendering: pixelated``, the caption says so. The page's
building blocks are in :mod:`texsynth.report.html`, its images in
:mod:`texsynth.report.images`, the demo's material section in
:mod:`texsynth.report.material`.
"""
from __future__ import annotations

import base64
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence
import warnings

import numpy as np

import synth
from texcore.progress import progress_bar
from texcore.arrays import parse_size

from .. import __version__
from ..charts import chart_png_bytes, speed_accuracy_chart
from ..io import atomic_write_text
from ..plan import DEFAULT_BUDGET_S, MAX_AUTO_SIDE, RunPlan, budget_evaluate, downscale, plan_run, report_size
from ..sweep import FLAG_NAMES, Setting, run_case, run_peer_case, write_json
from .html import display_zoom, escape, figure, fmt, page, png_data_uri
from .images import provenance_image, provenance_key, render_views, seam_image, seam_strength, tile2x2

__all__ = [
    "MethodRun",
    "build_report",
    "png_data_uri",
    "provenance_image",
    "provenance_key",
    "seam_image",
    "tile2x2",
    "render_views",
    "tiling_check",
    "large_surface_section",
]


@dataclass
class MethodRun:
    """One method's run on one exemplar, as the report shows it."""

    method: str
    label: str
    record: dict
    result: object | None  # SynthesisResult, None when the run failed or was skipped
    exemplar: np.ndarray | None = None  # what it ran on, when not the section's exemplar (downscaled)
    plan: RunPlan | None = None
    tiling: dict | None = None  # tiling_check of the output


# ---------------------------------------------------------------------------
# Tiling verdicts
# ---------------------------------------------------------------------------

_TILING_CHECKS = (("u", "u wrap (left/right)"), ("v", "v wrap (top/bottom)"),
                  ("cylinder_seam", "cylinder seam"), ("sphere_seam", "sphere seam"))


def tiling_check(texture: np.ndarray) -> dict:
    """The verdict of :mod:`mapping.tiling` on a texture, JSON-friendly, for the report.

    Returns
    -------
    dict
        ``tiles`` (bool), ``checks`` (``u``, ``v``, ``cylinder_seam``,
        ``sphere_seam``: each ``ok`` and its worst ``z`` over the scales),
        ``poles`` (``north``, ``south`` ring-variance ratios, ``pinch``),
        ``z_limit`` and ``reasons`` (the verdict's lines); or ``error`` when the
        check cannot run (a texture under 16 px).

    References
    ----------
    Kwatra et al., Graphcut Textures, SIGGRAPH 2003 (tileable output); see :mod:`mapping.tiling`.

    Examples
    --------
    >>> from mapping.procedural import periodic_noise
    >>> t = tiling_check(periodic_noise(32, period=4))
    >>> t["tiles"], sorted(t["checks"])
    (True, ['cylinder_seam', 'sphere_seam', 'u', 'v'])
    """
    from mapping.tiling import seam_at, tiling_scores, verdict

    try:
        scores = tiling_scores(texture)
    except ValueError as exc:
        return {"tiles": None, "error": str(exc)}
    tiles, reasons = verdict(scores)
    limit = scores["thresholds"]["z"]
    checks = {}
    for key, _ in _TILING_CHECKS:
        checks[key] = {"ok": not seam_at(scores, key, limit),
                       "z": float(max(r["z"] for r in scores[key]["scales"]))}
    p = scores["poles"]
    pl = scores["thresholds"]["pole"]
    return {"tiles": bool(tiles), "checks": checks,
            "poles": {"north": float(p["north"]), "south": float(p["south"]),
                      "pinch": bool(max(p["north"], p["south"]) > pl)},
            "z_limit": float(limit), "reasons": reasons}


def _tiling_html(t: dict | None, tileable: bool) -> str:
    if not t:
        return ""
    if t.get("error"):
        return f'<div class="tiling"><b>Tiling check</b><p class="note">not run: {escape(t["error"])}</p></div>'
    verdict = ('<span class="badge ok">tiles</span>' if t["tiles"]
               else '<span class="badge bad">does not tile</span>')
    rows = "".join(
        f'<tr><td class="l">{escape(label)}</td><td>{t["checks"][key]["z"]:.1f}</td>'
        f'<td class="l">{"ok" if t["checks"][key]["ok"] else "<b class=err>seam</b>"}</td></tr>'
        for key, label in _TILING_CHECKS)
    p = t["poles"]
    rows += (f'<tr><td class="l">sphere poles</td><td>{max(p["north"], p["south"]):.2f}</td>'
             f'<td class="l">{"pinch (note)" if p["pinch"] else "ok"}</td></tr>')
    why = ("synthesized tileable, so every check should pass" if tileable
           else "synthesized without --tileable, so wrap seams are expected")
    return (f'<div class="tiling"><b>Tiling check</b> {verdict}'
            f'<table><tr><th class="l">mapping.tiling</th><th>z</th><th class="l"></th></tr>{rows}</table>'
            f'<p class="note">z: the jump across the wrap or seam in spreads of the interior jumps; a seam '
            f'fails above {t["z_limit"]:g} when it also beats every interior jump. Poles: ring variance '
            f'at the pole (pinching is noted, not failed). Output {why}.</p></div>')


# ---------------------------------------------------------------------------
# Sections (the HTML building blocks are in .html, the images in .images)
# ---------------------------------------------------------------------------

def _flag_badges(record: dict, result, *, text_line: bool = True) -> str:
    flags = {n: record.get(f"flag_{n}") for n in FLAG_NAMES}
    if record.get("error"):
        what = "failed" if result is None else "scoring failed"
        return f'<span class="badge bad" title="{escape(record["error"])}">{what}</span>'
    known = {n: bool(v) for n, v in flags.items() if v is not None}
    unknown = [n for n in FLAG_NAMES if flags[n] is None]
    no_source = result is None or result.source is None
    why = ("no provenance: these detectors need it" if no_source
           else "the failure detectors (synth.detect) are not available")
    na_text = f"n/a: {', '.join(unknown)}" if text_line else "others n/a"
    na = (f'<span class="badge na" title="{why}: {escape(", ".join(unknown))}">{escape(na_text)}</span>'
          if unknown else "")
    if not known:
        return f'<span class="badge na" title="{why}">flags n/a</span>'
    raised = [n for n, v in known.items() if v]
    if not raised:
        text = "no failure flagged" if not unknown else f"no {' or '.join(known)}"
        return f'<span class="badge ok">{escape(text)}</span> {na}'.strip()
    from synth.detect import describe_flags, warning_context

    diag = getattr(result, "diagnostics", None) or {}
    text = describe_flags(known, diag.get("failure_scores"), **warning_context(result))
    badges = " ".join(f'<span class="badge bad" title="{escape(text)}">{escape(n)}</span>' for n in raised)
    line = f' <span class="err">{escape(text)}</span>' if text and text_line else ""
    return badges + line + (f" {na}" if na else "")


# Main-table columns: (heading, word to find the metric key, lower is better)
_MAIN_METRICS = [
    ("coherence", "coherence_mean", True),
    ("coherence p95", "coherence_p95", True),
    ("completeness", "completeness", True),
    ("coverage", "coverage", None),
    ("largest copy", "largest_copy", None),
    ("seam ratio", "ratio", True),
    ("histogram dist.", "histogram", True),
    ("LBP dist.", "lbp", True),
]


def _find_key(records, word):
    for r in records:
        for k in r:
            if word in k and not k.startswith("flag_") and "wrap" not in k:
                return k
    return None


def _metric_table(runs: list[MethodRun]) -> str:
    records = [r.record for r in runs]
    cols = [(head, _find_key(records, word), lower) for head, word, lower in _MAIN_METRICS]
    cols = [c for c in cols if c[1]]
    times = [r.get("time_s") for r in records if r.get("time_s")]
    fastest = min(times) if times else None
    best = {}
    for _, key, lower in cols + [("time", "time_s", True)]:
        vals = [r.get(key) for r in records if isinstance(r.get(key), (int, float)) and not r.get("error")]
        if lower and len(vals) > 1:
            best[key] = min(vals)
    head = ('<tr><th class="l">method, setting</th><th class="l">failure flags</th>'
            '<th class="l" title="mapping.tiling verdict on the output">tiles?</th>'
            '<th>output</th><th>time (s)</th><th>× fastest</th>'
            + "".join(f'<th title="{escape(k)}">{escape(h)}</th>' for h, k, _ in cols) + "</tr>")
    rows = []
    for run in runs:
        r = run.record
        t_ok = (r.get("tiling") or {}).get("tiles")
        tiles = "–" if t_ok is None else ("yes" if t_ok else '<span class="err">no</span>')
        skipped = r.get("skipped")
        cells = [f'<td class="l"><b>{escape(run.method)}</b> <span class="muted">{escape(run.label)}</span></td>',
                 f'<td class="l">{_flag_badges(r, run.result, text_line=False)}</td>' if not skipped
                 else '<td class="l"><span class="badge na">skipped (time budget)</span></td>',
                 f'<td class="l">{tiles}</td>', f"<td>{r.get('width')}×{r.get('height')}</td>"]
        t = r.get("time_s")
        cells.append(f'<td class="{"best" if t is not None and best.get("time_s") == t else ""}">{fmt(t)}</td>')
        cells.append(f"<td>{fmt(t / fastest) if t and fastest else '–'}</td>")
        for _, key, _ in cols:
            v = r.get(key)
            cls = "best" if v is not None and key in best and v == best[key] else ""
            cells.append(f'<td class="{cls}">{fmt(v)}</td>')
        rows.append("<tr>" + "".join(cells) + "</tr>")
    # Every metric, for whoever wants the numbers behind the headline columns.
    keys = []
    for r in records:
        keys += [k for k in r if k not in keys and k not in ("exemplar", "params", "error", "tiling", "plan",
                                                              "skipped")]
    head_keys = ["method", "setting"] + [k for k in keys if k not in ("method", "setting")]
    full_head = "<tr>" + "".join(f'<th class="l">{escape(k)}</th>' if i < 2 else f"<th>{escape(k)}</th>"
                                 for i, k in enumerate(head_keys)) + "</tr>"
    full_rows = []
    for r in records:
        vals = [r.get("method"), r.get("setting")] + [r.get(k) for k in keys if k not in ("method", "setting")]
        full_rows.append("<tr>" + "".join(f'<td class="l">{fmt(v)}</td>' if i < 2 else f"<td>{fmt(v)}</td>"
                                          for i, v in enumerate(vals)) + "</tr>")
    return (f"<div class=\"scroll\"><table>{head}{''.join(rows)}</table></div>"
            '<p class="note">Lower is better for coherence (output patches that are not in the exemplar: '
            "garbage, seams), completeness (exemplar patches missing from the output: low variety), seam "
            "ratio (seam cost against the exemplar's own neighbour differences) and the histogram and LBP "
            "distances. Coverage (share of the exemplar used) and largest copy (share of the output copied "
            "verbatim in one piece) describe copying. Best value of each lower-is-better column in green.</p>"
            f"<details><summary>All metrics</summary><div style=\"overflow-x:auto\"><table>{full_head}"
            f"{''.join(full_rows)}</table></div></details>")


#: Tilings of outputs wider or taller than this are shown at half resolution (the page stays small).
_TILE_FULL_SIDE = 256


def _method_card(run: MethodRun, exemplar, views, seam_scale: float, tileable: bool) -> str:
    r, res = run.record, run.result
    t = r.get("time_s")
    plan_note = f'<p class="note">{escape(run.plan.note)}</p>' if run.plan is not None and run.plan.note else ""
    if r.get("skipped"):
        head = (f"<header><h3>{escape(run.method)}</h3><span class=\"muted\">{escape(run.label)}</span>"
                '<span class="badge na">skipped: time budget</span></header>')
        return f'<div class="card">{head}{plan_note}</div>'
    head = (f"<header><h3>{escape(run.method)}</h3><span class=\"muted\">{escape(run.label)}"
            f"{' · ' + format(t, '.3g') + ' s' if t is not None else ''}</span>{_flag_badges(r, res)}</header>")
    if res is None:
        return f'<div class="card">{head}<p class="err">Failed: {escape(r.get("error"))}</p>{plan_note}</div>'
    ex = run.exemplar if run.exemplar is not None else exemplar
    img = res.image
    zoom = display_zoom(img.shape)
    tiled, tile_note = tile2x2(img), ""
    if max(img.shape[:2]) > _TILE_FULL_SIDE:
        tiled, tile_note = downscale(tiled, 2), " Shown at half resolution."
    figs = [
        figure(img, f"{run.method} output", "Output.", zoom=zoom),
        figure(tiled, f"{run.method} tiled 2x2",
                "Tiled 2×2: repeats and wrap-around seams show here." + tile_note),
    ]
    if res.source is not None:
        figs.append(figure(provenance_image(res.source, ex.shape), f"{run.method} provenance",
                            "Provenance: source row → red, column → green. Smooth ramps = verbatim copies.",
                            zoom=zoom))
        strength = seam_strength(res, ex)
        figs.append(figure(seam_image(strength, img, scale=seam_scale), f"{run.method} seams",
                            "Seams: bright = costly seam edge (same scale for all methods).", zoom=zoom))
    else:
        figs.append('<p class="note" style="max-width:220px">No provenance or seam map: this method '
                    "does not report where its pixels came from.</p>")
    # The 3-D views and the tiling verdict stay together: the verdict explains the seams they show.
    on_objects = [figure(view, f"{run.method} on a {shape}", f"On a {shape}.")
                  for shape, view in (views.items() if isinstance(views, dict) else ())]
    # The peer runs with --tiling when the outputs are tileable, so its wrap is judged as ours.
    tiled = tileable and (run.method in synth.METHODS or run.method == "texture-synthesis")
    on_objects.append(_tiling_html(run.tiling, tiled))
    figs.append(f'<div class="row objects">{"".join(on_objects)}</div>')
    note = "" if isinstance(views, dict) else f'<p class="note">{escape(views)}</p>'
    note += plan_note
    used = {k: v for k, v in (r.get("params") or {}).items()
            if k not in ("progress", "allow_large", "channel_axis") and not isinstance(v, dict)}
    if used:
        shown = (f"{k}={'×'.join(map(str, v)) if isinstance(v, list) else v}" for k, v in used.items())
        note += '<p class="note">Parameters used: ' + escape(", ".join(shown)) + "</p>"
    return f'<div class="card">{head}<div class="row">{"".join(figs)}</div>{note}</div>'


def _plan_list(runs: list[MethodRun], size, budget_s: float) -> str:
    h, w = size
    items = []
    for run in runs:
        p = run.plan
        if p is None:
            continue
        if p.skipped:
            what = "skipped"
        elif p.scale > 1:
            what = f"{p.size[1]}×{p.size[0]} from the exemplar downscaled {p.scale}×"
        else:
            what = f"{p.size[1]}×{p.size[0]}"
        items.append(f"<li><b>{escape(run.method)}</b>: {escape(what)}, estimated {p.estimate_s:.2g} s"
                     + (f" — {escape(p.note)}" if p.note else "") + "</li>")
    return (f'<p class="note">What ran: {w}×{h} outputs, each method with a {budget_s:g} s time budget '
            f"(texsynth.plan).</p><ul class=\"plan\">{''.join(items)}</ul>")


def _exemplar_section(name: str, exemplar: np.ndarray, runs: list[MethodRun], size, seed: int,
                      render_size: int, *, budget_s: float = DEFAULT_BUDGET_S, tileable: bool = False,
                      size_note: str = "") -> str:
    zoom_ex = display_zoom(exemplar.shape)
    key = provenance_key(exemplar.shape)
    strengths = [seam_strength(r.result, r.exemplar if r.exemplar is not None else exemplar) for r in runs]
    nonzero = np.concatenate([s[s > 0] for s in strengths if s is not None] or [np.zeros(0)])
    seam_scale = float(np.percentile(nonzero, 99)) if nonzero.size else 1.0
    h, w = size
    parts = [
        f'<section id="{escape(name)}"><h2>{escape(name)}</h2>',
        '<div class="exemplar">',
        figure(exemplar, f"exemplar {name}", "Exemplar.", zoom=1),
        figure(key, "provenance colour key", "Provenance colour key: the colour each exemplar pixel "
                "gives to the output pixels copied from it.", zoom=zoom_ex),
        f'<p class="note" style="max-width:340px">{exemplar.shape[1]}×{exemplar.shape[0]} px, '
        f"{1 if exemplar.ndim == 2 else exemplar.shape[2]} channel(s). Every method below synthesized a "
        f"{w}×{h}{' tileable' if tileable else ''} output with seed {seed} (unless its plan below says "
        f"otherwise). {escape(size_note)} Seam maps share one colour scale "
        f"(full brightness = seam cost {seam_scale:.3g}).</p>",
        "</div>",
        _plan_list(runs, size, budget_s),
    ]
    side = [figure(exemplar, f"exemplar {name} enlarged", "<b>exemplar</b>", zoom=display_zoom((h, w)))]
    for run in runs:
        t = run.record.get("time_s")
        cap = f"<b>{escape(run.method)}</b>" + (f" · {t:.3g} s" if t is not None else "")
        if run.plan is not None and run.plan.scale > 1:
            cap += f" · exemplar downscaled {run.plan.scale}×"
        if run.result is not None:
            tv = (run.tiling or {}).get("tiles")
            if tv is not None:
                cap += " · tiles" if tv else ' · <span class="err">does not tile</span>'
            img = run.result.image
            side.append(figure(img, f"{run.method} output", cap, zoom=display_zoom(img.shape)))
        elif run.record.get("skipped"):
            side.append(f'<p class="note" style="max-width:200px">{cap}: skipped (time budget)</p>')
        else:
            err = escape(run.record.get("error"))
            side.append(f'<p class="err" style="max-width:200px">{cap}: failed ({err})</p>')
    parts += ["<h3>Side by side</h3>", f'<div class="row">{"".join(side)}</div>',
              "<h3>Metrics and times</h3>", _metric_table(runs), "<h3>Each method in detail</h3>"]
    for run in runs:
        views = render_views(run.result.image, size=render_size) if run.result is not None else {}
        parts.append(_method_card(run, exemplar, views, seam_scale, tileable))
    chart = chart_png_bytes([r.record for r in runs if not r.record.get("skipped")],
                            title=f"{name}: speed versus accuracy ({w}×{h}, seed {seed})")
    uri = "data:image/png;base64," + base64.b64encode(chart).decode("ascii")
    parts.append(f'<h3>Speed versus accuracy</h3><figure><img src="{uri}" alt="speed versus accuracy chart '
                 f'for {escape(name)}"><figcaption style="max-width:900px">Wall time (log scale) against patch '
                 "coherence and completeness errors; each marker is one method, ringed markers are on the "
                 "Pareto front (no other method is both faster and better).</figcaption></figure>")
    parts.append("</section>")
    return "\n".join(parts)


# ---------------------------------------------------------------------------
# The report
# ---------------------------------------------------------------------------

def _label(params: dict) -> str:
    return " ".join(f"{k}={v}" for k, v in params.items()) or "defaults"


def _skipped_record(name, method, label, params, plan: RunPlan, seed: int) -> dict:
    h, w = plan.size
    return {"exemplar": name, "method": method, "setting": label, "params": dict(params), "height": h,
            "width": w, "seed": seed, "time_s": None, "s_per_mpx": None, "error": None, "skipped": plan.note}


def build_report(
    exemplars: Mapping[str, np.ndarray],
    *,
    size=None,
    methods: Sequence[str] | None = None,
    seed: int = 0,
    out_dir,
    progress: bool = False,
    params: Mapping[str, dict] | None = None,
    peer: str | bool | None = None,
    render_size: int = 160,
    title: str = "texsynth: texture synthesis comparison",
    tileable: bool = False,
    budget_s: float = DEFAULT_BUDGET_S,
    extra_sections: Sequence[str] = (),
) -> Path:
    """Run the methods on each exemplar and write a self-contained HTML report.

    Writes ``out_dir/index.html``, ``out_dir/speed_accuracy.png`` and ``.svg``
    (all exemplars) and ``out_dir/report.json`` (the records behind the tables,
    each with its ``tiling`` verdict and the ``plan`` it ran under; ``meta``
    has the sizes, budget and plans chosen).

    Parameters
    ----------
    exemplars : mapping of name to ndarray
        Float images in [0, 1], (H, W) or (H, W, C).
    size : int or (height, width), optional
        The output size of every method. By default each exemplar gets
        :func:`texsynth.plan.report_size`: larger than the exemplar (twice its
        side up to 512 px), so that a verbatim crop is no answer.
    methods : sequence of str, optional
        Names from :data:`synth.METHODS` (all by default).
    seed : int
        One seed for every method.
    out_dir : str or Path
        Created if missing.
    progress : bool
        A progress bar over the runs (stderr, only on a terminal).
    params : mapping of method name to dict, optional
        Parameter overrides per method (each method's own defaults otherwise).
    peer : str, bool or None
        The Rust ``texture-synthesis`` peer: ``None`` adds it when found, a path
        uses that binary, ``False`` leaves it out.
    render_size : int
        Side of the sphere and cylinder views.
    title : str
        Page title.
    tileable : bool
        Synthesize tileable outputs (the peer runs with its defaults plus its ``--tiling`` mode).
    budget_s : float
        Time budget of each method on each exemplar (:func:`texsynth.plan.plan_run`):
        exact Efros-Leung runs downscaled, or is skipped, when its estimate exceeds it.
        Scoring is bounded too (:func:`texsynth.plan.budget_evaluate`).
    extra_sections : sequence of str
        HTML sections appended after the exemplars' (e.g. the demo's material
        section, :func:`texsynth.report.material.material_section`).

    Returns
    -------
    Path
        ``out_dir/index.html``.

    References
    ----------
    Efros & Leung 1999; Efros & Freeman 2001; Kwatra et al. 2003 (the methods);
    Simakov et al. 2008 (coherence, completeness).

    Examples
    --------
    >>> from texsynth.bundled import load_sample
    >>> build_report({"pebbles": load_sample("pebbles")}, size=64, methods=["quilting"],
    ...              out_dir="/tmp/texsynth-report")                # doctest: +SKIP
    PosixPath('/tmp/texsynth-report/index.html')
    """
    from ..peer import find_peer, peer_version

    if not exemplars:
        raise ValueError("build_report needs at least one exemplar")
    fixed = parse_size(size) if size is not None else None
    chosen = list(synth.METHODS) if methods is None else list(methods)
    unknown = [m for m in chosen if m not in synth.METHODS]
    if unknown:
        raise ValueError(f"unknown method(s) {', '.join(unknown)}; choose from {', '.join(synth.METHODS)}")
    if not budget_s > 0:
        raise ValueError(f"budget_s must be > 0 seconds, got {budget_s!r}")
    params = dict(params or {})
    peer_bin = None if peer is False else find_peer(None if peer in (None, True) else peer)
    if isinstance(peer, (str, Path)) and peer_bin is None:
        raise ValueError(f"texture-synthesis binary {peer} not found or not executable")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    total = len(exemplars) * (len(chosen) + (peer_bin is not None))
    sections, all_records, sizes, plans = [], [], {}, {}
    with progress_bar(total, "report", progress) as bar:
        for name, exemplar in exemplars.items():
            exemplar = np.asarray(exemplar, np.float32)
            ex_size = fixed or report_size(exemplar.shape)
            sizes[name] = list(ex_size)
            runs = []
            for method in chosen:
                p = dict(params.get(method, {}))
                label = _label(p)
                if tileable:
                    p.setdefault("tileable", True)
                plan = plan_run(method, exemplar.shape, ex_size, params=p, budget_s=budget_s)
                bar.set_postfix_str(f"{name}: {method}")
                if plan.skipped:
                    runs.append(MethodRun(method, label, _skipped_record(name, method, label, p, plan, seed),
                                          None, None, plan))
                else:
                    ex = downscale(exemplar, plan.scale) if plan.scale > 1 else exemplar
                    rec, res = run_case(name, ex, Setting(method, label, p, plan.size), seed=seed,
                                        evaluate=budget_evaluate)
                    runs.append(MethodRun(method, label, rec, res, ex if plan.scale > 1 else None, plan))
                bar.update(1)
            if peer_bin is not None:
                bar.set_postfix_str(f"{name}: texture-synthesis")
                rec, res = run_peer_case(name, exemplar, ex_size, seed=seed, binary=peer_bin,
                                         evaluate=budget_evaluate, tileable=tileable)
                runs.append(MethodRun("texture-synthesis", "defaults", rec, res))
                bar.update(1)
            for run in runs:
                if run.result is not None:
                    run.tiling = tiling_check(run.result.image)
                run.record["tiling"] = run.tiling
                run.record["plan"] = run.plan.as_dict() if run.plan is not None else None
            plans[name] = {r.method: r.record["plan"] for r in runs if r.plan is not None}
            all_records += [r.record for r in runs]
            size_note = ""
            if max(ex_size[0] - exemplar.shape[0], ex_size[1] - exemplar.shape[1]) <= 0:
                size_note = ("The output fits inside the exemplar, so a verbatim copy is a right answer and "
                             "the methods cannot be told apart well; a larger --size compares them better.")
            sections.append(_exemplar_section(name, exemplar, runs, ex_size, seed, render_size,
                                              budget_s=budget_s, tileable=tileable, size_note=size_note))

    shown = sorted({f"{w}×{h}" for h, w in sizes.values()})
    peer_note = (f"Peer: {escape(peer_version(peer_bin))} with its default settings (it does not report "
                 "provenance, so its copy and seam metrics and all flags but garbage are not available"
                 + ("; it ran in its tiling mode, --tiling" if tileable else "") + ")."
                 if peer_bin else
                 "Peer: the Rust texture-synthesis command line was not included (not found or turned off).")
    size_text = (f"a {shown[0]}" if len(shown) == 1 else "an output (" + ", ".join(shown) + ")")
    intro = (f'<p class="lead">Each method synthesized {size_text}{" tileable" if tileable else ""} texture '
             f"from each exemplar with seed {seed}"
             + ("" if fixed else ", larger than the exemplar (twice its side, at most "
                f"{MAX_AUTO_SIDE} px, at least 1.25×)")
             + f", within a {budget_s:g} s time budget per method (exact Efros-Leung on a downscaled "
             "exemplar, or skipped, when it would take longer; each section lists what ran). "
             "Read each row left to right: the output, the output tiled 2×2 (repeats and seams that appear "
             "when it is used as a repeating texture), where each output pixel was copied from, where the "
             "seams are and how costly, the texture on 3-D shapes and the tiling check of mapping.tiling "
             f"(wrap, cylinder and sphere seams, poles). {peer_note}</p>"
             '<p class="lead">Exemplars: ' + " · ".join(f'<a href="#{escape(n)}">{escape(n)}</a>' for n in exemplars)
             + "</p>")
    files = speed_accuracy_chart([r for r in all_records if not r.get("skipped")], out_dir / "speed_accuracy",
                                 title=f"Speed versus accuracy, mean over {len(exemplars)} exemplar(s)")
    first = next(iter(sizes.values()))
    write_json(all_records, out_dir / "report.json",
               meta={"size": first, "sizes": sizes, "size_rule": "fixed" if fixed else "plan.report_size",
                     "seed": seed, "methods": chosen, "texsynth": __version__, "tileable": bool(tileable),
                     "budget_s": float(budget_s), "plans": plans,
                     "peer": peer_version(peer_bin) if peer_bin else None})
    meta = (f"texsynth {__version__} · methods: {escape(', '.join(chosen))} · size {escape(', '.join(shown))} · "
            f"seed {seed} · budget {budget_s:g} s per method · "
            f"chart files: {escape(files[0].name)}, {escape(files[1].name)} · numbers: report.json · "
            "self-contained page: no network access needed.")
    text = page(title, intro + "\n".join([*sections, *extra_sections]), meta)
    return atomic_write_text(out_dir / "index.html", text)


def large_surface_section(name: str, exemplar: np.ndarray, *, seed: int = 0, tile: int | None = None,
                          tiles_across: int = 8, kind: str = "corner", colors: int | None = None) -> str:
    """The "large surface" section: one area covered by a repeated seamless tile and by a tile set.

    The seamless tile is a tileable graph-cut output of ``tile`` px; the set is
    :func:`synth.wang_tiles` (``kind``, ``colors``: None for its default) with tiles of the same size,
    laid out by :func:`mapping.wang.compose`. Each side shows its repeat score
    (:func:`mapping.wang.repeat_score`: the autocorrelation at the tile period,
    1 for an exact repeat) and the set's adjacency check.
    """
    from mapping.wang import check_set, compose, repeat_score
    from synth.compose.wang import MIN_TILE, required_side
    from texcore.params import ParameterError, TexsynthWarning

    ex = np.asarray(exemplar, np.float32)
    side = min(ex.shape[:2])
    if tile is None:
        tile = max(MIN_TILE, min(128, ((side - 2) * 2 // 3) // 4 * 4))
    head = f'<section id="large-{escape(name)}"><h2>Large surface: {escape(name)}</h2>'
    if side < required_side(tile):
        return (head + f'<p class="lead">{escape(name)} is {ex.shape[1]}×{ex.shape[0]}: too small for a tile set '
                f"of {tile} px tiles (needs {required_side(tile)} px per side).</p></section>")
    try:
        # What the set warns about (a tile that is no whole number of a regular exemplar's periods)
        # is said on the page, where the reader sees its tiles.
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", TexsynthWarning)
            ts = synth.wang_tiles(ex, tile=tile, kind=kind, colors=colors, seed=seed)
    except ParameterError as exc:
        return head + f'<p class="lead">No tile set: {escape(exc)}</p></section>'
    notes = "".join(f" Note: {escape(w.message)}." for w in caught if isinstance(w.message, TexsynthWarning))
    colors = ts.colors
    single = synth.graphcut(ex, (tile, tile), tileable=True, seed=seed).image
    area = tile * tiles_across
    repeated = np.tile(single if single.ndim == 3 else single[..., None], (tiles_across, tiles_across, 1))
    repeated = repeated if single.ndim == 3 else repeated[..., 0]
    laid = compose(ts.images(), kind, colors, (area, area), seed=seed)
    r_rep, r_set = repeat_score(repeated, tile), repeat_score(laid, tile)
    chk = check_set(ts.images(), kind, colors)
    shrink = max(1, -(-area // 512))
    from texcore.resample import area_resize

    def shown(img):
        if shrink == 1:
            return img
        small = area_resize(img if img.ndim == 3 else img[..., None], area // shrink, area // shrink)
        return small if img.ndim == 3 else small[..., 0]

    scale = f", shown at 1/{shrink}" if shrink > 1 else ""
    figs = [
        figure(shown(repeated), "repeated seamless tile",
                f"one seamless {tile} px tile repeated {tiles_across}×{tiles_across}{scale}: repeat score "
                f"{r_rep['peak']:.2f}"),
        figure(shown(laid), f"{kind} tile set",
                f"{len(ts.tiles)} {kind} tiles ({colors} colours) in a hashed layout{scale}: repeat score "
                f"{r_set['peak']:.2f}"),
    ]
    verdict = ("every legal adjacency passes the wrap-border rule" if chk["all_ok"]
               else f"{sum(not r['ok'] for r in chk['pairs'])} of {chk['count']} adjacencies show a seam")
    return (head + '<p class="lead">The same area covered by one seamless tile repeated and by a tile set '
            "(mapping.wang: colours hashed per lattice corner or edge, so neighbouring tiles always agree). "
            "The repeat score is the luminance autocorrelation at the tile period (1 for an exact repeat, "
            f"about 0 for none; background {r_set['background']:.2f}). Tile check: {escape(verdict)} "
            f"({chk['count']} adjacencies, worst z {chk['worst_z']:.1f}, limit {chk['thresholds']['z']:g}); "
            f"set built in {ts.elapsed:.1f} s.{notes}</p>"
            f'<div class="row">{"".join(figs)}</div></section>')
