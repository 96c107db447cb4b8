"""A self-contained HTML comparison report of the synthesis methods.

One page, no network, no server: every image is an embedded PNG data URI and the
styles and the small load check are inline. Per exemplar it shows the exemplar;
each method's output at the same size and seed; a 2x2 tiling of each (seams
that would show when the texture repeats jump out there); the provenance map
(source row -> red, source column -> green) and the seam map; the texture on a
sphere and a cylinder (when :mod:`render.scene` is available); the metric table
with times; the failure flags; and the speed-versus-accuracy chart.

Images are shown at their true pixel size; where they are enlarged, by whole
factors and with ``image-rendering: pixelated``, the caption says so.
"""
from __future__ import annotations

import base64
import html
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

import synth
from texcore.progress import progress_bar
from texcore.arrays import parse_size
from synth.seams import seam_costs_from_source

from . import __version__
from .charts import chart_png_bytes, speed_accuracy_chart
from .io import atomic_write_text, encode_png
from .sweep import FLAG_NAMES, Setting, run_case, run_peer_case, write_json

__all__ = [
    "MethodRun",
    "build_report",
    "png_data_uri",
    "provenance_image",
    "provenance_key",
    "seam_image",
    "tile2x2",
    "render_views",
]

#: Images narrower than this are enlarged by a whole factor for display.
_MIN_DISPLAY = 192


@dataclass
class MethodRun:
    """One method's run on one exemplar, as the report shows it."""

    method: str
    label: str
    record: dict
    result: object | None  # SynthesisResult, None when the run failed


# ---------------------------------------------------------------------------
# Images
# ---------------------------------------------------------------------------

def png_data_uri(image: np.ndarray) -> str:
    """``data:image/png;base64,...`` of a float image in [0, 1] (grey, RGB or RGBA).

    Examples
    --------
    >>> png_data_uri(np.zeros((2, 2), np.float32))[:22]
    'data:image/png;base64,'
    """
    return "data:image/png;base64," + base64.b64encode(encode_png(np.clip(image, 0, 1))).decode("ascii")


def _rgb(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image, np.float32)
    if img.ndim == 2:
        img = img[..., None]
    if img.shape[2] == 1:
        return np.repeat(img, 3, axis=2)
    if img.shape[2] == 2:  # grey + alpha
        return np.repeat(img[..., :1], 3, axis=2)
    return img[..., :3]


def tile2x2(image: np.ndarray) -> np.ndarray:
    """The image repeated twice in each direction: seams at the wrap become visible.

    Examples
    --------
    >>> tile2x2(np.zeros((3, 5), np.float32)).shape
    (6, 10)
    """
    img = np.asarray(image)
    return np.tile(img, (2, 2) + (1,) * (img.ndim - 2))


def provenance_image(source: np.ndarray, exemplar_shape) -> np.ndarray:
    """Visualise a provenance map: source row -> red, source column -> green.

    Pixels not copied from the exemplar (``-1``) are blue. Smooth colour ramps
    are verbatim copies; a confetti of colours is pixel-by-pixel synthesis.

    Parameters
    ----------
    source : ndarray of int, (H, W, 2)
    exemplar_shape : tuple
        The exemplar's shape (only its first two entries are used).

    Returns
    -------
    ndarray of float32, (H, W, 3)

    Examples
    --------
    >>> src = np.zeros((2, 2, 2), np.int32); src[1, 1] = (9, 9)
    >>> provenance_image(src, (10, 10))[1, 1].tolist()
    [1.0, 1.0, 0.0]
    """
    src = np.asarray(source)
    eh, ew = exemplar_shape[:2]
    out = np.zeros(src.shape[:2] + (3,), np.float32)
    out[..., 0] = src[..., 0] / max(eh - 1, 1)
    out[..., 1] = src[..., 1] / max(ew - 1, 1)
    missing = (src[..., 0] < 0) | (src[..., 1] < 0)
    out[missing] = (0.0, 0.0, 1.0)
    return np.clip(out, 0, 1)


def provenance_key(exemplar_shape) -> np.ndarray:
    """The colour every exemplar pixel gives in :func:`provenance_image`.

    Examples
    --------
    >>> provenance_key((3, 3))[2, 0].tolist()
    [1.0, 0.0, 0.0]
    """
    eh, ew = exemplar_shape[:2]
    rows, cols = np.mgrid[0:eh, 0:ew]
    return provenance_image(np.dstack([rows, cols]), exemplar_shape)


