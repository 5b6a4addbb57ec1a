"""The device goes down once (issue 23, item 3).

Device → nondimensional groups (once) → validity check → modes → ROM, each computed once and
passed down; no public path skips the validity check; one unit convention for rates (rad/s
inside the Device, deg/s at the user boundary, Ω̂ = κ Ω inside the ROM).

References are independent of the walk under test: the counts come from counters on the two
functions that do the work (the groups' computation and the exact eigenproblem); the values
of ``rom_at`` are compared bit for bit with ``ReducedOrderModel.from_device`` of the device at
that point, which recomputes the groups and the modes from the device (the old walk), and
with ``natural_frequencies`` of the device.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from beamgyro.device import Device, DeviceError
from beamgyro.device.operating_point import OperatingPoint
from beamgyro.rom import build
from beamgyro.rom.build import rom_at
from beamgyro.rom.reduced import ReducedOrderModel
from beamgyro.statics import pull_in
from beamgyro.statics.tuning import tune_drive_dc
from beamgyro.structure import groups as groups_module
from beamgyro.structure import modes as modes_module
from beamgyro.structure import validity
from beamgyro.structure.groups import nondimensionalize
from beamgyro.structure.modes import natural_frequencies

DEVICES = sorted((Path(__file__).parent / "devices").glob("*.toml"))
_ARRAYS = ("mass", "damping", "stiffness", "gyroscopic", "gamma", "chi", "natural_omega")


@pytest.fixture
def counts(monkeypatch):
    """Empty the process caches of the walk; count groups computed and exact eigenproblems."""
    build.clear()
    validity._LIMITS.clear()
    calls = {"groups": 0, "eigenproblems": 0}
    groups_fn, eig_fn = groups_module._groups, modes_module.axis_eigenproblem

    def groups(*args, **kwargs):
        calls["groups"] += 1
        return groups_fn(*args, **kwargs)

    def eigenproblem(*args, **kwargs):
        calls["eigenproblems"] += 1
        return eig_fn(*args, **kwargs)

    monkeypatch.setattr(groups_module, "_groups", groups)
    monkeypatch.setattr(modes_module, "axis_eigenproblem", eigenproblem)

    def take() -> dict[str, int]:
        out = dict(calls)
        calls.update(groups=0, eigenproblems=0)
        return out

    yield take
    build.clear()


# -- counts --------------------------------------------------------------------------------------
def test_cold_rom_computes_the_groups_once_and_two_eigenproblems(counts):
    rom_at(Device.thesis())
    assert counts() == {"groups": 1, "eigenproblems": 2}  # one per axis


def test_warm_rom_computes_nothing(counts):
    dev = Device.thesis()
    rom_at(dev)
    counts()
    assert rom_at(dev) is rom_at(Device.thesis())
    assert counts() == {"groups": 0, "eigenproblems": 0}


@pytest.mark.parametrize("point", [
    OperatingPoint(drive_dc=8.0), OperatingPoint(rate_deg_s=100.0),
    OperatingPoint(sense_dc=5.0, rate_deg_s=-40.0, quality_factor=900.0, drive_ac=1.0),
])
def test_another_point_of_a_cached_geometry_computes_nothing(counts, point):
    dev = Device.thesis()
    rom_at(dev)
    counts()
    a = rom_at(dev, point)
    assert counts() == {"groups": 0, "eigenproblems": 0}  # groups and modes of the base ROM
    assert rom_at(dev, point) is a
    assert counts() == {"groups": 0, "eigenproblems": 0}


def test_cold_rom_at_a_point_computes_the_groups_once(counts):
    rom_at(Device.thesis(), OperatingPoint(drive_dc=8.0, rate_deg_s=100.0))
    assert counts() == {"groups": 1, "eigenproblems": 2}


def test_tuning_computes_the_groups_once(counts):
    res = tune_drive_dc(Device.thesis(), 3.0)
    assert counts()["groups"] == 1
    # the matched point: the drive frequency equals the sense frequency (independent check)
    dev = Device.thesis()
    fd = natural_frequencies(dev, "drive", 1, res.drive_dc_v).frequencies_hz[0]
    fs = natural_frequencies(dev, "sense", 1, 3.0).frequencies_hz[0]
    assert fd == pytest.approx(fs, rel=1e-9)


# -- the values do not move: bit for bit against the old walk (groups and modes recomputed) -------
def _devices() -> list[Device]:
    return [Device.thesis(), *(Device.from_toml(p) for p in DEVICES)]


def _assert_identical(a: ReducedOrderModel, b: ReducedOrderModel) -> None:
    assert a.device == b.device
    for name in _ARRAYS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.rate_vector == b.rate_vector
    assert (a.drive_dc, a.sense_dc, a.drive_ac) == (b.drive_dc, b.sense_dc, b.drive_ac)
    assert a.groups == dataclasses.replace(b.groups, device=a.device)  # the same numbers
    for key, val in b.coefficients.items():
        if not key.startswith("_"):
            assert _same(a.coefficients[key], val), key
    assert a.effective_frequencies_hz() == b.effective_frequencies_hz()


def _same(x, y) -> bool:
    if isinstance(y, dict):
        return x.keys() == y.keys() and all(_same(x[k], y[k]) for k in y)
    return np.array_equal(np.asarray(x), np.asarray(y))


@pytest.mark.parametrize("dev", _devices(), ids=lambda d: d.name)
def test_rom_at_is_bit_identical_to_the_walk_from_the_device(dev):
    build.clear()
    got = rom_at(dev)
    ref = ReducedOrderModel.from_device(dev)  # its own groups, check and modes
    _assert_identical(got, ref)
    for axis, omega in (("drive", got.natural_omega[0]), ("sense", got.natural_omega[1])):
        exact = natural_frequencies(dev, axis, 1, 0.0)  # groups recomputed from the device
        assert exact.omega_hat[0] == omega
    # Ω̂ = κ Ω from the SI rate (rad/s), the same product as before
    assert got.rate_hat == nondimensionalize(dev).kappa * dev.operation.rotation_rate


@pytest.mark.parametrize("dev", _devices(), ids=lambda d: d.name)
def test_rom_at_a_point_is_bit_identical_to_a_fresh_build(dev):
    build.clear()
    rom_at(dev)
    vp = pull_in(dev, "drive", rate_rad_s=dev.operation.rotation_rate).voltage_v
    point = OperatingPoint(drive_dc=0.5 * vp, rate_deg_s=2 * dev.operation.rotation_rate_deg_s
                           + 1.0, quality_factor=321.0)
    got = rom_at(dev, point)
    ref = ReducedOrderModel.from_device(point.apply(dev))
    _assert_identical(got, ref)
    np.testing.assert_array_equal(got.static_equilibrium_cached, ref.static_equilibrium())


# -- no path skips the check -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def beyond() -> ReducedOrderModel:
    """The thesis ROM with its drive DC just beyond the exact static pull-in, built with the
    explicit opt-out (the ROM's own pull-in lies higher, so the model exists)."""
    dev = Device.thesis()
    vp = pull_in(dev, "drive", rate_rad_s=dev.operation.rotation_rate).voltage_v
    bad = dev.with_operation(drive_dc=vp * (1 + 1e-6))
    with pytest.raises(DeviceError, match=r"^operation\.drive_dc = .*pull-in"):
        ReducedOrderModel.from_device(bad)
    with pytest.raises(DeviceError, match=r"^operation\.drive_dc = .*pull-in"):
        rom_at(bad)
    return ReducedOrderModel.from_device(bad, check=False)


def test_with_operation_checks(beyond):
    rom = rom_at(Device.thesis())
    with pytest.raises(DeviceError, match=r"^operation\.drive_dc = .*pull-in"):
        rom.with_operation(drive_dc=beyond.drive_dc)
    with pytest.raises(DeviceError, match="stability limit"):
        rom.with_operation(rotation_rate="1e7 deg/s")
    with pytest.raises(DeviceError, match=r"^operation\.drive_dc"):
        beyond.with_operation(drive_ac=0.5)  # only the AC changed: the point is still invalid


def test_forcing_model_checks(beyond):
    from beamgyro.dynamics.system import forcing_model

    with pytest.raises(DeviceError, match="pull-in"):
        forcing_model(beyond, 0.5)


def test_gyro_plant_checks(beyond):
    from beamgyro.gyro.plant import gyro_plant

    assert beyond.rate_hat != 0.0
    with pytest.raises(DeviceError, match="pull-in"):
        gyro_plant(beyond)


def test_noise_checks_its_rates_and_forcing(beyond):
    from beamgyro.noise.nonlinear import periodic_orbit_noise
    from beamgyro.noise.stochastic import simulate_noise

    rom = rom_at(Device.thesis())
    lim = validity.rotation_limit(rom.device).rate_deg_s
    with pytest.raises(DeviceError, match="stability limit"):
        simulate_noise(rom, duration_s=1e-3, calibration_rate_deg_s=2.0 * lim)
    with pytest.raises(DeviceError, match="pull-in"):
        periodic_orbit_noise(beyond, vac_v=0.5)


def test_bifurcation_family_rejects_a_point_beyond_pull_in():
    from beamgyro.bifurcation.families import family

    dev = Device.thesis()
    rom = rom_at(dev)
    vp = pull_in(dev, "drive", rate_rad_s=dev.operation.rotation_rate).voltage_v
    fam = family(rom, "perturbation", ("drive_dc",), vac=0.3)
    ok, _ = fam.evaluate(np.full(fam.n, 0.1), np.array([0.9 * vp]))
    assert np.all(np.isfinite(ok))
    bad, _ = fam.evaluate(np.full(fam.n, 0.1), np.array([1.001 * vp]))
    assert np.all(np.isnan(bad)) and "pull-in" in fam.last_contact


def test_device_model_copy_validates_and_shares_the_tables():
    dev = Device.thesis()
    with pytest.raises(DeviceError, match=r"^beam\.length"):
        dev.model_copy(update={"beam": dev.beam.model_dump() | {"length": -1.0}})
    with pytest.raises(DeviceError, match=r"^beam\.length"):  # an unvalidated table object
        dev.model_copy(update={"beam": type(dev.beam).model_construct(
            length=-1.0, width=dev.beam.width, thickness=dev.beam.thickness)})
    moved = dev.with_operation(drive_dc=8.0)
    assert moved.beam is dev.beam and moved.electrodes is dev.electrodes
    # the same device as a full re-validation from the serialised values
    assert moved == Device(**(dev.model_dump() | {"operation": dev.operation.model_dump()
                                                  | {"drive_dc": 8.0}}))


# -- one unit convention for rates -----------------------------------------------------------
def test_the_check_uses_the_roms_rate():
    """The device's rate enters the check in rad/s, as the ROM's Ω̂ (no deg/s round trip)."""
    dev = Device.thesis().with_operation(rotation_rate=0.1234567890123)  # not a round deg/s
    g = nondimensionalize(dev)
    assert g.rate_hat == rom_at(dev).rate_hat == g.kappa * dev.operation.rotation_rate
    lim = validity.rotation_limit(dev)
    assert lim.rate_rad_s == pytest.approx(math.radians(lim.rate_deg_s), rel=1e-14)
    vp = pull_in(dev, "drive", rate_rad_s=dev.operation.rotation_rate)
    assert vp.rate_deg_s == math.degrees(dev.operation.rotation_rate)
    # the same pull-in as the deg/s call at the user boundary (both below 1e-12 of each other)
    assert vp.voltage_v == pytest.approx(
        pull_in(dev, "drive", math.degrees(dev.operation.rotation_rate)).voltage_v, rel=1e-12)
    validity.check_dc(dev, "drive", 0.999 * vp.voltage_v)  # default: the device's rad/s rate
    with pytest.raises(DeviceError, match="pull-in"):
        validity.check_dc(dev, "drive", 1.001 * vp.voltage_v,
                          rate_rad_s=dev.operation.rotation_rate)


def test_check_rate_takes_either_unit():
    dev = Device.thesis()
    lim = validity.rotation_limit(dev)
    assert validity.check_rate(dev, 0.5 * lim.rate_deg_s) == 0.5 * lim.rate_deg_s
    assert validity.check_rate(dev, rate_rad_s=0.5 * lim.rate_rad_s) == 0.5 * lim.rate_rad_s
    with pytest.raises(DeviceError, match=r"^x = .* deg/s: beyond"):
        validity.check_rate(dev, name="x", rate_rad_s=1.01 * lim.rate_rad_s)
    with pytest.raises(TypeError):
        validity.check_rate(dev)
