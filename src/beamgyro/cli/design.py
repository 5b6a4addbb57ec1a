"""CLI commands of the design space: ``sweep`` (grid / lhs / sobol designs on dask) and
``metrics`` (the metrics a sweep can compute)."""

from __future__ import annotations

import math
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer

from beamgyro.cli.common import (
    DeviceOpt,
    JsonOpt,
    PlotOpt,
    SaveOpt,
    app,
    check_limit,
    check_seed,
    console,
    friendly_errors,
    load_device,
    require_cluster,
)
from beamgyro.cli.finish import finish, progress
from beamgyro.device import DeviceError

HELP_PANEL = "Design space"

#: designs listed in ``sweep --json`` (beyond, only the per-metric summary; see --save)
JSON_DESIGNS_MAX = 10_000


class SamplingChoice(StrEnum):
    grid = "grid"
    lhs = "lhs"
    sobol = "sobol"


def _print_metrics(as_json: bool) -> None:
    from beamgyro.design.metrics import metric_table

    rows = metric_table()

    def table() -> None:
        from beamgyro.cli.tables import Table

        t = Table(title="design metrics (--metrics a,b,c)")
        for col in ("name", "unit", "cost", "quantity", "single-device source"):
            t.add_column(col)
        for r in rows:
            t.add_row(r["name"], r["unit"], r["cost"], r["long_name"], r["source"])
        console.print(t)

    finish({"metrics": rows}, as_json=as_json, table=table)


@app.command("metrics")
@friendly_errors
def metrics_cmd(
    metrics: Annotated[str | None, typer.Option(
        "--metrics", help="Comma-separated metric names (default: the cheap ones); 'list' "
        "prints the available metrics.")] = None,
    list_only: Annotated[bool, typer.Option(
        "--list", help="Only list the available metrics (name, unit, cost, source).")] =
    False,
    retune: Annotated[bool, typer.Option(
        "--retune", help="Set the drive DC to the device's own tuning voltage first.")] =
    False,
    device: DeviceOpt = None,
    as_json: JsonOpt = False,
    save: SaveOpt = None,
) -> None:
    """Design metrics of one device: the numbers a sweep computes for each design (a metric
    that cannot be computed is null with its reason; exit 1 then).

    JSON: {"values": {name: value}, "units": {name: unit}, "reasons": {name: why},
    "success", "message"}; with --list (or --metrics list): {"metrics": [{"name", "unit",
    "long_name", "cost", "source"}, ...]}.
    """
    from beamgyro.design.metrics import METRICS, evaluate, resolve_metrics

    if list_only or (metrics is not None and metrics.strip() == "list"):
        _print_metrics(as_json)
        return
    names = resolve_metrics(metrics, "--metrics")
    rec = evaluate(load_device(device), names, retune=retune)
    out = {"values": rec.values, "units": {m: METRICS[m].unit for m in names},
           "reasons": rec.reasons, "success": rec.success, "message": rec.message}

    def table() -> None:
        from beamgyro.cli.tables import Table

        t = Table(title="design metrics")
        for col in ("metric", "value", "unit", "quantity / why not"):
            t.add_column(col)
        for m in names:
            v = rec.values[m]
            t.add_row(m, "—" if not math.isfinite(v) else f"{v:.10g}", METRICS[m].unit,
                      rec.reasons.get(m, METRICS[m].long_name))
        console.print(t)

    finish(rec, as_json=as_json, save=save, data=out, table=table)


def journal_of(save: Path) -> Path:
    """The journal folder of a sweep saved to ``save``: ``<save>.journal`` beside it."""
    return save.with_name(save.name + ".journal")


def remove_journal(folder: Path) -> None:
    """Delete a finished run's journal (only the files the engine writes there)."""
    if not folder.is_dir():
        return
    for p in folder.iterdir():
        if p.name == "manifest.json" or (p.name.startswith("chunk-") and p.suffix == ".json"):
            p.unlink(missing_ok=True)
    try:
        folder.rmdir()
    except OSError:  # something else lives there: leave it
        pass


