"""The gyroscope ROM as a forced system: shooting options and the compiled / SciPy period maps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Literal

import numpy as np

from beamgyro.continuation.options import (
    CONTINUATION_NAMES,
    ContinuationOptions,
    embeds_continuation,
)
from beamgyro.device import DeviceError
from beamgyro.shooting.generic import _TWO_PI, Contact, ForcedSystem, Method, _ScipyFlow

# =============================================================================================
# the gyroscope ROM: compiled and SciPy flows
# =============================================================================================
SHOOTING_CONTINUATION = ContinuationOptions()
"""The shooting methods' continuation defaults (``ds``, ``ds_max`` None: 0.02, 0.08)."""


@embeds_continuation(SHOOTING_CONTINUATION, CONTINUATION_NAMES)
@dataclass(frozen=True)
class ShootingOptions:
    """Numerical options of the ROM shooting (all optional keyword arguments).

    Attributes
    ----------
    method : "compiled" (numba, default) or "scipy" (reference path).
    n_steps : Runge-Kutta steps per forcing period (compiled path); raised automatically for
        orbits close to contact and, with N > 1 modes per axis, to π ω̂_max / Ω̂_e (stability of
        the explicit steps for the highest mode).
    rtol, atol : solve_ivp tolerances (scipy path).
    max_iter : Newton iterations of a single orbit.
    continuation : the continuation settings
        (:class:`~beamgyro.continuation.options.ContinuationOptions`; its ``tol`` is also the
        Newton tolerance of a single orbit). Its fields are accepted as flat keywords and
        read back as attributes: ``tol`` (Newton tolerance, relative step size, 1e-10),
        ``ds``, ``ds_min``, ``ds_max`` (arclength steps scaled by ``parameter_scale``;
        ``ds``, ``ds_max`` default to 0.02, 0.08), ``parameter_scale`` (parameter unit in
        the arclength, default: the bandwidth f_q/Q_D in Hz for σ, 0.5 V for V_AC),
        ``max_steps`` (per branch, 3000), ``two_sided`` (also continue from the other end of
        the range when the first branch does not return to the orbit found there: other
        branches, or beyond a contact gap).
    samples : points of each stored orbit trajectory (``periodic_orbit``).
    ac_squared : keep the V_AC² cos²(Ω_e t) part of the electrostatic force (the exact model,
        default). ``False`` drops it (V_w² → V_DC² + 2 V_DC V_AC cos Ω_e t): the reading that
        reproduces the thesis' chapter-5 numbers (docs/errata_shooting.md).
    contact_threshold : an orbit whose body edge (w_edge or v_edge, the one contact criterion
        of :mod:`beamgyro.structure.contact`) reaches this gap fraction counts as contact: the
        branch
        ends there (``kind="contact"``). 1.0 (default) = the body's far edge touches the
        electrode, at w_c = γ₁/e₁ < 1 of the gap (before the 1/(1 − w_c)² singularity).
    contact : the contact point of ``contact_threshold``: "edge" (the body's far edge, the one
        criterion, default) or "centre" (the body centre: the thesis' chapter-5 pull-in, to
        follow branches past the physical contact, with ``contact_threshold`` < 1 where the
        force is singular).
    switch : branch switching (:mod:`beamgyro.shooting.branch_switching`): continue the period-2T
        branch born at every period-doubling point and the other branch at every simple
        branch point found, and add them to the response (``period_multiple`` 2, 4, ...).
    switch_epsilon : start distance ε of a period-doubled branch along the eigenvector of
        the multiplier −1, relative to ``1 + max|x|`` of the orbit.
    max_period_multiple : switch at period-doublings only while the new period multiple is
        at most this (2: the period-2T branches; their own period-doublings — the cascade —
        are reported as special points with ``period_multiple`` 2).
    corrector : the continuation corrector: "newton" (the engine's Newton, the variational
        equations at every iterate) or "broyden" (:mod:`beamgyro.shooting.corrector`:
        Broyden updates of the monodromy matrix, the state alone at the intermediate
        iterates, one variational period at the converged point).
    """

    method: Method = "compiled"
    n_steps: int = 64
    rtol: float = 1e-11
    atol: float = 1e-13
    max_iter: int = 30
    continuation: ContinuationOptions = field(default_factory=lambda: SHOOTING_CONTINUATION)
    samples: int = 257
    ac_squared: bool = True
    contact_threshold: float = 1.0
    contact: Literal["edge", "centre"] = "edge"
    switch: bool = False
    switch_epsilon: float = 1e-5
    max_period_multiple: int = 2
    corrector: Literal["newton", "broyden"] = "broyden"


