"""Material sets and several exemplars on the command line (``texsynth synth``).

``texsynth synth albedo.png --with normal=n.png --with height=h.png -o out.png``
writes ``out.png``, ``out-normal.png`` and ``out-height.png``: one provenance
for the whole set (:func:`synth.compose.material.synthesize_material`). Several INPUTs
draw one output from all of them (:func:`synth.compose.exemplars.synthesize_exemplars`).
Everything is checked before any work starts, and the set is written all or
nothing.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .clitools import UsageError, check_output_arg, parse_wh, read_image_arg
from .io import ImageFileError, write_image

__all__ = [
    "PRIMARY",
    "MaterialInputs",
    "add_material_options",
    "material_inputs",
    "parse_assignments",
    "read_exemplars",
    "write_image_set",
]

#: Name of the exemplar itself among the maps (for ``--weight``).
PRIMARY = "color"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def add_material_options(parser) -> None:
    """``--with NAME=PATH``, ``--weight NAME=W``, ``--normal-maps``."""
    g = parser.add_argument_group(
        "material sets",
        "Maps aligned with INPUT pixel for pixel (normal, height, roughness ...) follow the colour's "
        "provenance exactly; each is written next to -o with its name as a suffix (out-NAME.png), at its "
        "own bit depth.",
    )
    g.add_argument("--with", dest="with_maps", action="append", default=None, metavar="NAME=PATH",
                   help="another map of the material, same size as INPUT; repeatable (default: none)")
    g.add_argument("--weight", dest="weights", action="append", default=None, metavar="NAME=W",
                   help=f"weight of a map in matching and cuts, W >= 0; the exemplar is '{PRIMARY}'; "
                        "repeatable "
                        f"(default: {PRIMARY}=1, every other map 0: colour alone)")
    g.add_argument("--normal-maps", default=None, metavar="NAME[,NAME]",
                   help="maps holding tangent-space normals RGB=(n+1)/2, renormalised where blended "
                        "(default: every map whose name contains 'normal')")


def parse_assignments(items, option: str) -> list[tuple[str, str]]:
    """``NAME=VALUE`` strings -> pairs; one clear error for a malformed item."""
    out = []
    for item in items or ():
        name, sep, value = str(item).partition("=")
        name = name.strip()
        if not sep or not name or not value:
            raise UsageError(f"{option} must look like NAME=VALUE, e.g. {option} normal=normal.png; "
                             f"got {item!r}")
        out.append((name, value))
    return out


def read_exemplars(paths) -> tuple[list[np.ndarray], list[int]]:
    """Read every INPUT; several must share their channel count."""
    imgs, depths = [], []
    for p in paths:
        img, depth = read_image_arg(p)
        imgs.append(img)
        depths.append(depth)
    chans = [1 if i.ndim == 2 else i.shape[2] for i in imgs]
    if len(set(chans)) > 1:
        listing = ", ".join(f"{p}: {c}" for p, c in zip(paths, chans))
        raise UsageError(f"the exemplars must have the same number of channels ({listing})")
    return imgs, depths


@dataclass
class MaterialInputs:
    """The parsed material options: extra maps, weights, outputs."""

    exemplar: np.ndarray
    depth: int
    extra: dict = field(default_factory=dict)     # name -> (path, image, depth)
    weights: dict = field(default_factory=dict)
    normal_maps: list | None = None

    def input_paths(self) -> list[str]:
        return [p for p, _, _ in self.extra.values()]

    def output_paths(self, out: Path) -> list[Path]:
        return [out] + [out.with_name(f"{out.stem}-{n}{out.suffix}") for n in self.extra]

    def check_outputs(self, out: Path, inputs) -> list[Path]:
        """Every output of the set, checked like -o (never an input, writable, right format)."""
        paths = self.output_paths(out)
        for name, path in zip(self.extra, paths[1:]):
            _, img, depth = self.extra[name]
            check_output_arg(str(path), inputs=inputs, channels=1 if img.ndim == 2 else img.shape[2],
                             bit_depth=depth, depth_source=f"the 16 bits of the {name} map")
        return paths

    def normal_names(self) -> list[str]:
        """The maps read as normal maps: ``--normal-maps``, else every name with "normal" in it."""
        names = [PRIMARY, *self.extra]
        return self.normal_maps if self.normal_maps is not None else [n for n in names if "normal" in n.lower()]

    def resize(self, shape) -> None:
        """Every map resized to ``shape`` (``--in-size``), normal maps renormalised."""
        normals = self.normal_names()
        self.exemplar = resize_map(self.exemplar, shape, normal=PRIMARY in normals)
        self.extra = {n: (p, resize_map(img, shape, normal=n in normals), d) for n, (p, img, d) in self.extra.items()}

    def depths(self) -> list[int]:
        return [self.depth] + [d for _, _, d in self.extra.values()]

    def synthesize(self, size, *, method, **params):
        """Run the set; returns the stack's result and the maps in output order."""
        import synth

        maps = {PRIMARY: self.exemplar, **{n: img for n, (_, img, _) in self.extra.items()}}
        m = synth.synthesize_material(maps, size, method=method, weights=self.weights or None,
                                      primary=PRIMARY, normal_maps=self.normal_maps, **params)
        return m.result, [m.maps[n] for n in maps]

    def record(self, outputs) -> dict:
        if not self.extra:
            return {}
        from synth.compose.material import check_weights

        w = check_weights([PRIMARY, *self.extra], self.weights, PRIMARY)
        return {"material": {"maps": {n: str(o) for n, o in zip([PRIMARY, *self.extra], outputs)},
                             "weights": w}}


