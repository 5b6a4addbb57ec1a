"""Command-line interface (typer). Thin: parse, call the library, print, write files.

Every command takes ``--device PATH`` (default: the built-in thesis device) and ``--json`` for
scripting. Invalid input prints one line ``error: ...`` and exits with status 2.
"""

from __future__ import annotations

import functools
import json
import math
import sys
from collections.abc import Callable
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from .device import Device, DeviceError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="beamgyro: design and nonlinear dynamics of beam - rigid body MEMS gyroscopes.",
)
device_app = typer.Typer(no_args_is_help=True, help="Device files.")
app.add_typer(device_app, name="device")

console = Console()
err_console = Console(stderr=True)


class AxisChoice(str, Enum):
    drive = "drive"
    sense = "sense"


class StaticMethod(str, Enum):
    exact = "exact"
    single_mode = "single-mode"


DeviceOpt = Annotated[
    Path | None,
    typer.Option("--device", "-d", help="Device TOML file (default: the thesis device)."),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")]


def load_device(path: Path | None) -> Device:
    """The device from ``path``, or :meth:`Device.thesis` when None."""
    return Device.thesis() if path is None else Device.from_toml(path)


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


@device_app.command("init")
@friendly_errors
def device_init(
    path: Annotated[Path, typer.Argument(help="Where to write the file.")] = Path("device.toml"),
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing file.")] = False,
) -> None:
    """Write the reference (thesis) device file for editing."""
    if path.exists() and not force:
        raise DeviceError(f"path = {str(path)!r}: file exists (use --force to overwrite)")
    Device.thesis().save_toml(path)
    console.print(f"wrote {path}")


@app.command()
@friendly_errors
def modes(
    axis: Annotated[AxisChoice, typer.Option(help="drive (w, z) or sense (v, y).")] =
    AxisChoice.drive,
    dc: Annotated[float | None, typer.Option(help="DC voltage [V] (default: 0 V, unloaded).")] =
    None,
    count: Annotated[int, typer.Option(help="Number of modes.")] = 3,
    device: DeviceOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Exact natural frequencies of one axis, linearised about the static equilibrium."""
    from .modes import natural_frequencies

    res = natural_frequencies(load_device(device), axis.value, count, 0.0 if dc is None else dc)
    if as_json:
        emit_json(res.to_dict())
    else:
        print_table(f"{axis.value} modes", res.to_dict())
    if not res.success:
        raise typer.Exit(code=1)


@app.command()
@friendly_errors
def static(
    dc: Annotated[float, typer.Option(help="DC voltage [V].")],
    axis: Annotated[AxisChoice, typer.Option(help="drive or sense.")] = AxisChoice.drive,
    rate: Annotated[float, typer.Option(help="Rotation rate [deg/s].")] = 0.0,
    method: Annotated[StaticMethod, typer.Option(help="exact or single-mode.")] =
    StaticMethod.exact,
    device: DeviceOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Static deflection (gap fractions, stable branch) at a DC voltage."""
    from .statics import static_deflection

    res = static_deflection(load_device(device), axis.value, dc, rate, method.value)
    if as_json:
        emit_json(res.to_dict())
    else:
        print_table(f"{axis.value} static equilibrium", res.to_dict() | {"message": res.message})


@app.command("pull-in")
@friendly_errors
def pull_in_cmd(
    axis: Annotated[AxisChoice, typer.Option(help="drive or sense.")] = AxisChoice.drive,
    rate: Annotated[float, typer.Option(help="Rotation rate [deg/s].")] = 0.0,
    method: Annotated[StaticMethod, typer.Option(help="exact or single-mode.")] =
    StaticMethod.exact,
    device: DeviceOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Static pull-in voltage and centre deflection."""
    from .statics import pull_in

    res = pull_in(load_device(device), axis.value, rate, method.value)
    if as_json:
        emit_json(res.to_dict())
    else:
        print_table(f"{axis.value} static pull-in", res.to_dict())


@app.command()
@friendly_errors
def report(
    device: DeviceOpt = None,
    out: Annotated[Path, typer.Option("--out", help="Output directory.")] =
    Path("beamgyro-report"),
) -> None:
    """Write the design report (Markdown + HTML with figures) for the device."""
    from .report import build_report

    dev = load_device(device)
    with console.status("building report") as status:
        res = build_report(dev, out, progress=lambda name: status.update(f"section: {name}"))
    console.print(f"wrote {res.markdown} and {res.html} ({len(res.figures)} figures, "
                  f"{res.seconds:.1f} s)")
    if not res.success:
        console.print(res.message)
        raise typer.Exit(code=130)


@app.command()
@friendly_errors
def reproduce(
    as_json: JsonOpt = False,
    out: Annotated[Path | None, typer.Option("--out", help="Also write Markdown here.")] = None,
) -> None:
    """Thesis reproduction table: thesis value, ours, relative difference, explanation."""
    from .reproduction import reproduction_rows, rows_to_markdown

    rows = reproduction_rows()
    if out is not None:
        out.write_text("# Thesis reproduction\n\nGenerated by `beamgyro reproduce --out "
                       f"{out}`.\n\n" + rows_to_markdown(rows) + "\n")
    if as_json:
        emit_json({"rows": [r.to_dict() for r in rows]})
        return
    t = Table(title="thesis reproduction")
    for col in ("where", "quantity", "thesis", "ours", "unit", "rel. diff.", "explanation"):
        t.add_column(col)
    for r in rows:
        rd = r.relative_difference
        t.add_row(r.where, r.quantity, str(r.thesis), str(r.ours), r.unit,
                  "—" if rd is None else f"{100 * rd:+.4f} %", r.explanation)
    console.print(t)


def main() -> None:  # pragma: no cover
    app()