def shooting_options(**kw: Any) -> ShootingOptions:
    """Validated :class:`ShootingOptions` from keyword overrides.

    Parameters
    ----------
    **kw
        Fields of :class:`ShootingOptions` to override, and the flat continuation names
        (``ds``, ``ds_max``, ``tol``, ...: :class:`ShootingOptions`' ``continuation``).

    Returns
    -------
    ShootingOptions
        The options; an unknown name or a value outside its rule raises DeviceError.
    """
    names = {f.name for f in fields(ShootingOptions)} | set(CONTINUATION_NAMES)
    for k, v in kw.items():
        if k not in names:
            raise DeviceError(f"{k} = {v!r}: unknown shooting option (known: "
                              f"{', '.join(sorted(names))})")
    opts = ShootingOptions(**kw)
    if opts.method not in ("compiled", "scipy"):
        raise DeviceError(f"method = {opts.method!r}: must be 'compiled' or 'scipy'")
    if opts.n_steps < 16:
        raise DeviceError(f"n_steps = {opts.n_steps}: must be at least 16")
    if not (isinstance(opts.max_period_multiple, int) and 1 <= opts.max_period_multiple <= 64):
        raise DeviceError(f"max_period_multiple = {opts.max_period_multiple!r}: must be an "
                          "integer in [1, 64]")
    if not 0.0 < opts.switch_epsilon <= 0.1:
        raise DeviceError(f"switch_epsilon = {opts.switch_epsilon!r}: must be in (0, 0.1]")
    if not 0.0 < opts.contact_threshold <= 1.0:
        raise DeviceError(f"contact_threshold = {opts.contact_threshold}: must be in (0, 1]")
    if opts.contact not in ("edge", "centre"):
        raise DeviceError(f"contact = {opts.contact!r}: must be 'edge' or 'centre'")
    if opts.corrector not in ("newton", "broyden"):
        raise DeviceError(f"corrector = {opts.corrector!r}: must be 'newton' or 'broyden'")
    return opts


