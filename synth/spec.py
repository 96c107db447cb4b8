"""Per-method specifications: every method parameter described once.

A :class:`MethodSpec` lists a method's own parameters (:class:`Param`: kind,
default, range or choices, help text, command-line flag) and which shared
arguments it supports (tileable output, hole-filling ``mask``,
``exemplar_mask``). From it

* the method skeleton (:mod:`synth._method`) validates the arguments,
* ``texsynth synth`` builds its options, help text and defaults,
* :mod:`texsynth.sweep` takes its default and quick parameter sweeps.

Adding a parameter to a method is one :class:`Param` here plus its use in the
implementation (see the README's developer section).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from texcore.params import (ParameterError, check_bool, check_choice, check_float, check_int,
                            check_odd_window)

from .steps.blend import BLENDS
from .methods.graphcut.mincut import BACKENDS

__all__ = ["Param", "MethodSpec", "SPECS", "TRANSFER", "GRAPHCUT_TRANSFER", "spec_for", "PLACEMENTS"]

#: Placement strategies of graph cut.
PLACEMENTS = ("random", "entire", "subpatch")

_KINDS = ("int", "float", "bool", "choice", "odd", "int_or_pair", "object")


@dataclass(frozen=True)
class Param:
    """One method parameter.

    Attributes
    ----------
    name : str
        Keyword of the method's function.
    kind : {"int", "float", "bool", "choice", "odd", "int_or_pair", "object"}
        ``odd``: an odd int >= 1 (windows); ``int_or_pair``: an int or a
        (height, width) pair of ints (patch sizes); ``object``: a library-only
        value the method checks itself (``cli=False``).
    default : object
        The default; ``None`` means "derived from the data", described by
        ``default_text``.
    help : str
        One line for ``--help`` and the docs (without the default).
    low, high : number, optional
        The mathematical range (inclusive; ``low_open`` excludes ``low``).
        Values outside it are errors; values that are valid but larger than
        the data allows are clamped by the method, with a warning.
    choices : tuple of str
        For ``kind="choice"``.
    default_text : str, optional
        How help shows a ``None`` default.
    flag : str, optional
        Command-line flag; default ``--`` + the name with dashes.
    metavar : str, optional
        Placeholder in ``--help``.
    cli : bool
        Offered on the command line.

    Examples
    --------
    >>> p = Param("passes", "int", 2, "correction passes per level", low=0)
    >>> p.validate(3), p.cli_flag
    (3, '--passes')
    """

    name: str
    kind: str
    default: Any
    help: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple = ()
    default_text: str | None = None
    flag: str | None = None
    metavar: str | None = None
    cli: bool = True

    def __post_init__(self):
        if self.kind not in _KINDS:
            raise ValueError(f"unknown parameter kind {self.kind!r}")

    @property
    def cli_flag(self) -> str:
        if self.flag:
            return self.flag
        dashed = self.name.replace("_", "-")
        # A switch that is on by default is offered as its negation.
        return f"--no-{dashed}" if self.kind == "bool" and self.default is True else f"--{dashed}"

    @property
    def default_help(self) -> str:
        """The default as ``--help`` shows it."""
        if self.default is None:
            return self.default_text or "derived from the exemplar"
        if self.kind == "bool":
            return "on" if self.default else "off"
        return str(self.default)

    def validate(self, value):
        """``value`` checked against kind and range (``None`` where the default is None)."""
        if value is None and self.default is None:
            return None
        n = self.name
        if self.kind == "int":
            return check_int(value, n, low=self.low, high=self.high)
        if self.kind == "odd":
            return check_odd_window(value, n)
        if self.kind == "float":
            return check_float(value, n, low=self.low, high=self.high, low_open=self.low_open)
        if self.kind == "bool":
            return check_bool(value, n)
        if self.kind == "choice":
            return check_choice(value, n, self.choices)
        if self.kind == "object":
            return value
        # int_or_pair
        if isinstance(value, (tuple, list)) and len(value) == 2:
            return tuple(check_int(v, n, low=self.low) for v in value)
        try:
            return check_int(value, n, low=self.low)
        except ParameterError:
            raise ParameterError(
                n, f"{{{n}}} must be an int >= {self.low} or a (height, width) pair, got {value!r}"
            ) from None


@dataclass(frozen=True)
class MethodSpec:
    """What a method accepts, for validation, the CLI and the sweep.

    Attributes
    ----------
    name : str
        Method name (``result.method``, ``--method``).
    summary : str
        One line for ``--help``.
    params : tuple of Param
        The method's own parameters, in signature order.
    tileable, mask, exemplar_mask : bool
        Whether the shared arguments ``tileable`` (seamless output), ``mask``
        (hole filling) and ``exemplar_mask`` (pixels never copied) are supported.
    sweep : tuple of dict
        Parameter settings of the default sweep (:mod:`texsynth.sweep`).
    quick : tuple of dict
        Settings of the quick sweep.
    sweep_side : int
        Output side of the default sweep.
    function : str
        ``"module:name"`` of the method's public function (``synth.<name>``), imported
        on first use.
    seconds_per_pixel : float, optional
        Planning rate: wall seconds per output pixel on the project's 2-core machine
        (:mod:`texsynth.plan`); None for a method whose cost is not linear in the output.
    """

    name: str
    summary: str
    params: tuple
    function: str = ""
    seconds_per_pixel: float | None = None
    tileable: bool = True
    mask: bool = False
    exemplar_mask: bool = False
    sweep: tuple = ()
    quick: tuple = ()
    sweep_side: int = 128
    _by_name: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        self._by_name.update({p.name: p for p in self.params})

    def param(self, name: str) -> Param:
        return self._by_name[name]

    @property
    def function_name(self) -> str:
        """The public function's name (``synth.<function_name>``)."""
        return self.function.partition(":")[2]

    def arguments(self, values: dict) -> dict:
        """The method's own parameters picked from ``values`` (a function's ``locals()``),
        so a public function hands its keywords to the skeleton without listing them again."""
        return {p.name: values[p.name] for p in self.params}

    def defaults(self) -> dict:
        return {p.name: p.default for p in self.params}

    def validate(self, values: dict) -> dict:
        """Every parameter of ``values`` checked (unknown names are a TypeError)."""
        unknown = set(values) - set(self._by_name)
        if unknown:
            raise TypeError(f"{self.name} got unexpected parameter(s) {', '.join(sorted(unknown))}")
        return {p.name: p.validate(values.get(p.name, p.default)) for p in self.params}


