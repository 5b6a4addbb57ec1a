r"""A small, general method-of-multiple-scales engine (sympy) for weakly nonlinear oscillators.

Problem class
-------------
``n`` oscillators, all near one reference frequency ω (internal 1:1 resonance allowed),

.. math::
    \ddot u_i + W_i u_i + N_i(\mathbf u, \dot{\mathbf u}, \ddot{\mathbf u}, \cos\Omega t,
    \sin\Omega t; \epsilon) = 0, \qquad W_i = (\omega + \epsilon^2\delta_i)^2,
    \qquad \Omega = \omega + \epsilon^2\sigma,

where ``N_i`` is a polynomial in the coordinates ``u``, velocities ``v = u̇`` and accelerations
``a = ü`` (inertial nonlinearities such as ``u ü`` or ``u² ü`` are allowed) whose coefficients may
carry explicit powers of ε (the caller's scaling: e.g. damping, Coriolis and forcing terms
multiplied by ε², ε², ε³) and may contain ``cos Ωt`` / ``sin Ωt`` (direct and parametric
forcing). The response is expanded as ``u_i = ε u_i1 + ε² u_i2 + ε³ u_i3`` with the time scales
``T0 = t`` and ``T2 = ε² t`` (no secular terms arise at second order for this class, which the
engine checks, so the ``T1`` scale is not needed; otherwise it raises ``NotImplementedError``).

Algorithm
---------
The fast time enters only through ``z = exp(i ω T0)``; the first-order solution is
``u_i1 = A_i z + Ā_i / z`` with complex amplitudes ``A_i(T2)`` (``Ā_i`` is an independent symbol
``B_i``), and ``cos Ωt = (z S + 1/(z S))/2`` with ``S = exp(i σ T2)``. Derivatives are
``d/dt = D0 + ε² D2`` with ``D0 z^k = i k ω z^k`` and ``D2 A_i = A_i'`` (symbol ``dA_i``).

1. Order ε²: ``(D0² + ω²) u_i2 = −R_i2``; the ``z^{±1}`` harmonics of ``R_i2`` must vanish;
   the particular solution is ``u_i2 = Σ_k −R_i2,k z^k / (ω² − k² ω²)`` (no homogeneous part).
2. Order ε³: the coefficient of ``z`` in ``R_i3`` (the secular term) is set to zero and solved
   for ``A_i'``: the complex modulation equations ``A_i' = f_i(A, Ā, S)``.
3. Cartesian form (thesis eq. 4.45): ``A_i = ½ (x_i − i y_i) S``, i.e. the first-order motion is
   ``u_i1 = x_i cos Ωt + y_i sin Ωt``; then ``x_i' − i y_i' = 2 f_i / S − i σ (x_i − i y_i)``,
   autonomous (``S`` cancels, which the engine checks).
4. Polar form: ``A_i = ½ a_i exp(i (σ T2 − γ_i))``, i.e. ``u_i1 = a_i cos(Ωt − γ_i)``;
   ``a_i' = Re(2 f_i e^{iγ_i}/S)``, ``a_i γ_i' = a_i σ − Im(2 f_i e^{iγ_i}/S)``.

The caller's ε is set to 1 in the results (the scaled parameters take their physical values).

Why not OSCILATE
----------------
The PyPI package ``oscilate`` (1.0.7) was tried on this system before this engine was written
(see ``docs/errata_perturbation.md`` and :mod:`beamgyro.perturbation`): it derives the same slow
flow for the Duffing oscillator, for inertial ``u ü`` / ``u² ü`` terms and for parametric forcing,
but it takes 12–19 s for the two-oscillator gyroscope system (every CLI call would pay it), prints
progress on stdout unconditionally (which corrupts ``--json`` output) and declares IPython and
ipykernel as hard requirements. It is used as an optional independent cross-check in the tests
(``tests/test_perturbation.py``, skipped when it is not importable).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import sympy as sp

__all__ = ["MultipleScalesProblem", "MultipleScalesResult", "derive_multiple_scales", "harmonics"]


def harmonics(expr: sp.Expr, z: sp.Symbol) -> dict[int, sp.Expr]:
    """Split a Laurent polynomial in ``z`` into ``{k: coefficient of z**k}`` (expanded).

    Parameters
    ----------
    expr : sympy.Expr
        A Laurent polynomial in ``z``.
    z : sympy.Symbol
        The variable.

    Returns
    -------
    dict
        ``{k: coefficient of z**k}``.
    """
    out: dict[int, sp.Expr] = {}
    for term in sp.Add.make_args(sp.expand(expr)):
        k = 0
        rest = []
        for fac in sp.Mul.make_args(term):
            base, exp = fac.as_base_exp()
            if base == z:
                k += int(exp)
            else:
                rest.append(fac)
        out[k] = out.get(k, sp.Integer(0)) + sp.Mul(*rest)
    return {k: v for k, v in out.items() if v != 0}


@dataclass(frozen=True)
class MultipleScalesProblem:
    """Input of :func:`derive_multiple_scales` (see the module docstring).

    Attributes
    ----------
    u, v, a : symbols of the coordinates, velocities and accelerations (length n each).
    residuals : ``N_i`` of each oscillator (the full equation is ``a_i + W_i u_i + N_i = 0``).
    detunings : δ_i symbols (or 0) of ``W_i = (ω + ε² δ_i)²``.
    omega, sigma, eps : reference frequency ω, forcing detuning σ, bookkeeping ε symbols.
    cos_forcing, sin_forcing : symbols standing for ``cos Ωt`` and ``sin Ωt`` in ``residuals``.
    """

    u: tuple[sp.Symbol, ...]
    v: tuple[sp.Symbol, ...]
    a: tuple[sp.Symbol, ...]
    residuals: tuple[sp.Expr, ...]
    detunings: tuple[sp.Expr, ...]
    omega: sp.Symbol
    sigma: sp.Symbol
    eps: sp.Symbol
    cos_forcing: sp.Symbol | None = None
    sin_forcing: sp.Symbol | None = None


@dataclass(frozen=True)
class MultipleScalesResult:
    """Output of :func:`derive_multiple_scales` (ε set to 1).

    Attributes
    ----------
    A, Abar, dA : complex amplitude symbols A_i, Ā_i and their slow derivatives A_i'.
    z, S : ``exp(i ω T0)`` and ``exp(i σ T2)``.
    complex_flow : ``A_i' = f_i(A, Ā, S)``.
    second_order : ``u_i2`` as a Laurent polynomial in ``z`` (coefficients in A, Ā, S).
    x, y : Cartesian symbols.
    cartesian : the Cartesian right-hand sides ``(x_0', y_0', x_1', ...)``.
    amp, phase : polar symbols a_i, γ_i.
    polar : the polar right-hand sides ``(a_0', a_0 γ_0', a_1', a_1 γ_1', ...)``.
    order2_secular : the z¹ coefficients of the second-order problem (all zero; kept for tests).
    """

    A: tuple[sp.Symbol, ...]
    Abar: tuple[sp.Symbol, ...]
    dA: tuple[sp.Symbol, ...]
    z: sp.Symbol
    S: sp.Symbol
    complex_flow: tuple[sp.Expr, ...]
    second_order: tuple[sp.Expr, ...]
    x: tuple[sp.Symbol, ...]
    y: tuple[sp.Symbol, ...]
    cartesian: tuple[sp.Expr, ...]
    amp: tuple[sp.Symbol, ...]
    phase: tuple[sp.Symbol, ...]
    polar: tuple[sp.Expr, ...] = field(repr=False)
    order2_secular: tuple[sp.Expr, ...] = field(repr=False, default=())

    def cartesian_from_complex(self) -> dict[sp.Symbol, sp.Expr]:
        """Substitution A_i -> ½(x_i − i y_i) S, Ā_i -> ½(x_i + i y_i)/S."""
        sub: dict[sp.Symbol, sp.Expr] = {}
        for A, B, x, y in zip(self.A, self.Abar, self.x, self.y, strict=True):
            sub[A] = (x - sp.I * y) * self.S / 2
            sub[B] = (x + sp.I * y) / (2 * self.S)
        return sub

    def second_order_real(self, phi: sp.Symbol) -> tuple[sp.Expr, ...]:
        """u_i2 at a steady state as a real function of the Cartesian symbols and φ = Ω t."""
        sub = self.cartesian_from_complex()
        E = sp.exp(sp.I * phi)
        out = []
        for u2 in self.second_order:
            expr = sp.expand(u2.subs(sub).subs(self.z, E / self.S))
            if self.S in expr.free_symbols:
                raise NotImplementedError("second-order solution is not periodic at Ω")
            expr = sp.expand(sp.expand_complex(expr.rewrite(sp.cos)))
            re_, _ = expr.as_real_imag()
            out.append(sp.expand(re_))
        return tuple(out)


def _d0(expr: sp.Expr, z: sp.Symbol, omega: sp.Symbol) -> sp.Expr:
    """Fast derivative D0 of a Laurent polynomial in z: z^k -> i k ω z^k."""
    return sp.Add(*[c * sp.I * k * omega * z**k for k, c in harmonics(expr, z).items()])


def derive_multiple_scales(problem: MultipleScalesProblem) -> MultipleScalesResult:
    """Second-order multiple-scales expansion of ``problem`` (module docstring, steps 1–4).

    Parameters
    ----------
    problem : MultipleScalesProblem
        The oscillators, their detunings and the forcing.

    Returns
    -------
    MultipleScalesResult
        The complex, Cartesian and polar slow flows and the second-order solution.
    """
    n = len(problem.u)
    eps, w, sig = problem.eps, problem.omega, problem.sigma
    z = sp.Symbol("z")
    S = sp.Symbol("S")
    A = tuple(sp.Symbol(f"A_{i}") for i in range(n))
    B = tuple(sp.Symbol(f"Abar_{i}") for i in range(n))
    dA = tuple(sp.Symbol(f"dA_{i}") for i in range(n))
    dB = tuple(sp.Symbol(f"dAbar_{i}") for i in range(n))
    forcing_sub = {}
    if problem.cos_forcing is not None:
        forcing_sub[problem.cos_forcing] = (z * S + 1 / (z * S)) / 2
    if problem.sin_forcing is not None:
        forcing_sub[problem.sin_forcing] = (z * S - 1 / (z * S)) / (2 * sp.I)

    x1 = [A[i] * z + B[i] / z for i in range(n)]
    d2x1 = [dA[i] * z + dB[i] / z for i in range(n)]

    def full_residual(x2: Sequence[sp.Expr]) -> list[sp.Expr]:
        """Residuals a_i + W_i u_i + N_i with the series substituted (through ε³)."""
        sub = {}
        for i in range(n):
            X = eps * x1[i] + eps**2 * x2[i]
            V = eps * _d0(x1[i], z, w) + eps**2 * _d0(x2[i], z, w) + eps**3 * d2x1[i]
            Acc = (eps * _d0(_d0(x1[i], z, w), z, w) + eps**2 * _d0(_d0(x2[i], z, w), z, w)
                   + eps**3 * 2 * _d0(d2x1[i], z, w))
            sub[problem.u[i]] = X
            sub[problem.v[i]] = V
            sub[problem.a[i]] = Acc
        out = []
        for i in range(n):
            W = w**2 + 2 * eps**2 * w * problem.detunings[i]
            expr = problem.a[i] + W * problem.u[i] + problem.residuals[i]
            expr = expr.subs(forcing_sub).subs(sub, simultaneous=True)
            # truncate at ε³: expand as a polynomial in ε
            poly = sp.Poly(sp.expand(expr), eps)
            out.append(sum((poly.coeff_monomial(eps**k) * eps**k for k in range(0, 4)),
                           sp.Integer(0)))
        return out

    zero = [sp.Integer(0)] * n
    res = full_residual(zero)
    x2: list[sp.Expr] = []
    secular2: list[sp.Expr] = []
    for i in range(n):
        r = sp.expand(res[i])
        for k in (0, 1):
            if sp.expand(r.coeff(eps, k)) != 0:
                raise NotImplementedError(
                    f"oscillator {i}: nonzero O(eps^{k}) residual; the problem is not of the "
                    "assumed weakly nonlinear form")
        h = harmonics(r.coeff(eps, 2), z)
        sec = [sp.expand(h.get(k, 0)) for k in (1, -1)]
        secular2.append(sec[0])
        if any(s != 0 for s in sec):
            raise NotImplementedError(
                f"oscillator {i}: secular terms at second order (a T1 time scale would be needed)")
        x2.append(sp.Add(*[-c * z**k / (w**2 - k**2 * w**2) for k, c in h.items()]))

    res = full_residual(x2)
    flows: list[sp.Expr] = []
    for i in range(n):
        r = sp.expand(res[i])
        if sp.expand(r.coeff(eps, 2)) != 0:
            raise RuntimeError(f"oscillator {i}: second-order solution does not satisfy O(eps^2)")
        sec = harmonics(r.coeff(eps, 3), z).get(1, sp.Integer(0))
        sol = sp.solve(sp.Eq(sec, 0), dA[i], dict=True)
        if len(sol) != 1:
            raise RuntimeError(f"oscillator {i}: secular condition is not linear in A_{i}'")
        flows.append(sp.expand(sol[0][dA[i]]))

    # Cartesian form
    xs = tuple(sp.Symbol(f"x_{i}", real=True) for i in range(n))
    ys = tuple(sp.Symbol(f"y_{i}", real=True) for i in range(n))
    sub_c = {}
    for i in range(n):
        sub_c[A[i]] = (xs[i] - sp.I * ys[i]) * S / 2
        sub_c[B[i]] = (xs[i] + sp.I * ys[i]) / (2 * S)
    cart: list[sp.Expr] = []
    for i in range(n):
        e = sp.expand(2 * flows[i].subs(sub_c) / S - sp.I * sig * (xs[i] - sp.I * ys[i]))
        if S in e.free_symbols:
            raise NotImplementedError(f"oscillator {i}: the slow flow is not autonomous")
        re_, im_ = e.as_real_imag()
        cart += [sp.expand(re_), sp.expand(-im_)]

    # polar form
    amps = tuple(sp.Symbol(f"a_{i}", positive=True) for i in range(n))
    phases = tuple(sp.Symbol(f"gamma_{i}", real=True) for i in range(n))
    sub_p = {}
    for i in range(n):
        sub_p[A[i]] = amps[i] * S * sp.exp(-sp.I * phases[i]) / 2
        sub_p[B[i]] = amps[i] * sp.exp(sp.I * phases[i]) / (2 * S)
    polar: list[sp.Expr] = []
    for i in range(n):
        e = sp.expand(2 * flows[i].subs(sub_p) * sp.exp(sp.I * phases[i]) / S)
        if S in e.free_symbols:
            raise NotImplementedError(f"oscillator {i}: the slow flow is not autonomous")
        e = sp.expand(sp.expand_complex(e))
        re_, im_ = e.as_real_imag()
        polar += [sp.expand(re_), sp.expand(amps[i] * sig - im_)]

    return MultipleScalesResult(
        A=A, Abar=B, dA=dA, z=z, S=S, complex_flow=tuple(flows), second_order=tuple(x2),
        x=xs, y=ys, cartesian=tuple(cart), amp=amps, phase=phases, polar=tuple(polar),
        order2_secular=tuple(secular2),
    )
