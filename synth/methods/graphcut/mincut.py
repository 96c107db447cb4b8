"""Minimum s-t cuts of graphs given as vectorised edge arrays.

The graph-cut texture synthesis builds one small graph per placed patch. Graphs
are described by flat arrays so that construction never loops over pixels:

* ``n_nodes`` non-terminal nodes ``0 .. n_nodes - 1``;
* edges ``u[i] -> v[i]`` with capacity ``cap_uv[i]`` and the reverse arc
  ``v[i] -> u[i]`` with capacity ``cap_vu[i]``;
* terminal capacities ``source_cap[j]`` (arc source -> j) and ``sink_cap[j]``
  (arc j -> sink).

A node's label is 0 when it ends on the source side of the minimum cut and 1 on
the sink side. The cut value counts ``source_cap[j]`` for nodes labelled 1,
``sink_cap[j]`` for nodes labelled 0, ``cap_uv`` for edges with ``u`` labelled 0
and ``v`` labelled 1, and ``cap_vu`` for the opposite case. Capacities may be
``np.inf`` (a hard constraint); they are replaced by a finite value larger than
the sum of all finite capacities, so no finite cut ever uses them.

Two solvers: ``"pymaxflow"`` (PyMaxflow, Boykov-Kolmogorov; the engine) and
``"networkx"`` (``networkx.minimum_cut``; the slow reference used in tests).
:func:`brute_force_cut` enumerates every labeling of tiny graphs.
:func:`banded_min_cut` solves a large graph whose nodes lie on a grid coarse to
fine (Lombaert, Sun, Grady, Xu, ICCV 2005): a contracted graph first, then the
full-resolution graph of a band around the coarse cut only.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from texcore.memory import release_freed

__all__ = ["CutResult", "min_cut", "min_cut_chunks", "banded_min_cut", "cut_value", "brute_force_cut", "BACKENDS"]

#: Solver names accepted by :func:`min_cut`.
BACKENDS = ("pymaxflow", "networkx")
_EDGE_CHUNK = 1 << 16
#: Graphs of :func:`min_cut_chunks` with at least this many edges trim the heap first.
_TRIM_EDGES = 1 << 18


@dataclass
class CutResult:
    """A minimum cut: its value and the side of every node (0 source, 1 sink);
    for a banded cut, also the nodes its last pass left free (``free``)."""

    value: float
    labels: np.ndarray
    free: np.ndarray | None = None


def _prepare(n_nodes, u, v, cap_uv, cap_vu, source_cap, sink_cap):
    n = int(n_nodes)
    if n < 0:
        raise ValueError(f"n_nodes must be >= 0, got {n_nodes}")
    u = np.asarray(u, dtype=np.int64).ravel()
    v = np.asarray(v, dtype=np.int64).ravel()
    cap_uv = np.asarray(cap_uv, dtype=np.float64).ravel()
    cap_vu = np.asarray(cap_vu, dtype=np.float64).ravel()
    if not (u.shape == v.shape == cap_uv.shape == cap_vu.shape):
        raise ValueError(
            "u, v, cap_uv and cap_vu must have the same length, got "
            f"{u.size}, {v.size}, {cap_uv.size}, {cap_vu.size}"
        )
    source_cap, sink_cap = _terminals(n, source_cap, sink_cap)
    _check_ends(u, v, n)
    caps = (cap_uv, cap_vu, source_cap, sink_cap)
    big = _big(caps)
    for c in caps:
        c[~np.isfinite(c)] = big
    return n, u, v, cap_uv, cap_vu, source_cap, sink_cap


def _terminals(n, source_cap, sink_cap, in_place=False):
    """Float64 copies of the terminal capacities, or with ``in_place`` the arrays
    themselves where they are float64 vectors of ``n`` already."""
    return tuple(c if in_place and isinstance(c, np.ndarray) and c.dtype == np.float64 and c.shape == (n,)
                 and c.flags.writeable else np.broadcast_to(np.asarray(c, np.float64), (n,)).copy()
                 for c in (source_cap, sink_cap))


def _check_ends(u, v, n):
    if u.size and (u.min() < 0 or v.min() < 0 or u.max() >= n or v.max() >= n):
        raise ValueError(f"edge endpoints must lie in [0, {n - 1}]")


def _big(caps) -> float:
    """The finite stand-in for infinite capacities: more than every finite one together."""
    total = 0.0
    for c in caps:  # one pass: ``caps`` may be a generator of temporary copies
        if np.isnan(c).any() or (c < 0).any():
            raise ValueError("capacities must be non-negative numbers (inf allowed)")
        total += float(c[np.isfinite(c)].sum())
    return 2.0 * total + 1.0


def cut_value(labels, u, v, cap_uv, cap_vu, source_cap, sink_cap) -> float:
    """Value of the cut given by ``labels`` (0 source side, 1 sink side)."""
    lab = np.asarray(labels).astype(bool)
    u = np.asarray(u, np.int64)
    v = np.asarray(v, np.int64)
    val = np.sum(np.asarray(source_cap, np.float64) * lab)
    val += np.sum(np.asarray(sink_cap, np.float64) * ~lab)
    val += np.sum(np.asarray(cap_uv, np.float64) * (~lab[u] & lab[v]))
    val += np.sum(np.asarray(cap_vu, np.float64) * (lab[u] & ~lab[v]))
    return float(val)


def _solve_pymaxflow(n, u, v, cap_uv, cap_vu, source_cap, sink_cap):
    import maxflow

    g = maxflow.Graph[float](n, max(u.size, 1))
    ids = g.add_nodes(n)
    # In chunks: PyMaxflow converts its arguments at ~30 bytes per edge, which
    # for a whole-exemplar patch was the peak memory of the synthesis. The
    # arcs go in in the same order, so the graph and its cut are the same.
    for i in range(0, u.size, _EDGE_CHUNK):
        j = i + _EDGE_CHUNK
        g.add_edges(u[i:j], v[i:j], cap_uv[i:j], cap_vu[i:j])
    g.add_grid_tedges(ids, source_cap, sink_cap)
    value = g.maxflow()
    labels = g.get_grid_segments(ids).astype(np.uint8)
    return float(value), labels


def _solve_networkx(n, u, v, cap_uv, cap_vu, source_cap, sink_cap):
    import networkx as nx

    S, T = "s", "t"
    cap: dict[tuple, float] = {}

    def add(a, b, c):
        if c > 0:
            cap[(a, b)] = cap.get((a, b), 0.0) + c

    for a, b, c1, c2 in zip(u.tolist(), v.tolist(), cap_uv.tolist(), cap_vu.tolist()):
        add(a, b, c1)
        add(b, a, c2)
    for j, (cs, ct) in enumerate(zip(source_cap.tolist(), sink_cap.tolist())):
        add(S, j, cs)
        add(j, T, ct)
    g = nx.DiGraph()
    g.add_nodes_from([S, T, *range(n)])
    g.add_edges_from((a, b, {"capacity": c}) for (a, b), c in cap.items())
    value, (_, sink_side) = nx.minimum_cut(g, S, T)
    labels = np.zeros(n, np.uint8)
    idx = [j for j in sink_side if j != T]
    labels[idx] = 1
    return float(value), labels


def min_cut(
    n_nodes: int,
    u,
    v,
    cap_uv,
    cap_vu,
    source_cap,
    sink_cap,
    *,
    backend: str = "pymaxflow",
) -> CutResult:
    """Minimum s-t cut of a graph given as edge arrays.

    Parameters
    ----------
    n_nodes : int
        Number of non-terminal nodes.
    u, v : array_like of int, (E,)
        Edge endpoints.
    cap_uv, cap_vu : array_like of float, (E,)
        Capacities of the arcs ``u -> v`` and ``v -> u`` (``np.inf`` allowed).
    source_cap, sink_cap : array_like of float, (n_nodes,) or scalar
        Capacities of the arcs source -> node and node -> sink.
    backend : {"pymaxflow", "networkx"}
        PyMaxflow's Boykov-Kolmogorov solver, or networkx's reference.

    Returns
    -------
    CutResult
        ``value`` (float) and ``labels`` (uint8, 0 = source side, 1 = sink side).
        With ties, the two backends may return different optimal labelings.

    References
    ----------
    Boykov, Kolmogorov. An Experimental Comparison of Min-Cut/Max-Flow Algorithms
    for Energy Minimization in Vision. IEEE TPAMI 26(9), 2004.

    Examples
    --------
    >>> r = min_cut(2, [0], [1], [1.0], [1.0], [5.0, 0.0], [0.0, 5.0])
    >>> r.value, r.labels.tolist()
    (1.0, [0, 1])
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown min-cut backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    args = _prepare(n_nodes, u, v, cap_uv, cap_vu, source_cap, sink_cap)
    if args[0] == 0:
        return CutResult(0.0, np.zeros(0, np.uint8))
    solve = _solve_pymaxflow if backend == "pymaxflow" else _solve_networkx
    value, labels = solve(*args)
    return CutResult(value, labels)


