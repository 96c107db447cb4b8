"""The one nearest-patch engine of the metrics and the detectors (private).

``nearest_ssd`` is exact: matrix products in float32 blocks (``||a||^2 - 2 a.b + ||b||^2``) rank
each block, its best candidate is re-measured in float64 and exact duplicates are found by hashing,
so a verbatim copy scores exactly 0 (:mod:`synth.metrics.patches`, the garbage score).
``nearest_rows`` is exact too, for the structure scores' descriptor rows (:mod:`synth.detect.structure`):
float32 ranking, the best candidate re-measured in float64, and rows skipped that a lower bound
rules out.
"""
from __future__ import annotations

import functools
from contextlib import nullcontext

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from texcore.blas import run_split, single_thread_blas, worker_threads

__all__ = ["patch_view", "grid", "gather", "row_hash", "nearest_ssd", "nearest_rows"]

# Blocks of the distance matrix (1024 x 8192 float32 = 32 MiB): large enough for
# threaded BLAS to pay off, small enough to stay in the last-level cache.
_QBLOCK = 1024


_DBLOCK = 8192
_HASH_BLOCK = 2048


# Queries are gathered this many at a time (65536 x 147 float32 = 38 MiB).
_QSUPER = 1 << 16


# Database patches are cached across query blocks up to this many bytes.
_DB_CACHE_BYTES = 256 << 20

# Searches with fewer query rows than this run their products on one BLAS thread:
# waking OpenBLAS's threads for a thin product costs more than the product (texcore.blas;
# the detectors' 192-512-query searches took 5-8x the CPU time on two threads). Always
# one thread, not the machine's count: OpenBLAS may split a thin product differently on
# more threads and move its last float32 bits, and the scores must be the same everywhere.
_THIN = 1024


def _blas_for(rows: int):
    return single_thread_blas() if rows < _THIN else nullcontext()


def patch_view(img: np.ndarray, p: int, wrap: bool) -> np.ndarray:
    """All p x p patches, (ny, nx, C, p, p), as a view (wrap: one per pixel)."""
    if wrap:
        img = np.pad(img, ((0, p - 1), (0, p - 1), (0, 0)), mode="wrap")
    return sliding_window_view(img, (p, p), axis=(0, 1))


def grid(ny: int, nx: int, stride: int = 1):
    ys, xs = np.meshgrid(np.arange(0, ny, stride), np.arange(0, nx, stride), indexing="ij")
    return ys.ravel(), xs.ravel()


_GATHER_ROWS = 2048


def gather(view: np.ndarray, ys: np.ndarray, xs: np.ndarray) -> np.ndarray:
    # Indexing a patch view keeps the image's (y, x, C) order in memory, so flattening the
    # whole gather to rows would copy it (a 16384-patch database is 9.6 MB, and two at once
    # were the judgement's peak from a 1024 px exemplar): gathered in chunks into the rows.
    n = len(ys)
    rows = np.empty((n,) + view.shape[2:], view.dtype)
    for i in range(0, n, _GATHER_ROWS):
        rows[i:i + _GATHER_ROWS] = view[ys[i:i + _GATHER_ROWS], xs[i:i + _GATHER_ROWS]]
    rows = rows.reshape(n, -1)
    # "+ 0" turns -0.0 into +0.0 so that equal values have equal bytes for hashing.
    if rows.dtype != np.float32:
        return rows + np.float32(0.0)
    rows += np.float32(0.0)
    return rows


_HASH_MULT = None


def row_hash(rows: np.ndarray) -> np.ndarray:
    """A 64-bit hash of each float32 row's bytes (collisions are verified)."""
    global _HASH_MULT
    d = rows.shape[1]
    if _HASH_MULT is None or _HASH_MULT.size < d:
        rng = np.random.default_rng(0x5EED)
        _HASH_MULT = rng.integers(1, 2**63, size=max(d, 1024), dtype=np.uint64) | np.uint64(1)
    bits = rows.view(np.uint32).astype(np.uint64)
    with np.errstate(over="ignore"):
        return (bits * _HASH_MULT[:d]).sum(axis=1, dtype=np.uint64)


