"""Periodic orbits of the gyroscope ROM at one (σ, V_AC): linear seed, Newton, every orbit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from beamgyro._core.result import Result
from beamgyro.device import DeviceError, check_number
from beamgyro.numerics.orbit import PeriodicOrbit
from beamgyro.rom.linear import forced_response, steady_state
from beamgyro.shooting.extremes import hermite_extremes
from beamgyro.shooting.flow import RomData, RomFlow, ShootingOptions, shooting_options
from beamgyro.shooting.generic import Contact, _continue, _newton, _settle, floquet_multipliers

# =============================================================================================
# the gyroscope ROM: orbits
# =============================================================================================
Orbit = PeriodicOrbit
"""Former name of the ROM's periodic-orbit result.

Now :class:`~beamgyro.numerics.orbit.PeriodicOrbit`, shared with attractor classification and
noise."""


@dataclass(frozen=True, eq=False, repr=False)
class OrbitsResult(Result):
    """Every periodic orbit found at one point (σ, V_AC) (``beamgyro orbit``).

    Attributes
    ----------
    sigma_hz : float
        Detuning σ [Hz].
    vac_v : float
        AC drive amplitude [V].
    orbits : list of PeriodicOrbit
        The orbits, sorted by ``drive_max``.
    success, message : bool, str
        Outcome.
    seconds : float
        Wall time [s].
    """

    sigma_hz: float
    vac_v: float
    orbits: list[Orbit]
    success: bool
    message: str
    seconds: float = 0.0

    def to_dict(self) -> dict:
        """``{"orbits": [...], "sigma_hz": ..., "vac_v": ..., "success": ..., ...}``."""
        return {"sigma_hz": self.sigma_hz, "vac_v": self.vac_v,
                "orbits": [o.to_dict() for o in self.orbits], "success": self.success,
                "message": self.message, "seconds": self.seconds}

    def to_xarray(self) -> Any:
        """Every orbit along an ``orbit`` dimension (samples along ``sample``, NaN-padded to
        the longest orbit; ``t_hat`` is a per-orbit variable). Units in ``attrs``."""
        from beamgyro._core.serialize import PHASE, dataset, var

        k = max((o.t.size for o in self.orbits), default=0)
        m = max((np.asarray(o.multipliers).size for o in self.orbits), default=0)

        def padded(rows: list[np.ndarray], width: int, dtype: Any = float) -> np.ndarray:
            out = np.full((len(rows), width), np.nan, dtype=dtype)
            for i, r in enumerate(rows):
                out[i, : r.size] = r
            return out

        names = ("w_c", "w_c_dot", "v_c", "v_c_dot")
        data = {name: var(("orbit", "sample"), padded([o.samples[:, i] for o in self.orbits], k),
                          "1", f"body-centre {lab} over the orbit")
                for i, (name, lab) in enumerate(zip(names, PHASE, strict=True))}
        data["t_hat"] = var(("orbit", "sample"), padded([o.t for o in self.orbits], k), "1",
                            "nondimensional time t/kappa along each orbit")
        mu = padded([np.asarray(o.multipliers, complex) for o in self.orbits], m, complex)
        data["multiplier_real"] = var(("orbit", "multiplier"), mu.real, "1",
                                      "Floquet multiplier (real)")
        data["multiplier_imag"] = var(("orbit", "multiplier"), mu.imag, "1",
                                      "Floquet multiplier (imag)")
        for key in ("drive_max", "drive_min", "sense_max", "sense_min",
                    "drive_dynamic_amplitude", "sense_dynamic_amplitude"):
            data[key] = var("orbit", [getattr(o, key) for o in self.orbits], "1",
                            key.replace("_", " ") + " (gap fraction)")
        data["stable"] = var("orbit", [int(o.stable) for o in self.orbits], "1",
                             "1 = all Floquet multipliers inside the unit circle")
        data["initial_center_state"] = var(
            ("orbit", "component"), np.array([o.center_state for o in self.orbits]).reshape(
                len(self.orbits), 4), "1", "body-centre state at forcing phase 0")
        coords = {"component": ("component", list(PHASE), {"units": "",
                                                            "long_name": "body-centre state"})}
        attrs = {"kind": "periodic orbits", "sigma_hz": self.sigma_hz, "vac_v": self.vac_v,
                 "success": bool(self.success), "message": self.message,
                 "outcomes": ", ".join(o.outcome for o in self.orbits)}
        return dataset(data, coords, attrs)


def _check_rom(rom: Any) -> None:
    if not hasattr(rom, "rhs") or not hasattr(rom, "gamma"):
        raise TypeError(f"rom = {type(rom).__name__}: must be a ReducedOrderModel")


def _check_vac(vac: float) -> float:
    vac = check_number("vac", vac)
    if vac < 0:
        raise DeviceError(f"vac = {vac!r}: must be >= 0 V")
    return vac


def linear_orbit(rom: Any, sigma_hz: float, vac: float | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forced response of the ROM linearised about its static equilibrium (small-V_AC limit).

    The static equilibrium s_s at V_DC, the tangent stiffness K_t = K_eff − ∂f_el/∂s and the
    first-harmonic forcing 2 V_DC V_AC ∂f_el/∂(V²) give s(t̂) = s_s + Re(X e^{iΩ̂_e t̂}) with
    (K_t − Ω̂_e² M + iΩ̂_e C_eff) X = F (thesis eqs. 3.48-3.49 with damping and forcing; the V_AC²
    terms are dropped): :func:`beamgyro.rom.linear.forced_response`.

    Parameters
    ----------
    rom : ReducedOrderModel
        The model.
    sigma_hz : float
        Detuning σ [Hz] from the effective drive frequency.
    vac : float, optional
        AC amplitude [V] (default: the ROM's).

    Returns
    -------
    x0 : ndarray
        The (2n,) state at forcing phase 0 (an initial guess for shooting).
    static : ndarray
        The (n,) static equilibrium s_s.
    X : ndarray
        The (n,) complex modal amplitudes; abs(γ·X_q) is the linear drive dynamic amplitude.
    """
    s0 = rom.static_equilibrium_cached
    om = rom.groups.nondim_from_hz(rom.effective_frequencies_hz()[0] + sigma_hz)
    amp = forced_response(rom, om, vac)
    return steady_state(amp, om, s0), s0, amp