def material_inputs(args, exemplar: np.ndarray, depth: int) -> MaterialInputs:
    """Parse and check ``--with``/``--weight``/``--normal-maps`` before any work."""
    from synth.compose.material import check_weights

    mat = MaterialInputs(exemplar, depth)
    pairs = parse_assignments(args.with_maps, "--with")
    weights = parse_assignments(args.weights, "--weight")
    if (weights or args.normal_maps) and not pairs:
        raise UsageError("--weight and --normal-maps need the maps of a material set (--with NAME=PATH)")
    if not pairs:
        return mat
    if len(args.input) > 1:
        raise UsageError("--with (material sets) takes one exemplar; several INPUTs are not supported "
                         "with it")
    for name, path in pairs:
        if not _NAME.match(name):
            raise UsageError(f"--with name {name!r} must be letters, digits, '-', '_' or '.' (it becomes "
                             "a file-name suffix)")
        if name.lower() == PRIMARY or name in mat.extra:
            what = "the exemplar's own name" if name.lower() == PRIMARY else "given twice"
            raise UsageError(f"--with {name}: the name is {what}; every map needs its own name")
        img, d = read_image_arg(path, what=f"--with {name}:")
        if img.shape[:2] != exemplar.shape[:2]:
            raise UsageError(
                f"--with {name}: {path} is {img.shape[1]}x{img.shape[0]} but the exemplar is "
                f"{exemplar.shape[1]}x{exemplar.shape[0]}; every map of a material must have its size"
            )
        mat.extra[name] = (path, img, d)
    parsed = {}
    for name, text in weights:
        if name in parsed:
            raise UsageError(f"--weight {name} is given twice")
        try:
            parsed[name] = float(text)
        except ValueError:
            raise UsageError(f"--weight {name}={text}: the weight must be a number") from None
    names = [PRIMARY, *mat.extra]
    try:
        check_weights(names, parsed or None, PRIMARY)
    except ValueError as exc:
        raise UsageError(f"--weight: {exc}") from None
    mat.weights = parsed
    if args.normal_maps:
        mat.normal_maps = [n.strip() for n in args.normal_maps.split(",") if n.strip()]
        for n in mat.normal_maps:
            if n not in mat.extra and n != PRIMARY:
                raise UsageError(f"--normal-maps {n}: no such map (maps: {', '.join(names)})")
    for n in mat.normal_names():
        img = exemplar if n == PRIMARY else mat.extra[n][1]
        if img.ndim != 3 or img.shape[2] < 3:
            raise UsageError(f"normal map {n} must be RGB (RGB = (n + 1) / 2), it has "
                             f"{1 if img.ndim == 2 else img.shape[2]} channel(s)")
    return mat


