"""Progress bars for long work: on stderr, off when stderr is not a terminal."""
from __future__ import annotations

import sys

from tqdm import tqdm


def progress_bar(total: int | None, desc: str, enabled: bool):
    """A tqdm bar on stderr; disabled unless ``enabled`` and stderr is a terminal."""
    return tqdm(
        total=total,
        desc=desc,
        file=sys.stderr,
        disable=(not enabled) or (not sys.stderr.isatty()),
        leave=False,
        dynamic_ncols=True,
    )
