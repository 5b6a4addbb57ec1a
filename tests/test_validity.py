"""Validity of operating points and options (issue 15, classes 2 and 5).

CLI contract: exit 2 with one line ``error: <option> = <value>: <rule>`` for input rejected up
front, exit 1 with ``success: false`` and a message for a result outside the model's
validity; never a traceback, never ``internal error``.
"""

from __future__ import annotations

import json
import math

import pytest
from typer.testing import CliRunner

from beamgyro import Device, pull_in
from beamgyro.cli import app
from beamgyro.device import DeviceError
from beamgyro.device.operating_point import OperatingPoint
from beamgyro.rom.build import rom_at
from beamgyro.rotating import instability_band
from beamgyro.statics import single_mode_compliance, static_deflection, structure_compliance
from beamgyro.structure.validity import (
    check_forcing_frequency,
    check_operating_point,
    rotation_limit,
)

runner = CliRunner()


def _run(*args: str):
    res = runner.invoke(app, list(args))
    text = res.output + (res.stderr if res.stderr_bytes is not None else "")
    assert "Traceback" not in text and "internal error" not in text, text
    assert not isinstance(res.exception, Exception) or isinstance(res.exception, SystemExit), \
        repr(res.exception)
    return res


def _rejected(option: str, *args: str) -> str:
    """Exit 2 with one ``error:`` line naming ``option``."""
    res = _run(*args)
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {option} = "), res.stderr
    return lines[0]


def _invalid_result(*args: str) -> dict:
    """Exit 1 with valid JSON: ``success`` false and a message."""
    res = _run(*args)
    assert res.exit_code == 1, res.output
    data = json.loads(res.stdout)
    assert data["success"] is False and data["message"] and data["message"] != "ok"
    return data


@pytest.fixture(scope="module")
def dev() -> Device:
    return Device.thesis()


# -- library: check_operating_point against independent references -------------------------
def test_dc_just_below_pull_in_passes_just_above_is_rejected(dev):
    rate = dev.operation.rotation_rate_deg_s
    for axis, field in (("drive", "drive_dc"), ("sense", "sense_dc")):
        vp = pull_in(dev, axis, rate, "exact").voltage_v
        check_operating_point(dev, OperatingPoint(**{field: vp * (1 - 1e-9)}))
        with pytest.raises(DeviceError, match=rf"^--{axis}-dc = .*{axis} axis.*{vp:.6g} V"):
            check_operating_point(dev, OperatingPoint(**{field: vp * (1 + 1e-9)}))


def test_pull_in_at_a_high_rate_is_the_bound(dev):
    rate = 5e6  # strongly softened: V_PI(rate) well below V_PI(0)
    vp = pull_in(dev, "drive", rate).voltage_v
    assert vp < 0.8 * pull_in(dev, "drive").voltage_v
    check_operating_point(dev, OperatingPoint(rate_deg_s=rate, drive_dc=0.999 * vp))
    with pytest.raises(DeviceError, match="--drive-dc"):
        check_operating_point(dev, OperatingPoint(rate_deg_s=rate, drive_dc=1.001 * vp))


def test_rotation_limit_matches_the_instability_band_and_closed_form(dev):
    lim = rotation_limit(dev)
    # the unloaded one-mode ROM: its band onset is a Rayleigh-Ritz upper bound of the limit
    band = instability_band(rom_at(dev, OperatingPoint(drive_dc=0.0, sense_dc=0.0)))
    assert band.lower_rate_deg_s >= lim.rate_deg_s * (1 - 1e-12)
    assert band.lower_rate_deg_s == pytest.approx(lim.rate_deg_s, rel=1e-3)
    # the exact compliance diverges there (changes sign), the single-mode one just above
    assert structure_compliance(dev, lim.axis, lim.rate_deg_s * (1 - 1e-6)) > 1e3
    assert structure_compliance(dev, lim.axis, lim.rate_deg_s * (1 + 1e-6)) < 0
    assert single_mode_compliance(dev, lim.axis, lim.rate_deg_s * (1 - 1e-6)) > 0


def test_rate_just_inside_passes_just_outside_is_rejected(dev):
    lim = rotation_limit(dev).rate_deg_s
    zero = {"drive_dc": 0.0, "sense_dc": 0.0}
    check_operating_point(dev, OperatingPoint(rate_deg_s=0.999 * lim, **zero))
    for r in (1.0001 * lim, -1.0001 * lim, 1e7, 1e308):
        with pytest.raises(DeviceError, match=r"^--rate = .*stability limit"):
            check_operating_point(dev, OperatingPoint(rate_deg_s=r, **zero))
    for r in (math.inf, math.nan):
        with pytest.raises(DeviceError, match=r"^--rate = .*must be finite"):
            check_operating_point(dev, OperatingPoint(rate_deg_s=r))


def test_rate_check_without_the_limit_decides_as_the_limit(dev):
    """The fast path (no limit located) never passes a rate the limit rejects."""
    from beamgyro.structure import validity

    lim = rotation_limit(dev).rate_deg_s
    for frac in (0.0, 1e-3, 0.5, 0.999, 1.0001, 2.0):
        validity._LIMITS.clear()
        shown = validity._below_limit(dev, frac * lim, None)
        assert not shown or frac < 1
        validity._LIMITS.clear()
        if frac < 1:
            assert validity.check_rate(dev, frac * lim) == frac * lim
        else:
            with pytest.raises(DeviceError, match="stability limit"):
                validity.check_rate(dev, frac * lim)
    validity._LIMITS.clear()
    assert validity._below_limit(dev, 180.0, None)  # a small rate: shown without the limit
    assert not validity._LIMITS  # ... and the limit was not located