def in_size_shape(text: str, shape, option: str = "--in-size") -> tuple[int, int]:
    """``--in-size``: ``WxH``, or a single ``N`` for the longer side of ``shape`` (aspect kept)."""
    if re.fullmatch(r"\s*\d+\s*", str(text)):
        n = int(text)
        if n < 1:
            raise UsageError(f"{option} must be at least 1, got {text!r}")
        h, w = shape
        scale = n / max(h, w)
        return max(1, round(h * scale)), max(1, round(w * scale))
    return parse_wh(text, option=option)


def add_in_size_option(parser, resized: str = "the exemplar") -> None:
    """``--in-size``, the peer's option, for every command that reads an exemplar: ``resized`` names what
    it resizes."""
    parser.add_argument("--in-size", metavar="WxH", default=None,
                        help=f"resize {resized} first: WIDTHxHEIGHT, or a single N for its longer side, aspect "
                             "kept; texture elements shrink with it, and every method runs faster from a "
                             "smaller exemplar (default: as read)")


def sized_exemplar(img: np.ndarray, args) -> tuple[np.ndarray, tuple[int, int] | None]:
    """The exemplar as ``--in-size`` asks, and the shape its aligned maps take (None: as read, with the
    line of :func:`large_exemplar_line` when it is that large)."""
    if args.in_size is None:
        from .clitools import warn

        warn(large_exemplar_line(img.shape), quiet=args.quiet)
        return img, None
    shape = in_size_shape(args.in_size, img.shape[:2])
    return resize_map(img, shape), shape


#: An exemplar whose longer side is over this many pixels gets a line naming --in-size.
LARGE_EXEMPLAR = 2048


def large_exemplar_line(shape) -> str | None:
    """The warning for an exemplar of a phone photo's size (None under :data:`LARGE_EXEMPLAR`): a
    4000x3000 one to 2048 took graph cut 105 s, quilting 201 s, a corner set 124 s; from 1024 px graph
    cut 12 s, quilting 35 s."""
    if max(shape[:2]) <= LARGE_EXEMPLAR:
        return None
    return (f"a {shape[1]}x{shape[0]} exemplar makes every method slow (each searches all of it): "
            "try --in-size 1024 (its elements shrink too) or a crop of it")


def resize_map(img: np.ndarray, shape, *, normal: bool = False) -> np.ndarray:
    """An exemplar-aligned image resized to ``shape`` (:func:`texcore.resample.resize`); a normal
    map's vectors are then renormalised."""
    from synth.compose.material import renormalize_normals
    from texcore.resample import resize

    h, w = (int(v) for v in shape)
    if img.shape[:2] == (h, w):
        return img
    out = resize(img, h, w)
    return renormalize_normals(out) if normal else out


def write_image_set(items, *, inputs=()) -> list[Path]:
    """Write several images all or nothing.

    Each is first written (atomically) to a hidden temporary file in its target
    folder; only when all of them succeeded are they renamed into place, so a
    failure or an interrupt leaves no partial set (and no temporary file).
    """
    temps = []
    try:
        for path, image, depth in items:
            path = check_output_arg(str(path), inputs=inputs)
            tmp = path.with_name(f".{path.stem}.{os.getpid()}.part{path.suffix}")
            try:
                write_image(tmp, image, bit_depth=depth)
            except ImageFileError as exc:
                raise UsageError(str(exc).replace(str(tmp), str(path))) from None
            temps.append((tmp, path))
        for tmp, path in temps:
            os.replace(tmp, path)
        temps = []
    finally:
        for tmp, _ in temps:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
    return [Path(p) for p, _, _ in items]
