"""Tests of the global-dynamics capability (thesis §5.6): integrators, separatrix, basins,
dynamic pull-in, checkpoints and the CLI.

References are independent of the code under test: the scipy ``solve_ivp`` (DOP853) on the
model's own ``rhs``, the conserved energy, the single-mode statics module, the closed-form
parallel-plate dynamic pull-in sqrt(27/32), and the linear forced response.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from typer.testing import CliRunner

from beamgyro import dynamics as dy
from beamgyro.device import Device, DeviceError
from beamgyro.rom.reduced import ReducedOrderModel
from beamgyro.statics import static_deflection


@pytest.fixture(scope="module")
def rom() -> ReducedOrderModel:
    return ReducedOrderModel.from_device(Device.thesis())


# ---------------------------------------------------------------------------------------------
# energy and separatrix
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["compiled", "DOP853"])
def test_energy_conserved_undamped_unforced(rom, method):
    """Full 2-DOF model with rotation (gyroscopic + rate stiffness), no damping, no AC."""
    fast = rom.with_operation(rotation_rate="18000 deg/s")  # make the coupling matter
    cycles = 40 if method == "compiled" else 10
    sim = dy.simulate(fast, 0.0, 0.0, (0.5, 0.2, 0.05, -0.03), cycles, damped=False,
                      method=method, rtol=1e-12, atol=1e-14, classify=False)
    assert sim.outcome == "bounded"
    ref = dy.forcing_model(fast, 0.0, damped=False)
    x = np.column_stack([sim.drive / ref.gamma[0], sim.sense / ref.chi[0],
                         sim.drive_velocity / ref.gamma[0], sim.sense_velocity / ref.chi[0]])
    e = dy.total_energy(ref, x)
    assert np.ptp(e) / abs(e[0]) < 1e-9
    # and the energy really changes with damping (the check can fail)
    damped = dy.simulate(fast, 0.0, 0.0, (0.5, 0.2, 0.05, -0.03), 10, damped=True,
                         classify=False)
    xd = np.column_stack([damped.drive / ref.gamma[0], damped.sense / ref.chi[0],
                          damped.drive_velocity / ref.gamma[0],
                          damped.sense_velocity / ref.chi[0]])
    assert np.ptp(dy.total_energy(ref, xd)) / abs(e[0]) > 1e-3


def test_equilibria_match_single_mode_statics(rom):
    sep = dy.separatrix(rom)
    st = static_deflection(rom.device, "drive", method="single-mode",
                           rate_deg_s=rom.device.operation.rotation_rate_deg_s)
    assert sep.center[0] == pytest.approx(st.center_deflection, rel=1e-8)
    assert sep.saddle[0] == pytest.approx(st.unstable_center_deflection, rel=1e-8)
    # S is an equilibrium of the full model's own rhs (sense at its static position)
    vc = dy.axis_oscillator(rom, "sense").equilibria()[0]
    x = dy.state_from_body_center(rom, (sep.saddle[0], 0.0, vc, 0.0))
    assert np.max(np.abs(dy.forcing_model(rom, 0.0).rhs(0.0, x, 0.0))) < 1e-10
    assert sep.saddle_eigenvalues.real.min() < 0 < sep.saddle_eigenvalues.real.max()
    assert np.all(np.abs(sep.center_eigenvalues.real) < 1e-12)  # a centre


def test_homoclinic_orbit_energy_and_dynamics(rom):
    sep = dy.separatrix(rom, points=300)
    vc = dy.axis_oscillator(rom, "sense").equilibria()[0]
    # energy of the 2-DOF model (independent formula) along the curve equals the saddle's
    pts = sep.curve[:: 17]
    xs = np.array([dy.state_from_body_center(rom, (w, v, vc, 0.0)) for w, v in pts])
    x_s = dy.state_from_body_center(rom, (sep.saddle[0], 0.0, vc, 0.0))
    ref = dy.forcing_model(rom, 0.0, damped=False)
    e_s = dy.total_energy(ref, x_s)
    assert np.max(np.abs(dy.total_energy(ref, xs) - e_s)) < 1e-10 * abs(e_s)
    # the curve is a trajectory: integrate the full undamped model from the left turning point
    x0 = dy.state_from_body_center(rom, (sep.left_turning_point, 0.0, vc, 0.0))
    om = rom.natural_omega[0]
    sol = solve_ivp(ref.rhs, (0, 0.9 * 2 * math.pi / om * 2), x0, args=(0.0,),
                    method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True)
    bc = dy.body_center(ref, sol.sol(np.linspace(0, sol.t[-1], 20001)).T)
    upper = bc[:, 1] > 0
    w_up = sep.curve[: len(sep.curve) // 2 + 1]
    v_interp = np.interp(bc[upper, 0], w_up[:, 0], w_up[:, 1])
    mid = (bc[upper, 0] > sep.left_turning_point + 0.05) & (bc[upper, 0] < sep.saddle[0] - 0.05)
    assert mid.sum() > 1000
    assert np.max(np.abs(v_interp - bc[upper, 1])[mid]) < 2e-4
    # the single-mode axis energy E(w_c, ẇ_c) is conserved along the full-model trajectory
    e_axis = dy.drive_plane_energy(rom, bc[:, 0], bc[:, 1])
    assert np.max(np.abs(e_axis - sep.energy_saddle)) < 1e-8 * abs(sep.energy_saddle)
    assert np.max(bc[:, 1]) == pytest.approx(sep.max_velocity, rel=1e-4)
    # enclosed area by the trapezoidal rule on the curve
    w, v = sep.curve[:, 0], sep.curve[:, 1]
    area = 0.5 * abs(np.sum(w * np.roll(v, -1) - np.roll(w, -1) * v))
    assert area == pytest.approx(sep.area, rel=1e-3)


def test_damped_stable_manifold_reaches_saddle(rom):
    """Forward from a point on the computed stable manifold, the trajectory approaches S."""
    sep = dy.separatrix(rom, damped=True)
    osc = sep.oscillator
    k = len(sep.curve) // 2
    sol = solve_ivp(osc.rhs, (0.0, 200.0), sep.curve[k], method="DOP853", rtol=1e-11,
                    atol=1e-13, dense_output=True)
    d = np.hypot(sol.y[0] - sep.saddle[0], sol.y[1])
    assert d.min() < 1e-3 * (sep.saddle[0] - sep.center[0])


# ---------------------------------------------------------------------------------------------
# compiled integrator vs solve_ivp
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("ac_squared", [True, False])
def test_compiled_matches_solve_ivp_time_history(rom, ac_squared):
    ic = (0.2, 0.05, 0.0008, 0.0)
    a = dy.simulate(rom, 1.2, -132.0, ic, 15, method="compiled", rtol=1e-11, atol=1e-14,
                    classify=False, ac_squared=ac_squared)
    b = dy.simulate(rom, 1.2, -132.0, ic, 15, method="DOP853", rtol=1e-12, atol=1e-15,
                    classify=False, ac_squared=ac_squared)
    assert np.max(np.abs(a.drive - b.drive)) < 1e-8
    assert np.max(np.abs(a.sense_velocity - b.sense_velocity)) < 1e-9
    if not ac_squared:  # the V_AC² term matters: the two readings differ
        c = dy.simulate(rom, 1.2, -132.0, ic, 15, classify=False, ac_squared=True)
        assert np.max(np.abs(c.drive - a.drive)) > 1e-3


def test_pull_in_outcome_and_cycle(rom):
    ic = (0.85, 0.3, 0.0008, 0.0)  # just below the body-edge contact (0.881), moving out
    a = dy.simulate(rom, 0.3, 500.0, ic, 5, classify=False)
    b = dy.simulate(rom, 0.3, 500.0, ic, 5, method="DOP853", rtol=1e-11, atol=1e-13,
                    classify=False)
    assert a.outcome == b.outcome == "contact"
    assert a.pull_in_cycle == b.pull_in_cycle == 1
    assert a.contact_axis == "drive"
    # the compiled run lands within CONTACT_EPS = 1e-6 of the edge contact (secant in time)
    assert a.pull_in_time == pytest.approx(b.pull_in_time, rel=1e-4)
    assert a.pull_in_time > 0
    # it stops where the body edge reaches the gap (beamgyro.structure.contact), before the centre
    # does
    edge = rom.centre_at_contact("drive")
    assert a.drive[-1] == pytest.approx(edge, abs=2e-6)
    assert b.drive[-1] == pytest.approx(edge, abs=2e-6)
    assert a.final_drive_amplitude is None


def test_basin_labels_match_solve_ivp(rom):
    """Grid points of a damped-forced basin, incl. all points beside the pull-in boundary."""
    cycles = 12
    b = dy.basin(rom, 0.3, 500.0, grid=(14, 12), cycles=cycles)
    assert b.complete and len(b.attractors) == 1
    lab = b.labels
    edge = np.zeros_like(lab, dtype=bool)
    edge[:, :-1] |= lab[:, :-1] != lab[:, 1:]
    edge[:, 1:] |= lab[:, :-1] != lab[:, 1:]
    edge[:-1, :] |= lab[:-1, :] != lab[1:, :]
    edge[1:, :] |= lab[:-1, :] != lab[1:, :]
    rng = np.random.default_rng(1)
    others = np.argwhere(~edge)
    edges = np.argwhere(edge)
    assert len(edges) >= 20
    sample = np.vstack([edges[rng.choice(len(edges), 20, replace=False)],
                        others[rng.choice(len(others), 4, replace=False)]])
    st = dy.forcing_model(rom, 0.3)
    om = dy.forcing_frequency(st, 500.0)
    events = st.contact_events()
    for j, i in sample:
        x0 = dy.state_from_body_center(st, (b.wc[i], b.wcdot[j], *b.sense_initial))
        sol = solve_ivp(st.rhs, (0, cycles * 2 * math.pi / om), x0, args=(om,),
                        method="DOP853", rtol=1e-11, atol=1e-13, events=events)
        ref = -1 if any(len(t) for t in sol.t_events) else 0
        assert lab[j, i] == ref, (b.wc[i], b.wcdot[j])


def test_undamped_basin_is_the_homoclinic_interior(rom):
    """With the thesis' centre criterion the safe basin is the homoclinic interior."""
    b = dy.basin(rom, 0.0, 0.0, damped=False, grid=(41, 31), cycles=6, contact="centre")
    sep = dy.separatrix(rom)
    ww, vv = np.meshgrid(b.wc, b.wcdot)
    inside = (dy.drive_plane_energy(rom, ww, vv) < sep.energy_saddle) & (ww < sep.saddle[0])
    assert np.array_equal(inside, b.labels == 0)
    assert set(np.unique(b.labels)) == {-1, 0}
    assert b.safe_area_ratio == pytest.approx(1.0, abs=0.06)
    assert 0 < b.integrity[0] <= 1.0