def min_cut_chunks(n_nodes: int, us: list, vs: list, caps_uv: list, caps_vu: list, source_cap, sink_cap, *,
                   backend: str = "pymaxflow") -> CutResult:
    """:func:`min_cut` of edges given as lists of chunks, which are emptied.

    Terminal capacities given as float64 arrays of ``n_nodes`` are used in place
    (their infinite entries become the finite stand-in), not copied: like the
    chunks, they are the caller's to give up.

    The concatenations of ``us``, ``vs``, ``caps_uv`` and ``caps_vu`` are
    :func:`min_cut`'s ``u``, ``v``, ``cap_uv`` and ``cap_vu`` (chunk ``i`` of each
    has one length). PyMaxflow's graph is built a chunk at a time, each dropped
    once added, so a large cut's joined edge arrays (32 B per edge in the solver's
    dtypes) do not exist beside the graph while it is solved (the peak memory of
    a whole-exemplar synthesis). The arcs go in in the same order, so the graph,
    cut and labels are :func:`min_cut`'s; other backends join the chunks first.

    Examples
    --------
    >>> r = min_cut_chunks(3, [[0], [1]], [[1], [2]], [[1.0], [4.0]], [[1.0], [4.0]], [5.0, 0, 0], [0, 0, 5.0])
    >>> r.value, r.labels.tolist()
    (1.0, [0, 1, 1])
    """
    if backend != "pymaxflow":
        joined = [np.concatenate(p, dtype=d) if p else np.zeros(0, d)
                  for p, d in zip((us, vs, caps_uv, caps_vu), (np.int64, np.int64, np.float64, np.float64))]
        for p in (us, vs, caps_uv, caps_vu):
            p.clear()
        return min_cut(n_nodes, *joined, source_cap, sink_cap, backend=backend)
    import maxflow

    n = int(n_nodes)
    if n < 0:
        raise ValueError(f"n_nodes must be >= 0, got {n_nodes}")
    sizes = [np.size(a) for a in us]
    if [[np.size(a) for a in p] for p in (vs, caps_uv, caps_vu)] != [sizes] * 3:
        raise ValueError("the chunks of us, vs, caps_uv and caps_vu must have the same lengths")
    source_cap, sink_cap = _terminals(n, source_cap, sink_cap, in_place=True)
    # The stand-in for inf from the chunks' sums: no joined copy of the capacities (the
    # peak of a large cut). It may differ from min_cut's in the last bits; any value over
    # the finite total gives the same cut and flow.
    big = _big(itertools.chain((np.asarray(c, np.float64) for p in (caps_uv, caps_vu) for c in p),
                               (source_cap, sink_cap)))
    for c in (source_cap, sink_cap):
        c[~np.isfinite(c)] = big
    if n == 0:
        return CutResult(0.0, np.zeros(0, np.uint8))
    large = sum(sizes) >= _TRIM_EDGES
    if large:
        # The heap's free pages back to the system before the graph is built: a large cut
        # is the peak of its placement, so what the placement's search freed would sit
        # under it (texcore.memory.release_freed).
        release_freed()
    g = maxflow.Graph[float](n, max(sum(sizes), 1))
    ids = g.add_nodes(n)
    for i in range(len(us)):
        u, v = np.asarray(us[i], np.int64).ravel(), np.asarray(vs[i], np.int64).ravel()
        _check_ends(u, v, n)
        c_uv, c_vu = (np.asarray(p[i], np.float64).ravel() for p in (caps_uv, caps_vu))
        us[i] = vs[i] = caps_uv[i] = caps_vu[i] = None
        g.add_edges(u, v, np.where(np.isfinite(c_uv), c_uv, big), np.where(np.isfinite(c_vu), c_vu, big))
    for p in (us, vs, caps_uv, caps_vu):
        p.clear()
    g.add_grid_tedges(ids, source_cap, sink_cap)
    value = g.maxflow()
    res = CutResult(float(value), g.get_grid_segments(ids).astype(np.uint8))
    if large:
        # And the graph's pages after it: the next search's buffers (OpenCV's, in its
        # worker threads' heaps) would otherwise add to them.
        del g
        release_freed()
    return res


