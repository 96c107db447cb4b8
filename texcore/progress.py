"""Progress bars for long work: on stderr, off when stderr is not a terminal."""
from __future__ import annotations

import sys

from tqdm import tqdm


def progress_bar(total: int | None, desc: str, enabled: bool, *, delay: float = 0.0):
    """A tqdm bar on stderr; disabled unless ``enabled`` and stderr is a terminal.

    ``delay``: seconds before the bar appears, so that a step that is usually quick
    shows nothing and a slow one still shows its progress.
    """
    return tqdm(
        delay=delay,
        total=total,
        desc=desc,
        file=sys.stderr,
        disable=(not enabled) or (not sys.stderr.isatty()),
        leave=False,
        dynamic_ncols=True,
    )