# ---------------------------------------------------------------------------------------------
# attractors and thresholds
# ---------------------------------------------------------------------------------------------
def test_attractor_unforced_is_static_equilibrium(rom):
    atts = dy.find_attractors(rom, 0.0, 0.0)
    assert len(atts) == 1 and atts[0].stable
    st = static_deflection(rom.device, "drive", method="single-mode",
                           rate_deg_s=rom.device.operation.rotation_rate_deg_s)
    assert atts[0].poincare[0] == pytest.approx(st.center_deflection, rel=1e-7)
    assert abs(atts[0].poincare[1]) < 1e-9
    assert dy.find_attractors(rom, 0.0, 0.0, damped=False) == []


def test_small_forcing_attractor_is_linear_response(rom):
    vac, sigma = 0.02, 300.0
    atts = dy.find_attractors(rom, vac, sigma, use_shooting=False, max_cycles=400)
    assert len(atts) == 1
    a = atts[0]
    # linear response amplitude of the drive, from the linearised matrices
    r = dy.forcing_model(rom, vac)
    m, _, k = r.linear_matrices(r.rate_hat)
    s0 = r.static_equilibrium_cached
    wc0 = float(r.gamma @ s0[: r.n_drive])
    om = dy.forcing_frequency(r, sigma)
    f = np.zeros(r.n_dof)
    f[0] = 2 * r.coefficients["beta_drive"] * r.drive_dc * vac * r.gamma[0] / (1 - wc0) ** 2
    h = np.linalg.solve(k - om**2 * m + 1j * om * (r.damping + r.rate_hat * r.gyroscopic), f)
    assert a.drive_dynamic_amplitude == pytest.approx(abs(h[0]) * r.gamma[0], rel=2e-3)
    assert np.all(np.abs(a.multipliers) < 1)


