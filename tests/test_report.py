"""Report assembly: sections render to Markdown and self-contained HTML; a failing section is
recorded in the report instead of losing the others."""

import base64
import json

import matplotlib.pyplot as plt
import pytest

from beamgyro import Device
from beamgyro.report import SECTION_BUILDERS, TOPICS, build_report
from beamgyro.report.base import Section, Table


def _good(device):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    return Section("good section", ["a paragraph", Table(["a", "b"], [["1", "2"]]),
                                    ("tiny_figure", fig)])


def _bad(device):
    raise RuntimeError("boom")


def test_sections_render_and_failures_are_isolated(tmp_path):
    res = build_report(Device.thesis(), tmp_path, builders=[_bad, _good])
    md = res.markdown.read_text()
    html = res.html.read_text()
    assert "## _bad (failed)" in md and "RuntimeError: boom" in md
    assert "## good section" in md and "| a | b |" in md and "![tiny_figure](tiny_figure.png)" in md
    png = (tmp_path / "tiny_figure.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert base64.b64encode(png).decode() in html  # figures embedded, HTML self-contained
    assert not res.success and "_bad" in res.message


def test_every_capability_contributes_sections_and_rows():
    names = {t.__name__.rsplit(".", 1)[-1] for t in TOPICS}
    assert {"statics", "rotating", "perturbation", "shooting", "dynamics", "noise"} <= names
    assert all(t.SECTIONS and t.ROWS for t in TOPICS)
    assert SECTION_BUILDERS[-1].__name__ == "reproduction_section"


def _figure(title):
    fig, ax = plt.subplots()
    ax.plot([0, 1, 2], [0, 1, 4], "o-")
    ax.set_title(title)
    return fig


def test_figures_rendered_by_the_helper_equal_rendering_here(tmp_path):
    """Figures are drawn in a helper process (overlapping the next sections); the bytes are
    those of drawing them here, and a figure that cannot be pickled is drawn here."""
    from matplotlib.ticker import FuncFormatter

    from beamgyro.report import _png

    fig = _figure("helper")
    ref = _png(_figure("helper"))
    odd = _figure("not picklable")
    odd.axes[0].xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"<{x:g}>"))
    ref_odd = _png(odd)

    def section(device):
        return Section("figures", [("helper", fig), ("odd", odd)])

    res = build_report(Device.thesis(), tmp_path, builders=[section])
    assert res.success
    assert (tmp_path / "helper.png").read_bytes() == ref
    assert (tmp_path / "odd.png").read_bytes() == ref_odd
    html = res.html.read_text()
    assert base64.b64encode(ref).decode() in html and base64.b64encode(ref_odd).decode() in html


def test_sections_option_builds_only_the_named_topics(tmp_path):
    from typer.testing import CliRunner

    from beamgyro.cli import app
    from beamgyro.report import row_builders, section_builders, topic_names
    from beamgyro.report import statics as statics_topic

    assert topic_names()[-1] == "reproduction" and "statics" in topic_names()
    assert section_builders(["statics"]) == list(statics_topic.SECTIONS)
    assert row_builders(["statics"]) == list(statics_topic.ROWS)
    runner = CliRunner()
    bad = runner.invoke(app, ["report", "--sections", "statics,nope", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "sections = 'nope': must be one of" in bad.output
    res = runner.invoke(app, ["report", "--sections", "statics", "--out", str(tmp_path / "r"),
                              "--json"])
    assert res.exit_code == 0, res.output
    titles = [s["title"] for s in json.loads(res.output)["sections"]]
    assert titles and len(titles) == len(statics_topic.SECTIONS)


def test_structure_figure_draws_both_views():
    from beamgyro.plots import structure

    fig = structure(Device.thesis())
    assert len(fig.axes) == 2
    with pytest.raises(TypeError, match="must be a Device"):
        structure(object())
