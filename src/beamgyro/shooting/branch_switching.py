"""Branch switching of periodic orbits: period doubling (to the 2T map) and simple branch points.

Period doubling (PD)
    At a PD point of a branch of kT-periodic orbits one Floquet multiplier of the kT map is
    −1 with (real) eigenvector v. Seen on the 2kT map P₂ = Φ_T^{2k} − id the orbit has the
    multiplier (−1)² = +1: the PD is a pitchfork of the 2kT map, whose second branch (the
    period-2kT orbits) leaves the point along (v, 0) (dp/ds = 0: the parabola
    p − p_PD ≈ c ε² of the normal form). The switched branch is started from the predictor
    z_PD + ε d on the hyperplane d · (z − z_PD) = ε (z = (x, p / scale)), d = (v, 0)
    orthogonalised against the tangent t₁ of the period-k branch at the PD (so that the
    hyperplane does not cut the old branch nearby), corrected by the engine's bordered Newton
    on the 2kT map (:func:`beamgyro.continuation.branching.correct_on_hyperplane`), polished
    by :func:`beamgyro.numerics.newton.solve_period_map` at the corrected parameter, and
    continued with the same engine. ε is a fixed fraction (``epsilon`` = 10⁻⁵ of the state's
    scale by default, retried at ε/10 and 10ε when Newton fails); the normal form is not
    needed for the start: from ε the start moves out along the new branch on hyperplanes at
    4ε, 16ε, ... until Newton at fixed p is well conditioned (next to the PD the 2kT orbit
    has a multiplier 1 − O(ε²)). Its curvature c = (p(ε) − p_PD)/ε² (sign: the side of
    p_PD on which the period-2kT orbits exist) is reported in the branch message. The 2kT map is the
    composition of k·2 one-period maps (:class:`MultipleFlow`): x ← Φ_T(x), monodromy
    M ← Φ(T; x) M, parameter sensitivity S ← Φ(T; x) S + ∂Φ_T/∂p — exact, on the same
    compiled (or SciPy) flow, no second integrator.

Simple branch point (BP)
    A multiplier through +1 that is not a fold of the branch: the tangent of the other branch
    from the algebraic branching equation
    (:func:`beamgyro.continuation.branching.branch_point_tangents`), then both halves of
    the other branch continued from z_BP ± ds τ_new.

A switched period-2kT branch stops when it comes back to the period-k branch (its orbit's kT
map residual r = Φ_kT(x) − x falls below ε/2 or reverses between two points: another PD of
the same period-k branch, a closed "bubble", which is then not switched again).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from beamgyro.continuation.branching import branch_point_tangents, correct_on_hyperplane
from beamgyro.continuation.options import ContinuationOptions, embeds_continuation
from beamgyro.shooting.generic import Contact, OrbitBranch, _CachedProblem, _continue, _newton

__all__ = ["MultipleFlow", "SwitchOptions", "continue_period_map", "forced_system_flow",
           "switch_all", "switch_branch", "switch_period_doubling"]


class MultipleFlow:
    """The k-period map Φ_{kT} = Φ_T ∘ … ∘ Φ_T of a T-periodic flow (same signature).

    ``flow(x, p) -> (x(T), Φ(T), ∂x(T)/∂p)`` is any one-period map of this package (the
    ROM's compiled or SciPy flow, the SciPy flow of a :class:`~.generic.ForcedSystem`, or a
    discrete map written in that form); every other attribute is the base flow's (so
    ``d``, ``pname``, ``point``, ``n_steps`` work on the ROM's flow). ``trajectory`` joins
    k one-period trajectories; ``advance(x, p, m)`` advances m·k forcing periods.

    Parameters
    ----------
    flow : callable
        The one-period map ``flow(x, p) -> (x(T), Φ(T), ∂x(T)/∂p)`` (a :class:`MultipleFlow`
        is unwrapped: the multiples multiply).
    multiple : int
        Number of periods k (at least 1).
    """

    def __init__(self, flow: Any, multiple: int) -> None:
        if isinstance(flow, MultipleFlow):
            multiple *= flow.multiple
            flow = flow.base
        if int(multiple) < 1:
            raise ValueError("multiple must be >= 1")
        self.base = flow
        self.multiple = int(multiple)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.base, name)

    def __call__(self, x: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        xt = np.asarray(x, dtype=float)
        m = xt.size
        mono = np.eye(m)
        sens = np.zeros(m)
        for _ in range(self.multiple):
            xt, phi, s = self.base(xt, p)
            mono = phi @ mono
            sens = phi @ sens + s
        return xt, mono, sens

    def period(self, p: float) -> float:
        return self.multiple * float(self.base.period(p))

    def advance(self, x: np.ndarray, p: float, periods: int) -> np.ndarray:
        return self.base.advance(x, p, periods * self.multiple)

    def trajectory(self, x: np.ndarray, p: float, samples: int = 257
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, X, Ẋ) over the k periods (the joints appear once)."""
        ts, xs, dxs = [], [], []
        y = np.asarray(x, dtype=float)
        period = float(self.base.period(p))
        for j in range(self.multiple):
            t, traj, dtraj = self.base.trajectory(y, p, samples)
            sl = slice(None) if j == 0 else slice(1, None)
            ts.append(t[sl] + j * period)
            xs.append(traj[sl])
            dxs.append(dtraj[sl])
            y = traj[-1]
        return np.concatenate(ts), np.vstack(xs), np.vstack(dxs)


