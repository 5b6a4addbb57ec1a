"""``python -m beamgyro ARGS`` and the ``beamgyro`` script: the command-line interface.

:func:`main` is the console entry point. Around the app it closes the two windows in which a
Ctrl-C would otherwise end the process with a Python traceback or by signal: while the CLI is
still being imported (status 130 and one line ``interrupted: ...``), and after the command has
finished and written its output (the process ends at once with the command's own status).
Before the interpreter exits, the live objects are frozen (:func:`gc.freeze`), so the final
garbage collections do not walk them. A command that compiles numerical kernels for more
than a second says so in one line on stderr (:mod:`beamgyro._core.compiling`).
Inside a command, SIGINT is handled by the command itself (``cli.common.friendly_errors``,
``beamgyro._core.interrupts``). In-process use of :data:`beamgyro.cli.app` (tests, notebooks) does
not go through :func:`main` and keeps the caller's SIGINT handling.
"""

from __future__ import annotations

import gc
import os
import signal
import sys


def _exit_now(code: int, line: str = "") -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    if line:
        os.write(2, line.encode())
    os._exit(code)


def main() -> None:
    """Run the CLI as a program (see the module docstring)."""
    signal.signal(signal.SIGINT,
                  lambda *_: _exit_now(130, "interrupted: before the command started\n"))
    from beamgyro._core.compiling import enable_notice
    from beamgyro.cli import app
    from beamgyro.cli.warmup import estimates

    enable_notice(estimates())  # one line on stderr when a command compiles kernels
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        app(prog_name="beamgyro")
    except SystemExit as done:
        code = done.code if isinstance(done.code, int) else (0 if done.code is None else 1)
        signal.signal(signal.SIGINT, lambda *_: _exit_now(code))
        # The command is over: move every live object to the permanent generation, so the
        # interpreter's final garbage collections do not traverse them. Those collections
        # walked the object graph of numba's type system and took 0.15-0.3 s of a 2 s
        # command. Nothing is lost: atexit handlers and weakref finalizers (temporary
        # directories) still run, modules are still torn down, the standard streams are
        # flushed, and the CLI closes its files itself.
        gc.freeze()
        raise


if __name__ == "__main__":  # pragma: no cover
    main()
