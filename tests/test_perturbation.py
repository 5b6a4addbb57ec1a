"""Tests of the multiple-scales engine, the ROM slow flow and the frequency/force responses.

References are independent of the code under test: textbook results (Nayfeh & Mook,
*Nonlinear Oscillations*, §4.1: Duffing with quadratic and cubic terms), hand elimination of
inertial terms, the printed thesis formula 4.52, finite differences of the ROM's own
electrostatic force, the linear forced response of the ROM's linearisation, a periodic orbit of
the full ROM by time integration, and algebraic fold/cusp conditions of the normal form.
"""

from __future__ import annotations

import contextlib
import io
import math
from functools import lru_cache
from types import SimpleNamespace

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from beamgyro.device import Device, DeviceError
from beamgyro.perturbation import (
    MultipleScalesProblem,
    derive_multiple_scales,
    effective_nonlinearity,
    force_response,
    frequency_response,
    multivaluedness_onset,
    onset_of_multivaluedness,
    printed_effective_nonlinearity,
    slow_flow,
)
from beamgyro.rom.reduced import ReducedOrderModel


@lru_cache(maxsize=1)
def thesis_rom() -> ReducedOrderModel:
    return ReducedOrderModel.from_device(Device.thesis())


def _duffing():
    u, v, a = sp.symbols("u v a", real=True)
    w = sp.Symbol("omega", positive=True)
    a2, a3, mu, F, sig, eps, C, b1 = sp.symbols("alpha_2 alpha_3 mu F sigma epsilon C b_1",
                                                  real=True)
    res = a2 * u**2 + a3 * u**3 + eps**2 * mu * v - eps**3 * F * C
    prob = MultipleScalesProblem((u,), (v,), (a,), (res,), (0,), w, sig, eps, C)
    return prob, dict(u=u, v=v, a=a, w=w, a2=a2, a3=a3, mu=mu, F=F, sig=sig, eps=eps, b1=b1)


# -----------------------------------------------------------------------------------------
# the engine against textbook results
# -----------------------------------------------------------------------------------------
def test_duffing_backbone_and_second_order_solution_match_nayfeh_mook():
    prob, s = _duffing()
    r = derive_multiple_scales(prob)
    A, B, S = r.A[0], r.Abar[0], r.S
    w, a2, a3, mu, F = s["w"], s["a2"], s["a3"], s["mu"], s["F"]
    # N&M (4.1.18)-(4.1.28): 2iω(A' + μA/2) = (10α2²/(3ω²) − 3α3) A²Ā + ... with F cos Ωt
    expected = (-mu * A / 2 + sp.I * (3 * a3 / (2 * w) - 5 * a2**2 / (3 * w**3)) * A**2 * B
                - sp.I * F * S / (4 * w))
    assert sp.expand(r.complex_flow[0] - expected) == 0
    # second-order solution u2 = α2 (A² z²/3 − 2AĀ + Ā² z⁻²/3)/ω² (N&M 4.1.22)
    z = r.z
    u2 = a2 * (A**2 * z**2 / 3 - 2 * A * B + B**2 / z**2 / 3) / w**2
    assert sp.expand(r.second_order[0] - u2) == 0
    assert all(sp.expand(e) == 0 for e in r.order2_secular)


def test_duffing_amplitude_frequency_relation():
    """Steady states of the Cartesian flow satisfy σ = κ a² ± sqrt(F²/(4ω²a²) − μ²/4)."""
    prob, s = _duffing()
    r = derive_multiple_scales(prob)
    vals = {s["w"]: 1.3, s["a2"]: 0.4, s["a3"]: -0.7, s["mu"]: 0.02, s["F"]: 0.01}
    kappa = (9 * vals[s["a3"]] * 1.3**2 - 10 * 0.4**2) / (24 * 1.3**3)
    f = sp.lambdify((r.x[0], r.y[0], s["sig"]), [e.subs(vals) for e in r.cartesian])
    for amp, sign in ((0.05, 1), (0.1, -1), (0.2, 1)):
        root = 0.01**2 / (4 * 1.3**2 * amp**2) - 0.02**2 / 4
        sig = kappa * amp**2 + sign * math.sqrt(root)
        # phase from a' = 0 and a γ' = 0 (polar form of the same derivation is not used)
        def res(g, amp=amp, sig=sig):
            return float(np.linalg.norm(f(amp * math.cos(g), amp * math.sin(g), sig)))

        g0 = min(np.linspace(0, 2 * np.pi, 2001), key=res)
        best = minimize_scalar(res, bounds=(g0 - 0.01, g0 + 0.01), method="bounded",
                               options={"xatol": 1e-13})
        assert best.fun < 1e-7 * 0.01 / (2 * 1.3)