def _contract(groups, n_groups, u, v, cap_uv, cap_vu, source_cap, sink_cap):
    """The graph with every group of nodes merged into one node: its cuts are
    exactly the cuts of the full graph that give each group one label."""
    gu, gv = groups[u], groups[v]
    cross = gu != gv
    gu, gv, cuv, cvu = gu[cross], gv[cross], cap_uv[cross], cap_vu[cross]
    # Parallel arcs summed (one edge per pair of groups, lower group first).
    flip = gu > gv
    a, b = np.where(flip, gv, gu), np.where(flip, gu, gv)
    c_ab, c_ba = np.where(flip, cvu, cuv), np.where(flip, cuv, cvu)
    keys, inv = np.unique(a * n_groups + b, return_inverse=True)
    c_ab = np.bincount(inv, c_ab, keys.size)
    c_ba = np.bincount(inv, c_ba, keys.size)
    return (n_groups, keys // n_groups, keys % n_groups, c_ab, c_ba,
            np.bincount(groups, source_cap, n_groups), np.bincount(groups, sink_cap, n_groups))


def _restrict(free, fixed, u, v, cap_uv, cap_vu, source_cap, sink_cap):
    """The graph of the ``free`` nodes, the others held at the labels ``fixed``:
    an arc to a held node becomes a terminal arc, so its cuts are exactly the
    full graph's cuts that agree with ``fixed`` off the free nodes."""
    n = int(free.sum())
    new = np.full(free.size, -1, np.int64)
    new[free] = np.arange(n)
    fu, fv = free[u], free[v]
    src = source_cap[free].copy()
    snk = sink_cap[free].copy()
    # u free, v held: v on the source side cuts v -> u when u goes to the sink
    # (a source arc of u), v on the sink side cuts u -> v when u stays (a sink arc).
    for mine, other, out_cap, in_cap in ((u, v, cap_uv, cap_vu), (v, u, cap_vu, cap_uv)):
        sel = free[mine] & ~free[other]
        held = fixed[other[sel]].astype(bool)
        idx = new[mine[sel]]
        src += np.bincount(idx[~held], in_cap[sel][~held], n)
        snk += np.bincount(idx[held], out_cap[sel][held], n)
    both = fu & fv
    return n, new[u[both]], new[v[both]], cap_uv[both], cap_vu[both], src, snk