def _seam_strength(result, exemplar) -> np.ndarray | None:
    if result is None or result.source is None:
        return None
    cost = result.seam_cost
    if cost is None:
        tileable = bool((result.params or {}).get("tileable", False))
        cost = seam_costs_from_source(result.source, exemplar, tileable=tileable)
    cost = np.asarray(cost, np.float32)
    # A pixel shows the costlier of its edges, including those to its left/upper neighbours.
    right, down = cost[..., 0], cost[..., 1]
    strength = np.maximum(right, down)
    strength[:, 1:] = np.maximum(strength[:, 1:], right[:, :-1])
    strength[1:, :] = np.maximum(strength[1:, :], down[:-1, :])
    return strength


def seam_image(strength: np.ndarray, texture: np.ndarray, *, scale: float) -> np.ndarray:
    """Seam map: the texture dimmed, seam edges painted by cost (inferno colour map).

    Parameters
    ----------
    strength : ndarray (H, W)
        Seam cost per pixel (0 where the pixel continues its neighbours' copy).
    texture : ndarray
        The output, drawn faintly underneath for orientation.
    scale : float
        The cost drawn at full brightness (shared by all methods of an exemplar
        so that the maps compare).

    Returns
    -------
    ndarray of float32, (H, W, 3)

    References
    ----------
    Kwatra et al., Graphcut Textures, SIGGRAPH 2003 (the seam cost).

    Examples
    --------
    >>> seam_image(np.zeros((4, 4), np.float32), np.ones((4, 4), np.float32), scale=1.0).shape
    (4, 4, 3)
    """
    from matplotlib import colormaps

    base = 0.18 * _rgb(texture).mean(axis=2, keepdims=True).repeat(3, axis=2)
    s = np.clip(np.asarray(strength, np.float32) / max(scale, 1e-6), 0, 1)
    colours = colormaps["inferno"](0.25 + 0.75 * s)[..., :3].astype(np.float32)
    seam = strength > 0
    base[seam] = colours[seam]
    return base


def render_views(texture: np.ndarray, *, size: int = 160) -> dict[str, np.ndarray] | str:
    """The texture on a sphere and a cylinder, via ``render.scene.render``.

    Returns
    -------
    dict or str
        ``{"sphere": image, "cylinder": image}``, or a note saying why there are none.

    References
    ----------
    Blinn, "Models of light reflection for computer synthesized pictures", SIGGRAPH 1977
    (the shading :mod:`render.scene` uses).

    Examples
    --------
    >>> views = render_views(np.full((8, 8), 0.5, np.float32), size=16)   # doctest: +SKIP
    >>> sorted(views)                                                    # doctest: +SKIP
    ['cylinder', 'sphere']
    """
    try:
        from render.scene import render
    except ImportError as exc:
        return f"3-D views omitted: render.scene is not available ({exc})."
    views = {}
    try:
        for shape in ("sphere", "cylinder"):
            views[shape] = np.asarray(render(texture, shape=shape, size=size), np.float32)
    except Exception as exc:  # noqa: BLE001 - a broken renderer must not cost the report
        return f"3-D views omitted: render.scene.render failed ({type(exc).__name__}: {exc})."
    return views


# ---------------------------------------------------------------------------
# HTML pieces
# ---------------------------------------------------------------------------

