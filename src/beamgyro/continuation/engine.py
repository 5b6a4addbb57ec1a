"""Pseudo-arclength continuation of a branch: predictor, corrector, step control, events.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from beamgyro.continuation.corrector import _Solver
from beamgyro.continuation.events import _classify, _locate_event
from beamgyro.continuation.results import (
    ContinuationResult,
    CorrectorFn,
    JacobianFn,
    ResidualFn,
    SpecialPoint,
    StabilityFn,
)
from beamgyro.continuation.stability import _stability_info


def continue_branch(
    residual: ResidualFn,
    u0: np.ndarray,
    p0: float,
    *,
    jacobian: JacobianFn | None = None,
    stability: StabilityFn | None = None,
    stability_kind: str = "continuous",
    ds: float = 1e-2,
    ds_min: float = 1e-8,
    ds_max: float = 1e-1,
    direction: int = +1,
    p_min: float = -math.inf,
    p_max: float = math.inf,
    u_bounds: Callable[[np.ndarray], bool] | None = None,
    max_steps: int = 1000,
    tol: float = 1e-10,
    max_newton: int = 12,
    locate_special_points: bool = True,
    progress: Callable[[int, float, np.ndarray], object] | None = None,
    parameter_scale: float = 1.0,
    max_turn: float = 0.35,
    fd_method: str = "central",
    detect_loops: bool = True,
    corrector: CorrectorFn | None = None,
) -> ContinuationResult:
    """Trace the solution branch of ``residual(u, p) = 0`` by pseudo-arclength continuation.

    Parameters
    ----------
    residual : callable
        ``residual(u, p) -> ndarray (n,)``. May raise or return NaN where it cannot be
        evaluated; the step is then rejected (and the run ends with a partial branch if the
        step length cannot be reduced further).
    u0 : array_like, shape (n,)
        State on or near the branch; it is first corrected by Newton at fixed ``p0``.
    p0 : float
        Starting parameter value (must lie in ``[p_min, p_max]``).
    jacobian : callable, optional
        ``jacobian(u, p) -> (J_u (n, n), J_p (n,))``. Always called right after
        ``residual(u, p)`` with the same arguments. Finite differences if ``None``.
    stability : callable, optional
        ``stability(u, p, J_u) -> eigenvalues`` (continuous kind) or multipliers (discrete
        kind). ``J_u`` is the Jacobian of the residual at (numerically at) the point.
    stability_kind : {"continuous", "discrete"}
        Stable iff all ``Re(lambda) < 0``, resp. all ``|mu| < 1``.
    ds, ds_min, ds_max : float
        Initial, minimal and maximal step length in the scaled arclength
        ``ds^2 = |du|^2 + (dp / parameter_scale)^2``.
    direction : {+1, -1}
        Sign of ``dp/ds`` at the start.
    p_min, p_max : float
        Parameter bounds. When a step leaves them, the last point is corrected at the bound
        exactly and the run stops with ``success=True``.
    u_bounds : callable, optional
        ``u_bounds(u) -> bool``; ``False`` stops the run before that point is stored
        (``success=True``, the message says so).
    max_steps : int
        Maximal number of continuation steps.
    tol : float
        Newton tolerance: ``max|dz| <= tol * (1 + max|z|)``.
    max_newton : int
        Maximal Newton iterations per correction.
    locate_special_points : bool
        Locate folds and stability changes accurately (else linear interpolation between
        the bracketing points is reported, with ``eigenvalues=None``).
    progress : callable, optional
        ``progress(step, p, u)`` called after every stored point (``step = 0`` for the
        start). It may raise ``KeyboardInterrupt`` to stop the run.
    parameter_scale : float
        Typical magnitude of parameter changes relative to state changes; the arclength
        uses ``p / parameter_scale``.
    max_turn : float
        Maximal angle (radians) between consecutive tangents; larger turns are rejected and
        the step halved (unless already at ``ds_min``).
    fd_method : {"central", "forward"}
        Finite-difference scheme when ``jacobian`` is ``None``.
    detect_loops : bool
        Stop when the branch returns to its starting point (isolas).
    corrector : callable, optional
        ``corrector(z_guess, z_ref, border, s, max_dev, final_jacobian) -> (z, J_u, J_q,
        iterations, reason)`` in the scaled variables ``z = (u, p / parameter_scale)``:
        replaces the Newton corrector on the bordered system ``[R(z) = 0; border . (z -
        z_ref) = s]`` (e.g. a quasi-Newton corrector with cheaper residuals; same contract
        as the built-in one: ``z`` is ``None`` on failure, ``reason`` says why, the Jacobians
        are exact ones within ``tol`` of ``z``, of ``z`` itself if ``final_jacobian``). The
        start correction and the tangents use ``residual`` / ``jacobian``.

    Returns
    -------
    ContinuationResult
        The branch computed so far. Failures of the corrector, errors raised by the
        callbacks and ``KeyboardInterrupt`` never propagate; they end the run with
        ``success=False`` and an explanatory ``message`` (``"interrupted"`` for
        ``KeyboardInterrupt``).
    """
    u0 = np.array(u0, dtype=float).ravel()
    n = u0.size
    if stability_kind not in ("continuous", "discrete"):
        raise ValueError("stability_kind must be 'continuous' or 'discrete'")
    if fd_method not in ("central", "forward"):
        raise ValueError("fd_method must be 'central' or 'forward'")
    if direction == 0 or not math.isfinite(direction):
        raise ValueError("direction must be +1 or -1")
    if not (0.0 < ds_min <= ds_max) or parameter_scale <= 0.0:
        raise ValueError("need 0 < ds_min <= ds_max and parameter_scale > 0")
    ds = min(max(abs(float(ds)), ds_min), ds_max)
    scale = float(parameter_scale)
    solver = _Solver(residual, jacobian, n, scale, float(tol), int(max_newton), fd_method,
                     corrector)
    cos_turn = math.cos(max_turn)
    cos_grow = math.cos(0.5 * max_turn)

    zs: list[np.ndarray] = []
    ts: list[np.ndarray] = []
    eigs: list[np.ndarray] = []
    infos: list[tuple[bool, int, np.ndarray]] = []
    specials: list[SpecialPoint] = []
    state = {"n_steps": 0, "n_rejected": 0}

    def build(success: bool, message: str) -> ContinuationResult:
        if zs:
            Z = np.array(zs)
            T = np.array(ts)
        else:
            Z = np.empty((0, n + 1))
            T = np.empty((0, n + 1))
        return ContinuationResult(
            u=Z[:, :n].copy(),
            parameter=Z[:, n] * scale,
            stable=None if stability is None else np.array([i[0] for i in infos], dtype=bool),
            eigenvalues=None if stability is None else list(eigs),
            tangent=T,
            special_points=list(specials),
            success=success,
            message=message,
            n_steps=state["n_steps"],
            n_newton_iterations=solver.n_newton,
            n_corrections=solver.n_corrections,
            n_rejected=state["n_rejected"],
        )

    def eval_stability(z: np.ndarray, ju: np.ndarray) -> np.ndarray:
        return np.asarray(stability(z[:n].copy(), solver.p_of(z), ju.copy()))

    try:
        return _run(
            solver,
            u0,
            float(p0),
            stability,
            stability_kind,
            ds,
            ds_min,
            ds_max,
            direction,
            p_min,
            p_max,
            u_bounds,
            max_steps,
            locate_special_points,
            progress,
            cos_turn,
            cos_grow,
            detect_loops,
            zs,
            ts,
            eigs,
            infos,
            specials,
            state,
            build,
            eval_stability,
        )
    except KeyboardInterrupt:
        # callbacks run only between complete appends, so the stored lists are consistent
        state["n_steps"] = max(len(zs) - 1, 0)
        return build(False, "interrupted")


def _run(
    solver: _Solver,
    u0: np.ndarray,
    p0: float,
    stability: StabilityFn | None,
    kind: str,
    ds: float,
    ds_min: float,
    ds_max: float,
    direction: float,
    p_min: float,
    p_max: float,
    u_bounds: Callable[[np.ndarray], bool] | None,
    max_steps: int,
    locate: bool,
    progress: Callable[[int, float, np.ndarray], object] | None,
    cos_turn: float,
    cos_grow: float,
    detect_loops: bool,
    zs: list[np.ndarray],
    ts: list[np.ndarray],
    eigs: list[np.ndarray],
    infos: list[tuple[bool, int, np.ndarray]],
    specials: list[SpecialPoint],
    state: dict[str, int],
    build: Callable[[bool, str], ContinuationResult],
    eval_stability: Callable[[np.ndarray, np.ndarray], np.ndarray],
) -> ContinuationResult:
    n = solver.n
    scale = solver.scale

    def callback_error(name: str, exc: Exception) -> ContinuationResult:
        return build(False, f"{name} callback raised {type(exc).__name__}: {exc}")

    # ---------------------------------------------------------------- starting point
    if not (p_min <= p0 <= p_max):
        return build(False, f"p0={p0:.9g} outside [p_min, p_max]")
    z, ju, jq, reason = solver.correct_fixed_parameter(u0, p0 / scale)
    if z is None:
        return build(False, f"initial correction at p0={p0:.9g} failed: {reason}")
    try:
        _, _, vh = np.linalg.svd(np.column_stack([ju, jq]))
    except np.linalg.LinAlgError as exc:
        return build(False, f"initial tangent failed: {exc}")
    t = vh[-1].copy()
    sgn = 1.0 if direction > 0 else -1.0
    if t[n] * sgn < 0.0 or (t[n] == 0.0 and sgn < 0.0):
        t = -t
    if u_bounds is not None:
        try:
            inside = bool(u_bounds(z[:n].copy()))
        except Exception as exc:  # noqa: BLE001
            return callback_error("u_bounds", exc)
        if not inside:
            return build(False, "initial point violates u_bounds")
    if stability is not None:
        try:
            ev = eval_stability(z, ju)
        except Exception as exc:  # noqa: BLE001
            return callback_error("stability", exc)
        info = _stability_info(ev, kind)
    zs.append(z)
    ts.append(t)
    if stability is not None:
        eigs.append(ev)
        infos.append(info)
    if progress is not None:
        try:
            progress(0, solver.p_of(z), z[:n].copy())
        except Exception as exc:  # noqa: BLE001
            return callback_error("progress", exc)

    z_start, t_start = z, t
    q_sign = 1.0 if t[n] >= 0.0 else -1.0  # last nonzero sign of dq/ds
    q_lo, q_hi = p_min / scale, p_max / scale

    # ---------------------------------------------------------------- main loop
    while state["n_steps"] < max_steps:
        # ---- predictor / corrector with step control
        while True:
            z_pred = z + ds * t
            z_new, ju_n, jq_n, nit, reason = solver.correct(z_pred, z, t, ds, max_dev=ds)
            t_new = None
            if z_new is not None:
                try:
                    t_new = solver.tangent(ju_n, jq_n, t)
                except np.linalg.LinAlgError:
                    reason = "singular bordered Jacobian for the tangent"
                if t_new is not None and float(t_new @ t) < cos_turn and ds > ds_min:
                    reason = "tangent turned too much"
                    t_new = None
            if t_new is not None:
                break
            state["n_rejected"] += 1
            if ds <= ds_min:
                return build(False, f"corrector failed at ds={ds:.3g}: {reason}")
            ds = max(0.5 * ds, ds_min)
        s_new = ds

        # ---- parameter bounds: final correction on the bound
        hit_bound = None
        if z_new[n] > q_hi or z_new[n] < q_lo:
            qb = q_hi if z_new[n] > q_hi else q_lo
            hit_bound = qb * scale
            frac = (qb - z[n]) / (z_new[n] - z[n])
            z_guess = z + frac * (z_new - z)
            z_b, ju_b, jq_b, _, reason = solver.correct(
                z_guess, z, solver.e_last, qb - z[n], max_dev=2.0 * ds
            )
            t_b = None
            if z_b is not None:
                try:
                    t_b = solver.tangent(ju_b, jq_b, t)
                except np.linalg.LinAlgError:
                    t_b = None
            if t_b is None:
                return build(
                    True,
                    f"reached parameter bound {hit_bound:.9g} "
                    f"(final correction at the bound failed: {reason})",
                )
            z_b = z_b.copy()
            z_b[n] = qb  # exact (it already equals qb up to rounding)
            z_new, ju_n, jq_n, t_new = z_b, ju_b, jq_b, t_b
            s_new = float(t @ (z_new - z))
            if s_new <= 1e-3 * ds_min:  # started on the bound, heading out
                return build(True, f"reached parameter bound {hit_bound:.9g}")

        # ---- state bounds
        if u_bounds is not None:
            try:
                inside = bool(u_bounds(z_new[:n].copy()))
            except Exception as exc:  # noqa: BLE001
                return callback_error("u_bounds", exc)
            if not inside:
                return build(True, f"u_bounds returned False at p={solver.p_of(z_new):.9g}")

        # ---- stability
        if stability is not None:
            try:
                ev_new = eval_stability(z_new, ju_n)
            except Exception as exc:  # noqa: BLE001
                return callback_error("stability", exc)
            info_new = _stability_info(ev_new, kind)

        # ---- events between the last point and the new one
        i = len(zs) - 1
        new_sign = q_sign if t_new[n] == 0.0 else (1.0 if t_new[n] > 0.0 else -1.0)
        fold = new_sign != q_sign
        try:
            if fold:
                specials.append(
                    _locate_event(
                        solver,
                        "fold",
                        i,
                        z,
                        t,
                        z_new,
                        s_new,
                        t[n],
                        t_new[n],
                        None,
                        stability,
                        kind,
                        locate,
                        eval_stability,
                    )
                )
            if stability is not None:
                for ev_kind, k in _classify(infos[-1], info_new, kind, fold):
                    specials.append(
                        _locate_event(
                            solver,
                            ev_kind,
                            i,
                            z,
                            t,
                            z_new,
                            s_new,
                            infos[-1][2][k],
                            info_new[2][k],
                            k,
                            stability,
                            kind,
                            locate,
                            eval_stability,
                        )
                    )
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # noqa: BLE001 - stability callback during location
            return callback_error("stability", exc)
        q_sign = new_sign

        # ---- store
        zs.append(z_new)
        ts.append(t_new)
        if stability is not None:
            eigs.append(ev_new)
            infos.append(info_new)
        state["n_steps"] += 1
        if progress is not None:
            try:
                progress(state["n_steps"], solver.p_of(z_new), z_new[:n].copy())
            except Exception as exc:  # noqa: BLE001
                return callback_error("progress", exc)
        if hit_bound is not None:
            return build(True, f"reached parameter bound {hit_bound:.9g}")

        # ---- closed loop (isola) detection
        if detect_loops and state["n_steps"] >= 3:
            d = z_new - z
            dd = float(d @ d)
            if dd > 0.0:
                tau = min(max(float((z_start - z) @ d) / dd, 0.0), 1.0)
                dist = float(np.linalg.norm(z + tau * d - z_start))
                if dist < 0.1 * math.sqrt(dd) and float(d @ t_start) > 0.9 * math.sqrt(dd):
                    return build(True, "closed loop: the branch returned to its starting point")

        # ---- step-size control
        cos_t = float(t_new @ t)
        if nit <= 3 and cos_t > cos_grow:
            ds = min(1.5 * ds, ds_max)
        elif nit >= 6:
            ds = max(0.7 * ds, ds_min)
        z, t = z_new, t_new

    return build(True, "max_steps reached")