def _multiple(flow: Any) -> int:
    return flow.multiple if isinstance(flow, MultipleFlow) else 1


def _steps(opt: SwitchOptions) -> dict[str, Any]:
    """The continuation keywords of the switched branch (steps, bounds, scale, tolerance;
    :data:`SWITCH_CONTINUATION`'s where a setting is None)."""
    d = SWITCH_CONTINUATION
    out = opt.continuation.engine_keywords(d.ds, d.ds_max, d.parameter_scale)
    out["parameter_scale"] = float(out["parameter_scale"])
    return out


def _base(flow: Any) -> Any:
    return flow.base if isinstance(flow, MultipleFlow) else flow


SWITCH_CONTINUATION = ContinuationOptions(ds=1e-2, ds_min=1e-7, ds_max=5e-2, max_steps=500,
                                          parameter_scale=1.0, tol=1e-10)
"""The branch-switching continuation defaults."""


@embeds_continuation(SWITCH_CONTINUATION, ("ds", "ds_min", "ds_max", "max_steps",
                                           "parameter_scale", "tol"))
@dataclass(frozen=True)
class SwitchOptions:
    """Options of the branch switching and of the continuation of the switched branch.

    Attributes
    ----------
    p_min, p_max : parameter bounds of the switched branch.
    continuation : the continuation settings
        (:class:`~beamgyro.continuation.options.ContinuationOptions`, as
        :func:`~beamgyro.shooting.continue_orbits`), also accepted as flat keywords and read
        back as attributes: ``ds`` (1e-2, also the BP predictor step), ``ds_min`` (1e-7),
        ``ds_max`` (5e-2), ``max_steps`` (500), ``parameter_scale`` (1), ``tol`` (1e-10).
    epsilon : PD start distance ε along the eigenvector of −1, relative to ``1 + max|x_PD|``
        (retried ×0.1, ×10 when Newton fails).
    pname : parameter name in messages.
    """

    p_min: float = -math.inf
    p_max: float = math.inf
    continuation: ContinuationOptions = field(default_factory=lambda: SWITCH_CONTINUATION)
    epsilon: float = 1e-5
    pname: str = "p"


def _empty(message: str, multiple: int, dim: int) -> OrbitBranch:
    from beamgyro.continuation import ContinuationResult

    cr = ContinuationResult(np.empty((0, dim)), np.empty(0), None, None, np.empty((0, dim + 1)),
                            [], False, message, 0, 0)
    return OrbitBranch(np.empty((0, dim)), np.empty(0), np.empty((0, dim), dtype=complex),
                       np.zeros(0, bool), [], False, message, "failed", cr, multiple)


def _null_tangent(jac_full: np.ndarray) -> np.ndarray:
    return np.linalg.svd(jac_full)[2][-1]


