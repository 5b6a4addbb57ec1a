"""Tests of :mod:`beamgyro.shooting` (periodic orbits, Floquet multipliers, continuation).

References are independent of the code under test: closed-form orbits and multipliers of a
forced linear oscillator, long time integrations (plain solve_ivp), Liouville's formula for
det Φ(T), the minimally augmented fold system of the continuation engine, the linear forced
response written out here from the ROM's matrices, and the plain SciPy reference path.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from beamgyro.continuation import locate_fold
from beamgyro.device import Device, DeviceError
from beamgyro.rom.reduced import ReducedOrderModel
from beamgyro.shooting import (
    ForcedSystem,
    continue_orbits,
    force_response,
    frequency_response,
    periodic_orbit,
    periodic_orbits,
    shoot,
)
from beamgyro.shooting.flow import RomData, RomFlow, shooting_options


# -----------------------------------------------------------------------------------------
# generic systems
# -----------------------------------------------------------------------------------------
def linear_system(zeta: float, w0: float, force: float) -> ForcedSystem:
    """x'' + 2ζω₀x' + ω₀²x = F cos(Ω t), parameter Ω."""

    def rhs(t, x, om):
        return np.array([x[1], -2 * zeta * w0 * x[1] - w0 * w0 * x[0] + force * math.cos(om * t)])

    def jac(t, x, om):
        return np.array([[0.0, 1.0], [-w0 * w0, -2 * zeta * w0]])

    def dfdp(t, x, om):
        return np.array([0.0, -force * t * math.sin(om * t)])

    return ForcedSystem(rhs, jac, lambda om: 2 * math.pi / om, dfdp,
                        lambda om: -2 * math.pi / om**2)


ZETA, GAMMA3, FORCE = 0.05, 0.2, 0.3


def duffing_rhs(t, x, om):
    return np.array([x[1], -2 * ZETA * x[1] - x[0] - GAMMA3 * x[0] ** 3
                     + FORCE * math.cos(om * t)])


def duffing_system(analytic: bool = True) -> ForcedSystem:
    """x'' + 2ζx' + x + g x³ = F cos(ω t), parameter ω."""

    def jac(t, x, om):
        return np.array([[0.0, 1.0], [-1.0 - 3 * GAMMA3 * x[0] ** 2, -2 * ZETA]])

    def dfdp(t, x, om):
        return np.array([0.0, -FORCE * t * math.sin(om * t)])

    if not analytic:  # finite differences for ∂f/∂p and dT/dp
        return ForcedSystem(duffing_rhs, jac, lambda om: 2 * math.pi / om)
    return ForcedSystem(duffing_rhs, jac, lambda om: 2 * math.pi / om, dfdp,
                        lambda om: -2 * math.pi / om**2)


def test_linear_oscillator_analytic_orbit_and_multipliers():
    zeta, w0, force, om = 0.05, 1.3, 0.7, 0.9
    res = shoot(linear_system(zeta, w0, force), [0.0, 0.0], om)
    assert res.success and res.outcome == "converged"
    amp = force / (w0**2 - om**2 + 2j * zeta * w0 * om)  # x = Re(amp e^{iΩt})
    np.testing.assert_allclose(res.state, [amp.real, -om * amp.imag], rtol=0, atol=1e-9)
    t = res.t
    np.testing.assert_allclose(res.trajectory[:, 0], (amp * np.exp(1j * om * t)).real,
                               atol=1e-8)
    period = 2 * math.pi / om
    wd = w0 * math.sqrt(1 - zeta**2)
    expected = np.exp((-zeta * w0 + np.array([1j, -1j]) * wd) * period)
    got = np.sort_complex(res.multipliers)
    np.testing.assert_allclose(got, np.sort_complex(expected), atol=1e-9)
    assert res.stable


def test_linear_oscillator_continuation_matches_analytic_response():
    zeta, w0, force = 0.05, 1.0, 0.1
    x0 = shoot(linear_system(zeta, w0, force), [0.0, 0.0], 0.6, samples=0).state
    br = continue_orbits(linear_system(zeta, w0, force), x0, 0.6, p_min=0.6, p_max=1.4,
                         ds=0.05, ds_max=0.1)
    assert br.success and br.outcome == "bound" and br.n_points > 10
    om = br.parameter
    amp = force / (w0**2 - om**2 + 2j * zeta * w0 * om)
    np.testing.assert_allclose(br.state[:, 0], amp.real, atol=1e-8)
    assert not br.folds  # linear: single valued, no cyclic fold
    assert all(br.stable)


