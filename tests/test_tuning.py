"""DC tuning on devices that are not the thesis one (issue 22): the pull-in margin of a
tuning, its flag near pull-in, and the tuning at an operating amplitude (the drive backbone).

References: the static equilibrium itself (it exists just below the reported pull-in voltage
and not just above it); the drive backbone of the ROM's conservative drive axis by energy
quadrature (the period T = 2 ∫ dq / sqrt(2 (E − U(q)) / m) between the turning points, a
method independent of the harmonic balance the tuning uses); the closed-form phase of a
driven resonator.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import DEVICE_DIR, other_device
from scipy.integrate import quad
from scipy.optimize import brentq
from typer.testing import CliRunner

from beamgyro.cli import app
from beamgyro.device.operating_point import OperatingPoint
from beamgyro.harmonic.backbone_tuning import (
    tune_drive_dc_at_amplitude,
    tune_sense_dc_at_amplitude,
)
from beamgyro.rom.build import rom_at
from beamgyro.statics import static_deflection
from beamgyro.statics.tuning import MAX_PULL_IN_FRACTION, tune_drive_dc
from beamgyro.structure.modes import natural_frequencies

runner = CliRunner()
NEAR = DEVICE_DIR / "near_pull_in.toml"


def _tune_json(*args: str) -> tuple[int, dict]:
    res = runner.invoke(app, ["tune", *args, "--json"])
    assert "Traceback" not in res.output, res.output
    return res.exit_code, json.loads(res.stdout)


def _f(dev, axis: str, volts: float) -> float:
    return float(natural_frequencies(dev, axis, 1, volts).frequencies_hz[0])


# -- pull-in margin of a tuning --------------------------------------------------------------
def test_tune_near_pull_in_is_flagged_with_its_margin():
    code, out = _tune_json("--sense-dc", "1", "--device", str(NEAR))
    assert code == 1 and out["success"] is False and out["warnings"]
    dev = other_device("near_pull_in")
    vp = out["pull_in_v"]
    # the reported pull-in is where the static equilibrium of the drive axis ends
    assert static_deflection(dev, "drive", vp * (1 - 1e-6)).success
    assert not static_deflection(dev, "drive", vp * (1 + 1e-6)).success
    assert out["pull_in_margin"] == pytest.approx(vp / out["drive_dc_v"], rel=1e-12)
    assert out["tuned_voltage_v"] == out["drive_dc_v"]
    assert out["drive_dc_v"] / vp > 0.999  # the case: tuned at 99.9+ % of pull-in
    # the tuning itself is right: the frequencies match
    assert _f(dev, "drive", out["drive_dc_v"]) == pytest.approx(_f(dev, "sense", 1.0),
                                                               abs=1e-6)
    # a looser threshold accepts it
    code, loose = _tune_json("--sense-dc", "1", "--device", str(NEAR),
                             "--max-pull-in-fraction", "1")
    assert code == 0 and loose["success"] is True and loose["drive_dc_v"] == out["drive_dc_v"]
    text = runner.invoke(app, ["tune", "--sense-dc", "1", "--device", str(NEAR)])
    assert text.exit_code == 1 and "warning" in text.output and "pull-in" in text.output


@pytest.mark.parametrize("name", ["designer", "highq_tuned"])
def test_tune_far_from_pull_in_is_ok(name):
    dev = other_device(name)
    code, out = _tune_json("--sense-dc", repr(dev.operation.sense_dc),
                           "--device", str(DEVICE_DIR / f"{name}.toml"))
    assert code == 0 and out["success"] is True and out["warnings"] == []
    vp = out["pull_in_v"]
    assert static_deflection(dev, "drive", vp * (1 - 1e-6)).success
    assert not static_deflection(dev, "drive", vp * (1 + 1e-6)).success
    assert out["pull_in_margin"] == pytest.approx(vp / out["drive_dc_v"], rel=1e-12)
    assert out["pull_in_margin"] > 1 / MAX_PULL_IN_FRACTION
    # the device files' drive DC is the tuned one (to their 6 digits)
    assert out["drive_dc_v"] == pytest.approx(dev.operation.drive_dc, abs=1e-3)


def test_tune_sense_reports_the_sense_pull_in():
    dev = other_device("designer")
    res = tune_drive_dc(dev, 3.0)
    code, out = _tune_json("--drive-dc", repr(res.drive_dc_v), "--device",
                           str(DEVICE_DIR / "designer.toml"))
    assert code == 0 and out["tuned_axis"] == "sense"
    assert out["sense_dc_v"] == pytest.approx(3.0, abs=1e-8)
    vp = out["pull_in_v"]
    assert static_deflection(dev, "sense", vp * (1 - 1e-6)).success
    assert not static_deflection(dev, "sense", vp * (1 + 1e-6)).success
    assert out["pull_in_margin"] == pytest.approx(vp / out["sense_dc_v"], rel=1e-12)


# -- tuning at an amplitude --------------------------------------------------------------------
def quadrature_backbone_hz(dev, drive_dc: float, sense_dc: float, amplitude: float) -> float:
    """Drive backbone frequency [Hz] of the ROM's conservative 1-DOF drive axis at the dynamic
    amplitude (max − min)/2 of w_c, by energy quadrature of the period."""
    rom = rom_at(dev, OperatingPoint(drive_dc=drive_dc, sense_dc=sense_dc))
    assert rom.n_drive == 1
    m = float(rom.mass[0, 0])
    k = float(rom.rate_stiffness()[0, 0])
    fr = float(rom.rate_force()[0])
    g = float(rom.gamma[0])
    c = float(rom.coefficients["beta_drive"]) * drive_dc**2

    def u(q):
        return 0.5 * k * q * q - fr * q - c / (1.0 - g * q)

    def du(q):
        return k * q - fr - c * g / (1.0 - g * q) ** 2

    # centre (stable equilibrium) and saddle of U between 0 and the gap
    qs = np.linspace(0.0, (1.0 - 1e-9) / g, 200001)
    d = du(qs)
    i = int(np.argmax(d[:-1] * d[1:] < 0))
    q_c = brentq(du, qs[i], qs[i + 1], xtol=1e-15)
    j = i + 1 + int(np.argmax(d[i + 1:-1] * d[i + 2:] < 0))
    q_s = brentq(du, qs[j], qs[j + 1], xtol=1e-15)

    def right(q1):
        return brentq(lambda q: u(q) - u(q1), q_c, q_s, xtol=1e-15)

    e_s = u(q_s) - 1e-12 * abs(u(q_s))  # just below the separatrix energy
    q_far = brentq(lambda q: u(q) - e_s, q_c - 10.0 / g, q_c, xtol=1e-15)
    q1 = brentq(lambda q1: g * (right(q1) - q1) / 2 - amplitude, q_far, q_c - 1e-4 / g,
                xtol=1e-15)
    q2 = right(q1)
    e = u(q1)
    mid, half = 0.5 * (q1 + q2), 0.5 * (q2 - q1)

    def integrand(phi):
        q = mid - half * math.cos(phi)
        return half * math.sin(phi) / math.sqrt(max(2.0 * (e - u(q)) / m, 1e-300))

    t = 2.0 * quad(integrand, 0.0, math.pi, epsabs=0, epsrel=1e-12, limit=200)[0]
    return rom.groups.hz_from_nondim(2.0 * math.pi / t)


@pytest.mark.parametrize("name", ["designer", "highq_tuned"])
def test_tuning_at_amplitude_matches_the_sense_to_the_drive_backbone(name):
    dev = other_device(name)
    vs, amp = dev.operation.sense_dc, 0.1
    res = tune_drive_dc_at_amplitude(dev, vs, amp)
    lin = tune_drive_dc(dev, vs)
    f_s = _f(dev, "sense", vs)
    f_bb = quadrature_backbone_hz(dev, res.drive_dc_v, vs, amp)
    f_bb_lin = quadrature_backbone_hz(dev, lin.drive_dc_v, vs, amp)
    shift = f_s - f_bb_lin  # what the linear tuning leaves (the issue: 3.9 Hz on designer)
    assert shift > 1.0
    assert abs(f_s - f_bb) < 2e-3 * shift
    assert res.frequency_hz == pytest.approx(f_s, abs=1e-9)
    assert res.backbone_frequency_hz == pytest.approx(f_bb, abs=2e-3 * shift)
    assert res.drive_dc_v < lin.drive_dc_v  # softening: less DC
    assert res.linear_tuning_v == lin.drive_dc_v and res.amplitude == amp
    q = dev.operation.quality_factor_sense
    phase = math.degrees(math.atan((f_s**2 - f_bb_lin**2) / (f_bb_lin * f_s / q)))
    assert res.linear_phase_error_deg == pytest.approx(phase, abs=0.05)
    if name == "designer":  # the numbers: 3.9 Hz, 24 degrees at Q = 1000
        assert shift == pytest.approx(3.9, abs=0.1) and phase == pytest.approx(24, abs=1)


def test_tuning_at_vanishing_amplitude_is_the_linear_tuning():
    dev = other_device("designer")
    lin = tune_drive_dc(dev, 3.0)
    assert tune_drive_dc_at_amplitude(dev, 3.0, 0.0).drive_dc_v == lin.drive_dc_v
    dv = [lin.drive_dc_v - tune_drive_dc_at_amplitude(dev, 3.0, a).drive_dc_v
          for a in (0.01, 0.02)]
    assert 0 < dv[0] < 1e-4 * lin.drive_dc_v
    assert dv[1] / dv[0] == pytest.approx(4.0, rel=0.02)  # the backbone shift is ∝ A²


def test_sense_tuning_at_amplitude_and_the_cli():
    dev = other_device("designer")
    vw = tune_drive_dc(dev, 3.0).drive_dc_v
    res = tune_sense_dc_at_amplitude(dev, vw, 0.1)
    f_bb = quadrature_backbone_hz(dev, vw, res.sense_dc_v, 0.1)
    assert _f(dev, "sense", res.sense_dc_v) == pytest.approx(f_bb, abs=5e-3)
    assert res.sense_dc_v > 3.0 and res.tuned_axis == "sense"
    code, out = _tune_json("--sense-dc", "3", "--amplitude", "0.1", "--device",
                           str(DEVICE_DIR / "designer.toml"))
    assert code == 0
    direct = tune_drive_dc_at_amplitude(dev, 3.0, 0.1)
    assert out["drive_dc_v"] == direct.drive_dc_v and out["amplitude"] == 0.1
    for key in ("backbone_frequency_hz", "linear_tuning_v", "linear_phase_error_deg",
                "pull_in_margin", "pull_in_v"):
        assert math.isfinite(out[key]), key
    bad = runner.invoke(app, ["tune", "--sense-dc", "3", "--amplitude", "-0.1"])
    assert bad.exit_code == 2 and "--amplitude" in bad.output
