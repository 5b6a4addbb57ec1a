"""Fabrication tolerances, spec / yield, Sobol' sensitivity and optimisation (issue 12).

References: the process model's own definition (over-etch narrows widths and widens gaps by
the same 2δ), first-order propagation of the tolerances with finite-difference
sensitivities of the single-device metric (``design.metrics.evaluate``), the Ishigami
function's closed-form Sobol' indices, hand-built datasets for the yield, and re-evaluation
of the optimiser's design by the single-device functions.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from beamgyro.cli import app
from beamgyro.design.fields import apply_changes
from beamgyro.design.metrics import evaluate
from beamgyro.design.montecarlo import MonteCarloOptions, monte_carlo, statistics
from beamgyro.design.process import (
    OVER_ETCH,
    Factor,
    changes_from_factors,
    parse_tolerance,
    parse_tolerances,
    sample_tolerances,
)
from beamgyro.design.sensitivity import sobol_indices
from beamgyro.design.spec import Constraint, load_spec, parse_constraint, parse_spec, yield_of
from beamgyro.device import Device, DeviceError

runner = CliRunner()
THESIS = Device.thesis()


# -- process model ---------------------------------------------------------------------------
def test_over_etch_narrows_widths_and_widens_gaps_together():
    tols = parse_tolerances(["process.over_etch=0.05um"], THESIS)
    s = sample_tolerances(THESIS, tols, 50, seed=3, full=True)
    for delta, ch in zip(s.x[:, 0], s.changes, strict=True):
        dev = apply_changes(THESIS, ch)
        # every width by -2δ, every gap by +2δ, the beam longer by 2δ: the same δ
        assert dev.beam.width == pytest.approx(THESIS.beam.width - 2 * delta, abs=1e-18)
        assert dev.body.width == pytest.approx(THESIS.body.width - 2 * delta, abs=1e-18)
        assert dev.body.length == pytest.approx(THESIS.body.length - 2 * delta, abs=1e-18)
        assert dev.electrodes.drive_gap == pytest.approx(THESIS.electrodes.drive_gap
                                                         + 2 * delta, abs=1e-18)
        assert dev.electrodes.sense_gap - THESIS.electrodes.sense_gap == pytest.approx(
            THESIS.beam.width - dev.beam.width, abs=1e-18)
        assert dev.beam.length - THESIS.beam.length == pytest.approx(2 * delta, abs=1e-18)
        # the device layer is not etched laterally
        assert dev.beam.thickness == THESIS.beam.thickness
        assert dev.body.thickness == THESIS.body.thickness
        assert dev.electrodes.width == THESIS.electrodes.width
    # every over-etched field the device has (no per-axis electrode keys on the thesis device)
    assert set(s.changes[0]) == set(OVER_ETCH) - {"electrodes.drive_electrode_length",
                                                  "electrodes.sense_electrode_length"}


def test_thickness_is_one_layer_and_deviations_add():
    tols = parse_tolerances(["process.thickness=2%", "beam.thickness=0.1um",
                             "material.youngs_modulus=1%:uniform"], THESIS)
    x = np.array([[0.01, 2e-8, -0.005]])
    ch = changes_from_factors(THESIS, tols, x)[0]
    assert ch["body.thickness"] == pytest.approx(THESIS.body.thickness * 1.01, rel=1e-14)
    assert ch["beam.thickness"] == pytest.approx(THESIS.beam.thickness * 1.01 + 2e-8,
                                                 rel=1e-14)
    assert ch["material.youngs_modulus"] == pytest.approx(169e9 * 0.995, rel=1e-14)


@pytest.mark.parametrize("method", ["random", "sobol", "lhs"])
def test_sampled_moments(method):
    tols = parse_tolerances(["process.over_etch=0.05um", "beam.width=1%:uniform"], THESIS)
    s = sample_tolerances(THESIS, tols, 4096, seed=1, method=method, full=True)
    assert np.std(s.x[:, 0]) == pytest.approx(5e-8, rel=0.05)
    assert abs(np.mean(s.x[:, 0])) < 5e-8 * 0.08
    assert np.abs(s.x[:, 1]).max() <= 0.01  # uniform on ±1 %
    assert np.std(s.x[:, 1]) == pytest.approx(0.01 / math.sqrt(3), rel=0.05)
    again = sample_tolerances(THESIS, tols, 4096, seed=1, method=method, full=True)
    assert np.array_equal(s.x, again.x)  # the seed fixes the designs


@pytest.mark.parametrize("text, match", [
    ("process.over_etch=2%", r"must be a length"),
    ("process.over_etch=1um", r"must be < 2e-07 m .*drive_gap"),
    ("beam.thickness=20%", r"must be <= 10%"),
    ("beam.thickness=-1%", r"must be > 0"),
    ("beam.foo=1%", r"unknown field"),
    ("beam.width=1um:gauss", r"distribution must be one of"),
    ("material.youngs_modulus=1 um", r"wrong unit"),
    ("nonsense", r"must read 'field=value'"),
])
def test_bad_tolerances(text, match):
    with pytest.raises(DeviceError, match=match) as err:
        parse_tolerance(text, THESIS)
    assert "\n" not in str(err.value)


# -- spec and yield ---------------------------------------------------------------------------
def test_spec_units_and_yield_on_a_hand_built_dataset(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text('[spec]\nmax_tuning_voltage = "15000 mV"\nmin_pull_in_margin = 2\n'
                    'max_arw = "0.1 deg/s/Hz^0.5"\n')
    spec = load_spec(path)
    by = {c.key: c for c in spec.constraints}
    assert by["max_tuning_voltage"].limit == pytest.approx(15.0)
    assert by["max_arw"].limit == pytest.approx(6.0)  # 0.1 °/s/√Hz = 6 °/√h
    assert parse_spec({"spec": {"max_arw": "5 deg/sqrt(h)"}}).constraints[0].limit == 5.0
    tv = [10.0, 16.0, math.nan, 12.0, 14.0]
    margin = [3.0, 3.0, 3.0, 1.5, 2.0]
    arw = [1.0, 1.0, 1.0, 1.0, 7.0]
    reasons = ["", "", "not tunable: 20518.3 Hz < 20562.3 Hz", "", ""]
    ds = xr.Dataset({"tuning_voltage": ("design", tv), "pull_in_margin": ("design", margin),
                     "arw": ("design", arw), "tuning_voltage_reason": ("design", reasons)})
    y = yield_of(ds, spec)
    assert y.yield_fraction == pytest.approx(1 / 5)  # only design 0 meets all three
    assert list(y.passed) == [True, False, False, False, False]
    rates = {c.constraint.metric: c.pass_rate for c in y.constraints}
    assert rates == {"tuning_voltage": 3 / 5, "pull_in_margin": 4 / 5, "arw": 4 / 5}
    assert [c.undefined for c in y.constraints] == [1, 0, 0]
    assert y.failure_reasons == {"tuning_voltage: not tunable: # Hz < # Hz": 1}
    # without a spec: the designs whose every metric was computed
    assert yield_of(ds, None, ["tuning_voltage", "arw"]).yield_fraction == pytest.approx(4 / 5)


def test_constraint_parser():
    c = parse_constraint("tuning_voltage<=15V")
    assert (c.metric, c.kind, c.limit) == ("tuning_voltage", "max", 15.0)
    c = parse_constraint("pull_in_margin >= 2")
    assert (c.kind, c.limit) == ("min", 2.0)
    assert parse_constraint("mismatch_hz<=0.1kHz").metric == "mismatch"  # alias, converted
    assert parse_constraint("mismatch_hz<=0.1kHz").limit == pytest.approx(100.0)
    assert list(Constraint("x", "min", 1.0).passes([0.5, 1.0, math.nan])) == [False, True,
                                                                              False]
    for bad, match in [("tuning_voltage<15V", "must read"), ("foo>=1", "unknown metric"),
                       ("tuning_voltage<=15m", "wrong unit")]:
        with pytest.raises(DeviceError, match=match):
            parse_constraint(bad)
    for data, match in [({"spec": {"limit_arw": 1}}, "unknown key"),
                        ({"spec": {}}, "at least one"), ({"other": {}}, "unknown table"),
                        ({"spec": {"max_arw": True}}, "must be a number")]:
        with pytest.raises(DeviceError, match=match):
            parse_spec(data)


# -- Sobol' indices: Ishigami through the pipeline ---------------------------------------
def test_sobol_ishigami_against_closed_form():
    a, b = 7.0, 0.1

    def ishigami(x):
        return {"y": np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2
                + b * x[:, 2] ** 4 * np.sin(x[:, 0])}

    factors = [Factor(f"x{i}", "uniform", math.pi) for i in (1, 2, 3)]
    res = sobol_indices(factors, ishigami, n=2048, seed=2)
    var = a**2 / 8 + b * math.pi**4 / 5 + b**2 * math.pi**8 / 18 + 0.5
    v1 = 0.5 * (1 + b * math.pi**4 / 5) ** 2
    v2 = a**2 / 8
    vt3 = 8 * b**2 * math.pi**8 / 225
    s1 = [v1 / var, v2 / var, 0.0]
    st = [(v1 + vt3) / var, v2 / var, vt3 / var]
    assert res.first_order[0] == pytest.approx(s1, abs=0.03)
    assert res.total[0] == pytest.approx(st, abs=0.03)
    assert res.most_sensitive("y") == "x1"
    assert res.evaluations == 2048 * 5
    # the Monte-Carlo driver runs the same pipeline on a plain model
    mc = monte_carlo(THESIS, ["beam.width=1%:uniform"],
                     MonteCarloOptions(samples=256, sobol=True, sobol_samples=256),
                     evaluate=lambda x: {"y": 3.0 * x[:, 0]})
    assert mc.sensitivity.total[0, 0] == pytest.approx(1.0, abs=0.02)
    assert mc.stats["y"].std == pytest.approx(3 * 0.01 / math.sqrt(3), rel=0.1)


def test_statistics_of_failed_designs():
    s = statistics("m", [1.0, 2.0, math.nan, 3.0], "Hz")
    assert (s.mean, s.valid, s.failed, s.p50) == (2.0, 3, 1, 2.0)
    assert s.std == pytest.approx(1.0)


# -- first-order propagation of the mismatch ---------------------------------------------
def test_mismatch_std_against_first_order_propagation():
    tols = parse_tolerances(["process.over_etch=0.002um", "process.thickness=0.1%",
                             "material.youngs_modulus=0.2%"], THESIS)
    mc = monte_carlo(THESIS, tols, MonteCarloOptions(samples=64, seed=5, method="sobol",
                                                     metrics=("mismatch",)),
                     scheduler="synchronous")
    var = 0.0
    for j, t in enumerate(tols):  # central differences of the single-device metric
        h = np.zeros((2, len(tols)))
        h[0, j], h[1, j] = t.sigma, -t.sigma
        up, down = (evaluate(apply_changes(THESIS, ch), ["mismatch"]).values["mismatch"]
                    for ch in changes_from_factors(THESIS, tols, h))
        var += ((up - down) / 2) ** 2
    linear = math.sqrt(var)
    assert mc.stats["mismatch"].failed == 0
    assert mc.stats["mismatch"].std == pytest.approx(linear, rel=0.08)
    nominal = evaluate(THESIS, ["mismatch"]).values["mismatch"]
    assert mc.stats["mismatch"].mean == pytest.approx(nominal, abs=0.2 * linear)


# -- CLI --------------------------------------------------------------------------------------
@pytest.mark.parametrize("args, match", [
    (["--tolerance", "process.over_etch=2%"], r"tolerance process.over_etch"),
    (["--tolerance", "beam.width=1%", "--tolerance", "beam.width=2%"], r"given twice"),
    (["--samples", "0"], r"--samples = 0"),
    (["--sobol", "--sobol-samples", "3"], r"--sobol-samples = 3: must be a power of 2"),
    (["--metrics", "nope"], r"--metrics = 'nope': unknown metric"),
    (["--method", "grid"], r"method = 'grid'"),
    (["--spec", "/nonexistent/spec.toml"], r"spec file"),
    (["--scheduler", "nowhere"], r"--scheduler = 'nowhere'"),
])
def test_montecarlo_bad_input_exit_2(args, match):
    res = runner.invoke(app, ["montecarlo", *args, "--json"])
    assert res.exit_code == 2, res.output
    assert res.stdout == ""
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    assert re.search(match, lines[0]), lines[0]


def test_montecarlo_cli_json(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text('[spec]\nmin_pull_in_margin = 3.5\n')
    res = runner.invoke(app, ["montecarlo", "--samples", "12", "--seed", "4", "--metrics",
                              "pull_in,pull_in_margin", "--scheduler", "synchronous",
                              "--spec", str(spec), "--save", str(tmp_path / "mc.nc"),
                              "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["samples"] == 12
    for k in ("mean", "std", "p05", "p95"):
        assert math.isfinite(out["metrics"]["pull_in_margin"][k])
    ds = xr.open_dataset(tmp_path / "mc.nc")
    margin = ds["pull_in_margin"].values
    assert out["yield"] == pytest.approx(np.mean(margin >= 3.5))
    assert np.array_equal(ds["passed"].values, (margin >= 3.5).astype(np.int8))
    # every design's margin is the single-device one (engine == single-device function)
    dev = apply_changes(THESIS, {f: float(ds[f].values[0]) for f in ds.attrs["fields"]
                                 .split(",")})
    assert margin[0] == pytest.approx(evaluate(dev, ["pull_in_margin"]).values
                                      ["pull_in_margin"], rel=1e-12)
    ds.close()


# -- optimisation ---------------------------------------------------------------------------
def test_optimum_meets_its_constraints_by_the_single_device_functions(tmp_path):
    from beamgyro.noise import linear_mtn
    from beamgyro.rom.build import rom_at
    from beamgyro.statics import pull_in

    out = tmp_path / "best.toml"
    res = runner.invoke(app, ["optimize", "--vary", "beam.width=9.5um:10.5um", "--objective",
                              "arw", "--constraint", "pull_in_margin>=3.8", "--population",
                              "6", "--generations", "2", "--scheduler", "synchronous",
                              "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    best = Device.from_toml(out)
    assert best.beam.width == pytest.approx(data["best"]["beam.width"], rel=1e-14)
    assert 9.5e-6 <= best.beam.width <= 10.5e-6
    margin = pull_in(best, "drive").voltage_v / best.operation.drive_dc
    assert margin >= 3.8
    assert data["constraints"][0]["met"] is True
    assert data["metrics"]["arw"] == pytest.approx(linear_mtn(rom_at(best))
                                                   .arw_deg_per_sqrt_h, rel=1e-12)
    assert data["objective"]["min:arw"] == data["metrics"]["arw"]


@pytest.mark.parametrize("args, match", [
    (["--vary", "beam.width=8um", "--objective", "arw"], r"--vary"),
    (["--vary", "beam.width=8um:12um", "--objective", "nope"], r"--objective = 'nope'"),
    (["--vary", "beam.width=8um:12um", "--objective", "arw", "--constraint", "arw<5"],
     r"constraint"),
    (["--vary", "beam.width=8um:12um", "--objective", "yield"], r"needs --robust"),
    (["--vary", "beam.width=8um:12um", "--objective", "arw", "--out", "x.txt"], r"out"),
])
def test_optimize_bad_input_exit_2(args, match):
    res = runner.invoke(app, ["optimize", *args, "--json"])
    assert res.exit_code == 2, res.output
    assert res.stdout == ""
    assert re.search(match, res.output.strip()), res.output


def test_montecarlo_resumes_from_its_journal(tmp_path):
    opts = MonteCarloOptions(samples=6, seed=2, metrics=("pull_in_margin",), sobol=True,
                             sobol_samples=2)
    tols = ["process.over_etch=0.05um", "process.thickness=2%"]
    first = monte_carlo(THESIS, tols, opts, store=tmp_path / "j", scheduler="synchronous")
    assert (tmp_path / "j" / "samples").is_dir() and (tmp_path / "j" / "sobol").is_dir()
    again = monte_carlo(THESIS, tols, opts, store=tmp_path / "j", scheduler="synchronous")
    xr.testing.assert_identical(first.to_xarray(), again.to_xarray())
    assert first.to_dict() == again.to_dict()


def test_robust_optimisation_reports_a_yield():
    from beamgyro.design.optimize import OptimizeOptions, optimize

    res = optimize(THESIS, ["beam.width=9.8um:10.2um"], ["yield"], ["pull_in_margin>=3.8"],
                   OptimizeOptions(population=4, generations=1, robust=4, min_yield=0.25),
                   scheduler="synchronous")
    y = res.objective["max:yield"]
    assert 0.0 <= y <= 1.0 and y * 4 == round(y * 4)  # a fraction of the 4 samples
    assert res.evaluations == 4 * 4


def test_two_objectives_give_a_nondominated_front():
    from beamgyro.design.optimize import OptimizeOptions, optimize

    res = optimize(THESIS, ["beam.width=9um:11um"], ["arw", "max:pull_in_margin"], (),
                   OptimizeOptions(population=6, generations=2), scheduler="synchronous")
    f = res.pareto_objectives * np.array([1.0, -1.0])  # both minimised
    assert len(res.pareto) >= 1 and f.shape == (len(res.pareto), 2)
    for i in range(len(f)):  # no point of the front dominates another
        others = np.delete(f, i, axis=0)
        assert not np.any(np.all(others <= f[i], axis=1) & np.any(others < f[i], axis=1))
    assert res.best in [p["fields"] for p in res.pareto]


def test_figures_show_the_spec_limits_and_the_indices():
    import matplotlib

    matplotlib.use("Agg")
    from beamgyro import plots

    spec = parse_spec({"spec": {"max_mismatch": "5 Hz"}})
    mc = monte_carlo(THESIS, ["beam.width=1%"],
                     MonteCarloOptions(samples=64, sobol=True, sobol_samples=8), spec,
                     evaluate=lambda x: {"mismatch": 1000.0 * x[:, 0]})
    fig = plots.montecarlo_histograms(mc)
    limits = [ln.get_xdata()[0] for ax in fig.axes for ln in ax.get_lines()
              if ln.get_linestyle() == "--"]
    assert limits == [5.0]  # the spec limit is drawn on the mismatch histogram
    fig2 = plots.sobol_bars(mc.sensitivity)
    heights = [p.get_height() for p in fig2.axes[1].patches]
    assert heights == pytest.approx([mc.sensitivity.total[0, 0]])
    assert mc.yield_fraction == pytest.approx(np.mean(1000.0 * mc.sample.x[:, 0] <= 5.0))


def test_yield_objective_needs_no_yield_floor_and_its_value_is_the_sample_fraction(tmp_path):
    """``--objective yield`` with the default ``--min-yield`` (issue 22: "no feasible design").

    The constraint is met by about half of the tolerance samples at best, below the 0.9 floor
    that applies to other objectives; maximising the yield must still give a design, whose
    yield is recounted here with the single-device pull-in on each perturbed design.
    """
    from beamgyro.design.fields import apply_changes
    from beamgyro.design.montecarlo import DEFAULT_TOLERANCES
    from beamgyro.design.optimize import OptimizeOptions, optimize
    from beamgyro.design.process import changes_from_factors, factor_matrix, parse_tolerances
    from beamgyro.statics import pull_in

    opts = OptimizeOptions(population=4, generations=2, robust=6, seed=3)
    res = optimize(THESIS, ["beam.width=9.5um:10.5um"], ["yield"], ["pull_in_margin>=3.9"],
                   opts, scheduler="synchronous")
    assert res.success, res.message
    y = res.objective["max:yield"]
    tols = parse_tolerances(list(DEFAULT_TOLERANCES), THESIS)
    x = factor_matrix([t.factor for t in tols], 6, 3)
    dev = apply_changes(THESIS, res.best)
    count = 0
    for ch in changes_from_factors(dev, tols, x):
        d = apply_changes(dev, res.best | ch)
        count += pull_in(d, "drive").voltage_v / d.operation.drive_dc >= 3.9
    assert y == pytest.approx(count / 6, abs=1e-12)
    assert 0.0 < y < 0.9  # the 0.9 floor would have left no feasible design
    best = res.history[:, 1]
    assert len(best) == 2 and np.all(np.diff(best) >= 0) and best[-1] == pytest.approx(y)
    with pytest.raises(DeviceError, match="min_yield"):
        OptimizeOptions(min_yield=0.0)


def test_optimize_plot_with_one_objective_draws_its_convergence(tmp_path):
    png = tmp_path / "conv.png"
    res = runner.invoke(app, ["optimize", "--vary", "beam.width=9.5um:10.5um", "--objective",
                              "arw", "--population", "4", "--generations", "2",
                              "--scheduler", "synchronous", "--plot", str(png), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert png.stat().st_size > 5000
    hist = data["history"]
    assert [h["evaluations"] for h in hist] == [4, 8]
    assert hist[-1]["best"] == pytest.approx(data["objective"]["min:arw"])
    assert hist[1]["best"] <= hist[0]["best"]