def _build_orbit(flow: RomFlow, x: np.ndarray, p: float, phi: np.ndarray | None, outcome: str,
                 message: str, it: int, rn: float, samples: int) -> Orbit:
    d = flow.d
    sigma, vac = flow.point(p)
    n = x.size
    period = flow.period(p)
    wc0, vc0 = d.center(x)
    center = np.array([wc0, float(d.gamma @ x[d.n: d.n + d.nd]), vc0,
                       float(d.chi @ x[d.n + d.nd:])], dtype=float)
    ok = outcome == "converged"
    if phi is None:
        phi = np.full((n, n), np.nan)
    mu = floquet_multipliers(phi) if np.all(np.isfinite(phi)) else np.full(n, np.nan, complex)
    t = np.empty(0)
    body = np.empty((0, 4))
    traj = None
    ext = (math.nan,) * 4
    if ok:
        try:
            t, traj, dtraj = flow.trajectory(x, p, samples)
            drive, sense = d.center(traj)
            drive_dot, sense_dot = d.center(traj[:, d.n:])
            ddrive, dsense = d.center(dtraj)
            body = np.column_stack([drive, drive_dot, sense, sense_dot])
            ext = (*hermite_extremes(t, drive, ddrive), *hermite_extremes(t, sense, dsense))
        except Contact as exc:
            ok, outcome, message = False, "contact", str(exc)
    return PeriodicOrbit(
        state=x.copy(), center_state=center, sigma_hz=float(sigma), vac_v=float(vac),
        frequency_hz=d.f_q + float(sigma), period=period, multipliers=mu, monodromy=phi,
        stable=bool(ok and np.all(np.abs(mu) < 1.0)), t=t, samples=body, drive_max=ext[0],
        drive_min=ext[1], sense_max=ext[2], sense_min=ext[3], outcome=outcome, success=ok,
        message=message, n_iterations=it, residual_norm=rn, source="shooting",
        trajectory=traj)


def _center_to_state(data: RomData, center: np.ndarray, rom: Any) -> np.ndarray:
    """(w_c, ẇ_c, v_c, v̇_c) → (q, p, q̇, ṗ) (single mode per axis; the rest at rest/static)."""
    center = np.asarray(center, dtype=float).ravel()
    if center.size != 4:
        raise DeviceError(f"initial = {center.tolist()}: needs 4 values (w_c, ẇ_c, v_c, v̇_c)")
    if not np.all(np.isfinite(center)):
        raise DeviceError(f"initial = {center.tolist()}: values must be finite")
    if center[0] >= 1 or center[2] >= 1:
        raise DeviceError(f"initial = {center.tolist()}: w_c and v_c must be < 1 (the gap)")
    n, nd = data.n, data.nd
    x = np.zeros(2 * n)
    x[:n] = rom.static_equilibrium_cached
    # put the body-centre values on the first mode of each axis
    g0, c0 = data.gamma[0], data.chi[0]
    x[0] += (center[0] - float(data.gamma @ x[:nd])) / g0
    x[nd] += (center[2] - float(data.chi @ x[nd:n])) / c0
    x[n] = center[1] / g0
    x[n + nd] = center[3] / c0
    return x