def switch_period_doubling(
    flow: Callable,
    point: dict,
    options: SwitchOptions | None = None,
    progress: Callable[[int, float, np.ndarray], object] | None = None,
) -> OrbitBranch:
    """Switch at a period-doubling point to the branch of doubled period and continue it.

    Parameters
    ----------
    flow : callable
        The one-period map of the branch the point lies on (a :class:`MultipleFlow` for a
        branch of period kT), ``flow(x, p) -> (x(T), Φ(T), ∂x(T)/∂p)``.
    point : dict
        A ``"period-doubling"`` special point of an :class:`~.generic.OrbitBranch`
        (``state``, ``parameter``).
    options : SwitchOptions, optional
        Switching and continuation settings (defaults when None).
    progress : callable, optional
        ``progress(step, p, x)`` after every point, as in
        :func:`~beamgyro.shooting.continue_orbits`.

    Returns
    -------
    OrbitBranch
        ``period_multiple`` = twice the branch's; states, multipliers and stability of the
        2kT map; an empty branch with ``outcome="failed"`` when no start was found.
    """
    opt = options or SwitchOptions()
    k = _multiple(flow)
    x_pd = np.asarray(point["state"], dtype=float).ravel()
    p_pd = float(point["parameter"])
    dim = x_pd.size
    scale = _steps(opt)["parameter_scale"]
    try:
        _, mono, sens = flow(x_pd, p_pd)
    except Contact as exc:
        return _empty(f"period-doubling at {opt.pname} = {p_pd:.8g}: contact ({exc})", 2 * k, dim)
    mu, vecs = np.linalg.eig(mono)
    j = int(np.argmin(np.abs(mu + 1.0)))
    v = np.real(vecs[:, j])
    v /= np.linalg.norm(v)
    t1 = _null_tangent(np.column_stack([mono - np.eye(dim), sens * scale]))
    d = np.append(v, 0.0)
    d = d - (d @ t1) * t1
    d /= np.linalg.norm(d)
    flow2 = MultipleFlow(flow, 2)
    prob = _CachedProblem(flow2, dim)
    base = _base(flow)
    x_scale = 1.0 + float(np.max(np.abs(x_pd)))
    start, reason, eps = None, "", opt.epsilon * x_scale
    for fac in (1.0, 0.1, 10.0):
        eps = opt.epsilon * x_scale * fac
        start, reason = correct_on_hyperplane(prob.residual, x_pd, p_pd, d, eps,
                                              jacobian=prob.jacobian, parameter_scale=scale,
                                              tol=opt.continuation.tol)
        if start is not None:
            xk = start.u
            try:  # the start must not be a period-k orbit (collapsed onto the old branch)
                gap = float(np.linalg.norm(flow(xk, start.parameter)[0] - xk))
            except Contact:
                gap = 0.0
            if gap > 0.5 * eps:
                break
            start, reason = None, "the corrected start is an orbit of the old period"
    if start is None:
        return _empty(f"period-doubling at {opt.pname} = {p_pd:.8g}: no period-{2 * k}T start "
                      f"found ({reason})", 2 * k, dim)
    curvature = (start.parameter - p_pd) / eps**2
    # Next to the PD the 2kT orbit has a multiplier 1 − O(ε²): Newton at fixed p (the
    # engine's first step) is ill-conditioned there. Move out along the new branch on
    # hyperplanes at 4ε, 16ε, ... (predictor: x linear, p quadratic in the distance) until
    # the one period-map Newton converges at fixed p.
    s_k, x_k, p_k = eps, start.u, start.parameter
    x0 = None
    while True:
        res = _newton(flow2, x_k, p_k, opt.continuation.tol, 8)
        # from a point already on the branch a well-conditioned fixed-p Newton takes 1-2
        # steps; more means noise amplified by a multiplier too close to 1: move further out
        if res[4] == "converged" and res[3] <= 2:
            x0, p0, direction = res[0], p_k, start.direction
            break
        s_next = 4.0 * s_k
        if s_next > 0.25 * x_scale:
            break
        r = s_next / s_k
        guess = (x_pd + r * (x_k - x_pd), p_pd + r * r * (p_k - p_pd))
        nxt, reason = correct_on_hyperplane(prob.residual, x_pd, p_pd, d, s_next,
                                            jacobian=prob.jacobian, parameter_scale=scale,
                                            tol=opt.continuation.tol, guess=guess,
                                            max_deviation=0.5 * s_next)
        if nxt is None:
            break
        s_k, x_k, p_k, start = s_next, nxt.u, nxt.parameter, nxt
    if x0 is None:
        return _empty(f"period-doubling at {opt.pname} = {p_pd:.8g}: the period-{2 * k}T orbits "
                      f"near it do not converge at fixed {opt.pname} ({reason or res[5]})",
                      2 * k, dim)

    last = {"p": p0}

    def flow2_recorded(x: np.ndarray, p: float) -> tuple:
        last["p"] = p
        return flow2(x, p)

    r_prev: dict[str, np.ndarray | None] = {"r": None}

    def back_on_old_branch(u: np.ndarray) -> bool:
        """False once the branch reaches the period-k branch again: the kT residual
        r = Φ_kT(u) − u falls below ε/2 or turns against the previous point's (crossing)."""
        p = last["p"]  # of the last evaluation: the accepted point's, to Newton's tolerance
        try:
            xt = base.advance(u, p, k) if hasattr(base, "advance") else flow(u, p)[0]
        except Contact:
            return True
        r = xt - u
        prev, r_prev["r"] = r_prev["r"], r
        if float(np.linalg.norm(r)) < 0.5 * eps:
            return False
        return prev is None or float(r @ prev) > 0.0

    br = _continue(flow2_recorded, dim, x0, p0, p_min=opt.p_min, p_max=opt.p_max,
                   direction=direction, **_steps(opt), progress=progress,
                   u_bounds=back_on_old_branch, pname=opt.pname,
                   period_multiple=2 * k)
    note = (f"period-{2 * k}T branch switched at the period-doubling {opt.pname} = {p_pd:.8g} "
            f"(ε = {eps:.3g}, curvature (p − p_PD)/ε² = {curvature:.4g})")
    if br.message.startswith("u_bounds returned False"):
        note += "; it returned to the period-" + f"{k}T branch"
        br = OrbitBranch(br.state, br.parameter, br.multipliers, br.stable, br.special_points,
                         True, br.message, "returned", br.continuation, br.period_multiple)
    return OrbitBranch(br.state, br.parameter, br.multipliers, br.stable, br.special_points,
                       br.success, f"{note}: {br.message}", br.outcome, br.continuation,
                       br.period_multiple)