def test_inertial_terms_equal_hand_elimination():
    """ü(1 + b1 u) + ω²u = 0 has the same slow flow as ü + ω²u − b1ω²u² + b1²ω²u³ = 0."""
    u, v, a = sp.symbols("u v a", real=True)
    w = sp.Symbol("omega", positive=True)
    b1, sig, eps, mu = sp.symbols("b_1 sigma epsilon mu", real=True)
    inertial = MultipleScalesProblem((u,), (v,), (a,), (b1 * u * a + eps**2 * mu * v,), (0,),
                                     w, sig, eps)
    # divide by (1 + b1 u) and expand to cubic order (damping term to its order): by hand
    eliminated = MultipleScalesProblem(
        (u,), (v,), (a,), (-b1 * w**2 * u**2 + b1**2 * w**2 * u**3 + eps**2 * mu * v,), (0,),
        w, sig, eps)
    r1, r2 = derive_multiple_scales(inertial), derive_multiple_scales(eliminated)
    sub = {r2.A[0]: r1.A[0], r2.Abar[0]: r1.Abar[0]}
    assert sp.expand(r1.complex_flow[0] - r2.complex_flow[0].subs(sub)) == 0
    # backbone ω_NL = ω − b1² ω a²/24
    nu = sp.diff(r1.complex_flow[0], r1.A[0], 2, r1.Abar[0]) / 2
    assert sp.simplify(nu / (4 * sp.I) + b1**2 * w / 24) == 0


def test_coupled_oscillators_against_oscilate():
    """Independent symbolic cross-check with OSCILATE (PyPI), when importable."""
    MMS = pytest.importorskip("oscilate.MMS")
    t = sp.Symbol("t", real=True)
    q, p = sp.Function("q", real=True)(t), sp.Function("p", real=True)(t)
    wq = sp.Symbol("omega_q", positive=True)
    a2, a3, b1, c, d, g1, g2, F, e3, delta = sp.symbols("a2 a3 b1 c d g1 g2 F e3 delta",
                                                         real=True)
    eps = sp.Symbol("epsilon", positive=True)
    eqs = [q.diff(t, 2) + wq**2 * q + c * q.diff(t) + g1 * p.diff(t) + a2 * q**2 + a3 * q**3
           + b1 * q * q.diff(t, 2),
           p.diff(t, 2) + (wq + delta)**2 * p + d * p.diff(t) - g2 * q.diff(t) + e3 * p**3]
    with contextlib.redirect_stdout(io.StringIO()):
        dyn = MMS.Dynamical_system(t, [q, p], eqs, [wq, wq], F=F, fF=[1, 0])
        _, sub = MMS.scale_parameters([c, d, g1, g2, a2, a3, b1, e3, F, delta],
                                      [2, 2, 2, 2, 1, 2, 1, 2, 2, 2], eps)
        mms = MMS.Multiple_scales_oscillator(dyn, eps, 2, wq, sub, ratio_omega_osc=[1, 1])
        mms.apply_MMS(orders_polar=0)
    # ours
    u = sp.symbols("u0 u1", real=True)
    v = sp.symbols("v0 v1", real=True)
    ac = sp.symbols("acc0 acc1", real=True)
    sig, C = sp.symbols("sigma C", real=True)
    ours = derive_multiple_scales(MultipleScalesProblem(
        u, v, ac,
        (eps**2 * (c * v[0] + g1 * v[1]) + a2 * u[0]**2 + a3 * u[0]**3 + b1 * u[0] * ac[0]
         - eps**3 * F * C,
         eps**2 * (d * v[1] - g2 * v[0]) + e3 * u[1]**3),
        (0, delta), wq, sig, eps, C))
    num = {wq: 1.1, a2: 0.3, a3: -0.5, b1: 0.2, c: 0.01, d: 0.02, g1: 0.05, g2: 0.04, F: 0.02,
           e3: 0.3, delta: 0.01}
    point = {"a0": 0.3, "a1": 0.1, "b0": 0.4, "b1": -0.7, "sigma": 0.005}
    theirs = []
    for expr in (*mms.sol.fa, *mms.sol.fbeta):
        e = expr.subs(eps, 1)
        rep = {}
        for f in e.atoms(sp.Function):
            name = str(f.func)
            if name == "a_0":
                rep[f] = point["a0"]
            elif name == "a_1":
                rep[f] = point["a1"]
            elif name in ("\\beta_0", "beta_0"):
                rep[f] = point["b0"]
            elif name in ("\\beta_1", "beta_1"):
                rep[f] = point["b1"]
        e = e.subs(rep)
        e = e.subs({sy: num[k] for sy in e.free_symbols for k in num
                    if str(sy) in (f"\\tilde{{{k}}}", str(k))})
        e = e.subs({sy: point["sigma"] for sy in e.free_symbols if "sigma" in str(sy)})
        theirs.append(complex(e.subs(num)))
    mine = [complex(e.subs(num).subs({ours.amp[0]: point["a0"], ours.amp[1]: point["a1"],
                                       ours.phase[0]: point["b0"], ours.phase[1]: point["b1"],
                                       sig: point["sigma"]})) for e in ours.polar]
    # ours: (a0', a0γ0', a1', a1γ1'); OSCILATE: (a0', a1', a0β0', a1β1')
    np.testing.assert_allclose([mine[0], mine[2], mine[1], mine[3]], theirs, rtol=1e-10,
                               atol=1e-14)


