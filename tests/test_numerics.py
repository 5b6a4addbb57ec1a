"""The compiled core: tableau, packed model, integrators, period-map Newton, PeriodicOrbit."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from beamgyro.device import Device
from beamgyro.numerics import status
from beamgyro.numerics.newton import (
    MapContact,
    NewtonOptions,
    finite_difference_map,
    newton_solve,
    solve_period_map,
)
from beamgyro.numerics.orbit import PeriodicOrbit
from beamgyro.rom.reduced import ReducedOrderModel


@lru_cache(maxsize=4)
def _rom(modes: int = 1) -> ReducedOrderModel:
    return ReducedOrderModel.from_device(Device.thesis(), n_modes=modes)


# -- tableau ---------------------------------------------------------------------------------
def test_tableau_matches_scipy_dop853_and_the_order_conditions():
    from scipy.integrate._ivp import dop853_coefficients as ref

    from beamgyro.numerics import tableau as tb

    assert np.array_equal(tb.A, ref.A[:12, :12])
    assert np.array_equal(tb.B, ref.B) and np.array_equal(tb.C, ref.C[:12])
    assert np.array_equal(tb.E3, ref.E3) and np.array_equal(tb.E5, ref.E5)
    # independent of SciPy: consistency c_i = Σ_j a_ij and the quadrature conditions
    # Σ b_i c_i^(k-1) = 1/k up to order 8
    np.testing.assert_allclose(tb.A.sum(axis=1), tb.C, atol=1e-14)
    for k in range(1, 9):
        assert float(tb.B @ tb.C ** (k - 1)) == pytest.approx(1.0 / k, abs=1e-14)
    # a tree condition of order 4: Σ b_i c_i a_ij c_j = 1/8
    assert float(tb.B @ (tb.C * (tb.A @ tb.C))) == pytest.approx(1 / 8, abs=1e-14)
    # error estimators are differences of two solutions: their weights sum to zero
    assert abs(tb.E5.sum()) < 1e-14 and abs(tb.E3.sum()) < 1e-14


# -- packed model ----------------------------------------------------------------------------
@pytest.mark.parametrize("modes", [1, 2])
def test_pack_unpack_round_trip_follows_the_specification(modes):
    from beamgyro.numerics import packed as pk

    rom = _rom(modes).with_operation(drive_ac=0.7, rotation_rate="5000 deg/s")
    p = pk.pack(rom, 1.1, ac_squared=False, contact_threshold=0.9, sensitivity=1)
    u = pk.unpack(p)
    assert [u[k] for k in ("n", "n_drive", "omega_e", "drive_ac", "ac_squared",
                           "contact_threshold", "sensitivity")] == [
        2 * modes, modes, 1.1, 0.7, 0.0, 0.9, 1.0]
    assert u["drive_dc"] == rom.drive_dc and u["sense_dc"] == rom.sense_dc
    minv = np.linalg.inv(rom.mass)
    np.testing.assert_array_equal(u["minv"], minv)
    np.testing.assert_allclose(u["damping"], rom.damping + rom.rate_hat * rom.gyroscopic)
    np.testing.assert_allclose(u["stiffness"], rom.rate_stiffness())
    np.testing.assert_allclose(u["minv_stiffness"], minv @ rom.rate_stiffness(), rtol=1e-13)
    np.testing.assert_array_equal(u["gamma"], rom.gamma)
    np.testing.assert_array_equal(u["chi"], rom.chi)
    # the compiled offsets agree with the specification
    n = 2 * modes
    assert pk.o_gamma(n) == pk.P_HEAD + 3 * n * n + n
    assert pk.o_first_order(n) == pk.o_gamma(n) + n
    assert pk.SCALARS.index("omega_e") == pk.P_OM and pk.TRAILER[pk.P_SENS] == "sensitivity"
    assert pk.TRAILER[pk.P_THR] == "contact_threshold"
    assert p[pk.P_SENS] == 1.0 and p[pk.P_THR] == 0.9 and pk.P_HEAD == len(pk.SCALARS)
    q = pk.with_forcing(p, omega_e=2.0, drive_ac=0.1)
    assert q[pk.P_OM] == 2.0 and q[pk.P_VAC] == 0.1 and p[pk.P_OM] == 1.1


@pytest.mark.parametrize("modes", [1, 2])
def test_compiled_rhs_equals_the_rom_rhs(modes):
    from beamgyro.numerics.equations import phase_rhs, rhs
    from beamgyro.numerics.packed import pack

    rom = _rom(modes).with_operation(drive_ac=0.9)
    om = 0.8
    p = pack(rom, om)
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = 0.05 * rng.standard_normal(2 * rom.n_dof)
        t = float(rng.uniform(0, 10))
        out = np.zeros((1, x.size))
        assert rhs(t, x, out, 0, p) == status.OK
        np.testing.assert_allclose(out[0], rom.rhs(t, x, om), rtol=1e-12, atol=1e-14)
        assert phase_rhs(om * t, x, out, 0, p) == status.OK   # dx/dτ = f/Ω̂_e
        np.testing.assert_allclose(out[0] * om, rom.rhs(t, x, om), rtol=1e-12, atol=1e-14)
    x = np.zeros(2 * rom.n_dof)
    x[0] = 1.01 / rom.gamma[0]                       # beyond the drive gap
    assert rhs(0.0, x, np.zeros((1, x.size)), 0, p) == status.DRIVE_CONTACT


def test_variational_equations_match_finite_differences_of_the_period_map():
    from beamgyro.numerics.integrate import integrate_fixed
    from beamgyro.numerics.packed import pack, with_forcing

    rom = _rom(1).with_operation(drive_ac=0.8)
    om = rom.groups.nondim_from_hz(rom.effective_frequencies_hz()[0] - 50.0)
    x0 = np.concatenate([rom.static_equilibrium_cached, [0.0, 0.0]]) + [0.05, 0.001, 0.0, 0.0]
    for sens, name in ((0, "omega"), (1, "vac")):
        p = pack(rom, om, sensitivity=sens)
        y, st, _, _, _ = integrate_fixed(x0, p, True, 128, False)
        assert st == status.OK
        phi = y[4:20].reshape(4, 4)
        h = 1e-6
        fd = np.column_stack([
            (integrate_fixed(x0 + h * e, p, False, 128, False)[0]
             - integrate_fixed(x0 - h * e, p, False, 128, False)[0]) / (2 * h)
            for e in np.eye(4)])
        np.testing.assert_allclose(phi, fd, rtol=1e-6, atol=1e-8)
        kw = {"omega_e": om + h} if name == "omega" else {"drive_ac": 0.8 + h}
        kw2 = {"omega_e": om - h} if name == "omega" else {"drive_ac": 0.8 - h}
        dp = (integrate_fixed(x0, with_forcing(p, **kw), False, 128, False)[0]
              - integrate_fixed(x0, with_forcing(p, **kw2), False, 128, False)[0]) / (2 * h)
        np.testing.assert_allclose(y[20:], dp, rtol=1e-5, atol=1e-8)
    # the fixed-step period map equals an accurate solve_ivp of the ROM over one period
    p = pack(rom, om)
    y, _, _, _, _ = integrate_fixed(x0, p, False, 128, False)
    ref = solve_ivp(rom.rhs, (0.0, 2 * math.pi / om), x0, method="DOP853", args=(om,),
                    rtol=1e-12, atol=1e-14).y[:, -1]
    np.testing.assert_allclose(y, ref, rtol=1e-9, atol=1e-12)


def test_adaptive_driver_matches_solve_ivp_and_reports_contact():
    from beamgyro.numerics.equations import rhs
    from beamgyro.numerics.integrate import advance
    from beamgyro.numerics.packed import pack

    rom = _rom(1).with_operation(drive_ac=1.0)
    om = rom.groups.nondim_from_hz(rom.effective_frequencies_hz()[0])
    p = pack(rom, om)
    x0 = np.concatenate([rom.static_equilibrium_cached, [0.0, 0.0]])
    y = x0.copy()
    f = np.empty((1, 4))
    rhs(0.0, y, f, 0, p)
    K, ynew, ytmp = np.empty((13, 4)), np.empty(4), np.empty(4)
    t_end = 20 * 2 * math.pi / om
    st, t, _, _ = advance(y, f, 0.0, t_end, 1e-3, 1e-11, 1e-13, 10**6, p, K, ynew, ytmp)
    assert st == status.OK and t == t_end
    ref = solve_ivp(rom.rhs, (0.0, t_end), x0, method="DOP853", args=(om,), rtol=1e-12,
                    atol=1e-14).y[:, -1]
    np.testing.assert_allclose(y, ref, rtol=1e-7, atol=1e-9)
    # a start beyond the static saddle pulls in: contact, not an exception
    y = x0.copy()
    y[0] = 0.95 / rom.gamma[0]                     # beyond the static saddle w_S ≈ 0.89
    rhs(0.0, y, f, 0, p)
    st, _, _, _ = advance(y, f, 0.0, t_end, 1e-3, 1e-11, 1e-13, 10**6, p, K, ynew, ytmp)
    assert status.is_contact(st) and st == status.DRIVE_CONTACT


def test_status_table():
    assert status.is_contact(status.SENSE_CONTACT) and not status.is_contact(status.OK)
    assert len(set(status.NAMES.values())) == len(status.NAMES)
    assert "contact" in status.describe(status.DRIVE_CONTACT)
    with pytest.raises(ValueError, match="unknown"):
        status.describe(99)


# -- Newton ----------------------------------------------------------------------------------
def test_newton_finds_the_fixed_point_of_an_affine_map_in_one_step():
    a = np.array([[0.3, 0.2], [-0.1, 0.5]])
    b = np.array([1.0, -2.0])
    exact = np.linalg.solve(np.eye(2) - a, b)
    res = solve_period_map(lambda x, _j: (a @ x + b, a), np.zeros(2),
                           NewtonOptions(max_step=np.inf))
    assert res.success and res.n_iterations <= 2
    np.testing.assert_allclose(res.x, exact, rtol=1e-14)
    # the same with a finite-difference Jacobian and residual backtracking
    fd = finite_difference_map(lambda X: X @ a.T + b, np.full(2, 1e-7))
    res2 = solve_period_map(fd, np.zeros(2), NewtonOptions(max_step=np.inf,
                                                           backtrack="residual",
                                                           residual_tol=1e-12))
    assert res2.success
    np.testing.assert_allclose(res2.x, exact, rtol=1e-7)


def test_newton_reports_contact_and_singular_maps_as_outcomes():
    def touching(x, _j):  # fixed point at x = 2, but the "electrode" is at |x| = 1
        if abs(x[0]) >= 1.0:
            raise MapContact("reached the gap")
        return np.array([0.5 * x[0] + 1.0]), np.array([[0.5]])

    res = solve_period_map(touching, np.array([0.0]), NewtonOptions(max_step=np.inf))
    assert res.outcome == "contact" and not res.success and "contact" in res.message
    res = solve_period_map(lambda x, _j: (x + 1.0, np.eye(1)), np.array([0.0]))
    assert res.outcome == "singular"
    res = solve_period_map(touching, np.array([1.5]))
    assert res.outcome == "contact" and res.n_iterations == 0


def _circle(x):  # x² + y² = 4 on y = x³: an independent root by the scalar equation
    return np.array([x[0] ** 2 + x[1] ** 2 - 4.0, x[1] - x[0] ** 3])


def _circle_jac(x):
    return np.array([[2 * x[0], 2 * x[1]], [-3 * x[0] ** 2, 1.0]])


def test_newton_solve_converges_quadratically_to_an_independent_root():
    from scipy.optimize import brentq

    a = brentq(lambda t: t**2 + t**6 - 4.0, 0.5, 2.0, xtol=1e-15)  # x² + x⁶ = 4
    steps = []

    def fun(x):
        steps.append(x.copy())
        return _circle(x)

    res = newton_solve(fun, _circle_jac, np.array([1.0, 1.5]))
    assert res.success and res.outcome == "converged"
    np.testing.assert_allclose(res.x, [a, a**3], rtol=1e-14)
    err = [float(np.max(np.abs(x - [a, a**3]))) for x in steps]
    # quadratic: e_{k+1} / e_k² stays bounded once close
    assert err[-1] < 1e-6 and err[-1] <= 10.0 * err[-2] ** 2
    # the stopping rule: the last step is below tol (1 + max|x|), the one before is not
    assert res.n_iterations == len(steps)  # no evaluation at the converged point


def test_newton_solve_stopping_rules_and_outcomes():
    x0 = np.array([1.0, 1.5])
    # an absolute step tolerance far looser than the relative one stops earlier
    loose = newton_solve(_circle, _circle_jac, x0, NewtonOptions(max_step=np.inf,
                                                                 backtrack="none",
                                                                 step_atol=1e-3))
    tight = newton_solve(_circle, _circle_jac, x0)
    assert loose.success and loose.n_iterations < tight.n_iterations
    # the residual rule stops before a step
    res = newton_solve(_circle, _circle_jac, tight.x, NewtonOptions(
        max_step=np.inf, backtrack="none", residual_tol=1e-10))
    assert res.success and res.n_iterations == 0
    # too few iterations
    res = newton_solve(_circle, _circle_jac, x0, NewtonOptions(max_iter=2, max_step=np.inf,
                                                               backtrack="none"))
    assert res.outcome == "no-convergence" and "2 iterations" in res.message
    # a singular Jacobian: stop, or a least-squares step (x² = 0 from x = 0 is already solved
    # in the least-squares sense: the step is zero)
    sq = (lambda x: np.array([x[0] ** 2]), lambda x: np.array([[2.0 * x[0]]]))
    assert newton_solve(*sq, np.array([0.0])).outcome == "singular"
    res = newton_solve(*sq, np.array([0.0]), NewtonOptions(max_step=np.inf, backtrack="none",
                                                           singular="lstsq"))
    assert res.success and res.x[0] == 0.0
    # an iterate outside the valid region
    res = newton_solve(_circle, _circle_jac, x0, valid=lambda x: x[1] < 1.5)
    assert res.outcome == "invalid" and not res.success


def test_newton_solve_damping_and_backtracking():
    # arctan(x) = 0 from x = 2: full Newton steps diverge, residual backtracking converges
    f = (lambda x: np.arctan(x), lambda x: np.array([[1.0 / (1.0 + x[0] ** 2)]]))
    with np.errstate(over="ignore", invalid="ignore"):
        full = newton_solve(*f, np.array([2.0]))
    assert not full.success
    back = newton_solve(*f, np.array([2.0]), NewtonOptions(max_step=np.inf,
                                                           backtrack="residual"))
    assert back.success and abs(back.x[0]) < 1e-12
    # with backtracking the Jacobian of the solution itself is returned
    assert back.jacobian[0, 0] == pytest.approx(1.0, abs=1e-20)
    # a bounded step: max|Δx| <= max_step per iteration
    xs = []
    res = newton_solve(lambda x: xs.append(x.copy()) or f[0](x), f[1], np.array([2.0]),
                       NewtonOptions(max_step=0.5, backtrack="residual"))
    assert res.success and np.max(np.abs(np.diff(np.array(xs)[:, 0]))) <= 0.5 + 1e-15

    # where the function cannot be evaluated the step is halved ("contact" rule)
    class Wall(Exception):
        pass

    def walled(x):
        if x[0] > 1.0:
            raise Wall("beyond the wall")
        return np.array([x[0] - 1.5 + 0.6 * x[0] ** 2])  # root at 0.9221

    res = newton_solve(walled, lambda x: np.array([[1.0 + 1.2 * x[0]]]), np.array([0.0]),
                       NewtonOptions(max_step=np.inf), failures=(Wall,))
    assert res.success and res.x[0] == pytest.approx((-1 + math.sqrt(1 + 3.6)) / 1.2)
    res = newton_solve(walled, lambda x: np.array([[1.0]]), np.array([2.0]),
                       NewtonOptions(max_step=np.inf), failures=(Wall,))
    assert res.outcome == "failed-start" and isinstance(res.error, Wall)


def test_period_map_newton_is_newton_solve_on_the_map():
    a = np.array([[0.3, 0.2], [-0.1, 0.5]])

    def pmap(x, _j):
        return a @ x + 0.1 * np.sin(x) + np.array([1.0, -2.0]), a + 0.1 * np.diag(np.cos(x))

    res = solve_period_map(pmap, np.zeros(2))
    ref = newton_solve(lambda x: pmap(x, True)[0] - x, lambda x: pmap(x, True)[1] - np.eye(2),
                       np.zeros(2), NewtonOptions())
    assert res.success and ref.success and res.n_iterations == ref.n_iterations
    np.testing.assert_array_equal(res.x, ref.x)
    # the period map's Jacobian is the monodromy ∂Φ/∂x at the fixed point, not Φ' − I
    np.testing.assert_array_equal(res.jacobian, pmap(res.x, True)[1])


# -- one periodic-orbit type from three sources ----------------------------------------------
def test_periodic_orbit_from_shooting_attractors_and_noise_agree():
    from beamgyro.dynamics import find_attractors
    from beamgyro.noise import linear_steady_orbit
    from beamgyro.shooting import periodic_orbit

    rom = _rom(1)
    vac, sigma = 0.02, -30.0
    shot = periodic_orbit(rom, sigma, vac=vac)
    atts = find_attractors(rom, vac=vac, sigma_hz=sigma)
    lin = linear_steady_orbit(rom, sigma, vac)
    assert all(isinstance(o, PeriodicOrbit) for o in (shot, lin, *atts))
    assert shot.source == "shooting" and lin.source == "linear" and len(atts) == 1
    att = atts[0]
    # shooting and the attractor are the same orbit of the same model (Newton-converged)
    np.testing.assert_allclose(att.center_state, shot.center_state, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(np.abs(att.multipliers), np.abs(shot.multipliers), rtol=1e-6)
    assert att.period == pytest.approx(shot.period, rel=1e-14)
    # the linear steady state differs from the nonlinear orbit at O(V_AC^2) only
    assert lin.drive_dynamic_amplitude == pytest.approx(shot.drive_dynamic_amplitude, rel=3e-3)
    assert lin.drive_max == pytest.approx(shot.drive_max, rel=3e-3)
    np.testing.assert_allclose(np.abs(lin.multipliers), np.abs(shot.multipliers), rtol=1e-4)
    assert shot.stable and att.stable and lin.stable
    # the amplitude vocabulary is the responses'
    assert shot.drive_amplitude == shot.drive_max
    assert shot.drive_dynamic_amplitude == pytest.approx(
        0.5 * (shot.drive.max() - shot.drive.min()), rel=1e-4)


def test_periodic_orbit_netcdf_round_trip(tmp_path):
    import xarray as xr

    from beamgyro.shooting import periodic_orbit

    orb = periodic_orbit(_rom(1), -100.0, vac=0.5)
    path = tmp_path / "orbit.nc"
    orb.to_xarray().to_netcdf(path, engine="netcdf4")
    with xr.open_dataset(path, engine="netcdf4") as ds:
        assert ds["w_c"].attrs["units"] == "1" and "gap" in ds["w_c"].attrs["long_name"]
        back = PeriodicOrbit.from_xarray(ds.load())
    np.testing.assert_array_equal(back.samples, orb.samples)
    np.testing.assert_array_equal(back.multipliers, orb.multipliers)
    assert back.drive_max == orb.drive_max and back.stable == orb.stable
    assert back.to_dict()["drive_dynamic_amplitude"] == orb.to_dict()["drive_dynamic_amplitude"]
