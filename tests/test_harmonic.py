"""Tests of :mod:`beamgyro.harmonic` (harmonic balance, Hill stability, backbone curves).

References are independent of the code under test: the classical one-harmonic balance of the
Duffing oscillator (closed-form frequency-amplitude relation), shooting (plain SciPy flow for
the Duffing oscillator, the compiled ROM shooting for the thesis responses, its monodromy
multipliers), the exact elliptic-integral period of the undamped Duffing oscillator, the
energy-integral period of the single-mode axis equation, the slow-flow effective nonlinearity
(eq. 4.52) and the ROM's linearisation.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq
from scipy.special import ellipk

from beamgyro.device import Device, DeviceError
from beamgyro.harmonic import (
    SecondOrderSystem,
    continue_harmonic,
    force_response,
    frequency_response,
    harmonic_orbit,
)
from beamgyro.harmonic.backbone import ConservativeSystem, backbone, conservative_backbone
from beamgyro.rom.build import rom_at
from beamgyro.shooting import ForcedSystem, periodic_orbits, shoot
from beamgyro.shooting import frequency_response as shooting_fr
from beamgyro.shooting.generic import _ScipyFlow

ZETA, G3, FORCE = 0.05, 0.2, 0.3


def duffing_hb(force: float = FORCE) -> SecondOrderSystem:
    """x'' + 2ζx' + x + g x³ = F cos(ω t) in τ = ω t, parameter ω."""

    def f(s, tau, om):
        x = s[:, 0]
        return ((-G3 * x**3 + force * np.cos(tau))[:, None],
                (-3 * G3 * x**2)[:, None, None], None)

    return SecondOrderSystem(np.eye(1), np.array([[2 * ZETA]]), np.eye(1), f,
                             lambda om: om, lambda om: 1.0)


def duffing_shooting() -> ForcedSystem:
    def rhs(t, x, om):
        return np.array([x[1], -2 * ZETA * x[1] - x[0] - G3 * x[0] ** 3
                         + FORCE * math.cos(om * t)])

    def jac(t, x, om):
        return np.array([[0.0, 1.0], [-1.0 - 3 * G3 * x[0] ** 2, -2 * ZETA]])

    return ForcedSystem(rhs, jac, lambda om: 2 * math.pi / om)


@pytest.fixture(scope="module")
def rom():
    return rom_at(Device.thesis())


# -----------------------------------------------------------------------------------------
# generic harmonic balance: Duffing
# -----------------------------------------------------------------------------------------
def test_one_harmonic_duffing_satisfies_the_classical_frequency_amplitude_relation():
    for om in (0.8, 1.0, 1.3):
        c, _, ok, _ = harmonic_orbit(duffing_hb(), np.array([[0.0], [0.1], [0.0]]), om,
                                     harmonics=1)
        assert ok
        a = math.hypot(c[1, 0], c[2, 0])
        lhs = ((1 - om**2) * a + 0.75 * G3 * a**3) ** 2 + (2 * ZETA * om * a) ** 2
        assert lhs == pytest.approx(FORCE**2, rel=1e-9)
        assert abs(c[0, 0]) < 1e-12  # no static part for the odd nonlinearity


def test_duffing_hb_orbit_and_multipliers_match_shooting():
    for om in (0.9, 1.25):
        c, mu, ok, _ = harmonic_orbit(duffing_hb(), np.array([[0.0], [0.3], [0.0]]), om,
                                      harmonics=9)
        assert ok
        x0 = np.array([c[0, 0] + c[1::2, 0].sum(), om * (np.arange(1, 10) * c[2::2, 0]).sum()])
        sh = shoot(duffing_shooting(), x0, om, samples=0)
        assert sh.success
        np.testing.assert_allclose(x0, sh.state, atol=1e-7)
        np.testing.assert_allclose(np.sort_complex(mu), np.sort_complex(sh.multipliers),
                                   atol=1e-6)


