"""``texsynth wang``: Wang / corner tile sets from an exemplar, and surfaces of any size composed from them.

``texsynth wang EXEMPLAR -o DIR`` writes the set: one PNG per tile
(``tile_KK.png``), ``atlas.png`` (tile k at row k // colors**2, column
k % colors**2), ``provenance.npz`` (each tile's exemplar coordinates) and
``wang.json`` naming each tile's edge or corner colours. ``--with NAME=PATH``
cuts aligned maps into the same tiles (``tile_KK-NAME.png``,
``atlas-NAME.png``). ``texsynth wang DIR --compose 8192x8192 -o floor.png``
composes a region of the hashed plane from a saved set (or, given an exemplar,
from a set built in memory), band by band in the file's own 8 or 16 bits.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ..clitools import UsageError, add_common, check_output_arg, output_folder, parse_wh, read_image_arg, warn
from ..material_set import add_in_size_option, resize_map, sized_exemplar

#: Format tag of ``wang.json``.
FORMAT = "texsynth-wang/1"
SET_FILE = "wang.json"


def register(subparsers) -> None:
    from synth.compose.wang import COLORS, MAX_COLORS, TILE

    p = subparsers.add_parser(
        "wang",
        help="build a Wang (edge) or corner tile set from an exemplar, or compose a surface of any size from one",
        description=(
            "Build a complete tile set from EXEMPLAR: edge tiles (Cohen et al. 2003: every N/E/S/W colouring) "
            "or corner tiles (Lagae & Dutre 2006: every corner colouring, which also match at the corners), "
            "colors**4 tiles, each cut from exemplar sources by graph-cut or quilting seams so that tiles "
            "whose shared edge (corner) colours agree meet seamlessly; every pixel is an exemplar pixel. "
            "Writes DIR/tile_KK.png, DIR/atlas.png, DIR/provenance.npz and DIR/wang.json (each tile's "
            "colours, atlas cell, seam cost, sources). With --compose WxH, writes instead the image of a "
            "region of the plane tiled by a hash of the tile coordinates (any tile computable on its own, "
            "as engines do): INPUT is then a set folder written before, or an exemplar whose set is built "
            "in memory. Check a set with 'texsynth tiling --wang DIR'."
        ),
    )
    p.add_argument("input", metavar="INPUT", help="exemplar image, or (with --compose) a folder written by "
                                                  "'texsynth wang'")
    add_common(p, output_help="output folder of the set (created if missing); with --compose, the output "
                              "image (.png, .tif; maps of --with are written next to it as OUT-NAME.png) "
                              "(required)")
    p.add_argument("--tile", type=int, default=TILE, metavar="PX",
                   help="tile side in pixels, a multiple of 4, at least 16; the exemplar needs 1.5 x tile + 2 "
                        "pixels per side (default: %(default)s)")
    p.add_argument("--colors", type=int, default=None, metavar="N",
                   help=f"colours per edge (corner), 2 to {MAX_COLORS}; the set has N**4 tiles (2: 16 tiles, "
                        f"whose grid shows on most exemplars shrunk) (default: {COLORS}, or 2 where the "
                        "exemplar holds too few source windows for them)")
    p.add_argument("--kind", choices=("edge", "corner"), default="corner",
                   help="coloured edges (Wang tiles) or coloured corners, which have no corner artefact "
                        "(default: %(default)s)")
    p.add_argument("--method", choices=("graphcut", "quilting"), default="graphcut",
                   help="seams inside each tile: alpha-expansion graph cuts or minimum error boundary cuts "
                        "(faster) (default: %(default)s)")
    p.add_argument("--no-period", dest="period", action="store_false",
                   help="switch off: keep a regular exemplar's period (brick courses, blocks): every source "
                        "at a translation of its autocorrelation lattice, when it has one that the tile "
                        "holds (default: on)")
    add_in_size_option(p, "the exemplar (and its --with maps)")
    p.add_argument("--with", dest="with_maps", action="append", default=None, metavar="NAME=PATH",
                   help="another map of the material (normal, height ...), the exemplar's size, cut into the "
                        "same tiles; repeatable (default: none)")
    p.add_argument("--compose", default=None, metavar="WxH",
                   help="write a WxH region of the tiled plane to -o instead of the set (default: off)")
    p.add_argument("--origin", default="0,0", metavar="X,Y",
                   help="with --compose: plane pixel of the region's top-left corner (default: %(default)s)")
    p.add_argument("--layout-seed", type=int, default=None, metavar="N",
                   help="with --compose: seed of the tile layout (default: --seed)")
    p.add_argument("--allow-large", action="store_true",
                   help="skip the free-memory check for huge --compose outputs (default: off)")
    p.set_defaults(run=run)


def _xy(text: str, option: str) -> tuple[int, int]:
    try:
        x, y = (int(v) for v in str(text).replace(" ", "").split(","))
    except ValueError:
        raise UsageError(f"{option} must be two integers X,Y, e.g. 0,0; got {text!r}") from None
    return y, x


def _quantise(images: np.ndarray, depth: int) -> np.ndarray:
    """Float tiles -> the file's integers in the file's channel order (BGR), once."""
    from ..io import _to_file_layout

    return np.stack([_to_file_layout(im, depth) for im in images])


# -- reading and writing sets ------------------------------------------------------------------


def _tile_name(k: int, n: int, suffix: str = "") -> str:
    return f"tile_{k:0{len(str(n - 1))}d}{suffix}.png"


def load_set(folder) -> tuple[dict, np.ndarray, dict, int]:
    """A set written by ``texsynth wang``: meta, tiles (K, T, T[, C]) float32, {name: (tiles, bit depth)}
    for its material maps, and the tiles' bit depth."""
    from mapping.wang import tile_codes

    from ..clitools import read_image_arg

    d = Path(folder)
    meta_path = d / SET_FILE
    if not d.is_dir():
        raise UsageError(f"tile set {d} is not a folder (write one with 'texsynth wang EXEMPLAR -o DIR')")
    if not meta_path.is_file():
        raise UsageError(f"tile set {d} has no {SET_FILE} (write one with 'texsynth wang EXEMPLAR -o DIR')")
    try:
        meta = json.loads(meta_path.read_text())
        kind, colors, T = meta["kind"], int(meta["colors"]), int(meta["tile"])
        entries = meta["tiles"]
    except (ValueError, KeyError, TypeError) as exc:
        raise UsageError(f"{meta_path} is not a tile-set description ({exc})") from None
    if meta.get("format") != FORMAT or kind not in ("edge", "corner") or len(entries) != colors ** 4:
        raise UsageError(f"{meta_path} is not a complete {FORMAT} tile set")
    codes = tile_codes(colors)

    def read_all(key):
        imgs, depth = [], 8
        for k, e in enumerate(entries):
            slots = e.get("colors", {})
            if [slots.get(s) for s in meta["slots"]] != codes[k].tolist():
                raise UsageError(f"{meta_path}: tile {k} has colours {slots}, expected {codes[k].tolist()}")
            img, depth = read_image_arg(str(d / e[key]), what=f"tile {k}:")
            if img.shape[:2] != (T, T):
                raise UsageError(f"{d / e[key]} is {img.shape[1]}x{img.shape[0]}, the set's tiles are {T}x{T}")
            imgs.append(img)
        if len({im.shape for im in imgs}) != 1:
            raise UsageError(f"the tiles of {d} do not all have the same channels")
        return np.stack(imgs), depth

    tiles, depth = read_all("file")
    maps = {name: read_all(f"file-{name}") for name in meta.get("materials", {})}
    return meta, tiles, maps, depth