# -----------------------------------------------------------------------------------------
# the ROM slow flow
# -----------------------------------------------------------------------------------------
def test_tau_matches_printed_4_52_and_rom_force_derivatives():
    rom = thesis_rom()
    tau = effective_nonlinearity(rom)
    assert tau < 0  # softening (thesis Fig. 4.1)
    assert printed_effective_nonlinearity(rom) == pytest.approx(tau, rel=1e-9)
    # Duffing formula with α2, α3 from finite differences of the ROM's electrostatic force
    s0 = rom.static_equilibrium_cached
    m = rom.mass[0, 0]

    def f(dq: float) -> float:
        return float(rom.electrostatic_force(s0 + np.array([dq, 0.0]), rom.drive_dc,
                                             rom.sense_dc)[0])

    h = 2e-3
    d2 = (-f(2 * h) + 16 * f(h) - 30 * f(0) + 16 * f(-h) - f(-2 * h)) / (12 * h * h)
    d3 = (f(2 * h) - 2 * f(h) + 2 * f(-h) - f(-2 * h)) / (2 * h**3)
    w2 = (rom.rate_stiffness()[0, 0] - rom.electrostatic_stiffness(s0, rom.drive_dc,
                                                                    rom.sense_dc)[0, 0]) / m
    alpha2, alpha3 = -d2 / (2 * m), -d3 / (6 * m)
    tau_ref = 3 * alpha3 / 8 - 5 * alpha2**2 / (12 * w2)
    assert tau == pytest.approx(tau_ref, rel=2e-4)
    gap = effective_nonlinearity(rom, "gap")
    assert gap == pytest.approx(tau / (rom.gamma[0] ** 2 * w2), rel=1e-6)


@pytest.mark.slow
def test_thesis_multiplied_form_gives_the_same_slow_flow():
    """Thesis route 4.1–4.7 (inertial terms) vs the Taylor-expanded force: same ODE.

    The multiplied form evaluates its inertial terms with the reference ω_q² instead of the
    oscillator's own W = ω_i² (an O(ε²) choice, as in the thesis' eq. 4.31), and its quadratic
    coefficient is a difference of elastic and inertial parts each ~K/k_s times the net, so ν_i
    differs by ~1.5 (K/k_s) |W/ω_q² − 1| (docs/errata_perturbation.md). For the drive
    (W = ω_q² up to O(Ω̂²)) the forms agree tightly; for the matched-frequency sense to 0.2 %.
    """
    rom = thesis_rom().with_operation(rotation_rate=0.0)
    a, b = slow_flow(rom), slow_flow(rom, form="multiplied")
    assert b.tau() == pytest.approx(a.tau(), rel=1e-8)
    rom = thesis_rom().with_operation(rotation_rate="1800 deg/s")
    a, b = slow_flow(rom), slow_flow(rom, form="multiplied")
    for k in ("lambda", "kappa", "force"):
        np.testing.assert_allclose(b.normal_form()[k], a.normal_form()[k], rtol=1e-8,
                                   atol=1e-15)
    na, nb = a.normal_form()["nu"], b.normal_form()["nu"]
    assert nb[0] == pytest.approx(na[0], rel=1e-5)
    assert nb[1] == pytest.approx(na[1], rel=5e-3)
    u = np.array([0.02, 0.05, 1e-4, -2e-4])
    np.testing.assert_allclose(b.cartesian(u, -30.0), a.cartesian(u, -30.0), rtol=1e-5,
                               atol=1e-12)