_CSS = """
:root { --ink:#1d2430; --muted:#5b6472; --line:#dde2ea; --card:#f7f9fc; --bad:#c62828; --ok:#2e7d32; }
* { box-sizing: border-box; }
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, Helvetica, Arial, sans-serif;
       color: var(--ink); margin: 0; padding: 20px 24px 48px; background: #fff; }
h1 { font-size: 24px; margin: 0 0 4px; }
h2 { font-size: 20px; margin: 36px 0 10px; padding-top: 14px; border-top: 3px solid var(--ink); }
h3 { font-size: 15px; margin: 0; }
p.lead, p.note, .muted { color: var(--muted); }
p.lead { margin: 0 0 14px; max-width: 1100px; }
img { max-width: none; display: block; background: #eee; }
img.px { image-rendering: crisp-edges; image-rendering: pixelated; }
figure { margin: 0; }
figcaption { font-size: 12px; color: var(--muted); margin-top: 4px; }
.row { display: flex; flex-wrap: wrap; gap: 12px; align-items: flex-start; }
.exemplar { display: flex; gap: 18px; align-items: flex-start; margin-bottom: 14px; flex-wrap: wrap; }
.card { background: var(--card); border: 1px solid var(--line); border-radius: 8px; padding: 12px 14px 14px;
        margin: 12px 0; overflow-x: auto; }
.card header { display: flex; gap: 12px; align-items: baseline; flex-wrap: wrap; margin-bottom: 10px; }
.badge { display: inline-block; font-size: 11px; font-weight: 600; padding: 1px 8px; border-radius: 10px;
         border: 1px solid currentColor; }
.badge.bad { color: var(--bad); background: #fdecea; }
.badge.ok { color: var(--ok); background: #edf7ee; }
.badge.na { color: var(--muted); background: #f1f1f1; }
table { border-collapse: collapse; font-size: 12px; margin: 8px 0; }
th, td { border: 1px solid var(--line); padding: 3px 6px; text-align: right; white-space: nowrap; }
th { background: #eef2f7; white-space: normal; vertical-align: bottom; }
.scroll { overflow-x: auto; max-width: 100%; }
td.l, th.l { text-align: left; }
td.best { font-weight: 700; background: #e8f5e9; }
details { margin: 6px 0 12px; }
summary { cursor: pointer; color: var(--muted); }
.legend { display: flex; gap: 10px; align-items: center; font-size: 12px; color: var(--muted); }
.err { color: var(--bad); }
footer { margin-top: 40px; color: var(--muted); font-size: 12px; }
"""

# Runs before the body is parsed so that it also sees image load errors, then
# records on <html> how many images decoded: a headless browser's --dump-dom shows it.
_CHECK_JS = """
(function () {
  var errors = 0;
  window.addEventListener('error', function () { errors += 1; }, true);
  window.addEventListener('load', function () {
    var imgs = Array.prototype.slice.call(document.images);
    var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
    var root = document.documentElement;
    root.setAttribute('data-images-total', imgs.length);
    root.setAttribute('data-images-loaded', ok);
    root.setAttribute('data-errors', errors);
    root.setAttribute('data-check', (ok === imgs.length && errors === 0) ? 'ok' : 'failed');
  });
})();
"""


def _e(text) -> str:
    return html.escape(str(text), quote=True)


def _zoom(shape, minimum: int = _MIN_DISPLAY) -> int:
    side = max(shape[:2])
    return 1 if side >= minimum else min(8, math.ceil(minimum / max(side, 1)))


def _img(image, alt: str, *, zoom: int = 1) -> str:
    h, w = np.asarray(image).shape[:2]
    cls = ' class="px"' if zoom > 1 else ""
    return (f'<img src="{png_data_uri(image)}" width="{w * zoom}" height="{h * zoom}" '
            f'alt="{_e(alt)}"{cls}>')


def _figure(image, alt: str, caption: str, *, zoom: int = 1) -> str:
    h, w = np.asarray(image).shape[:2]
    size = f"{w}×{h} px" + (f", shown {zoom}× enlarged" if zoom > 1 else ", true size")
    # The caption wraps at the image's width (or a readable minimum), never widening the row.
    width = max(w * zoom, 150)
    return (f'<figure style="width:{width}px">{_img(image, alt, zoom=zoom)}<figcaption>{caption} '
            f'<span class="muted">({size})</span></figcaption></figure>')


def _fmt(v) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "–"
        if v == 0:
            return "0"
        a = abs(v)
        return f"{v:.3g}" if 1e-3 <= a < 1e4 else f"{v:.2e}"
    return _e(v)


