"""The one skeleton every synthesis method runs through.

validate (the shared arguments here, the method's own from its
:class:`~synth.spec.MethodSpec`) -> run the method's core on normalised arrays
-> build the :class:`SynthesisResult` (the same ``params`` keys and
diagnostics names for every method) -> failure flags and wall time -> the
image back in the caller's layout (2-D in, 2-D out; channels on
``channel_axis``).

A core is ``core(job) -> Output``; it reads the validated inputs from the
:class:`Job` and reports data-dependent clamps through :meth:`Job.clamp`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from texcore.arrays import as_image, parse_size, restore_layout
from texcore.colour import flat_colours
from texcore.params import InputWarning, ParameterError, check_bool, clamp_to_data, warn
from texcore.seeds import make_rng, seed_record

from . import detect
from ._finish import finish, start_references
from .steps.blend import BLEND_SCALE, FILL_SMOOTH, SEAM_SMOOTH, blend_seams
from .steps.masks import valid_sources
from .result import SynthesisResult
from .spec import MethodSpec

__all__ = ["Job", "Output", "run_method", "make_job", "check_pixel_mask"]


@dataclass
class Job:
    """Validated inputs of one run, as the core sees them.

    ``exemplar`` is float32 (h, w, C); ``size`` the output (H, W); ``mask`` (h, w)
    bool, True where hole filling synthesizes; ``exemplar_mask`` (h, w) bool,
    True where a pixel must never be copied; ``params`` the method's own
    parameters, validated against its spec (None where derived from the data).
    """

    spec: MethodSpec
    exemplar: np.ndarray
    size: tuple
    rng: np.random.Generator
    tileable: bool
    progress: bool
    allow_large: bool
    mask: np.ndarray | None
    exemplar_mask: np.ndarray | None
    params: dict
    clamped: dict = field(default_factory=dict)
    #: The nearest size a tileable output keeps the exemplar's period across its wrap at,
    #: where the requested one does not (:meth:`check_wrap`; ``diagnostics["period_size"]``).
    period_size: tuple | None = None

    def clamp(self, name: str, value, limit, why: str, values=None):
        """``min(value, limit)``; when it clamps, one :class:`ClampWarning` and a
        record in ``diagnostics["clamped"]``."""
        return clamp_to_data(name, value, limit, why, self.clamped, values=values)

    def check_wrap(self, lattice) -> None:
        """A tileable synthesis of a regular exemplar (``lattice``, the period the core keeps) whose
        size holds no whole number of its periods jogs the courses where it wraps, whatever the
        method: one :class:`InputWarning` naming the nearest size that holds them."""
        if not self.tileable or self.mask is not None or lattice is None or lattice.b2 is None:
            return
        H, W = self.size
        if lattice.wraps(H, W):
            return
        self.period_size = (lattice.whole_length(H, 0) or H, lattice.whole_length(W, 1) or W)
        h, w = self.period_size
        warn(InputWarning("size", f"a tileable {W}x{H} output holds no whole number of the exemplar's periods: "
                                  f"its courses jog at the wrap; a {{size}} of {w}x{h} keeps them"))

    @property
    def shape_text(self) -> str:
        h, w = self.exemplar.shape[:2]
        return f"{w}x{h}"


@dataclass
class Output:
    """What a core returns: arrays in (H, W, C) layout, and the resolved parameters."""

    image: np.ndarray
    source: np.ndarray
    seam_cost: np.ndarray | None
    diagnostics: dict
    params: dict
    judged_source: np.ndarray | None = None
    method: str | None = None


def check_pixel_mask(mask, shape, name: str) -> np.ndarray:
    """A (h, w) bool mask of an image of ``shape`` (a trailing axis of 1 is dropped)."""
    m = np.asarray(mask)
    if m.ndim == 3 and m.shape[2] == 1:
        m = m[..., 0]
    if m.shape != tuple(shape):
        raise ParameterError(
            name, f"{{{name}}} must have the exemplar's shape (height, width) = {tuple(shape)}, "
            f"got {np.asarray(mask).shape}")
    if m.dtype != bool:
        if not np.issubdtype(m.dtype, np.number) or np.iscomplexobj(m):
            raise ParameterError(name, f"{{{name}}} must be boolean or numeric, got dtype {m.dtype}")
        if not np.isfinite(m).all():
            raise ParameterError(name, f"{{{name}}} contains NaN or infinity")
        m = m != 0
    return np.ascontiguousarray(m)


def _validate(spec, exemplar, size, seed, tileable, channel_axis, progress, allow_large, mask,
              exemplar_mask, params, size_optional):
    ex, was_2d = as_image(exemplar, name="exemplar", channel_axis=channel_axis)
    h, w = ex.shape[:2]
    tileable = check_bool(tileable, "tileable")
    progress = check_bool(progress, "progress")
    allow_large = check_bool(allow_large, "allow_large")
    if tileable and not spec.tileable:
        raise ParameterError("tileable", f"{{tileable}} output is not supported by {spec.name}")
    for name, value, ok in (("mask", mask, spec.mask), ("exemplar_mask", exemplar_mask,
                                                         spec.exemplar_mask)):
        if value is not None and not ok:
            raise ParameterError(name, f"{{{name}}} is not supported by {spec.name}")
    if mask is not None:
        mask = check_pixel_mask(mask, (h, w), "mask")
        if size is not None and parse_size(size) != (h, w):
            raise ParameterError(
                "size", f"with a mask, the output is the exemplar itself ({h}x{w}); "
                f"{{size}} must be None or ({h}, {w}), got {size!r}")
        H, W = h, w
        if mask.all():
            raise ParameterError("mask", "the {mask} covers every pixel: nothing is known to fill "
                                 "the hole from")
        if not mask.any():
            warn(InputWarning(
                "mask", "the {mask} selects no pixel to fill; the output is the input unchanged"))
    elif size is None and size_optional:
        H, W = h, w
    else:
        H, W = parse_size(size)
    if exemplar_mask is not None:
        exemplar_mask = check_pixel_mask(exemplar_mask, (h, w), "exemplar_mask")
        if exemplar_mask.all():
            raise ParameterError("exemplar_mask", "the {exemplar_mask} hides every exemplar pixel; "
                                 "nothing is left to copy")
    job = Job(spec=spec, exemplar=ex, size=(H, W), rng=make_rng(seed), tileable=tileable,
              progress=progress, allow_large=allow_large, mask=mask, exemplar_mask=exemplar_mask,
              params=spec.validate(params))
    return job, was_2d


def make_job(spec: MethodSpec, exemplar, size, *, seed=0, tileable=False, channel_axis=-1,
             progress=False, allow_large=False, mask=None, exemplar_mask=None, params=None) -> Job:
    """The validated :class:`Job` a core would get (for tests of a core's pieces)."""
    return _validate(spec, exemplar, size, seed, tileable, channel_axis, progress, allow_large,
                     mask, exemplar_mask, dict(params or {}), False)[0]


def _blend(job: Job, out: Output) -> Output:
    """``blend=``: gradient-domain blending of the output's seams (:func:`synth.steps.blend.blend_seams`)
    for every hole fill, and for plain output of a core that has not blended it itself (graph
    cut's soft-content rule); the detectors judge the cut."""
    mode = job.params.get("blend", "none")
    if mode == "none" or out.judged_source is not None or (mode == "auto" and job.mask is None):
        return out
    fill = job.mask is not None
    if mode == "auto" and flat_colours(job.exemplar, ignore=job.mask):
        # A blend makes colours a flat-colour image lacks: smears across its edges.
        return replace(out, diagnostics=dict(out.diagnostics, flat_colours=True))
    valid = valid_sources(job.exemplar.shape[:2], job.mask, job.exemplar_mask)
    img, src, n = blend_seams(out.image, out.source, job.exemplar, tileable=job.tileable,
                              scale=float(job.params.get("blend_scale", BLEND_SCALE)),
                              fixed=~job.mask if fill else None, valid=valid,
                              smooth=FILL_SMOOTH if fill else SEAM_SMOOTH)
    diagnostics = dict(out.diagnostics, blended_pixels=int(n))
    return replace(out, image=img, source=src, judged_source=out.source, diagnostics=diagnostics)


def at_largest(params: dict, exemplar_shape) -> list[str]:
    """The size options (``block``, ``patch``, ``window``) of resolved ``params`` that are already the
    largest the exemplar allows: the whole exemplar, or its short side (the next odd window past it):
    the warnings then advise no larger one (:func:`synth.detect.warning_lines`)."""
    side = min(exemplar_shape[:2])
    out = []
    for name, step in (("block", 1), ("patch", 1), ("window", 2)):
        value = params.get(name)
        if value is None:
            continue
        if isinstance(value, str) or max(np.atleast_1d(value)) + step > side:  # "whole"
            out.append(name)
    return out


def run_method(spec: MethodSpec, core, exemplar, size, *, seed, tileable, channel_axis,
               progress, allow_large, params: dict, mask=None, exemplar_mask=None,
               size_optional: bool = False) -> SynthesisResult:
    """Validate, run ``core(job)``, build the result, finish with flags and wall time.

    ``params`` are the method's own keyword arguments (checked against ``spec``).
    ``size_optional``: ``size=None`` means the exemplar's size (transfer passes
    its target's size).
    """
    t0 = time.perf_counter()
    job, was_2d = _validate(spec, exemplar, size, seed, tileable, channel_axis, progress,
                            allow_large, mask, exemplar_mask, params, size_optional)
    # The detectors' work on the exemplar alone (for a fill: on the image and its hole) runs
    # meanwhile, where the detectors split their work (synth.detect.split_work).
    ahead = detect.split_work(job.size, job.exemplar.shape, job.mask is not None)
    references = start_references(job.exemplar, job.size, tileable=job.tileable,
                                  exemplar_tileable=bool(job.params.get("exemplar_tileable", False)),
                                  mask=job.mask) if ahead else None
    out = _blend(job, core(job))
    if job.exemplar.shape[0] * job.exemplar.shape[1] == 1 and job.mask is None:
        warn(InputWarning(
            "exemplar", "the exemplar is 1x1 (a single pixel): the output is that colour repeated"))
    H, W = job.size
    resolved = {"size": [int(H), int(W)], "seed": seed_record(seed), "tileable": job.tileable}
    resolved.update(out.params)
    if "blend" in job.params:
        resolved.setdefault("blend", job.params["blend"])
    resolved["mask"] = job.mask is not None
    resolved["exemplar_mask"] = job.exemplar_mask is not None
    diagnostics = dict(out.diagnostics)
    if out.seam_cost is not None:
        diagnostics["seam_cost_total"] = float(out.seam_cost.sum(dtype=np.float64))
    diagnostics["clamped"] = dict(job.clamped)
    if job.period_size is not None:
        diagnostics["period_size"] = [int(v) for v in job.period_size]
    diagnostics["at_largest"] = at_largest(resolved, job.exemplar.shape)
    result = SynthesisResult(
        image=restore_layout(out.image, was_2d),
        source=out.source,
        method=out.method or spec.name,
        params=resolved,
        diagnostics=diagnostics,
        seam_cost=out.seam_cost,
    )
    result = finish(result, restore_layout(job.exemplar, was_2d), t0,
                    judged_source=out.judged_source, progress=job.progress, references=references)
    # The detectors read (H, W, C); the caller gets their own channel axis back.
    result.image = restore_layout(out.image, was_2d, channel_axis)
    return result
