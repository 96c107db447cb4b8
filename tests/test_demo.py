"""`texsynth demo` end to end, through the installed console script when there is one
(run from a scratch folder, so the installed package is what runs, not the source tree)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path


def _command() -> list[str]:
    script = Path(sys.executable).with_name("texsynth")
    if script.exists():
        return [str(script)]
    found = shutil.which("texsynth")
    return [found] if found else [sys.executable, "-m", "texsynth.cli"]


def test_demo_writes_a_report(tmp_path):
    env = {**os.environ}
    if _command()[0] == sys.executable:  # no console script: run the source tree
        env["PYTHONPATH"] = str(Path(__file__).resolve().parents[1])
    proc = subprocess.run(
        [*_command(), "demo", "-o", "out", "--size", "40x40", "--no-peer", "--quiet"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env,
    )
    assert proc.returncode == 0, proc.stderr
    index = tmp_path / "out" / "index.html"
    assert index.exists() and str(index.resolve()) in proc.stdout
    page = index.read_text()
    for method in ("graphcut", "quilting", "efros-leung", "pixel-fast"):
        assert method in page
    assert "data:image/png;base64," in page and "http://" not in page
    assert (tmp_path / "out" / "speed_accuracy.png").exists()
    # Tileable outputs, each with the tiling verdict beside its 3-D views and in report.json.
    import json

    doc = json.loads((tmp_path / "out" / "report.json").read_text())
    assert doc["meta"]["tileable"] is True
    records = [r for r in doc["records"] if r["method"] != "texture-synthesis"]
    assert len(records) == 4 and page.count("Tiling check") == 4
    for r in records:
        assert r["params"].get("tileable") is True
        assert set(r["tiling"]["checks"]) == {"u", "v", "cylinder_seam", "sphere_seam"}
        assert isinstance(r["tiling"]["tiles"], bool)


def test_samples_are_a_regular_package_reachable_when_installed(tmp_path):
    """The installed layout (samples/ as texsynth.samples): it has a __file__ and the loader uses it."""
    root = Path(__file__).resolve().parents[1]
    site = tmp_path / "site"
    shutil.copytree(root / "texsynth", site / "texsynth", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(root / "samples", site / "texsynth" / "samples")
    code = ("import texsynth.samples as s, texsynth.bundled as b; from pathlib import Path; "
            "print(Path(s.__file__).parent == b.sample_dir(), b.load_sample('pebbles').shape)")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(root)])}
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                          env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["True", "(96,", "96,", "3)"]
