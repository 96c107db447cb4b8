"""Shared fixtures and helpers of the tests (test modules import from here, never from each other)."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
import types
from pathlib import Path

import numpy as np
import pytest

import synth
from synth.result import SynthesisResult
from synth.steps.seams import seam_costs_from_source
from texcore.arrays import parse_size
from texsynth.io import read_image, read_rgb

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "textures"
SAMPLES = ROOT / "samples"
SAMPLE = SAMPLES / "pebbles.png"

STOCHASTIC = ["leather", "crinklepaper", "sky", "rain", "pool", "3dgreen"]
SEMI_STRUCTURED = ["java", "ground1", "cracked", "rock", "stone33", "leaves",
                   "bark", "pink_marble", "walnut", "wood4"]
STRUCTURED = ["brick", "burlap", "parque1", "nops", "bluesquares"]


def shared_texture(name: str, crop: int | None = None) -> np.ndarray:
    """A ../shared texture as float32 RGB; skips the test when ../shared is absent."""
    path = SHARED / f"{name}.png"
    if not path.exists():
        pytest.skip(f"{path} not available")
    img = read_rgb(path)
    if crop is not None:
        img = np.ascontiguousarray(img[:crop, :crop])
    return img


def sample(name: str) -> np.ndarray:
    """A bundled sample (always present) as float32, RGB or grayscale (H, W)."""
    return read_image(SAMPLES / f"{name}.png")


@pytest.fixture
def no_detector():
    """The failure detectors off (they cost more than the tiny syntheses of most tests); a test
    that needs them turns them on with ``synth.detect.detectors(True)``."""
    from synth.detect import detectors

    with detectors(False):
        yield


@pytest.fixture
def shared():
    return shared_texture


@pytest.fixture
def samples():
    return sample


# ---------------------------------------------------------------- exemplars and provenance

def rand_ex(shape=(24, 24, 3), seed=0) -> np.ndarray:
    """Uniform random float32 exemplar: no two blocks alike, so matches are unambiguous."""
    return np.random.default_rng(seed).random(shape, dtype=np.float32)


def copied_exactly(res, ex) -> bool:
    """Every output pixel is the exemplar pixel its ``source`` names (grey or colour)."""
    img = res.image.reshape(*res.image.shape[:2], -1)
    exf = ex.reshape(*ex.shape[:2], -1)
    return np.array_equal(img, exf[res.source[..., 0], res.source[..., 1]])


def crop_source(h, w, y0, x0) -> np.ndarray:
    """Provenance of an ``h x w`` crop of the exemplar at (y0, x0)."""
    yy, xx = np.mgrid[0:h, 0:w]
    return np.stack([yy + y0, xx + x0], axis=-1).astype(np.int32)


def tile_source(ex_shape, ny, nx) -> np.ndarray:
    """Provenance of ``ny x nx`` tiles of the whole exemplar."""
    h, w = ex_shape[:2]
    yy, xx = np.mgrid[0:ny * h, 0:nx * w]
    return np.stack([yy % h, xx % w], axis=-1).astype(np.int32)


def shuffle_source(ex_shape, out_hw, block, seed=0) -> np.ndarray:
    """Blocks copied from uniformly random exemplar positions, no overlap, no cut."""
    rng = np.random.default_rng(seed)
    h, w = ex_shape[:2]
    yy, xx = np.mgrid[0:out_hw[0], 0:out_hw[1]]
    by, bx = yy // block, xx // block
    oy = rng.integers(0, h - block + 1, (by.max() + 1, bx.max() + 1))
    ox = rng.integers(0, w - block + 1, (by.max() + 1, bx.max() + 1))
    return np.stack([oy[by, bx] + yy % block, ox[by, bx] + xx % block], axis=-1).astype(np.int32)


# ---------------------------------------------------------------- photos

def skimage_photo(name: str, n: int = 128) -> np.ndarray:
    """The top-left ``n x n`` of a scikit-image CC0 photo (``brick``, ``grass``, ``gravel``) as float32 grey."""
    import skimage.data as skd  # a declared dependency

    return np.ascontiguousarray(getattr(skd, name)()[:n, :n].astype(np.float32) / 255)


# ---------------------------------------------------------------- the command line

def texsynth(*args, cwd=None, timeout=300) -> subprocess.CompletedProcess:
    """``python -m texsynth.cli *args`` in a child process of this checkout (tracebacks off)."""
    return subprocess.run([sys.executable, "-m", "texsynth.cli", *map(str, args)], check=False,
                          capture_output=True, text=True, cwd=cwd, timeout=timeout,
                          env={**os.environ, "PYTHONPATH": str(ROOT), "TEXSYNTH_DEBUG": ""})


def assert_clean_error(proc, *needles) -> None:
    """The rule for bad input: exit 2 and one ``texsynth: error: ...`` line holding every needle."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("texsynth: error: ")
    assert "Traceback" not in proc.stderr
    for n in needles:
        assert n in lines[0], lines[0]


