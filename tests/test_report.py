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


# -----------------------------------------------------------------------------------------
# issue 22: the report is about the user's device
# -----------------------------------------------------------------------------------------
def _file_table(name):
    """The [operation] table of a test device file, read with tomllib (not through Device)."""
    import tomllib
    from pathlib import Path

    path = Path(__file__).parent / "devices" / f"{name}.toml"
    return tomllib.loads(path.read_text())["operation"]


@pytest.mark.parametrize("name", ["designer", "lowq_rect"])
def test_operating_values_are_derived_from_the_device(name):
    """V_AC from the device's own onset (perturbation.onset), σ inside its folds, Q from the
    file, the matched DC from tuning.py, pull-in from statics, rates below Ω_c."""
    import numpy as np
    from conftest import other_device

    from beamgyro.perturbation import frequency_response, multivaluedness_onset
    from beamgyro.report.values import Q_MULTIPLES, VAC_MULTIPLES, report_values
    from beamgyro.rom.build import rom_at
    from beamgyro.statics import pull_in
    from beamgyro.statics.tuning import tune_drive_dc
    from beamgyro.structure.validity import rotation_limit

    dev = other_device(name)
    v = report_values(dev)
    assert not v.thesis and not v.reproduction
    onset = multivaluedness_onset(rom_at(dev))
    assert onset.success
    responses = [frequency_response(rom_at(dev), vac=x) for x in v.vacs]
    folds = [r.folds for r in responses]
    if name == "designer":
        for vac, m in zip(v.vacs, VAC_MULTIPLES, strict=True):
            assert vac == pytest.approx(m * onset.vac_v, rel=5e-3)
        # the V_AC straddle the onset: single-valued below it, two folds above it
        assert len(folds[0]) == 0 and len(folds[1]) >= 2 and len(folds[2]) >= 2
        for sigma, f in zip(v.sigmas, folds[1:], strict=True):
            lo, hi = sorted(x.parameter for x in f)[::len(f) - 1]
            assert lo < sigma < hi  # σ of the force-responses inside the fold range
    else:
        # Q = 100: the cusp lies at 0.75 gap (contact: 0.80); 1.5 and 3 × the onset would
        # drive the body beyond contact, so the largest V_AC peaks at PEAK_CAP × the contact
        # limit (statics) and every response stays single-valued
        from beamgyro.report.values import PEAK_CAP
        from beamgyro.statics import contact_limit

        limit = contact_limit(dev, "drive").center_deflection
        peak = max(float(np.max(b.drive_amplitude)) for b in responses[-1].branches)
        assert peak == pytest.approx(PEAK_CAP * limit, rel=2e-2)
        assert max(v.vacs) < onset.vac_v and not any(folds)
        assert v.vacs == pytest.approx([0.25 * v.vacs[-1], 0.5 * v.vacs[-1], v.vacs[-1]],
                                       rel=5e-3)
    q_file = float(_file_table(name)["quality_factor_drive"])
    assert v.quality_factor_drive == q_file
    assert v.q_values == pytest.approx([m * q_file for m in Q_MULTIPLES])
    tuned = tune_drive_dc(dev, dev.operation.sense_dc).drive_dc_v
    assert v.tuned_drive_dc_v == pytest.approx(tuned, rel=1e-12)
    if name == "designer":  # the file says: drive DC tuned to 14.5999 V
        assert v.tuned_drive_dc_v == pytest.approx(14.5999, abs=1e-3)
    assert v.drive_pull_in_v == pytest.approx(pull_in(dev, "drive").voltage_v, rel=1e-9)
    omega_c = rotation_limit(dev).rate_deg_s
    assert max(v.rates) < 2e-3 * omega_c and max(v.static_rates) < 2e-2 * omega_c