class RomData:
    """The ROM packed for the compiled core, and its forcing-frequency conversion.

    Parameters
    ----------
    rom : ReducedOrderModel
        The ROM at its operating point.
    contact : {"edge", "centre"}, optional
        The contact point of the terminal event.
    """

    def __init__(self, rom: Any, contact: str = "edge") -> None:
        from beamgyro.numerics.packed import pack

        self.rom = rom
        self.contact = contact
        self.n = rom.n_dof
        self.nd = rom.n_drive
        self.gamma = np.ascontiguousarray(rom.gamma, dtype=float)
        self.chi = np.ascontiguousarray(rom.chi, dtype=float)
        self.f_q = float(rom.effective_frequencies_hz()[0])
        self.domega_dsigma = float(rom.groups.nondim_from_hz(1.0))
        self.packed = pack(rom, self.omega(0.0), contact=contact)
        # fixed-step explicit integration of N > 1 modes: keep h·ω̂_max <= 2 for the highest
        # (stiff, quasi-statically forced) mode; one mode per axis never needs more than 64
        self.stable_steps = int(math.ceil(math.pi * float(np.max(rom.natural_omega))
                                          / self.omega(0.0)))

    def omega(self, sigma_hz: float) -> float:
        """Ω̂_e for the detuning σ [Hz]."""
        return float(self.rom.groups.nondim_from_hz(self.f_q + sigma_hz))

    def center(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(w_c, v_c) of states x (..., 2n)."""
        x = np.asarray(x)
        return x[..., : self.nd] @ self.gamma, x[..., self.nd: self.n] @ self.chi


_PARTS: tuple = ()
#: the most bytes of trajectories a flow keeps for the amplitudes (:meth:`RomFlow.keep`)
KEPT_BYTES = 64 * 2**20


def _compiled_parts() -> tuple:
    """The compiled integrator and its helpers, imported on first use (numba loads then)."""
    global _PARTS
    from beamgyro._core.interrupts import compiled
    from beamgyro.numerics import status
    from beamgyro.numerics.integrate import integrate_fixed
    from beamgyro.numerics.packed import with_forcing

    _PARTS = (compiled, status, integrate_fixed, with_forcing)
    return _PARTS


class RomFlow:
    """Period map of the ROM for parameter ``pname``: the problem object of a shooting branch.

    The continuation in :mod:`beamgyro.shooting.response` and the fold loci of
    :mod:`beamgyro.bifurcation` both take it (BifurcationKit's problem object).

    Parameters
    ----------
    data : RomData
        The packed ROM.
    pname : {"sigma_hz", "vac_v"}
        The continuation parameter.
    fixed : float
        The other parameter (V_AC [V] for σ, σ [Hz] for V_AC).
    opts : ShootingOptions
        The method's settings.
    """

    def __init__(self, data: RomData, pname: str, fixed: float, opts: ShootingOptions) -> None:
        self.d = data
        self.pname = pname
        self.fixed = float(fixed)
        self.opts = opts
        self.n_steps = max(opts.n_steps, data.stable_steps)
        self._scipy: dict[float, Any] = {}
        #: period integrations so far: with the variational equations, of the state alone,
        #: stored trajectories (compiled path)
        self.counts = {"variational": 0, "state": 0, "trajectory": 0}
        self._kept: dict[tuple, tuple] | None = None

    def point(self, p: float) -> tuple[float, float]:
        """(σ [Hz], V_AC [V]) at parameter p."""
        return (p, self.fixed) if self.pname == "sigma_hz" else (self.fixed, p)

    def period(self, p: float) -> float:
        return _TWO_PI / self.d.omega(self.point(p)[0])

    # -- compiled path -----------------------------------------------------------------------
    def _kernel(self, x: np.ndarray, p: float, variational: bool, store: bool,
                n_steps: int | None = None):
        parts = _PARTS or _compiled_parts()
        compiled, status, integrate_fixed, with_forcing = parts
        d = self.d
        self.counts["variational" if variational else "trajectory" if store else "state"] += 1
        sigma, vac = self.point(p)
        packed = with_forcing(d.packed, omega_e=d.omega(sigma), drive_ac=vac,
                              ac_squared=self.opts.ac_squared,
                              contact_threshold=self.opts.contact_threshold,
                              sensitivity=0 if self.pname == "sigma_hz" else 1)
        out = compiled(integrate_fixed, np.ascontiguousarray(x, dtype=float), packed,
                       variational, n_steps or self.n_steps, store)  # SIGINT-safe call
        if out[1] != status.OK:
            sigma_s = f"σ = {sigma:.6g} Hz, V_AC = {vac:.6g} V"
            thr = self.opts.contact_threshold
            point = "body edge" if self.opts.contact == "edge" else "body centre"
            raise Contact((f"the {point} reached {thr:g} of the gap during the period"
                            if status.is_contact(out[1]) else status.describe(out[1]))
                           + f" at {sigma_s}")
        return out

    def __call__(self, x: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x(T), Φ(T), ∂P/∂p)."""
        if self.opts.method == "scipy":
            return self._scipy_flow(p)(x, p)
        n2 = 2 * self.d.n
        keep = self._kept is not None
        y, _, traj, dtraj, ext = self._kernel(x, p, True, keep)
        steps = self.n_steps
        self._adapt(ext)
        if keep:
            self._last = (np.asarray(x, dtype=float).tobytes(), float(p), steps, traj, dtraj)
        xt = y[:n2].copy()
        phi = y[n2:n2 + n2 * n2].reshape(n2, n2).copy()
        sens = y[n2 + n2 * n2:].copy()
        if self.pname == "sigma_hz":
            sens *= self.d.domega_dsigma
        return xt, phi, sens

    def state_map(self, x: np.ndarray, p: float) -> np.ndarray:
        """x(T) alone, without the variational equations (about half the cost of a call)."""
        if self.opts.method == "scipy":
            sol, _ = self._scipy_flow(p)._solve(np.asarray(x, dtype=float), p, False, False)
            return sol.y[:, -1].copy()
        y, _, _, _, ext = self._kernel(x, p, False, False)
        self._adapt(ext)
        return y[: 2 * self.d.n].copy()

    def keep_trajectories(self) -> None:
        """From now on every variational integration also stores its trajectory, and
        :meth:`keep` can hand it to :meth:`trajectory` (one integration less per point)."""
        if self._kept is None:
            self._kept = {}
            self._kept_bytes = 0
            self._last: tuple | None = None

    def keep(self, x: np.ndarray, p: float, x_eval: np.ndarray, p_eval: float) -> None:
        """Let ``trajectory(x, p)`` reuse the last variational integration, from
        (``x_eval``, ``p_eval``), a point within the corrector's tolerance of (x, p).

        Its trajectory is used only while its step count is the current ``n_steps``;
        amplitudes then differ from those of (x, p) by the corrector's tolerance. At most
        :data:`KEPT_BYTES` of trajectories are kept (the later ones are integrated again)."""
        last = getattr(self, "_last", None)
        if (self._kept is None or last is None or last[1] != p_eval
                or last[0] != np.asarray(x_eval, dtype=float).tobytes()
                or self._kept_bytes > KEPT_BYTES):
            return
        self._kept[(np.asarray(x, dtype=float).tobytes(), float(p))] = last[2:]
        self._kept_bytes += last[3].nbytes + last[4].nbytes

    def _adapt(self, ext: np.ndarray) -> None:
        """More steps for orbits close to the gap (the force varies like 1/(1 − w_c)²)."""
        closest = 1.0 - max(ext[0], ext[2])
        want = self.opts.n_steps
        if closest < 0.4:
            want = int(self.opts.n_steps * min(8.0, math.sqrt(0.4 / max(closest, 1e-3))) + 0.5)
        if want > self.n_steps:
            self.n_steps = want

    def advance(self, x: np.ndarray, p: float, periods: int) -> np.ndarray:
        """State after ``periods`` forcing periods from x (time integration; Contact raised)."""
        y = np.asarray(x, dtype=float)
        if self.opts.method == "scipy":
            flow = self._scipy_flow(p)
            for _ in range(periods):
                sol, _ = flow._solve(y, p, False, False)
                y = sol.y[:, -1].copy()
            return y
        for _ in range(periods):
            y = self._kernel(y, p, False, False)[0][: 2 * self.d.n].copy()
        return y

    # -- trajectories --------------------------------------------------------------------------
    def trajectory(self, x: np.ndarray, p: float, samples: int = 257
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t̂, X (samples, 2n), dX/dt̂) over one period from x at parameter p."""
        omega = self.d.omega(self.point(p)[0])
        if self.opts.method == "scipy":
            return self._scipy_flow(p).trajectory(x, p, samples)
        steps = max(samples - 1, self.n_steps)
        kept = None if self._kept is None else self._kept.get(
            (np.asarray(x, dtype=float).tobytes(), float(p)))
        if kept is not None and kept[0] == steps:
            _, traj, dtraj = kept
        else:
            _, _, traj, dtraj, _ = self._kernel(x, p, False, True, steps)
        tau = np.linspace(0.0, _TWO_PI, steps + 1)
        return tau / omega, traj, dtraj * omega

    # -- scipy reference path --------------------------------------------------------------------
    def _scipy_flow(self, p: float) -> _ScipyFlow:
        return _ScipyFlow(self._scipy_system(), 2 * self.d.n, self.opts.rtol, self.opts.atol)

    def _scipy_system(self) -> ForcedSystem:
        if "system" in self._scipy:
            return self._scipy["system"]
        d = self.d
        n = d.n
        minv = np.linalg.inv(d.rom.mass)
        roms: dict[float, Any] = {}

        def rom_at(vac: float) -> Any:
            if vac not in roms:
                roms.clear()
                roms[vac] = d.rom.with_operation(drive_ac=vac)
            return roms[vac]

        k2 = 1.0 if self.opts.ac_squared else 0.0
        zeros = np.zeros(n)

        def rhs(t: float, x: np.ndarray, p: float) -> np.ndarray:
            sigma, vac = self.point(p)
            om = d.omega(sigma)
            out = rom_at(vac).rhs(t, x, om)
            if not k2:  # drop the V_AC² cos² part of the force (f_el,q ∝ V_w²)
                a = vac * math.cos(om * t)
                out[n:] -= minv @ (a * a * d.rom.electrostatic_force(x[:n], 1.0, 0.0))
            return out

        def jac(t: float, x: np.ndarray, p: float) -> np.ndarray:
            sigma, vac = self.point(p)
            om = d.omega(sigma)
            out = rom_at(vac).jacobian(t, x, om)
            if not k2:
                a = vac * math.cos(om * t)
                out[n:, :n] -= minv @ d.rom.electrostatic_stiffness(x[:n], a, 0.0)
            return out

        def dfdp(t: float, x: np.ndarray, p: float) -> np.ndarray:
            sigma, vac = self.point(p)
            om = d.omega(sigma)
            a = vac * math.cos(om * t)
            # V_w² = V_DC² + 2 V_DC a + k₂ a², a = V_AC cos Ω̂t; f_el,q = β V_w² γ/(1 − w_c)²
            df_da = (2.0 * d.rom.drive_dc + 2.0 * k2 * a) * d.rom.electrostatic_force(
                x[:n], 1.0, 0.0)
            if self.pname == "sigma_hz":
                da = -vac * t * math.sin(om * t) * d.domega_dsigma
            else:
                da = math.cos(om * t)
            return np.concatenate([zeros, minv @ (df_da * da)])

        def period(p: float) -> float:
            return self.period(p)

        def dperiod(p: float) -> float:
            if self.pname != "sigma_hz":
                return 0.0
            om = d.omega(p)
            return -_TWO_PI / om**2 * d.domega_dsigma

        events = d.rom.contact_events(self.opts.contact_threshold, self.opts.contact)
        system = ForcedSystem(rhs, jac, period, dfdp, dperiod, events)
        self._scipy["system"] = system
        return system