def test_threshold_bisection_brackets_outcomes(rom):
    """The threshold's two sides give the two outcomes with the reference integrator too.

    The start lies beyond the body-edge contact (w_c = 0.881 on the thesis device), between
    it and the saddle: the thesis' centre criterion (pull-in = the centre reaching the gap).
    """
    ic = (0.95, 0.0, 0.0008, 0.0)
    th = dy.threshold_velocity(rom, 0.3, 500.0, ic, (-0.3, 0.3), cycles=1200, tol=1e-4,
                               contact="centre")
    assert th.success
    assert {th.outcome_below, th.outcome_above} == {"attractor 0", "contact"}
    st = dy.forcing_model(rom, 0.3)
    om = dy.forcing_frequency(st, 500.0)
    for v, expect in ((th.bracket[0] - 2e-3, th.outcome_below),
                      (th.bracket[1] + 2e-3, th.outcome_above)):
        x0 = dy.state_from_body_center(st, (ic[0], v, ic[2], ic[3]))
        sol = solve_ivp(st.rhs, (0, 30 * 2 * math.pi / om), x0, args=(om,), method="DOP853",
                        rtol=1e-11, atol=1e-13,
                        events=st.contact_events(criterion="centre"))
        got = "contact" if any(len(t) for t in sol.t_events) else "attractor 0"
        assert got == expect


