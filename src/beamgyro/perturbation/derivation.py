"""Symbolic derivation of the ROM slow flow (multiple scales, thesis §4.2) and its compiled,
disk-cached numeric functions.

:func:`derive_rom_slow_flow` runs the multiple-scales engine (:mod:`.mms`) on the single-mode
ROM rows written about the static equilibrium; :func:`_compiled` lambdifies the result once per
process and stores the generated code in :mod:`beamgyro._core.codecache`, keyed by the hash of this
module and :mod:`.mms`, so a new process neither derives nor imports sympy. The equations,
scaling and normal form are described in :mod:`beamgyro.perturbation.modulation`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from beamgyro._core import codecache
from beamgyro.device import DeviceError

if TYPE_CHECKING:  # pragma: no cover
    import sympy as sp

    from beamgyro.perturbation.mms import MultipleScalesProblem, MultipleScalesResult

__all__ = ["RomSlowFlowDerivation", "derive_rom_slow_flow"]

Form = Literal["taylor", "multiplied"]

_AXES = ("q", "p")
#: per-axis coefficient names (symbol ``{name}_{axis}``)
_AXIS_PARAMS = ("m", "c", "g", "kc", "k", "beta", "gam", "s", "V0", "P", "delta")
_GLOBAL_PARAMS = ("Om", "omega")


def _sym(name: str) -> sp.Symbol:
    import sympy as sp

    return sp.Symbol(name, real=True)


@dataclass(frozen=True, eq=False)
class RomSlowFlowDerivation:
    """Symbolic slow flow of the two-oscillator ROM (see the module docstring).

    Attributes
    ----------
    form : "taylor" or "multiplied".
    mms : the multiple-scales result (complex, Cartesian, polar flows, second-order solution).
    params : ordered ROM parameter symbols (per axis, then Ω̂ and ω).
    coefficients : expansion coefficient symbols ``K_*`` -> expressions of ``params``.
    flow_params : symbols of the flows: ``(*coefficients, ω, δ_q, δ_p)``.
    sigma, vac : σ and V_AC symbols.
    state : (x_q, y_q, x_p, y_p).
    jacobian : ∂f/∂state (4 × 4, eq. 4.51).
    d_sigma, d_vac : ∂f/∂σ and ∂f/∂V_AC.
    normal_form : per oscillator {"lambda", "nu", "kappa", "force"} (complex expressions).
    tau : effective nonlinearity τ (eq. 4.52) as an expression of ``params``.
    phi : the phase symbol φ = Ω_e t of ``second_order`` (real u_i2 at a steady state).
    second_order : the second-order solutions u_i2 (in φ).
    equations : the residuals N_i of the two-oscillator problem the expansion starts from.
    """

    form: str
    mms: MultipleScalesResult
    params: tuple[sp.Symbol, ...]
    flow_params: tuple[sp.Symbol, ...]
    coefficients: dict[sp.Symbol, sp.Expr]
    sigma: sp.Symbol
    vac: sp.Symbol
    state: tuple[sp.Symbol, ...]
    jacobian: sp.Matrix
    d_sigma: tuple[sp.Expr, ...]
    d_vac: tuple[sp.Expr, ...]
    normal_form: tuple[dict[str, sp.Expr], ...]
    tau: sp.Expr
    phi: sp.Symbol
    second_order: tuple[sp.Expr, ...]
    equations: tuple[sp.Expr, ...] = field(repr=False)


def _rom_problem(form: Form) -> tuple[MultipleScalesProblem, dict[str, sp.Symbol],
                                      dict[sp.Symbol, sp.Expr]]:
    """The two ROM rows about the static equilibrium in the engine's form (a + W u + N = 0).

    ``N_i`` is returned as a polynomial in (u, v, a, ε, cos Ω_e t, V_AC) with atomic coefficient
    symbols ``K_i_n`` (fast to expand); the third return value maps them to expressions of the
    ROM parameters.
    """
    import sympy as sp

    from beamgyro.perturbation.mms import MultipleScalesProblem

    eps, C = _sym("epsilon"), _sym("C")
    sig, vac = _sym("sigma"), _sym("V_ac")
    sy = {n: _sym(n) for n in _GLOBAL_PARAMS}
    for name in _AXIS_PARAMS:
        for ax in _AXES:
            sy[f"{name}_{ax}"] = _sym(f"{name}_{ax}")
    u = tuple(_sym(f"u_{ax}") for ax in _AXES)
    v = tuple(_sym(f"v_{ax}") for ax in _AXES)
    a = tuple(_sym(f"a_{ax}") for ax in _AXES)
    X = _sym("X")
    gens = (*u, *v, *a, eps, C, vac)
    residuals = []
    coef: dict[sp.Symbol, sp.Expr] = {}
    for i, ax in enumerate(_AXES):
        j = 1 - i
        m, c, g, kc, k = (sy[f"{n}_{ax}"] for n in ("m", "c", "g", "kc", "k"))
        beta, gam, s, V0, P = (sy[f"{n}_{ax}"] for n in ("beta", "gam", "s", "V0", "P"))
        volts = V0 + eps**3 * vac * C if i == 0 else V0
        weak = eps**2 * (c * v[i] + sy["Om"] * g * v[j] + kc * u[j])
        force = beta * gam * X**2 / (1 - gam * s - gam * u[i]) ** 2
        if form == "taylor":
            f_series = sum(sp.diff(force, u[i], n).subs(u[i], 0) * u[i] ** n / math.factorial(n)
                           for n in range(4))
            static = force.subs({u[i]: 0, X: V0})
            full = m * a[i] + weak + k * u[i] - (f_series.subs(X, volts) - static)
        elif form == "multiplied":
            fac = (1 - gam * (s + u[i])) ** 2 / (1 - gam * s) ** 2
            fs = beta * gam / (1 - gam * s) ** 2
            full = (fac * (m * a[i] + weak + k * u[i] + P) - fs * volts**2
                    - (P - fs * V0**2))
        else:
            raise DeviceError(f"form = {form!r}: must be 'taylor' or 'multiplied'")
        poly = sp.Poly(sp.expand(full / m), *gens)
        expr = sp.Integer(0)
        for n_term, (monom, cexpr) in enumerate(poly.terms()):
            mono = sp.Mul(*[gk**pk for gk, pk in zip(gens, monom, strict=True)])
            if mono == a[i]:  # unit inertia (checked)
                if sp.cancel(cexpr - 1) != 0:
                    raise RuntimeError("ROM row is not normalised to unit inertia")
                continue
            if mono == u[i]:  # the linear stiffness becomes W_i = (ω + ε² δ_i)²
                continue
            ks = _sym(f"K_{ax}_{n_term}")
            coef[ks] = sp.factor(cexpr)
            expr += ks * mono
        residuals.append(expr)
    deltas = (sy["delta_q"], sy["delta_p"])
    prob = MultipleScalesProblem(u=u, v=v, a=a, residuals=tuple(residuals), detunings=deltas,
                                 omega=sy["omega"], sigma=sig, eps=eps, cos_forcing=C)
    sy["sigma"], sy["V_ac"] = sig, vac
    return prob, sy, coef


def _normal_form(res: MultipleScalesResult) -> tuple[dict[str, sp.Expr], ...]:
    """λ_i, ν_i, κ_ij, F_i of f_i = λ A_i + ν A_i² Ā_i + κ A_j + F S (checked)."""
    import sympy as sp

    out = []
    n = len(res.A)
    zero = {s: 0 for s in (*res.A, *res.Abar)}
    for i, f in enumerate(res.complex_flow):
        j = 1 - i if n == 2 else None
        lam = sp.diff(f, res.A[i]).subs(zero)
        nu = sp.diff(f, res.A[i], 2, res.Abar[i]).subs(zero) / 2
        kap = sp.diff(f, res.A[j]).subs(zero) if j is not None else sp.Integer(0)
        force = sp.diff(f, res.S).subs(zero)
        rebuilt = lam * res.A[i] + nu * res.A[i] ** 2 * res.Abar[i] + force * res.S
        if j is not None:
            rebuilt += kap * res.A[j]
        if sp.expand(f - rebuilt) != 0:
            raise NotImplementedError("slow flow is not of the assumed normal form")
        out.append({"lambda": sp.expand(lam), "nu": sp.expand(nu), "kappa": sp.expand(kap),
                    "force": sp.expand(force)})
    return tuple(out)


@lru_cache(maxsize=4)
def derive_rom_slow_flow(form: Form = "taylor") -> RomSlowFlowDerivation:
    """Symbolic multiple-scales slow flow of the ROM (cached per process; about a second).

    Parameters
    ----------
    form : {"taylor", "multiplied"}, optional
        The exact force expanded to cubic order, or thesis eqs. 4.1-4.7.

    Returns
    -------
    RomSlowFlowDerivation
        The symbolic slow flow, its Jacobian and normal form.
    """
    import sympy as sp

    from beamgyro.perturbation.mms import derive_multiple_scales

    prob, sy, coef = _rom_problem(form)
    res = derive_multiple_scales(prob)
    params = tuple(sy[f"{n}_{ax}"] for n in _AXIS_PARAMS for ax in _AXES) + tuple(
        sy[n] for n in _GLOBAL_PARAMS)
    flow_params = (*coef, sy["omega"], sy["delta_q"], sy["delta_p"])
    state = (res.x[0], res.y[0], res.x[1], res.y[1])
    f = sp.Matrix(res.cartesian)
    jac = f.jacobian(sp.Matrix(state))
    nf = _normal_form(res)
    # τ: drive backbone ω_NL = ω + (ν_0 / (4 i)) a², τ = ω ν_0 / (4 i)
    tau = sp.expand(sy["omega"] * nf[0]["nu"] / (4 * sp.I))
    phi = _sym("phi")
    second = res.second_order_real(phi)
    return RomSlowFlowDerivation(
        form=form, mms=res, params=params, flow_params=flow_params, coefficients=coef,
        sigma=sy["sigma"], vac=sy["V_ac"], state=state,
        jacobian=jac, d_sigma=tuple(sp.diff(e, sy["sigma"]) for e in res.cartesian),
        d_vac=tuple(sp.diff(e, sy["V_ac"]) for e in res.cartesian), normal_form=nf, tau=tau,
        phi=phi, second_order=second, equations=prob.residuals,
    )


_FUNCTIONS = ("coef", "flow", "jac", "d_sigma", "d_vac", "normal", "tau", "recon")


@dataclass(frozen=True)
class _Compiled:
    coef: Any
    flow: Any
    jac: Any
    d_sigma: Any
    d_vac: Any
    normal: Any
    tau: Any
    recon: Any
    params: tuple[str, ...]  # names of ``RomSlowFlowDerivation.params`` (arguments of coef)


def _lambdified(form: Form) -> tuple[dict[str, Any], dict[str, str], dict[str, Any]]:
    """Derive and lambdify: (functions, their lambdify modules, data) for the code cache."""
    import sympy as sp

    d = derive_rom_slow_flow(form)
    fn: dict[str, Any] = {}
    fn["coef"] = sp.lambdify(d.params, [*d.coefficients.values(), *d.params[-1:]], "math")
    fp = d.flow_params
    args = (*d.state, d.sigma, d.vac, *fp)
    fn["flow"] = sp.lambdify(args, list(d.mms.cartesian), "math", cse=True)
    fn["jac"] = sp.lambdify(args, d.jacobian.tolist(), "math", cse=True)
    fn["d_sigma"] = sp.lambdify(args, list(d.d_sigma), "math", cse=True)
    fn["d_vac"] = sp.lambdify(args, list(d.d_vac), "math", cse=True)
    normal_exprs = [nf[k] for nf in d.normal_form for k in ("lambda", "nu", "kappa", "force")]
    fn["normal"] = sp.lambdify((d.vac, *fp), normal_exprs, "numpy")
    fn["tau"] = sp.lambdify(fp, d.tau, "numpy")
    # u_i(φ) = x cos φ + y sin φ + u_i2 and its φ-derivatives (amplitude reconstruction)
    recon_exprs = []
    for i in range(2):
        x, y = d.mms.x[i], d.mms.y[i]
        ui = x * sp.cos(d.phi) + y * sp.sin(d.phi) + d.second_order[i]
        recon_exprs += [ui, sp.diff(ui, d.phi), sp.diff(ui, d.phi, 2)]
    fn["recon"] = sp.lambdify((d.phi, *d.state, *fp), recon_exprs, "numpy", cse=True)
    modules = {k: ("numpy" if k in ("normal", "tau", "recon") else "math") for k in fn}
    return fn, modules, {"params": [str(p) for p in d.params]}


#: the source files of the derivation: any change to them selects a new cache entry
_DERIVATION_SOURCES = (Path(__file__), Path(__file__).with_name("mms.py"))


def _cache_key(form: Form) -> str:
    """Key of the generated-code cache entry of the slow flow of ``form``."""
    return codecache.derivation_key(_DERIVATION_SOURCES, "slow_flow", form)


@lru_cache(maxsize=4)
def _compiled(form: Form) -> _Compiled:
    """Numeric functions of :func:`derive_rom_slow_flow` (cached per process and on disk).

    Two stages: ``coef(params) -> flow parameters`` (the expansion coefficients of the ROM
    about its static equilibrium, then ω, δ_q, δ_p) and the flows in those. The lambdified
    code is stored by :mod:`beamgyro._core.codecache` (keyed by the hash of this module and
    :mod:`.mms`), so a new process neither derives nor imports sympy.
    """
    if form not in ("taylor", "multiplied"):
        raise DeviceError(f"form = {form!r}: must be 'taylor' or 'multiplied'")
    funcs, data = codecache.cached(f"slow_flow_{form}", _cache_key(form),
                                   lambda: _lambdified(form))
    return _Compiled(*(funcs[k] for k in _FUNCTIONS), params=tuple(data["params"]))