def banded_min_cut(
    n_nodes: int,
    u,
    v,
    cap_uv,
    cap_vu,
    source_cap,
    sink_cap,
    cells,
    grid: tuple[int, int],
    *,
    radius: int = 1,
    passes: int = 0,
    backend: str = "pymaxflow",
) -> CutResult:
    """Minimum cut of a grid graph restricted to a band around its coarse cut.

    The nodes are grouped into the cells of a coarse grid; the graph with each
    cell contracted to one node is cut first (its cuts are the full graph's cuts
    that are constant on cells), then the full graph is cut again with only the
    nodes of cells within ``radius`` cells of a coarse label change free, every
    other node held at its cell's label. The result is the minimum cut of that
    banded graph: optimal among all labelings that agree with the coarse cut
    outside the band, and never cheaper than :func:`min_cut`'s. Its cost is
    the band's size, not the graph's.

    Parameters
    ----------
    n_nodes, u, v, cap_uv, cap_vu, source_cap, sink_cap
        The graph, as for :func:`min_cut`.
    cells : array_like of int, (n_nodes,)
        Flat cell index of each node in the coarse grid (``row * grid[1] + col``).
    grid : (int, int)
        Rows and columns of the coarse grid.
    radius : int
        Cells on each side of a coarse label change (8-neighbourhood) that are free.
    passes : int
        Further cuts, each over the band of cells within ``radius`` of the last
        cut, while its value falls.
    backend : {"pymaxflow", "networkx"}
        Solver of both cuts.

    Returns
    -------
    CutResult
        ``value``: the full graph's value of the labeling (infinite capacities
        replaced as in :func:`min_cut`); ``labels`` (uint8); ``free``: the
        nodes the labeling was optimised over (bool).

    References
    ----------
    Lombaert, Sun, Grady, Xu. A Multilevel Banded Graph Cuts Method for Fast
    Image Segmentation. ICCV 2005.

    Examples
    --------
    >>> r = banded_min_cut(4, [0, 1, 2], [1, 2, 3], [3.0, 1.0, 3.0], [3.0, 1.0, 3.0],
    ...                    [9.0, 0, 0, 0], [0, 0, 0, 9.0], [0, 0, 1, 1], (1, 2))
    >>> r.value, r.labels.tolist()
    (1.0, [0, 0, 1, 1])
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown min-cut backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    n, u, v, cap_uv, cap_vu, source_cap, sink_cap = _prepare(
        n_nodes, u, v, cap_uv, cap_vu, source_cap, sink_cap)
    if n == 0:
        return CutResult(0.0, np.zeros(0, np.uint8))
    gy, gx = int(grid[0]), int(grid[1])
    cells = np.asarray(cells, np.int64).ravel()
    if cells.shape != (n,) or cells.min() < 0 or cells.max() >= gy * gx:
        raise ValueError(f"cells must give each of the {n} nodes a cell of the {gy}x{gx} grid")
    solve = _solve_pymaxflow if backend == "pymaxflow" else _solve_networkx
    graph = (u, v, cap_uv, cap_vu, source_cap, sink_cap)
    _, coarse = solve(*_contract(cells, gy * gx, *graph))
    # Label changes between occupied neighbouring cells (8-neighbourhood), widened.
    occupied = np.zeros(gy * gx, bool)
    occupied[cells] = True
    lab = np.where(occupied, coarse.astype(np.int8), -1).reshape(gy, gx)
    pad = np.pad(lab, 1, constant_values=-1)
    change = np.zeros((gy, gx), bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            nb = pad[1 + dy:1 + dy + gy, 1 + dx:1 + dx + gx]
            change |= (nb >= 0) & (lab >= 0) & (nb != lab)
    r = int(radius)
    band = _widen(change, r)
    labels = coarse[cells].astype(np.uint8)
    free = band.ravel()[cells]
    value, last = np.inf, np.zeros(n, bool)
    for _ in range(1 + int(passes)):
        if not free.any():
            break
        _, sub = solve(*_restrict(free, labels, *graph))
        trial = labels.copy()
        trial[free] = sub
        # Each pass is optimal over a band that holds the last labeling, so the
        # value never rises; stop when it no longer falls.
        new_value = cut_value(trial, *graph)
        if new_value >= value:
            break
        labels, value, last = trial, new_value, free
        # The next band: the cells within radius of the fine cut just found.
        cut = labels[u] != labels[v]
        change = np.zeros(gy * gx, bool)
        change[cells[u[cut]]] = True
        change[cells[v[cut]]] = True
        free = _widen(change.reshape(gy, gx), r).ravel()[cells]
    return CutResult(cut_value(labels, *graph), labels, last)


def _widen(mask, r):
    """``mask`` dilated by ``r`` cells (a square neighbourhood)."""
    if r <= 0 or not mask.any():
        return mask
    gy, gx = mask.shape
    pad = np.pad(mask, r)
    out = np.zeros_like(mask)
    for dy in range(2 * r + 1):
        for dx in range(2 * r + 1):
            out |= pad[dy:dy + gy, dx:dx + gx]
    return out


def brute_force_cut(n_nodes, u, v, cap_uv, cap_vu, source_cap, sink_cap) -> CutResult:
    """Exhaustive minimum cut over all ``2**n_nodes`` labelings (n_nodes <= 20).

    Examples
    --------
    >>> brute_force_cut(2, [0], [1], [1.0], [1.0], [5.0, 0.0], [0.0, 5.0]).value
    1.0
    """
    n, u, v, cap_uv, cap_vu, source_cap, sink_cap = _prepare(
        n_nodes, u, v, cap_uv, cap_vu, source_cap, sink_cap
    )
    if n > 20:
        raise ValueError(f"brute_force_cut enumerates 2**n labelings; n_nodes={n} > 20")
    codes = np.arange(1 << n, dtype=np.int64)
    lab = ((codes[:, None] >> np.arange(n)) & 1).astype(bool)  # (2^n, n)
    vals = (lab * source_cap).sum(1) + (~lab * sink_cap).sum(1)
    if u.size:
        lu, lv = lab[:, u], lab[:, v]
        vals = vals + ((~lu & lv) * cap_uv).sum(1) + ((lu & ~lv) * cap_vu).sum(1)
    best = int(np.argmin(vals))
    return CutResult(float(vals[best]), lab[best].astype(np.uint8))