def switch_branch(
    flow: Callable,
    branch: OrbitBranch,
    point: dict,
    options: SwitchOptions | None = None,
    progress: Callable[[int, float, np.ndarray], object] | None = None,
) -> list[OrbitBranch]:
    """Switch at a simple branch point (``"branch-point"``) to the other branch; both halves.

    Parameters
    ----------
    flow : callable
        The one-period map of ``branch`` (a :class:`MultipleFlow` for period kT).
    branch : OrbitBranch
        The branch the point was found on (its engine tangents orient the known one).
    point : dict
        The ``"branch-point"`` special point.
    options : SwitchOptions, optional
        As :func:`switch_period_doubling`.
    progress : callable, optional
        As :func:`switch_period_doubling`.

    Returns
    -------
    list of OrbitBranch
        The two halves of the other branch (away from the point), each with the branch's
        ``period_multiple``; failed halves are empty branches with ``outcome="failed"``.
    """
    opt = options or SwitchOptions()
    k = _multiple(flow)
    x_bp = np.asarray(point["state"], dtype=float).ravel()
    p_bp = float(point["parameter"])
    dim = x_bp.size
    steps = _steps(opt)
    scale, ds = steps["parameter_scale"], steps["ds"]
    prob = _CachedProblem(flow, dim)
    idx = int(point.get("index", 0))
    tangents = branch.continuation.tangent
    t_known = tangents[min(max(idx, 0), len(tangents) - 1)]
    try:
        bt = branch_point_tangents(prob.residual, x_bp, p_bp, t_known, jacobian=prob.jacobian,
                                   parameter_scale=scale)
    except (np.linalg.LinAlgError, ValueError) as exc:
        return [_empty(f"branch point at {opt.pname} = {p_bp:.8g}: {exc}", k, dim)]
    out = []
    for sgn in (1.0, -1.0):
        start = None
        reason = ""
        for fac in (1.0, 0.25, 4.0):
            start, reason = correct_on_hyperplane(
                prob.residual, x_bp, p_bp, sgn * bt.new, ds * fac, jacobian=prob.jacobian,
                parameter_scale=scale, tol=opt.continuation.tol, max_deviation=0.5 * ds * fac)
            if start is not None:
                break
        if start is None:
            out.append(_empty(f"branch point at {opt.pname} = {p_bp:.8g}: no start on the other "
                              f"branch ({reason})", k, dim))
            continue
        br = _continue(flow, dim, start.u, start.parameter, p_min=opt.p_min, p_max=opt.p_max,
                       direction=start.direction, **_steps(opt), progress=progress,
                       pname=opt.pname, period_multiple=k)
        note = (f"branch switched at the branch point {opt.pname} = {p_bp:.8g} "
                f"(branching equation a11, a12, a22 = "
                f"{', '.join(f'{c:.3g}' for c in bt.coefficients)})")
        out.append(OrbitBranch(br.state, br.parameter, br.multipliers, br.stable,
                               br.special_points, br.success, f"{note}: {br.message}",
                               br.outcome, br.continuation, k))
    return out


