"""Run one writer function in forked processes and threads at once (tests of shared files)."""

from __future__ import annotations

import multiprocessing
import threading
from collections.abc import Callable, Sequence


def run_writers(target: Callable[..., None], process_args: Sequence[tuple],
                thread_args: Sequence[tuple], timeout: float = 120.0) -> None:
    """Call ``target(*args)`` in one forked process per ``process_args`` item (forked before
    any thread starts) and one thread per ``thread_args`` item; wait for all and assert every
    process exited with status 0."""
    ctx = multiprocessing.get_context("fork")
    procs = [ctx.Process(target=target, args=a) for a in process_args]
    for p in procs:
        p.start()
    threads = [threading.Thread(target=target, args=a) for a in thread_args]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for p in procs:
        p.join(timeout=timeout)
        assert p.exitcode == 0, f"writer process exited with {p.exitcode}"
