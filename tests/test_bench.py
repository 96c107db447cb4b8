"""texsynth bench: sweep records, JSON/CSV, the chart, the Rust peer, the CLI.

Most tests run with small stand-ins for the methods, the metrics and the detectors
(fast and deterministic, and independent of those modules' progress); the
``real`` tests use the library's own modules where they exist.
"""
from __future__ import annotations

import csv
import json
import os

import numpy as np
import pytest

import synth

from conftest import sample

from texsynth import sweep
from texsynth.charts import chart_png_bytes, metric_key, pareto_front, speed_accuracy_chart
from texsynth.peer import PEER_METHOD, PeerError, find_peer, run_peer


# ---------------------------------------------------------------------------
# Settings and records
# ---------------------------------------------------------------------------

def test_default_settings_cover_every_method_with_per_method_sizes():
    settings = sweep.default_settings()
    assert {s.method for s in settings} == set(synth.METHODS)
    labels = [(s.method, s.label) for s in settings]
    assert len(labels) == len(set(labels))
    el = {s.size for s in settings if s.method == "efros-leung"}
    others = {s.size for s in settings if s.method != "efros-leung"}
    assert max(el)[0] < min(others)[0]  # Efros-Leung runs smaller: it is slow
    assert all(len(s.size) == 2 for s in settings)
    json.dumps([s.params for s in settings])

    quick = sweep.default_settings(quick=True)
    assert len(quick) == len(synth.METHODS) and all(s.size == (24, 24) for s in quick)
    assert {s.method for s in sweep.default_settings(["quilting"])} == {"quilting"}
    assert {s.size for s in sweep.default_settings(size=(20, 30))} == {(20, 30)}
    with pytest.raises(ValueError, match="unknown method"):
        sweep.default_settings(["nope"])


def test_run_sweep_records_every_run(standins):
    exemplars = {"pebbles": sample("pebbles")[:32, :32], "brick": sample("brick")[:32, :32]}
    settings = sweep.default_settings(quick=True)
    seen = []
    records = sweep.run_sweep(exemplars, settings, seed=3, on_record=seen.append)
    assert len(records) == len(exemplars) * len(settings) == len(seen)
    for rec in records:
        assert set(sweep.BASE_FIELDS) <= set(rec)
        assert rec["error"] is None and rec["seed"] == 3 and (rec["height"], rec["width"]) == (24, 24)
        assert rec["time_s"] > 0 and rec["s_per_mpx"] == pytest.approx(rec["time_s"] / (24 * 24 / 1e6))
        assert {"coherence_mean", "completeness_mean", "coverage"} <= set(rec)
        assert {f"flag_{n}" for n in sweep.FLAG_NAMES} <= set(rec)
    assert [r["flag_seams"] for r in records if r["method"] == "quilting"] == [True, True]
    # Same seed, same records (times aside).
    again = sweep.run_sweep(exemplars, settings, seed=3)
    strip = lambda rs: [{k: v for k, v in r.items() if k not in ("time_s", "s_per_mpx")} for r in rs]
    assert strip(again) == strip(records)


def test_a_failing_setting_is_recorded_and_the_sweep_goes_on(standins):
    settings = [sweep.Setting("quilting", "bad", {"fail": True}, (16, 16)),
                sweep.Setting("quilting", "good", {"block": 8}, (16, 16))]
    bad, good = sweep.run_sweep({"g": sample("gravel")[:24, :24]}, settings)
    assert "stand-in asked to fail" in bad["error"] and bad["time_s"] is None
    assert good["error"] is None and good["coherence_mean"] is not None