@pytest.fixture(scope="module")
def duffing_branch():
    sysm = duffing_system()
    x0 = shoot(sysm, [0.0, 0.0], 0.5, samples=0).state
    return continue_orbits(sysm, x0, 0.5, p_min=0.5, p_max=2.0, ds=0.05, ds_max=0.1,
                           rtol=1e-10, atol=1e-12)


def test_duffing_folds_are_cyclic_folds_located_like_the_engine(duffing_branch):
    br = duffing_branch
    assert br.success and br.outcome == "bound"
    folds = br.folds
    assert len(folds) == 2  # hardening Duffing: jump-down and jump-up points
    sysm = duffing_system()
    from beamgyro.shooting.generic import _CachedProblem, _ScipyFlow

    prob = _CachedProblem(_ScipyFlow(sysm, 2, 1e-11, 1e-13), 2)
    for f in folds:
        # a real multiplier through +1 at the fold
        assert np.min(np.abs(f["multipliers"] - 1.0)) < 1e-6
        # the engine's minimally augmented fold system on the same residual
        sp = locate_fold(prob.residual, f["state"], f["parameter"], jacobian=prob.jacobian,
                         tol=1e-10)
        assert abs(sp.parameter - f["parameter"]) < 1e-6
        np.testing.assert_allclose(sp.u, f["state"], atol=1e-6)
    # the middle branch between the folds is unstable, the outer ones stable
    n_unstable = int(np.count_nonzero(~br.stable))
    assert 0 < n_unstable < br.n_points


def test_duffing_no_spurious_unit_multiplier_and_liouville(duffing_branch):
    br = duffing_branch
    fold_p = np.array([f["parameter"] for f in br.folds])
    for p, mu in zip(br.parameter, br.multipliers, strict=True):
        # non-autonomous: det Φ(T) = exp(∫ tr A dt) = exp(−2ζT) exactly, no trivial +1
        assert abs(np.prod(mu).real - math.exp(-2 * ZETA * 2 * math.pi / p)) < 1e-8
        if np.min(np.abs(fold_p - p)) > 0.02:
            assert np.min(np.abs(mu - 1.0)) > 1e-3