def _flag_badges(record: dict, result, *, text_line: bool = True) -> str:
    flags = {n: record.get(f"flag_{n}") for n in FLAG_NAMES}
    if record.get("error"):
        what = "failed" if result is None else "scoring failed"
        return f'<span class="badge bad" title="{_e(record["error"])}">{what}</span>'
    known = {n: bool(v) for n, v in flags.items() if v is not None}
    unknown = [n for n in FLAG_NAMES if flags[n] is None]
    no_source = result is None or result.source is None
    why = ("no provenance: these detectors need it" if no_source
           else "the failure detectors (synth.detect) are not available")
    na_text = f"n/a: {', '.join(unknown)}" if text_line else "others n/a"
    na = (f'<span class="badge na" title="{why}: {_e(", ".join(unknown))}">{_e(na_text)}</span>'
          if unknown else "")
    if not known:
        return f'<span class="badge na" title="{why}">flags n/a</span>'
    raised = [n for n, v in known.items() if v]
    if not raised:
        text = "no failure flagged" if not unknown else f"no {' or '.join(known)}"
        return f'<span class="badge ok">{_e(text)}</span> {na}'.strip()
    text = ""
    try:
        from synth.detect import describe_flags

        text = describe_flags(known)
    except ImportError:
        pass
    badges = " ".join(f'<span class="badge bad" title="{_e(text)}">{_e(n)}</span>' for n in raised)
    line = f' <span class="err">{_e(text)}</span>' if text and text_line else ""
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
            '<th>time (s)</th><th>× fastest</th>'
            + "".join(f'<th title="{_e(k)}">{_e(h)}</th>' for h, k, _ in cols) + "</tr>")
    rows = []
    for run in runs:
        r = run.record
        cells = [f'<td class="l"><b>{_e(run.method)}</b> <span class="muted">{_e(run.label)}</span></td>',
                 f'<td class="l">{_flag_badges(r, run.result, text_line=False)}</td>']
        t = r.get("time_s")
        cells.append(f'<td class="{"best" if t is not None and best.get("time_s") == t else ""}">{_fmt(t)}</td>')
        cells.append(f"<td>{_fmt(t / fastest) if t and fastest else '–'}</td>")
        for _, key, _ in cols:
            v = r.get(key)
            cls = "best" if v is not None and key in best and v == best[key] else ""
            cells.append(f'<td class="{cls}">{_fmt(v)}</td>')
        rows.append("<tr>" + "".join(cells) + "</tr>")
    # Every metric, for whoever wants the numbers behind the headline columns.
    keys = []
    for r in records:
        keys += [k for k in r if k not in keys and k not in ("exemplar", "params", "error")]
    full_head = "<tr>" + "".join(f'<th class="l">{_e(k)}</th>' if i < 2 else f"<th>{_e(k)}</th>"
                                 for i, k in enumerate(["method", "setting"] + [k for k in keys if k not in ("method", "setting")])) + "</tr>"
    full_rows = []
    for r in records:
        vals = [r.get("method"), r.get("setting")] + [r.get(k) for k in keys if k not in ("method", "setting")]
        full_rows.append("<tr>" + "".join(f'<td class="l">{_fmt(v)}</td>' if i < 2 else f"<td>{_fmt(v)}</td>"
                                          for i, v in enumerate(vals)) + "</tr>")
    return (f"<div class=\"scroll\"><table>{head}{''.join(rows)}</table></div>"
            '<p class="note">Lower is better for coherence (output patches that are not in the exemplar: '
            "garbage, seams), completeness (exemplar patches missing from the output: low variety), seam "
            "ratio (seam cost against the exemplar's own neighbour differences) and the histogram and LBP "
            "distances. Coverage (share of the exemplar used) and largest copy (share of the output copied "
            "verbatim in one piece) describe copying. Best value of each lower-is-better column in green.</p>"
            f"<details><summary>All metrics</summary><div style=\"overflow-x:auto\"><table>{full_head}"
            f"{''.join(full_rows)}</table></div></details>")


def _method_card(run: MethodRun, exemplar, views, seam_scale: float, zoom: int) -> str:
    r, res = run.record, run.result
    t = r.get("time_s")
    head = (f"<header><h3>{_e(run.method)}</h3><span class=\"muted\">{_e(run.label)}"
            f"{' · ' + format(t, '.3g') + ' s' if t is not None else ''}</span>{_flag_badges(r, res)}</header>")
    if res is None:
        return f'<div class="card">{head}<p class="err">Failed: {_e(r.get("error"))}</p></div>'
    img = res.image
    figs = [
        _figure(img, f"{run.method} output", "Output.", zoom=zoom),
        _figure(tile2x2(img), f"{run.method} tiled 2x2",
                "Tiled 2×2: repeats and wrap-around seams show here."),
    ]
    if res.source is not None:
        figs.append(_figure(provenance_image(res.source, exemplar.shape), f"{run.method} provenance",
                            "Provenance: source row → red, column → green. Smooth ramps = verbatim copies.",
                            zoom=zoom))
        strength = _seam_strength(res, exemplar)
        figs.append(_figure(seam_image(strength, img, scale=seam_scale), f"{run.method} seams",
                            "Seams: bright = costly seam edge (same scale for all methods).", zoom=zoom))
    else:
        figs.append('<p class="note" style="max-width:220px">No provenance or seam map: this method '
                    "does not report where its pixels came from.</p>")
    if isinstance(views, dict):
        for shape, view in views.items():
            figs.append(_figure(view, f"{run.method} on a {shape}", f"On a {shape}."))
    note = "" if isinstance(views, dict) else f'<p class="note">{_e(views)}</p>'
    used = {k: v for k, v in (r.get("params") or {}).items()
            if k not in ("progress", "allow_large", "channel_axis") and not isinstance(v, dict)}
    if used:
        shown = (f"{k}={'×'.join(map(str, v)) if isinstance(v, list) else v}" for k, v in used.items())
        note += '<p class="note">Parameters used: ' + _e(", ".join(shown)) + "</p>"
    return f'<div class="card">{head}<div class="row">{"".join(figs)}</div>{note}</div>'


