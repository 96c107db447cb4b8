"""How well a texture tiles: wrap-around jumps in texture space and seams/poles on objects.

Scores
------
For a direction (u: across the left/right border, v: across the top/bottom
border) the *jump* between two neighbouring columns (rows) is their mean squared
difference over the other axis and the channels (MSJ). The wrap jump (last
column against the first) is compared with the W - 1 interior jumps:

- ``ratio``  = wrap MSJ / median interior MSJ (about 1 for a perfectly tiling texture);
- ``percentile`` = share of interior jumps smaller than the wrap jump (uniform
  for a tiling texture, whose wrap pair is just another neighbour pair);
- ``z`` = (wrap - median) / (p95 - median), the wrap jump in units of the spread
  of the interior jumps;
- ``exceeds_max``: the wrap jump is larger than every interior jump.

This is repeated at coarser scales (the texture box-filtered by 2, 4 along the
direction, while at least ``MIN_PAIRS = 24`` pairs remain), because a seam in a texture with
fine noise on top of larger structures shows at the larger scales.

A regular texture (brick courses, blocks) has jumps of its own at every joint, and a game
texture's wrap often runs along one: ``phase_match`` tests that wrap against its phase of the
period. When the interior jumps repeat with a period ``P`` (their autocorrelation at least
``PERIODIC = 0.5`` there) that divides the side, the interior pairs at the wrap's phase (pair
index ≡ side - 1 mod ``P``) are its *phase mates*; ``phase_match`` is the distance of the wrap
pair (its two columns, pixel by pixel) to the nearest mate pair, over the median distance of each
mate pair to its nearest other mate (-1: no period, or one that does not divide the side). A
wrap that continues the pattern is one more mate (about 1); a course that jogs at the wrap
matches none (the two columns come from different phases of the pattern).

On objects (through :mod:`mapping.cylinder` / :mod:`mapping.sphere` and
:func:`mapping.filtering.sample`, as a renderer would see it): rings of points
around the cylinder (all heights) and the sphere (latitudes within ±60°), mapped
by ``inverse`` and sampled (mipmapped at the ring's sampling rate, one scale per
octave); the jump across the u = 0 seam is scored against the jumps between the
other neighbours on the rings, as above. Pole pinching: on the sphere the top
(bottom) image row collapses into the north (south) pole, so a small ring around
the pole shows that whole row: ``poles.north`` / ``poles.south`` = colour
variance on the ring of the pole-most texel row / variance of the whole texture
(0 for a constant row; about 1 for an ordinary image, which swirls).

Verdict thresholds (:func:`verdict`)
------------------------------------
A border or seam fails at a scale when its jump is both more than
``Z_LIMIT = 3`` spreads above the interior median (z > 3) **and** larger than every
interior jump, unless its phase match is at most ``PHASE_MATCH = 2.5``: the wrap runs along a
joint of the texture's own period, as the interior's joints do (the stone-block and brick maps of
``../shared/materials`` that tile when looked at: 0.6-2.0; brick_green's normal map, whose wrap
columns differ from its joints': 2.2-21), or its jump is at most ``RATIO_LIMIT = 1.5`` times the
interior median: where the interior jumps are all alike (floor_holes' grid of holes averaged out
at the coarsest scale) a wrap 1.1x their median is many spreads above it and still no seam a
person sees; the photo crops that fail do so at 2.4-475x. For a texture that tiles, the wrap pair is just another
neighbour pair, so its z is a draw from the interior's own distribution (z <= 1
at the 95th percentile); 3 spreads leaves room for the few interior pairs
beyond p95 and for the coarser scales (several tests per texture). Calibration
(all at 3 scales): 33 tileable references — 8 periodic Perlin fBm images, the
random-phase versions (Galerne et al.; periodic by construction) of the 21
shared exemplars and of 3 skimage crops, white noise — all pass, largest z 1.9;
30 photo crops fail in 24 cases: all 9 random 128x128 crops of skimage's brick,
grass and gravel (worst z 5.3 to 13.9) and 15 of 21 crops (3/4 size) of the
shared exemplars; those that pass are crops of small exemplars whose border
jumps stay inside the interior spread (3dgreen, brick, burlap, leather, pool,
rock: z <= 3.0). Tileable outputs of synth.quilt, synth.graphcut,
synth.efros_leung and synth.pixel_fast pass with z <= 2.5. The max rule keeps
regular patterns whose interior edges are as strong as the wrap (a
checkerboard with few squares, where p95 = median) from failing. Poles pinch
when the ratio exceeds ``POLE_LIMIT = 0.05``; pinching is reported but only
fails the verdict with ``strict_poles=True``, since any texture whose first and
last rows are not constant pinches (tileable or not): map such textures on a
sphere with a solid texture or a polar-cap projection
(:func:`mapping.sphere.stereographic_inverse`).

Signatures
----------
- ``tiling_scores(texture, *, scales=3, max_rows=256) -> dict`` (JSON-serialisable)
- ``verdict(scores, *, strict_poles=False, z_limit=Z_LIMIT, pole_limit=POLE_LIMIT) -> (bool, list[str])``

References
----------
V. Kwatra, A. Schödl, I. Essa, G. Turk, A. Bobick, "Graphcut textures", SIGGRAPH 2003
(tileable output by wrap-around seams).
B. Galerne, Y. Gousseau, J.-M. Morel, "Random phase textures", IEEE TIP 20(1), 2011
(periodic references).
"""
from __future__ import annotations