_PERIOD = Param("period", "bool", True, "keep a regular exemplar's period (brick courses, tiles): "
                "copies only at translations of its autocorrelation lattice, when it has one")
#: The blend of the methods whose core does not blend itself (the skeleton does,
#: :func:`synth._method.run_method`).
_FILL_BLEND = Param("blend", "choice", "auto", "hide the step where copies meet by "
                    "gradient-domain blending (blended pixels get source -1); auto: hole fills only, "
                    "whose known pixels cannot move to meet the fill, unless of flat colours; "
                    "poisson: every output",
                    choices=BLENDS)

_EXEMPLAR_TILEABLE = Param("exemplar_tileable", "bool", False,
                           "the exemplar itself tiles, so windows or blocks may wrap around it")

_EXEMPLAR_GROUPS = Param("exemplar_groups", "object", None,
                         "which of several exemplars packed into one atlas each pixel belongs to; "
                         "placements are balanced across them (synth.compose.exemplars)", cli=False)

GRAPHCUT = MethodSpec(
    "graphcut", "graph-cut textures (Kwatra et al. 2003)",
    function="synth.methods.graphcut.core:graphcut", seconds_per_pixel=1.1e-5,
    params=(
        Param("patch", "int_or_pair", None, "fixed patch side in pixels", low=1, metavar="N",
              default_text="the whole exemplar at a translation, a third of its side claimed per "
              "patch; half the side for an exemplar under 160 px; a quarter of the short side "
              "within 64-96 (at most half) for hole filling, min(64, half the side) for seamless "
              "tiles and guides"),
        Param("overlap", "int", None, "overlap of neighbouring patches in pixels, < patch", low=0,
              metavar="N", default_text="a third of a fixed patch; half the claim for the whole exemplar"),
        Param("placement", "choice", "entire", "patch placement strategy", choices=PLACEMENTS),
        Param("k", "float", 0.1, "placement temperature, P ~ exp(-C/(k sigma^2))", low=0.0,
              low_open=True, metavar="K"),
        Param("refine", "int", 2, "refinement passes over the worst seams, stopping early when "
              "the seam cost stops falling", low=0, metavar="N"),
        Param("gradient_cost", "bool", False, "gradient-normalised seam cost, eq. 5 of the paper"),
        _PERIOD,
        Param("feather", "int", 0, "feather seams over N pixels (0: exact copies)", low=0, high=16,
              metavar="N"),
        Param("blend", "choice", "auto", "hide the low-frequency step along the cuts by "
              "gradient-domain blending (blended pixels get source -1; the detectors judge the image "
              "along the cut); "
              "auto: hole fills, and where the cut's seams would be flagged (soft content), "
              "never on flat colours",
              choices=BLENDS),
        Param("blend_scale", "float", 8.0, "pixels over which a seam's step is spread", low=0.0,
              low_open=True, metavar="PX"),
        Param("backend", "choice", "pymaxflow", "min-cut engine; networkx is the slow reference",
              choices=BACKENDS),
        Param("guide", "object", None, "a guide term added to the placement cost (guided synthesis "
              "and texture transfer, synth.methods.graphcut.guidance)", cli=False),
        _EXEMPLAR_GROUPS,
    ),
    sweep=({"patch": 32, "placement": "random"}, {"patch": 32, "placement": "entire"},
           {"patch": 48, "placement": "entire"}, {"patch": 32, "placement": "subpatch"},
           {"patch": 32, "placement": "entire", "k": 0.01}),
    quick=({"patch": 12, "placement": "random"},),
    mask=True, exemplar_mask=True,
)

