"""Content-matched quality: patch coherence and completeness per content class, at the exemplar's class shares.

Plain coherence is a mean over the output's patches, so an output that leaves
out hard, rare content (a smoke photo's bright wisps) scores *better* for it.
Here the exemplar's pixels are split into ``k`` content classes by k-means in
an appearance space (local mean colour and local contrast), every output
pixel is given its nearest class, and each class is scored on its own; the
classes are then weighted by the *exemplar's* shares. Where the output holds
less of a class than the exemplar, the missing share is charged the class's
completeness (how far that exemplar content is from anything in the output),
so deleting a class costs what it looks like: its content is not there.
"""
from __future__ import annotations

import cv2
import numpy as np

from texcore import make_rng

from ._checks import _effective_patch, _pair, _pos_int
from .._nearest import patch_view
from .patches import _nearest_rms, _sample_positions

__all__ = ["content_classes", "class_matched_quality"]

#: Exemplar pixels the k-means is fitted on (a regular subsample beyond that).
KMEANS_SAMPLES = 20000
#: Lloyd iterations (the classes are coarse; they settle in far fewer).
KMEANS_ITERATIONS = 30
#: Exemplar patches per class for the per-class completeness.
CLASS_QUERIES = 128
#: Side of the box over which the appearance features are averaged.
APPEARANCE_BOX = 5


def _features(img: np.ndarray) -> np.ndarray:
    """Per pixel: the 5x5 mean of each channel and the 5x5 standard deviation of the channel mean."""
    box = (APPEARANCE_BOX, APPEARANCE_BOX)
    mean = np.stack([cv2.blur(img[..., c], box, borderType=cv2.BORDER_REFLECT) for c in range(img.shape[2])],
                    -1)
    g = img.mean(axis=-1)
    var = cv2.blur(g * g, box, borderType=cv2.BORDER_REFLECT) - cv2.blur(g, box, borderType=cv2.BORDER_REFLECT) ** 2
    # Contrast weighs like one more colour channel: a grain class and a flat class of one colour differ.
    return np.concatenate([mean, np.sqrt(np.maximum(var, 0.0))[..., None] * 2.0], -1).reshape(-1, img.shape[2] + 1)


def _kmeans(x: np.ndarray, k: int, rng) -> np.ndarray:
    """Deterministic Lloyd's k-means with k-means++ seeding; centres sorted by their first coordinate sum."""
    x = x.astype(np.float64)
    centres = [x[rng.integers(0, len(x))]]
    for _ in range(1, k):
        d = np.min(((x[:, None, :] - np.array(centres)[None]) ** 2).sum(-1), axis=1)
        total = d.sum()
        centres.append(x[rng.integers(0, len(x))] if total <= 0 else x[rng.choice(len(x), p=d / total)])
    c = np.array(centres)
    for _ in range(KMEANS_ITERATIONS):
        lab = np.argmin(((x[:, None, :] - c[None]) ** 2).sum(-1), axis=1)
        new = np.array([x[lab == j].mean(0) if (lab == j).any() else c[j] for j in range(k)])
        if np.allclose(new, c):
            break
        c = new
    return c[np.argsort(c[:, :-1].sum(1), kind="stable")]


def _assign(feat: np.ndarray, centres: np.ndarray) -> np.ndarray:
    out = np.empty(len(feat), np.int64)
    for i in range(0, len(feat), 1 << 18):  # bounded memory on 4096^2 outputs
        f = feat[i:i + (1 << 18)].astype(np.float64)
        out[i:i + len(f)] = np.argmin(((f[:, None, :] - centres[None]) ** 2).sum(-1), axis=1)
    return out