def test_small_vac_equals_linear_forced_response():
    """At small V_AC the slow-flow amplitudes equal |X| of (K − Ω²M + iΩ(C + Ω̂G)) X = F."""
    rom = thesis_rom().with_operation(rotation_rate="1800 deg/s", drive_ac=1e-3)
    sf = slow_flow(rom)
    s0 = rom.static_equilibrium_cached
    m, g, k = rom.linear_matrices(rom.rate_hat)
    fw = (rom.electrostatic_force(s0, rom.drive_dc + 1e-3, rom.sense_dc)
          - rom.electrostatic_force(s0, rom.drive_dc - 1e-3, rom.sense_dc)) / 2
    fq = rom.effective_frequencies_hz()[0]
    for sigma in (-80.0, -25.0, 0.0, 30.0, 90.0):
        w = rom.groups.nondim_from_hz(fq + sigma)
        X = np.linalg.solve(k - w**2 * m + 1j * w * (rom.damping + rom.rate_hat * g), fw)
        (st,) = sf.steady_states(sigma)
        amp = sf.amplitudes(st.u[None])
        assert amp["drive_dynamic_amplitude"][0] == pytest.approx(abs(X[0]) * rom.gamma[0],
                                                                  rel=3e-3)
        assert amp["sense_dynamic_amplitude"][0] == pytest.approx(abs(X[1]) * rom.chi[0],
                                                                  rel=5e-3)


def _periodic_orbit(rom, sigma_hz, x0):
    """Periodic steady state of the full ROM: Newton on the period map (time integration)."""
    fq = rom.effective_frequencies_hz()[0]
    we = rom.groups.nondim_from_hz(fq + sigma_hz)
    T = 2 * math.pi / we

    def flow(x):
        return solve_ivp(rom.rhs, (0, T), x, args=(we,), method="DOP853", rtol=1e-11,
                         atol=1e-14).y[:, -1]

    x = np.array(x0, float)
    for _ in range(8):
        fx = flow(x) - x
        J = np.empty((4, 4))
        for c in range(4):
            dx = 1e-7 * max(1e-3, abs(x[c]))
            xp = x.copy()
            xp[c] += dx
            J[:, c] = (flow(xp) - xp - fx) / dx
        step = np.linalg.solve(J, -fx)
        x = x + step
        if np.max(np.abs(step)) < 1e-12:
            break
    sol = solve_ivp(rom.rhs, (0, T), x, args=(we,), method="DOP853", rtol=1e-11, atol=1e-14,
                    dense_output=True)
    y = sol.sol(np.linspace(0, T, 2001))
    return rom.gamma[0] * y[0], rom.chi[0] * y[1]


@pytest.mark.parametrize("sigma", [-20.0, 30.0])
def test_small_vac_agrees_with_time_integration_of_the_rom(sigma):
    rom = thesis_rom().with_operation(drive_ac=0.02)
    sf = slow_flow(rom)
    (st,) = sf.steady_states(sigma)
    amp = sf.amplitudes(st.u[None])
    # start the integration from the rest position (static equilibrium): Newton converges
    s0 = rom.static_equilibrium_cached
    wc, vc = _periodic_orbit(rom, sigma, [s0[0], s0[1], 0.0, 0.0])
    assert amp["drive_amplitude"][0] == pytest.approx(wc.max(), rel=5e-3)
    assert amp["drive_dynamic_amplitude"][0] == pytest.approx((wc.max() - wc.min()) / 2,
                                                              rel=5e-3)
    assert amp["sense_dynamic_amplitude"][0] == pytest.approx((vc.max() - vc.min()) / 2,
                                                              rel=5e-3)


