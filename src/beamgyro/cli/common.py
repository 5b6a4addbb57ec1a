"""Shared CLI pieces: the typer app, common options, JSON / netCDF output and error handling.

Help panels: :data:`PANELS` lists the panels in the order of the analysis and, for each, the
``cli`` modules whose commands it shows (a module may instead set ``HELP_PANEL``; a command's
own ``rich_help_panel=`` wins). ``cli/__init__`` imports the modules in that order, so commands
are listed panel by panel in the order of the analysis.
"""

from __future__ import annotations

import functools
import json
import os
import sys
from collections.abc import Callable
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console
from rich.table import Table
from typer.core import TyperGroup

from ..device import Device, DeviceError
from ..operating import OperatingPoint, rom_at
from ..results import jsonable

if TYPE_CHECKING:
    from ..rom.model import ReducedOrderModel

#: help panels in the order of the analysis -> the ``cli`` modules whose commands they list
PANELS: dict[str, tuple[str, ...]] = {
    "Device & statics": ("statics",),
    "Rotating frame": ("rotating",),
    "Forced response": ("response", "shooting"),
    "Global dynamics": ("dynamics",),
    "Noise": ("noise",),
    "Reports": ("report",),
}
#: panel of commands whose module is in no panel
OTHER_PANEL = "More"

#: old option spellings still accepted (hidden from --help) -> the current spelling
DEPRECATED_OPTIONS = {"--dc-drive": "--drive-dc", "--dc-sense": "--sense-dc"}


def panel_of_module(name: str) -> str:
    """The help panel of the commands of ``cli/<name>.py`` (:data:`PANELS`)."""
    return next((p for p, mods in PANELS.items() if name in mods), OTHER_PANEL)


def _rename_deprecated(args: list[str]) -> list[str]:
    out = []
    for i, a in enumerate(args):
        if a == "--":  # everything after is positional
            return out + args[i:]
        name, eq, value = a.partition("=")
        out.append(DEPRECATED_OPTIONS.get(name, name) + eq + value if name in
                   DEPRECATED_OPTIONS else a)
    return out


class _Group(TyperGroup):
    """The root group: commands listed panel by panel (:data:`PANELS` order; sub-command
    groups such as ``device`` first in their panel, then registration order), and the old
    option spellings of :data:`DEPRECATED_OPTIONS` mapped to the current ones."""

    def list_commands(self, ctx: Any) -> list[str]:
        rank = {p: i for i, p in enumerate(PANELS)}
        names = super().list_commands(ctx)

        def key(item: tuple[int, str]) -> tuple[int, int, int]:
            i, name = item
            cmd = self.commands[name]
            panel = getattr(cmd, "rich_help_panel", None)
            group = hasattr(cmd, "list_commands")  # a sub-command group (device files)
            return (rank.get(panel, len(rank)), 0 if group else 1, i)

        return [n for _, n in sorted(enumerate(names), key=key)]

    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
        return super().parse_args(ctx, _rename_deprecated(list(args)))


app = typer.Typer(
    cls=_Group,
    add_completion=False,
    no_args_is_help=True,
    help="beamgyro: design and nonlinear dynamics of beam - rigid body MEMS gyroscopes.",
)
device_app = typer.Typer(no_args_is_help=True, help="Device files.")
app.add_typer(device_app, name="device", rich_help_panel="Device & statics")

console = Console()
err_console = Console(stderr=True)


def use_agg_backend() -> None:
    """The CLI only writes files: select matplotlib's Agg backend before pyplot is loaded.

    Without importing matplotlib (slow): the ``MPLBACKEND`` variable is read when it is first
    imported. A process that already loaded pyplot (a notebook calling the app) keeps its
    backend. The library itself (``beamgyro.plots``) never chooses a backend.
    """
    if "matplotlib.pyplot" in sys.modules:
        return
    if "matplotlib" in sys.modules:
        import matplotlib

        matplotlib.use("Agg")
    else:
        os.environ["MPLBACKEND"] = "Agg"


def _print_version(value: bool) -> None:
    if value:
        from .. import __version__

        typer.echo(f"beamgyro {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[bool, typer.Option(
        "--version", callback=_print_version, is_eager=True,
        help="Print the version and exit.")] = False,
) -> None:
    use_agg_backend()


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


def fail(message: str) -> None:
    """Print ``error: message`` (one line on stderr) and exit with status 2."""
    err_console.print(f"error: {message}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(code=2)


def save_problem(path: Path) -> str | None:
    """Why ``path`` cannot take a netCDF file (checked before computing), or None."""
    from ..results import NETCDF_SUFFIXES

    if path.suffix.lower() not in NETCDF_SUFFIXES:
        return f"must end in {' or '.join(NETCDF_SUFFIXES)} (netCDF)"
    if path.is_dir():
        return "is a directory"
    folder = path.parent
    if not folder.is_dir():
        return f"folder {str(folder)!r} does not exist"
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"folder {str(folder)!r} is not writable"
    return None


def _check_save(path: Path | None) -> Path | None:
    if path is not None and (reason := save_problem(path)) is not None:
        fail(f"save = {path}: {reason}")
    return path


SaveOpt = Annotated[Path | None, typer.Option(
    "--save", metavar="PATH.nc", callback=_check_save,
    help="Also write the result as a labelled netCDF file (xarray dataset with units).")]


def save_dataset(result: Any, path: Path | None, quiet: bool = False) -> None:
    """Write ``result`` (``to_xarray()``) or a dataset to ``path`` as netCDF-4; say so unless
    ``quiet``. Nothing when ``path`` is None. A failure is ``error: save = PATH: reason``
    (exit 2, via :func:`friendly_errors`) and leaves no file behind."""
    if path is None:
        return
    from ..results import write_netcdf

    try:
        write_netcdf(result, path)
    except OSError as exc:
        raise DeviceError(f"save = {path}: {exc.strerror or exc}") from None
    except (TypeError, ValueError) as exc:
        raise DeviceError(f"save = {path}: cannot encode the result ({exc})") from None
    if not quiet:
        console.print(f"wrote {path}", markup=False, highlight=False)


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


def emit_json(data: dict) -> None:
    """Print ``data`` as strict JSON on stdout (:func:`beamgyro.results.jsonable`)."""
    sys.stdout.write(json.dumps(jsonable(data), indent=2) + "\n")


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
    use_agg_backend()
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


