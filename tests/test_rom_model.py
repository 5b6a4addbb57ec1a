"""Verification of :class:`beamgyro.rom.reduced.ReducedOrderModel` (numeric single-mode ROM).

References used here are independent of the module under test:

* the exact DC-loaded eigenproblem :func:`beamgyro.natural_frequencies` (the ROM uses the
  unloaded exact mode as its assumed mode, so at 0 V it must be exact and under DC it is a
  Rayleigh-Ritz upper bound);
* the single-mode statics of :mod:`beamgyro.statics` (another code path for the same model);
* closed forms of the modal coefficients written in this file from the kinetic energy of the
  beam and of a rigid body with small rotations (derivation in
  :func:`_closed_form_coefficients`), with the nondimensional groups computed here from the
  device's SI fields and the modal integrals from our own Gauss-Legendre quadrature;
* finite differences (Jacobian) and the analytic dynamic pull-in of a lumped parallel-plate
  actuator (contact events).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from beamgyro import Device, natural_frequencies, static_deflection
from beamgyro.rom.reduced import ReducedOrderModel

RTOL_COEFF = 1e-9  # modal coefficients: quadrature (ours 400 nodes vs the module's 200)


# ---------------------------------------------------------------------------------------------
# independent references
# ---------------------------------------------------------------------------------------------
def _groups(dev: Device) -> dict[str, float]:
    """Nondimensional groups computed here from the SI fields (thesis eqs. 2.64-2.66).

    κ² = m L⁴/EI_w, α = b²/(12L²), Δ = a/b, M̂ = M/(mL), ê = e/L, Ĵ = J/(mL³), r = g_v/g_w,
    β = εAL³/(2 EI_w g³).
    """
    L, a, b = dev.beam.length, dev.beam.width, dev.beam.thickness
    rho, E = dev.material.density, dev.material.youngs_modulus
    m = rho * a * b
    ei_w = E * a * b**3 / 12.0
    body = dev.body
    lx, ly, lz = body.length, body.width, body.thickness
    mass = body.mass if body.mass is not None else rho * lx * ly * lz
    if body.model == "rigid-body":
        # box about its centroid; ξ along x, η along y, ζ along z
        j_xi, j_eta, j_zeta = (mass * (ly**2 + lz**2) / 12, mass * (lx**2 + lz**2) / 12,
                               mass * (lx**2 + ly**2) / 12)
    else:
        j_xi = j_eta = j_zeta = 0.0
    ecc = 0.0 if body.model == "tip-point-mass" else lx / 2
    el = dev.electrodes
    area = el.length * el.width
    return {
        "kappa": math.sqrt(m * L**4 / ei_w),
        "alpha": b**2 / (12 * L**2),
        "delta": a / b,
        "M": mass / (m * L),
        "e": ecc / L,
        "J_xi": j_xi / (m * L**3),
        "J_eta": j_eta / (m * L**3),
        "J_zeta": j_zeta / (m * L**3),
        "r": el.sense_gap / el.drive_gap,
        "beta_w": el.permittivity * area * L**3 / (2 * ei_w * el.drive_gap**3),
        "beta_v": el.permittivity * area * L**3 / (2 * ei_w * el.sense_gap**3),
    }


def _integrals(psi, phi, n: int = 400) -> dict[str, float]:
    """Modal integrals of the (normalised) shapes by our own Gauss-Legendre rule on [0, 1]."""
    xg, wg = np.polynomial.legendre.leggauss(n)
    x, w = 0.5 * (xg + 1), 0.5 * wg

    def integ(f):
        return float(np.sum(w * f))

    return {
        "Gamma": integ(psi(x) ** 2), "Gammap": integ(psi(x, 1) ** 2),
        "Gammapp": integ(psi(x, 2) ** 2),
        "Lambda": integ(phi(x) ** 2), "Lambdap": integ(phi(x, 1) ** 2),
        "Lambdapp": integ(phi(x, 2) ** 2),
        "Pi": integ(psi(x) * phi(x)),
        "psi1": float(psi(1.0)), "dpsi1": float(psi(1.0, 1)),
        "phi1": float(phi(1.0)), "dphi1": float(phi(1.0, 1)),
    }


def _closed_form_coefficients(rom: ReducedOrderModel) -> dict[str, float]:
    """Single-mode coefficients from the energies (thesis 2.75-2.81 as corrected, ÷ Δ).

    Derivation (w = g_w q ψ, v = g_v p φ, Ω about the beam axis x, energies ÷ EI_w g_w²/L³,
    p equation further ÷ r²). Beam centroid r = (x, v, w): |ṙ + Ω×r|² with Ω×r = Ω(0, −w, v)
    gives the kinetic terms ½(ẇ² + v̇²) + Ω(vẇ − wv̇) + ½Ω²(w² + v²). Small 3-2-1 rotation
    (v' about z, then −w' about y'): body-axis angular velocity
    ω = (Ω(1 − (w'² + v'²)/2) + w'v̇', −Ωv' − ẇ', −Ωw' + v̇'), so
    ½ω·Jω ⊃ ½J_η ẇ'² + ½J_ζ v̇'² + Ω[J_η v'ẇ' + (J_ξ − J_ζ) w'v̇'] + ½Ω²[(J_ζ − J_ξ)w'² +
    (J_η − J_ξ)v'²]. The symmetric part of the Ω-bilinear term is a total derivative; its
    skew part c Ω (v'ẇ' − w'v̇') with c = (J_η + J_ζ − J_ξ)/2 puts +2cΩ v̇' in the w equation.
    The body CM moves with w_c = w + e w', v_c = v + e v' (γ, χ). Beam sections carry
    J_Bη = α, J_Bζ = αΔ², J_Bξ = α(1 + Δ²) (per mL³ after scaling), so they add nothing to G.
    """
    g = _groups(rom.device)
    qi = _integrals(rom.drive_shapes[0], rom.sense_shapes[0])
    al, de, M, e = g["alpha"], g["delta"], g["M"], g["e"]
    jx, je, jz = g["J_xi"], g["J_eta"], g["J_zeta"]
    gam = qi["psi1"] + e * qi["dpsi1"]
    chi = qi["phi1"] + e * qi["dphi1"]
    coupling = 2 * qi["Pi"] + 2 * M * gam * chi + (je + jz - jx) * qi["dpsi1"] * qi["dphi1"]
    return {
        "gamma": gam, "chi": chi,
        "m_q": qi["Gamma"] + al * qi["Gammap"] + M * gam**2 + je * qi["dpsi1"] ** 2,
        "m_p": qi["Lambda"] + al * de**2 * qi["Lambdap"] + M * chi**2 + jz * qi["dphi1"] ** 2,
        "g": coupling,
        "k_q": qi["Gammapp"],
        "k_p": de**2 * qi["Lambdapp"],
        "N_q": qi["Gamma"] - al * qi["Gammap"] + M * gam**2 - (jx - jz) * qi["dpsi1"] ** 2,
        "N_p": qi["Lambda"] - al * de**2 * qi["Lambdap"] + M * chi**2
        - (jx - je) * qi["dphi1"] ** 2,
        "r": g["r"],
    }


def _with_body(model: str, **body) -> Device:
    ref = Device.thesis()
    data = ref.body.model_dump() | {"model": model} | body
    return ref.model_copy(update={"body": data})


def _hz(dev: Device, omega_hat: float) -> float:
    return omega_hat / (2 * math.pi * _groups(dev)["kappa"])


@pytest.fixture(scope="module")
def thesis_rom() -> ReducedOrderModel:
    return ReducedOrderModel.from_device(Device.thesis())


# ---------------------------------------------------------------------------------------------
# linearisation vs the exact DC-loaded eigenproblem
# ---------------------------------------------------------------------------------------------
# Single-mode (Rayleigh-Ritz with the unloaded exact mode) error of the loaded frequency: it is
# O(V⁴) (mode-shape change and single-mode static deflection are both O(V²)); observed on the
# thesis device 3.5e-10 (3 V), 6.3e-8 (10.731 V), 3.1e-6 (25 V), i.e. the bounds leave >= x3.
SINGLE_MODE_BOUND = {0.0: 1e-9, 3.0: 1e-8, 10.731: 1e-6, 25.0: 1e-5}


@pytest.mark.parametrize("dc", sorted(SINGLE_MODE_BOUND))
def test_linearisation_matches_exact_loaded_frequencies(dc):
    dev = Device.thesis().with_operation(drive_dc=dc, sense_dc=dc, rotation_rate=0.0)
    rom = ReducedOrderModel.from_device(dev)
    f_rom = rom.effective_frequencies_hz()
    m, gyro, k = rom.linear_matrices(0.0)
    for i, axis in enumerate(("drive", "sense")):
        exact = natural_frequencies(dev, axis, 1, dc).frequencies_hz[0]
        # the linear matrices give the same frequency as effective_frequencies_hz
        assert _hz(dev, math.sqrt(k[i, i] / m[i, i])) == pytest.approx(f_rom[i], rel=1e-12)
        rel = (f_rom[i] - exact) / exact
        assert abs(rel) < SINGLE_MODE_BOUND[dc], (axis, dc, rel)
        if dc > 0:
            # Rayleigh quotient: the one-term Ritz frequency bounds the exact one from above
            # (and the single-mode statics, being stiffer, soften less)
            assert f_rom[i] >= exact * (1 - 1e-13), (axis, dc, rel)


@pytest.mark.parametrize("dc", [0.0, 10.731, 25.0])
def test_linearisation_matches_closed_form_single_mode(dc):
    """ω̂² = (K − k_e)/m with k_e = 2βV²γ²/(1 − w_c)³ and w_c from the single-mode statics."""
    dev = Device.thesis().with_operation(drive_dc=dc, sense_dc=dc, rotation_rate=0.0)
    rom = ReducedOrderModel.from_device(dev)
    cf, g = _closed_form_coefficients(rom), _groups(dev)
    f_q, f_p = rom.effective_frequencies_hz()
    for axis, k, m, fac, beta, f in (
        ("drive", cf["k_q"], cf["m_q"], cf["gamma"], g["beta_w"], f_q),
        ("sense", cf["k_p"], cf["m_p"], cf["chi"], g["beta_v"], f_p),
    ):
        wc = static_deflection(dev, axis, dc, method="single-mode").center_deflection
        k_e = 2 * beta * dc**2 * fac**2 / (1 - wc) ** 3
        assert f == pytest.approx(_hz(dev, math.sqrt((k - k_e) / m)), rel=1e-10), axis


# ---------------------------------------------------------------------------------------------
# statics
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("dc, rate_deg_s", [(3.0, 18.0), (10.731, 18.0), (25.0, 0.0),
                                            (35.0, 0.0), (20.0, 1.8e5), (20.0, 1.8e6)])
def test_static_equilibrium_matches_single_mode_statics(dc, rate_deg_s):
    dev = Device.thesis().with_operation(drive_dc=dc, sense_dc=0.8 * dc,
                                         rotation_rate=f"{rate_deg_s} deg/s")
    rom = ReducedOrderModel.from_device(dev)
    s0 = rom.static_equilibrium()
    wc, vc = rom.center_deflections(s0)
    ref_w = static_deflection(dev, "drive", dc, rate_deg_s, method="single-mode")
    ref_v = static_deflection(dev, "sense", 0.8 * dc, rate_deg_s, method="single-mode")
    assert wc == pytest.approx(ref_w.center_deflection, rel=1e-9, abs=1e-12)
    assert vc == pytest.approx(ref_v.center_deflection, rel=1e-9, abs=1e-12)
    # w_c = γ q with γ = ψ(1) + ê ψ'(1) of our own evaluation
    cf = _closed_form_coefficients(rom)
    assert wc == pytest.approx(cf["gamma"] * s0[0], rel=1e-12)
    assert vc == pytest.approx(cf["chi"] * s0[1], rel=1e-12)
    # the equilibrium is a rest point of the equations of motion (no AC)
    rest = rom.with_operation(drive_ac=0.0).rhs(0.0, np.concatenate([s0, 0 * s0]))
    assert np.max(np.abs(rest)) < 1e-11


def test_static_equilibrium_beyond_single_mode_pull_in_raises(thesis_rom):
    from beamgyro import DeviceError

    rom = thesis_rom.with_operation(check=False, drive_dc=40.9)  # exact 40.765, ROM 40.767 V
    with pytest.raises(DeviceError, match="no stable static equilibrium"):
        rom.static_equilibrium()


# ---------------------------------------------------------------------------------------------
# rhs / jacobian
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def dynamic_rom(thesis_rom) -> ReducedOrderModel:
    return thesis_rom.with_operation(drive_ac=1.2, rotation_rate="5000 deg/s",
                                     quality_factor_drive=50.0, quality_factor_sense=80.0)


@settings(max_examples=30, deadline=None)
@given(
    wc=st.floats(-0.5, 0.6), vc=st.floats(-0.5, 0.6),
    u=st.tuples(st.floats(-2, 2), st.floats(-2, 2)),
    t=st.floats(0.0, 50.0), omega_e=st.floats(0.0, 3.0),
)
def test_jacobian_is_derivative_of_rhs(dynamic_rom, wc, vc, u, t, omega_e):
    rom = dynamic_rom
    x = np.array([wc / rom.gamma[0], vc / rom.chi[0], u[0], u[1]])
    jac = rom.jacobian(t, x, omega_e)
    fd = np.zeros_like(jac)
    for j in range(x.size):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        fd[:, j] = (rom.rhs(t, xp, omega_e) - rom.rhs(t, xm, omega_e)) / (2 * h)
    scale = np.max(np.abs(jac))
    assert np.max(np.abs(jac - fd)) <= 1e-6 * scale
    # structure: ds/dt = u
    assert np.array_equal(rom.rhs(t, x, omega_e)[:2], x[2:])


# ---------------------------------------------------------------------------------------------
# modal coefficients vs closed forms (rigid body and its point-mass reductions)
# ---------------------------------------------------------------------------------------------
BODIES = {
    "rigid-body": _with_body("rigid-body"),
    "eccentric-point-mass": _with_body("eccentric-point-mass"),
    "tip-point-mass": _with_body("tip-point-mass"),
    "rigid-body, gap ratio 1.5": Device.thesis().model_copy(update={
        "electrodes": Device.thesis().electrodes.model_dump() | {"sense_gap": 3e-6}}),
}


@pytest.mark.parametrize("name", list(BODIES))
def test_coefficients_match_closed_forms(name):
    dev = BODIES[name].with_operation(drive_dc=0.0, sense_dc=0.0, rotation_rate=0.0)
    rom = ReducedOrderModel.from_device(dev)
    cf = _closed_form_coefficients(rom)
    r = cf["r"]
    approx = pytest.approx

    assert rom.mass[0, 0] == approx(cf["m_q"], rel=RTOL_COEFF)
    assert rom.mass[1, 1] == approx(cf["m_p"], rel=RTOL_COEFF)
    assert rom.stiffness[0, 0] == approx(cf["k_q"], rel=RTOL_COEFF)
    assert rom.stiffness[1, 1] == approx(cf["k_p"], rel=RTOL_COEFF)
    # gap scaling: the q row carries r, the p row 1/r (so G_qp G_pq = −g², skew if r = 1)
    assert rom.gyroscopic[0, 1] == approx(r * cf["g"], rel=RTOL_COEFF)
    assert rom.gyroscopic[1, 0] == approx(-cf["g"] / r, rel=RTOL_COEFF)
    assert rom.gamma[0] == approx(cf["gamma"], rel=1e-12)
    assert rom.chi[0] == approx(cf["chi"], rel=1e-12)
    # centrifugal softening: K + K_Ω(Ω̂ e_x) = K − Ω̂² N
    n_mat = rom.stiffness - rom.rate_stiffness((1.0, 0.0, 0.0))
    assert n_mat[0, 0] == approx(cf["N_q"], rel=RTOL_COEFF)
    assert n_mat[1, 1] == approx(cf["N_p"], rel=RTOL_COEFF)
    # no coupling left in M, K, N; no diagonal gyroscopic terms
    for mat in (rom.mass, rom.stiffness, n_mat):
        assert abs(mat[0, 1]) + abs(mat[1, 0]) < 1e-12 * abs(mat[0, 0])
    assert abs(rom.gyroscopic[0, 0]) + abs(rom.gyroscopic[1, 1]) < 1e-12 * abs(cf["g"])
    if "point" in name:
        # point masses: only translation of the CM, G = 2Π + 2M̂γχ
        assert rom.gyroscopic[0, 1] == approx(
            r * (2 * _integrals(rom.drive_shapes[0], rom.sense_shapes[0])["Pi"]
                 + 2 * _groups(dev)["M"] * cf["gamma"] * cf["chi"]), rel=RTOL_COEFF)
    if name == "tip-point-mass":
        assert rom.gamma[0] == approx(float(rom.drive_shapes[0](1.0)), rel=1e-14)


@pytest.mark.parametrize("name", list(BODIES))
def test_closed_form_mass_is_rayleigh_quotient_of_exact_mode(name):
    """At 0 V the unloaded exact mode is an eigenfunction, so Γ''/m_q is its ω̂² exactly.

    This checks the closed-form mass (incl. the J_ηη ψ'(1)² and αΓ' terms) independently of
    the ROM, against the boundary-value eigenproblem.
    """
    dev = BODIES[name].with_operation(drive_dc=0.0, sense_dc=0.0, rotation_rate=0.0)
    rom = ReducedOrderModel.from_device(dev)
    cf = _closed_form_coefficients(rom)
    for axis, k, m in (("drive", cf["k_q"], cf["m_q"]), ("sense", cf["k_p"], cf["m_p"])):
        exact = natural_frequencies(dev, axis, 1, 0.0).frequencies_hz[0]
        assert _hz(dev, math.sqrt(k / m)) == pytest.approx(exact, rel=1e-9), axis


def test_body_inertia_enters_only_the_rigid_body_model():
    roms = {n: ReducedOrderModel.from_device(BODIES[n]) for n in
            ("rigid-body", "eccentric-point-mass", "tip-point-mass")}
    # rotary inertia of the body makes the rigid body heavier than its eccentric point mass
    assert roms["rigid-body"].mass[0, 0] > roms["eccentric-point-mass"].mass[0, 0]
    # and the eccentric mass moves more (γ > ψ(1)) than the tip mass
    assert roms["eccentric-point-mass"].gamma[0] > roms["tip-point-mass"].gamma[0]


# ---------------------------------------------------------------------------------------------
# contact events: dynamic pull-in of a DC step
# ---------------------------------------------------------------------------------------------
def _step_response(rom: ReducedOrderModel, fraction: float):
    """Undamped response from rest to a drive DC step of ``fraction`` × the ROM's V_P.

    The single-mode ROM is a lumped parallel plate in w_c: (K/γ²) w_c = βV²/(1 − w_c)², with
    static pull-in V_P² = 4K/(27βγ²). Undamped from rest, energy gives the turning point
    ½ k w² = βV² w/(1 − w), i.e. w(1 − w) = (32/27) f²/4 with f = V/V_P: it exists only for
    f ≤ √(27/32) ≈ 0.9186 (dynamic pull-in); beyond it the body runs into the electrode.
    A non-terminal event on ẇ_c = 0 (from above) records the turning point.
    """
    g = _groups(rom.device)
    k_lumped = rom.stiffness[0, 0] / rom.gamma[0] ** 2
    v_p = math.sqrt(4 * k_lumped / (27 * g["beta_w"]))
    run = rom.with_operation(check=False, drive_dc=fraction * v_p, sense_dc=0.0,
                             drive_ac=0.0, rotation_rate=0.0,
                             quality_factor_drive=1e12, quality_factor_sense=1e12)

    def turning(t, x):
        return float(run.gamma @ x[2:3])

    turning.direction = -1
    period = 2 * math.pi / rom.natural_omega[0]
    sol = solve_ivp(run.rhs, (0.0, 4 * period), np.zeros(4), method="DOP853",
                    events=[*run.contact_events(), turning], rtol=1e-10, atol=1e-12)
    return sol, run


def test_dc_step_above_dynamic_pull_in_ends_in_drive_contact(thesis_rom):
    """f = 0.93 > 0.9186: the drive contact event must end the run (an outcome, status 1).

    Accepts a contact threshold anywhere between the physical contact of the structure's tip
    (:func:`beamgyro.contact_limit`, w_c ≈ 0.88 here) and w_c = 1.
    """
    from beamgyro import contact_limit

    sol, run = _step_response(thesis_rom, 0.93)
    assert sol.status == 1, sol.message  # terminated by an event, no solver failure
    assert sol.t_events[0].size == 1 and sol.t_events[1].size == 0
    assert sol.t_events[2].size == 0  # never turned back
    wc, vc = run.center_deflections(sol.y_events[0][0][:2])
    assert contact_limit(run.device, "drive").center_deflection - 1e-9 <= wc <= 1.0 + 1e-9
    assert abs(vc) < 1e-12


def test_dc_step_below_dynamic_pull_in_turns_back_at_the_energy_bound(thesis_rom):
    f = 0.91
    sol, run = _step_response(thesis_rom, f)
    assert sol.status == 0 and sol.t_events[0].size == 0 and sol.t_events[1].size == 0
    w_turn = (1 - math.sqrt(1 - 32 * f**2 / 27)) / 2
    peaks = [run.center_deflections(y[:2])[0] for y in sol.y_events[2]]
    assert len(peaks) >= 3  # undamped: it keeps oscillating
    assert np.allclose(peaks, w_turn, rtol=1e-6)
    w_static = run.center_deflections(run.static_equilibrium())[0]
    assert w_static < w_turn < 1.0