def _summary(ds: Any, names: tuple[str, ...]) -> dict[str, dict]:
    import numpy as np

    from beamgyro.design.metrics import METRICS

    out = {}
    for m in names:
        vals = np.asarray(ds[m].values, dtype=float).ravel()
        ok = vals[np.isfinite(vals)]
        out[m] = {"unit": METRICS[m].unit, "long_name": METRICS[m].long_name,
                  "n_valid": int(ok.size),
                  "min": float(ok.min()) if ok.size else None,
                  "max": float(ok.max()) if ok.size else None,
                  "mean": float(ok.mean()) if ok.size else None}
    return out


def _records(ds: Any, fields: list[str], names: tuple[str, ...]) -> list[dict]:
    import numpy as np

    flat = ds.stack(_d=list(ds[names[0]].dims)) if ds[names[0]].ndim > 1 else ds
    cols = {f: np.asarray(flat[f].values, dtype=float).ravel() for f in fields}
    vals = {m: np.asarray(flat[m].values, dtype=float).ravel() for m in names}
    reasons = {m: np.asarray(flat[f"{m}_reason"].values).ravel() for m in names}
    n = len(vals[names[0]])
    out = []
    for i in range(n):
        rec: dict[str, Any] = {f: float(cols[f][i]) for f in fields}
        rec |= {m: float(vals[m][i]) for m in names}
        why = {m: str(reasons[m][i]) for m in names if str(reasons[m][i])}
        if why:
            rec["reasons"] = why
        out.append(rec)
    return out