def content_classes(exemplar, *, k: int = 4, seed=0) -> np.ndarray:
    """The exemplar's ``k`` content classes: k-means centres in the appearance space, ``(k, C + 1)``.

    Parameters
    ----------
    exemplar : ndarray, (h, w) or (h, w, C), float in [0, 1]
    k : int
        Number of classes (3-6 separates the kinds of content of most textures).
    seed : int or numpy.random.Generator
        Seeds the k-means (the same seed gives the same classes).

    Returns
    -------
    ndarray, (k, C + 1)
        Centres sorted by brightness: per channel the local mean, then the local contrast.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.zeros((32, 32), np.float32); ex[:, 16:] = 1
    >>> content_classes(ex, k=2)[:, 0].round(1).tolist()
    [0.0, 1.0]
    """
    ex = _pair(exemplar, exemplar)[0]
    k = _pos_int(k, "k")
    feat = _features(ex)
    step = max(1, len(feat) // KMEANS_SAMPLES)
    return _kmeans(feat[::step], k, make_rng(seed))


def class_matched_quality(output, exemplar, *, k: int = 4, patch: int = 7, tileable: bool = False,
                          exemplar_tileable: bool = False, max_queries: int = 8192, seed=0) -> dict:
    """Coherence and completeness per content class, weighted by the exemplar's class shares.

    Each output and exemplar pixel is given the nearest of the exemplar's
    :func:`content_classes`; a patch belongs to the class of its centre pixel.
    For class ``c`` with exemplar share ``e_c`` and output share ``o_c``:

    * ``coherence[c]``: mean RMS distance (per pixel-channel) from the output's
      class-``c`` patches to their nearest exemplar patch (any class);
    * ``completeness[c]``: mean distance from the exemplar's class-``c`` patches
      to their nearest output patch;
    * matched coherence of the class: ``(min(o_c, e_c) coherence[c] +
      max(0, e_c - o_c) completeness[c]) / e_c``, the output's own class-``c``
      content at up to the exemplar's share, and the share it lacks charged as
      content that is missing.

    ``coherence_matched`` and ``completeness_matched`` weight the classes by
    ``e_c``. A method that deletes rare content raises the rare class's
    completeness and so its matched coherence, where the plain mean
    coherence falls.

    Parameters
    ----------
    output, exemplar : ndarray, (H, W) or (H, W, C), float in [0, 1]
        Same channel count.
    k : int
        Number of content classes (default 4).
    patch : int
        Patch side (default 7).
    tileable, exemplar_tileable : bool
        Output / exemplar wrap around.
    max_queries : int
        Output patches sampled for the coherence (seeded).
    seed : int
        Seeds the k-means and the samples.

    Returns
    -------
    dict
        ``k``; ``exemplar_shares``, ``output_shares``, ``share_ratio`` (output
        over exemplar share), ``coherence``, ``completeness`` and
        ``coherence_matched_per_class`` (lists, one entry per class; a class
        the output lacks has coherence ``None``); ``coherence_matched``,
        ``completeness_matched`` and the plain ``coherence_mean``.

    References
    ----------
    Simakov, Caspi, Shechtman, Irani. Summarizing Visual Data Using
    Bidirectional Similarity. CVPR 2008 (coherence and completeness).
    Lloyd. Least squares quantization in PCM. IEEE Trans. Inf. Theory 1982 (k-means).

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((48, 48), dtype=np.float32) * 0.2
    >>> ex[10:20, 10:20] += 0.7                                 # one rare bright square
    >>> q = class_matched_quality(ex, ex, k=2)
    >>> q["coherence_matched"], q["share_ratio"]
    (0.0, [1.0, 1.0])
    """
    out, ex = _pair(output, exemplar)
    k = _pos_int(k, "k")
    max_queries = _pos_int(max_queries, "max_queries")
    p = _effective_patch(patch, (out, tileable), (ex, exemplar_tileable))
    centres = content_classes(ex, k=k, seed=seed)
    ex_lab = _assign(_features(ex), centres).reshape(ex.shape[:2])
    out_lab = _assign(_features(out), centres).reshape(out.shape[:2])
    e_share = np.bincount(ex_lab.ravel(), minlength=k) / ex_lab.size
    o_share = np.bincount(out_lab.ravel(), minlength=k) / out_lab.size
    r = p // 2

    def centre_class(lab, ys, xs, wrap):
        h, w = lab.shape
        return lab[(ys + r) % h, (xs + r) % w] if wrap else lab[ys + r, xs + r]

    # Coherence: a seeded sample of output patches, split by class afterwards.
    qv = patch_view(out, p, tileable)
    qy, qx = _sample_positions(qv.shape[0], qv.shape[1], 1, max_queries, seed)
    coh_d = _nearest_rms(out, ex, p, q_wrap=tileable, db_wrap=exemplar_tileable, q_pos=(qy, qx))
    coh_c = centre_class(out_lab, qy, qx, tileable)
    # Completeness: up to CLASS_QUERIES exemplar patches of each class, against every output patch.
    ev = patch_view(ex, p, exemplar_tileable)
    ey, ex_ = _sample_positions(ev.shape[0], ev.shape[1], 1, None, seed)
    ec = centre_class(ex_lab, ey, ex_, exemplar_tileable)
    rng = make_rng(seed)
    pick = np.concatenate([
        np.sort(rng.choice(np.flatnonzero(ec == c), min(CLASS_QUERIES, int((ec == c).sum())), replace=False))
        for c in range(k) if (ec == c).any()]).astype(np.int64) if ec.size else np.zeros(0, np.int64)
    comp_d = _nearest_rms(ex, out, p, q_wrap=exemplar_tileable, db_wrap=tileable, q_pos=(ey[pick], ex_[pick]))
    comp_c = ec[pick]

    coherence, completeness, matched = [], [], []
    for c in range(k):
        coh = float(coh_d[coh_c == c].mean()) if (coh_c == c).any() else None
        comp = float(comp_d[comp_c == c].mean()) if (comp_c == c).any() else 0.0
        coherence.append(coh)
        completeness.append(comp)
        e, o = float(e_share[c]), float(o_share[c])
        if e <= 0:
            matched.append(coh if coh is not None else 0.0)
            continue
        shown = min(o, e) * (coh if coh is not None else comp)
        matched.append((shown + max(0.0, e - o) * comp) / e)
    return {
        "k": k,
        "exemplar_shares": e_share.tolist(),
        "output_shares": o_share.tolist(),
        "share_ratio": [float(o / e) if e > 0 else float("inf") for o, e in zip(o_share, e_share)],
        "coherence": coherence,
        "completeness": completeness,
        "coherence_matched_per_class": matched,
        "coherence_matched": float(np.dot(e_share, matched)),
        "completeness_matched": float(np.dot(e_share, completeness)),
        "coherence_mean": float(coh_d.mean()) if coh_d.size else 0.0,
    }