def test_duffing_hb_folds_are_cyclic_folds_of_the_shooting_map():
    hb = continue_harmonic(duffing_hb(), np.array([[0.0], [0.3], [0.0]]), 0.6, harmonics=9,
                           p_min=0.6, p_max=2.0, ds=0.05, ds_max=0.1)
    assert hb.success and hb.outcome == "bound"
    assert len(hb.folds) == 2
    for f in hb.folds:
        # at a cyclic fold the period map of the shooting method has a multiplier +1
        c, om = f["coefficients"], f["parameter"]
        x0 = np.array([c[0, 0] + c[1::2, 0].sum(), om * (np.arange(1, 10) * c[2::2, 0]).sum()])
        xt, phi, _ = _ScipyFlow(duffing_shooting(), 2)(x0, om)  # one period from x0
        assert np.max(np.abs(xt - x0)) < 1e-6  # the HB orbit is periodic
        assert np.min(np.abs(np.linalg.eigvals(phi) - 1.0)) < 1e-5
        assert np.min(np.abs(f["multipliers"] - 1.0)) < 1e-5  # Hill agrees
    # the middle branch (between the folds) is unstable, the others stable
    i0, i1 = sorted(f["index"] for f in hb.folds)
    assert not np.any(hb.stable[i0 + 2:i1 - 1]) and np.all(hb.stable[:i0 - 1])


# -----------------------------------------------------------------------------------------
# the ROM
# -----------------------------------------------------------------------------------------
def test_vectorised_electrostatic_force_is_the_rom_force(rom):
    rng = np.random.default_rng(1)
    s = rng.uniform(-0.2, 0.2, (5, rom.n_dof))
    v = rng.uniform(5.0, 12.0, 5)
    f, kw, kv = rom.electrostatic_force_samples(s, v**2, rom.sense_dc**2)
    for i in range(5):
        np.testing.assert_allclose(f[i], rom.electrostatic_force(s[i], v[i], rom.sense_dc),
                                   rtol=1e-13)
        k = rom.electrostatic_stiffness(s[i], v[i], rom.sense_dc)
        np.testing.assert_allclose(k[0, 0], kw[i] * rom.gamma[0] ** 2, rtol=1e-13)
        np.testing.assert_allclose(k[1, 1], kv[i] * rom.chi[0] ** 2, rtol=1e-13)


@pytest.fixture(scope="module")
def responses(rom):
    out = {}
    for vac in (0.3, 1.2):
        out[vac] = (shooting_fr(rom, vac, (-300.0, 200.0)),
                    frequency_response(rom, vac, (-300.0, 200.0)))
    return out


def _hb_orbits_at(rom, res, sigma):
    """max w_c of every HB orbit at σ: branch crossings refined by Newton at σ, sorted."""
    from beamgyro.harmonic.core import Basis
    from beamgyro.harmonic.rom import Extremes, RomSystem, harmonic_options

    h = 6
    sysm = RomSystem(rom, "sigma_hz", res.fixed["vac_v"], harmonic_options(harmonics=h))
    ext = Extremes(sysm, Basis(h))
    out = []
    for b in res.branches:
        s, c = b.parameter, b.extra["coefficients"]
        for i in range(len(s) - 1):
            if (s[i] - sigma) * (s[i + 1] - sigma) <= 0 and s[i] != s[i + 1]:
                guess = c[i] + (sigma - s[i]) / (s[i + 1] - s[i]) * (c[i + 1] - c[i])
                co, _, ok, _ = harmonic_orbit(sysm.system, guess.reshape(2 * h + 1, -1), sigma,
                                              harmonics=h)
                assert ok
                out.append(ext(co)[0])
    return np.unique(np.round(out, 9))


@pytest.mark.parametrize("vac", [0.3, 1.2])
def test_thesis_frequency_response_matches_shooting(rom, responses, vac):
    sh, hb = responses[vac]
    assert hb.success and hb.method == "harmonic-balance"
    assert len(hb.folds) == len(sh.folds)
    for fh, fs in zip(sorted(f.parameter for f in hb.folds),
                      sorted(f.parameter for f in sh.folds), strict=True):
        assert abs(fh - fs) < 0.5  # Hz
    # every orbit at the same σ, Newton-refined on both sides (HB at the default H = 6)
    for sigma in (-250.0, -140.0, -60.0, 0.0, 150.0):
        sh_amp = [o.drive_max for o in periodic_orbits(rom, sigma, vac, response=sh).orbits]
        hb_amp = _hb_orbits_at(rom, hb, sigma)
        assert len(hb_amp) == len(sh_amp) >= 1
        np.testing.assert_allclose(hb_amp, sorted(sh_amp), atol=3e-5)
    # same number of stable points within one point per fold
    n_sh = sum(int(b.stable.sum()) for b in sh.branches)
    n_hb = sum(int(b.stable.sum()) for b in hb.branches)
    assert abs(n_sh - n_hb) <= 2 + 0.05 * n_sh
    d = json.loads(json.dumps(hb.to_dict()))
    assert d["method"] == "harmonic-balance"
    assert set(d["branches"][0]) >= {"sigma_hz", "drive_amplitude", "drive_dynamic_amplitude",
                                     "stable", "multipliers_abs_max"}


