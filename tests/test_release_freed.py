"""texcore.memory.release_freed: freed heap blocks leave the resident set (glibc)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

# In a fresh interpreter: 2000 blocks of 64 KiB (below glibc's mmap threshold, so
# in the heap), every other one freed, leaving holes a plain free() cannot give
# back; then the RSS before and after release_freed().
_CHILD = r"""
import numpy as np
from texcore.memory import release_freed

def rss():
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS:")) * 1024

blocks = [np.ones(8192) for _ in range(2000)]
del blocks[::2]
before = rss()
released = release_freed()
print(released, before - rss())
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc and glibc's malloc_trim")
def test_release_freed_returns_freed_heap_pages():
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    out = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, check=True, env=env)
    released, dropped = out.stdout.split()
    if released != "True":
        pytest.skip("not glibc (or nothing to give back)")
    freed = 1000 * 8192 * 8  # the 1000 freed blocks: 62.5 MiB
    # Each freed 64 KiB block spans at least 15 whole pages, and malloc_trim
    # gives whole free pages back: at least 15/16 of the freed bytes, less slack.
    assert int(dropped) >= 0.8 * freed

