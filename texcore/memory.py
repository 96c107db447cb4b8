"""The memory guard: refuse work that would need more than half of the free memory."""
from __future__ import annotations

import contextlib
import contextvars
import os

from .params import ParameterError

__all__ = ["check_memory", "available_memory", "memory_budget", "release_freed", "limit_arenas"]

# A batch worker shares the machine with other workers: its jobs are held to
# its own limit, not to the machine's free memory (texsynth.batch).
_BUDGET: contextvars.ContextVar = contextvars.ContextVar("texsynth_memory_budget", default=None)


def available_memory() -> int:
    """Free physical memory in bytes (8 GiB where the system cannot say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return 8 << 30


_TRIM: list = []


def release_freed() -> bool:
    """Hand the heap's free pages back to the system (glibc's ``malloc_trim``).

    glibc keeps freed blocks below its mmap threshold (which grows to 32 MiB once
    a large array is freed) in the process heap, so the resident size after a
    step of temporaries stays at that step's peak, and the next step's peak adds
    on top: the failure detectors after a 1024x1024 synthesis took a graph cut's
    peak RSS from 111 to 153 MiB that way. Called between such steps it costs a
    few milliseconds; elsewhere (not glibc) it does nothing.

    Returns
    -------
    bool
        Whether anything was given back.

    Examples
    --------
    >>> release_freed() in (True, False)
    True
    """
    if not _TRIM:
        try:
            import ctypes

            _TRIM.append(ctypes.CDLL(None).malloc_trim)
        except (OSError, AttributeError, TypeError):  # not glibc
            _TRIM.append(None)
    return bool(_TRIM[0](0)) if _TRIM[0] is not None else False


def limit_arenas(n: int = 1) -> bool:
    """Let glibc's malloc keep at most ``n`` arenas (``mallopt(M_ARENA_MAX, n)``).

    Each thread that allocates gets an arena of its own (up to 8 per core), and
    an arena keeps the pages of the blocks freed in it: pixel-fast's two worker
    threads each held their chunks' freed buffers, 13 MB of a 512 -> 1024 run's
    peak RSS (benchmarks/bench_memory.py). With one arena the threads reuse one
    heap's free blocks. It is a process-wide setting, for an application's
    entry point (the ``texsynth`` command calls it): it must come before the
    threads allocate, and the library does not change it by itself. Elsewhere
    (not glibc) it does nothing.

    Returns
    -------
    bool
        Whether the limit was set.

    Examples
    --------
    At the start of an application, before any thread allocates:

    >>> limit_arenas(1)  # doctest: +SKIP
    True
    """
    try:
        import ctypes

        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError, TypeError):  # pragma: no cover - not glibc
        return False
    return bool(mallopt(-8, int(n)))  # M_ARENA_MAX


def check_memory(nbytes: int, *, what: str, allow_large: bool = False, cause: str = "size",
                 values=None) -> None:
    """Refuse work that would need more than half of the free memory.

    Parameters
    ----------
    nbytes : int
        Estimated peak bytes of the work.
    what : str
        Description used in the message, e.g. ``"a 20000x20000 graph-cut output"``;
        may name parameters as ``{name}`` / ``{name=}`` placeholders
        (:func:`texcore.params.render_message`).
    allow_large : bool
        Skip the check (the caller takes the risk).
    cause : str
        The parameter to make smaller (``"size"``, or e.g. ``"window"`` when the
        window is what costs the memory); the error's ``name``.
    values : dict, optional
        Values of the parameters named in ``what``.

    Raises
    ------
    ParameterError
        Named ``cause``; its message says ``allow_large=True`` in API terms and
        ``--allow-large`` on the command line.

    Examples
    --------
    >>> check_memory(1 << 20, what="a 512x512 output")
    >>> try:
    ...     check_memory(1 << 60, what="a huge output")
    ... except ValueError as e:
    ...     print(str(e).split(";")[1])
    ...     print(e.cli_message(lambda n: "--" + n.replace("_", "-")).split(";")[1])
    ...     print(e.name)
    ... # doctest: +ELLIPSIS
     use a smaller size or allow_large=True
     use a smaller --size or --allow-large
    size
    """
    budget = _BUDGET.get()
    if budget is not None:
        budget[1].append(int(nbytes))
    if allow_large:
        return
    avail, where = available_memory(), "free"
    if budget is not None and budget[0] is not None and budget[0] < avail:
        avail, where = budget[0], "memory limit of this worker"
    if nbytes > avail // 2:
        raise ParameterError(
            cause,
            f"{what} would need about {nbytes / 2**30:.1f} GiB of memory, "
            f"more than half of the {avail / 2**30:.1f} GiB {where}; "
            f"use a smaller {{{cause}}} or {{allow_large=}}",
            {**(values or {}), "allow_large": True},
        )


@contextlib.contextmanager
def memory_budget(limit: int | None = None):
    """Hold :func:`check_memory` to ``limit`` bytes (when below the free memory)
    inside the block, and collect every estimate it is given there.

    Yields
    ------
    list of int
        The estimates checked inside the block, in bytes, in call order.

    Examples
    --------
    >>> with memory_budget(8 << 20) as seen:
    ...     check_memory(1 << 20, what="a small output")
    ...     try:
    ...         check_memory(8 << 20, what="a large output")
    ...     except ValueError as e:
    ...         print(str(e).split(";")[0].split("half of the ")[1])
    0.0 GiB memory limit of this worker
    >>> seen
    [1048576, 8388608]
    """
    token = _BUDGET.set((limit, []))
    try:
        yield _BUDGET.get()[1]
    finally:
        _BUDGET.reset(token)