# -----------------------------------------------------------------------------------------
# continuation of the slow flow: folds, all branches
# -----------------------------------------------------------------------------------------
def _duffing_folds(nf, hz):
    """Fold σ [Hz] of ρ(h² + (σ − δ − Kρ)²) = 4|F|² from the quartic (no continuation)."""
    h = -nf["lambda"][0].real
    delta = nf["lambda"][0].imag
    K = (nf["nu"][0] / 4).imag
    F2 = abs(nf["force"][0]) ** 2 * 4
    # h²ρ⁴ − F2 ρ³ + F2²/(4K²) = 0 with y = F2/(2Kρ²), σ = δ + Kρ + y
    roots = np.roots([h**2, -F2, 0.0, 0.0, F2**2 / (4 * K**2)])
    out = []
    for r in roots:
        if abs(r.imag) < 1e-9 * abs(r) and r.real > 0:
            rho = r.real
            out.append((delta + K * rho + F2 / (2 * K * rho**2)) * hz)
    return sorted(out)


def test_slow_flow_folds_located_to_1e6():
    rom = thesis_rom().with_operation(rotation_rate=0.0, drive_ac=0.7)
    res = frequency_response(rom)
    assert res.success
    ref = _duffing_folds(slow_flow(rom).normal_form(), rom.groups.hz_from_nondim(1.0))
    got = sorted(f.parameter for f in res.folds)
    assert len(got) == len(ref) == 2
    for g, r in zip(got, ref, strict=True):
        assert g == pytest.approx(r, rel=1e-6)
    # stability changes exactly at the folds: the middle branch is unstable
    b = res.branches[0]
    mid = (b.parameter > got[0] + 1) & (b.parameter < got[1] - 1)
    assert not np.all(b.stable[mid])
    assert np.any(b.stable[mid])


def test_force_fold_is_a_frequency_fold_and_matches_polynomial():
    rom = thesis_rom()
    fr = force_response(rom, -147.0)
    volts = sorted(f.parameter for f in fr.folds)
    assert len(volts) == 2
    from beamgyro.perturbation.response import _fold_voltages

    np.testing.assert_allclose(volts, _fold_voltages(slow_flow(rom), -147.0), rtol=1e-7)
    res = frequency_response(rom, vac=volts[1], sigma_hz=(-250.0, 50.0))
    assert min(abs(f.parameter + 147.0) for f in res.folds) < 1e-4


def test_disconnected_pieces_in_the_window_are_all_traced():
    """At 1.2 V the upper branch leaves σ ∈ [−200, 100] Hz: two pieces, both found."""
    rom = thesis_rom()
    res = frequency_response(rom, vac=1.2, sigma_hz=(-200.0, 100.0))
    assert len(res.branches) == 2
    sf = slow_flow(rom, vac=1.2)
    states = sf.steady_states(-150.0)
    assert len(states) == 3
    for st in states:
        amp = sf.amplitudes(st.u[None])["drive_amplitude"][0]
        hits = []
        for b in res.branches:
            for j in range(len(b.parameter) - 1):
                p0, p1 = b.parameter[j], b.parameter[j + 1]
                if (p0 + 150.0) * (p1 + 150.0) <= 0:
                    t = (-150.0 - p0) / (p1 - p0)
                    hits.append(b.drive_amplitude[j] + t * (b.drive_amplitude[j + 1]
                                                            - b.drive_amplitude[j]))
        assert min(abs(h - amp) for h in hits) < 2e-3
    # stabilities from the continuation agree with the eigenvalues at the steady states
    assert sorted(st.stable for st in states) == [False, True, True]


def test_onset_is_the_duffing_cusp_without_rotation_and_brackets_folds():
    rom = thesis_rom().with_operation(rotation_rate=0.0)
    nf = slow_flow(rom).normal_form(1.0)
    h = -nf["lambda"][0].real
    K = abs((nf["nu"][0] / 4).imag)
    v_ref = math.sqrt(8 * h**3 / (3 * math.sqrt(3) * K)) / (2 * abs(nf["force"][0]))
    assert onset_of_multivaluedness(rom) == pytest.approx(v_ref, rel=1e-6)
    with_rate = multivaluedness_onset(thesis_rom())
    assert with_rate.success
    v = with_rate.vac_v
    assert len(frequency_response(thesis_rom(), vac=0.99 * v).folds) == 0
    assert len(frequency_response(thesis_rom(), vac=1.01 * v).folds) == 2


