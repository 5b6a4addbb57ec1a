"""The one owner of the operating point (beamgyro.rom.build) and the CLI's shared options."""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

import beamgyro.dynamics as dynamics_pkg
from beamgyro._core.memo import memo
from beamgyro.cli import app
from beamgyro.device import Device, DeviceError
from beamgyro.device.operating_point import OperatingPoint, device_at
from beamgyro.rom import build as operating
from beamgyro.rom import coefficients as derive  # where ReducedOrderModel takes its coefficients
from beamgyro.rom.build import rom_at, rom_key
from beamgyro.rom.reduced import ReducedOrderModel

runner = CliRunner()

_ARRAYS = ("mass", "damping", "stiffness", "gyroscopic", "gamma", "chi", "natural_omega")


def _assert_same_model(a: ReducedOrderModel, b: ReducedOrderModel) -> None:
    assert a.device == b.device
    assert (a.n_drive, a.n_sense) == (b.n_drive, b.n_sense)
    for name in _ARRAYS:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=0)
    np.testing.assert_allclose(a.rate_vector, b.rate_vector, rtol=1e-12, atol=0)
    assert (a.drive_dc, a.sense_dc, a.drive_ac) == (b.drive_dc, b.sense_dc, b.drive_ac)
    assert a.groups.kappa == pytest.approx(b.groups.kappa, rel=1e-12)
    assert a.groups.device == a.device  # the groups belong to this operating point
    x = np.array([0.05, -0.02, 0.01, 0.3][: a.n_dof] + [0.1, 0.2, -0.1, 0.05][: a.n_dof])
    np.testing.assert_allclose(a.rhs(0.7, x, 1.3), b.rhs(0.7, x, 1.3), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a.jacobian(0.7, x, 1.3), b.jacobian(0.7, x, 1.3), rtol=1e-12,
                               atol=1e-15)
    np.testing.assert_allclose(a.static_equilibrium_cached, b.static_equilibrium_cached,
                               rtol=1e-12, atol=1e-15)


@pytest.fixture
def counted(monkeypatch):
    """Empty caches; count ROM constructions and symbolic-coefficient evaluations."""
    operating.clear()
    calls = {"from_device": 0, "numeric_coefficients": 0}
    orig_fd = ReducedOrderModel._build.__func__  # the build of a new geometry's ROM
    orig_nc = derive.numeric_coefficients

    def from_device(cls, device, groups, nd, ns):
        calls["from_device"] += 1
        return orig_fd(cls, device, groups, nd, ns)

    def numeric_coefficients(*args, **kwargs):
        calls["numeric_coefficients"] += 1
        return orig_nc(*args, **kwargs)

    monkeypatch.setattr(ReducedOrderModel, "_build", classmethod(from_device))
    monkeypatch.setattr(derive, "numeric_coefficients", numeric_coefficients)
    yield calls
    operating.clear()


def test_same_device_and_point_give_the_same_object(counted):
    dev = Device.thesis()
    a = rom_at(dev)
    assert rom_at(dev) is a
    assert rom_at(Device.thesis()) is a  # equal device, another object
    assert rom_at(dev, OperatingPoint()) is a
    # overriding a value with the device's own value is the same operating point
    assert rom_at(dev, OperatingPoint(drive_dc=dev.operation.drive_dc)) is a
    b = rom_at(dev, OperatingPoint(drive_dc=3.0, rate_deg_s=180))
    assert rom_at(dev, OperatingPoint(drive_dc=3.0, rate_deg_s=180.0)) is b
    assert b is not a
    assert counted["from_device"] == 1


def test_other_operating_points_reuse_the_coefficients(counted):
    dev = Device.thesis()
    points = [None, OperatingPoint(drive_dc=3.0, sense_dc=3.0), OperatingPoint(rate_deg_s=1800),
              OperatingPoint(quality_factor=800, drive_ac=1.2),
              OperatingPoint(quality_factor_sense=250, sense_dc=7.0)]
    roms = [rom_at(dev, p) for p in points]
    assert counted == {"from_device": 1, "numeric_coefficients": 1}
    assert all(r.coefficients is roms[0].coefficients for r in roms)
    # another geometry builds its own model
    body = dev.body.model_dump() | {"width": 5.0 * dev.beam.width}
    rom_at(dev.model_copy(update={"body": body}))
    assert counted == {"from_device": 2, "numeric_coefficients": 2}


