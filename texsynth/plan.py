"""What a report runs for each exemplar: an output size that fits it, and a time budget per method.

A report compares the methods on the user's own exemplars, which may be 96 px
samples or 400-1000 px photographs. Two rules keep that comparison meaningful
and its time bounded:

- **Output larger than the exemplar.** An output that fits inside the exemplar
  can be a crop of it, so every method may rightly copy verbatim and the
  comparison says nothing. :func:`report_size` gives twice the exemplar side,
  capped at :data:`MAX_AUTO_SIDE` but always at least 1.25 times the exemplar
  side (rounded up to a multiple of 8).
- **A time budget per method** (:data:`DEFAULT_BUDGET_S`). The patch methods and
  pixel-fast are linear in the output area and stay far inside it at these
  sizes. Exact Efros-Leung compares every output pixel with every exemplar
  window, so its time grows with output pixels x exemplar windows (on a 400 px
  photo to 96x96 it took 102 s): when its estimate exceeds the budget it runs
  on the exemplar and the output both downscaled by the smallest whole factor
  that fits (the time falls with the fourth power of the factor), and it is
  skipped when that would leave an exemplar under :data:`MIN_EL_EXEMPLAR` px.
  The plan's ``note`` says which, and the report shows it.

Scoring has a budget too: patch coherence and completeness search every patch
of one image for each query patch of the other, so :func:`scoring_queries`
lowers the number of query patches (a random subset; the means are estimates)
when the searched image is large, keeping the work of the scores near that of
a 96 px exemplar.

References
----------
A. Efros, T. Leung, "Texture Synthesis by Non-parametric Sampling", ICCV 1999
(the per-pixel search whose cost is estimated here).
D. Simakov, Y. Caspi, E. Shechtman, M. Irani, "Summarizing Visual Data Using
Bidirectional Similarity", CVPR 2008 (coherence and completeness).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from synth.spec import SPECS
from texcore.resample import area_resize

__all__ = [
    "DEFAULT_BUDGET_S",
    "MAX_AUTO_SIDE",
    "MIN_EL_EXEMPLAR",
    "SCORING_WORK",
    "RunPlan",
    "budget_evaluate",
    "downscale",
    "estimate_seconds",
    "plan_run",
    "report_size",
    "scoring_queries",
]

#: Seconds each method may take on one exemplar in a report (``texsynth report --budget``).
DEFAULT_BUDGET_S = 20.0
#: The automatic output side is at most this (unless the exemplar itself is larger).
MAX_AUTO_SIDE = 512
#: Exact Efros-Leung is skipped rather than run on an exemplar downscaled below this side.
MIN_EL_EXEMPLAR = 24
#: Patch pairs compared per score (coherence, completeness): about the work of the
#: default 32768 coherence queries against a 96 px exemplar's 8100 patches.
SCORING_WORK = 32768 * 8100

# Exact Efros-Leung, seconds per (output pixel x exemplar window position) at window 11,
# on this project's 2-core machine: 0.89 s for 48 -> 96 px, 1.5 s for 64 -> 128 and 102 s
# for a 400 px photo to 96x96 (9.9 s for the 96 px RGB pebbles to 192x192). Within a factor
# of about 2 of those; the largest exemplars set the rate.
_EL_RATE = 7e-8
# The linear methods' rates are their specs' seconds_per_pixel (synth.spec), measured with a
# 400 px photo exemplar at 512x512 (2.3-2.7 s graph cut, 1.1-3.7 s quilting, 2.5-3.2 s
# pixel-fast, tileable or not), rounded up; this one is for a method that has none.
_DEFAULT_RATE = 1.5e-5


def _round8(x: float) -> int:
    return int(8 * math.ceil(x / 8))


def report_size(exemplar_shape) -> tuple[int, int]:
    """Output ``(height, width)`` for a report on an exemplar of this shape.

    Twice each side, at most :data:`MAX_AUTO_SIDE`, but at least 1.25 times the
    side, rounded up to a multiple of 8: always larger than the exemplar.

    Examples
    --------
    >>> report_size((96, 96)), report_size((400, 300)), report_size((1024, 1024))
    ((192, 192), (512, 512), (1280, 1280))
    """
    def side(s: int) -> int:
        return max(_round8(1.25 * s), min(_round8(2 * s), MAX_AUTO_SIDE), 16)

    h, w = (int(v) for v in exemplar_shape[:2])
    return side(h), side(w)


def estimate_seconds(method: str, exemplar_shape, size, params: dict | None = None) -> float:
    """A rough upper estimate of one run's wall time on this project's machine (synthesis only).

    Examples
    --------
    >>> round(estimate_seconds("efros-leung", (400, 400), (96, 96)))
    98
    """
    h, w = size
    spec = SPECS.get(method)
    if spec is not None and spec.seconds_per_pixel is None:  # exact Efros-Leung: a full search per pixel
        window = _el_window(params)
        eh, ew = exemplar_shape[:2]
        windows = max(eh - window + 1, 1) * max(ew - window + 1, 1)
        return _EL_RATE * h * w * windows * (window / 11) ** 2
    rate = spec.seconds_per_pixel if spec is not None else None
    return (rate or _DEFAULT_RATE) * h * w


@dataclass(frozen=True)
class RunPlan:
    """How one method runs on one exemplar in a report.

    Attributes
    ----------
    method : str
    size : (int, int)
        The output ``(height, width)`` it synthesizes.
    scale : int
        The exemplar (and the output) are downscaled by this factor (1: not at all).
    skipped : bool
        Not run: even the largest useful downscale would exceed the budget.
    estimate_s : float
        Estimated synthesis time of what runs (of the full-size run when skipped).
    budget_s : float
    note : str
        One sentence for the page when the plan is not "as asked" ("" otherwise).
    """

    method: str
    size: tuple[int, int]
    scale: int = 1
    skipped: bool = False
    estimate_s: float = 0.0
    budget_s: float = DEFAULT_BUDGET_S
    note: str = ""

    def as_dict(self) -> dict:
        d = asdict(self)
        d["size"] = list(self.size)
        return d


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.0f} h"


def plan_run(method: str, exemplar_shape, size, *, params: dict | None = None,
             budget_s: float = DEFAULT_BUDGET_S) -> RunPlan:
    """The plan for one method: as asked, or (exact Efros-Leung) downscaled or skipped to fit the budget.

    Examples
    --------
    >>> p = plan_run("efros-leung", (400, 400), (512, 512))
    >>> p.scale, p.size, p.skipped
    (4, (128, 128), False)
    >>> plan_run("graphcut", (400, 400), (512, 512)).scale
    1
    """
    size = (int(size[0]), int(size[1]))
    eh, ew = (int(v) for v in exemplar_shape[:2])
    est = estimate_seconds(method, (eh, ew), size, params)
    if est <= budget_s:
        return RunPlan(method, size, 1, False, est, budget_s)
    if method not in SPECS or SPECS[method].seconds_per_pixel is not None:
        return RunPlan(method, size, 1, False, est, budget_s,
                       f"{method}: estimated {_duration(est)} for {size[1]}×{size[0]}, over the "
                       f"{budget_s:g} s budget; run at the size asked (its time is linear in the output "
                       "area).")
    window = _el_window(params)
    smallest = max(MIN_EL_EXEMPLAR, window + 2)
    for f in range(2, max(eh, ew) + 1):
        fh, fw = max(1, round(eh / f)), max(1, round(ew / f))
        if min(fh, fw) < smallest:
            break
        out = (max(1, round(size[0] / f)), max(1, round(size[1] / f)))
        e = estimate_seconds(method, (fh, fw), out, params)
        if e <= budget_s:
            note = (f"efros-leung (exact, time ∝ output pixels × exemplar windows) at {size[1]}×{size[0]} "
                    f"from {ew}×{eh} was estimated at {_duration(est)}, over the {budget_s:g} s budget: it "
                    f"ran on the exemplar downscaled {f}× ({fw}×{fh}) to a {out[1]}×{out[0]} output.")
            return RunPlan(method, out, f, False, e, budget_s, note)
    return RunPlan(method, size, 1, True, est, budget_s,
                   f"efros-leung (exact) skipped: estimated {_duration(est)} at {size[1]}×{size[0]} from "
                   f"{ew}×{eh}, over the {budget_s:g} s budget even on an exemplar downscaled to "
                   f"{smallest} px; use pixel-fast for large exemplars.")


def downscale(image: np.ndarray, factor: int) -> np.ndarray:
    """The image downscaled by a whole factor with area averaging (no aliasing), float32.

    Examples
    --------
    >>> downscale(np.ones((8, 6, 3), np.float32), 2).shape
    (4, 3, 3)
    """
    img = np.asarray(image, np.float32)
    if factor == 1:
        return img
    h, w = img.shape[:2]
    out = area_resize(img if img.ndim == 3 else img[..., None],
                      max(1, round(h / factor)), max(1, round(w / factor)))
    return np.clip(out if img.ndim == 3 else out[..., 0], 0.0, 1.0)


def _el_window(params) -> int:
    """Efros-Leung's window: the one asked for, else its spec's default."""
    return int((params or {}).get("window", SPECS["efros-leung"].param("window").default))


def scoring_queries(exemplar_shape, size, *, patch: int = 7, work: int = SCORING_WORK) -> tuple[int, int]:
    """Query patches for coherence (output -> exemplar) and completeness (exemplar -> output).

    Each query is compared with every patch of the other image; the counts are
    the metrics' defaults (32768 and 512) or fewer, so that queries x searched
    patches stays within ``work`` (at least 256 queries each).

    Examples
    --------
    >>> scoring_queries((96, 96), (192, 192))
    (32768, 512)
    >>> scoring_queries((400, 400), (512, 512))
    (1709, 512)
    """
    coh_default, com_default = _default_queries()
    ex_patches = max(exemplar_shape[0] - patch + 1, 1) * max(exemplar_shape[1] - patch + 1, 1)
    out_patches = max(size[0] - patch + 1, 1) * max(size[1] - patch + 1, 1)
    coh = int(min(coh_default, max(256, work // ex_patches)))
    com = int(min(com_default, max(256, work // out_patches)))
    return coh, com


def _default_queries() -> tuple[int, int]:
    from synth import metrics

    return (int(getattr(metrics, "COHERENCE_QUERIES", 1 << 15)),
            int(getattr(metrics, "COMPLETENESS_QUERIES", 1 << 9)))


def budget_evaluate(result, exemplar, *, full: bool = True, work: int = SCORING_WORK) -> dict:
    """:func:`synth.metrics.evaluate` with the patch searches held to ``work`` (see :func:`scoring_queries`).

    The same keys as ``evaluate``; identical to it when the images are small
    enough that the default query counts fit.
    """
    from synth import metrics

    image = getattr(result, "image", result)
    coh_q, com_q = scoring_queries(np.shape(exemplar), np.shape(image), work=work)
    searches = ("patch_coherence", "patch_completeness", "lbp_distance", "glcm_distance", "glcm_properties")
    if (not full or (coh_q, com_q) == _default_queries()
            or not all(hasattr(metrics, f) for f in searches)):
        return metrics.evaluate(result, exemplar, full=full)
    params = getattr(result, "params", None) or {}
    wrap = {"tileable": bool(params.get("tileable", False)),
            "exemplar_tileable": bool(params.get("exemplar_tileable", False))}
    coh = metrics.patch_coherence(image, exemplar, max_queries=coh_q, **wrap)
    com = metrics.patch_completeness(image, exemplar, max_queries=com_q, **wrap)
    m = {"coherence_mean": coh["mean"], "coherence_p95": coh["p95"],
         "completeness_mean": com["mean"], "completeness_p95": com["p95"]}
    m.update(metrics.evaluate(result, exemplar, full=False))
    m["lbp_distance"] = metrics.lbp_distance(image, exemplar)
    m["glcm_distance"] = metrics.glcm_distance(image, exemplar)
    for k, v in metrics.glcm_properties(image).items():
        m[f"glcm_{k}"] = v
    m["scoring_queries"] = coh_q
    return {k: (int(v) if isinstance(v, (int, np.integer)) and not isinstance(v, bool) else float(v))
            for k, v in m.items()}
