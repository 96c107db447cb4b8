"""texsynth batch on a real local Dask cluster: same bytes as synth, resume, faults, bad manifests."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from texsynth import batch, cli  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"

# Six small jobs: every method family, a material set, a tileable output, a seed range.
MANIFEST = """
size = "48x40"

[[job]]
name = "pebbles"
input = "pebbles.png"
method = "quilting"
seed = 3

[[job]]
name = "gravel"
input = "gravel.png"
method = "pixel-fast"

[[job]]
name = "brick"
input = "brick.png"
method = "graphcut"
tileable = true
size = 48

[[job]]
name = "mat"
input = "material/color.png"
maps = { normal = "material/normal.png", height = "material/height.png" }
method = "quilting"
block = 24

[[job]]
name = "grass"
input = "grass.png"
method = "quilting"
variants = 2
"""

# What each job above is as a texsynth synth command line (written out by hand, not taken
# from the batch): name -> (inputs, options, maps).
SYNTH = {
    "pebbles": (["pebbles.png"], "--method quilting --seed 3 --size 48x40", {}),
    "gravel": (["gravel.png"], "--method pixel-fast --size 48x40", {}),
    "brick": (["brick.png"], "--method graphcut --tileable --size 48", {}),
    "mat": (["material/color.png"], "--method quilting --block 24 --size 48x40",
            {"normal": "material/normal.png", "height": "material/height.png"}),
    "grass-s0": (["grass.png"], "--method quilting --seed 0 --size 48x40", {}),
    "grass-s1": (["grass.png"], "--method quilting --seed 1 --size 48x40", {}),
}


@pytest.fixture(scope="module")
def cluster():
    """One 2-worker cluster for the module (as the CLI makes it: processes, 1 thread each)."""
    with batch.local_cluster(2) as (client, cpu_sets):
        yield client, cpu_sets


def _inputs(tmp: Path) -> Path:
    folder = tmp / "in"
    shutil.copytree(SAMPLES, folder, ignore=shutil.ignore_patterns("*.py", "*.md", "__pycache__"))
    return folder


def _manifest(folder: Path, text: str = MANIFEST, name: str = "jobs.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _tree(out: Path) -> dict:
    """Every file under ``out`` but the batch summaries -> bytes."""
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*"))
            if p.is_file() and p.name not in batch.SUMMARY_FILES and p.name != "diagnostics.json"}


def _no_partial(out: Path) -> None:
    leftovers = [p for p in out.rglob("*") if p.name.startswith(".") or p.name.endswith(".part")]
    assert not leftovers, leftovers
    for folder in (p for p in out.iterdir() if p.is_dir()):
        d = json.loads((folder / "diagnostics.json").read_text())
        assert all((folder / o).is_file() for o in d["outputs"]) and (folder / "thumbnail.png").is_file()


def test_six_jobs_same_bytes_as_synth_and_one_worker(tmp_path, cluster):
    client, cpu_sets = cluster
    folder = _inputs(tmp_path)
    jobs = batch.read_manifest(_manifest(folder))
    assert [j.name for j in jobs] == list(SYNTH)
    out2 = tmp_path / "out2"
    records = batch.run_batch(jobs, out2, client)
    assert [r["status"] for r in records] == ["done"] * 6, [r["error"] for r in records]
    assert len({r["worker"] for r in records}) == 2  # both workers took jobs
    for name, (inputs, options, maps) in SYNTH.items():
        ref = tmp_path / "ref" / f"{name}.png"
        ref.parent.mkdir(exist_ok=True)
        argv = ["synth", *(str(folder / i) for i in inputs), "-o", str(ref), "-q", *options.split()]
        for m, p in maps.items():
            argv += ["--with", f"{m}={folder / p}"]
        assert cli.main(argv) == 0
        for m in ["", *(f"-{m}" for m in maps)]:
            assert (out2 / name / f"{name}{m}.png").read_bytes() == (ref.parent / f"{name}{m}.png").read_bytes()
    with batch.local_cluster(1) as (one, sets):
        out1 = tmp_path / "out1"
        batch.run_batch(jobs, out1, one, summary=False)
    assert _tree(out1) == _tree(out2)
    summary = json.loads((out2 / "batch.json").read_text())
    assert summary["meta"]["done"] == 6 and (out2 / "index.html").read_text().count("data:image/png") == 6


def test_resume_skips_then_reruns_only_the_changed_job(tmp_path, cluster):
    client, _ = cluster
    folder = _inputs(tmp_path)
    text = "method = \"quilting\"\nsize = 32\n" + "".join(
        f"[[job]]\nname = \"{n}\"\ninput = \"{n}.png\"\n" for n in ("pebbles", "gravel", "brick"))
    jobs = batch.read_manifest(_manifest(folder, text))
    out = tmp_path / "out"
    assert [r["status"] for r in batch.run_batch(jobs, out, client)] == ["done"] * 3
    before = {p: out.joinpath(p).stat().st_mtime_ns for p in _tree(out)}
    again = batch.run_batch(batch.read_manifest(folder / "jobs.toml"), out, client)
    assert [r["status"] for r in again] == ["skipped"] * 3
    changed = text.replace("name = \"gravel\"\n", "name = \"gravel\"\nblock = 16\n")
    third = batch.run_batch(batch.read_manifest(_manifest(folder, changed)), out, client)
    assert [r["status"] for r in third] == ["skipped", "done", "skipped"]
    after = {p: out.joinpath(p).stat().st_mtime_ns for p in _tree(out)}
    assert {p for p in before if before[p] != after[p]} == {"gravel/gravel.png", "gravel/thumbnail.png"}
    assert "--block 16" in json.loads((out / "gravel" / "diagnostics.json").read_text())["command"]


def test_killed_worker_job_is_retried_elsewhere(tmp_path, cluster):
    client, _ = cluster
    folder = _inputs(tmp_path)
    jobs = batch.read_manifest(_manifest(folder, "[[job]]\nname = \"long\"\ninput = \"pebbles.png\"\n"
                                                 "method = \"graphcut\"\nsize = 256\n"))
    out = tmp_path / "out"
    done = {}
    runner = threading.Thread(target=lambda: done.update(r=batch.run_batch(jobs, out, client)))
    runner.start()
    victim = None
    deadline = time.monotonic() + 60
    while victim is None and time.monotonic() < deadline:
        busy = client.run(lambda dask_worker: [str(ts.key) for ts in dask_worker.state.executing])
        victim = next((a for a, keys in busy.items() if any(k.startswith("texsynth-long-") for k in keys)), None)
        time.sleep(0.05)
    assert victim is not None, "the job never started"
    pid = client.run(os.getpid, workers=[victim])[victim]
    os.kill(pid, signal.SIGKILL)
    runner.join(120)
    rec = done["r"][0]
    assert rec["status"] == "done", rec["error"]
    assert f"(pid {pid})" not in rec["worker"]  # finished by another worker process
    _no_partial(out)
    ref = tmp_path / "ref.png"
    assert cli.main(["synth", str(folder / "pebbles.png"), "-o", str(ref), "-q", "--size", "256"]) == 0
    assert (out / "long" / "long.png").read_bytes() == ref.read_bytes()


def test_corrupt_image_is_recorded_and_the_others_succeed(tmp_path, cluster, capsys):
    client, _ = cluster
    folder = tmp_path / "in"
    folder.mkdir()
    for n in ("pebbles", "gravel"):
        shutil.copy(SAMPLES / f"{n}.png", folder)
    data = (SAMPLES / "brick.png").read_bytes()
    (folder / "broken.png").write_bytes(data[:len(data) // 2])
    out = tmp_path / "out"
    rc = cli.main(["batch", str(folder), "-o", str(out), "--method", "quilting", "--size", "32",
                   "--scheduler", client.scheduler.address])
    assert rc == 1
    err = capsys.readouterr().err
    assert "texsynth: error: job broken: failed: input" in err and "truncated PNG" in err
    status = {r["name"]: (r["status"], r["error"]) for r in json.loads((out / "batch.json").read_text())["jobs"]}
    assert status["pebbles"] == status["gravel"] == ("done", None)
    assert status["broken"][0] == "failed" and "broken.png" in status["broken"][1]
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["gravel", "pebbles"]


def _default_sigint():
    """In the child: SIGINT as a terminal delivers it (a run started in the background, as CI
    may be, ignores SIGINT, and the child would inherit that and finish every job)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_exits_130_keeps_finished_jobs(tmp_path, cluster):
    client, _ = cluster
    folder = _inputs(tmp_path)
    # 18 jobs: many more than can finish between the first one and the signal's arrival,
    # however fast the method becomes.
    text = "method = \"graphcut\"\nsize = 96\n" + "".join(
        f"[[job]]\nname = \"{n}\"\ninput = \"{n}.png\"\nvariants = 6\n" for n in ("pebbles", "gravel", "brick"))
    manifest = _manifest(folder, text)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "texsynth.cli", "batch", str(manifest), "-o", str(out),
                             "--scheduler", client.scheduler.address],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=_default_sigint)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and not any(out.glob("*/diagnostics.json")):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "texsynth: interrupted"
    finished = [p for p in out.iterdir() if p.is_dir()]
    assert 1 <= len(finished) < 18
    _no_partial(out)
    jobs = json.loads((out / "batch.json").read_text())["jobs"]
    assert {r["name"] for r in jobs if r["status"] == "done"} == {p.name for p in finished}
    assert any(r["status"] == "interrupted" for r in jobs)