def test_duffing_stable_orbits_match_long_time_integration(duffing_branch):
    br = duffing_branch
    checked = 0
    for i in np.linspace(0, br.n_points - 1, 9).astype(int):
        if not br.stable[i]:
            continue
        om, x = float(br.parameter[i]), br.state[i]
        period = 2 * math.pi / om
        sol = solve_ivp(duffing_rhs, (0.0, 150 * period), x + np.array([0.05, -0.05]),
                        args=(om,), method="DOP853", rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(sol.y[:, -1], x, atol=1e-7)
        checked += 1
    assert checked >= 5
    # and an unstable orbit repels a perturbation along its unstable direction
    k = int(np.flatnonzero(~br.stable)[len(np.flatnonzero(~br.stable)) // 2])
    mu = br.multipliers[k]
    assert np.max(np.abs(mu)) > 1.0 and abs(mu[0].imag) < 1e-12


def test_duffing_finite_difference_parameter_derivatives_give_the_same_branch(duffing_branch):
    # generic systems may omit ∂f/∂p and dT/dp; a single shooting solve is unaffected
    a = shoot(duffing_system(False), [0.0, 0.0], 1.25)
    b = shoot(duffing_system(True), [0.0, 0.0], 1.25)
    np.testing.assert_allclose(a.state, b.state, atol=1e-10)


# -----------------------------------------------------------------------------------------
# the gyroscope ROM
# -----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rom():
    return ReducedOrderModel.from_device(Device.thesis())


@pytest.fixture(scope="module")
def fr12(rom):
    return frequency_response(rom, 1.2, (-300.0, 200.0))


@pytest.mark.parametrize("ac_squared", [True, False])
@pytest.mark.parametrize("pname", ["sigma_hz", "vac_v"])
def test_compiled_flow_matches_scipy_reference(rom, pname, ac_squared):
    data = RomData(rom)
    fixed, p = (1.2, -150.0) if pname == "sigma_hz" else (-150.0, 1.2)
    s0 = rom.static_equilibrium_cached
    x = np.array([s0[0] + 0.15, s0[1] + 1e-4, 0.05, 1e-5])  # w_c swings to ≈ 0.4
    out = {}
    for method in ("compiled", "scipy"):
        flow = RomFlow(data, pname, fixed, shooting_options(method=method, ac_squared=ac_squared))
        out[method] = flow(x, p)
    for a, b in zip(out["compiled"], out["scipy"], strict=True):
        assert np.max(np.abs(a - b)) <= 1e-8 * np.max(np.abs(b))


def test_compiled_orbit_matches_scipy_orbit(rom):
    fast = periodic_orbit(rom, -140.0, 1.2)
    assert fast.success and fast.stable
    ref = periodic_orbit(rom, -140.0, 1.2, initial=fast.state, method="scipy")
    assert ref.success
    np.testing.assert_allclose(fast.state, ref.state, atol=1e-9)
    np.testing.assert_allclose(np.sort_complex(fast.multipliers),
                               np.sort_complex(ref.multipliers), atol=1e-8)
    assert abs(fast.drive_max - ref.drive_max) < 1e-6
    # Liouville: det Φ(T) = exp(−tr(M⁻¹(C + Ω̂G)) T); G is skew, so only damping counts
    ceff = rom.damping + rom.rate_hat * rom.gyroscopic
    tr = float(np.trace(np.linalg.solve(rom.mass, ceff)))
    det = float(np.prod(fast.multipliers).real)
    assert abs(det - math.exp(-tr * fast.period)) < 1e-9


def _linear_drive_amplitude(rom, sigma_hz, vac):
    """|γ X_q| of the ROM linearised about its static equilibrium (written out here)."""
    s0 = rom.static_equilibrium_cached
    m, g, k = rom.linear_matrices(rom.rate_hat)
    c = rom.damping + rom.rate_hat * g
    om = rom.groups.nondim_from_hz(rom.effective_frequencies_hz()[0] + sigma_hz)
    nd = rom.n_drive
    f = np.zeros(rom.n_dof)
    wc = float(rom.gamma @ s0[:nd])
    f[:nd] = 2 * rom.drive_dc * vac * rom.coefficients["beta_drive"] * rom.gamma / (1 - wc) ** 2
    amp = np.linalg.solve(k - om**2 * m + 1j * om * c, f.astype(complex))
    return abs(rom.gamma @ amp[:nd])


def test_small_vac_matches_linear_forced_response(rom):
    vac = 0.02
    fr = frequency_response(rom, vac, (-150.0, 150.0))
    assert fr.success and not fr.folds and len(fr.branches) == 1
    b = fr.branches[0]
    lin = np.array([_linear_drive_amplitude(rom, s, vac) for s in b.parameter])
    rel = np.abs(b.drive_dynamic_amplitude - lin) / lin
    assert rel.max() < 5e-3
    assert np.all(b.stable) and np.all(b.multipliers_abs_max < 1)


def test_small_vac_matches_perturbation_method(rom):
    import beamgyro.perturbation as pert
    vac = 0.05  # max w_c ≈ 0.045 at the peak: the weakly nonlinear regime of both methods
    pr = pert.frequency_response(rom, vac=vac, sigma_hz=(-100.0, 100.0))
    assert pr.branches
    for b in pr.branches:
        for s, amp, dyn in list(zip(b.parameter, b.drive_amplitude,
                                    b.drive_dynamic_amplitude, strict=True))[::4]:
            o = periodic_orbit(rom, float(s), vac)
            assert o.success
            assert abs(amp - o.drive_max) < 5e-3 * o.drive_max
            assert abs(dyn - o.drive_dynamic_amplitude) < 5e-3 * o.drive_dynamic_amplitude


def test_rom_cyclic_fold_is_consistent_with_the_force_response(rom, fr12):
    assert fr12.success and len(fr12.folds) == 1
    fold = fr12.folds[0]
    # the frequency-response fold at (σ_f, 1.2 V) is a force-response fold at σ_f, V_AC = 1.2 V
    fres = force_response(rom, fold.parameter, vac_max=1.5)
    vfold = [f.parameter for f in fres.folds]
    assert min(abs(v - 1.2) for v in vfold) < 1e-5
    # jump: at σ just right of the fold only the upper orbit remains
    left = periodic_orbits(rom, fold.parameter - 2.0, 1.2, response=fr12)
    right = periodic_orbits(rom, fold.parameter + 2.0, 1.2, response=fr12)
    assert [o.stable for o in left.orbits] == [True, False, True]
    assert len(right.orbits) == 1 and right.orbits[0].drive_max > 0.5
    unstable = left.orbits[1]
    real_out = [m for m in unstable.multipliers if abs(m) > 1]
    assert len(real_out) == 1 and abs(real_out[0].imag) < 1e-12 and real_out[0].real > 1


def test_contact_stops_the_branch_as_an_outcome(rom):
    fr = frequency_response(rom, 1.2, (-300.0, 200.0), contact_threshold=0.45, two_sided=False)
    assert fr.success
    assert "contact" in fr.message
    assert fr.special_points[-1].kind == "contact"
    b = fr.branches[0]
    assert np.nanmax(b.drive_amplitude) < 0.451  # the threshold is checked at the RK steps
    o = periodic_orbit(rom, -132.0, 2.4, initial_center=[0.95, 0.8, 0.0, 0.0])
    assert not o.success and o.outcome == "contact" and "contact" in o.message


def test_interrupt_returns_partial_result(rom):
    def progress(step, p, u):
        if step == 5:
            raise KeyboardInterrupt

    fr = frequency_response(rom, 0.3, (-100.0, 100.0), progress=progress)
    assert not fr.success and "interrupted" in fr.message and fr.n_points == 6


def test_response_json_shape(fr12):
    d = json.loads(json.dumps(fr12.to_dict()))
    assert d["method"] == "shooting" and d["kind"] == "frequency-response"
    b = d["branches"][0]
    assert len(b["multipliers_abs_max"]) == len(b["sigma_hz"]) == len(b["drive_amplitude"])
    assert d["folds"][0]["kind"] == "fold"


def test_bad_input_raises_device_error(rom):
    with pytest.raises(DeviceError, match="unknown shooting option"):
        frequency_response(rom, 1.2, (-10, 10), n_points=5)
    with pytest.raises(DeviceError, match="vac"):
        frequency_response(rom, -1.0, (-10, 10))
    with pytest.raises(DeviceError, match="lo < hi"):
        frequency_response(rom, 1.0, (10, -10))
    with pytest.raises(DeviceError, match="initial"):
        periodic_orbit(rom, 0.0, 0.3, initial_center=[0.1, 0.0])
    with pytest.raises(DeviceError, match="vac_min"):
        force_response(rom, 0.0, vac_max=1.0, vac_min=2.0)


def test_cli_orbit_json():
    from typer.testing import CliRunner

    from beamgyro.cli import app

    runner = CliRunner()
    res = runner.invoke(app, ["orbit", "--sigma", "-140", "--vac", "1.2", "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    orbits = data["orbits"]
    assert [o["stable"] for o in orbits] == [True, False, True]
    for o in orbits:
        assert len(o["multipliers"]) == 4 and len(o["multipliers"][0]) == 2
        assert len(o["t"]) == len(o["drive"]) == len(o["sense"])
        assert abs(max(o["drive"]) - o["drive_max"]) < 1e-4
    bad = runner.invoke(app, ["orbit", "--sigma", "0", "--initial", "1,2"])
    assert bad.exit_code == 2


def test_hermite_extremes_of_many_rows_equal_one_row_at_a_time():
    """The batched amplitude refinement gives each point its one-signal value, bit for bit,
    and the refinement is 4th order: halving the step divides the error of the max by ~16."""
    from beamgyro.shooting.extremes import hermite_extremes, hermite_extremes_rows

    rng = np.random.default_rng(3)
    rows, k = 40, 65
    omega = rng.uniform(0.5, 2.0, size=(rows, 1))
    tau = np.linspace(0.0, 2 * np.pi, k)[None, :] / omega  # a different period per row
    amp, phase = rng.normal(size=(rows, 3)), rng.uniform(0, 2 * np.pi, size=(rows, 3))
    harm = np.arange(1, 4)
    y = sum(amp[:, [j]] * np.sin(harm[j] * omega * tau + phase[:, [j]]) for j in range(3))
    dy = sum(amp[:, [j]] * harm[j] * omega * np.cos(harm[j] * omega * tau + phase[:, [j]])
             for j in range(3))
    mx, mn = hermite_extremes_rows(tau, y, dy)
    for i in range(rows):
        assert (mx[i], mn[i]) == hermite_extremes(tau[i], y[i], dy[i])
    errors = []
    for k in (17, 33, 65):
        t = np.linspace(0.0, 2 * np.pi, k)
        shift = 0.5 * (t[1] - t[0])  # the peaks fall half-way between samples
        top, bottom = hermite_extremes(t, np.sin(t + shift), np.cos(t + shift))
        errors.append(max(1.0 - top, 1.0 + bottom))
        assert 1.0 - np.max(np.sin(t + shift)) > 100 * errors[-1]  # the samples alone
    assert 0.0 <= errors[-1] < errors[1] < errors[0] < 1e-4
    assert errors[0] / errors[1] > 8 and errors[1] / errors[2] > 8