def test_operating_values_of_a_high_q_device_straddle_its_onset():
    """Q = 10,000: the slow flow's cusp search returns a cusp beyond contact; the report's onset
    is where the responses first fold (the V_AC below it single-valued, above it folded)."""
    from conftest import other_device

    from beamgyro.perturbation import frequency_response
    from beamgyro.report.values import report_values
    from beamgyro.rom.build import rom_at

    dev = other_device("highq_tuned")
    v = report_values(dev)
    rom = rom_at(dev)
    assert v.onset_drive_amplitude < v.contact_limit
    assert not frequency_response(rom, vac=0.98 * v.onset_vac_v).folds
    assert len(frequency_response(rom, vac=1.02 * v.onset_vac_v).folds) >= 2
    assert v.fold_ranges[0] is None and v.fold_ranges[1] is not None
    # a second method: the cusp of the two-parameter fold locus (seeded above the onset)
    from beamgyro.bifurcation import fold_locus

    locus = fold_locus(rom, "perturbation", ds_max=0.15, seed=v.vacs[-1], vac_max=2 * v.vacs[-1])
    assert locus.cusps
    assert v.onset_vac_v == pytest.approx(min(c.p2 for c in locus.cusps), rel=2e-3)


def test_the_thesis_device_keeps_the_thesis_cases():
    from beamgyro.report.values import THESIS_CASES, is_thesis_device, report_values

    dev = Device.thesis().model_copy(update={"name": "renamed"})
    assert is_thesis_device(dev)
    v = report_values(dev)
    assert v.thesis and v.reproduction
    assert v.vacs == THESIS_CASES["vacs"] and v.sigmas == THESIS_CASES["sigmas"]
    assert v.tuned_drive_dc_v == pytest.approx(10.731, abs=1e-3)  # the thesis' printed value


@pytest.mark.parametrize("name", ["designer", "lowq_rect"])
def test_report_of_a_device_carries_no_thesis_constants(name, tmp_path):
    """A non-thesis device's report: its own V_AC, σ, Q in the tables and titles; no thesis
    number or canned sentence; no reproduction table."""
    from conftest import other_device

    from beamgyro.report import default_builders, section_builders
    from beamgyro.report.dynamics import jumps_section
    from beamgyro.report.reproduction import reproduction_section
    from beamgyro.report.values import report_values

    dev = other_device(name)
    v = report_values(dev)
    assert reproduction_section not in default_builders(v)
    topics = ["statics", "spec", "perturbation"] + (["branching"] if name == "designer" else [])
    builders = section_builders(topics) + ([jumps_section] if name == "designer" else [])
    res = build_report(dev, tmp_path, builders, values=v)
    assert res.success, res.message
    md = res.markdown.read_text()
    thesis = ["10.731", "Q = 400", "Q = 600", "Q = 800", "0.43 V", "−245", "-245",
              "18000 °/s", "lies beyond the physical limit", "Thesis reproduction", "1.888"]
    if name == "designer":  # (lowq_rect's own σ happens to round to −147 Hz)
        thesis += ["−147", "-147"]
    for thesis_text in thesis:
        assert thesis_text not in md, thesis_text
    for vac in v.vacs:
        assert f"V_AC = {vac:g} V" in md or f"vac = {vac:g} V" in md
    for sigma in v.sigmas:
        assert f"| {sigma:g} |" in md  # the force-response table
    assert f"Q = {v.quality_factor_drive:g}" in md
    for q in v.q_values:
        assert f"Q = {q:g}" in md


