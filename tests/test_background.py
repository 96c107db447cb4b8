"""texcore.background: work on a second thread, its result or error collected later."""
from __future__ import annotations

import threading

import pytest

from texcore.background import beside
from texcore.blas import threads_here, worker_threads


def test_beside_returns_the_result_and_raises_the_error():
    assert beside(sorted, [3, 1, 2]).result() == [1, 2, 3]

    def broken():
        raise ValueError("no")

    job = beside(broken)
    with pytest.raises(ValueError, match="no"):
        job.result()


def test_beside_runs_on_a_daemon_thread_in_the_callers_context():
    # A daemon thread: an interrupted run does not wait for it at exit. The caller's context
    # variables (here a thread cap) carry over.
    seen = {}

    def where():
        seen["daemon"] = threading.current_thread().daemon
        seen["main"] = threading.current_thread() is threading.main_thread()
        return worker_threads(8, 8)

    with threads_here(1):
        assert beside(where).result() == 1
    assert seen == {"daemon": True, "main": False}