BAD = {
    "unknown key": ("[[job]]\ninput = \"pebbles.png\"\n[[job]]\nname = \"b\"\ninput = \"gravel.png\"\n"
                    "method = \"quilting\"\nblok = 8\n", "job 2 (b): unknown key 'blok'; did you mean 'block'?"),
    "unknown method": ("[[job]]\nname = \"a\"\ninput = \"pebbles.png\"\nmethod = \"gc\"\n",
                       "job 1 (a): unknown method 'gc'"),
    "map of another size": ("[[job]]\nname = \"m\"\ninput = \"material/color.png\"\n"
                            "maps = { normal = \"pebbles.png\" }\n", "job 1 (m): map normal"),
    "missing file": ("[[job]]\nname = \"a\"\ninput = \"pebbles.png\"\n[[job]]\nname = \"z\"\n"
                     "input = \"nope.png\"\n", "job 2 (z): input"),
    "bad in_size": ("[[job]]\nname = \"a\"\ninput = \"pebbles.png\"\nin_size = \"big\"\n",
                    "job 1 (a): in_size must look like WIDTHxHEIGHT"),
    "duplicate name": ("[[job]]\nname = \"a\"\ninput = \"pebbles.png\"\n[[job]]\nname = \"a\"\n"
                       "input = \"gravel.png\"\n", "job 2 (a): duplicate job name 'a'"),
}