def test_convergence_in_h_is_monotone_and_reaches_shooting(rom, responses):
    sigma, vac = -160.0, 1.2  # the upper (large, anharmonic) orbit of the 1.2 V response
    o = periodic_orbits(rom, sigma, vac, response=responses[vac][0]).orbits[-1]
    assert o.success and o.drive_max > 0.5
    from beamgyro.harmonic.core import Basis
    from beamgyro.harmonic.rom import Extremes, RomSystem, harmonic_options

    errs = []
    c = None
    for h in range(1, 9):
        sysm = RomSystem(rom, "sigma_hz", vac, harmonic_options(harmonics=h))
        guess = np.zeros((3, rom.n_dof))
        guess[0] = rom.static_equilibrium_cached
        guess[1, 0] = (o.drive_max - o.drive_min) / 2 / rom.gamma[0]
        c, mu, ok, _ = harmonic_orbit(sysm.system, guess if c is None else c, sigma,
                                      harmonics=h)
        assert ok
        errs.append(abs(Extremes(sysm, Basis(h))(c)[0] - o.drive_max))
    errs = np.array(errs)
    assert errs[-1] < 1e-5 and errs[-1] < 1e-3 * errs[0]
    assert np.all(errs[1:] < 1.5 * errs[:-1])  # monotone-ish
    np.testing.assert_allclose(np.sort_complex(mu), np.sort_complex(o.multipliers), atol=1e-6)


def test_force_response_folds_match_shooting(rom):
    from beamgyro.shooting import force_response as shooting_force

    hb = force_response(rom, -245.0, vac_max=3.0)
    sh = shooting_force(rom, -245.0, vac_max=3.0)
    assert hb.success and hb.kind == "force-response"
    np.testing.assert_allclose(sorted(f.parameter for f in hb.folds),
                               sorted(f.parameter for f in sh.folds), atol=2e-3)
    np.testing.assert_allclose(sorted(f.drive_amplitude for f in hb.folds),
                               sorted(f.drive_amplitude for f in sh.folds), atol=2e-4)


def test_contact_stops_the_branch(rom):
    fr = frequency_response(rom, 1.2, (-300.0, 200.0), contact_threshold=0.45,
                            two_sided=False)
    assert fr.success and "contact" in fr.message
    assert fr.special_points[-1].kind == "contact"
    assert np.nanmax(fr.branches[0].drive_amplitude) < 0.45


def test_bad_options_raise_device_error(rom):
    with pytest.raises(DeviceError, match="harmonics"):
        frequency_response(rom, 0.3, harmonics=0)
    with pytest.raises(DeviceError, match="unknown harmonic-balance option"):
        frequency_response(rom, 0.3, n_steps=3)
    with pytest.raises(DeviceError, match="vac"):
        frequency_response(rom, -1.0)


# -----------------------------------------------------------------------------------------
# backbone curves
# -----------------------------------------------------------------------------------------
def test_duffing_backbone_matches_the_elliptic_period():
    g3 = 0.5

    def force(s):
        return -g3 * s**3, [(np.array([1.0]), -3 * g3 * s[:, 0] ** 2)]

    cs = ConservativeSystem(np.eye(1), np.eye(1), force, np.zeros(1), np.ones(1))
    c, msg, ok = conservative_backbone(cs, harmonics=9, amplitude_max=2.0, points=12)
    assert ok
    a, om = c["amplitude"], c["omega"]
    m = g3 * a**2 / (2 * (1 + g3 * a**2))
    exact = 2 * math.pi / (4 / np.sqrt(1 + g3 * a**2) * ellipk(m))
    np.testing.assert_allclose(om, exact, rtol=2e-6)
    assert a[-1] > 1.9  # moderate amplitude: ω/ω₀ ≈ 1.3
    small = a < 0.1
    np.testing.assert_allclose(om[small], 1 + 3 * g3 * a[small] ** 2 / 8, rtol=1e-5)


