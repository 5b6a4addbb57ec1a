"""Backbone curves: the undamped, unforced nonlinear normal mode of one axis by harmonic balance.

The conservative periodic orbits of one axis (its modes; the other axis at its static
equilibrium, the gyroscopic coupling to it dropped — it vanishes while the other axis does not
move) satisfy, in the phase τ = ω t̂,

    ω² M s'' + K s = f_rate + f_el(s),

an autonomous problem: the frequency ω is an unknown and the time origin is free. With H
harmonics (AFT of the exact electrostatic force, :mod:`beamgyro.harmonic.core`) the unknowns
are (S, ω, ε) and the equations

    ω² (D² ⊗ M) u + ε ω (D ⊗ M) u + (I ⊗ K) u − vec(P f(E S)) = 0,
    g · b₁ = 0                       (phase condition: ẇ_c has no cos τ part),
    g · a₁ = A₁                      (amplitude parametrisation, the continuation parameter),

with g the body-centre vector (w_c = g · s). The artificial damping ε (unfolding parameter,
Muñoz-Almaraz et al. 2003) makes the conservative family a regular solution branch; it is 0 on
it. The branch starts at the linear mode about the DC equilibrium (A₁ small, ω the DC-loaded
linear frequency) and is continued with the one continuation engine until the orbit's energy
reaches ``energy_fraction`` of the way from the centre to the saddle (the homoclinic limit,
where the period → ∞) or the truncation indicator (relative size of the highest harmonic)
exceeds ``truncation_tol``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from beamgyro._core.result import Result
from beamgyro.continuation import continue_branch
from beamgyro.device import DeviceError
from beamgyro.harmonic.core import Basis, HarmonicProblem, SecondOrderSystem

__all__ = ["BackboneResult", "ConservativeSystem", "backbone", "backbone_shift",
           "conservative_backbone"]


@dataclass(frozen=True, eq=False)
class ConservativeSystem:
    """An autonomous conservative system M s̈ + K s = f(s) for backbone curves.

    Attributes
    ----------
    mass, stiffness : (n, n).
    force : ``force(s (N, n)) -> (f (N, n), ∂f/∂s (N, n, n) or factored list)``.
    rest : (n,) the static equilibrium (the centre) the family starts from.
    observable : (n,) g: the measured coordinate w = g · s (amplitude, phase condition).
    energy : optional ``energy(s (n,), ṡ (n,)) -> E`` of a state.
    domain : optional ``domain(s (N, n)) -> bool``, False where f is undefined.
    """

    mass: np.ndarray
    stiffness: np.ndarray
    force: Callable[[np.ndarray], tuple[np.ndarray, Any]]
    rest: np.ndarray
    observable: np.ndarray
    energy: Callable[[np.ndarray, np.ndarray], float] | None = None
    domain: Callable[[np.ndarray], bool] | None = None


@dataclass(frozen=True, eq=False, repr=False)
class BackboneResult(Result):
    """Frequency against amplitude of the conservative periodic orbits (nonlinear normal mode).

    Attributes
    ----------
    axis : "drive", "sense" or "" (generic systems).
    dynamic_amplitude : (max − min)/2 of w_c (or v_c) over the orbit [gap fraction].
    frequency_hz : frequency of the orbit [Hz] (nondimensional ω for generic systems).
    energy_fraction : (E − E_centre)/(E_saddle − E_centre) of each orbit (NaN without energy).
    harmonics : H.
    linear_frequency_hz : the linear (small-amplitude) frequency about the DC equilibrium.
    reference_hz : the ROM's effective drive frequency f_q (σ = f − f_q as in the responses).
    branch_amplitude, branch_frequency, branch_energy_fraction : the continued points (the
        resampled curve above interpolates them monotonically in amplitude).
    success, message : False (with the reason) when fewer than two orbits were continued;
        the message says why the continuation stopped.
    seconds : wall time of the computation [s].
    """

    axis: str
    dynamic_amplitude: np.ndarray
    frequency_hz: np.ndarray
    energy_fraction: np.ndarray
    harmonics: int
    linear_frequency_hz: float
    success: bool
    message: str
    seconds: float = 0.0
    reference_hz: float = float("nan")
    branch_amplitude: np.ndarray = field(default_factory=lambda: np.zeros(0))
    branch_frequency: np.ndarray = field(default_factory=lambda: np.zeros(0))
    branch_energy_fraction: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def amplitude_key(self) -> str:
        """JSON key of the amplitude: ``drive_dynamic_amplitude`` / ``sense_dynamic_amplitude``."""
        return f"{self.axis or 'drive'}_dynamic_amplitude"

    def to_dict(self) -> dict:
        """``{"<axis>_dynamic_amplitude": [...], "frequency_hz": [...], ...}``."""
        from beamgyro._core.serialize import jsonable

        return jsonable({
            "axis": self.axis,
            self.amplitude_key: self.dynamic_amplitude,
            "frequency_hz": self.frequency_hz,
            "energy_fraction": self.energy_fraction,
            "sigma_hz": np.asarray(self.frequency_hz) - self.reference_hz,
            "linear_frequency_hz": self.linear_frequency_hz,
            "harmonics": self.harmonics,
            "success": self.success,
            "message": self.message,
            "seconds": self.seconds,
        })

    def to_xarray(self):  # -> xarray.Dataset
        """Dataset over ``point`` (amplitude coordinate) with units in attrs."""
        from beamgyro._core.serialize import dataset, var

        ax = self.axis or "drive"
        c = "w_c" if ax == "drive" else "v_c"
        return dataset(
            {"frequency_hz": var("point", self.frequency_hz, "Hz",
                                 "frequency of the conservative periodic orbit"),
             "energy_fraction": var("point", self.energy_fraction, "1",
                                    "(E - E_centre)/(E_saddle - E_centre)"),
             "linear_frequency_hz": var((), self.linear_frequency_hz, "Hz",
                                        "linear frequency about the DC equilibrium")},
            {self.amplitude_key: var("point", self.dynamic_amplitude, "1",
                                     f"(max - min)/2 of {c} (gap fraction)")},
            attrs={"kind": "backbone", "axis": ax, "harmonics": self.harmonics,
                   "success": self.success, "message": self.message,
                   "seconds": self.seconds})


class _Backbone:
    """Residual/Jacobian of the backbone equations for the engine (z = (u, ω, ε), p = A₁)."""

    def __init__(self, sysm: ConservativeSystem, basis: Basis) -> None:
        self.cs = sysm
        m_ = np.asarray(sysm.mass, float)
        k_ = np.asarray(sysm.stiffness, float)
        n = m_.shape[0]

        def force(s: np.ndarray, tau: np.ndarray, p: float) -> tuple:
            f, jac = sysm.force(s)
            return f, jac, None

        dom = None if sysm.domain is None else (lambda s: not sysm.domain(s))
        self.hp = HarmonicProblem(SecondOrderSystem(m_, m_, k_, force, lambda p: 1.0,
                                                    lambda p: 0.0, dom), basis)
        self.n, self.size = n, self.hp.size
        self.g = np.asarray(sysm.observable, float)
        self.row_a1 = np.zeros(self.size)
        self.row_a1[n:2 * n] = self.g
        self.row_b1 = np.zeros(self.size)
        self.row_b1[2 * n:3 * n] = self.g

    def residual(self, z: np.ndarray, p: float) -> np.ndarray:
        u, om, eps = z[:-2], z[-2], z[-1]
        val = self.hp._eval(u, 0.0)
        if val is None:
            return np.full(self.size + 2, np.nan)
        hp = self.hp
        r = (om * om * hp.A2 + eps * om * hp.A1 + hp.A0) @ u - (hp.b.P @ val[0]).ravel()
        return np.concatenate([r, [self.row_b1 @ u, self.row_a1 @ u - p]])

    def jacobian(self, z: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray]:
        u, om, eps = z[:-2], z[-2], z[-1]
        val = self.hp._eval(u, 0.0)
        nz = self.size + 2
        if val is None:
            return np.full((nz, nz), np.nan), np.full(nz, np.nan)
        hp = self.hp
        j = np.zeros((nz, nz))
        j[:self.size, :self.size] = (om * om * hp.A2 + eps * om * hp.A1 + hp.A0
                                     - hp.force_jacobian(val[1]))
        j[:self.size, -2] = (2.0 * om * hp.A2 + eps * hp.A1) @ u
        j[:self.size, -1] = om * (hp.A1 @ u)
        j[-2, :self.size] = self.row_b1
        j[-1, :self.size] = self.row_a1
        jp = np.zeros(nz)
        jp[-1] = -1.0
        return j, jp


def conservative_backbone(
    system: ConservativeSystem,
    *,
    harmonics: int = 24,
    samples: int | None = None,
    amplitude_start: float = 1e-3,
    amplitude_max: float = math.inf,
    energy_range: tuple[float, float] | None = None,
    energy_fraction: float = 0.999,
    truncation_tol: float = 1e-5,
    ds_max: float = 0.02,
    max_steps: int = 2000,
    points: int = 60,
    progress: Callable[[int, float, np.ndarray], object] | None = None,
) -> tuple[dict[str, np.ndarray], str, bool]:
    """Continue the backbone of a :class:`ConservativeSystem` from its linear mode.

    Parameters
    ----------
    system : ConservativeSystem
        The conservative system.
    harmonics, samples : int, optional
        H and the AFT samples (default :func:`~beamgyro.harmonic.core.default_samples`).
    amplitude_start : float, optional
        First-harmonic amplitude A₁ of the observable at the start (the continuation
        parameter).
    amplitude_max : float, optional
        Stop when A₁ exceeds it.
    energy_range : tuple of float, optional
        (E_centre, E_saddle) for the energy fraction; None: no energy stop.
    energy_fraction : float, optional
        Stop at this fraction of the way to the homoclinic (saddle) energy.
    truncation_tol : float, optional
        Stop when the highest harmonic of w exceeds this fraction of its first (H ≥ 3 only).
    ds_max : float, optional
        Largest continuation step (in A₁ and coefficients).
    max_steps : int, optional
        Most continuation steps.
    points : int, optional
        Points of the resampled curve.
    progress : callable, optional
        ``progress(step, A₁, z)`` after every continued point.

    Returns
    -------
    curves : dict of str to ndarray
        ``amplitude`` (half peak-to-peak of the observable), ``omega`` and
        ``energy_fraction`` of the resampled curve (uniform in amplitude), the same at the
        continued points as ``branch_amplitude``, ``branch_omega``,
        ``branch_energy_fraction``, and (when a point was continued) ``omega_linear``, the
        linear frequency; ω in the time unit of the system.
    message : str
        Why the continuation stopped.
    success : bool
        True when the engine succeeded with at least two points.
    """
    basis = Basis(harmonics, samples)
    bb = _Backbone(system, basis)
    n = bb.n
    m_ = np.asarray(system.mass, float)
    k_ = np.asarray(system.stiffness, float)
    rest = np.asarray(system.rest, float)
    _, jac0 = system.force(rest[None, :])
    keff = k_ - _dense_jac(jac0, n)[0]
    lam, vec = np.linalg.eig(np.linalg.solve(m_, keff))
    i0 = int(np.argmin(lam.real))
    om0 = math.sqrt(float(lam[i0].real))
    phi = np.real(vec[:, i0])
    gphi = float(bb.g @ phi)
    if abs(gphi) < 1e-14:
        raise ValueError("the observable does not see the lowest linear mode")
    u0 = np.zeros((basis.m, n))
    u0[0] = rest
    u0[1] = phi * amplitude_start / gphi
    z0 = np.concatenate([u0.ravel(), [om0, 0.0]])

    def efrac(z: np.ndarray) -> float:
        if energy_range is None or system.energy is None:
            return math.nan
        c = z[:-2].reshape(basis.m, n)
        e0 = basis.evaluation(np.zeros(1))
        s = (e0 @ c)[0]
        v = z[-2] * (e0 @ (basis.D @ c))[0]
        ec, es = energy_range
        return (system.energy(s, v) - ec) / (es - ec)

    why = {"stop": ""}

    def inside(z: np.ndarray) -> bool:
        c = z[:-2].reshape(basis.m, n)
        w = c @ bb.g
        a1 = math.hypot(w[1], w[2])
        tail = math.hypot(w[-2], w[-1])
        if harmonics >= 3 and tail > truncation_tol * a1:
            why["stop"] = (f"truncation: harmonic {harmonics} reached {tail / a1:.2g} of the "
                           f"first (tolerance {truncation_tol:g}); more harmonics go further")
            return False
        ef = efrac(z)
        if math.isfinite(ef) and ef > energy_fraction:
            why["stop"] = f"reached {energy_fraction:g} of the homoclinic (separatrix) energy"
            return False
        return True

    res = continue_branch(bb.residual, z0, amplitude_start, jacobian=bb.jacobian, ds=ds_max / 4,
                          ds_min=1e-9, ds_max=ds_max, p_min=0.5 * amplitude_start,
                          p_max=amplitude_max, u_bounds=inside, max_steps=max_steps,
                          tol=1e-11, progress=progress, detect_loops=False)
    tau = np.linspace(0.0, 2 * math.pi, max(256, 16 * harmonics) + 1)
    ev = basis.evaluation(tau)
    amp, om, ef = [], [], []
    for z in res.u:
        w = ev @ (z[:-2].reshape(basis.m, n) @ bb.g)
        amp.append(0.5 * (w.max() - w.min()))
        om.append(z[-2])
        ef.append(efrac(z))
    amp_a, om_a, ef_a = np.array(amp), np.array(om), np.array(ef)
    message = why["stop"] or res.message
    ok = bool(res.success and res.n_points >= 2)
    if res.n_points == 0:
        return ({k: np.zeros(0) for k in ("amplitude", "omega", "energy_fraction",
                                           "branch_amplitude", "branch_omega",
                                           "branch_energy_fraction")}, message, False)
    order = np.argsort(amp_a)
    a_s = amp_a[order]
    keep = np.concatenate([[True], np.diff(a_s) > 0])
    grid = np.linspace(a_s[0], a_s[-1], points) if keep.sum() >= 2 else a_s[:1]
    if keep.sum() >= 2:
        from scipy.interpolate import PchipInterpolator

        om_g = PchipInterpolator(a_s[keep], om_a[order][keep])(grid)
        ef_g = (PchipInterpolator(a_s[keep], ef_a[order][keep])(grid)
                if np.all(np.isfinite(ef_a)) else np.full(grid.size, np.nan))
    else:
        om_g, ef_g = om_a[:1], ef_a[:1]
    return ({"amplitude": grid, "omega": om_g, "energy_fraction": ef_g,
             "branch_amplitude": amp_a, "branch_omega": om_a, "branch_energy_fraction": ef_a,
             "omega_linear": np.array(om0)}, message, ok)


def _dense_jac(jac: Any, n: int) -> np.ndarray:
    if isinstance(jac, list):
        out = np.zeros((jac[0][1].shape[0], n, n))
        for g, w in jac:
            out += w[:, None, None] * np.outer(g, g)[None]
        return out
    return np.asarray(jac)


def _axis_system(rom: Any, axis: str
                 ) -> tuple[ConservativeSystem, tuple[float, float] | None]:
    """The conservative equations of one axis (its modes), the other at static equilibrium,
    and the (centre, saddle) energies (None at zero DC voltage: a linear axis)."""
    nd, n = rom.n_drive, rom.n_dof
    idx = np.arange(nd) if axis == "drive" else np.arange(nd, n)
    s_static = np.asarray(rom.static_equilibrium_cached, float)
    k_full = rom.rate_stiffness()
    f_rate = rom.rate_force()
    mm = np.asarray(rom.mass, float)[np.ix_(idx, idx)]
    kk = np.asarray(k_full, float)[np.ix_(idx, idx)]
    fr = np.asarray(f_rate, float)[idx]
    g = np.asarray(rom.gamma if axis == "drive" else rom.chi, float)
    cf = rom.coefficients
    beta = float(cf["beta_drive"] if axis == "drive" else cf["beta_sense"])
    volt = float(rom.drive_dc if axis == "drive" else rom.sense_dc)
    v2 = volt * volt
    # the other axis' coupling through K at its static deflection (K is block-diagonal for
    # rotation about x; kept for generality)
    other = np.setdiff1d(np.arange(n), idx)
    fr = fr - np.asarray(k_full, float)[np.ix_(idx, other)] @ s_static[other]

    def force(s: np.ndarray) -> tuple[np.ndarray, list]:
        full = np.broadcast_to(s_static, (s.shape[0], n)).copy()
        full[:, idx] = s
        vw2 = v2 if axis == "drive" else rom.drive_dc**2
        vv2 = v2 if axis == "sense" else rom.sense_dc**2
        f, kw, kv = rom.electrostatic_force_samples(full, vw2, vv2)
        return f[:, idx] + fr, [(g, kw if axis == "drive" else kv)]

    def energy(s: np.ndarray, v: np.ndarray) -> float:
        return float(0.5 * v @ mm @ v + 0.5 * s @ kk @ s - fr @ s - beta * v2 / (1.0 - g @ s))

    def domain(s: np.ndarray) -> bool:
        return bool(np.max(s @ g) < 1.0)

    # centre and saddle: K q = f_r + c g, c = βV²/(1 − w)² ⇒ w = a + βV² b/(1 − w)²
    kinv = np.linalg.inv(kk)
    a, b = float(g @ kinv @ fr), float(g @ kinv @ g)
    roots = np.roots([1.0, -(2.0 + a), 1.0 + 2.0 * a, -a - beta * v2 * b])
    real = np.sort(roots[np.abs(roots.imag) < 1e-9].real)
    real = real[real < 1.0]

    def q_of(w: float) -> np.ndarray:
        return kinv @ (fr + beta * v2 / (1.0 - w) ** 2 * g)

    if v2 == 0.0:  # no electrostatic force: a linear axis, no saddle (amplitude up to the gap)
        qc = kinv @ fr
        return ConservativeSystem(mm, kk, force, qc, g, energy, domain), None
    if real.size < 2:
        raise DeviceError(f"{axis} DC voltage = {volt:g} V: no static equilibrium (at or "
                          "beyond the static pull-in)")
    qc = q_of(float(real[0]))
    e_c, e_s = energy(qc, np.zeros_like(qc)), energy(q_of(float(real[1])), np.zeros_like(qc))
    sysm = ConservativeSystem(mm, kk, force, qc, g, energy, domain)
    return sysm, (e_c, e_s)


def backbone(
    rom: Any,
    axis: str = "drive",
    *,
    points: int = 60,
    harmonics: int = 24,
    energy_fraction: float = 0.999,
    progress: Callable[[int, float, np.ndarray], object] | None = None,
) -> BackboneResult:
    """Backbone curve (undamped, unforced nonlinear normal mode) of the drive or sense axis.

    Parameters
    ----------
    rom : ReducedOrderModel
        The ROM (its DC voltage on the axis, rate stiffness; damping and forcing are
        ignored).
    axis : {"drive", "sense"}, optional
        The axis whose backbone is continued.
    points : int, optional
        Points of the returned curve (uniform in amplitude).
    harmonics : int, optional
        H of the harmonic balance (the orbits sharpen towards the homoclinic limit).
    energy_fraction : float, optional
        Stop at this fraction of the centre → saddle energy (< 1).
    progress : callable, optional
        ``progress(step, A₁, z)`` after every continued point.

    Returns
    -------
    BackboneResult
        amplitude = (max − min)/2 of w_c (v_c) [gap fraction], frequency [Hz]; at A → 0 the
        frequency is the DC-loaded linear frequency of the axis.
    """
    from beamgyro.structure.groups import check_axis

    axis = check_axis(axis)
    if not 0.0 < energy_fraction < 1.0:
        raise DeviceError(f"energy_fraction = {energy_fraction!r}: must be in (0, 1)")
    if isinstance(points, bool) or not isinstance(points, int) or not 4 <= points <= 2000:
        raise DeviceError(f"points = {points!r}: must be an integer in [4, 2000]")
    if isinstance(harmonics, bool) or not isinstance(harmonics, int) or not 1 <= harmonics <= 64:
        raise DeviceError(f"harmonics = {harmonics!r}: must be an integer in [1, 64]")
    t0 = time.perf_counter()
    sysm, erange = _axis_system(rom, axis)
    try:
        a_max = math.inf if erange is not None else 0.9 * (1.0 - float(sysm.observable
                                                                      @ sysm.rest))
        curves, msg, ok = conservative_backbone(
            sysm, harmonics=harmonics, energy_range=erange, energy_fraction=energy_fraction,
            points=points, progress=progress, amplitude_start=1e-3, amplitude_max=a_max)
    except KeyboardInterrupt:  # pragma: no cover - the engine catches it
        curves, msg, ok = {}, "interrupted", False
    hz = rom.groups.hz_from_nondim
    om_lin = float(curves.get("omega_linear", math.nan))
    if ok and "truncation" in msg:
        msg = f"{msg} (energy fraction reached {np.nanmax(curves['energy_fraction']):.3g})"
    return BackboneResult(
        axis=axis, dynamic_amplitude=curves.get("amplitude", np.zeros(0)),
        frequency_hz=np.array([hz(float(w)) for w in curves.get("omega", [])]),
        energy_fraction=curves.get("energy_fraction", np.zeros(0)), harmonics=harmonics,
        linear_frequency_hz=hz(om_lin) if math.isfinite(om_lin) else math.nan,
        success=ok, message=msg, seconds=time.perf_counter() - t0,
        reference_hz=float(rom.effective_frequencies_hz()[0]),
        branch_amplitude=curves.get("branch_amplitude", np.zeros(0)),
        branch_frequency=np.array([hz(float(w)) for w in curves.get("branch_omega", [])]),
        branch_energy_fraction=curves.get("branch_energy_fraction", np.zeros(0)))


def backbone_shift(rom: Any, amplitude: float, axis: str = "drive", *,
                   harmonics: int = 24) -> tuple[float, float]:
    """Backbone frequency of one axis at one dynamic amplitude, and its shift from linear.

    The conservative orbits of :func:`backbone` are continued from the linear mode only as
    far as the amplitude needs (first-harmonic amplitude up to 1.5 ``amplitude`` + 0.01, or
    the homoclinic limit) and the frequency at ``amplitude`` is the monotone (PCHIP)
    interpolation of the continued points in (max − min)/2 of w_c (v_c).

    Parameters
    ----------
    rom : ReducedOrderModel
        The ROM at the operating point (its DC voltage on the axis).
    amplitude : float
        Dynamic amplitude (max − min)/2 of the body-centre deflection [gap fraction], >= 0.
    axis : {"drive", "sense"}, optional
        The axis.
    harmonics : int, optional
        H of the harmonic balance.

    Returns
    -------
    frequency_hz : float
        Backbone frequency at ``amplitude`` [Hz] (the linear one at 0).
    shift_hz : float
        ``frequency_hz`` minus the ROM's linear frequency about the DC equilibrium [Hz]
        (negative: softening).

    Raises
    ------
    DeviceError
        For a negative or non-finite amplitude, or one the conservative orbits do not reach
        (beyond the homoclinic orbit: the axis pulls in dynamically first).
    """
    from beamgyro.device import check_number
    from beamgyro.structure.groups import check_axis

    axis = check_axis(axis)
    amp = check_number("amplitude", amplitude, nonnegative=True, high=1.0)
    sysm, erange = _axis_system(rom, axis)
    hz = rom.groups.hz_from_nondim
    if amp == 0.0:
        curves, _, _ = conservative_backbone(sysm, harmonics=harmonics, energy_range=erange,
                                             amplitude_max=2e-3, points=4)
        om = float(curves["omega_linear"])
        return hz(om), 0.0
    a_cap = 1.5 * amp + 0.01
    if erange is None:
        a_cap = min(a_cap, 0.9 * (1.0 - float(sysm.observable @ sysm.rest)))
    start = min(1e-3, 0.5 * amp)
    curves, msg, ok = conservative_backbone(sysm, harmonics=harmonics, energy_range=erange,
                                            amplitude_start=start, amplitude_max=a_cap,
                                            points=8)
    a_b = np.asarray(curves["branch_amplitude"], float)
    om_b = np.asarray(curves["branch_omega"], float)
    if a_b.size < 2 or not a_b.max() >= amp:
        reach = float(a_b.max()) if a_b.size else 0.0
        raise DeviceError(f"amplitude = {amp:g}: beyond the {axis} backbone of this operating "
                          f"point (the conservative orbits reach {reach:.4g} gap: {msg})")
    order = np.argsort(a_b)
    a_s, om_s = a_b[order], om_b[order]
    keep = np.concatenate([[True], np.diff(a_s) > 0])
    om_lin = float(curves["omega_linear"])
    a_k = np.concatenate([[0.0], a_s[keep]]) if a_s[0] > 0 else a_s[keep]
    om_k = np.concatenate([[om_lin], om_s[keep]]) if a_s[0] > 0 else om_s[keep]
    from scipy.interpolate import PchipInterpolator

    om = float(PchipInterpolator(a_k, om_k)(amp))
    return hz(om), hz(om) - hz(om_lin)
