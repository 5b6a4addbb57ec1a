r"""Slow flow (modulation equations) of the single-mode ROM near primary resonance (thesis ch. 4).

Equations
---------
Per axis i (0 = drive q, 1 = sense p, one mode each) the ROM row is (:mod:`beamgyro.rom.reduced`)

.. math::
    m_i \ddot s_i + c_i \dot s_i + \hat\Omega g_i \dot s_j + k_i s_i + k_{ij} s_j
    = f_{\mathrm{rate},i} + \beta_i V_i(t)^2 \gamma_i / (1 - \gamma_i s_i)^2,

with V_0(t) = V_DC + V_AC cos Ω_e t, V_1 = V_v, and γ_i the body-centre factor (γ, χ). It is
written about the static equilibrium, s_i = s̄_i + u_i, in one of two equivalent forms:

``"taylor"`` (default)
    the exact electrostatic force expanded symbolically to cubic order in u (and to all orders
    in V_AC); the AC force brings direct forcing and parametric terms (V_AC u cos Ω_e t), the
    latter of fourth order under the scaling below and so dropped by the expansion;
``"multiplied"``
    the thesis' route (eqs. 4.1–4.7): the row multiplied through by (1 − γ s)² / (1 − γ s̄)², an
    exact polynomial with inertial nonlinearities u ü, u² ü (and damping/Coriolis ones of
    fourth order). Both forms are the same ODE, so the slow flows agree (tests check it).

Scaling (thesis §4.2): u = ε u₁ + ε² u₂ + ε³ u₃, damping c, rate Ω̂, cross stiffness k_ij and
V_AC at third order (ε², ε², ε², ε³ in the equation), Ω_e = ω_q + ε² σ (eq. 4.28) and
ω_p = ω_q + ε² δ (eq. 4.29), with ω_q the effective drive frequency at zero rate
(``rom.effective_frequencies_hz()[0]``). We use for each oscillator its exact linear frequency
at the operating rate, ω_i = sqrt(W_i), W_i = (k_i − ∂f_el/∂s)/m_i, and δ_i = ω_i − ω_q; at zero
rate δ_0 = 0 and δ_1 = f_p − f_q of ``effective_frequencies_hz``, at nonzero rate they carry
the O(Ω̂²) centrifugal shift, which the thesis drops.

The derivation (:mod:`beamgyro.perturbation.mms`) gives the complex modulation equations
A_i' = f_i(A, Ā), the second-order solution u_i2 (eqs. 4.22–4.23), the Cartesian slow flow
(4.46–4.50, A_i = ½(x_i − i y_i) e^{iσT₂}) and its Jacobian (4.51), and the polar form
(4.33–4.36) with one phase per oscillator, u_i1 = a_i cos(Ω_e t − γ_i); the thesis' phases are
η₁ = γ_0 and η₂ = γ_0 − γ_1 (eqs. 4.37–4.38). Everything is symbolic in the ROM's coefficient
symbols, derived once per process (``functools.lru_cache``) and compiled with
:func:`sympy.lambdify`.

Normal form
-----------
For this ROM every f_i has the form λ_i A_i + ν_i A_i² Ā_i + κ_ij A_j + F_i e^{iσT₂} (checked
symbolically). With X_i = x_i − i y_i the steady states satisfy
(λ_i − iσ + ν_i abs(X_i)²/4) X_i + κ_ij X_j + 2F_i = 0, which :meth:`SlowFlow.steady_states`
reduces to one real polynomial in ρ_p = abs(X_p)² (degree 9; a cubic in ρ_q without rotation) to
find *all* steady states at a given σ and V_AC.

Effective nonlinearity
----------------------
τ (eq. 4.52) is the coefficient of the drive backbone ω_NL = ω_q + τ a_q² / ω_q, with a_q the
first-order amplitude of the ROM's modal coordinate q (nondimensional time t̂ = t/κ). τ < 0 is
softening. It depends on the normalisation of the mode; ``normalization="gap"`` gives the
invariant κ_gap = τ / (γ² ω_q²), ω_NL / ω_q = 1 + κ_gap (a_w)², a_w the amplitude of the body
centre w_c in gap fractions.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from beamgyro.device import DeviceError
from beamgyro.numerics.newton import NewtonOptions, newton_solve

if TYPE_CHECKING:  # pragma: no cover

    pass

__all__ = ["SlowFlow", "SteadyState", "slow_flow"]

from beamgyro._core.result import Result
from beamgyro.perturbation.derivation import (
    _AXES,
    Form,
    RomSlowFlowDerivation,
    _compiled,
    derive_rom_slow_flow,
)


# -------------------------------------------------------------------------------------------
# numeric slow flow of one ROM
# -------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False, repr=False)
class SteadyState(Result):
    """One steady state of the slow flow: Cartesian state u = (x_q, y_q, x_p, y_p).

    Attributes
    ----------
    u : ndarray
        The (4,) state.
    stable : bool
        All eigenvalues of the slow-flow Jacobian in the left half-plane.
    eigenvalues : ndarray
        Those eigenvalues.
    """

    u: np.ndarray
    stable: bool
    eigenvalues: np.ndarray


def _rom_parameters(rom: Any) -> tuple[dict[str, float], dict[str, float]]:
    """Numeric values of the derivation's parameters, and derived frequencies (nondim)."""
    if getattr(rom, "n_drive", 1) != 1 or getattr(rom, "n_sense", 1) != 1:
        raise DeviceError(
            f"n_modes = ({rom.n_drive}, {rom.n_sense}): the multiple-scales analysis (thesis "
            "chapter 4) is single-mode; build the ROM with n_modes=1")
    s0 = np.asarray(rom.static_equilibrium_cached, dtype=float)
    M, C, G = rom.mass, rom.damping, rom.gyroscopic
    K = rom.rate_stiffness()
    gam = (float(rom.gamma[0]), float(rom.chi[0]))
    V0 = (float(rom.drive_dc), float(rom.sense_dc))
    beta = (float(rom.coefficients["beta_drive"]), float(rom.coefficients["beta_sense"]))
    ks = rom.electrostatic_stiffness(s0, rom.drive_dc, rom.sense_dc)
    fel = rom.electrostatic_force(s0, rom.drive_dc, rom.sense_dc)
    _, _, k_eff0 = rom.linear_matrices(0.0)
    omega_ref = math.sqrt(k_eff0[0, 0] / M[0, 0])
    vals: dict[str, float] = {"Om": float(rom.rate_hat), "omega": omega_ref}
    W = []
    for i, ax in enumerate(_AXES):
        j = 1 - i
        m = float(M[i, i])
        Wi = (K[i, i] - ks[i, i]) / m
        if not Wi > 0:
            raise DeviceError("operation: the static equilibrium is unstable (no oscillation)")
        W.append(Wi)
        vals |= {
            f"m_{ax}": m, f"c_{ax}": float(C[i, i]), f"g_{ax}": float(G[i, j]),
            f"kc_{ax}": float(K[i, j]), f"k_{ax}": float(K[i, i]), f"beta_{ax}": beta[i],
            f"gam_{ax}": gam[i], f"s_{ax}": float(s0[i]), f"V0_{ax}": V0[i],
            f"P_{ax}": float(fel[i]),
            f"delta_{ax}": math.sqrt(Wi) - omega_ref,
        }
    return vals, {"omega_ref": omega_ref, "W_q": W[0], "W_p": W[1]}