@pytest.mark.parametrize("point, changes", [
    (OperatingPoint(drive_dc=3.0, sense_dc=3.0), {"drive_dc": 3.0, "sense_dc": 3.0}),
    (OperatingPoint(rate_deg_s=18000.0), {"rotation_rate": math.radians(18000.0)}),
    (OperatingPoint(quality_factor=800.0), {"quality_factor_drive": 800.0,
                                            "quality_factor_sense": 800.0}),
    (OperatingPoint(quality_factor=800.0, quality_factor_sense=250.0, drive_ac=0.9),
     {"quality_factor_drive": 800.0, "quality_factor_sense": 250.0, "drive_ac": 0.9}),
])
def test_rom_equals_a_fresh_build_at_that_point(counted, point, changes):
    dev = Device.thesis()
    rom_at(dev)  # the base the next one is derived from
    got = rom_at(dev, point)
    ref = ReducedOrderModel.from_device(dev.with_operation(**changes))
    _assert_same_model(got, ref)
    np.testing.assert_allclose(got.device.operation.rotation_rate,
                               dev.with_operation(**changes).operation.rotation_rate, rtol=1e-14)


def test_two_modes_per_axis_are_cached_separately(counted):
    dev = Device.thesis()
    one = rom_at(dev)
    two = rom_at(dev, n_modes=2)
    assert (two.n_drive, two.n_sense) == (2, 2) and one.n_dof == 2
    assert rom_at(dev, n_modes=(2, 2)) is two
    _assert_same_model(rom_at(dev, OperatingPoint(drive_dc=5.0), n_modes=2),
                       ReducedOrderModel.from_device(dev.with_operation(drive_dc=5.0), 2))


def test_cache_is_bounded(monkeypatch, counted):
    monkeypatch.setattr(operating._ROMS, "size", 3)
    dev = Device.thesis()
    first = rom_at(dev, OperatingPoint(drive_dc=1.0))
    for v in (2.0, 3.0, 4.0):
        rom_at(dev, OperatingPoint(drive_dc=v))
    assert len(operating._ROMS) == 3
    again = rom_at(dev, OperatingPoint(drive_dc=1.0))  # evicted: rebuilt (cheaply), equal
    assert again is not first
    _assert_same_model(again, first)
    assert counted["from_device"] == 1


def test_bad_operating_points():
    dev = Device.thesis()
    with pytest.raises(DeviceError, match="--drive-dc"):
        rom_at(dev, OperatingPoint(drive_dc=45.0))  # beyond static pull-in: user input
    with pytest.raises(DeviceError, match="quality_factor"):
        rom_at(dev, OperatingPoint(quality_factor=-1.0))
    with pytest.raises(TypeError):
        rom_at(dev, {"drive_dc": 3.0})  # a programming error, not user input
    with pytest.raises(TypeError):
        device_at("thesis", OperatingPoint(drive_dc=1.0))


def test_at_device_refuses_another_geometry():
    dev = Device.thesis()
    rom = rom_at(dev)
    beam = dev.beam.model_dump() | {"length": 1.1 * dev.beam.length}
    with pytest.raises(ValueError, match="geometry"):
        rom.at_device(dev.model_copy(update={"beam": beam}))


def test_memo_computes_once_per_canonical_call():
    operating.clear()
    dev = Device.thesis()
    rom = rom_at(dev)
    calls = []

    def analysis(r, vac=None, window=(-1.0, 1.0), **options):
        calls.append((vac, window, options))
        return {"vac": r.drive_ac if vac is None else vac, "n": len(calls)}

    a = memo(analysis, rom, 1.2)
    assert memo(analysis, rom, vac=1.2) is a  # defaults bound: the same call
    assert memo(analysis, rom, 1.2, [-1.0, 1.0]) is a
    assert memo(analysis, rom_at(Device.thesis()), 1.2) is a
    assert len(calls) == 1
    b = memo(analysis, rom, 1.2, ac_squared=False)
    c = memo(analysis, rom_at(dev, OperatingPoint(drive_dc=3.0)), 1.2)
    assert len({id(a), id(b), id(c)}) == 3 and len(calls) == 3
    # an undamped copy is another model
    undamped = dynamics_pkg.forcing_model(rom, None, damped=False)
    assert rom_key(undamped) != rom_key(rom)
    memo(analysis, undamped, 1.2)
    assert len(calls) == 4
    # None results are cached too; a failing call is not
    none_calls = []

    def nothing(r):
        none_calls.append(1)

    assert memo(nothing, rom) is None and memo(nothing, rom) is None and len(none_calls) == 1

    def boom(r):
        raise DeviceError("x = 1: no")

    for _ in range(2):
        with pytest.raises(DeviceError):
            memo(boom, rom)
    operating.clear()