# ---------------------------------------------------------------------------------------------
# dynamic pull-in
# ---------------------------------------------------------------------------------------------
def test_dynamic_pull_in_parallel_plate_ratio(rom):
    r0 = rom.with_operation(rotation_rate=0.0)
    und = dy.dynamic_pull_in(r0, damped=False)
    assert und.success
    assert und.ratio == pytest.approx(math.sqrt(27 / 32), rel=1e-6)
    damped = dy.dynamic_pull_in(r0, damped=True)
    assert und.ratio < damped.ratio < 1.0  # damping raises the dynamic pull-in voltage
    sense = dy.dynamic_pull_in(r0, "sense", damped=False)
    assert sense.ratio == pytest.approx(math.sqrt(27 / 32), rel=1e-6)


# ---------------------------------------------------------------------------------------------
# checkpoints, interruption, bad input
# ---------------------------------------------------------------------------------------------
def test_basin_checkpoint_resume(rom, tmp_path):
    kw = dict(grid=(8, 6), cycles=4, wc_range=(-0.5, 0.95), wcdot_range=(-0.6, 0.6))
    full = dy.basin(rom, 0.3, 500.0, **kw)
    path = tmp_path / "basin.npz"

    def stop_after_3(done: int, total: int) -> None:
        if done == 3:
            raise KeyboardInterrupt

    part = dy.basin(rom, 0.3, 500.0, checkpoint=path, progress=stop_after_3, **kw)
    assert not part.success and part.rows_done == 3 and "interrupted" in part.message
    assert np.all(part.labels[3:] == dy.NOT_COMPUTED)
    assert path.exists()
    seen: list[int] = []
    resumed = dy.basin(rom, 0.3, 500.0, checkpoint=path, progress=lambda d, t: seen.append(d),
                       **kw)
    assert resumed.success and resumed.complete and "resumed 3 rows" in resumed.message
    assert seen == [4, 5, 6]  # only the missing rows were integrated
    assert np.array_equal(resumed.labels, full.labels)
    with pytest.raises(DeviceError, match="checkpoint"):
        dy.basin(rom, 0.3, 400.0, checkpoint=path, **kw)


@pytest.mark.parametrize("kwargs, match", [
    (dict(initial=(1.0, 0, 0, 0)), "must be < 1"),
    (dict(initial=(0.1, 0, 0)), "4 values"),
    (dict(vac=-1.0), "vac"),
    (dict(cycles=0), "cycles"),
    (dict(sigma_hz=float("nan")), "sigma_hz"),
])
def test_simulate_bad_input(rom, kwargs, match):
    args = dict(vac=0.3, sigma_hz=0.0, initial=None, cycles=2) | kwargs
    with pytest.raises(DeviceError, match=match):
        dy.simulate(rom, args.pop("vac"), args.pop("sigma_hz"), args.pop("initial"),
                    args.pop("cycles"), classify=False)


