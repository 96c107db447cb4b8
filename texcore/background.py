"""Work started on a second thread while the caller goes on, its result collected later.

A daemon thread, so an interrupted run exits at once instead of waiting for work
whose result nobody will read (``concurrent.futures`` joins its threads at exit:
a 2048 px fill interrupted 4 s in took 4.6 s more to stop).
"""
from __future__ import annotations

import contextvars
import threading

from .blas import use_one_blas_thread

__all__ = ["Beside", "beside"]


class Beside:
    """The handle :func:`beside` returns; :meth:`result` waits for the work."""

    def __init__(self, fn, args, one_blas_thread: bool, name: str):
        self._value = self._error = None
        context = contextvars.copy_context()

        def work():
            if one_blas_thread:
                use_one_blas_thread()
            try:
                self._value = context.run(fn, *args)
            except BaseException as e:  # noqa: BLE001 - re-raised by result()
                self._error = e

        self._thread = threading.Thread(target=work, name=name, daemon=True)
        self._thread.start()

    def result(self):
        """The work's return value, once it has finished; raises what it raised."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._value


def beside(fn, *args, one_blas_thread: bool = False, name: str = "texsynth-beside") -> Beside:
    """Start ``fn(*args)`` on a daemon thread in a copy of this thread's context
    (context variables such as :func:`texcore.blas.threads_here` carry over).

    ``one_blas_thread``: its matrix products run on one BLAS thread (as a method's
    own, where the bytes depend on it).

    >>> job = beside(sum, [1, 2, 3])
    >>> job.result()
    6
    """
    return Beside(fn, args, one_blas_thread, name)