# -- every CLI command with operating-point options uses them --------------------------------
class _Stop(Exception):
    pass


def _capture(monkeypatch, module, name: str) -> dict:
    got: dict = {}
    # the sentinel must reach the test, not become the CLI's one-line "internal error"
    monkeypatch.setenv("BEAMGYRO_DEBUG", "1")

    def fake(rom, *args, **kwargs):
        got["rom"] = rom
        raise _Stop

    monkeypatch.setattr(module, name, fake)
    monkeypatch.setenv("BEAMGYRO_DEBUG", "1")  # the CLI re-raises _Stop instead of exit 70
    return got


_POINT = ["--drive-dc", "5.5", "--sense-dc", "4.25", "--rate", "900", "--quality-factor", "650"]


def _expected() -> ReducedOrderModel:
    return ReducedOrderModel.from_device(Device.thesis().with_operation(
        drive_dc=5.5, sense_dc=4.25, rotation_rate=math.radians(900.0),
        quality_factor_drive=650.0, quality_factor_sense=650.0))


@pytest.mark.parametrize("command, module, name, extra", [
    ("simulate", "beamgyro.dynamics", "simulate", []),
    ("basin", "beamgyro.dynamics", "basin", ["--json"]),
    ("separatrix", "beamgyro.dynamics", "separatrix", []),
    ("dynamic-pull-in", "beamgyro.dynamics", "dynamic_pull_in", []),
    ("frequency-response", "beamgyro.perturbation", "frequency_response", []),
    ("orbit", "beamgyro.shooting", "periodic_orbits", ["--sigma", "0"]),
])
def test_commands_honour_the_shared_operating_point_options(monkeypatch, command, module,
                                                            name, extra):
    import importlib

    got = _capture(monkeypatch, importlib.import_module(module), name)
    res = runner.invoke(app, [command, *_POINT, *extra])
    assert isinstance(res.exception, _Stop), res.output
    _assert_same_model(got["rom"], _expected())


def test_noise_and_rotating_commands_take_the_dc_options(monkeypatch):
    import beamgyro.noise as noise_pkg
    import beamgyro.rotating as rotating_mod

    ref = ReducedOrderModel.from_device(Device.thesis().with_operation(
        drive_dc=5.5, sense_dc=4.25, quality_factor_drive=650.0, quality_factor_sense=650.0))
    got = _capture(monkeypatch, noise_pkg, "noise_summary")
    res = runner.invoke(app, ["noise", "--drive-dc", "5.5", "--sense-dc", "4.25",
                              "--quality-factor", "650"])
    assert isinstance(res.exception, _Stop), res.output
    _assert_same_model(got["rom"], ref)
    ref = ReducedOrderModel.from_device(Device.thesis().with_operation(drive_dc=5.5,
                                                                       sense_dc=4.25))
    for flags in (["--drive-dc", "5.5", "--sense-dc", "4.25"],
                  ["--dc-drive", "5.5", "--dc-sense", "4.25"]):  # the old names still work
        got = _capture(monkeypatch, rotating_mod, "modal_frequencies")
        res = runner.invoke(app, ["frequencies", *flags])
        assert isinstance(res.exception, _Stop), res.output
        _assert_same_model(got["rom"], ref)


def test_bad_operating_point_option_is_one_line_of_user_error():
    res = runner.invoke(app, ["separatrix", "--drive-dc", "60"])
    assert res.exit_code == 2
    assert "--drive-dc" in res.output and "Traceback" not in res.output


