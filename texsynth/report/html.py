"""The HTML pieces of the self-contained reports: inline styles, the load check, embedded PNG
images and figures, the page. No network, no server: every image is a data URI."""
from __future__ import annotations

import base64
import html
import math

import numpy as np

from ..io import encode_png

__all__ = ["CSS", "CHECK_JS", "MIN_DISPLAY", "escape", "display_zoom", "fmt", "figure", "img_tag", "page",
           "png_data_uri"]

#: Images narrower than this are enlarged by a whole factor for display.
MIN_DISPLAY = 192


def png_data_uri(image: np.ndarray) -> str:
    """``data:image/png;base64,...`` of a float image in [0, 1] (grey, RGB or RGBA).

    Examples
    --------
    >>> png_data_uri(np.zeros((2, 2), np.float32))[:22]
    'data:image/png;base64,'
    """
    return "data:image/png;base64," + base64.b64encode(encode_png(np.clip(image, 0, 1))).decode("ascii")


CSS = """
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
.tiling { max-width: 260px; font-size: 12px; }
.row.objects { flex-wrap: nowrap; }
.tiling table { margin: 4px 0; }
.tiling p.note { margin: 2px 0; font-size: 11px; }
ul.plan { margin: 4px 0 12px; color: var(--muted); max-width: 1100px; }
"""


# Runs before the body is parsed so that it also sees image load errors, then
# records on <html> how many images decoded: a headless browser's --dump-dom shows it.
CHECK_JS = """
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


def escape(text) -> str:
    return html.escape(str(text), quote=True)


def display_zoom(shape, minimum: int = MIN_DISPLAY) -> int:
    side = max(shape[:2])
    return 1 if side >= minimum else min(8, math.ceil(minimum / max(side, 1)))


def img_tag(image, alt: str, *, zoom: int = 1) -> str:
    h, w = np.asarray(image).shape[:2]
    cls = ' class="px"' if zoom > 1 else ""
    return (f'<img src="{png_data_uri(image)}" width="{w * zoom}" height="{h * zoom}" '
            f'alt="{escape(alt)}"{cls}>')


def figure(image, alt: str, caption: str, *, zoom: int = 1) -> str:
    h, w = np.asarray(image).shape[:2]
    size = f"{w}×{h} px" + (f", shown {zoom}× enlarged" if zoom > 1 else ", true size")
    # The caption wraps at the image's width (or a readable minimum), never widening the row.
    width = max(w * zoom, 150)
    return (f'<figure style="width:{width}px">{img_tag(image, alt, zoom=zoom)}<figcaption>{caption} '
            f'<span class="muted">({size})</span></figcaption></figure>')


def fmt(v) -> str:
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
    return escape(v)


def page(title: str, body: str, meta: str) -> str:
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        f"<title>{escape(title)}</title>\n<style>{CSS}</style>\n<script>{CHECK_JS}</script>\n</head>\n"
        f"<body>\n<h1>{escape(title)}</h1>\n{body}\n<footer>{meta}</footer>\n</body>\n</html>\n"
    )
