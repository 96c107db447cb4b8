"""Batch synthesis: many ``texsynth synth`` jobs from a folder or a manifest, resumable, on Dask.

Each job runs exactly as ``texsynth synth`` would (the same command line, in
the worker), so its bytes do not depend on the worker count or the scheduler.
Workers get the input bytes from the client and send the output bytes back:
they need the same texsynth installed, not the client's files. The client
writes each job's folder atomically and skips, on a rerun, every job whose
folder holds the same key (a hash of its input bytes and resolved parameters).
Dask is imported only when a cluster is used.

Examples
--------
>>> from texsynth.bundled import sample_dir
>>> jobs = discover_jobs(sample_dir(), method="quilting", size=48)
>>> [(j.name, [m for m, _ in j.maps]) for j in jobs]
[('brick', []), ('grass', []), ('gravel', []), ('pebbles', []), ('material', ['height', 'normal'])]
>>> records = run_batch(jobs[:1], "/tmp/texsynth-batch-doc", workers=0)   # doctest: +SKIP
"""
from __future__ import annotations

import contextlib
import csv
import difflib
import hashlib
import io as _stdio
import json
import os
import re
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

__all__ = [
    "MAP_SUFFIXES", "COLOUR_SUFFIXES", "BatchJob", "ManifestError", "discover_jobs", "read_manifest",
    "load_jobs", "run_batch", "run_job", "local_cluster", "write_summary", "stored_record", "check_out_dir",
]

#: Map file suffixes (``stem_SUFFIX``, case-insensitive) -> the map's name in the set.
MAP_SUFFIXES = {"normal": "normal", "nrm": "normal", "height": "height", "disp": "height",
                "roughness": "roughness", "gloss": "gloss", "spec": "specular", "ao": "ao",
                "metallic": "metallic"}
#: Suffixes of the colour map (the exemplar); a stem without a suffix is colour too.
COLOUR_SUFFIXES = ("color", "colour", "albedo", "basecolor", "diffuse")
IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
#: Keys of a manifest row besides the method options of the specs.
ROW_KEYS = ("name", "input", "maps", "method", "size", "in_size", "tileable", "seed", "variants", "weights",
            "normal_maps", "alpha_as_data", "allow_large")
#: Keys the top of a manifest may set for every row.
DEFAULT_KEYS = tuple(k for k in ROW_KEYS if k not in ("name", "input", "maps"))
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_SUFFIX = re.compile(r"^(?P<base>.*?)[_\-. ]?(?P<suffix>" + "|".join(
    sorted([*MAP_SUFFIXES, *COLOUR_SUFFIXES], key=len, reverse=True)) + r")$", re.IGNORECASE)
#: Bumped when the meaning of a key changes, so old outputs are redone.
KEY_VERSION = 1
_TMP_PREFIX = ".texsynth-tmp-"
_OLD_PREFIX = ".texsynth-old-"
SUMMARY_FILES = ("batch.json", "batch.csv", "index.html")


class ManifestError(ValueError):
    """A bad manifest, folder or job option: one line naming the row; nothing is run."""


@dataclass(frozen=True)
class BatchJob:
    """One ``texsynth synth`` run of a batch.

    ``size`` is (height, width), resolved (twice the exemplar when not given);
    ``params`` are method options as (name, value) pairs; ``digests`` the
    SHA-256 of each input file (exemplars, then maps) when known.
    """

    name: str
    inputs: tuple
    maps: tuple = ()
    method: str = "graphcut"
    size: tuple | None = None
    in_size: str | None = None
    tileable: bool = False
    seed: int = 0
    params: tuple = ()
    weights: tuple = ()
    normal_maps: tuple | None = None
    alpha_as_data: bool = False
    allow_large: bool = False
    row: str = ""
    digests: tuple = field(default=(), compare=False)
    input_error: str | None = field(default=None, compare=False)

    @property
    def files(self) -> list[str]:
        """Every input file: exemplars, then maps."""
        return [*self.inputs, *(p for _, p in self.maps)]

    def options(self) -> list[str]:
        """The ``texsynth synth`` options of this job (everything but INPUT, -o, --diagnostics)."""
        import synth

        argv = ["--method", self.method, "--seed", str(self.seed)]
        if self.size is not None:
            argv += ["--size", f"{self.size[1]}x{self.size[0]}"]
        if self.in_size is not None:
            argv += ["--in-size", self.in_size]
        if self.tileable:
            argv.append("--tileable")
        if self.alpha_as_data:
            argv.append("--alpha-as-data")
        if self.allow_large:
            argv.append("--allow-large")
        spec = synth.SPECS[self.method]
        for name, value in self.params:
            p = spec.param(name)
            if p.kind == "bool":
                if value != p.default:
                    argv.append(p.cli_flag)
            else:
                argv += [p.cli_flag, repr(value) if isinstance(value, float) else str(value)]
        for name, w in self.weights:
            argv += ["--weight", f"{name}={w!r}"]
        if self.normal_maps is not None:
            argv += ["--normal-maps", ",".join(self.normal_maps)]
        return argv

    def synth_argv(self, inputs=None, maps=None, output=None) -> list[str]:
        """The ``texsynth synth`` command line of this job (arguments after ``texsynth``)."""
        inputs = [str(p) for p in (self.inputs if inputs is None else inputs)]
        maps = [str(p) for p in ([p for _, p in self.maps] if maps is None else maps)]
        argv = ["synth", *inputs, "-o", str(output or f"{self.name}.png")]
        for (name, _), path in zip(self.maps, maps):
            argv += ["--with", f"{name}={path}"]
        return argv + self.options()

    def key(self) -> str:
        """SHA-256 of the input bytes and the resolved parameters (not of paths or the name)."""
        payload = {"v": KEY_VERSION, "digests": list(self.digests), "maps": [m for m, _ in self.maps],
                   "options": self.options()}
        return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