# -----------------------------------------------------------------------------------------
# API behaviour
# -----------------------------------------------------------------------------------------
def test_result_shape_and_amplitude_convention():
    rom = thesis_rom()
    res = frequency_response(rom, vac=0.3)
    d = res.to_dict()
    assert d["kind"] == "frequency-response" and d["method"] == "perturbation"
    b = res.branches[0]
    assert set(d["branches"][0]) >= {"sigma_hz", "drive_amplitude", "sense_amplitude",
                                     "stable", "drive_dynamic_amplitude",
                                     "sense_dynamic_amplitude"}
    # max includes the static deflection; dynamic amplitude is smaller
    static_w = rom.gamma[0] * rom.static_equilibrium_cached[0]
    assert np.all(b.drive_amplitude > b.drive_dynamic_amplitude + 0.9 * static_w)
    assert np.all(np.diff(b.parameter) > 0)  # single-valued at 0.3 V
    fr = force_response(rom, -147.0, vac_max=1.0)
    assert fr.to_dict()["branches"][0].keys() >= {"vac_v"}
    assert fr.branches[0].parameter[0] == pytest.approx(0.0)
    assert fr.branches[0].drive_dynamic_amplitude[0] == pytest.approx(0.0, abs=1e-12)


def test_interrupt_returns_partial_result():
    calls = []

    def stop(i, p, u):
        calls.append(i)
        if len(calls) > 10:
            raise KeyboardInterrupt

    res = frequency_response(thesis_rom(), vac=0.7, progress=stop)
    assert not res.success and res.message == "interrupted"
    assert 5 <= res.n_points <= 12


def test_bad_input_raises_device_error():
    rom = thesis_rom()
    with pytest.raises(DeviceError, match="sigma_hz"):
        frequency_response(rom, sigma_hz=(10.0, -10.0))
    with pytest.raises(DeviceError, match="vac"):
        frequency_response(rom, vac=-1.0)
    with pytest.raises(DeviceError, match="bogus"):
        frequency_response(rom, bogus=1)
    with pytest.raises(DeviceError, match="method"):
        frequency_response(rom, method="magic")
    with pytest.raises(DeviceError, match="vac_max"):
        force_response(rom, -100.0, vac_max=-1.0)
    fake = SimpleNamespace(n_drive=2, n_sense=1, drive_ac=0.3)
    with pytest.raises(DeviceError, match="n_modes"):
        slow_flow(fake)


def _strip_seconds(d):
    if isinstance(d, dict):
        return {k: _strip_seconds(v) for k, v in d.items() if k != "seconds"}
    if isinstance(d, list):
        return [_strip_seconds(v) for v in d]
    return d


def test_options_object_and_keywords_give_the_same_response():
    """PerturbationOptions is the options convention; keywords still work and override it."""
    import dataclasses

    from beamgyro.perturbation import PerturbationOptions

    rom = thesis_rom()
    opts = PerturbationOptions(scan_points=31, samples=32)
    assert opts.form == "taylor" and PerturbationOptions().scan_points == 61
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.tol = 1e-3  # type: ignore[misc]
    by_object = frequency_response(rom, vac=0.6, options=opts).to_dict()
    by_keywords = frequency_response(rom, vac=0.6, scan_points=31, samples=32).to_dict()
    overridden = frequency_response(rom, vac=0.6, options=PerturbationOptions(scan_points=7),
                                    scan_points=31, samples=32).to_dict()
    assert _strip_seconds(by_object) == _strip_seconds(by_keywords) == _strip_seconds(overridden)
    default = frequency_response(rom, vac=0.6, options=PerturbationOptions()).to_dict()
    assert _strip_seconds(default) == _strip_seconds(frequency_response(rom, vac=0.6).to_dict())
    f1 = force_response(rom, -100.0, vac_max=1.0, options=PerturbationOptions(scan_points=21))
    f2 = force_response(rom, -100.0, vac_max=1.0, scan_points=21)
    assert _strip_seconds(f1.to_dict()) == _strip_seconds(f2.to_dict())
    with pytest.raises(DeviceError, match="bogus"):
        frequency_response(rom, options=opts, bogus=1)
    with pytest.raises(DeviceError, match="PerturbationOptions"):
        frequency_response(rom, options={"scan_points": 31})
    with pytest.raises(DeviceError, match="PerturbationOptions"):
        frequency_response(rom, method="shooting", options=opts)