class SlowFlow:
    """Numeric slow flow of one ROM (Cartesian eqs. 4.46–4.50, Jacobian 4.51, steady states).

    Build with :func:`slow_flow`. The state is u = (x_q, y_q, x_p, y_p) in the ROM's modal
    coordinates (q, p); σ in Hz from the effective drive frequency; slow time is nondimensional
    (t̂ = t/κ). ``vac`` [V] is the default AC amplitude of the methods (each accepts ``vac=``).

    Attributes
    ----------
    rom : the ReducedOrderModel.
    form : derivation form ("taylor" or "multiplied").
    vac : default V_AC [V].
    values : numeric parameter values (name -> float).
    omega_ref : ω_q (nondim); ``frequency_hz`` the same in Hz.
    detuning_hz : (δ_q, δ_p) [Hz] of the oscillators from ω_q.

    Parameters
    ----------
    rom : ReducedOrderModel
        A model with one mode per axis.
    vac : float, optional
        Default V_AC [V] (None -> ``rom.drive_ac``).
    form : {"taylor", "multiplied"}, optional
        Derivation form.
    """

    def __init__(self, rom: Any, vac: float | None = None, form: Form = "taylor") -> None:
        self.rom = rom
        self.form = form
        self.vac = float(rom.drive_ac if vac is None else vac)
        if not math.isfinite(self.vac) or self.vac < 0:
            raise DeviceError(f"vac = {vac!r}: must be a finite number >= 0 (volts)")
        self._fn = _compiled(form)
        self.values, info = _rom_parameters(rom)
        pv = tuple(self.values[name] for name in self._fn.params)
        self._pvec = (*self._fn.coef(*pv)[:-1], self.values["omega"], self.values["delta_q"],
                      self.values["delta_p"])
        self.omega_ref = info["omega_ref"]
        g = rom.groups
        self._hz = g.hz_from_nondim(1.0)
        self._nd = g.nondim_from_hz(1.0)
        self.frequency_hz = self.omega_ref * self._hz
        self.detuning_hz = (self.values["delta_q"] * self._hz, self.values["delta_p"] * self._hz)
        self.static = (self.values["s_q"], self.values["s_p"])
        self._nf1 = self.normal_form(1.0)
        self.gamma = (self.values["gam_q"], self.values["gam_p"])

    @functools.cached_property
    def derivation(self) -> RomSlowFlowDerivation:
        """The symbolic derivation (derived on first access: numeric work does not need it)."""
        return derive_rom_slow_flow(self.form)

    # -- conversions ------------------------------------------------------------------------
    def sigma_nondim(self, sigma_hz: float) -> float:
        """σ̂ (nondimensional) from σ [Hz]."""
        return sigma_hz * self._nd

    # -- flow -------------------------------------------------------------------------------
    def _args(self, u: np.ndarray, sigma_hz: float, vac: float | None) -> tuple:
        v = self.vac if vac is None else vac
        return (*(float(x) for x in u), sigma_hz * self._nd, float(v), *self._pvec)

    def cartesian(self, u: np.ndarray, sigma_hz: float, vac: float | None = None) -> np.ndarray:
        """(x_q', y_q', x_p', y_p') of the Cartesian slow flow (eqs. 4.46–4.50)."""
        return np.array(self._fn.flow(*self._args(u, sigma_hz, vac)))

    def jacobian(self, u: np.ndarray, sigma_hz: float, vac: float | None = None) -> np.ndarray:
        """∂(slow flow)/∂u (4 × 4, eq. 4.51); eigenvalues decide stability."""
        return np.array(self._fn.jac(*self._args(u, sigma_hz, vac)))

    def d_sigma_hz(self, u: np.ndarray, sigma_hz: float, vac: float | None = None) -> np.ndarray:
        """∂(slow flow)/∂σ per Hz of σ."""
        return np.array(self._fn.d_sigma(*self._args(u, sigma_hz, vac))) * self._nd

    def d_vac(self, u: np.ndarray, sigma_hz: float, vac: float | None = None) -> np.ndarray:
        """∂(slow flow)/∂V_AC per volt."""
        return np.array(self._fn.d_vac(*self._args(u, sigma_hz, vac)))

    def polar(self, a: np.ndarray, gamma: np.ndarray, sigma_hz: float,
              vac: float | None = None) -> np.ndarray:
        """Polar slow flow (a_q', a_q γ_q', a_p', a_p γ_p') with u_i1 = a_i cos(Ω_e t − γ_i).

        The thesis' phases (eqs. 4.37–4.38) are η₁ = γ_q and η₂ = γ_q − γ_p.
        """
        d = self.derivation
        sub = {s: v for s, v in zip(d.flow_params, self._pvec, strict=True)}
        sub |= {d.sigma: self.sigma_nondim(sigma_hz), d.vac: self.vac if vac is None else vac}
        sub |= {d.mms.amp[0]: a[0], d.mms.amp[1]: a[1], d.mms.phase[0]: gamma[0],
                d.mms.phase[1]: gamma[1]}
        return np.array([float(e.subs(sub)) for e in d.mms.polar])

    # -- normal form and steady states --------------------------------------------------------
    def normal_form(self, vac: float | None = None) -> dict[str, np.ndarray]:
        """Complex λ_i, ν_i, κ_ij, F_i of A_i' = λ A_i + ν A_i² Ā_i + κ A_j + F e^{iσT₂}."""
        v = self.vac if vac is None else vac
        vals = np.array(self._fn.normal(float(v), *self._pvec), dtype=complex)
        vals = vals.reshape(2, 4)
        return {"lambda": vals[:, 0], "nu": vals[:, 1], "kappa": vals[:, 2], "force": vals[:, 3]}

    def steady_polynomial(self, sigma_hz: float, vac: float | None = None,
                          scale: float | None = None) -> dict[str, Any]:
        """The steady-state condition at σ as a real polynomial in r = ρ/scale.

        Returns a dict with ``Q`` (numpy Polynomial), ``rhs`` (steady states are the positive
        roots of Q(r) = rhs), ``rhs_per_volt2`` (rhs = rhs_per_volt2 · V_AC²), ``scale``,
        ``variable`` ("rho_p" = abs(X_p)² when the drive couples into the sense, Ω ≠ 0, else
        "rho_q" = abs(X_q)² with X_p = 0), ``state`` (r -> Cartesian u at this V_AC) and
        ``rho_q`` (r -> abs(X_q)², independent of V_AC).
        """
        nf = self._nf1
        v = self.vac if vac is None else float(vac)
        s = self.sigma_nondim(sigma_hz)
        lam, nu, kap, F1 = nf["lambda"], nf["nu"], nf["kappa"], nf["force"]
        h = max(abs(lam[0].real), 1e-300)
        rho_lin = max(4 * abs(F1[0]) ** 2 * max(v, 1e-300) ** 2 / h**2, 1e-300)
        coupled = abs(kap[1]) > 0.0
        conv = np.convolve
        if not coupled:
            sc = rho_lin if scale is None else scale
            Q = conv([0.0, 1.0], _abs2c(np.array([lam[0] - 1j * s, nu[0] * sc / 4])))
            per_v2 = 4 * abs(F1[0]) ** 2 / sc

            def state(r: float) -> np.ndarray:
                Xq = -2 * F1[0] * v / (lam[0] - 1j * s + nu[0] * r * sc / 4)
                return np.array([Xq.real, -Xq.imag, 0.0, 0.0])

            def rho_q_of(r: float) -> float:
                return r * sc
        else:
            k2 = abs(kap[1]) ** 2
            if scale is None:
                sc = k2 * rho_lin / max(abs(lam[1] - 1j * s) ** 2, abs(lam[1].real) ** 2,
                                        1e-300)
            else:
                sc = scale
            Dp = np.array([lam[1] - 1j * s, nu[1] * sc / 4])
            rho_q = conv([0.0, 1.0], _abs2c(Dp)) * (sc / k2)        # real, degree 3
            Dq = rho_q * (nu[0] / 4)
            Dq[0] += lam[0] - 1j * s
            prod = conv(Dq, Dp)
            prod[0] -= kap[0] * kap[1]
            Q = conv([0.0, 1.0], _abs2c(prod))
            per_v2 = 4 * abs(F1[0]) ** 2 * k2 / sc

            def state(r: float) -> np.ndarray:
                rho_p = r * sc
                dp = lam[1] - 1j * s + nu[1] * rho_p / 4
                rq = rho_p * abs(dp) ** 2 / k2
                dq = lam[0] - 1j * s + nu[0] * rq / 4
                Xq = -2 * F1[0] * v / (dq - kap[0] * kap[1] / dp)
                Xp = -kap[1] * Xq / dp
                return np.array([Xq.real, -Xq.imag, Xp.real, -Xp.imag])

            def rho_q_of(r: float) -> float:
                return float(np.polynomial.polynomial.polyval(r, rho_q))
        return {"Q": np.polynomial.Polynomial(np.real(Q)), "rhs": per_v2 * v**2,
                "rhs_per_volt2": per_v2, "scale": sc,
                "variable": "rho_p" if coupled else "rho_q", "state": state,
                "rho_q": rho_q_of}

    def steady_candidates(self, sigma_hz: float, vac: float | None = None) -> list[np.ndarray]:
        """Unpolished steady states u at σ [Hz], V_AC [V] (positive roots of the polynomial)."""
        v = self.vac if vac is None else float(vac)
        if v == 0.0:
            return [np.zeros(4)]
        sp_ = self.steady_polynomial(sigma_hz, v)
        coef = sp_["Q"].coef.copy()
        coef[0] -= sp_["rhs"]
        return [sp_["state"](r) for r in _positive_roots(coef)]

    def steady_states(self, sigma_hz: float, vac: float | None = None,
                      polish: bool = True) -> list[SteadyState]:
        """All steady states at σ [Hz] and V_AC [V] (roots of the normal-form polynomial).

        Each root is polished by Newton on the Cartesian flow and classified by the
        eigenvalues of the Jacobian. Sorted by increasing drive amplitude.
        """
        v = self.vac if vac is None else float(vac)
        out: list[SteadyState] = []
        cand = self.steady_candidates(sigma_hz, v)
        for u in cand:
            if polish and v != 0.0:
                u = self._newton(u, sigma_hz, v)
                if u is None:
                    continue
            if any(np.allclose(u, o.u, rtol=1e-7, atol=1e-14) for o in out):
                continue
            ev = np.linalg.eigvals(self.jacobian(u, sigma_hz, v))
            out.append(SteadyState(u, bool(np.all(ev.real < 0)), ev))
        out.sort(key=lambda st: float(np.hypot(st.u[0], st.u[1])))
        return out

    def _newton(self, u: np.ndarray, sigma_hz: float, vac: float | None,
                iters: int = 12) -> np.ndarray | None:
        u = np.array(u, dtype=float)
        scale = max(float(np.max(np.abs(u))), 1e-300)
        # the one dense Newton: full steps, max|Δu| <= 1e-13 max|u₀|
        res = newton_solve(lambda x: self.cartesian(x, sigma_hz, vac),
                           lambda x: self.jacobian(x, sigma_hz, vac), u,
                           NewtonOptions(max_iter=iters, max_step=math.inf, backtrack="none",
                                         step_atol=1e-13 * scale))
        u = res.x
        if res.success:
            return u
        f = self.cartesian(u, sigma_hz, vac)
        jscale = float(np.max(np.abs(self.jacobian(u, sigma_hz, vac)))) * scale
        return u if float(np.max(np.abs(f))) <= 1e-9 * jscale else None

    # -- reconstruction of the second-order solution (eqs. 4.39–4.40) ----------------------
    def reconstruct(self, u: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centre deflections (w_c, v_c) [gap] at phases φ = Ω_e t for steady states u.

        ``u`` is (..., 4); returns arrays of shape (..., len(phi)) including the static part:
        w_c = γ (q̄ + q_d), q_d = x cos φ + y sin φ + u₂ (second order).
        """
        u = np.asarray(u, dtype=float)
        ph = np.asarray(phi, dtype=float)
        cols = [u[..., k, None] for k in range(4)]
        r = self._fn.recon(ph, *cols, *self._pvec)
        wq = self.gamma[0] * (self.static[0] + np.asarray(r[0]) + 0 * ph)
        wp = self.gamma[1] * (self.static[1] + np.asarray(r[3]) + 0 * ph)
        return wq, wp

    def amplitudes(self, u: np.ndarray, samples: int = 48) -> dict[str, np.ndarray]:
        """Response amplitudes of steady states u (n, 4) per the :mod:`beamgyro.rom.response` rule.

        drive_amplitude = max over a period of w_c (static + dynamic), sense likewise;
        ``*_dynamic_amplitude`` = (max − min)/2. Extremes are found on ``samples`` phases and
        refined by Newton on du/dφ = 0 (the reconstructed solution is a trigonometric
        polynomial of degree 2).
        """
        u = np.atleast_2d(np.asarray(u, dtype=float))
        phi = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
        cols = [u[:, k, None] for k in range(4)]
        r = [np.broadcast_to(np.asarray(x, dtype=float), (u.shape[0], samples))
             for x in self._fn.recon(phi[None, :], *cols, *self._pvec)]
        out: dict[str, np.ndarray] = {}
        for i, name in enumerate(("drive", "sense")):
            vals = r[3 * i]
            ext = []
            for pick in (np.argmax, np.argmin):
                k = pick(vals, axis=1)
                p = phi[k].copy()
                for _ in range(4):
                    rr = self._fn.recon(p, *[c[:, 0] for c in cols], *self._pvec)
                    den = np.asarray(rr[3 * i + 2], dtype=float) + 0 * p
                    num = np.asarray(rr[3 * i + 1], dtype=float) + 0 * p
                    step = np.where(np.abs(den) > 0, num / np.where(den == 0, 1, den), 0.0)
                    p = p - np.clip(step, -0.2, 0.2)
                rr = self._fn.recon(p, *[c[:, 0] for c in cols], *self._pvec)
                refined = np.asarray(rr[3 * i], dtype=float) + 0 * p
                grid = vals[np.arange(len(k)), k]
                ext.append(np.maximum(refined, grid) if pick is np.argmax
                           else np.minimum(refined, grid))
            hi, lo = ext
            g, s = self.gamma[i], self.static[i]
            out[f"{name}_amplitude"] = g * (s + hi)
            out[f"{name}_dynamic_amplitude"] = 0.5 * g * (hi - lo)
        return out

    # -- effective nonlinearity --------------------------------------------------------------
    def tau(self) -> float:
        """Effective nonlinearity τ (eq. 4.52), modal normalisation (module docstring)."""
        return float(np.real(self._fn.tau(*self._pvec)))


def _abs2c(c: np.ndarray) -> np.ndarray:
    """Coefficients of |p(r)|² for real r (p given by complex coefficients, low first)."""
    return np.convolve(c, np.conj(c)).real


def _positive_roots(coef_in: np.ndarray) -> list[float]:
    coef = np.trim_zeros(np.asarray(coef_in, dtype=float), "b")
    if coef.size < 2:
        return []
    c = coef / np.max(np.abs(coef))
    roots = np.polynomial.polynomial.polyroots(c)
    out = []
    for r in roots:
        if r.real > 0 and abs(r.imag) <= 1e-6 * max(abs(r), 1e-12):
            out.append(float(r.real))
    if out or not (c[0] < 0 < c[-1]):
        return sorted(out)
    # Q(r) − rhs goes from −rhs < 0 at r = 0 to +∞: there is a positive root, but
    # coefficients spanning many decades (a weak coupling: tiny ζ_k with a frequency mismatch)
    # make the companion matrix of polyroots lose it; the balanced companion matrix of
    # np.roots keeps it. Used only when polyroots found none (roots checked by residual).
    for r in np.roots(c[::-1]):
        x = float(r.real)
        if not (x > 0 and abs(r.imag) <= 1e-6 * max(abs(r), 1e-12)):
            continue
        terms = c * x ** np.arange(c.size)
        if abs(terms.sum()) <= 1e-9 * np.abs(terms).sum() and x not in out:
            out.append(x)
    return sorted(out)


def slow_flow(rom: Any, vac: float | None = None, form: Form = "taylor") -> SlowFlow:
    """The numeric slow flow of a single-mode ROM (polar, Cartesian, Jacobian, steady states).

    Parameters
    ----------
    rom : ReducedOrderModel
        A model with one mode per axis (operating point: DC voltages, rate, Q).
    vac : float, optional
        Default AC amplitude V_AC [V] (None -> ``rom.drive_ac``).
    form : {"taylor", "multiplied"}, optional
        The exact force expanded to cubic order, or thesis eqs. 4.1-4.7.

    Returns
    -------
    SlowFlow
        The slow flow (its methods give the steady states, the Jacobian and the amplitudes).
    """
    return SlowFlow(rom, vac, form)


