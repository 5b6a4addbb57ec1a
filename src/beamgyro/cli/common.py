"""Shared CLI pieces: the typer app, common options, JSON output and error handling."""

from __future__ import annotations

import functools
import json
import math
import sys
from collections.abc import Callable
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from ..device import Device, DeviceError
from ..operating import OperatingPoint, rom_at

if TYPE_CHECKING:
    from ..rom.model import ReducedOrderModel

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="beamgyro: design and nonlinear dynamics of beam - rigid body MEMS gyroscopes.",
)
device_app = typer.Typer(no_args_is_help=True, help="Device files.")
app.add_typer(device_app, name="device")

console = Console()
err_console = Console(stderr=True)


class AxisChoice(StrEnum):
    drive = "drive"
    sense = "sense"


class StaticMethod(StrEnum):
    exact = "exact"
    single_mode = "single-mode"


DeviceOpt = Annotated[
    Path | None,
    typer.Option("--device", "-d", help="Device TOML file (default: the thesis device)."),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")]
PlotOpt = Annotated[Path | None, typer.Option("--plot", help="Write a PNG figure here.")]


def load_device(path: Path | None) -> Device:
    """The device from ``path``, or :meth:`Device.thesis` when None."""
    return Device.thesis() if path is None else Device.from_toml(path)


DriveDcOpt = Annotated[float | None, typer.Option(
    "--drive-dc", help="Drive DC voltage V_w [V] (default: the device's).")]
SenseDcOpt = Annotated[float | None, typer.Option(
    "--sense-dc", help="Sense DC voltage V_v [V] (default: the device's).")]
RateOpt = Annotated[float | None, typer.Option(
    "--rate", help="Base rotation rate of the operating point [deg/s] (default: the device's).")]
QOpt = Annotated[float | None, typer.Option(
    "--quality-factor", help="Quality factor of both axes (default: the device's).")]


def operating_point(*, drive_dc: float | None = None, sense_dc: float | None = None,
                    drive_ac: float | None = None, rate_deg_s: float | None = None,
                    quality_factor: float | None = None) -> OperatingPoint:
    """The operating-point options a command was given (None keeps the device's value)."""
    return OperatingPoint(drive_dc=drive_dc, sense_dc=sense_dc, drive_ac=drive_ac,
                          rate_deg_s=rate_deg_s, quality_factor=quality_factor)


def load_rom(path: Path | None, point: OperatingPoint | None = None) -> ReducedOrderModel:
    """The ROM of ``--device`` at the command's operating point, from the one owner
    (:func:`beamgyro.operating.rom_at`); ``rom.device`` is the device at that point."""
    return rom_at(load_device(path), point)


def _clean(obj: Any) -> Any:
    """Make ``obj`` strict-JSON: NaN/inf -> None, numpy scalars/arrays -> Python."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if hasattr(obj, "tolist"):
        return _clean(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def emit_json(data: dict) -> None:
    """Print ``data`` as strict JSON on stdout."""
    sys.stdout.write(json.dumps(_clean(data), indent=2) + "\n")


def friendly_errors(func: Callable) -> Callable:
    """Turn DeviceError (bad input) into one line on stderr and exit status 2."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except DeviceError as exc:
            err_console.print(f"error: {exc}", markup=False, highlight=False, soft_wrap=True)
            raise typer.Exit(code=2) from None

    return wrapper


def save_figure(fig: Any, path: Path, quiet: bool = False) -> None:
    """Write a matplotlib figure as PNG, close it, and say so unless ``quiet``."""
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=120)
    plt.close(fig)
    if not quiet:
        console.print(f"wrote {path}")


def print_table(title: str, rows: dict[str, Any]) -> None:
    """Print a two-column rich table."""
    t = Table(title=title, show_header=False)
    t.add_column("quantity", style="bold")
    t.add_column("value")
    for k, v in rows.items():
        if isinstance(v, float):
            v = f"{v:.7g}"
        elif isinstance(v, list):
            v = ", ".join(f"{x:.7g}" if isinstance(x, float) else str(x) for x in v)
        t.add_row(k, str(v))
    console.print(t)