@app.command("sweep")
@friendly_errors
def sweep_cmd(
    vary: Annotated[list[str] | None, typer.Option(
        "--vary", metavar="FIELD=LO:HI[:N]",
        help="A device or operating-point field and its values, with units: "
        "beam.width=9um:11um:21 (grid of 21), electrodes.drive_gap=1.5um:2.5um (a range for "
        "lhs / sobol). Repeat for more fields. Fields: [section].[key] of the device file.")]
    = None,
    metrics: Annotated[str | None, typer.Option(
        "--metrics", help="Comma-separated metric names (default: the cheap ones); 'list' "
        "prints them (also: beamgyro metrics).")] = None,
    sampling: Annotated[SamplingChoice, typer.Option(
        help="grid (product of every --vary's N), lhs (Latin hypercube) or sobol "
        "(scrambled Sobol'), the last two with --samples.")] = SamplingChoice.grid,
    samples: Annotated[int | None, typer.Option(
        help="Designs of an lhs / sobol sweep (1 to 1000000).")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the lhs / sobol designs.")] = 0,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", metavar="ADDRESS", help="Dask scheduler of an existing cluster "
        "(tcp://HOST:PORT, from 'dask scheduler'); default: a local cluster on this machine; "
        "'synchronous': no cluster, in this process.")] = None,
    workers: Annotated[int | None, typer.Option(
        help="Worker processes of the local cluster (default: the available cores).")] = None,
    chunk: Annotated[int | None, typer.Option(
        help="Designs per dask task (default: about 8 tasks per worker, at most 64).")] = None,
    retune: Annotated[bool, typer.Option(
        "--retune", help="Set each design's drive DC to its own tuning voltage (the drive DC "
        "matching the sense frequency at its sense DC) before its metrics are computed "
        "(default: every design keeps the device file's drive_dc).")] = False,
    device: DeviceOpt = None,
    as_json: JsonOpt = False,
    plot: PlotOpt = None,
    save: SaveOpt = None,
) -> None:
    """Metrics over a design space: a grid or quasi-random designs of device fields,
    evaluated on a dask cluster (local by default, --scheduler for an existing one).

    With --save, finished designs are journalled in PATH.nc.journal/ as they complete; the
    same command run again after an interrupt resumes from it (the journal is removed once
    the dataset is written). JSON: {"success", "message", "sampling", "n_designs",
    "n_computed", "n_failed", "vary", "retune", "metrics": {name: {"unit", "min", "max",
    "mean", "n_valid"}}, "designs": [{field: SI value, metric: value, "reasons": {...}}, ...]}.
    """
    from beamgyro.design.fields import parse_vary
    from beamgyro.design.metrics import resolve_metrics
    from beamgyro.design.sweep import design_changes, sweep

    if metrics is not None and metrics.strip() == "list":
        _print_metrics(as_json)
        return
    if not vary:
        raise DeviceError("--vary: a value is required (FIELD=LO:HI[:N], e.g. "
                          "beam.width=9um:11um:21)")
    varies = [parse_vary(v) for v in vary]
    names = resolve_metrics(metrics, "--metrics")
    check_limit("sweep", "--samples", samples)
    check_limit("sweep", "--workers", workers)
    check_limit("sweep", "--chunk", chunk)
    check_seed("--seed", seed)
    if scheduler is not None and not scheduler.strip():
        raise DeviceError("--scheduler = '': give an address such as tcp://127.0.0.1:8786")
    require_cluster("sweep", scheduler)
    design_changes(varies, sampling.value, samples, seed)  # reject bad sizes before starting
    base = load_device(device)
    store = journal_of(save) if save is not None else None
    kwargs: dict[str, Any] = {"scheduler": scheduler, "workers": workers, "chunk": chunk,
                              "store": store, "retune": retune}
    with progress("sweep", unit="designs", quiet=as_json) as cb:
        ds = sweep(base, varies, names, sampling=sampling.value, samples=samples, seed=seed,
                   progress=cb, **kwargs)
    success = bool(ds.attrs.get("success", 0))
    fields = [v.field for v in varies]
    summary = _summary(ds, names)
    n = int(ds.attrs["n_designs"])
    out: dict[str, Any] = {
        "success": success, "message": str(ds.attrs["message"]), "sampling": sampling.value,
        "seed": seed, "n_designs": n, "n_computed": int(ds.attrs["n_computed"]),
        "n_failed": int(ds.attrs["n_failed"]), "vary": [v.to_dict() for v in varies],
        "retune": retune, "metrics": summary}
    if as_json:
        if n <= JSON_DESIGNS_MAX:
            out["designs"] = _records(ds, fields, names)
        else:
            out["designs_omitted"] = f"{n} designs (more than {JSON_DESIGNS_MAX}): see --save"

    def figure():
        from beamgyro.plots.design import sweep_map

        return sweep_map(ds, names[:4])

    def table() -> None:
        from beamgyro.cli.tables import Table

        t = Table(title=f"sweep: {n} designs ({sampling.value}), {out['n_computed']} "
                  f"evaluated, {out['n_failed']} with a failed metric")
        for col in ("metric", "unit", "min", "mean", "max", "valid"):
            t.add_column(col)
        for m, s in summary.items():
            def f(x: float | None) -> str:
                return "—" if x is None or not math.isfinite(x) else f"{x:.6g}"
            t.add_row(m, s["unit"], f(s["min"]), f(s["mean"]), f(s["max"]),
                      f"{s['n_valid']}/{n}")
        console.print(t)
        if not success:
            console.print(out["message"], markup=False, highlight=False)

    note = (f"{out['n_computed']} of {n} designs kept in {store}; run the same command again "
            "to resume") if store is not None else (f"{out['n_computed']} of {n} designs "
                                                   "evaluated (not kept: --save keeps a "
                                                   "journal for a resumed run)")
    # an interrupted sweep's message starts with "interrupted" (success false)
    finish(out, as_json=as_json, save=save, plot=plot, figure=figure, table=table,
           dataset=lambda: ds, note=note)
    if store is not None:  # complete and written to --save: the journal has done its job
        remove_journal(store)
