"""Multi-mode Galerkin ROM (issue 14 item 1): convergence to the exact solution with N.

References: the exact linear structure (statics "exact" method, exact eigenproblem of
beamgyro.structure.modes); the single-mode statics (a second implementation, eqs. 3.45-3.46);
theory:
Rayleigh-Ritz bounds (static compliance from below, hence pull-in from above; frequencies from
above), both monotone in nested bases; unloaded assumed modes are exact eigenfunctions.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from beamgyro.cli import app
from beamgyro.device import Device, DeviceError
from beamgyro.statics import pull_in, static_deflection
from beamgyro.statics.convergence import galerkin_convergence
from beamgyro.statics.galerkin import galerkin_frequencies
from beamgyro.structure.modes import natural_frequencies

RUNNER = CliRunner()


def _bare() -> Device:
    """A bare cantilever loaded at its tip: the case where one mode is worst (1.5 %)."""
    d = Device.thesis()
    return d.model_copy(update={"body": None, "operation": d.operation.model_dump()
                                | {"drive_dc": 3.0, "sense_dc": 3.0}})


def _monotone_from_above(values, exact, rel=1e-12):
    v = np.asarray(values)
    assert np.all(v >= exact * (1 - rel)), (v, exact)
    assert np.all(np.diff(v) <= rel * exact), v


@pytest.mark.parametrize("rate", [0.0, 180000.0])
def test_n_mode_pull_in_decreases_monotonically_to_the_exact_value(rate):
    dev = Device.thesis()
    for axis in ("drive", "sense"):
        exact = pull_in(dev, axis, rate, "exact").voltage_v
        vals = [pull_in(dev, axis, rate, "galerkin", n_modes=n).voltage_v for n in range(1, 6)]
        _monotone_from_above(vals, exact)
        assert vals[-1] / exact - 1 < 1e-6 < vals[0] / exact - 1  # it does converge
        # N = 1 is the single-mode model (a second implementation)
        assert vals[0] == pytest.approx(pull_in(dev, axis, rate, "single-mode").voltage_v,
                                        rel=1e-12)
        assert pull_in(dev, axis, rate, "galerkin", n_modes=3).center_deflection == 1 / 3


def test_bare_cantilever_convergence_from_above_and_its_rate():
    conv = galerkin_convergence(_bare())
    assert conv.success and conv.monotone
    for axis in ("drive", "sense"):
        err = conv.relative_error("pull_in_v", axis)
        assert np.all(err > 0) and 0.01 < err[0] < 0.02 and err[-1] < 3e-4
        # the compliance of a point load converges like Σ_k>N γ_k²/ω_k² ~ N⁻³
        assert err[1] / err[-1] > (5 / 2) ** 2
        ferr = conv.relative_error("frequency_hz", axis)
        assert np.all(ferr > -1e-12) and np.all(np.diff(ferr) <= 1e-12)
    # the report's truncated N_max model equals the N-mode model built on its own
    assert conv.pull_in_v["drive"][1] == pytest.approx(
        pull_in(_bare(), "drive", 0.0, "galerkin", n_modes=2).voltage_v, rel=1e-12)


def test_galerkin_frequencies_are_upper_bounds_converging_monotonically():
    dev = Device.thesis()
    for axis, dc in (("drive", 10.731), ("sense", 3.0)):
        exact = natural_frequencies(dev, axis, 3, dc).frequencies_hz
        f1 = []
        for n in range(1, 6):
            res = galerkin_frequencies(dev, axis, n, dc)
            assert res.success and len(res.frequencies_hz) == n
            f1.append(res.frequencies_hz[0])
            if n >= 3:  # higher modes: upper bounds too (to rounding of the exact roots)
                assert np.all(res.frequencies_hz[:3] >= exact * (1 - 1e-11))
        _monotone_from_above(f1, exact[0])
        assert f1[-1] == pytest.approx(exact[0], rel=1e-9)


def test_unloaded_assumed_modes_give_the_exact_frequencies():
    dev = _bare()
    exact = natural_frequencies(dev, "drive", 3, 0.0)
    res = galerkin_frequencies(dev, "drive", 3, 0.0)
    np.testing.assert_allclose(res.frequencies_hz, exact.frequencies_hz, rtol=1e-9)
    x = np.linspace(0, 1, 11)
    for g, e in zip(res.mode_shapes, exact.mode_shapes, strict=True):
        np.testing.assert_allclose(g(x), e(x), atol=1e-7)


def test_n_mode_static_deflection_and_beyond_pull_in():
    dev = _bare()
    exact = static_deflection(dev, "drive", 30.0, method="exact").center_deflection
    vals = [static_deflection(dev, "drive", 30.0, method="galerkin", n_modes=n).center_deflection
            for n in (1, 3, 5)]
    assert vals[0] < vals[1] < vals[2] < exact  # a stiffer model deflects less
    beyond = static_deflection(dev, "drive", 47.3, method="galerkin", n_modes=5)
    assert not beyond.success and "beyond static pull-in" in beyond.message
    with pytest.raises(DeviceError, match="n_modes = 6: must be an integer in"):
        pull_in(dev, "drive", 0.0, "galerkin", n_modes=6)
    with pytest.raises(DeviceError, match="n_modes = 2: a number of modes needs method"):
        pull_in(dev, "drive", 0.0, "exact", n_modes=2)


def test_cli_pull_in_galerkin_has_the_keys_of_the_other_methods():
    out = {}
    for args in (["--method", "exact"], ["--method", "galerkin", "--modes", "3"]):
        res = RUNNER.invoke(app, ["pull-in", "--axis", "sense", *args, "--json"])
        assert res.exit_code == 0, res.output
        out[args[1]] = json.loads(res.stdout)
    assert out["galerkin"].keys() == out["exact"].keys()
    assert out["galerkin"]["method"] == "galerkin"
    assert out["galerkin"]["voltage_v"] > out["exact"]["voltage_v"]
    res = RUNNER.invoke(app, ["modes", "--modes", "2", "--dc", "3", "--json"])
    assert res.exit_code == 0 and len(json.loads(res.stdout)["frequencies_hz"]) == 2
    res = RUNNER.invoke(app, ["frequencies", "--modes", "2", "--rate", "180", "--json"])
    assert res.exit_code == 0, res.output


@pytest.mark.parametrize(("args", "expected"), [
    (["pull-in", "--method", "galerkin", "--modes", "6"],
     "error: --modes = 6: must be an integer in [1, 5]"),
    (["pull-in", "--modes", "2"], "error: --modes = 2: needs --method galerkin"),
    (["frequency-response", "--method", "perturbation", "--modes", "2"],
     "error: --modes = 2: the perturbation method (multiple scales) is single-mode"),
    (["noise", "--modes", "3"],
     "error: --modes = 3: the nonlinear (slow-flow) noise analysis is single-mode"),
    (["dynamic-pull-in", "--modes", "0"], "error: --modes = 0: must be an integer in [1, 5]"),
])
def test_cli_modes_errors_are_one_line(args, expected):
    res = RUNNER.invoke(app, [*args, "--json"])
    assert res.exit_code == 2
    assert res.stdout == ""
    assert res.stderr.strip().startswith(expected), res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_dynamic_pull_in_of_the_two_mode_model():
    from beamgyro.dynamics import dynamic_pull_in
    from beamgyro.rom.build import rom_at

    dev = Device.thesis()
    res = dynamic_pull_in(rom_at(dev, n_modes=2), "drive", damped=False, rel_tol=1e-4)
    assert res.success
    static = pull_in(dev, "drive", dev.operation.rotation_rate_deg_s, "galerkin", n_modes=2)
    assert res.static_pull_in_v == pytest.approx(static.voltage_v, rel=1e-12)
    # the undamped parallel-plate oscillator: sqrt(27/32); the second mode barely matters
    assert res.ratio == pytest.approx(np.sqrt(27 / 32), abs=3e-4)


def test_shooting_steps_follow_the_highest_mode():
    from beamgyro.rom.build import rom_at
    from beamgyro.shooting.flow import RomData, RomFlow, ShootingOptions

    dev = Device.thesis()
    one = RomFlow(RomData(rom_at(dev)), "sigma_hz", 0.3, ShootingOptions())
    assert one.n_steps == ShootingOptions().n_steps  # the single-mode model is unchanged
    data = RomData(rom_at(dev, n_modes=4))
    flow = RomFlow(data, "sigma_hz", 0.3, ShootingOptions())
    h = 2 * np.pi / data.omega(0.0) / flow.n_steps
    assert h * np.max(data.rom.natural_omega) <= 2.0 + 1e-12 and flow.n_steps > 64