def _same_point(a: dict, b: dict, x_tol: float, p_tol: float) -> bool:
    return (a["kind"] == b["kind"] and a.get("period_multiple", 1) == b.get("period_multiple", 1)
            and abs(float(a["parameter"]) - float(b["parameter"])) <= p_tol
            and float(np.max(np.abs(np.asarray(a["state"]) - np.asarray(b["state"])))) <= x_tol)


def _distance(branch: OrbitBranch, x: np.ndarray, p: float, opt: SwitchOptions) -> float:
    """Scaled-arclength distance from the branch's last point to (x, p), the nearer of the
    last state and its image one base period on (a 2kT orbit seen from its other phase is
    not known here, so the state alone is compared, and the parameter)."""
    dx = float(np.linalg.norm(branch.state[-1] - x))
    dp = (float(branch.parameter[-1]) - p) / _steps(opt)["parameter_scale"]
    return math.hypot(dx, dp)


def switch_all(
    flow: Callable,
    branches: list[OrbitBranch],
    options: SwitchOptions | None = None,
    max_period_multiple: int = 2,
    progress: Callable[[int, float, np.ndarray], object] | None = None,
    max_switches: int = 16,
) -> tuple[list[OrbitBranch], list[str]]:
    """Switch at every period-doubling and simple branch point of ``branches``.

    The switched branches are searched in turn (a period-2T branch's own period-doubling is
    switched only while the new multiple is at most ``max_period_multiple``; otherwise it
    stays a reported special point). The same point found twice (two-sided sweeps) and a
    period-doubling at which an earlier switched branch already ended (a period-2T "bubble"
    between two period-doublings) are switched once.

    Parameters
    ----------
    flow : callable
        The one-period map of the period-1 branches.
    branches : list of OrbitBranch
        The branches (each with its ``period_multiple``).
    options : SwitchOptions, optional
        As :func:`switch_period_doubling`.
    max_period_multiple : int, optional
        Largest period multiple to switch to.
    progress : callable, optional
        As :func:`switch_period_doubling`.
    max_switches : int, optional
        Bound on the number of switches.

    Returns
    -------
    new : list of OrbitBranch
        The switched branches (those found from them included).
    notes : list of str
        Messages of the switches that found no branch.
    """
    opt = options or SwitchOptions()
    steps = _steps(opt)
    done: list[dict] = []
    new: list[OrbitBranch] = []
    notes: list[str] = []
    queue = list(branches)
    while queue and len(done) < max_switches:
        br = queue.pop(0)
        if br.n_points == 0:
            continue
        m = br.period_multiple
        fl = MultipleFlow(flow, m) if m > 1 else flow
        for sp in br.special_points:
            kind = sp["kind"]
            if kind == "period-doubling":
                if 2 * m > max_period_multiple:
                    continue
            elif kind != "branch-point":
                continue
            x = np.asarray(sp["state"], dtype=float)
            x_scale = 1.0 + float(np.max(np.abs(x)))
            p_tol = 1e-6 * max(1.0, abs(float(sp["parameter"]))) + 1e-9 * steps["parameter_scale"]
            sp = {**sp, "period_multiple": m}
            if any(_same_point(sp, q, 1e-5 * x_scale, p_tol) for q in done):
                continue
            if kind == "period-doubling" and any(
                    b.period_multiple == 2 * m and b.outcome == "returned"
                    and _distance(b, x, float(sp["parameter"]), opt) <= 2.0 * steps["ds_max"]
                    for b in new):
                continue  # a period-2kT bubble already closed here
            if len(done) >= max_switches:
                break
            done.append(sp)
            if kind == "period-doubling":
                got = [switch_period_doubling(fl, sp, opt, progress)]
            else:
                got = switch_branch(fl, br, sp, opt, progress)
            for b in got:
                if b.n_points:
                    new.append(b)
                    queue.append(b)
                else:
                    notes.append(b.message)
            if any(b.outcome == "interrupted" for b in got):
                return new, notes
    return new, notes