# -- the outcome word for electrode contact ----------------------------------------------------
def test_contact_is_the_outcome_of_a_run_that_reaches_the_electrode():
    """A DC step to 99 % of the static pull-in from a deflection beyond the saddle reaches the
    electrode (energy argument: it starts above the saddle's potential and at rest)."""
    dev = Device.thesis()
    rom = rom_at(dev, OperatingPoint(drive_ac=0.0))
    sep = dynamics_pkg.separatrix(rom)
    rest = float(rom.center_deflections(rom.static_equilibrium_cached)[1])
    start = (0.5 * (sep.saddle[0] + 1.0), 0.0, rest, 0.0)
    res = dynamics_pkg.simulate(rom, 0.0, 0.0, start, 5, damped=False)
    assert res.outcome == "contact" and res.classification == "contact"
    assert res.contact_axis == "drive" and res.pull_in_cycle == 1
    inside = (0.5 * (sep.center[0] + sep.saddle[0]), 0.0, rest, 0.0)
    assert dynamics_pkg.simulate(rom, 0.0, 0.0, inside, 5, damped=False).outcome == "bounded"
    th = dynamics_pkg.threshold_velocity(rom, 0.0, 0.0, inside, (inside[0], 0.999),
                                         component=0, step=0.05, tol=1e-4, damped=False)
    assert th.outcome_above == "contact"
    # starting at rest, the undamped unforced drive reaches the electrode once it starts
    # beyond the saddle (energy; the gyroscopic coupling does no work) -- or beyond the
    # deflection at which the body's edge touches, when that comes first (issue 22: the one
    # contact criterion; 0.881 < saddle 0.893 on the thesis device)
    edge = rom.centre_at_contact("drive")
    assert edge < sep.saddle[0]
    assert th.value == pytest.approx(edge, abs=1e-3)
    centre = dynamics_pkg.threshold_velocity(rom, 0.0, 0.0, inside, (inside[0], 0.999),
                                             component=0, step=0.05, tol=1e-4, damped=False,
                                             contact="centre")
    assert centre.value == pytest.approx(sep.saddle[0], abs=1e-3)


# -- options objects of the global dynamics ------------------------------------------------------
def test_options_objects_and_keywords_agree():
    from beamgyro.dynamics import (
        BasinOptions,
        DynamicPullInOptions,
        SimulationOptions,
        ThresholdOptions,
    )

    rom = rom_at(Device.thesis())
    ic = (0.05, 0.01, 0.0, 0.0)
    a = dynamics_pkg.simulate(rom, 0.3, 0.0, ic, 3, samples_per_cycle=8, classify=False)
    b = dynamics_pkg.simulate(rom, 0.3, 0.0, ic, 3,
                              options=SimulationOptions(samples_per_cycle=8, classify=False))
    c = dynamics_pkg.simulate(rom, 0.3, 0.0, ic, 3, samples_per_cycle=8,
                              options=SimulationOptions(samples_per_cycle=64, classify=False))
    assert a.t.size == b.t.size == c.t.size == 3 * 8 + 1  # the keyword overrides the object
    np.testing.assert_array_equal(a.drive, b.drive)
    d = dynamics_pkg.simulate(rom, 0.3, 0.0, ic, 3,
                              options=SimulationOptions(samples_per_cycle=8, classify=False,
                                                        method="DOP853"))
    assert d.method == "DOP853"
    np.testing.assert_allclose(d.drive, a.drive, atol=1e-7)  # two integrators, one answer
    with pytest.raises(TypeError):
        dynamics_pkg.simulate(rom, 0.3, 0.0, ic, 3, options=BasinOptions())
    g1 = dynamics_pkg.basin(rom, 0.0, 0.0, damped=False, grid=3, cycles=2)
    g2 = dynamics_pkg.basin(rom, 0.0, 0.0, damped=False, options=BasinOptions(grid=3, cycles=2))
    assert g1.labels.shape == g2.labels.shape == (3, 3) and g1.cycles == g2.cycles == 2
    np.testing.assert_array_equal(g1.labels, g2.labels)
    p1 = dynamics_pkg.dynamic_pull_in(rom, damped=False, rel_tol=1e-4)
    p2 = dynamics_pkg.dynamic_pull_in(rom, damped=False,
                                      options=DynamicPullInOptions(rel_tol=1e-4))
    assert p1.voltage_v == p2.voltage_v and p1.tolerance_v <= 1e-4 * p1.static_pull_in_v
    # undamped parallel-plate oscillator: V_dyn / V_static = sqrt(27/32)
    assert p1.ratio == pytest.approx(math.sqrt(27 / 32), abs=2e-4)
    assert ThresholdOptions().cycles == 3000 and ThresholdOptions(step=0.1).step == 0.1
