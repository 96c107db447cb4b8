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