def test_in_size_resizes_each_exemplar_as_synth_does(tmp_path):
    # A manifest's in_size (and --in-size for every job) is texsynth synth's: the default size is twice
    # the resized exemplar, and the bytes are synth's.
    folder = _inputs(tmp_path)
    manifest = _manifest(folder, "in_size = 32\n[[job]]\nname = \"p\"\ninput = \"pebbles.png\"\n"
                                 "method = \"quilting\"\n[[job]]\nname = \"q\"\ninput = \"pebbles.png\"\n"
                                 "method = \"quilting\"\nin_size = \"24x16\"\n")
    jobs = batch.read_manifest(manifest)
    assert [j.size for j in jobs] == [(64, 64), (32, 48)] and "--in-size" in jobs[0].options()
    records = batch.run_batch(jobs, tmp_path / "out", workers=0, summary=False)
    assert [r["status"] for r in records] == ["done"] * 2, [r["error"] for r in records]
    ref = tmp_path / "ref.png"
    assert cli.main(["synth", str(folder / "pebbles.png"), "-o", str(ref), "-q", "--method", "quilting",
                     "--in-size", "24x16"]) == 0
    assert (tmp_path / "out" / "q" / "q.png").read_bytes() == ref.read_bytes()


@pytest.mark.parametrize("case", list(BAD))
def test_bad_manifest_one_line_exit_2_nothing_written(tmp_path, capsys, case):
    text, expected = BAD[case]
    folder = _inputs(tmp_path)
    manifest = _manifest(folder, text)
    out = tmp_path / "out"
    assert cli.main(["batch", str(manifest), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("texsynth: error: ") and expected in err[0], err
    assert f"{manifest}:" in err[0]
    assert not out.exists()