QUILTING = MethodSpec(
    "quilting", "image quilting (Efros & Freeman 2001)",
    function="synth.methods.quilting.core:quilt", seconds_per_pixel=1.5e-5,
    params=(
        Param("block", "int", None, "block side in pixels", low=2, metavar="N",
              default_text="min(32, exemplar side); smaller on a small regular exemplar, so that "
              "every block can keep its period"),
        Param("overlap", "int", None, "overlap of neighbouring blocks in pixels, < block", low=1,
              metavar="N", default_text="block/6 but at least 1"),
        Param("tolerance", "float", 0.1, "blocks within (1+T) of the best overlap error are "
              "candidates", low=0.0, metavar="T"),
        _EXEMPLAR_TILEABLE,
        _FILL_BLEND,
        _EXEMPLAR_GROUPS,
        _PERIOD,
    ),
    mask=True, exemplar_mask=True,
    sweep=({"block": 16}, {"block": 24}, {"block": 32}),
    quick=({"block": 8},),
)

EFROS_LEUNG = MethodSpec(
    "efros-leung", "exact pixel synthesis (Efros & Leung 1999); slow, use small sizes",
    function="synth.methods.efros_leung.core:efros_leung",
    params=(
        Param("window", "odd", 11, "odd neighbourhood side in pixels", metavar="N"),
        Param("err_threshold", "float", 0.1, "candidates within (1+E) of the best match", low=0.0,
              metavar="E"),
        Param("max_err_threshold", "float", 0.3, "a pixel is filled only if its match error is "
              "below E", low=1e-6, metavar="E"),
        Param("sigma", "float", None, "standard deviation of the Gaussian window weight, pixels",
              low=0.0, low_open=True, metavar="S", default_text="window/6.4"),
        _EXEMPLAR_TILEABLE,
        _FILL_BLEND,
    ),
    mask=True, exemplar_mask=True,
    sweep=({"window": 7}, {"window": 11}),
    quick=({"window": 5},),
    sweep_side=48,
)