def test_rom_at_and_device_values_are_named(dev):
    with pytest.raises(DeviceError, match=r"^--sense-dc = 1000 V"):
        rom_at(dev, OperatingPoint(sense_dc=1e3))
    bad = dev.with_operation(sense_dc=1e3)  # from the device file: the file's field name
    with pytest.raises(DeviceError, match=r"^operation\.sense_dc = 1000 V"):
        check_operating_point(bad)


def test_forcing_frequency_must_be_positive(dev):
    rom = rom_at(dev)
    fq = rom.effective_frequencies_hz()[0]
    assert check_forcing_frequency(rom, -0.99 * fq) == -0.99 * fq
    with pytest.raises(DeviceError, match=r"^--sigma = .*must be > 0"):
        check_forcing_frequency(rom, -1.01 * fq, "--sigma")


def test_static_beyond_pull_in_is_not_a_success(dev):
    st = static_deflection(dev, "drive", 100.0)
    assert not st.success and "V_PI" in st.message and st.to_dict()["success"] is False


# -- CLI: --rate far beyond the band, on every command that takes it -------------------------
RATE_COMMANDS = [
    ["frequencies"], ["frequency-response"], ["force-response", "--sigma", "0"],
    ["orbit", "--sigma", "0"], ["simulate", "--cycles", "2"],
    ["basin", "--grid", "2", "--cycles", "1"], ["dynamic-pull-in"], ["separatrix"],
    ["static", "--dc", "5"], ["pull-in"],
]


@pytest.mark.parametrize("cmd", RATE_COMMANDS, ids=lambda c: c[0])
def test_rate_far_beyond_the_band_is_rejected(cmd):
    line = _rejected("--rate", *cmd, "--rate", "1e7", "--json")
    assert "stability limit" in line


@pytest.mark.parametrize("value", ["inf", "nan", "1e308"])
def test_frequencies_non_finite_or_huge_rate(value):
    _rejected("--rate", "frequencies", "--rate", value, "--json")


# -- CLI: DC beyond static pull-in -------------------------------------------------------------
def test_static_beyond_pull_in_exits_1_with_message():
    data = _invalid_result("static", "--dc", "100", "--json")
    assert "V_PI" in data["message"] and data["stable"] is False


@pytest.mark.parametrize("cmd,option", [
    (["modes", "--dc", "100"], "--dc"),
    (["frequencies", "--drive-dc", "100"], "--drive-dc"),
    (["noise", "--sense-dc", "100"], "--sense-dc"),
    (["simulate", "--cycles", "2", "--drive-dc", "100"], "--drive-dc"),
])
def test_dc_beyond_pull_in_is_rejected_up_front(cmd, option):
    assert "pull-in" in _rejected(option, *cmd, "--json")


# -- CLI: results outside validity ---------------------------------------------------------------
def test_noise_beyond_contact_is_not_ok():
    data = _invalid_result("noise", "--vac", "50", "--no-nonlinear", "--json")
    assert "contact" in data["message"]


def test_force_response_negative_forcing_frequency_is_rejected():
    _rejected("--sigma", "force-response", "--sigma", "-200000", "--json")
    _rejected("--sigma-min", "frequency-response", "--sigma-min", "-1e6", "--sigma-max", "0",
              "--json")


def test_response_beyond_contact_is_not_a_success():
    data = _invalid_result("frequency-response", "--drive-dc", "30", "--json")
    assert "contact" in data["message"]


# -- CLI: seeds, counts, sizes ---------------------------------------------------------------
@pytest.mark.parametrize("args,option", [
    (["noise", "--simulate", "--seed", "-1"], "--seed"),
    (["noise", "--simulate", "--seed", str(2**64)], "--seed"),
    (["noise", "--simulate", "--duration", "1e12"], "--duration"),
    (["noise", "--simulate", "--duration", "0"], "--duration"),
    (["noise", "--simulate", "--steps-per-period", "0"], "--steps-per-period"),
    (["simulate", "--cycles", "100000000000"], "--cycles"),
    (["simulate", "--cycles", "0"], "--cycles"),
    (["simulate", "--cycles", "100000", "--samples-per-cycle", "1024"], "--cycles"),
    (["simulate", "--samples-per-cycle", "0"], "--samples-per-cycle"),
    (["basin", "--grid", "100000"], "--grid"),
    (["basin", "--grid", "-3"], "--grid"),
    (["basin", "--cycles", "0"], "--cycles"),
    (["separatrix", "--points", "1000000000"], "--points"),
    (["modes", "--count", "100000"], "--count"),
    (["modes", "--count", "0"], "--count"),
    (["frequencies", "--rate-max", "nan"], "--rate-max"),
])
def test_counts_and_seeds_are_bounded(args, option):
    _rejected(option, *args, "--json")


# -- CLI: comma lists --------------------------------------------------------------------------
@pytest.mark.parametrize("args,option", [
    (["simulate", "--initial", "0.27,,0.0648,0"], "--initial"),
    (["simulate", "--initial", "0.27,0,0.0648,0,"], "--initial"),
    (["simulate", "--initial", "0.1,0,0"], "--initial"),
    (["simulate", "--initial", "inf,0,0,0"], "--initial"),
    (["orbit", "--sigma", "0", "--initial", "0.27,,0.0648,0,0"], "--initial"),
    (["basin", "--wc-range", "0.1,"], "--wc-range"),
    (["basin", "--wcdot-range", ",0.5"], "--wcdot-range"),
    (["basin", "--sense", "0,nan"], "--sense"),
])
def test_malformed_lists_are_rejected(args, option):
    _rejected(option, *args, "--json")