import numpy as np

from texcore.arrays import as_image
from texcore.resample import area_resize

from . import cylinder, filtering, sphere

__all__ = ["tiling_scores", "verdict", "visible_seam", "seam_at", "Z_LIMIT", "POLE_LIMIT", "MIN_PAIRS", "PERIODIC",
           "PHASE_MATCH", "RATIO_LIMIT"]

Z_LIMIT = 3.0
POLE_LIMIT = 0.05
MIN_PAIRS = 24
MIN_SIDE = 16
PERIODIC = 0.5
PHASE_MATCH = 2.5
RATIO_LIMIT = 1.5
#: Mate pairs and rows compared by :func:`_phase_match` at most (evenly spread).
_MATES, _ROWS = 16, 256


def _period(interior: np.ndarray) -> int | None:
    """The period of the jump sequence: the strongest local peak of its (unbiased, normalised)
    autocorrelation at lags 2 to a third of its length, when it reaches ``PERIODIC``."""
    x = interior - interior.mean()
    n = x.size
    if n < 12 or not x.std() > 0:
        return None
    f = np.fft.rfft(x, 2 * n)
    a = np.fft.irfft(f * np.conj(f), 2 * n)[:n] / (x @ x) * n / (n - np.arange(n))
    lags = np.arange(2, n // 3)
    peaks = lags[(a[lags] >= a[lags - 1]) & (a[lags] >= a[lags + 1]) & (a[lags] >= PERIODIC)]
    return int(peaks[np.argmax(a[peaks])]) if peaks.size else None


def _phase_match(vals: np.ndarray, interior: np.ndarray) -> float:
    """``phase_match`` of the wrap pair of ``vals`` (R, N, C), whose pair jumps are ``interior``
    (see the module docstring); -1 without a period that divides N."""
    N = vals.shape[1]
    P = _period(interior)
    if P is None or N % P:
        return -1.0
    mates = np.arange((N - 1) % P, N - 1, P)
    if mates.size < 2:
        return -1.0
    mates = mates[np.linspace(0, mates.size - 1, min(mates.size, _MATES)).astype(int)]
    rows = vals[::max(1, vals.shape[0] // _ROWS)]
    prof = np.stack([rows[:, mates], rows[:, mates + 1]], axis=1)  # (r, 2, M, C)
    wrap = np.stack([rows[:, N - 1], rows[:, 0]], axis=1)  # (r, 2, C)
    d = ((prof[:, :, :, None] - prof[:, :, None]) ** 2).mean(axis=(0, 1, 4))  # (M, M)
    np.fill_diagonal(d, np.inf)
    ref = float(np.median(d.min(axis=1)))
    dw = float(((prof - wrap[:, :, None]) ** 2).mean(axis=(0, 1, 3)).min())
    return dw / max(ref, 1e-12)


def _pair_stats(interior: np.ndarray, wrap: float, phase_match: float = -1.0) -> dict:
    """Score one wrap jump against the interior jumps (1-D array)."""
    return _pair_stats_many(np.asarray(interior)[None], np.array([wrap]), phase_match)[0]


def _pair_stats_many(interior: np.ndarray, wrap: np.ndarray, phase_match: float = -1.0) -> list[dict]:
    """:func:`_pair_stats` of P wrap jumps (P,) against their interiors (P, N) at once."""
    med = np.median(interior, axis=-1)
    q95 = np.quantile(interior, 0.95, axis=-1)
    mx = interior.max(axis=-1)
    spread = np.maximum(np.maximum(q95 - med, 0.01 * med), 1e-12)
    # Finite even for a constant interior, so the scores stay valid JSON.
    ratio = np.where(med > 0, wrap / np.where(med > 0, med, 1.0), np.where(wrap <= 1e-12, 1.0, wrap / 1e-12))
    z = (wrap - med) / spread
    percentile = (interior < wrap[:, None]).mean(axis=-1) * 100.0
    exceeds = wrap > mx * (1 + 1e-6) + 1e-12
    return [{"wrap_msj": float(wrap[i]), "interior_median": float(med[i]), "interior_p95": float(q95[i]),
             "interior_max": float(mx[i]), "ratio": float(ratio[i]), "z": float(z[i]),
             "percentile": float(percentile[i]), "exceeds_max": bool(exceeds[i]),
             "phase_match": float(phase_match)} for i in range(len(wrap))]


def _ring_jumps(vals: np.ndarray) -> tuple[np.ndarray, float]:
    """vals (R, N, C) sampled around rings; the last-to-first pair crosses the seam."""
    d = vals[:, 1:] - vals[:, :-1]
    interior = (d * d).mean(axis=(0, 2))
    s = vals[:, 0] - vals[:, -1]
    return interior, float((s * s).mean())


def _texture_space(img: np.ndarray, scales: int) -> dict:
    out = {}
    for name, arr in (("u", img), ("v", img.transpose(1, 0, 2))):
        rows = []
        cur = arr
        for k in range(scales):
            if k > 0 and cur.shape[1] - 1 < MIN_PAIRS:
                break
            c = cur.astype(np.float64)
            interior, wrap = _ring_jumps(c)
            st = _pair_stats(interior, wrap, _phase_match(c, interior))
            st["scale"] = 2 ** k
            rows.append(st)
            cur = area_resize(cur, cur.shape[0], cur.shape[1] // 2)
        out[name] = _summarise(rows)
    return out


def _summarise(rows: list[dict]) -> dict:
    first = dict(rows[0])
    first.pop("scale", None)
    first["scales"] = rows
    first["worst_z"] = max(r["z"] for r in rows)
    return first


def _object_seam(pyr: filtering.MipMap, surf, v_range, scales: int, max_rows: int) -> dict:
    h, w = pyr.shape
    rows = []
    for k in range(scales):
        n = w // 2 ** k
        if k > 0 and n - 1 < MIN_PAIRS:
            break
        nr = max(1, min(max_rows, h // 2 ** k))
        lo, hi = v_range
        vv = lo + (hi - lo) * (np.arange(nr) + 0.5) / nr
        uu = (np.arange(n) + 0.5) / n
        pts = surf.forward(uu[None, :], vv[:, None])
        u, v = surf.inverse(pts)
        # The ring samples every 1/n of a turn: a renderer at that rate would use
        # a footprint of 1/n in u (and a row spacing in v).
        vals = filtering.sample(pyr, u, v, filter="mipmap", wrap="repeat",
                                dudx=1.0 / n, dvdx=0.0, dudy=0.0, dvdy=(hi - lo) / nr)
        vals = vals.reshape(nr, n, -1).astype(np.float64)
        interior, wrap = _ring_jumps(vals)
        st = _pair_stats(interior, wrap, _phase_match(vals, interior))
        st["scale"] = 2 ** k
        rows.append(st)
    return _summarise(rows)


def _poles(tex: np.ndarray) -> dict:
    h, w = tex.shape[:2]
    total = float(tex.astype(np.float64).reshape(-1, tex.shape[2]).var(axis=0).sum())
    uu = (np.arange(w) + 0.5) / w
    out = {}
    for name, v0 in (("north", 1.0 - 0.5 / h), ("south", 0.5 / h)):
        pts = sphere.forward(uu, np.full_like(uu, v0))
        u, v = sphere.inverse(pts)
        ring = filtering.sample(tex, u, v, filter="bilinear", wrap="repeat").reshape(w, -1)
        var = float(ring.astype(np.float64).var(axis=0).sum())
        out[name] = var / total if total > 0 else 0.0
    out["ring_colatitude_deg"] = float(np.degrees(np.pi * 0.5 / h))
    return out


def tiling_scores(texture, *, scales: int = 3, max_rows: int = 256) -> dict:
    """Measure how well ``texture`` tiles, in texture space and on a cylinder and a sphere.

    Parameters
    ----------
    texture : array_like (H, W) or (H, W, C), float in [0, 1] (or integer)
        At least 16 x 16.
    scales : int
        Number of scales (1, 2, 4, ...) for the border and seam scores.
    max_rows : int
        Rings sampled per object and scale (evenly spaced in v).

    Returns
    -------
    dict
        ``{"shape", "u", "v", "cylinder_seam", "sphere_seam", "poles", "thresholds"}``;
        each of u, v, cylinder_seam, sphere_seam has ``wrap_msj``,
        ``interior_median``, ``interior_p95``, ``interior_max``, ``ratio``, ``z``,
        ``percentile``, ``exceeds_max`` (at scale 1), ``worst_z`` and
        ``scales`` (the same per scale); poles has ``north``, ``south`` (variance
        ratios). See the module docstring for definitions.

    Examples
    --------
    >>> from mapping.procedural import periodic_noise
    >>> s = tiling_scores(periodic_noise(64, period=4))
    >>> verdict(s)[0]
    True

    References
    ----------
    V. Kwatra et al., "Graphcut textures", SIGGRAPH 2003.
    """
    img, _ = as_image(texture, name="texture")
    h, w = img.shape[:2]
    if h < MIN_SIDE or w < MIN_SIDE:
        raise ValueError(f"texture is {h}x{w}; tiling needs at least {MIN_SIDE}x{MIN_SIDE} pixels")
    if not isinstance(scales, int) or scales < 1:
        raise ValueError(f"scales must be an int >= 1, got {scales!r}")
    scores = {"shape": [h, w]}
    scores.update(_texture_space(img, scales))
    # A pyramid of its own, not filtering.pyramid's cache: a batch's or a report's checks of new
    # outputs kept the last four there (130 MiB of a worker's memory at 1024 px).
    pyr = filtering.MipMap(img)
    scores["cylinder_seam"] = _object_seam(pyr, cylinder, (0.0, 1.0), scales, max_rows)
    scores["sphere_seam"] = _object_seam(pyr, sphere, (1.0 / 6.0, 5.0 / 6.0), scales, max_rows)
    scores["poles"] = _poles(img)
    scores["thresholds"] = {"z": Z_LIMIT, "pole": POLE_LIMIT}
    return scores


_LABELS = {
    "u": "left/right border (u wrap)",
    "v": "top/bottom border (v wrap)",
    "cylinder_seam": "cylinder seam at u = 0",
    "sphere_seam": "sphere seam at u = 0",
}


def visible_seam(row: dict, z_limit: float = Z_LIMIT) -> bool:
    """Whether one scale's wrap jump is a seam a person sees: z above ``z_limit``, above every
    interior jump, more than ``RATIO_LIMIT`` times their median, and not along a joint of the
    texture's own period (see the module docstring).

    ``row``: one entry of ``tiling_scores(texture)[check]["scales"]`` (or of
    :func:`mapping.wang.check_set`'s seams).
    """
    return bool(row["z"] > z_limit and row["exceeds_max"] and row["ratio"] > RATIO_LIMIT
                and not 0.0 <= row.get("phase_match", -1.0) <= PHASE_MATCH)


def seam_at(scores: dict, check: str, z_limit: float = Z_LIMIT) -> bool:
    """Whether one check of :func:`tiling_scores` (``"u"``, ``"v"``, ``"cylinder_seam"``,
    ``"sphere_seam"``) shows a seam a person sees at any scale (:func:`visible_seam`).

    >>> from mapping.procedural import periodic_noise
    >>> seam_at(tiling_scores(periodic_noise(64, period=4)), "u")
    False
    """
    return any(visible_seam(row, z_limit) for row in scores[check]["scales"])


def verdict(scores: dict, *, strict_poles: bool = False, z_limit: float = Z_LIMIT,
            pole_limit: float = POLE_LIMIT) -> tuple[bool, list[str]]:
    """Decide from :func:`tiling_scores` whether the texture tiles, with one reason per check.

    A border/seam fails when, at any scale, z > ``z_limit``, the jump exceeds
    every interior jump and is more than ``RATIO_LIMIT`` times their median, unless
    the wrap matches its phase of the texture's own period (``0 <= phase_match <=
    PHASE_MATCH``: it runs along a joint, as the interior's joints do). Pole
    pinching (ratio > ``pole_limit``) fails only with ``strict_poles``.

    Returns
    -------
    tiles : bool
    reasons : list of str, one line per check, starting with "ok" or "FAIL" ("note" for poles)

    Examples
    --------
    >>> import numpy as np
    >>> ramp = np.tile(np.linspace(0, 1, 64, dtype=np.float32), (64, 1))
    >>> ok, why = verdict(tiling_scores(ramp)); ok, why[0][:4]
    (False, 'FAIL')
    """
    tiles = True
    reasons = []
    for key, label in _LABELS.items():
        s = scores[key]
        high = [r for r in s["scales"] if r["z"] > z_limit and r["exceeds_max"]]
        strong = [r for r in high if r["ratio"] > RATIO_LIMIT]
        bad = [r for r in s["scales"] if visible_seam(r, z_limit)]
        worst = max(bad or s["scales"], key=lambda r: r["z"])
        msg = (f"{label}: jump {worst['ratio']:.2f}x the interior median, z={worst['z']:.1f} "
               f"(limit {z_limit:g}), percentile {worst['percentile']:.0f} at scale {worst['scale']}")
        if bad:
            tiles = False
            reasons.append("FAIL " + msg + ", above every interior jump: visible seam")
        elif strong:
            reasons.append("ok   " + msg + ", along a joint of the texture's own period (phase match "
                           f"{max(r['phase_match'] for r in strong):.2f}, limit {PHASE_MATCH:g})")
        elif high:
            reasons.append("ok   " + msg + f", above the interior's narrow spread but at most {RATIO_LIMIT:g}x "
                           "its median: no visible seam")
        else:
            reasons.append("ok   " + msg)
    p = scores["poles"]
    for pole in ("north", "south"):
        val = p[pole]
        pinch = val > pole_limit
        if pinch and strict_poles:
            tiles = False
        tag = ("FAIL" if strict_poles else "note") if pinch else "ok  "
        reasons.append(
            f"{tag} sphere {pole} pole: ring variance {val:.3f} of the texture's (limit {pole_limit:g})"
            + (": pinches into a swirl (first/last row not constant)" if pinch else "")
        )
    return tiles, reasons
