"""Copy pieces against the exemplar's element size (synth.detect.pieces and the structure flag it feeds)."""
from __future__ import annotations

import numpy as np
import pytest

import synth
from conftest import shared_texture
from synth import detect as D
from synth.detect.pieces import correlation_width, piece_distance


def test_piece_distance_gives_the_side_of_square_pieces():
    # The mean distance to the edge of a square of side a is a / 6; on a pixel grid
    # (cut pixels on both sides at 0) six times it is within a pixel of the side.
    yy, xx = np.mgrid[0:192, 0:192]
    for a in (8, 16):
        labels = (yy // a) * 1000 + xx // a + 1
        assert 6 * piece_distance(labels) == pytest.approx(a, abs=2.5)
    assert piece_distance(np.ones((32, 32), int)) == float("inf")
    unknown = np.zeros((32, 32), int)
    unknown[:8] = 1
    assert piece_distance(unknown) is None  # under half the output carries provenance


def test_correlation_width_grows_with_the_element():
    # White noise is correlated at lag 0 only; blocks of side b give a lobe of about b.
    noise = np.random.default_rng(0).random((64, 64, 3), dtype=np.float32)
    assert correlation_width(noise) == 1.0
    yy, xx = np.mgrid[0:64, 0:64]
    widths = [correlation_width((((yy // b) + (xx // b)) % 2).astype(np.float32)[..., None]) for b in (4, 8, 16)]
    assert widths[0] < widths[1] < widths[2]
    assert 0.5 * 16 < widths[2] < 16


def test_parquet_cut_into_block_6_pieces_is_flagged_but_graph_cut_is_not():
    # Quilting with 6 px blocks cuts the 32 px slats into pieces of grain (the coarse scores
    # stay low: every piece is real grain); graph cut's half-side patches keep whole slats.
    ex = shared_texture("parque1", 64)
    tiny = synth.synthesize(ex, (128, 128), method="quilting", block=6, seed=0)
    gc = synth.synthesize(ex, (128, 128), method="graphcut", seed=0)
    st, sg = tiny.diagnostics["failure_scores"], gc.diagnostics["failure_scores"]
    assert st["piece_ratio"] < D.PIECES < sg["piece_ratio"]
    assert st["recognisability"] >= synth.detect.visibility.SEEN
    assert tiny.flags["structure"] and not gc.flags["structure"]
    assert "copies about" in D.explain_flags(tiny.flags, st)
    assert "pieced from parts" in D.describe_flags(tiny.flags, st, method="quilting")


def test_a_brick_corner_rebuilt_from_smaller_pieces_is_flagged_but_its_tiling_is_not():
    # A 32 px corner holds one brick junction: graph cut's 16 px patches make a maze of
    # shadow stubs; quilting continues whole copies (a tiling: repetition, not structure).
    ex = shared_texture("brick", 32)
    gc = synth.synthesize(ex, (128, 128), method="graphcut", seed=0)
    tiled = synth.synthesize(ex, (128, 128), method="quilting", seed=0)
    assert gc.diagnostics["failure_scores"]["piece_ratio"] < D.PIECES
    assert tiled.diagnostics["failure_scores"]["piece_ratio"] > 2 * D.PIECES
    assert gc.flags["structure"] and not tiled.flags["structure"]


def test_small_pieces_are_judged_only_for_recognisable_exemplars():
    # Small copies of grain or of one period look like grain or the pattern: the rule
    # needs recognisable content (synth.detect.visibility.SEEN) and coarse structure.
    base = {"structure_content": 0.8, "exemplar_std": 0.2, "piece_ratio": 0.5, "recognisability": 0.3}
    assert D.flags_from_scores(base)["structure"]
    assert not D.flags_from_scores(dict(base, recognisability=0.1))["structure"]
    assert not D.flags_from_scores(dict(base, piece_ratio=1.2))["structure"]
    assert not D.flags_from_scores(dict(base, piece_ratio=-1.0))["structure"]  # not measured
    assert not D.flags_from_scores(dict(base, structure_content=0.3))["structure"]


def test_block_shuffles_of_a_photo_crop_smaller_than_its_elements_are_flagged():
    # Without ../shared: the cameraman (a recognisable exemplar, correlation width 32 px at
    # 64 px) shuffled in 4 px blocks is pieced from parts of different elements; in 32 px
    # blocks (pieces larger than the width) the piece rule stays silent.
    from skimage import data

    from test_detect import block_shuffle

    ex = np.ascontiguousarray(data.camera()[100:228:2, 200:328:2, None].astype(np.float32) / 255)
    small = D.failure_scores(block_shuffle(ex, (128, 128), 4), ex)
    large = D.failure_scores(block_shuffle(ex, (128, 128), 32), ex)
    assert small["recognisability"] >= synth.detect.visibility.SEEN
    assert small["piece_ratio"] < D.PIECES < large["piece_ratio"]
    assert D._pieces_too_small(small) and not D._pieces_too_small(large)


def test_piece_warning_says_how_large_the_copies_are():
    s = {"structure_content": 0.8, "exemplar_std": 0.2, "piece_ratio": 0.5, "recognisability": 0.3,
         "correlation_width": 12.0, "structure_factor": 1}
    line = D.explain_flags(D.flags_from_scores(s), s)
    assert "copies about 6 px across" in line and "correlation width, 12 px" in line
    assert D.describe_flags(D.flags_from_scores(s), s, method="graphcut").endswith(
        "try a --patch of at least one whole element")
