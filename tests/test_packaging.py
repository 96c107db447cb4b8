"""The installed package must contain every package of the source tree and the samples."""
from __future__ import annotations

from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib")  # Python >= 3.11

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_is_listed_in_pyproject():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    listed = set(config["tool"]["setuptools"]["packages"])
    found = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for top in ("synth", "mapping", "render", "texsynth")
        for p in (ROOT / top).rglob("__init__.py")
    }
    assert found <= listed, f"missing from pyproject.toml packages: {sorted(found - listed)}"
    assert "texsynth.samples" in listed
    assert config["tool"]["setuptools"]["package-dir"]["texsynth.samples"] == "samples"


def test_samples_are_bundled():
    from texsynth.bundled import DEFAULT_SAMPLE, sample_paths

    paths = sample_paths()
    assert DEFAULT_SAMPLE in paths and len(paths) >= 3
    assert all(p.stat().st_size > 0 for p in paths.values())