def test_rom_backbone_small_amplitude_slope_is_the_slow_flow_nonlinearity(rom):
    from beamgyro.perturbation.nonlinearity import effective_nonlinearity

    bb = backbone(rom, "drive", harmonics=8, energy_fraction=0.05, points=8)
    assert bb.success
    assert bb.linear_frequency_hz == pytest.approx(rom.effective_frequencies_hz()[0], rel=1e-8)
    a, f = bb.branch_amplitude, bb.branch_frequency
    sel = a < 0.12
    x = a[sel] ** 2
    coef = np.polyfit(x, f[sel] / bb.linear_frequency_hz - 1, 2)
    kappa = effective_nonlinearity(rom, "gap")
    assert coef[1] == pytest.approx(kappa, rel=2e-3)


def _energy_integral_frequency(rom, osc, amp: float) -> float:
    """Frequency [Hz] of the undamped single-mode axis orbit with (w_R − w_L)/2 = amp."""
    wc = osc.equilibria()[0]
    wl = brentq(lambda x: osc.potential(x + 2 * amp) - osc.potential(x), wc - 2 * amp, wc,
                xtol=1e-15)
    wr, e = wl + 2 * amp, osc.potential(wl)

    def integrand(th):  # w = mid + half·sin θ removes the endpoint singularities
        w = 0.5 * (wl + wr) + 0.5 * (wr - wl) * math.sin(th)
        return (0.5 * (wr - wl) * math.cos(th)
                / math.sqrt(max(2 * (e - osc.potential(w)) / osc.mass, 1e-300)))

    period = 2 * quad(integrand, -math.pi / 2, math.pi / 2, limit=200)[0]
    return rom.groups.hz_from_nondim(2 * math.pi / period)


def test_rom_backbone_matches_the_energy_integral_period(rom):
    from beamgyro.dynamics.system import axis_oscillator

    for axis in ("drive", "sense"):
        bb = backbone(rom, axis, points=6, energy_fraction=0.9)
        assert bb.success and bb.dynamic_amplitude[-1] > 0.5
        d = bb.to_dict()
        assert f"{axis}_dynamic_amplitude" in d and len(d["frequency_hz"]) == 6
        osc = axis_oscillator(rom, axis, damped=False)
        for amp, freq in zip(bb.dynamic_amplitude[2:], bb.frequency_hz[2:], strict=True):
            assert freq == pytest.approx(_energy_integral_frequency(rom, osc, amp), rel=2e-6)


def test_cli_harmonic_balance_and_backbone():
    from typer.testing import CliRunner

    from beamgyro.cli import app

    runner = CliRunner()
    r = runner.invoke(app, ["frequency-response", "--method", "harmonic-balance", "--vac",
                            "0.3", "--sigma-min", "-60", "--sigma-max", "40", "--harmonics",
                            "3", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["method"] == "harmonic-balance" and d["success"]
    bad = runner.invoke(app, ["frequency-response", "--harmonics", "3"])
    assert bad.exit_code == 2 and "harmonic-balance" in bad.output
    r = runner.invoke(app, ["backbone", "--axis", "sense", "--points", "5", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert len(d["sense_dynamic_amplitude"]) == len(d["frequency_hz"]) == 5


def test_interrupt_returns_the_partial_branch(rom, tmp_path):
    def progress(step, p, u):
        if step == 5:
            raise KeyboardInterrupt

    fr = frequency_response(rom, 0.3, (-100.0, 100.0), progress=progress, harmonics=3)
    assert not fr.success and "interrupted" in fr.message and fr.n_points == 6
    ds = fr.to_xarray()
    assert ds.attrs["method"] == "harmonic-balance" and ds["drive_amplitude"].size == 6
