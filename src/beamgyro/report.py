"""Design report (Markdown + self-contained HTML) and the thesis reproduction section.

A report is a list of :class:`Section` objects, each made by one builder function in
``SECTION_BUILDERS`` (one per capability: statics and modes now; later capabilities append
theirs). A section holds paragraphs, tables and figures; the same structure is rendered to
Markdown (figures as PNG files beside it) and to HTML (figures embedded as base64 PNG).
"""

from __future__ import annotations

import base64
import html
import io
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from matplotlib.figure import Figure

from . import plots
from .device import Device
from .modes import frequency_vs_dc, natural_frequencies
from .reproduction import reproduction_rows
from .statics import contact_limit, pull_in, static_curve, static_deflection

__all__ = ["ReportResult", "SECTION_BUILDERS", "Section", "Table", "build_report"]


@dataclass
class Table:
    """A simple table: header and rows of strings."""

    header: list[str]
    rows: list[list[str]]


@dataclass
class Section:
    """One report section: ordered blocks (str paragraph, Table, or (name, Figure))."""

    title: str
    blocks: list[str | Table | tuple[str, Figure]] = field(default_factory=list)


def _fmt(x: float, digits: int = 6) -> str:
    return f"{x:.{digits}g}"


def _with_delta(device: Device, delta: float) -> Device:
    beam = device.beam.model_dump()
    beam["width"] = delta * device.beam.thickness
    return device.model_copy(update={"beam": beam})


def summary_section(device: Device) -> Section:
    """Frequencies, mismatch, pull-in and contact limit of the device."""
    op = device.operation
    rows = []
    freq = {}
    for axis, dc in (("drive", op.drive_dc), ("sense", op.sense_dc)):
        m0 = natural_frequencies(device, axis, 3, 0.0)
        m1 = natural_frequencies(device, axis, 1, dc)
        vp = pull_in(device, axis, op.rotation_rate_deg_s)
        cl = contact_limit(device, axis)
        st = static_deflection(device, axis, dc)
        freq[axis] = m1.frequencies_hz[0] if m1.success else float("nan")
        rows.append([
            axis,
            ", ".join(_fmt(f, 7) for f in m0.frequencies_hz),
            f"{_fmt(dc, 5)} V → {_fmt(freq[axis], 7)}",
            _fmt(st.center_deflection, 5),
            _fmt(vp.voltage_v, 7),
            f"{_fmt(cl.center_deflection, 4)} (at {_fmt(cl.voltage_v, 5)} V, unstable branch)",
        ])
    table = Table(
        ["axis", "unloaded f₁, f₂, f₃ [Hz]", "DC-loaded f₁ [Hz]", "static w_c [gap]",
         "pull-in V_P [V]", "contact limit w_c [gap]"],
        rows,
    )
    mismatch = freq["drive"] - freq["sense"]
    return Section(
        f"Summary: {device.name}",
        [
            "Exact eigenproblem of the Rayleigh beam with the eccentric rigid body (eqs. 3.34-3.39), "
            "linearised about the exact static equilibrium; pull-in from the exact stationary "
            f"solution at Ω = {op.rotation_rate_deg_s:g} °/s (eqs. 3.40-3.43).",
            table,
            f"Drive − sense frequency mismatch at the operating DC voltages: "
            f"**{_fmt(mismatch, 5)} Hz**.",
        ],
    )


def statics_section(device: Device) -> Section:
    """Fig. 3.1 (with Δ = 0.9/1/1.1), Fig. 3.2 and Fig. 3.3 kinds."""
    deltas = (0.9, 1.0, 1.1)
    devs = {f"Δ = {d:g}": _with_delta(device, d) for d in deltas}
    curves = {ax: {lab: static_curve(dv, ax) for lab, dv in devs.items()}
              for ax in ("drive", "sense")}
    fig31 = plots.static_deflection(curves)
    fcurves = {ax: {lab: frequency_vs_dc(dv, ax) for lab, dv in devs.items()}
               for ax in ("drive", "sense")}
    fig32 = plots.frequency_vs_dc(fcurves)
    rates = (18.0, 1800.0, 18000.0, 180000.0)
    exact = {r: static_curve(device, "drive", 120, r, "exact") for r in rates}
    single = {r: static_curve(device, "drive", 120, r, "single-mode") for r in rates}
    fig33 = plots.stationary_comparison(exact, single)
    vp_rows = [[_fmt(r, 6), _fmt(exact[r].pull_in_v, 8), _fmt(single[r].pull_in_v, 8),
                f"{100 * (single[r].pull_in_v / exact[r].pull_in_v - 1):+.3f} %"] for r in rates]
    return Section(
        "Statics and natural frequencies (thesis chapter 3.2-3.3.1)",
        [
            "Static deflection of the body centre vs DC voltage: solid stable, dashed unstable "
            "branch; dash-dotted: physical contact limit (structure tip w(1) + 2ê w'(1) = 1). "
            "The width of the beam is varied (Δ = a/b).",
            ("fig3_1_static_deflection", fig31),
            "First natural frequency vs DC voltage up to pull-in, where it vanishes.",
            ("fig3_2_frequency_vs_dc", fig32),
            "Stationary solution with rotation: exact (filled) vs single-mode (open) model.",
            ("fig3_3_stationary", fig33),
            Table(["Ω [°/s]", "V_P exact [V]", "V_P single-mode [V]", "difference"], vp_rows),
        ],
    )