def periodic_orbit(
    rom: Any,
    sigma_hz: float,
    vac: float | None = None,
    *,
    initial: np.ndarray | None = None,
    initial_center: np.ndarray | None = None,
    **options: Any,
) -> Orbit:
    """One periodic orbit of the ROM at (σ, V_AC) by shooting from an initial guess.

    Parameters
    ----------
    rom : ReducedOrderModel
        The model.
    sigma_hz : float
        Detuning σ [Hz] from f_q (forcing frequency f_q + σ).
    vac : float, optional
        AC amplitude [V] (default: the ROM's).
    initial : ndarray, optional
        Guess of x(0) = (q, p, q̇, ṗ) (modal, nondimensional time); default: the linear forced
        response (:func:`linear_orbit`, with a V_AC ramp if Newton fails from it). Newton
        starts from the guess; if it does not converge, the motion from the guess is
        integrated forward (long-time integration, thesis §5.6.2) until Newton converges on
        the orbit it settles on, or until contact (``outcome="contact"``).
    initial_center : ndarray, optional
        The same as body-centre values (w_c, ẇ_c, v_c, v̇_c) at forcing phase 0, velocities
        in nondimensional time.
    **options
        :class:`ShootingOptions` fields.

    Returns
    -------
    PeriodicOrbit
        With ``outcome="contact"`` when Newton is driven to the electrode (no crash).
    """
    _check_rom(rom)
    opts = shooting_options(**options)
    sigma_hz = check_number("sigma_hz", sigma_hz)
    vac = _check_vac(rom.drive_ac if vac is None else vac)
    data = RomData(rom, opts.contact)
    if data.f_q + sigma_hz <= 0:
        raise DeviceError(f"sigma_hz = {sigma_hz}: the forcing frequency f_q + σ must be > 0")
    flow = RomFlow(data, "sigma_hz", vac, opts)
    if initial_center is not None:
        x0 = _center_to_state(data, initial_center, rom)
    elif initial is not None:
        x0 = np.asarray(initial, dtype=float).ravel()
        if x0.size != 2 * data.n:
            raise DeviceError(f"initial = {x0.tolist()}: needs {2 * data.n} values")
    else:
        # linear forced response as the guess; if Newton fails, ramp V_AC up from 0 at this σ
        start, msg0 = start_orbit(flow, sigma_hz, opts)
        if start is None:
            x0 = linear_orbit(rom, sigma_hz, vac)[0]
            return _build_orbit(flow, x0, sigma_hz, None, "no-convergence", msg0, 0, math.nan,
                                opts.samples)
        x0 = start
    x, phi, rn, it, outcome, msg = _settle(flow, x0, sigma_hz, opts.continuation.tol,
                                              opts.max_iter)
    return _build_orbit(flow, x, sigma_hz, phi, outcome, msg, it, rn, opts.samples)


def _same_orbit(a: np.ndarray, b: np.ndarray) -> bool:
    return float(np.max(np.abs(a - b))) <= 1e-6 * (1.0 + float(np.max(np.abs(a))))


def start_orbit(flow: RomFlow, p: float, opts: ShootingOptions,
                avoid: np.ndarray | None = None) -> tuple[np.ndarray | None, str]:
    """Periodic orbit at the branch start: linear guess + Newton, else a V_AC ramp from 0.

    Parameters
    ----------
    flow : RomFlow
        The period map.
    p : float
        The parameter value of the start.
    opts : ShootingOptions
        Newton tolerance and iterations.
    avoid : ndarray, optional
        An orbit already known at p (the end of another branch); a start converging to it is
        rejected in favour of the ramp.

    Returns
    -------
    tuple
        (initial state of the orbit or None, message).
    """
    d = flow.d
    sigma, vac = flow.point(p)
    x0 = linear_orbit(d.rom, sigma, vac)[0]
    x, phi, _, _, outcome, msg = _newton(flow, x0, p, opts.continuation.tol, opts.max_iter)
    if outcome == "converged" and (avoid is None or not _same_orbit(x, avoid)):
        return x, msg
    if outcome == "converged":
        msg = "the linear guess converges to the orbit already on the first branch"
    if flow.pname == "vac_v":
        return None, msg
    # ramp V_AC from 0 at this σ (force-response) and take its end point
    ramp = RomFlow(d, "vac_v", sigma, opts)
    ramp.n_steps = flow.n_steps
    br = _continue(ramp, 2 * d.n, np.concatenate([d.rom.static_equilibrium_cached,
                                                  np.zeros(d.n)]), 0.0,
                   p_min=-1e-12, p_max=vac, direction=1, ds=0.05,
                   ds_min=opts.continuation.ds_min, ds_max=0.2,
                   max_steps=opts.continuation.max_steps, parameter_scale=0.5,
                   tol=opts.continuation.tol, pname="vac_v")
    if br.outcome == "bound" and abs(br.parameter[-1] - vac) < 1e-9:
        x = br.state[-1].copy()
        if avoid is None or not _same_orbit(x, avoid):
            return x, "started from a V_AC ramp"
        return None, f"{msg}; the V_AC ramp ends on the same orbit"
    return None, f"{msg}; V_AC ramp: {br.message}"