def _write_set(args, ts, ex_depth, extra, out_dir, joins: dict, surface: dict) -> list[str]:
    from ..io import atomic_write_bytes, atomic_write_text, write_image

    K = len(ts.tiles)
    per_row = ts.colors ** 2
    names = [_tile_name(k, K) for k in range(K)]
    writes = [*names, "atlas.png", "provenance.npz", SET_FILE]
    for name in extra:
        writes += [_tile_name(k, K, f"-{name}") for k in range(K)] + [f"atlas-{name}.png"]
    with output_folder(out_dir, inputs=[args.input, *(p for p, _, _ in extra.values())], writes=writes) as out:
        entries = []
        stacks = {"": (ts.images(), ex_depth)}
        for name, (_, img, depth) in extra.items():
            tiles = ts.apply(img)
            stacks[f"-{name}"] = (tiles, depth)
        for suffix, (tiles, depth) in stacks.items():
            for k in range(K):
                write_image(out / _tile_name(k, K, suffix), tiles[k], bit_depth=depth)
            rows = K // per_row
            atlas = tiles.reshape(rows, per_row, *tiles.shape[1:])
            atlas = np.moveaxis(atlas, 2, 1).reshape(rows * ts.tile, per_row * ts.tile, *tiles.shape[3:])
            write_image(out / f"atlas{suffix}.png", atlas, bit_depth=depth)
        import io

        buf = io.BytesIO()
        np.savez_compressed(buf, source=ts.sources(), codes=ts.codes)
        atomic_write_bytes(out / "provenance.npz", buf.getvalue())
        for k, t in enumerate(ts.tiles):
            e = {"index": k, "file": names[k], "colors": t.diagnostics["colors"],
                 "atlas": [k // per_row, k % per_row], "seam_cost": t.diagnostics["seam_cost"],
                 "sources": t.diagnostics["sources"], "blended": 0}
            for name in extra:
                e[f"file-{name}"] = _tile_name(k, K, f"-{name}")
            entries.append(e)
        meta = {"format": FORMAT, "kind": ts.kind, "colors": ts.colors, "tile": ts.tile, "method": ts.method,
                "period": ts.params["period"], "seed": args.seed, "exemplar": str(args.input),
                "slots": list(_slots(ts.kind)), "atlas": "atlas.png", "bit_depth": ex_depth, "tiles": entries,
                "materials": {n: {"atlas": f"atlas-{n}.png", "map": p} for n, (p, _, _) in extra.items()},
                "layout": "mapping.wang: colours hashed per edge (edge) or lattice corner (corner); tile k has "
                          "the base-colors digits of k as its colours, most significant first",
                "elapsed_s": ts.elapsed, "diagnostics": ts.diagnostics, "joins": joins, "surface": surface}
        atomic_write_text(out / SET_FILE, json.dumps(meta, indent=2, sort_keys=True) + "\n")
    return writes


def judge_joins(ts) -> dict:
    """Every legal join of a built set scored by :func:`mapping.wang.check_set` (the wrap rule of
    ``texsynth tiling``), summarised for ``wang.json``."""
    from mapping.wang import check_set

    chk = check_set(ts.images(), ts.kind, ts.colors)
    bad = sorted((p for p in chk["pairs"] if not p["ok"]), key=lambda p: -p["worst_z"])
    return {"count": chk["count"], "with_seam": len(bad), "worst_z": chk["worst_z"], "colors": ts.colors,
            "worst": [{"direction": p["direction"], "a": p["a"], "b": p["b"], "worst_z": p["worst_z"]}
                      for p in bad[:10]],
            "rule": "mapping.wang.check_set", "thresholds": chk["thresholds"]}


#: Largest side of the sample of the tiled plane whose cuts :func:`judge_surface` scores (eight tiles).
SURFACE_SIDE = 1024


def judge_surface(ts, exemplar) -> dict:
    """The cuts inside the tiles, which the joins' check does not see (flat cells cut straight along the
    forced bands, a soft material's copies meeting in steps): Kwatra's seam cost per seam edge of a
    sample of the tiled plane (eight tiles a side, at most :data:`SURFACE_SIDE`) over the exemplar's own
    steps (:func:`synth.metrics.seam_visibility`), against the detectors' ``seams`` threshold."""
    from mapping.wang import compose
    from synth.detect import MIN_SEAM_EDGES, THRESHOLDS
    from synth.metrics import seam_visibility

    side = min(SURFACE_SIDE, 8 * ts.tile)
    sv = seam_visibility(compose(ts.sources(), ts.kind, ts.colors, (side, side)), exemplar)
    # As the detectors: under two 8-bit levels of contrast no seam can be seen.
    seen = bool(np.asarray(exemplar).std() >= 2 / 255 and sv["seam_edges"] >= MIN_SEAM_EDGES)
    return {"side": side, "seam_ratio": sv["ratio"], "seam_edges": sv["seam_edges"],
            "with_seams": bool(seen and sv["ratio"] > THRESHOLDS["seams"]), "threshold": THRESHOLDS["seams"],
            "rule": "synth.metrics.seam_visibility"}


def surface_warning(surface: dict | None) -> str | None:
    """One warning line when the cuts inside a set's tiles show (:func:`judge_surface`)."""
    if not surface or not surface.get("with_seams"):
        return None
    return "cuts inside the tiles show (seams): try another --method or --tile"


def joins_warning(joins: dict | None) -> str | None:
    """One warning line when some joins of a set (:func:`judge_joins`) show a seam."""
    if not joins or not joins.get("with_seam"):
        return None
    return (f"{joins['with_seam']} of {joins['count']} tile joins show a seam (seams): try a smaller --tile"
            + (" or --colors 2" if joins.get("colors", 2) > 2 else ""))


def _slots(kind):
    return ("n", "e", "s", "w") if kind == "edge" else ("nw", "ne", "se", "sw")


def _material_maps(args, exemplar) -> dict:
    from ..material_set import PRIMARY, _NAME, parse_assignments

    extra = {}
    for name, path in parse_assignments(args.with_maps, "--with"):
        if not _NAME.match(name):
            raise UsageError(f"--with name {name!r} must be letters, digits, '-', '_' or '.' (it becomes "
                             "a file-name suffix)")
        if name.lower() == PRIMARY or name in extra:
            raise UsageError(f"--with {name}: every map needs its own name, other than '{PRIMARY}'")
        img, depth = read_image_arg(path, what=f"--with {name}:")
        if img.shape[:2] != exemplar.shape[:2]:
            raise UsageError(f"--with {name}: {path} is {img.shape[1]}x{img.shape[0]} but the exemplar is "
                             f"{exemplar.shape[1]}x{exemplar.shape[0]}; every map of a material must have its size")
        extra[name] = (path, img, depth)
    return extra


def _compose_to_file(path: Path, tiles_q: np.ndarray, kind, colors, size, origin, seed, depth) -> None:
    import cv2

    from mapping.wang import compose

    from ..io import atomic_write_bytes

    h, w = size
    out = np.empty((h, w, *tiles_q.shape[3:]), tiles_q.dtype)
    compose(tiles_q, kind, colors, (h, w), origin=origin, seed=seed, out=out)
    ok, buf = cv2.imencode(path.suffix.lower(), out)
    del out
    if not ok:
        raise UsageError(f"{path}: could not encode the image as {path.suffix}")
    atomic_write_bytes(path, buf.tobytes())


def run(args: argparse.Namespace) -> int:
    import synth
    from texcore.memory import check_memory

    if args.colors is not None and args.colors < 2:
        raise UsageError(f"--colors must be at least 2 (one colour is a single repeated tile: use "
                         f"'texsynth synth --tileable'), got {args.colors}")
    src = Path(args.input)
    from_set = src.is_dir()
    if from_set and args.compose is None:
        raise UsageError(f"INPUT {src} is a folder: composing from a saved set needs --compose WxH")
    if from_set and args.with_maps:
        raise UsageError("--with cuts maps while building a set; a saved set brings its own maps")
    if from_set and args.in_size:
        raise UsageError("--in-size resizes the exemplar while building a set; a saved set's tiles have their size")
    size = parse_wh(args.compose, option="--compose") if args.compose is not None else None
    origin = _xy(args.origin, "--origin")
    from ..io import WRITABLE_EXTENSIONS

    if size is None and Path(args.output).suffix.lower() in WRITABLE_EXTENSIONS:
        raise UsageError(f"-o {args.output} names an image, but a tile set is a folder: give a folder name, "
                         "or add --compose WxH to write a surface")
    if size is None and Path(args.output).exists() and not Path(args.output).is_dir():
        raise UsageError(f"output {args.output} exists and is not a folder (the set is a folder of tiles)")
    if size is not None:
        out = check_output_arg(args.output, inputs=[args.input],
                               extensions=(".png", ".tif", ".tiff", ".bmp", ".jpg", ".jpeg"))
    if from_set:
        meta, tiles, maps, depth = load_set(src)
        kind, colors = meta["kind"], int(meta["colors"])
        # Sets written before the joins or the cuts were judged: no line.
        for line in (joins_warning(meta.get("joins")), surface_warning(meta.get("surface"))):
            warn(line, quiet=args.quiet)
        stacks = {"": (tiles, depth), **{f"-{n}": td for n, td in maps.items()}}
    else:
        exemplar, depth = read_image_arg(args.input, what="exemplar")
        extra = _material_maps(args, exemplar)
        exemplar, shape = sized_exemplar(exemplar, args)
        if shape is not None:
            extra = {n: (path, resize_map(img, shape, normal="normal" in n.lower()), d)
                     for n, (path, img, d) in extra.items()}
        ts = synth.wang_tiles(exemplar, tile=args.tile, colors=args.colors, kind=args.kind, method=args.method,
                              period=args.period, seed=args.seed, progress=not args.quiet)
        joins, surface = judge_joins(ts), judge_surface(ts, exemplar)
        if size is None:
            _write_set(args, ts, depth, extra, args.output, joins, surface)
            if not args.quiet:
                print(f"wrote {len(ts.tiles)} {ts.kind} tiles of {ts.tile} px to {args.output} "
                      f"({ts.elapsed:.1f} s; check with 'texsynth tiling --wang {args.output}')", file=sys.stderr)
        for line in (joins_warning(joins), surface_warning(surface)):
            warn(line, quiet=args.quiet)
        if size is None:
            return 0
        kind, colors = ts.kind, ts.colors
        stacks = {"": (ts.images(), depth), **{f"-{n}": (ts.apply(img), d) for n, (_, img, d) in extra.items()}}
    h, w = size
    seed = args.seed if args.layout_seed is None else args.layout_seed
    first = stacks[""][0]
    chans = 1 if first.ndim == 3 else first.shape[3]
    check_memory(h * w * max(chans, 3) * 2 * 2, what=f"a {w}x{h} composed surface", cause="compose",
                 allow_large=args.allow_large, values={"compose": args.compose})
    paths = []
    for suffix, (tiles, d) in stacks.items():
        p = out if not suffix else out.with_name(f"{out.stem}{suffix}{out.suffix}")
        check_output_arg(str(p), inputs=[args.input], bit_depth=d, depth_source="the set's 16 bits")
        paths.append((p, tiles, d))
    for p, tiles, d in paths:
        if tiles.dtype != np.uint8 and tiles.dtype != np.uint16:
            tiles = _quantise(tiles, d)
        _compose_to_file(p, tiles, kind, colors, (h, w), origin, seed, d)
    if not args.quiet:
        print(f"wrote {out} ({w}x{h}, {kind} tiles, layout seed {seed})", file=sys.stderr)
    return 0