def reproduction_section(device: Device) -> Section:
    """Thesis reproduction table (always computed with Device.thesis())."""
    rows = reproduction_rows()
    table = Table(
        ["where", "quantity", "thesis", "ours", "unit", "rel. diff.", "explanation"],
        [[r.where, r.quantity, str(r.thesis), str(r.ours), r.unit,
          "—" if r.relative_difference is None else f"{100 * r.relative_difference:+.4f} %",
          r.explanation] for r in rows],
    )
    return Section(
        "Thesis reproduction",
        ["Computed with `Device.thesis()` (E = 169 GPa, ε = 8.85e-12 F/m, A = L_M h); see "
         "docs/errata.md for why Table 3.1 as printed does not reproduce the tables.", table],
    )


SECTION_BUILDERS: list[Callable[[Device], Section]] = [
    summary_section,
    statics_section,
    reproduction_section,
]


@dataclass(frozen=True)
class ReportResult:
    """Paths written by :func:`build_report` and the time it took."""

    markdown: Path
    html: Path
    figures: list[Path]
    seconds: float
    success: bool = True
    message: str = "ok"


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def _md_table(t: Table) -> str:
    lines = ["| " + " | ".join(t.header) + " |", "|" + "---|" * len(t.header)]
    lines += ["| " + " | ".join(r) + " |" for r in t.rows]
    return "\n".join(lines)


def _html_table(t: Table) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in t.header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in t.rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


_CSS = (
    "body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
    "table{border-collapse:collapse;margin:1em 0;font-size:0.9em}"
    "td,th{border:1px solid #bbb;padding:3px 7px}th{background:#eee}img{max-width:100%}"
)


def build_report(
    device: Device,
    out_dir: str | Path = "beamgyro-report",
    builders: list[Callable[[Device], Section]] | None = None,
    progress: Callable[[str], None] | None = None,
) -> ReportResult:
    """Write ``report.md`` (+ PNG figures) and a self-contained ``report.html`` to ``out_dir``.

    Each section is written as soon as it is built, so an interrupted run keeps the finished
    sections in ``report.md``.
    """
    import matplotlib.pyplot as plt

    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md_path, html_path = out / "report.md", out / "report.html"
    md = [f"# beamgyro design report: {device.name}", ""]
    body = [f"<h1>beamgyro design report: {html.escape(device.name)}</h1>"]
    figures: list[Path] = []
    message = "ok"
    try:
        for build in builders or SECTION_BUILDERS:
            if progress:
                progress(build.__name__.replace("_section", ""))
            sec = build(device)
            md += [f"## {sec.title}", ""]
            body.append(f"<h2>{html.escape(sec.title)}</h2>")
            for block in sec.blocks:
                if isinstance(block, str):
                    md += [block, ""]
                    body.append(f"<p>{html.escape(block).replace('**', '')}</p>")
                elif isinstance(block, Table):
                    md += [_md_table(block), ""]
                    body.append(_html_table(block))
                else:
                    name, fig = block
                    data = _png(fig)
                    plt.close(fig)
                    path = out / f"{name}.png"
                    path.write_bytes(data)
                    figures.append(path)
                    md += [f"![{name}]({path.name})", ""]
                    b64 = base64.b64encode(data).decode()
                    body.append(f'<img alt="{name}" src="data:image/png;base64,{b64}">')
            md_path.write_text("\n".join(md))
    except KeyboardInterrupt:
        message = "interrupted: the finished sections were written"
    md_path.write_text("\n".join(md))
    html_path.write_text(
        f"<!doctype html><html><head><meta charset='utf-8'><title>beamgyro report</title>"
        f"<style>{_CSS}</style></head><body>{''.join(body)}</body></html>"
    )
    return ReportResult(md_path, html_path, figures, time.perf_counter() - t0,
                        message == "ok", message)
