"""Min-cut engines: PyMaxflow and networkx agree, and both match brute force."""
import numpy as np
import pytest

from synth.methods.graphcut.mincut import banded_min_cut, brute_force_cut, cut_value, min_cut, min_cut_chunks


def random_graph(rng, n, density=0.4, inf_share=0.0):
    pairs = [(a, b) for a in range(n) for b in range(a + 1, n) if rng.random() < density]
    u = np.array([p[0] for p in pairs], np.int64)
    v = np.array([p[1] for p in pairs], np.int64)
    cuv = rng.random(u.size) * (rng.random(u.size) > 0.2)
    cvu = rng.random(u.size) * (rng.random(u.size) > 0.2)
    src = rng.random(n) * (rng.random(n) > 0.5)
    snk = rng.random(n) * (rng.random(n) > 0.5)
    if inf_share:
        src[rng.random(n) < inf_share] = np.inf
        snk[(rng.random(n) < inf_share) & np.isfinite(src)] = np.inf
    return n, u, v, cuv, cvu, src, snk


def finite_caps(graph):
    n, u, v, cuv, cvu, src, snk = graph
    big = 1e6
    return (n, u, v, *(np.where(np.isfinite(c), c, big) for c in (cuv, cvu, src, snk)))


@pytest.mark.parametrize("seed", range(8))
def test_backends_agree_on_random_graphs(seed):
    rng = np.random.default_rng(seed)
    g = random_graph(rng, int(rng.integers(5, 40)), density=0.3, inf_share=0.1 * (seed % 2))
    a = min_cut(*g, backend="pymaxflow")
    b = min_cut(*g, backend="networkx")
    assert a.value == pytest.approx(b.value, rel=1e-9, abs=1e-9)
    # Labels may differ on ties, but each must realise the optimum.
    fg = finite_caps(g)
    assert cut_value(a.labels, *fg[1:]) == pytest.approx(a.value, rel=1e-9, abs=1e-9)
    assert cut_value(b.labels, *fg[1:]) == pytest.approx(a.value, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("seed", range(10))
def test_matches_brute_force_on_tiny_graphs(seed):
    rng = np.random.default_rng(100 + seed)
    g = random_graph(rng, int(rng.integers(1, 11)), density=0.5)
    best = brute_force_cut(*g)
    for backend in ("pymaxflow", "networkx"):
        r = min_cut(*g, backend=backend)
        assert r.value == pytest.approx(best.value, rel=1e-9, abs=1e-12)
        assert cut_value(r.labels, *g[1:]) == pytest.approx(best.value, rel=1e-9, abs=1e-12)


def test_hard_constraints_and_grid():
    # A 1-D chain: node 0 tied to the source, last to the sink; cheapest edge cut.
    n = 6
    u, v = np.arange(n - 1), np.arange(1, n)
    caps = np.array([5.0, 4.0, 0.5, 3.0, 2.0])
    src = np.zeros(n)
    snk = np.zeros(n)
    src[0], snk[-1] = np.inf, np.inf
    for backend in ("pymaxflow", "networkx"):
        r = min_cut(n, u, v, caps, caps, src, snk, backend=backend)
        assert r.value == pytest.approx(0.5)
        assert r.labels.tolist() == [0, 0, 0, 1, 1, 1]


def test_empty_and_bad_input():
    r = min_cut(0, [], [], [], [], [], [])
    assert r.value == 0.0 and r.labels.size == 0
    with pytest.raises(ValueError, match="backend"):
        min_cut(1, [], [], [], [], [0.0], [0.0], backend="boykov")
    with pytest.raises(ValueError, match="non-negative"):
        min_cut(2, [0], [1], [-1.0], [1.0], [0, 0], [0, 0])
    with pytest.raises(ValueError, match="endpoints"):
        min_cut(2, [0], [2], [1.0], [1.0], [0, 0], [0, 0])
    with pytest.raises(ValueError, match="same length"):
        min_cut(2, [0], [1], [1.0, 2.0], [1.0], [0, 0], [0, 0])


def _chunks(a, bounds):
    return [a[i:j] for i, j in zip(bounds[:-1], bounds[1:])]


@pytest.mark.parametrize("seed", range(6))
def test_chunked_cut_is_the_joined_one(seed):
    """Edges given in chunks (as the canvas builds them, float32 costs and int32 ids among
    them) give min_cut's graph: the same value and labels, bit for bit; the lists are emptied."""
    rng = np.random.default_rng(300 + seed)
    g = grid_graph(rng, int(rng.integers(3, 30)), int(rng.integers(3, 30)), seam_cost=seed % 2 == 1)
    n, u, v, cuv, cvu, src, snk = g
    cuv, cvu = cuv.astype(np.float32), cvu.astype(np.float32)
    cuv[rng.random(cuv.size) < 0.05] = np.inf
    bounds = np.unique(np.r_[0, rng.integers(0, u.size, 4), u.size])
    parts = [_chunks(u.astype(np.int32), bounds), _chunks(v, bounds), _chunks(cuv, bounds), _chunks(cvu, bounds)]
    for backend in ("pymaxflow", "networkx"):
        want = min_cut(n, u, v, cuv, cvu, src, snk, backend=backend)
        lists = [list(p) for p in parts]
        s, t = np.asarray(src, np.float64).copy(), np.asarray(snk, np.float64).copy()
        got = min_cut_chunks(n, *lists, s, t, backend=backend)
        assert got.value == want.value and got.labels.tobytes() == want.labels.tobytes()
        assert all(not p for p in lists)
        if backend == "pymaxflow":  # float64 terminals are used in place: inf -> the stand-in
            fin = np.isfinite(src)
            assert np.isfinite(s).all() and np.array_equal(s[fin], np.asarray(src)[fin])


def test_chunked_cut_bad_input():
    with pytest.raises(ValueError, match="same lengths"):
        min_cut_chunks(2, [[0]], [[1]], [[1.0, 2.0]], [[1.0]], [0, 0], [0, 0])
    with pytest.raises(ValueError, match="endpoints"):
        min_cut_chunks(2, [[0]], [[2]], [[1.0]], [[1.0]], [0, 0], [0, 0])
    with pytest.raises(ValueError, match="non-negative"):
        min_cut_chunks(2, [[0]], [[1]], [[np.nan]], [[1.0]], [0, 0], [0, 0])
    assert min_cut_chunks(0, [], [], [], [], [], []).labels.size == 0


def grid_graph(rng, h, w, seam_cost=False):
    """A 4-connected h x w grid: the left column tied to the source, the right one to
    the sink, random edge costs (the shape of a graph-cut texture's overlap)."""
    ids = np.arange(h * w).reshape(h, w)
    u = np.concatenate([ids[:, :-1].ravel(), ids[:-1, :].ravel()])
    v = np.concatenate([ids[:, 1:].ravel(), ids[1:, :].ravel()])
    cuv = rng.random(u.size) ** 3
    cvu = cuv.copy() if not seam_cost else rng.random(u.size) ** 3
    src = np.zeros(h * w)
    snk = np.zeros(h * w)
    src[ids[:, 0]] = np.inf
    snk[ids[:, -1]] = np.inf
    return h * w, u, v, cuv, cvu, src, snk


def cells_of(h, w, f):
    yy, xx = np.mgrid[0:h, 0:w]
    return ((yy // f) * -(-w // f) + xx // f).ravel(), (-(-h // f), -(-w // f))


@pytest.mark.parametrize("seed", range(6))
def test_banded_cut_is_a_cut_never_cheaper_than_the_minimum(seed):
    rng = np.random.default_rng(300 + seed)
    h, w = int(rng.integers(8, 30)), int(rng.integers(8, 30))
    g = grid_graph(rng, h, w, seam_cost=seed % 2 == 1)
    exact = min_cut(*g)
    cells, grid = cells_of(h, w, 2 + seed % 3)
    r = banded_min_cut(*g, cells, grid, radius=1, passes=seed % 2)
    fg = finite_caps(g)
    # Its value is its labeling's, which cuts no hard constraint, and no
    # labeling beats the minimum cut.
    assert cut_value(r.labels, *fg[1:]) == pytest.approx(r.value, rel=1e-12)
    assert r.value >= exact.value * (1 - 1e-12)
    # With a band over the whole grid it is the minimum cut itself.
    full = banded_min_cut(*g, cells, grid, radius=max(grid))
    assert full.value == pytest.approx(exact.value, rel=1e-9)


def test_banded_cut_is_optimal_within_its_band():
    # Brute force over every labeling of the free nodes, the others as returned,
    # finds nothing cheaper: the cut is the banded graph's minimum.
    rng = np.random.default_rng(7)
    checked = 0
    for trial in range(40):
        g = grid_graph(rng, 4, 8, seam_cost=trial % 2 == 1)
        cells, grid = cells_of(4, 8, 2)
        r = banded_min_cut(*g, cells, grid, radius=0)
        free = np.flatnonzero(r.free)
        if not 0 < free.size <= 16:
            continue
        n, u, v, cuv, cvu, src, snk = finite_caps(g)
        codes = np.arange(1 << free.size)
        lab = np.repeat(r.labels[None].astype(bool), codes.size, 0)
        lab[:, free] = (codes[:, None] >> np.arange(free.size)) & 1
        vals = (lab * src).sum(1) + (~lab * snk).sum(1)
        vals += ((~lab[:, u] & lab[:, v]) * cuv).sum(1) + ((lab[:, u] & ~lab[:, v]) * cvu).sum(1)
        assert r.value == pytest.approx(vals.min(), rel=1e-9)
        checked += 1
    assert checked >= 10


def test_banded_cut_bad_cells():
    g = grid_graph(np.random.default_rng(0), 4, 4)
    with pytest.raises(ValueError, match="cells"):
        banded_min_cut(*g, np.zeros(3, int), (1, 1))
    with pytest.raises(ValueError, match="backend"):
        banded_min_cut(*g, np.zeros(16, int), (1, 1), backend="boykov")