def test_basin_bad_window(rom):
    with pytest.raises(DeviceError, match="wc_range"):
        dy.basin(rom, 0.3, 0.0, grid=4, cycles=1, wc_range=(0.2, 1.2), wcdot_range=(-1, 1))


# ---------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------
def _cli(*args: str) -> dict:
    from beamgyro.cli import app

    res = CliRunner().invoke(app, list(args))
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def test_cli_json_shapes():
    d = _cli("simulate", "--vac", "0.3", "--sigma", "500", "--initial", "0.95,0.3,0.0008,0",
             "--cycles", "3", "--json")
    assert d["outcome"] == "contact" and d["pull_in_cycle"] == 1
    assert len(d["t"]) == len(d["drive"]) == len(d["sense"])
    s = _cli("separatrix", "--json", "--points", "50")
    assert s["saddle"][1] == 0 and s["center"][0] < s["saddle"][0] and s["max_velocity"] > 0
    assert len(s["curve"][0]) == 2
    p = _cli("dynamic-pull-in", "--undamped", "--json")
    assert p["ratio"] == pytest.approx(math.sqrt(27 / 32), rel=1e-4)  # Ω = 18°/s: negligible
    b = _cli("basin", "--vac", "0", "--undamped", "--grid", "5", "--cycles", "2", "--json")
    assert len(b["labels"]) == len(b["wcdot"]) == 5 and len(b["labels"][0]) == len(b["wc"])
    assert 0 < b["safe_fraction"] < 1


def test_cli_bad_input_is_one_line():
    from beamgyro.cli import app

    res = CliRunner().invoke(app, ["simulate", "--initial", "0.1,0.2", "--json"])
    assert res.exit_code == 2
    assert "initial" in res.output and "Traceback" not in res.output


@pytest.mark.slow
def test_bistable_threshold_agrees_with_solve_ivp(rom):
    """Both sides of a small/large-orbit boundary (V_AC = 0.52 V): reference integrator."""
    ic = (0.0286, 0.0, 0.0009, 0.0)
    th = dy.threshold_velocity(rom, 0.52, -132.0, ic, (0.4971, 0.7), step=0.005, tol=1e-4)
    assert th.success and {th.outcome_below, th.outcome_above} == {"attractor 0",
                                                                   "attractor 1"}
    atts = dy.find_attractors(rom, 0.52, -132.0)
    st = dy.forcing_model(rom, 0.52)
    om = dy.forcing_frequency(st, -132.0)
    period = 2 * math.pi / om
    for v, expect in ((th.bracket[0] - 3e-3, th.outcome_below),
                      (th.bracket[1] + 3e-3, th.outcome_above)):
        x0 = dy.state_from_body_center(st, (ic[0], v, ic[2], ic[3]))
        sol = solve_ivp(st.rhs, (0, 1200 * period), x0, args=(om,), method="DOP853",
                        rtol=1e-10, atol=1e-13, t_eval=[1200 * period])
        bc = dy.body_center(st, sol.y[:, -1])
        d = [np.linalg.norm(bc - a.poincare) for a in atts]
        assert f"attractor {int(np.argmin(d))}" == expect


@pytest.mark.parametrize("sigma", [-645.0, -301.0, -300.0, -245.0, -190.0, -135.0, -100.0, 0.0,
                                   101.0, 500.0])
def test_attractor_response_window_contains_the_default(sigma):
    """The shared response window contains periodic_orbits' default window for σ."""
    from beamgyro.dynamics.attractors import _response_window

    lo, hi = _response_window(sigma)
    assert lo <= min(sigma - 400.0, -400.0) and hi >= max(sigma + 400.0, 300.0)
    assert (lo - 100.0) % 200.0 == 0 or lo == -400.0
    assert (hi - 100.0) % 200.0 == 0 or hi == 300.0
    assert _response_window(-132.0) == _response_window(-190.0) == (-700.0, 300.0)