def test_json_and_csv_have_the_expected_columns(standins, tmp_path):
    records = sweep.run_sweep({"p": sample("pebbles")[:24, :24]}, sweep.default_settings(quick=True))
    sweep.write_json(records, tmp_path / "b.json", meta={"seed": 0})
    sweep.write_csv(records, tmp_path / "b.csv")
    payload = json.loads((tmp_path / "b.json").read_text())
    assert payload["meta"] == {"seed": 0} and len(payload["records"]) == len(records)
    with (tmp_path / "b.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    cols = list(rows[0])
    assert cols[:len(sweep.BASE_FIELDS)] == list(sweep.BASE_FIELDS)
    assert cols[-len(sweep.FLAG_NAMES):] == [f"flag_{n}" for n in sweep.FLAG_NAMES]
    assert "coherence_mean" in cols and len(rows) == len(records)
    assert json.loads(rows[0]["params"]) == records[0]["params"]
    assert float(rows[0]["time_s"]) == pytest.approx(records[0]["time_s"])


# ---------------------------------------------------------------------------
# Chart
# ---------------------------------------------------------------------------

def test_pareto_front():
    assert pareto_front([1, 2, 3, 4], [4, 2, 3, 1]) == [0, 1, 3]
    assert pareto_front([1, 1, 2], [2, 1, 0]) == [1, 2]
    assert pareto_front([], []) == []


def test_chart_files_exist(tmp_path):
    recs = [{"method": m, "setting": f"s{i}", "time_s": 0.1 * (i + 1) * (j + 1), "height": 32, "width": 32,
             "coherence_mean": 1.0 / (i + 1 + j), "completeness_mean": 0.1 * i, "error": None}
            for i in range(3) for j, m in enumerate(["quilting", "graphcut", PEER_METHOD])]
    assert metric_key(recs, "coherence") == "coherence_mean"
    png, svg = speed_accuracy_chart(recs, tmp_path / "chart")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert "<svg" in svg.read_text()[:2000]
    # No usable data still gives a (labelled) chart rather than a crash.
    assert chart_png_bytes([{"method": "quilting", "setting": "x", "error": "boom"}], dpi=20)[:4] == b"\x89PNG"


# ---------------------------------------------------------------------------
# Peer
# ---------------------------------------------------------------------------

def test_find_peer_explicit_path(tmp_path, fake_peer):
    assert find_peer(tmp_path / "missing") is None
    assert find_peer(fake_peer) == fake_peer
    assert find_peer(os.path.dirname(fake_peer)) == fake_peer


def test_peer_runs_and_its_provenance_metrics_are_none(standins, fake_peer):
    grey = sample("brick")[:32, :32]
    res = run_peer(grey, (20, 28), seed=1, binary=fake_peer)
    assert res.image.shape == (20, 28) and res.image.dtype == np.float32 and res.source is None
    assert res.method == PEER_METHOD and res.elapsed > 0
    assert run_peer(sample("pebbles")[:32, :32], 16, binary=fake_peer).image.shape == (16, 16, 3)
    rec, _ = sweep.run_peer_case("brick", grey, (20, 28), binary=fake_peer)
    assert rec["error"] is None and rec["method"] == PEER_METHOD
    assert rec["coverage"] is None and rec["largest_copy_share"] is None  # need provenance
    assert rec["coherence_mean"] is not None and rec["wrap_ratio"] is not None
    assert all(rec[f"flag_{n}"] is None for n in ("seams", "verbatim", "repetition"))
    assert rec["flag_garbage"] is False  # the stand-in detector reads the image only
    missing, _ = sweep.run_peer_case("brick", grey, 8, binary="/nonexistent/texture-synthesis")
    assert "not found" in missing["error"]


def test_a_peer_panic_is_reported_by_its_message(tmp_path):
    # A Rust panic ends with the backtrace's note; the message is the line after "panicked at".
    panics = tmp_path / "texture-synthesis"
    panics.write_text("#!/bin/sh\necho \"thread 'main' panicked at src/sample.rs:264:52:\" >&2\n"
                      "echo 'called `Option::unwrap()` on a `None` value' >&2\n"
                      "echo 'note: run with `RUST_BACKTRACE=1` for a backtrace' >&2\nexit 101\n")
    panics.chmod(0o755)
    with pytest.raises(PeerError, match=r"exit 101\): panicked: called `Option::unwrap\(\)`"):
        run_peer(sample("brick")[:16, :16], 8, binary=panics)


@pytest.mark.skipif(find_peer() is None, reason="texture-synthesis binary not installed")
def test_real_peer_output_has_the_exemplar_layout():
    res = run_peer(sample("pebbles")[:48, :48], (24, 40), seed=0, threads=1)
    assert res.image.shape == (24, 40, 3) and 0 <= res.image.min() <= res.image.max() <= 1


# ---------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------

def _cli(argv):
    from texsynth.cli import main

    return main(argv)


def test_cli_bench_quick_on_the_bundled_samples(standins, tmp_path, fake_peer, capsys):
    out = tmp_path / "out" / "bench"
    assert _cli(["bench", "--quick", "-o", str(out), "--peer", fake_peer, "-q",
                 "--methods", "quilting,graphcut"]) == 0
    payload = json.loads((out / "bench.json").read_text())
    records = payload["records"]
    names = {r["exemplar"] for r in records}
    assert names == {"brick", "grass", "gravel", "pebbles"}  # the bundled samples
    assert len(records) == 4 * (2 + 1)
    assert {r["method"] for r in records} == {"quilting", "graphcut", PEER_METHOD}
    assert payload["meta"]["quick"] is True and payload["meta"]["peer"] == "texture-synthesis 0.0.0-fake"
    with (out / "bench.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == len(records)
    assert (out / "speed_accuracy.png").stat().st_size > 0 and (out / "speed_accuracy.svg").exists()
    assert "bench.json" in capsys.readouterr().out


def test_cli_bench_options(standins, tmp_path, capsys):
    ex = tmp_path / "ex.png"
    from texsynth.io import write_image

    write_image(ex, sample("grass")[:32, :32])
    out = tmp_path / "o"
    assert _cli(["bench", str(ex), "-o", str(out), "--quick", "--methods", "quilting,graphcut",
                 "--size", "20x16", "--no-peer", "--seed", "5"]) == 0
    recs = json.loads((out / "bench.json").read_text())["records"]
    assert {r["method"] for r in recs} == {"quilting", "graphcut"}
    assert {(r["height"], r["width"], r["seed"], r["exemplar"]) for r in recs} == {(16, 20, 5, "ex")}
    capsys.readouterr()
    assert _cli(["bench", "-o", str(out), "--methods", "bogus"]) == 2
    assert "unknown method" in capsys.readouterr().err
    assert _cli(["bench", "-o", str(out), "--peer", str(tmp_path / "nope")]) == 2
    assert _cli(["bench", str(tmp_path / "missing.png"), "-o", str(out)]) == 2
    assert _cli(["bench", "-o", str(ex), "--quick"]) == 2  # a file, not a folder


def test_cli_bench_quick_with_the_real_library(tmp_path):
    """End to end on one sample with every module that has landed."""
    out = tmp_path / "real"
    path = tmp_path / "pebbles.png"
    from texsynth.io import write_image

    write_image(path, sample("pebbles")[:48, :48])
    assert _cli(["bench", str(path), "--quick", "-o", str(out), "-q"]) == 0
    recs = json.loads((out / "bench.json").read_text())["records"]
    errors = {r["method"]: r["error"] for r in recs if r["error"]}
    assert not errors, errors


def _interrupt(*a, **k):
    raise KeyboardInterrupt


def test_cli_bench_interrupted_leaves_nothing_it_created(standins, tmp_path, monkeypatch, capsys):
    # bench.json is written, then Ctrl-C arrives while the CSV is written.
    monkeypatch.setattr(sweep, "write_csv", _interrupt)
    out = tmp_path / "new" / "bench"
    assert _cli(["bench", "--quick", "-o", str(out), "--no-peer", "-q", "--methods", "quilting"]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # neither the folders nor bench.json
    # A folder that was there is kept, with the user's file in it; only this run's files go.
    keep = tmp_path / "mine"
    keep.mkdir()
    (keep / "notes.txt").write_text("mine")
    assert _cli(["bench", "--quick", "-o", str(keep), "--no-peer", "-q", "--methods", "quilting"]) == 130
    assert sorted(p.name for p in keep.iterdir()) == ["notes.txt"]


def test_cli_bench_quick_refuses_sizes_that_take_minutes(standins, tmp_path, capsys):
    out = tmp_path / "q"
    assert _cli(["bench", "--quick", "--methods", "efros-leung", "--size", "2000x2000", "-o", str(out),
                 "--no-peer"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--quick" in err and "2000x2000" in err
    assert not out.exists()
    from texsynth.commands.bench import QUICK_MAX_SIDE

    side = f"{QUICK_MAX_SIDE}x{QUICK_MAX_SIDE}"
    assert _cli(["bench", "--quick", "--methods", "quilting", "--size", side, "-o", str(out), "--no-peer",
                 "-q"]) == 0


def test_cli_bench_warns_when_exact_efros_leung_would_take_minutes(standins, tmp_path, capsys, monkeypatch):
    import texsynth.sweep

    monkeypatch.setattr(texsynth.sweep, "run_sweep", lambda *a, **k: [])  # the warning comes first
    out = tmp_path / "b"
    assert _cli(["bench", "--methods", "efros-leung", "--size", "400x400", "-o", str(out), "--no-peer"]) == 0
    err = capsys.readouterr().err
    assert "efros-leung" in err and "min per exemplar" in err
    assert _cli(["bench", "--methods", "efros-leung", "-o", str(out), "--no-peer"]) == 0  # 48x48: no warning
    assert "min per exemplar" not in capsys.readouterr().err