PIXEL_FAST = MethodSpec(
    "pixel-fast", "multiresolution k-coherence pixel synthesis (Lefebvre & Hoppe 2005)",
    function="synth.methods.pixel_fast.core:pixel_fast", seconds_per_pixel=1.3e-5,
    params=(
        Param("window", "odd", 7, "odd neighbourhood side in pixels", metavar="N"),
        Param("candidates", "int", 1, "k-coherence candidates per neighbour; 1 is plain coherence",
              low=1, metavar="K"),
        Param("levels", "int", None, "pyramid levels", low=1, metavar="L",
              default_text="as many as keep the coarsest exemplar level >= 12 px"),
        Param("passes", "int", 2, "correction passes per level", low=0, metavar="N"),
        Param("jitter", "float", 0.1, "share of coordinates jittered after each upsampling",
              low=0.0, high=1.0, metavar="J"),
        Param("kappa", "float", 1.0, "coherence bias of similarity-set candidates", low=0.0,
              metavar="X"),
        Param("pca_dims", "int", 24, "PCA dimensions of the neighbourhood space", low=1,
              metavar="N"),
        _FILL_BLEND,
        _EXEMPLAR_GROUPS,
        _PERIOD,
    ),
    mask=True, exemplar_mask=True,
    sweep=({"window": 5, "candidates": 1}, {"window": 5, "candidates": 4},
           {"window": 7, "candidates": 4}),
    quick=({"window": 5, "candidates": 1},),
)

TRANSFER = MethodSpec(
    "quilting-transfer", "texture transfer by quilting (Efros & Freeman 2001, section 3)",
    function="synth.methods.quilting.texture_transfer:transfer",
    params=(
        Param("block", "int", None, "block side of the first iteration", low=2, metavar="N",
              default_text="min(16, exemplar side)"),
        Param("overlap", "int", None, "overlap of neighbouring blocks, < block", low=1, metavar="N",
              default_text="block/6 but at least 1"),
        Param("alpha", "float", None, "weight of the overlap error against the correspondence",
              low=0.0, high=1.0, metavar="A",
              default_text="0.1; with N iterations the paper's schedule 0.8 i/(N-1) + 0.1"),
        Param("iterations", "int", 1, "passes, each with blocks a third smaller", low=1, high=16,
              metavar="N"),
        Param("tolerance", "float", 0.1, "candidate tolerance, as in quilting", low=0.0,
              metavar="T"),
        Param("reuse", "float", 0.01, "cost of each earlier use of a block, in units of the exemplar's "
              "luminance variance: a flat part of the guide takes varied blocks, not one repeated (0: "
              "the paper's)", low=0.0, metavar="R"),
        _EXEMPLAR_TILEABLE,
        Param("match_luminance", "bool", True, "remap the target's luminance to the exemplar's"),
    ),
    tileable=False,
)

GRAPHCUT_TRANSFER = MethodSpec(
    "graphcut-transfer", "texture transfer by graph cut (the correspondence term in the placement cost)",
    function="synth.methods.graphcut.guidance:graphcut_transfer",
    params=(
        Param("patch", "int", None, "patch side", low=1, metavar="N", default_text="min(16, exemplar side)",
              flag="--block"),
        Param("overlap", "int", None, "overlap of neighbouring patches, < patch", low=0, metavar="N",
              default_text="a third of the patch"),
        Param("alpha", "float", 0.5, "weight of the overlap error against the correspondence",
              low=0.0, high=1.0, metavar="A"),
        TRANSFER.param("match_luminance"),
        Param("reuse", "float", 1.0, "each earlier use of a block divides its odds in the placement's "
              "draw by e^R: a flat part of the guide takes varied blocks, not one repeated (0: off)",
              low=0.0, metavar="R"),
    ),
    tileable=False,
)

#: The synthesis methods of :func:`synth.synthesize` and ``texsynth synth``, by name: adding a
#: method is its spec here plus its package under ``synth/methods/`` (``synth.METHODS``, the
#: command line's choices, the sweep, the run plan and the charts read this).
SPECS = {s.name: s for s in (EFROS_LEUNG, PIXEL_FAST, QUILTING, GRAPHCUT)}


def spec_for(method: str) -> MethodSpec:
    """The specification of ``method`` (a name of :data:`SPECS`, ``"quilting-transfer"`` or
    ``"graphcut-transfer"``).

    >>> spec_for("graphcut").param("k").default
    0.1
    """
    for spec in (TRANSFER, GRAPHCUT_TRANSFER):
        if method == spec.name:
            return spec
    try:
        return SPECS[method]
    except KeyError:
        raise ParameterError("method", f"unknown {{method}} {method!r}; choose one of "
                             f"{', '.join(SPECS)}") from None
