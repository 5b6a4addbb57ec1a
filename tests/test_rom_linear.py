"""The one linearised forced response (beamgyro.rom.linear) against independent references:
the 1-DOF closed form, a long time integration of the linear ODE settling to its periodic
state, the ROM's own Jacobian, and the agreement of every analysis that uses it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from beamgyro.device import Device
from beamgyro.rom.build import rom_at
from beamgyro.rom.linear import (
    LinearPlant,
    ac_force,
    forced_response,
    harmonic_response,
    rom_matrices,
    state_space,
    steady_state,
)


def _system(seed: int = 3, n: int = 3) -> tuple[np.ndarray, ...]:
    """A damped gyroscopic system with lightly coupled, well-damped modes (Q ≈ 5)."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n))
    m = np.eye(n) + 0.1 * (a @ a.T)
    b = rng.normal(size=(n, n))
    k = np.diag(np.arange(1.0, n + 1.0) ** 2) + 0.1 * (b @ b.T)
    g = rng.normal(size=(n, n))
    c = 0.2 * m + 0.02 * k + 0.05 * (g - g.T)  # not symmetric: a gyroscopic part
    f = rng.normal(size=n)
    return m, c, k, f


@pytest.mark.parametrize("omega", [0.3, 1.0, 1.7, 4.0])
def test_one_dof_closed_form(omega):
    m, c, k, f = 2.0, 0.3, 5.0, 0.7
    x = harmonic_response(np.array([[m]]), np.array([[c]]), np.array([[k]]), omega,
                          np.array([f]))
    assert abs(x[0]) == pytest.approx(f / math.hypot(k - m * omega**2, c * omega), rel=1e-14)
    # the displacement lags the force by atan2(cω, k − mω²)
    assert -np.angle(x[0]) == pytest.approx(math.atan2(c * omega, k - m * omega**2), rel=1e-13)


def test_settled_time_integration_of_the_linear_ode():
    m, c, k, f = _system()
    omega = 1.3
    a, b = state_space(m, c, k, f)
    period = 2.0 * math.pi / omega
    periods = 80
    sol = solve_ivp(lambda t, x: a @ x + b * math.cos(omega * t), (0.0, periods * period),
                    np.zeros(2 * m.shape[0]), method="DOP853", rtol=1e-12, atol=1e-14,
                    dense_output=True)
    # the first harmonic over the last period (trapezoid on a periodic grid: spectral)
    t = (periods - 1) * period + np.arange(256) * period / 256
    s = sol.sol(t)[: m.shape[0]]
    measured = 2.0 * (s * np.exp(-1j * omega * t)).mean(axis=1)
    x = harmonic_response(m, c, k, omega, f)
    assert np.max(np.abs(measured - x)) < 1e-9 * np.max(np.abs(x))
    # and the settled state at phase 0 is steady_state's
    assert np.allclose(sol.sol(periods * period), steady_state(x, omega), rtol=0, atol=1e-9)


def test_state_space_holds_the_steady_response():
    m, c, k, f = _system(5)
    omega = 0.8
    x = harmonic_response(m, c, k, omega, f)
    a, b = state_space(m, c, k, f)
    # d/dt of (Re X e^{iωt}, Re iωX e^{iωt}) at t = 0 is (Re iωX, Re −ω²X)
    lhs = a @ steady_state(x, omega) + b
    assert np.allclose(lhs, np.concatenate([(1j * omega * x).real, (-omega**2 * x).real]),
                       rtol=1e-12, atol=1e-14)


def test_receptance_left_side_and_frequency_batches():
    m, c, k, f = _system(7)
    readout = np.array([0.3, -1.0, 0.5])
    omegas = np.array([0.4, 1.1, 2.5])
    h = harmonic_response(m, c, k, 1.1)
    assert np.allclose(h @ (k - 1.21 * m + 1.1j * c), np.eye(3), atol=1e-13)
    left = harmonic_response(m, c, k, 1.1, readout, side="left")
    # reciprocity: (χᵀ Z⁻¹) g = χᵀ (Z⁻¹ g) for any force g
    g = np.array([1.0, 2.0, -0.5])
    assert left @ g == pytest.approx(readout @ harmonic_response(m, c, k, 1.1, g), rel=1e-13)
    batch = harmonic_response(m, c, k, omegas, f)
    for i, w in enumerate(omegas):
        assert np.allclose(batch[i], harmonic_response(m, c, k, w, f), rtol=1e-14)
    with pytest.raises(ValueError, match="side"):
        harmonic_response(m, c, k, 1.0, f, side="top")


def test_rom_linearisation_is_the_jacobian_of_the_rom():
    rom = rom_at(Device.thesis().with_operation(rotation_rate="300 deg/s"), n_modes=2)
    n = rom.n_dof
    m, ceff, kt = rom_matrices(rom)
    x0 = np.concatenate([rom.static_equilibrium_cached, np.zeros(n)])
    rom0 = rom.with_operation(check=False, drive_ac=0.0)
    jac = rom0.jacobian(0.0, x0, 1.0)
    assert np.allclose(jac[n:, :n], -np.linalg.solve(m, kt), rtol=1e-10, atol=1e-12)
    assert np.allclose(jac[n:, n:], -np.linalg.solve(m, ceff), rtol=1e-10, atol=1e-12)
    # the first-harmonic force: the exact central difference of f_el (quadratic in V) in V_w
    s0 = rom.static_equilibrium_cached
    dv = 1e-3
    fd = (rom.electrostatic_force(s0, rom.drive_dc + dv, rom.sense_dc)
          - rom.electrostatic_force(s0, rom.drive_dc - dv, rom.sense_dc)) / (2 * dv)
    assert np.allclose(ac_force(rom), fd, rtol=1e-9, atol=1e-15)


def test_every_analysis_reads_the_one_response():
    from beamgyro.gyro.plant import gyro_plant
    from beamgyro.noise import LinearGyroscope, linear_steady_orbit
    from beamgyro.shooting import linear_orbit

    rom = rom_at(Device.thesis())
    sigma, vac = 40.0, 0.5
    om = rom.groups.nondim_from_hz(rom.effective_frequencies_hz()[0] + sigma)
    x = forced_response(rom, om, vac)
    x0, s0, amp = linear_orbit(rom, sigma, vac)
    assert np.allclose(amp, x, rtol=1e-14)
    assert np.allclose(linear_steady_orbit(rom, sigma, vac).state, x0, rtol=1e-13)
    # at zero rate the drive rows alone: the noise analysis and the closed-loop plant
    lg = LinearGyroscope.from_rom(rom, vac)
    plant = gyro_plant(rom)
    assert isinstance(lg, LinearPlant) and isinstance(plant, LinearPlant)
    assert np.allclose(plant.drive_response(om) * vac, lg.drive_response(om), rtol=1e-13)
    assert np.allclose(plant.sense_transfer(om), lg.sense_transfer(om), rtol=1e-13)
    assert plant.impedance(om, 0.0) == pytest.approx(lg.dynamic_stiffness(om), rel=1e-15)
    # one drive and one sense mode, no coupling at zero rate: the drive row is the 1-DOF form
    nd = rom.n_drive
    mq, cq, kq = plant.mass[0, 0], plant.damping[0, 0], plant.stiffness[0, 0]
    assert abs(lg.drive_response(om)[0]) == pytest.approx(
        abs(lg.drive_force[0]) / math.hypot(kq - mq * om**2, cq * om), rel=1e-13)
    assert nd == 1
