"""The ending of every command and the progress bar of its long run.

:func:`finish` writes a command's outputs in one fixed order and turns its result into the
exit status; :func:`progress` is the one progress bar (rich, on stderr) handed to the
analyses as their ``progress`` callback. Every command of ``cli/`` ends with :func:`finish`
and draws its progress with :func:`progress` (docs/architecture.md, "Adding a capability").
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import typer

from beamgyro._core.interrupts import raise_if_interrupted
from beamgyro.cli import common

__all__ = ["NO_RESULT_PREFIX", "finish", "progress"]

#: start of the stderr line of a command whose result is not valid (exit 1)
NO_RESULT_PREFIX = "no valid result"


def _field(result: Any, name: str, default: Any) -> Any:
    if isinstance(result, Mapping):
        return result.get(name, default)
    return getattr(result, name, default)


def finish(result: Any, *, as_json: bool, save: Path | None = None,
           plot: Path | None = None, figure: Callable[[], Any] | None = None,
           table: str | Callable[[], None] | None = None, data: Mapping | None = None,
           dataset: Callable[[], Any] | None = None, note: str = "") -> None:
    """End a command: its outputs in one fixed order, then its exit status.

    1. ``--save``: the netCDF file (``dataset()``, default the result itself), ``wrote PATH``
       unless ``as_json``. A failure is ``error: save = PATH: ...`` (exit 2) before anything
       else is written or printed.
    2. ``--plot``: the figure ``figure()`` (built only when asked), ``wrote PATH`` unless
       ``as_json``.
    3. The result: with ``as_json`` the JSON of ``data`` (default ``result.to_dict()``, or
       the result itself when it is a mapping), and nothing else on stdout; otherwise
       ``table``: a title (:func:`~beamgyro.cli.common.print_table` of the same data) or a
       function printing the human table.
    4. A run that an interrupt cut short (SIGINT recorded, or the result's ``message`` says
       "interrupted"): ``interrupted: <note>`` on stderr, exit 130
       (:func:`beamgyro._core.interrupts.raise_if_interrupted`); the partial result was
       saved, plotted and printed above.
    5. ``success`` false: the line ``no valid result: <message>`` on stderr, exit 1 (the
       JSON, printed above, says the same in ``"success"`` / ``"message"``).

    Files that only one command writes (``optimize --out``, ``reproduce --out``) are written
    by the command before it calls this.

    Parameters
    ----------
    result : object or mapping
        The analysis result (``success``, ``message``, ``to_dict()``, ``to_xarray()``), or
        the JSON dictionary itself (its ``"success"`` / ``"message"`` keys count).
    as_json : bool
        ``--json``: JSON only on stdout; no "wrote" lines.
    save, plot : Path, optional
        ``--save`` / ``--plot`` (None: not asked).
    figure : callable, optional
        ``figure() -> matplotlib Figure``, called only with ``plot``.
    table : str or callable, optional
        The human output (None: none).
    data : mapping, optional
        The JSON (and the rows of a titled table) when it is not ``result.to_dict()``.
    dataset : callable, optional
        ``dataset()`` -> what ``--save`` writes when it is not the result.
    note : str, optional
        What an interrupted run kept (the ``interrupted:`` line).
    """
    if save is not None:
        common.save_dataset(result if dataset is None else dataset(), save, quiet=as_json)
    if plot is not None:
        if figure is None:
            raise TypeError("finish: plot given without a figure")
        common.save_figure(figure(), plot, quiet=as_json)
    if as_json or isinstance(table, str):
        if data is None:
            data = result.to_dict() if hasattr(result, "to_dict") else result
    if as_json:
        common.emit_json(data)  # type: ignore[arg-type]
    elif isinstance(table, str):
        common.print_table(table, data)  # type: ignore[arg-type]
    elif table is not None:
        table()
    view = SimpleNamespace(success=_field(result, "success", True),
                           message=_field(result, "message", ""),
                           outcome=_field(result, "outcome", ""))
    raise_if_interrupted(view, note)
    if not view.success:
        common.print_line(f"{NO_RESULT_PREFIX}: {view.message or 'success is false'}")
        raise typer.Exit(code=common.EXIT_NO_RESULT)


def _amount(x: Any) -> str:
    if isinstance(x, numbers.Integral) or (isinstance(x, float) and x.is_integer()
                                           and abs(x) < 1e6):
        return str(int(x))
    return f"{x:.3g}" if isinstance(x, numbers.Real) else str(x)


@contextmanager
def progress(label: str, total: float | None = None, *, quiet: bool,
             unit: str | None = None) -> Iterator[Callable[..., None] | None]:
    """The progress bar of a long run, on stderr; yields the analysis' ``progress`` callback.

    Nothing is drawn, and None is yielded (the analyses' ``progress=None``), when ``quiet``
    (``--json``) or when stderr is not a terminal (a pipe, a file, a test). Otherwise a
    transient rich bar (gone when the block ends) and a callback taking every signature the
    analyses call it with:

    * ``cb(done, total)``: a count (with ``unit`` or ``total`` given): basin rows, noise
      blocks, simulated seconds, designs; the bar fills, ``done/total unit``, time left;
    * ``cb(step, parameter, *state)``: a continuation (neither given): ``label: point
      step, parameter p`` beside a pulsing bar;
    * ``cb(text)``: a stage (FE meshes, report sections, datasheet tests): ``label: text``.

    Parameters
    ----------
    label : str
        What runs (the command's name).
    total : float, optional
        The count at the end, if known before the first call.
    quiet : bool
        Draw nothing (``--json``).
    unit : str, optional
        The unit of a count (``"rows"``, ``"s"``, ``"designs"``).

    Yields
    ------
    callable or None
        The callback, or None when nothing is drawn.
    """
    console = common.err_console
    if quiet or not console.is_terminal:
        yield None
        return
    from rich.progress import (
        BarColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    counting = unit is not None or total is not None
    suffix = f" {unit}" if unit else ""

    def count(done: Any, tot: Any) -> str:
        return f"{_amount(done)}/{'?' if tot is None else _amount(tot)}{suffix}"

    with Progress(TextColumn("{task.description}", markup=False,
                             style="progress.description"),
                  BarColumn(), TextColumn("{task.fields[count]}", markup=False),
                  TimeRemainingColumn() if counting else TimeElapsedColumn(),
                  console=console, transient=True, redirect_stdout=False) as bar:
        task = bar.add_task(label, total=total, count=count(0, total) if counting else "")

        def update(*args: Any) -> None:
            if args and isinstance(args[0], str):
                bar.update(task, description=f"{label}: {args[0]}")
            elif counting and args:
                tot = args[1] if len(args) > 1 else None
                fields: dict[str, Any] = {"completed": args[0], "count": count(args[0], tot)}
                if tot is not None:
                    fields["total"] = tot
                bar.update(task, **fields)
            elif args:
                where = f"point {args[0]}"
                if len(args) > 1 and isinstance(args[1], numbers.Real):
                    where += f", parameter {args[1]:.6g}"
                bar.update(task, description=f"{label}: {where}")

        yield update