@pytest.fixture
def exemplar(tmp_path):
    """A copy of the bundled pebbles sample in tmp_path (commands may not touch samples/)."""
    p = tmp_path / "ex.png"
    p.write_bytes(SAMPLE.read_bytes())
    return p


# ---------------------------------------------------------------- bump and normal maps

TWO_PI = 2 * np.pi


def angle(a, b):
    """Angle between the vectors of the last axis, accurate for tiny angles."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    # atan2 of |a x b| and a.b is accurate for tiny angles (arccos is not).
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), (a * b).sum(-1))


def displaced_normal(mod, F, u, v, delta=1e-5):
    """Unit normal of Q = P + F n by central differences, oriented like n."""
    def Q(uu, vv):
        return mod.forward(uu, vv) + F(uu, vv)[..., None] * mod.normal(uu, vv)

    qu = (Q(u + delta, v) - Q(u - delta, v)) / (2 * delta)
    qv = (Q(u, v + delta) - Q(u, v - delta)) / (2 * delta)
    n = np.cross(qu, qv)
    n *= np.sign((n * mod.normal(u, v)).sum(-1))[..., None]
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def wave(amp, a=2, b=3):
    """F = amp sin(2 pi a u) cos(2 pi b v): periodic, with known derivatives."""
    F = lambda u, v: amp * np.sin(TWO_PI * a * u) * np.cos(TWO_PI * b * v)
    Fu = lambda u, v: amp * TWO_PI * a * np.cos(TWO_PI * a * u) * np.cos(TWO_PI * b * v)
    Fv = lambda u, v: -amp * TWO_PI * b * np.sin(TWO_PI * a * u) * np.sin(TWO_PI * b * v)
    third = amp * ((TWO_PI * a) ** 3 + (TWO_PI * b) ** 3)  # bounds |F_uuu| + |F_vvv|
    return F, Fu, Fv, third


def raster(fn, h, w):
    """fn at the texel centres of mapping.filtering's convention (v = 0 at the bottom row)."""
    j = np.arange(w)
    i = np.arange(h)
    uu = (j[None, :] + 0.5) / w
    vv = (h - i[:, None] - 0.5) / h
    return fn(uu + 0 * vv, vv + 0 * uu)


# ---------------------------------------------------------------- bench and report stand-ins
# Small stand-ins for the methods, the metrics and the detectors (fast, deterministic,
# independent of those modules' progress) and for the Rust peer.

def fake_synthesize(exemplar, size, *, method="graphcut", seed=0, **params):
    """Copies random blocks: a valid result with provenance and seam costs."""
    if method not in synth.METHODS:
        raise ValueError(f"unknown method {method!r}")
    if params.get("fail"):
        raise ValueError("stand-in asked to fail")
    h, w = parse_size(size)
    ex = np.asarray(exemplar, np.float32)
    eh, ew = ex.shape[:2]
    rng = np.random.default_rng(seed)
    b = int(params.get("block", params.get("patch", params.get("window", 8))))
    src = np.zeros((h, w, 2), np.int32)
    for y in range(0, h, b):
        for x in range(0, w, b):
            oy, ox = rng.integers(0, max(eh - b, 1)), rng.integers(0, max(ew - b, 1))
            yy, xx = np.mgrid[y:min(y + b, h), x:min(x + b, w)]
            src[y:y + b, x:x + b, 0] = np.minimum(oy + yy - y, eh - 1)
            src[y:y + b, x:x + b, 1] = np.minimum(ox + xx - x, ew - 1)
    time.sleep(0.002 * (1 + synth.METHODS.index(method)))
    return SynthesisResult(image=ex[src[..., 0], src[..., 1]], source=src, method=method,
                           params=dict(params), seam_cost=seam_costs_from_source(src, ex))