def test_reproduction_section_for_the_thesis_device_or_on_request(tmp_path, monkeypatch):
    from conftest import other_device

    from beamgyro.report import default_builders, reproduction
    from beamgyro.report.base import ReproductionRow
    from beamgyro.report.values import report_values

    assert reproduction.reproduction_section in default_builders(report_values(Device.thesis()))
    dev = other_device("designer")
    assert reproduction.reproduction_section not in default_builders(report_values(dev))
    asked = report_values(dev, reproduction=True)
    assert reproduction.reproduction_section in default_builders(asked)
    # the CLI: --reproduction adds the table (rows stubbed: the real ones take minutes)
    from typer.testing import CliRunner

    from beamgyro.cli import app

    monkeypatch.setattr(reproduction, "reproduction_rows",
                        lambda builders=None: [ReproductionRow("§x", "stub", 1.0, 1.0, "V")])
    path = str(tmp_path.parent / f"{tmp_path.name}_dev.toml")
    dev.save_toml(path)
    out = tmp_path / "r"
    res = CliRunner().invoke(app, ["report", "--device", path, "--sections", "spec",
                                   "--reproduction", "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    titles = [s["title"] for s in json.loads(res.stdout)["sections"]]
    assert titles[-1] == "Thesis reproduction"
    res = CliRunner().invoke(app, ["report", "--device", path, "--sections", "spec",
                                   "--out", str(out), "--json"])
    assert "Thesis reproduction" not in [s["title"] for s in json.loads(res.stdout)["sections"]]


def test_report_options_vac_sigma_spec(tmp_path):
    """--vac / --sigma replace the derived values everywhere they are shown; --spec gives the
    pass/fail of each constraint (the designer's tuning voltage 14.5999 V fails <= 12 V)."""
    from typer.testing import CliRunner

    from beamgyro.cli import app

    spec = tmp_path / "spec.toml"
    spec.write_text('[spec]\nmax_tuning_voltage = "12 V"\nmin_pull_in_margin = 2\n')
    dev = str(tmp_path.parent / f"{tmp_path.name}_designer.toml")
    from conftest import other_device

    other_device("designer").save_toml(dev)
    out = tmp_path / "r"
    runner = CliRunner()
    res = runner.invoke(app, ["report", "--device", dev, "--sections", "statics,spec,perturbation",
                              "--vac", "0.05,0.12", "--sigma=-33.5", "--spec", str(spec),
                              "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert data["values"]["vacs"] == [0.05, 0.12] and data["values"]["sigmas"] == [-33.5]
    assert data["values"]["overrides"] == ["--vac", "--sigma"]
    md = (out / "report.md").read_text()
    assert "given by --vac" in md and "given by --sigma" in md
    assert "V_AC = 0.12 V" in md and "| -33.5 |" in md
    assert "tuning_voltage <= 12 V | 14.5999 V | FAIL" in md
    assert "pull_in_margin >= 2" in md and "fails 1 of 2 constraints" in md
    for args, field in ((["--vac", "0.1,x"], "vac"), (["--vac", "-0.1"], "vac"),
                        (["--sigma", "nan"], "sigma"), (["--spec", str(tmp_path / "no.toml")],
                                                        "spec file")):
        bad = runner.invoke(app, ["report", "--device", dev, "--sections", "spec",
                                  "--out", str(out)] + args)
        assert bad.exit_code == 2, bad.output
        assert bad.output.strip().startswith(f"error: {field}")


def test_sobol_axis_is_taken_from_the_data():
    """A total index above 1 (small-sample estimate) is not clipped by the axis."""
    from types import SimpleNamespace

    import numpy as np

    from beamgyro.plots.design_mc import sobol_bars

    sens = SimpleNamespace(metrics=("m",), factors=("a", "b"),
                           total=np.array([[1.4, 0.2]]), total_conf=np.array([[0.3, 0.1]]),
                           first_order=np.array([[1.2, -0.3]]),
                           first_order_conf=np.array([[0.2, 0.1]]))
    fig = sobol_bars(sens)
    (lo1, hi1), (lo2, hi2) = (ax.get_ylim() for ax in fig.axes[:2])  # S_1, S_T panels
    assert hi1 >= 1.2 + 0.2 and lo1 <= -0.3 - 0.1  # bar + error bar inside the axes
    assert hi2 >= 1.4 + 0.3 and lo2 <= 0.0
    plt.close(fig)


def test_cusp_labels_of_two_loci_do_not_overlap():
    from types import SimpleNamespace

    import numpy as np

    from beamgyro.plots import fold_locus

    def locus(method, p1, p2):
        # loci spanning 100 Hz and 0.3 V, as the designer's: its two cusps (−15.3 Hz,
        # 0.101 V) and (−15.0 Hz, 0.095 V) lie a label's height apart
        b = SimpleNamespace(p1=np.array([p1, p1 - 100]), p2=np.array([p2, p2 + 0.3]),
                            drive_max=np.array([0.2, 0.3]))
        return SimpleNamespace(method=method, branches=[b], turning_points=[],
                               cusps=[SimpleNamespace(p1=p1, p2=p2)],
                               parameters=("sigma", "vac"))

    fig = fold_locus({"perturbation": locus("perturbation", -15.3, 0.101),
                      "shooting": locus("shooting", -15.0, 0.095)})
    fig.canvas.draw()
    from matplotlib.text import Text

    # the text boxes themselves (an annotation's extent includes its leader line)
    boxes = [Text.get_window_extent(t) for t in fig.axes[0].texts
             if t.get_text().startswith("cusp")]
    assert len(boxes) == 2 and not boxes[0].overlaps(boxes[1])
    plt.close(fig)


def test_limit_lines_and_percentiles_are_labelled():
    """The physical-limit line of the shooting figures and the p05/p95 lines of the Monte Carlo
    histograms carry their values in the legend."""
    from types import SimpleNamespace

    import numpy as np

    from beamgyro.plots import shooting_response
    from beamgyro.rom.response import ResponseBranch, ResponseResult

    sig = np.linspace(-10, 10, 5)
    amp = np.full(5, 0.1)
    br = ResponseBranch("sigma_hz", sig, amp, amp, amp, amp, np.ones(5, bool))
    res = ResponseResult("frequency-response", "shooting", [br], [], {"vac_v": 0.1}, True, "ok")
    fig = shooting_response({"case": res}, hlines={"physical limit": 0.775})
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "physical limit = 0.775" in labels
    plt.close(fig)
    from beamgyro.plots.design_mc import montecarlo_histograms

    vals = np.linspace(1.0, 2.0, 21)
    stats = SimpleNamespace(p05=1.05, p95=1.95, units="1", failed=0, valid=21)
    mc = SimpleNamespace(stats={"x": stats}, dataset={"x": SimpleNamespace(values=vals)},
                         sensitivity=None, yield_result=SimpleNamespace(spec=None),
                         options=SimpleNamespace(samples=21), yield_fraction=1.0)
    fig = montecarlo_histograms(mc)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["p05 = 1.05", "p95 = 1.95"]
    plt.close(fig)


def test_lock_time_line_is_annotated():
    """The dotted lock-time line of the closed-loop figure says what it is and when."""
    from conftest import other_device

    from beamgyro.gyro.simulate import GyroOptions, simulate_gyro
    from beamgyro.plots import gyro_run
    from beamgyro.rom.build import rom_at

    run = simulate_gyro(rom_at(other_device("designer")),
                        GyroOptions(readout="am", rate="0", duration_s=0.45,
                                    fidelity="envelope", record_rate_hz=2000.0))
    lock = run.figures["lock_time_s"]
    assert lock == lock  # locked within the run (not NaN)
    fig = gyro_run(run)
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert f"drive locked at {lock:.3g} s" in legend
    assert f"drive locked at {lock:.3g} s" in fig.axes[0].get_title()
    plt.close(fig)


def test_fem_comparison_is_cached_in_a_fresh_cache_folder(tmp_path, monkeypatch):
    """The report's FE numbers are written to the disk cache even when its folder does not
    exist yet (a fresh home), and read back instead of recomputed (FE stubbed: the caching
    is what is tested)."""
    from beamgyro.fem import compare

    monkeypatch.setenv("BEAMGYRO_CACHE_DIR", str(tmp_path / "new" / "cache"))
    monkeypatch.delenv("BEAMGYRO_NO_CACHE", raising=False)
    calls = []

    def fake_compute(dev, level, poisson):
        calls.append(dev.name)
        return compare.GeometryComparison(dev.name, 20.0, *([1000.0] * 8), 100)

    monkeypatch.setattr(compare, "_compute", fake_compute)
    monkeypatch.setattr(compare, "fem_pull_in", lambda dev, axis, opts: (40.0,))
    devs = [Device.thesis()]
    first = compare.compare_geometries(devs)
    assert calls == [Device.thesis().name]
    assert list((tmp_path / "new" / "cache").glob("fem_compare_*.json"))
    second = compare.compare_geometries(devs)
    assert calls == [Device.thesis().name]  # read from the cache, not recomputed
    assert second[1] == first[1] and second[0][0].fe_drive_hz == 1000.0