def nearest_ssd(query_view, qy, qx, db_view, dy, dx) -> np.ndarray:
    """Exact smallest sum of squared differences from each query patch to the database.

    Each (query block, database block) pair is ranked with one float32 GEMM
    (``-2 q.b + ||b||^2``; ``||q||^2`` is constant per query); the block's best
    candidate is re-measured directly in float64, so the result is a true
    distance of a real database patch and exceeds the exact minimum by at most
    the float32 ranking error (about 1e-5 on the sum of squares of centred
    patches, below the gap between distinct 8-bit patches). Exact duplicates are
    then found by hashing, so a verbatim copy gives exactly 0.
    """
    nq, nd = qy.size, dy.size
    best = np.full(nq, np.inf)
    if nq == 0 or nd == 0:
        return best
    with _blas_for(nq):
        return _nearest_ssd(query_view, qy, qx, db_view, dy, dx, best)


def _nearest_ssd(query_view, qy, qx, db_view, dy, dx, best):
    nq, nd = qy.size, dy.size
    # Centring on the database mean shrinks the norms and so the GEMM's rounding.
    step = max(1, nd // 4096)
    mu = gather(db_view, dy[::step], dx[::step]).mean(axis=0, dtype=np.float64).astype(np.float32)

    max_bn = 0.0

    def db_block(j0):
        nonlocal max_bn
        b = gather(db_view, dy[j0:j0 + _DBLOCK], dx[j0:j0 + _DBLOCK])
        bc = b - mu
        bn = np.einsum("ij,ij->i", bc, bc)
        max_bn = max(max_bn, float(bn.max()))
        return b, bc, bn

    dim = mu.size
    # Gather queries in super-blocks of at most ~64 MiB (many channels, big patches).
    qsuper = max(_QBLOCK, min(_QSUPER, (64 << 20) // (4 * dim)) // _QBLOCK * _QBLOCK)
    if _ROWS_PRUNED <= nq < _THIN and nd * dim * 4 <= _DB_CACHE_BYTES:
        # A thin search (the detectors' 512 output patches): one candidate per query from the
        # pruned ranking of nearest_rows, re-measured in float64 as below.
        # The queries and the database centred in place (the same float32 values as q - mu), the
        # database gathered in its projection's order: the queries and the picked rows are gathered
        # again below, so no uncentred or unsorted copy is held beside them (9.6 MB each for a
        # 16384-patch database; a 1024 px exemplar's reference held three such arrays at once).
        qc = gather(query_view, qy, qx)
        qc -= mu

        def centred(sel):
            rows = gather(db_view, dy[sel], dx[sel])
            rows -= mu
            return rows

        bc, *sort = _sorted_database(centred, nd)
        max_bn = float(np.einsum("ij,ij->i", bc, bc).max())
        pick = _pruned_pick(qc, bc, *sort)
        del bc
        qn = np.einsum("ij,ij->i", qc, qc).astype(np.float64)
        del qc
        diff = gather(query_view, qy, qx).astype(np.float64) - gather(db_view, dy[pick], dx[pick])
        best[:] = np.einsum("ij,ij->i", diff, diff)
        return _exact_duplicates(query_view, qy, qx, db_view, dy, dx, best, qn, max_bn, qsuper, dim)
    cache = nd * dim * 8 <= _DB_CACHE_BYTES and nq > qsuper
    cached = {}
    qn = np.empty(nq)
    for s0 in range(0, nq, qsuper):
        q = gather(query_view, qy[s0:s0 + qsuper], qx[s0:s0 + qsuper])
        qm2 = q - mu
        qn[s0:s0 + len(q)] = np.einsum("ij,ij->i", qm2, qm2)
        qm2 *= -2.0  # in place: the same float32 products as -2.0 * (q - mu), one copy fewer
        sbest = best[s0:s0 + len(q)]
        for j0 in range(0, nd, _DBLOCK):
            if cache:
                if j0 not in cached:
                    cached[j0] = db_block(j0)
                b, bc, bn = cached[j0]
            else:
                b, bc, bn = db_block(j0)
            bct = bc.T  # BLAS reads the transpose in place
            for i0 in range(0, len(q), _QBLOCK):
                d = qm2[i0:i0 + _QBLOCK] @ bct
                d += bn
                arg = np.argmin(d, axis=1)
                diff = q[i0:i0 + _QBLOCK].astype(np.float64) - b[arg]
                exact = np.einsum("ij,ij->i", diff, diff)
                np.minimum(sbest[i0:i0 + _QBLOCK], exact, out=sbest[i0:i0 + _QBLOCK])

    return _exact_duplicates(query_view, qy, qx, db_view, dy, dx, best, qn, max_bn, qsuper, dim)


def _exact_duplicates(query_view, qy, qx, db_view, dy, dx, best, qn, max_bn, qsuper, dim):
    """``best`` with 0 for the queries that have an exact duplicate in the database."""
    nd = dy.size
    # Exact duplicates the float32 ranking may have missed among near-ties. A
    # missed duplicate leaves ``best`` within twice the GEMM's rounding bound
    # (Higham: |error| <= D u (||q||^2 + ||b||^2) for centred patches), so only
    # queries below that bound need the hash lookup.
    tol = 4.0 * dim * 2.0**-24 * (qn + max_bn) + 1e-12
    todo = np.flatnonzero((best > 0) & (best <= tol))
    if todo.size:
        # Hashed _HASH_BLOCK rows at a time: each row's hash is its own, and the uint64
        # temporaries of a block are 4x its float32 rows.
        hashes = np.concatenate([
            row_hash(gather(db_view, dy[j0:j0 + _HASH_BLOCK], dx[j0:j0 + _HASH_BLOCK]))
            for j0 in range(0, nd, _HASH_BLOCK)])
        order = np.argsort(hashes, kind="stable")
        hashes = hashes[order]
        for i0 in range(0, todo.size, qsuper):
            idx = todo[i0:i0 + qsuper]
            q = gather(query_view, qy[idx], qx[idx])
            h = row_hash(q)
            at = np.minimum(np.searchsorted(hashes, h), hashes.size - 1)
            hit = hashes[at] == h
            if hit.any():
                cand = order[at[hit]]
                b = gather(db_view, dy[cand], dx[cand])
                same = (b == q[hit]).all(axis=1)
                best[idx[hit][same]] = 0.0
    return best


def nearest_rows(q: np.ndarray, db: np.ndarray) -> np.ndarray:
    """RMS distance (per sample) from each row of q to its nearest row of db.

    Exact up to float rounding: candidates are ranked with float32 matrix
    products (``-2 q.d + ||d||^2``) and each query's best candidate is
    re-measured in float64, so a row that occurs in db scores 0. Rows of db
    that cannot be nearest are skipped: for a unit vector ``u``,
    ``(u.q - u.d)^2 <= ||q - d||^2`` (Cauchy-Schwarz), so with db sorted by
    ``u.d`` (``u`` its principal axis), only the rows whose projection lies
    within ``sqrt(U)`` of the query's can beat a squared distance ``U``
    already found (``U`` from the rows of nearby projection first, plus the
    float32 ranking's rounding bound). Copied content finds its own row at
    once and skips nearly all the others.
    """
    if len(q) == 0 or len(db) == 0:
        return np.zeros(len(q))
    # Blocks of at most _ROWS_QBLOCK query rows: thin products, on one BLAS thread.
    with single_thread_blas():
        return _nearest_rows(q, db)


# Query rows per block of nearest_rows (sorted by projection, so a block's rows lie close),
# database rows of its first guess and per product; searches of fewer query rows than
# _ROWS_PRUNED rank every row (sorting the database would cost more than it saves).
_ROWS_QBLOCK = 128
_ROWS_FIRST = 1024
_ROWS_DBLOCK = 1024
_ROWS_PRUNED = 256
# Rows projected at a time: 8192 rows' centred and float64 copies (14 MB for 7 px RGB patches) were
# freed into the heap at each step and ratcheted a 1024 px exemplar's judgement up by 8 MB. (BLAS may
# round another chunking's keys in the last bits; the pruning bound allows for any key rounding.)
_PROJECT_ROWS = 2048


def _nearest_rows(q: np.ndarray, db: np.ndarray) -> np.ndarray:
    mu = db.mean(axis=0)
    if len(q) < _ROWS_PRUNED:
        return _measure(q, db, _nearest_pick(q - mu, db - mu))

    def centred(sel):
        rows = db[sel]  # a view for a slice, a copy (centred in place) for indices
        return rows - mu if isinstance(sel, slice) else np.subtract(rows, mu, out=rows)

    # The centred database made sorted at once: not an unsorted centred copy beside it
    # (a fill's 65k-patch database: 14 MB each).
    return _measure(q, db, _pruned_pick(q - mu, *_sorted_database(centred, len(db))))


def _sorted_database(centred, n: int):
    """(rows, keys, order, axis) for :func:`_pruned_pick`: the centred database sorted by its
    projection on its principal axis, from ``centred(sel)``, its centred rows at a slice or an
    index array (made for the sorted order directly: no centred copy of the whole in any other
    order). The same numbers as :func:`_nearest_pick` computes from the centred database."""
    axis = _principal_axis(centred(slice(None, None, _axis_step(n))))
    dkey = np.concatenate([_project(centred(slice(j, j + _PROJECT_ROWS)), axis)
                           for j in range(0, n, _PROJECT_ROWS)])
    order = np.argsort(dkey, kind="stable")
    return centred(order), dkey[order], order, axis


def _nearest_pick(q: np.ndarray, db: np.ndarray) -> np.ndarray:
    """The row of db nearest each row of q by float32 ranking (both centred on db's mean)."""
    nq, nd = len(q), len(db)
    if nq < _ROWS_PRUNED:
        # -2 q: scaling by a power of two is exact, so (-2 q).d is -2 (q.d) bit for bit.
        q2 = np.float32(-2.0) * q
        dn = np.einsum("ij,ij->i", db, db)
        everyone = np.arange(nq)

        def scan(starts):
            best, arg = _rank(q2, db, dn, starts[0], min(nd, starts[0] + _ROWS_DBLOCK))
            for j in starts[1:]:
                _update(best, arg, everyone, *_rank(q2, db, dn, j, min(nd, j + _ROWS_DBLOCK)))
            return best, arg

        # The database's blocks in order, split into runs scanned by separate threads; a
        # later run's pick replaces an earlier one's only when strictly better, as in one scan.
        parts = _split(list(range(0, nd, _ROWS_DBLOCK)), nq * nd, scan)
        best, arg = parts[0]
        for b, a in parts[1:]:
            _update(best, arg, everyone, b, a)
        return arg
    return _pruned_pick(q, *_sorted_database(db.__getitem__, nd))


def _pruned_pick(q: np.ndarray, db: np.ndarray, dkey: np.ndarray, order: np.ndarray, axis: np.ndarray):
    """:func:`_nearest_pick`'s pruned search on the database sorted by its projection on
    ``axis`` (``dkey``, ascending; ``order``: the sorted rows' original indices)."""
    nq, nd = len(q), len(db)
    dim = q.shape[1]
    dn = np.einsum("ij,ij->i", db, db)
    qkey = _project(q, axis)
    qn = np.einsum("ij,ij->i", q, q).astype(np.float64)
    # Higham's bound on the float32 ranking error of a (centred) pair, doubled: a row skipped by the
    # projection bound is farther than the found distance by more than the ranking could misjudge.
    tol = 4.0 * dim * 2.0 ** -24 * (qn + float(dn.max())) + 1e-12
    pick = np.empty(nq, np.intp)
    qorder = np.argsort(qkey, kind="stable")
    first = min(nd, _ROWS_FIRST)

    def blocks(starts):
        for i0 in starts:
            _pruned_block(qorder[i0:i0 + _ROWS_QBLOCK])

    def _pruned_block(rows):
        qm, qr = qkey[rows], qn[rows] + tol[rows]
        q2 = np.float32(-2.0) * q[rows]
        mid = int(np.searchsorted(dkey, float(np.median(qm))))
        left = min(max(0, mid - first // 2), nd - first)
        right = left + first
        best, arg = _rank(q2, db, dn, left, right)
        # Then outwards, a block of rows at a time, each for the queries whose reach (from their
        # best so far: it only shrinks) still covers the block's nearest projection.
        while left > 0 or right < nd:
            reach = np.sqrt(np.maximum(best + qr, 0.0)) * (1 + 1e-6) + 1e-9
            grew = False
            if left > 0:
                sel = np.flatnonzero(qm - reach <= dkey[left - 1])
                if sel.size:
                    j0 = max(0, left - _ROWS_DBLOCK)
                    _update(best, arg, sel, *_rank(q2[sel], db, dn, j0, left))
                    left, grew = j0, True
                else:
                    left = 0
            if right < nd:
                sel = np.flatnonzero(qm + reach >= dkey[right])
                if sel.size:
                    j1 = min(nd, right + _ROWS_DBLOCK)
                    _update(best, arg, sel, *_rank(q2[sel], db, dn, right, j1))
                    right, grew = j1, True
                else:
                    right = nd
            if not grew:
                break
        pick[rows] = order[arg]

    # Each block of queries searches on its own and writes its own rows: threads
    # splitting the blocks give the same picks.
    _split(list(range(0, nq, _ROWS_QBLOCK)), nq * nd, blocks)
    return pick


#: Row pairs (queries x database) from which a search is split over threads.
_SPLIT_PAIRS = 1 << 21


def _split(starts: list, pairs: int, fn):
    """``fn(run)`` for consecutive runs of ``starts``, over up to 2 threads
    (:func:`texcore.blas.worker_threads`, each on one BLAS thread) when the search
    compares ``pairs`` rows or more; the results in order."""
    n = worker_threads(None, 2) if pairs >= _SPLIT_PAIRS and len(starts) > 1 else 1
    runs = [starts[i * len(starts) // n:(i + 1) * len(starts) // n] for i in range(n)]
    return run_split([functools.partial(fn, r) for r in runs], n)


def _axis_step(n: int) -> int:
    """The stride of the database rows that :func:`_principal_axis` is estimated from."""
    return max(1, n // 1024)


def _principal_axis(sample: np.ndarray) -> np.ndarray:
    """A unit vector (float64) near the principal axis of a database, from ``sample``, every
    :func:`_axis_step`-th of its rows: power iterations from the uniform axis.

    Any unit vector ``u`` bounds a distance, ``(u.(q - d))^2 <= ||q - d||^2``; along the
    principal axis the projections spread most, so the bound prunes most (the uniform
    axis, a row's mean, pruned half as well on coarse patches of a brick photo). Estimated
    from at most 1024 rows, by a few power iterations (an eigensolver took 2 ms at 147
    columns; the bound holds for any axis, so no convergence is needed).
    """
    sample = sample.astype(np.float64)
    d = sample.shape[1]
    u = np.full(d, 1.0)
    for _ in range(8):
        u = sample.T @ (sample @ u)
        n = np.sqrt(u @ u)
        if not n > 0:
            return np.full(d, 1.0 / np.sqrt(d))
        u /= n
    return u


def _project(rows: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """``rows @ axis`` in float64, :data:`_PROJECT_ROWS` rows at a time (no float64 copy of a
    large database)."""
    return np.concatenate([rows[j:j + _PROJECT_ROWS].astype(np.float64) @ axis
                           for j in range(0, len(rows), _PROJECT_ROWS)])


def _measure(q: np.ndarray, db: np.ndarray, pick: np.ndarray) -> np.ndarray:
    """RMS distance in float64 from each row of q to its chosen row of db (0 for an equal row)."""
    diff = q.astype(np.float64) - db[pick]
    return np.sqrt(np.einsum("ij,ij->i", diff, diff) / q.shape[1])


def _update(best, arg, sel, b, barg) -> None:
    """Keep the better of the best so far and a block's (the earlier row on a tie)."""
    better = b < best[sel]
    best[sel[better]], arg[sel[better]] = b[better], barg[better]


def _rank(q2: np.ndarray, db: np.ndarray, dn: np.ndarray, j0: int, j1: int):
    """Smallest ``dn - 2 q.d`` of each row of ``q2`` (``-2 q``) over db rows j0:j1, and its row."""
    d = q2 @ db[j0:j1].T
    d += dn[None, j0:j1]
    arg = np.argmin(d, axis=1)
    return d[np.arange(len(d)), arg].astype(np.float64), arg + j0