def fake_evaluate(result, exemplar, *, full=True):
    """A few metrics under the planned names; refuses results without provenance."""
    if result.source is None:
        raise ValueError("stand-in evaluate needs provenance")
    img = np.asarray(result.image, np.float32)
    src = result.source
    return {
        "coherence_mean": float(img.std()),
        "coherence_p95": float(2 * img.std()),
        "completeness_mean": float(abs(img.mean() - float(np.mean(exemplar)))),
        "coverage": float(len(np.unique(src[..., 0] * 10000 + src[..., 1])) / np.prod(np.shape(exemplar)[:2])),
        "largest_copy_share": float(src[0, 0, 0] + 1) / 100,
        "wrap_ratio": 1.0,
    }


def fake_detect(result, exemplar, **kw):
    return {"garbage": False, "seams": result.method == "quilting", "structure": False, "verbatim": False,
            "repetition": False}


def install_standins(mp: pytest.MonkeyPatch) -> None:
    """Replace synth.synthesize, synth.metrics and synth.detect by the stand-ins."""
    metrics = types.ModuleType("synth.metrics")
    metrics.evaluate = fake_evaluate
    detect = types.ModuleType("synth.detect")
    detect.detect_failures = fake_detect
    detect.describe_flags = lambda f, *args, **kwargs: ", ".join(k for k, v in f.items() if v)
    detect.warning_context = lambda result: {}
    mp.setattr(synth, "synthesize", fake_synthesize)
    mp.setitem(sys.modules, "synth.metrics", metrics)
    mp.setitem(sys.modules, "synth.detect", detect)
    mp.setattr(synth, "metrics", metrics, raising=False)
    mp.setattr(synth, "detect", detect, raising=False)


@pytest.fixture
def standins(monkeypatch):
    install_standins(monkeypatch)


FAKE_PEER = textwrap.dedent("""\
    #!{python}
    # A stand-in texture-synthesis: writes an RGBA PNG of --out-size to -o.
    import sys
    import cv2, numpy as np
    a = sys.argv[1:]
    if "--version" in a:
        print("texture-synthesis 0.0.0-fake"); sys.exit(0)
    w, h = map(int, a[a.index("--out-size") + 1].split("x"))
    seed = int(a[a.index("--seed") + 1])
    ex = cv2.imread(a[-1], cv2.IMREAD_UNCHANGED)
    img = np.random.default_rng(seed).integers(0, 256, (h, w, 4), dtype=np.uint8)
    img[..., 3] = 255
    cv2.imwrite(a[a.index("-o") + 1], img)
""")


def make_fake_peer(folder) -> str:
    """An executable stand-in for the texture-synthesis binary in ``folder``."""
    path = folder / "texture-synthesis"
    path.write_text(FAKE_PEER.format(python=sys.executable))
    path.chmod(0o755)
    return str(path)


@pytest.fixture
def fake_peer(tmp_path):
    (tmp_path / "bin").mkdir()
    return make_fake_peer(tmp_path / "bin")


def pytest_collection_modifyitems(config, items):
    """Tests marked ``slow`` run only with ``TEXSYNTH_SLOW=1`` (``.ci/run`` runs them), so the
    suite stays within a few minutes on two cores."""
    if os.environ.get("TEXSYNTH_SLOW"):
        return
    skip = pytest.mark.skip(reason="slow: set TEXSYNTH_SLOW=1")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)



def patchy_source(H, W, h, w, seed, *, rects=12, max_side=9, invalid=False):
    """A provenance map of a tiling with random rectangles of other copies: breaks along their
    borders (``invalid``: five pixels set to -1, not copied)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:H, 0:W]
    src = np.stack([yy % h, xx % w], -1)
    for _ in range(rects):
        y, x = rng.integers(0, H), rng.integers(0, W)
        sl = (slice(y, y + rng.integers(2, max_side)), slice(x, x + rng.integers(2, max_side)))
        src[sl] = (src[sl] + rng.integers(0, max(h, w), 2)) % (h, w)
    if invalid:
        src[rng.integers(0, H, 5), rng.integers(0, W, 5)] = -1
    return src