# ---------------------------------------------------------------------------
# Jobs from a folder
# ---------------------------------------------------------------------------

def _split_suffix(stem: str) -> tuple[str, str | None]:
    """``brick_Normal`` -> ("brick", "normal"); ``brick_color`` -> ("brick", None); ``brick`` -> ("brick", None)."""
    m = _SUFFIX.match(stem)
    if not m or (m.group("base") and stem[len(m.group("base"))] not in "_-. "):
        return stem, None
    suffix = m.group("suffix").lower()
    return m.group("base"), MAP_SUFFIXES.get(suffix)


def _safe_name(text: str) -> str:
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("._-")
    return name or "job"


def discover_jobs(folder, *, exclude=None, **defaults) -> list[BatchJob]:
    """One job per image of ``folder`` and of its subfolders (one level).

    Files that share a stem with a map suffix (:data:`MAP_SUFFIXES`, e.g.
    ``brick_normal.png``) join the colour image of that stem (``brick.png`` or
    ``brick_color.png``) as one material set; a subfolder whose files are named
    by the suffixes alone (``bark/color.png``, ``bark/normal.png``) is the set
    ``bark``. ``defaults`` are row keys (method, size, tileable, seed, variants,
    method options) for every job; ``exclude`` is a folder to skip (the output).
    """
    root = Path(folder)
    if not root.is_dir():
        raise ManifestError(f"{root}: no such folder")
    skip = Path(exclude).resolve() if exclude is not None else None
    if skip is not None and skip == root.resolve():
        raise ManifestError(f"the output folder {exclude} is the folder of the images; choose another "
                            "(a subfolder is fine: it is skipped)")
    groups: dict = {}
    dirs = [root] + sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    for d in dirs:
        if skip is not None and (d.resolve() == skip or skip in d.resolve().parents):
            continue
        for f in sorted(d.iterdir()):
            if f.name.startswith(".") or not f.is_file() or f.suffix.lower() not in IMAGE_EXTENSIONS:
                continue
            base, role = _split_suffix(f.stem)
            if base == "" and d == root:
                base = f.stem
                role = None
            groups.setdefault((d, base.lower()), []).append((f, base, role))
    rows = []
    for (d, _), files in sorted(groups.items(), key=lambda kv: (str(kv[0][0]), kv[0][1])):
        colour = [f for f, _, role in files if role is None]
        maps: dict = {}
        for f, _, role in files:
            if role is None:
                continue
            if role in maps:
                raise ManifestError(f"{f}: a second {role} map for {maps[role].name}; keep one")
            maps[role] = f
        base = files[0][1]
        where = d / (base or d.name)
        if not colour:
            raise ManifestError(f"{files[0][0]}: a {', '.join(maps)} map without its colour image "
                                f"({where}.png or {where}_color.png)")
        if len(colour) > 1:
            raise ManifestError(f"{where}: several colour images ({', '.join(f.name for f in colour)}); "
                                "keep one")
        name = base if d == root else (d.name if not base else f"{d.name}-{base}")
        rows.append(({"name": _safe_name(name), "input": str(colour[0]),
                      "maps": {k: str(v) for k, v in sorted(maps.items())}}, str(colour[0])))
    if not rows:
        raise ManifestError(f"{root}: no images ({', '.join(IMAGE_EXTENSIONS)}) in the folder")
    return _resolve_rows(rows, defaults, {})


# ---------------------------------------------------------------------------
# Jobs from a manifest
# ---------------------------------------------------------------------------

def _load_toml(path: Path) -> dict:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ManifestError(f"{path}: not valid TOML ({exc})") from None


def _csv_value(key: str, text: str, where: str):
    """A CSV cell as the TOML value it stands for."""
    if key in ("input",):
        parts = [t.strip() for t in text.split(";") if t.strip()]
        return parts[0] if len(parts) == 1 else parts
    if key in ("maps", "weights"):
        out = {}
        for item in text.split(";"):
            k, sep, v = item.partition("=")
            if not sep or not k.strip() or not v.strip():
                raise ManifestError(f"{where}: {key} must look like NAME=VALUE;NAME=VALUE, got {text!r}")
            out[k.strip()] = v.strip() if key == "maps" else _number(v.strip(), f"{where}: weights {k.strip()}")
        return out
    if key == "normal_maps":
        return [t.strip() for t in text.split(",") if t.strip()]
    low = text.strip().lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    if re.fullmatch(r"[+-]?\d+", text.strip()):
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text.strip()


