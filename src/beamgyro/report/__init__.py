"""Design report (Markdown + self-contained HTML) and the thesis reproduction section.

A report is a list of :class:`Section` objects, each made by one builder function. Every
capability has a topic module here (``statics``, ``rotating``, ...) exporting ``SECTIONS``
(section builders) and ``ROWS`` (thesis-reproduction row builders); this package assembles them.
A section holds paragraphs, tables and figures; the same structure is rendered to Markdown
(figures as PNG files beside it) and to HTML (figures embedded as base64 PNG).
"""

from __future__ import annotations

import base64
import html
import importlib
import io
import pkgutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from matplotlib.figure import Figure

from ..device import Device
from .base import ReproductionRow, Section, Table
from .reproduction import reproduction_rows, reproduction_section

__all__ = [
    "ROW_BUILDERS",
    "SECTION_BUILDERS",
    "ReportResult",
    "ReproductionRow",
    "Section",
    "Table",
    "build_report",
    "reproduction_rows",
]

_NOT_TOPICS = {"base", "reproduction"}
# every other module here is a capability's topic: ``SECTIONS``, ``ROWS`` and ``ORDER``
TOPICS = sorted(
    (importlib.import_module(f"{__name__}.{m.name}") for m in pkgutil.iter_modules(__path__)
     if m.name not in _NOT_TOPICS),
    key=lambda mod: getattr(mod, "ORDER", 100),
)

SECTION_BUILDERS: list[Callable[[Device], Section]] = [
    b for topic in TOPICS for b in topic.SECTIONS
] + [reproduction_section]
ROW_BUILDERS: list[Callable[[], list[ReproductionRow]]] = [
    b for topic in TOPICS for b in topic.ROWS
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
    failed: list[str] = []
    try:
        for build in builders or SECTION_BUILDERS:
            name = build.__name__.replace("_section", "")
            if progress:
                progress(name)
            try:
                sec = build(device)
            except KeyboardInterrupt:
                raise
            except Exception as exc:  # noqa: BLE001 - one failing section must not lose the rest
                failed.append(name)
                sec = Section(f"{name} (failed)", [
                    f"This section could not be built for this device: "
                    f"{type(exc).__name__}: {exc}"])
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
                    fname, fig = block
                    data = _png(fig)
                    plt.close(fig)
                    path = out / f"{fname}.png"
                    path.write_bytes(data)
                    figures.append(path)
                    md += [f"![{fname}]({path.name})", ""]
                    b64 = base64.b64encode(data).decode()
                    body.append(f'<img alt="{fname}" src="data:image/png;base64,{b64}">')
            md_path.write_text("\n".join(md))
    except KeyboardInterrupt:
        message = "interrupted: the finished sections were written"
    if failed and message == "ok":
        message = f"sections that could not be built: {', '.join(failed)}"
    md_path.write_text("\n".join(md))
    html_path.write_text(
        f"<!doctype html><html><head><meta charset='utf-8'><title>beamgyro report</title>"
        f"<style>{_CSS}</style></head><body>{''.join(body)}</body></html>"
    )
    return ReportResult(md_path, html_path, figures, time.perf_counter() - t0,
                        message == "ok", message)