def _exemplar_section(name: str, exemplar: np.ndarray, runs: list[MethodRun], size, seed: int,
                      render_size: int) -> str:
    zoom_ex = _zoom(exemplar.shape)
    key = provenance_key(exemplar.shape)
    strengths = [_seam_strength(r.result, exemplar) for r in runs]
    nonzero = np.concatenate([s[s > 0] for s in strengths if s is not None] or [np.zeros(0)])
    seam_scale = float(np.percentile(nonzero, 99)) if nonzero.size else 1.0
    h, w = size
    parts = [
        f'<section id="{_e(name)}"><h2>{_e(name)}</h2>',
        '<div class="exemplar">',
        _figure(exemplar, f"exemplar {name}", "Exemplar.", zoom=1),
        _figure(key, "provenance colour key", "Provenance colour key: the colour each exemplar pixel "
                "gives to the output pixels copied from it.", zoom=zoom_ex),
        f'<p class="note" style="max-width:340px">{exemplar.shape[1]}×{exemplar.shape[0]} px, '
        f"{1 if exemplar.ndim == 2 else exemplar.shape[2]} channel(s). Every method below synthesized a "
        f"{w}×{h} output with seed {seed}. Seam maps share one colour scale "
        f"(full brightness = seam cost {seam_scale:.3g}).</p>",
        "</div>",
    ]
    zoom = _zoom((h, w))
    side = [_figure(exemplar, f"exemplar {name} enlarged", "<b>exemplar</b>", zoom=zoom)]
    for run in runs:
        t = run.record.get("time_s")
        cap = f"<b>{_e(run.method)}</b>" + (f" · {t:.3g} s" if t is not None else "")
        if run.result is not None:
            side.append(_figure(run.result.image, f"{run.method} output", cap, zoom=zoom))
        else:
            side.append(f'<p class="err" style="max-width:200px">{cap}: failed ({_e(run.record.get("error"))})</p>')
    parts += ["<h3>Side by side</h3>", f'<div class="row">{"".join(side)}</div>',
              "<h3>Metrics and times</h3>", _metric_table(runs), "<h3>Each method in detail</h3>"]
    for run in runs:
        views = render_views(run.result.image, size=render_size) if run.result is not None else {}
        parts.append(_method_card(run, exemplar, views, seam_scale, zoom))
    chart = chart_png_bytes([r.record for r in runs], title=f"{name}: speed versus accuracy ({w}×{h}, seed {seed})")
    uri = "data:image/png;base64," + base64.b64encode(chart).decode("ascii")
    parts.append(f'<h3>Speed versus accuracy</h3><figure><img src="{uri}" alt="speed versus accuracy chart '
                 f'for {_e(name)}"><figcaption style="max-width:900px">Wall time (log scale) against patch '
                 "coherence and completeness errors; each marker is one method, ringed markers are on the "
                 "Pareto front (no other method is both faster and better).</figcaption></figure>")
    parts.append("</section>")
    return "\n".join(parts)


def _page(title: str, body: str, meta: str) -> str:
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        f"<title>{_e(title)}</title>\n<style>{_CSS}</style>\n<script>{_CHECK_JS}</script>\n</head>\n"
        f"<body>\n<h1>{_e(title)}</h1>\n{body}\n<footer>{meta}</footer>\n</body>\n</html>\n"
    )


# ---------------------------------------------------------------------------
# The report
# ---------------------------------------------------------------------------

def _label(params: dict) -> str:
    return " ".join(f"{k}={v}" for k, v in params.items()) or "defaults"