def _number(text: str, where: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ManifestError(f"{where}: {text!r} is not a number") from None


def read_manifest(path, **cli_defaults) -> list[BatchJob]:
    """The jobs of a TOML or CSV manifest (see ``docs/batch.md``).

    TOML: keys at the top are defaults for every ``[[job]]`` table; CSV: one
    row per job, a header naming the keys. Paths are relative to the
    manifest's folder. ``cli_defaults`` (the command line's) override the
    file's defaults; a row's own keys override both. Every problem is a
    :class:`ManifestError` naming the row, raised before anything runs.
    """
    path = Path(path)
    if not path.is_file():
        raise ManifestError(f"{path}: no such manifest file")
    base = path.parent
    if path.suffix.lower() == ".csv":
        try:
            text = path.read_text(encoding="utf-8-sig")
        except UnicodeDecodeError:
            raise ManifestError(f"{path}: not a UTF-8 text file") from None
        reader = csv.DictReader(_stdio.StringIO(text))
        rows = []
        for i, raw in enumerate(reader, start=2):
            where = f"{path}: line {i}"
            if None in raw:
                raise ManifestError(f"{where}: more cells than the header has columns")
            row = {k.strip(): _csv_value(k.strip(), v, where) for k, v in raw.items()
                   if k is not None and v is not None and v.strip() != ""}
            rows.append((row, where))
        file_defaults = {}
    elif path.suffix.lower() == ".toml":
        data = _load_toml(path)
        jobs = data.pop("job", None)
        if not isinstance(jobs, list) or not jobs or not all(isinstance(j, dict) for j in jobs):
            raise ManifestError(f"{path}: no [[job]] tables (each job is a [[job]] table with an input)")
        for key in data:
            if key not in DEFAULT_KEYS and not _is_method_option(key):
                raise ManifestError(f"{path}: unknown key {key!r} at the top{_did_you_mean(key, DEFAULT_KEYS)}")
        file_defaults = data
        rows = [(j, f"{path}: job {i}") for i, j in enumerate(jobs, start=1)]
    else:
        raise ManifestError(f"{path}: a manifest is a .toml or .csv file")
    if not rows:
        raise ManifestError(f"{path}: no jobs")
    defaults = {**file_defaults, **{k: v for k, v in cli_defaults.items() if v is not None}}
    return _resolve_rows(rows, defaults, {}, base=base)


def load_jobs(source, *, exclude=None, **cli_defaults) -> list[BatchJob]:
    """:func:`discover_jobs` for a folder, :func:`read_manifest` for a file."""
    if Path(source).is_dir():
        return discover_jobs(source, exclude=exclude, **{k: v for k, v in cli_defaults.items() if v is not None})
    return read_manifest(source, **cli_defaults)


def _all_option_names() -> set:
    import synth

    return {p.name for s in synth.SPECS.values() for p in s.params if p.cli}


def _is_method_option(key: str) -> bool:
    return key in _all_option_names()


def _did_you_mean(key, choices) -> str:
    close = difflib.get_close_matches(str(key), list(choices), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def _check_bool(value, key, where):
    if not isinstance(value, bool):
        raise ManifestError(f"{where}: {key} must be true or false, got {value!r}")
    return value


def _seeds(row: dict, where: str) -> list[int]:
    seed, variants = row.get("seed", 0), row.get("variants")
    if isinstance(seed, str):
        m = re.fullmatch(r"\s*(\d+)\s*-\s*(\d+)\s*", seed)
        if not m or int(m.group(1)) > int(m.group(2)):
            raise ManifestError(f"{where}: seed must be an int >= 0 or a range like \"0-7\", got {seed!r}")
        if variants is not None and "variants" in row.get("_own", ()):
            raise ManifestError(f"{where}: give a seed range or variants, not both")
        return list(range(int(m.group(1)), int(m.group(2)) + 1))
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ManifestError(f"{where}: seed must be an int >= 0 or a range like \"0-7\", got {seed!r}")
    if variants is None:
        return [seed]
    if isinstance(variants, bool) or not isinstance(variants, int) or variants < 1:
        raise ManifestError(f"{where}: variants must be an int >= 1, got {variants!r}")
    return list(range(seed, seed + variants))


def _wh(value, key: str, where: str, parse):
    """A row's ``WxH`` / N / [W, H] value of ``key``, read by ``parse(text)`` (a UsageError: one line)."""
    from .clitools import UsageError

    if isinstance(value, (list, tuple)) and len(value) == 2:
        value = f"{value[0]}x{value[1]}"
    if isinstance(value, bool) or not isinstance(value, (int, str)):
        raise ManifestError(f"{where}: {key} must be \"WIDTHxHEIGHT\", N or [W, H], got {value!r}")
    try:
        return parse(str(value).strip())
    except UsageError as exc:
        raise ManifestError(f"{where}: {exc}") from None


def _in_size(value, where) -> str:
    """A row's ``in_size`` as the ``--in-size`` text (``"WxH"``, or ``"N"`` for the longer side)."""
    from .material_set import in_size_shape

    def check(text: str) -> str:
        in_size_shape(text, (1, 1), option="in_size")
        return text

    return _wh(value, "in_size", where, check)


def _size(value, where):
    from .clitools import parse_wh

    return _wh(value, "size", where, lambda text: parse_wh(text, option="size"))


class _Images:
    """Shape, SHA-256 and decode error of each input file, read once."""

    def __init__(self):
        self.seen: dict = {}

    def info(self, path: Path, where: str, what: str):
        key = str(path.resolve())
        if key not in self.seen:
            from .io import ImageFileError, read_image

            if not path.is_file():
                raise ManifestError(f"{where}: {what} {path}: no such file")
            data = path.read_bytes()
            try:
                img = read_image(path)
                shape, err = img.shape, None
            except ImageFileError as exc:  # a job failure, recorded; the batch goes on
                shape, err = None, f"{what} {exc}"
            self.seen[key] = (shape, hashlib.sha256(data).hexdigest(), err)
        return self.seen[key]


def _resolve_rows(rows, defaults: dict, _unused, *, base: Path | None = None) -> list[BatchJob]:
    """Rows (dict, where) -> jobs, every check done before anything runs."""
    import synth

    images = _Images()
    options = _all_option_names()
    jobs: list[BatchJob] = []
    names: dict = {}
    for raw, where in rows:
        if isinstance(raw.get("name"), str):
            where = f"{where} ({raw['name']})"
        for key in raw:
            if key not in ROW_KEYS and key not in options:
                raise ManifestError(f"{where}: unknown key {key!r}"
                                    f"{_did_you_mean(key, [*ROW_KEYS, *sorted(options)])}")
        row = {**defaults, **raw}
        row["_own"] = set(raw)
        name = row.get("name")
        inputs = row.get("input")
        if inputs is None:
            raise ManifestError(f"{where}: no input (the exemplar image)")
        inputs = [inputs] if isinstance(inputs, str) else inputs
        if not isinstance(inputs, list) or not inputs or not all(isinstance(p, str) for p in inputs):
            raise ManifestError(f"{where}: input must be a path or a list of paths, got {inputs!r}")
        if name is None:
            name = _safe_name(Path(inputs[0]).stem)
        if not isinstance(name, str) or not _NAME.match(name):
            raise ManifestError(f"{where}: name {name!r} must be letters, digits, '-', '_' or '.' "
                                "(it becomes a folder name)")
        if "name" not in raw:
            where = f"{where} ({name})"
        method = row.get("method", "graphcut")
        if method not in synth.SPECS:
            raise ManifestError(f"{where}: unknown method {method!r}; choose one of {', '.join(synth.METHODS)}")
        spec = synth.SPECS[method]
        params = []
        for key in sorted(k for k in row if k in options):
            mine = [p for p in spec.params if p.name == key and p.cli]
            if not mine:
                if key not in raw:
                    continue  # a default for other methods
                users = sorted(m for m, s in synth.SPECS.items() if any(p.name == key for p in s.params))
                raise ManifestError(f"{where}: {key} does not apply to method {method} "
                                    f"(it is for {', '.join(users)})")
            p = mine[0]
            value = row[key]
            if p.kind in ("int", "odd", "int_or_pair") and isinstance(value, float) and value.is_integer():
                value = int(value)
            if p.kind == "int_or_pair" and isinstance(value, (list, tuple)):
                raise ManifestError(f"{where}: {key} takes one int in a batch (as on the command line)")
            try:
                value = p.validate(value)
            except (ValueError, TypeError) as exc:
                raise ManifestError(f"{where}: {key} = {row[key]!r}: {exc}") from None
            params.append((key, value))
        maps = row.get("maps") or {}
        if not isinstance(maps, dict) or not all(isinstance(v, str) for v in maps.values()):
            raise ManifestError(f"{where}: maps must be a table of NAME = \"path\", got {maps!r}")
        for mname in maps:
            if not _NAME.match(mname) or mname.lower() == "color":
                raise ManifestError(f"{where}: map name {mname!r} must be letters, digits, '-', '_' or '.' "
                                    "and not 'color'")
        if maps and len(inputs) > 1:
            raise ManifestError(f"{where}: maps (a material set) take one input")
        weights = row.get("weights") or {}
        if not isinstance(weights, dict) or not all(
                isinstance(w, (int, float)) and not isinstance(w, bool) for w in weights.values()):
            raise ManifestError(f"{where}: weights must be a table of NAME = number, got {weights!r}")
        for wname in weights:
            if wname != "color" and wname not in maps:
                raise ManifestError(f"{where}: weights names {wname!r}, not a map of the set "
                                    f"({', '.join(['color', *maps])})")
        normal_maps = row.get("normal_maps")
        if isinstance(normal_maps, str):
            normal_maps = [n.strip() for n in normal_maps.split(",") if n.strip()]
        if normal_maps is not None and (not isinstance(normal_maps, list)
                                        or any(n not in maps and n != "color" for n in normal_maps)):
            raise ManifestError(f"{where}: normal_maps must list maps of the set, got {row['normal_maps']!r}")
        flags = {k: _check_bool(row.get(k, False), k, where) for k in ("tileable", "alpha_as_data", "allow_large")}
        if flags["tileable"] and not spec.tileable:
            raise ManifestError(f"{where}: method {method} cannot make tileable output")
        resolve = (lambda p: Path(p) if base is None or Path(p).is_absolute() else base / p)
        paths = [resolve(p) for p in inputs]
        map_paths = [(m, resolve(p)) for m, p in sorted(maps.items())]
        infos = [images.info(p, where, "input") for p in paths]
        infos += [images.info(p, where, f"map {m}:") for m, p in map_paths]
        shapes = [s for s, _, _ in infos]
        errors = [e for _, _, e in infos if e]
        if not errors:
            first = shapes[0]
            for (m, p), s in zip(map_paths, shapes[len(paths):]):
                if s[:2] != first[:2]:
                    raise ManifestError(f"{where}: map {m} {p} is {s[1]}x{s[0]} but the exemplar is "
                                        f"{first[1]}x{first[0]}; every map of a material must have its size")
            chans = {1 if s[2:] == () else s[2] for s in shapes[:len(paths)]}
            if len(chans) > 1:
                raise ManifestError(f"{where}: the exemplars must have the same number of channels")
        in_size = _in_size(row["in_size"], where) if row.get("in_size") is not None else None
        if not errors and in_size is not None:
            from .material_set import in_size_shape

            shapes[0] = in_size_shape(in_size, shapes[0][:2])
        size = _size(row["size"], where) if row.get("size") is not None else (
            None if errors else (2 * shapes[0][0], 2 * shapes[0][1]))
        seeds = _seeds(row, where)
        job = BatchJob(name=name, inputs=tuple(str(p) for p in paths),
                       maps=tuple((m, str(p)) for m, p in map_paths), method=method, size=size, in_size=in_size,
                       seed=seeds[0], params=tuple(params),
                       weights=tuple(sorted((k, float(v)) for k, v in weights.items())),
                       normal_maps=tuple(normal_maps) if normal_maps is not None else None,
                       row=where, digests=tuple(d for _, d, _ in infos),
                       input_error=errors[0] if errors else None, **flags)
        for s in seeds:
            jname = name if len(seeds) == 1 else f"{name}-s{s}"
            if jname.lower() in names:
                raise ManifestError(f"{where}: duplicate job name {jname!r} (also {names[jname.lower()]})")
            names[jname.lower()] = where
            jobs.append(replace(job, name=jname, seed=s))
    return jobs


# ---------------------------------------------------------------------------
# One job, on a worker
# ---------------------------------------------------------------------------

def _proc_status_bytes(field_name: str) -> int | None:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(field_name + ":"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def _reset_peak_rss() -> bool:
    # Linux resets the process's peak RSS (VmHWM) when "5" is written here.
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def _pin(cpus) -> None:
    """Keep this worker process on its own cores, so the methods' own threads
    (texcore.blas.worker_threads counts this process's cores) do not oversubscribe."""
    if cpus and hasattr(os, "sched_setaffinity"):
        with contextlib.suppress(OSError):
            if set(os.sched_getaffinity(0)) != set(cpus):
                os.sched_setaffinity(0, set(cpus))


def _worker_context():
    """(memory limit, cpus, worker label) of the Dask worker running this, or Nones in-process."""
    try:
        from distributed import get_worker

        w = get_worker()
    except (ImportError, ValueError):
        return None, f"{os.uname().nodename}:{os.getpid()}", None
    limit = getattr(getattr(w, "memory_manager", None), "memory_limit", None) or None  # 0: no limit
    return limit, f"{w.address} (pid {os.getpid()})", w.name


def _thumbnail(paths, *, tileable: bool, side: int = 160) -> bytes:
    """One strip for the contact sheet: the colour output (2x2 when tileable, so wrap seams
    show), then each map, each at most ``side`` pixels, 4 px apart."""
    import cv2

    from .io import encode_png, read_image
    from .report.images import as_rgb, tile2x2

    tiles = []
    for i, path in enumerate(paths):
        img = as_rgb(read_image(path))
        if i == 0 and tileable:
            img = tile2x2(img)
        h, w = img.shape[:2]
        scale = side / max(h, w)
        size = (max(1, round(w * scale)), max(1, round(h * scale)))
        img = cv2.resize(img, size, interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_NEAREST)
        tiles.append(img)
    height = max(t.shape[0] for t in tiles)
    gap = np.ones((height, 4, 3), np.float32)
    strip = []
    for t in tiles:
        pad = np.ones((height - t.shape[0], t.shape[1], 3), np.float32)
        strip += [np.concatenate([t, pad]), gap]
    return encode_png(np.concatenate(strip[:-1], axis=1))


def run_job(job: BatchJob, blobs: list, cpu_sets: dict | None = None) -> dict:
    """Run one job as ``texsynth synth`` does, from the input bytes; return the output files as bytes.

    Returns a dict with ``status`` ("done" or "failed"), ``error`` (one line),
    ``files`` (name -> bytes, the colour output first), ``diagnostics``
    (synth's ``--diagnostics`` record plus time, peak memory, the memory
    guard's estimate and the tiling verdict) and ``worker``.
    """
    from texcore.memory import memory_budget, release_freed

    import synth

    from . import cli, report  # noqa: F401 - loaded before the job's time and memory are measured

    synth.method_function(job.method)  # imported before the job's time and memory are measured
    limit, worker, wname = _worker_context()
    if cpu_sets and wname in cpu_sets:
        _pin(cpu_sets[wname])
    tmp = Path(tempfile.mkdtemp(prefix="texsynth-job-"))
    try:
        inp = tmp / "in"
        out = tmp / "out"
        inp.mkdir()
        out.mkdir()
        files = []
        for i, (path, data) in enumerate(zip(job.files, blobs)):
            f = inp / f"{i}{Path(path).suffix.lower() or '.png'}"
            f.write_bytes(data)
            files.append(f)
        n = len(job.inputs)
        output = out / f"{job.name}.png"
        diag = tmp / "synth.json"
        argv = job.synth_argv(files[:n], files[n:], output) + ["--diagnostics", str(diag)]
        err = _stdio.StringIO()
        rss0 = _proc_status_bytes("VmRSS")
        peak_ok = _reset_peak_rss()
        t0 = time.perf_counter()
        with memory_budget(limit) as estimates, contextlib.redirect_stderr(err):
            rc = cli.main(argv)
        if rc == 130:  # Ctrl-C in an in-process run (workers=0): stop the batch
            raise KeyboardInterrupt
        elapsed = time.perf_counter() - t0
        peak = _proc_status_bytes("VmHWM") if peak_ok else None
        lines = err.getvalue().splitlines()
        for p, f in zip(job.files, files):
            lines = [line.replace(str(f), p) for line in lines]
        lines = [line.replace(str(out) + os.sep, "") for line in lines]
        warnings = [line.split(": warning: ", 1)[1] for line in lines if ": warning: " in line]
        base = {"name": job.name, "worker": worker, "warnings": warnings, "time_s": elapsed,
                "peak_rss": peak, "rss_before": rss0, "memory_estimate": max(estimates, default=None),
                "memory_limit": limit}
        if rc != 0:
            errs = [re.sub(r"^texsynth: (error: )?", "", line) for line in lines if "error" in line]
            return {**base, "status": "failed", "error": (errs or lines or [f"exit status {rc}"])[-1]}
        from .report import tiling_check

        record = json.loads(diag.read_text())
        record.pop("material", None)
        from .io import read_image

        outputs = [output] + [output.with_name(f"{output.stem}-{m}.png") for m, _ in job.maps]
        tiling = tiling_check(read_image(output))
        result = {p.name: p.read_bytes() for p in outputs}
        result["thumbnail.png"] = _thumbnail(outputs, tileable=job.tileable)
        return {**base, "status": "done", "error": None, "files": result, "record": record,
                "tiling": tiling, "outputs": [p.name for p in outputs]}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        # The job's freed temporaries back to the system: a worker that keeps them starts each
        # next job that much higher (12 material sets at 1024 on two workers: 127 -> 280 MiB).
        release_freed()


def _input_bytes(data: bytes | None, path: str, digest: str) -> bytes:
    """An input's bytes on a worker: shipped, or read from a path the workers share (checked)."""
    if data is None:
        data = Path(path).read_bytes()
        if hashlib.sha256(data).hexdigest() != digest:
            raise OSError(f"{path} on the worker differs from the client's file")
    return data


# ---------------------------------------------------------------------------
# The batch
# ---------------------------------------------------------------------------

@contextlib.contextmanager
def local_cluster(workers: int | None = None, *, memory_limit: int | None = None, quiet: bool = True):
    """A ``distributed`` LocalCluster of processes and its Client, for a batch.

    ``workers`` defaults to the cores this process may use; one thread per
    worker; BLAS threads per worker = cores // workers; the memory limit per
    worker is the free memory split between the workers (each job is then held
    to half of it by the memory guard, :func:`texcore.memory.memory_budget`).
    Yields ``(client, cpu_sets)``: each worker's cores, for pinning.
    """
    import logging
    import signal
    import threading

    import dask
    from distributed import Client, LocalCluster

    from texcore.memory import available_memory

    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else list(range(os.cpu_count() or 1))
    n = max(1, int(workers or len(cpus)))
    per = max(1, len(cpus) // n)
    threads = str(per)
    env = {k: threads for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    # The worker's statistical profiler (every 10 ms) and event-loop tick (every 20 ms) take the
    # GIL from the job's thread; on a loaded machine each handover waits for a time slice
    # (graph cut 384 px on a 1-worker cluster: 5.4-7.5 s per job with them, 3.3-4.3 s without,
    # against 2.6-3.7 s in a plain loop, in one run). Nobody watches them in a batch.
    env.update({"DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False",
                "DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL": "1s",
                "DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL": "2s"})
    limit = memory_limit or max(1 << 28, available_memory() // n)
    # A terminal's Ctrl-C reaches the whole process group: the workers ignore it
    # (inherited at spawn) and the client stops them in order.
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    # Dask's nanny starts its workers with MALLOC_TRIM_THRESHOLD_=65536, which hands freed memory
    # back to the system at once, so the methods' large temporaries are page-faulted in again at
    # every allocation: graph cut 256 -> 1024 took 1.65x its time (measured; glibc's own dynamic
    # threshold is what a plain loop gets). The workers keep Dask's other pre-spawn settings.
    spawn = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
             if k != "MALLOC_TRIM_THRESHOLD_"}
    spawn.update(env)
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ": spawn}):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, memory_limit=limit,
                                   dashboard_address=":0", scheduler_kwargs={"dashboard": False}, env=env,
                                   silence_logs=logging.CRITICAL if quiet else logging.WARNING)
    finally:
        if main:
            signal.signal(signal.SIGINT, old)
    cpu_sets = {i: cpus[(i * per) % len(cpus):(i * per) % len(cpus) + per] for i in range(n)} if n <= len(cpus) else {}
    client = Client(cluster)
    try:
        yield client, cpu_sets
    finally:
        with contextlib.suppress(Exception):
            client.close()
        with contextlib.suppress(Exception):
            cluster.close()


def stored_record(out_dir: Path, job: BatchJob, key: str) -> dict | None:
    """The record of a finished job whose folder holds ``key`` and all its outputs, else None."""
    folder = out_dir / job.name
    try:
        d = json.loads((folder / "diagnostics.json").read_text())
    except (OSError, ValueError):
        return None
    if d.get("key") != key or not all((folder / o).is_file() for o in d.get("outputs", ())):
        return None
    return d


def _write_job(out_dir: Path, name: str, files: dict, diagnostics: dict) -> None:
    """The job's folder, all files or none: built in a hidden folder, then renamed into place."""
    from .commands.synth import _jsonable
    from .io import atomic_write_text

    tmp = out_dir / f"{_TMP_PREFIX}{name}-{os.getpid()}"
    old = out_dir / f"{_OLD_PREFIX}{name}-{os.getpid()}"
    final = out_dir / name
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        tmp.mkdir()
        for fname, data in files.items():
            (tmp / fname).write_bytes(data)
        atomic_write_text(tmp / "diagnostics.json", json.dumps(diagnostics, indent=2, default=_jsonable) + "\n")
        if final.exists():
            os.replace(final, old)
        os.replace(tmp, final)
    except BaseException:
        if old.exists() and not final.exists():
            os.replace(old, final)
        raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.rmtree(old, ignore_errors=True)


def _record(job: BatchJob, key: str, status: str, res: dict | None, out_dir: Path) -> dict:
    """A batch.json row (and the job's diagnostics.json, for finished jobs)."""
    res = res or {}
    rec = res.get("record") or {}
    flags = rec.get("flags") or {}
    tiling = res.get("tiling") or {}
    h, w = job.size if job.size else (None, None)
    return {"name": job.name, "status": status, "key": key, "method": job.method,
            "size": f"{w}x{h}" if job.size else None, "tileable": job.tileable, "seed": job.seed,
            "inputs": list(job.inputs), "maps": {m: p for m, p in job.maps},
            "command": "texsynth " + " ".join(_quote(a) for a in job.synth_argv(output=f"{job.name}.png")),
            "time_s": res.get("time_s"), "flags": sorted(k for k, v in flags.items() if v),
            "tiles": tiling.get("tiles"), "peak_rss": res.get("peak_rss"),
            "rss_before": res.get("rss_before"), "memory_estimate": res.get("memory_estimate"),
            "memory_limit": res.get("memory_limit"), "worker": res.get("worker"),
            "warnings": res.get("warnings", []), "error": res.get("error"),
            "outputs": res.get("outputs", []), "folder": str(out_dir / job.name) if status == "done" else None,
            "params": rec.get("params"), "diagnostics": rec.get("diagnostics"), "flag_values": flags,
            "elapsed": rec.get("elapsed"), "tiling": tiling or None}


def _quote(a: str) -> str:
    import shlex

    return shlex.quote(a)


def _clean_stale(out_dir: Path) -> None:
    """Hidden folders of a run that was killed (SIGKILL) before it could clean up."""
    for p in out_dir.glob(f"{_TMP_PREFIX}*"):
        shutil.rmtree(p, ignore_errors=True)
    for p in out_dir.glob(f"{_OLD_PREFIX}*"):
        final = out_dir / p.name[len(_OLD_PREFIX):].rsplit("-", 1)[0]
        if not final.exists():
            os.replace(p, final)
        else:
            shutil.rmtree(p, ignore_errors=True)


def check_out_dir(jobs, out_dir) -> Path:
    """Refuse an output folder that is a file, named like one, not writable, or would overwrite an input."""
    from .io import file_named_folder

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ManifestError(f"output {out} exists and is not a folder")
    if out.is_dir() and not os.access(out, os.W_OK | os.X_OK):
        raise ManifestError(f"output folder {out} is not writable")
    if (why := file_named_folder(out)) is not None:
        raise ManifestError(f"-o {why}")
    for job in jobs:
        folder = (out / job.name).resolve()
        for f in job.files:
            if folder == Path(f).resolve().parent or folder in Path(f).resolve().parents:
                raise ManifestError(f"{job.row}: input {f} lies in the output folder {out / job.name}; "
                                    "choose another output folder")
    return out


def run_batch(jobs, out_dir, client=None, *, workers: int | None = None, retries: int = 1,
              resume: bool = True, shared_inputs: bool = False, on_result=None, summary: bool = True,
              title: str | None = None) -> list[dict]:
    """Run ``jobs`` (:class:`BatchJob`) into ``out_dir``; return one record per job, in job order.

    Parameters
    ----------
    jobs : list of BatchJob
        From :func:`load_jobs`, :func:`discover_jobs` or :func:`read_manifest`.
    out_dir : str or Path
        Each job writes ``out_dir/<name>/`` (``<name>.png``, ``<name>-<map>.png``,
        ``thumbnail.png``, ``diagnostics.json``), all or nothing; the batch
        writes ``batch.json``, ``batch.csv`` and ``index.html``.
    client : distributed.Client, optional
        Run on this cluster (a notebook's, or one at ``--scheduler``); by
        default a :func:`local_cluster` of ``workers`` processes is started and
        closed. ``workers=0`` runs the jobs one after another in this process,
        without Dask.
    retries : int
        Extra tries of a job whose worker died (its job is then retried on
        another worker) or whose task raised.
    resume : bool
        Skip jobs whose folder holds the same key (input bytes and parameters).
    shared_inputs : bool
        Workers read the inputs from their paths (a shared file system) instead
        of getting the bytes from the client; each file is checked against the
        client's hash.
    on_result : callable, optional
        Called with each record as it is known (skipped ones first).

    Returns
    -------
    list of dict
        ``status`` is "done", "skipped" (unchanged), "failed" (``error`` says
        why) or "interrupted" (Ctrl-C came first).
    """
    out = check_out_dir(jobs, out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _clean_stale(out)
    records: dict = {}
    keys = {job.name: job.key() for job in jobs}
    todo = []
    for job in jobs:
        stored = stored_record(out, job, keys[job.name]) if resume else None
        if stored is not None:
            records[job.name] = {**stored, "status": "skipped"}
            if on_result:
                on_result(records[job.name])
        elif job.input_error:
            records[job.name] = _record(job, keys[job.name], "failed", {"error": job.input_error}, out)
            if on_result:
                on_result(records[job.name])
        else:
            todo.append(job)

    def finish(job, res):
        key = keys[job.name]
        if res.get("status") == "done":
            rec = _record(job, key, "done", res, out)
            _write_job(out, job.name, res["files"], rec)
        else:
            rec = _record(job, key, "failed", res, out)
        records[job.name] = rec
        if on_result:
            on_result(rec)

    try:
        if todo and client is None and workers == 0:
            for job in todo:
                blobs = [Path(f).read_bytes() for f in job.files]
                finish(job, run_job(job, blobs))
        elif todo and client is None:
            with local_cluster(workers) as (local, cpu_sets):
                _run_on(local, todo, finish, retries=retries, shared_inputs=shared_inputs, cpu_sets=cpu_sets)
        elif todo:
            _run_on(client, todo, finish, retries=retries, shared_inputs=shared_inputs, cpu_sets=None)
    finally:
        ordered = [records.get(j.name) or _record(j, keys[j.name], "interrupted", None, out) for j in jobs]
        if summary:
            write_summary(ordered, out, title=title)
    return ordered


def _run_on(client, jobs, finish, *, retries, shared_inputs, cpu_sets) -> None:
    """Submit the jobs a few at a time (inputs shipped once per job in flight) and finish each as it ends."""
    from distributed import as_completed

    nthreads = sum(client.nthreads().values()) or 1
    window = max(2, 2 * nthreads)
    pending = list(reversed(jobs))
    inputs: dict = {}   # digest -> [future, jobs in flight using it]
    running: dict = {}

    def submit(job):
        futs = []
        for path, digest in zip(job.files, job.digests):
            entry = inputs.get(digest)
            if entry is None:
                data = None if shared_inputs else Path(path).read_bytes()
                # A task, not scattered data: if the worker holding it dies, the
                # scheduler recomputes it from the task itself.
                fut = client.submit(_input_bytes, data, path, digest, key=f"texsynth-input-{digest}",
                                    pure=False, retries=retries)
                entry = inputs[digest] = [fut, 0]
            entry[1] += 1
            futs.append(entry[0])
        fut = client.submit(run_job, job, futs, cpu_sets, key=f"texsynth-{job.name}-{job.key()[:16]}",
                            pure=False, retries=retries)
        running[fut] = job
        return fut

    queue = as_completed()
    try:
        while pending and len(running) < window:
            queue.add(submit(pending.pop()))
        for fut in queue:
            job = running.pop(fut)
            try:
                res = fut.result()
            except Exception as exc:  # noqa: BLE001 - a worker that kept dying, or a lost input
                name = type(exc).__name__
                why = ("its worker died on every try (out of memory?)" if name == "KilledWorker"
                       else f"{name}: {exc}")
                res = {"status": "failed", "error": why}
            for digest in job.digests:
                entry = inputs.get(digest)
                if entry is not None:
                    entry[1] -= 1
                    if entry[1] == 0:
                        del inputs[digest]
            finish(job, res)
            if pending:
                queue.add(submit(pending.pop()))
    except BaseException:
        client.cancel(list(running) + [e[0] for e in inputs.values()], force=True)
        raise


# ---------------------------------------------------------------------------
# batch.json, batch.csv, index.html
# ---------------------------------------------------------------------------

CSV_COLUMNS = ("name", "status", "method", "size", "tileable", "seed", "time_s", "flags", "tiles",
               "peak_rss", "memory_estimate", "error", "outputs", "key", "command")


def write_summary(records: list[dict], out_dir, *, title: str | None = None) -> list[Path]:
    """``batch.json``, ``batch.csv`` and the ``index.html`` contact sheet, each written atomically."""
    from . import __version__
    from .commands.synth import _jsonable
    from .io import atomic_write_text

    out = Path(out_dir)
    counts = {s: sum(r["status"] == s for r in records) for s in ("done", "skipped", "failed", "interrupted")}
    meta = {"texsynth": __version__, "jobs": len(records), **counts}
    atomic_write_text(out / "batch.json", json.dumps({"meta": meta, "jobs": records}, indent=1,
                                                     default=_jsonable) + "\n")
    fh = _stdio.StringIO(newline="")
    writer = csv.writer(fh)
    writer.writerow(CSV_COLUMNS)
    for r in records:
        row = []
        for c in CSV_COLUMNS:
            v = r.get(c)
            if isinstance(v, list):
                v = ";".join(str(x) for x in v)
            elif isinstance(v, float):
                v = f"{v:.3f}"
            row.append("" if v is None else v)
        writer.writerow(row)
    atomic_write_text(out / "batch.csv", fh.getvalue())
    atomic_write_text(out / "index.html", contact_sheet(records, out, title=title or f"texsynth batch: {out.name}",
                                                        meta=meta))
    return [out / n for n in SUMMARY_FILES]


#: Above this many jobs the contact sheet embeds thumbnails of SMALL_THUMBNAIL px (height),
#: so that a 10,000-job page stays loadable (a few KB a card instead of 30-80 KB).
LARGE_BATCH = 300
SMALL_THUMBNAIL = 48


def _shrink_png(data: bytes, height: int) -> bytes:
    import cv2

    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None or img.shape[0] <= height:
        return data
    w = max(1, round(img.shape[1] * height / img.shape[0]))
    return cv2.imencode(".png", cv2.resize(img, (w, height), interpolation=cv2.INTER_AREA))[1].tobytes()


def contact_sheet(records: list[dict], out_dir, *, title: str, meta: dict) -> str:
    """A self-contained HTML page: one card per job, thumbnails embedded."""
    import base64

    from .report.html import escape, page

    cards = []
    small = len(records) > LARGE_BATCH
    for r in records:
        thumb = Path(out_dir) / r["name"] / "thumbnail.png"
        if r["status"] in ("done", "skipped") and thumb.is_file():
            data = _shrink_png(thumb.read_bytes(), SMALL_THUMBNAIL) if small else thumb.read_bytes()
            uri = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
            img = f'<img src="{uri}" alt="{escape(r["name"])}" title="{escape(r["name"])}">'
        else:
            img = '<div class="muted" style="width:160px;height:60px">no output</div>'
        if r["status"] == "failed":
            state = f'<span class="badge bad">failed</span><p class="err">{escape(r.get("error") or "")}</p>'
        elif r["status"] == "interrupted":
            state = '<span class="badge na">not run (interrupted)</span>'
        else:
            flags = r.get("flags") or []
            state = (" ".join(f'<span class="badge bad">{escape(f)}</span>' for f in flags)
                     or '<span class="badge ok">no failure flagged</span>')
            tiles = r.get("tiles")
            if tiles is not None:
                good = tiles == r.get("tileable") or tiles
                kind = "ok" if good else ("bad" if r.get("tileable") else "na")
                state += f' <span class="badge {kind}">{"tiles" if tiles else "does not tile"}</span>'
        t = r.get("time_s")
        line = (f'{escape(r["method"])} {escape(r.get("size") or "")} seed {r["seed"]}'
                f'{" tileable" if r.get("tileable") else ""}' + (f", {t:.1f} s" if t is not None else "")
                + (" (unchanged, skipped)" if r["status"] == "skipped" else ""))
        maps = " | ".join(["colour" + (" (2x2 tiled)" if r.get("tileable") else ""), *(r.get("maps") or {})]) \
            if "src=" in img else ""
        cards.append(f'<div class="card" style="flex:0 1 auto;max-width:100%;margin:0">'
                     f'<h3>{escape(r["name"])}</h3>{img}<p class="muted">{escape(maps)}</p>'
                     f'<p class="muted">{line}</p>{state}</div>')
    counts = ", ".join(f"{meta[k]} {k}" for k in ("done", "skipped", "failed", "interrupted") if meta.get(k))
    body = (f'<p class="lead">{meta["jobs"]} jobs: {counts}. Each card: the output (shrunk), its failure '
            'flags (synth.detect) and the tiling verdict (mapping.tiling; expected to fail without '
            'tileable). Every job\'s files and diagnostics.json are in its folder; batch.json and batch.csv '
            'list them all.</p>'
            f'<div class="row">{"".join(cards)}</div>')
    return page(title, body, f"texsynth {meta['texsynth']}")