def forced_system_flow(system: Any, dim: int, rtol: float = 1e-11, atol: float = 1e-13) -> Any:
    """The one-period map of a :class:`~.generic.ForcedSystem` (plain SciPy path).

    For :func:`continue_period_map`, :func:`switch_period_doubling` and
    :func:`switch_branch`: the state and its variational equations integrated over one
    forcing period by ``solve_ivp`` (DOP853).

    Parameters
    ----------
    system : ForcedSystem
        The forced system (``rhs``, ``jacobian``, ``dfdp``, ``period``).
    dim : int
        Dimension of its state.
    rtol, atol : float, optional
        Tolerances of the integration.

    Returns
    -------
    callable
        ``flow(x, p) -> (x(T), Φ(T), ∂x(T)/∂p)``, with ``trajectory(x, p, samples)``.
    """
    from beamgyro.shooting.generic import _ScipyFlow

    return _ScipyFlow(system, dim, rtol, atol)


def continue_period_map(
    flow: Callable,
    x0: np.ndarray,
    p0: float,
    options: SwitchOptions | None = None,
    direction: int = 1,
    period_multiple: int = 1,
    progress: Callable[[int, float, np.ndarray], object] | None = None,
) -> OrbitBranch:
    """Continue the fixed points of any period map ``flow(x, p) -> (x⁺, ∂x⁺/∂x, ∂x⁺/∂p)``.

    The generic entry of the orbit continuation (:func:`~beamgyro.shooting.continue_orbits`
    for a :class:`~.generic.ForcedSystem`): a discrete map (e.g. the logistic map) or a
    :class:`MultipleFlow`; folds, period-doublings, Neimark-Sacker points (with their
    ``frequency_ratio``) and branch points are located. Settings from ``options``
    (:class:`SwitchOptions`: bounds, steps, tolerance).

    Parameters
    ----------
    flow : callable
        The period map ``flow(x, p) -> (x⁺, ∂x⁺/∂x, ∂x⁺/∂p)``.
    x0 : ndarray
        Starting state (near a fixed point at ``p0``; corrected by Newton).
    p0 : float
        Starting parameter.
    options : SwitchOptions, optional
        Bounds, steps, tolerance and parameter name (defaults when None).
    direction : int, optional
        Sign (+1 or −1) of dp/ds at the start.
    period_multiple : int, optional
        Period multiple k recorded on the branch (``flow`` is then the kT map).
    progress : callable, optional
        ``progress(step, p, x)`` after every point.

    Returns
    -------
    OrbitBranch
        The continued fixed points with multipliers, stability and special points.
    """
    opt = options or SwitchOptions()
    x0 = np.asarray(x0, dtype=float).ravel()
    return _continue(flow, x0.size, x0, float(p0), p_min=opt.p_min, p_max=opt.p_max,
                     direction=direction, **_steps(opt), progress=progress, pname=opt.pname,
                     period_multiple=period_multiple)