def build_report(
    exemplars: Mapping[str, np.ndarray],
    *,
    size=(96, 96),
    methods: Sequence[str] | None = None,
    seed: int = 0,
    out_dir,
    progress: bool = False,
    params: Mapping[str, dict] | None = None,
    peer: str | bool | None = None,
    render_size: int = 160,
    title: str = "texsynth: texture synthesis comparison",
    extra_sections: Sequence[str] = (),
) -> Path:
    """Run the methods on each exemplar and write a self-contained HTML report.

    Writes ``out_dir/index.html``, ``out_dir/speed_accuracy.png`` and ``.svg``
    (all exemplars) and ``out_dir/report.json`` (the records behind the tables).

    Parameters
    ----------
    exemplars : mapping of name to ndarray
        Float images in [0, 1], (H, W) or (H, W, C).
    size : int or (height, width)
        The output size of every method.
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
    extra_sections : sequence of str
        HTML sections appended after the exemplars' (e.g. the demo's material
        section, :func:`texsynth.material_report.material_section`).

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
    from .peer import find_peer, peer_version

    if not exemplars:
        raise ValueError("build_report needs at least one exemplar")
    size = parse_size(size)
    chosen = list(synth.METHODS) if methods is None else list(methods)
    unknown = [m for m in chosen if m not in synth.METHODS]
    if unknown:
        raise ValueError(f"unknown method(s) {', '.join(unknown)}; choose from {', '.join(synth.METHODS)}")
    params = dict(params or {})
    peer_bin = None if peer is False else find_peer(None if peer in (None, True) else peer)
    if isinstance(peer, (str, Path)) and peer_bin is None:
        raise ValueError(f"texture-synthesis binary {peer} not found or not executable")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    total = len(exemplars) * (len(chosen) + (peer_bin is not None))
    sections, all_records = [], []
    with progress_bar(total, "report", progress) as bar:
        for name, exemplar in exemplars.items():
            exemplar = np.asarray(exemplar, np.float32)
            runs = []
            for method in chosen:
                p = dict(params.get(method, {}))
                bar.set_postfix_str(f"{name}: {method}")
                rec, res = run_case(name, exemplar, Setting(method, _label(p), p, size), seed=seed)
                runs.append(MethodRun(method, _label(p), rec, res))
                bar.update(1)
            if peer_bin is not None:
                bar.set_postfix_str(f"{name}: texture-synthesis")
                rec, res = run_peer_case(name, exemplar, size, seed=seed, binary=peer_bin)
                runs.append(MethodRun("texture-synthesis", "defaults", rec, res))
                bar.update(1)
            all_records += [r.record for r in runs]
            sections.append(_exemplar_section(name, exemplar, runs, size, seed, render_size))

    h, w = size
    peer_note = (f"Peer: {_e(peer_version(peer_bin))} with its default settings (it does not report "
                 "provenance, so its copy and seam metrics and all flags but garbage are not available)." if peer_bin else
                 "Peer: the Rust texture-synthesis command line was not included (not found or turned off).")
    intro = (f'<p class="lead">Each method synthesized a {w}×{h} texture from each exemplar with seed {seed}. '
             "Read each row left to right: the output, the output tiled 2×2 (repeats and seams that appear "
             "when it is used as a repeating texture), where each output pixel was copied from, where the "
             "seams are and how costly, and the texture on 3-D shapes. "
             f"{peer_note}</p>"
             '<p class="lead">Exemplars: ' + " · ".join(f'<a href="#{_e(n)}">{_e(n)}</a>' for n in exemplars)
             + "</p>")
    files = speed_accuracy_chart(all_records, out_dir / "speed_accuracy",
                                 title=f"Speed versus accuracy, mean over {len(exemplars)} exemplar(s)")
    write_json(all_records, out_dir / "report.json",
               meta={"size": [h, w], "seed": seed, "methods": chosen, "texsynth": __version__,
                     "peer": peer_version(peer_bin) if peer_bin else None})
    meta = (f"texsynth {__version__} · methods: {_e(', '.join(chosen))} · size {w}×{h} · seed {seed} · "
            f"chart files: {_e(files[0].name)}, {_e(files[1].name)} · numbers: report.json · "
            "self-contained page: no network access needed.")
    page = _page(title, intro + "\n".join([*sections, *extra_sections]), meta)
    return atomic_write_text(out_dir / "index.html", page)
