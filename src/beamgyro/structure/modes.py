"""Exact uncoupled eigenproblem of the Rayleigh beam carrying an eccentric rigid body.

For one axis (stiffness s, section rotary inertia j_B, body moment Ĵ, mass M̂, eccentricity ê) and
an electrostatic stiffness k̂ = dF̂/dŵ_c = 2 β V² / (1 − ŵ_cs)³ at the static equilibrium, the
mode shapes ψ and frequencies ω̂ solve (eqs. 3.34-3.37, re-derived from the energies):

    s ψ'''' + j_B ω̂² ψ'' − ω̂² ψ = 0,     ψ(0) = ψ'(0) = 0,
    s ψ''(1)  − ω̂² (ê M̂ ψ_c + Ĵ ψ'(1)) = ê k̂ ψ_c,
    s ψ'''(1) + j_B ω̂² ψ'(1) + M̂ ω̂² ψ_c = −k̂ ψ_c,          ψ_c = ψ(1) + ê ψ'(1).

This agrees with the printed eq. 3.35; the printed dynamic shear conditions 3.6 / 3.28 carry the
opposite sign of the rotary-inertia term (+α ẅ' instead of −α ẅ'), an erratum (docs/errata.md).
The general solution (eq. 3.38) is ψ = A₁ sin λ₊x + A₂ cos λ₊x + A₃ sinh λ₋x + A₄ cosh λ₋x with
λ±² = (√(j_B² ω̂⁴ + 4 s ω̂²) ± j_B ω̂²) / (2 s); the characteristic determinant is bracketed on a
grid and refined with Brent's method. Shapes are normalised to ∫₀¹ ψ² = 1 with ψ_c > 0
(thesis section 3.2.2).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from beamgyro._core.result import Result
from beamgyro.device import Device, DeviceError
from beamgyro.numerics.roots import brentq
from beamgyro.structure.equilibrium import (
    equilibrium_deflections,
    pull_in_voltage,
    static_structure,
)
from beamgyro.structure.groups import (
    Axis,
    AxisParameters,
    NondimensionalModel,
    check_axis,
    groups_of,
)

__all__ = [
    "ModeShape",
    "ModesResult",
    "axis_eigenproblem",
    "electrostatic_stiffness",
    "gauss_legendre",
    "frequency_vs_dc",
    "natural_frequencies",
]


@functools.lru_cache(maxsize=8)
def _gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    x, w = 0.5 * (x + 1.0), 0.5 * w
    x.flags.writeable = False
    w.flags.writeable = False
    return x, w


def gauss_legendre(n: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1] (cached, read-only arrays).

    Parameters
    ----------
    n : int, optional
        Number of nodes.

    Returns
    -------
    tuple of ndarray
        ``(nodes, weights)``, read-only.
    """
    return _gauss_legendre(int(n))


def _wavenumbers(omega: float, stiffness: float, rotary: float) -> tuple[float, float]:
    root = math.sqrt(rotary**2 * omega**4 + 4.0 * stiffness * omega**2)
    lp = math.sqrt((root + rotary * omega**2) / (2.0 * stiffness))
    lm = math.sqrt((root - rotary * omega**2) / (2.0 * stiffness))
    return lp, lm


def _basis(x: np.ndarray, lp: float, lm: float, derivative: int) -> np.ndarray:
    """Derivative ``derivative`` of the two clamped basis functions (rows) at points x.

    f₁ = sin λ₊x − (λ₊/λ₋) sinh λ₋x,  f₂ = cos λ₊x − cosh λ₋x  (both satisfy f(0) = f'(0) = 0).
    Scaled by 1/cosh λ₋ to keep the determinant well conditioned for higher modes.
    """
    scale = 1.0 / math.cosh(lm)
    k = derivative % 4
    trig_s = [np.sin, np.cos, lambda z: -np.sin(z), lambda z: -np.cos(z)]
    trig_c = [np.cos, lambda z: -np.sin(z), lambda z: -np.cos(z), np.sin]
    hyp_s = [np.sinh, np.cosh]
    hyp_c = [np.cosh, np.sinh]
    f1 = lp**derivative * trig_s[k](lp * x) - (lp / lm) * lm**derivative * hyp_s[
        derivative % 2
    ](lm * x)
    f2 = lp**derivative * trig_c[k](lp * x) - lm**derivative * hyp_c[derivative % 2](lm * x)
    return np.vstack([f1, f2]) * scale


def _boundary_matrix(omega: float, ax: AxisParameters, groups: NondimensionalModel,
                     k_e: float) -> np.ndarray:
    s, jb, jm = ax.stiffness, ax.rotary_inertia, ax.body_inertia
    e, mass = groups.eccentricity, groups.mass_ratio
    lp, lm = _wavenumbers(omega, s, jb)
    one = np.array([1.0])
    f0, f1, f2, f3 = (_basis(one, lp, lm, d)[:, 0] for d in range(4))
    fc = f0 + e * f1
    w2 = omega**2
    r_moment = s * f2 - w2 * (e * mass * fc + jm * f1) - e * k_e * fc
    r_shear = s * f3 + jb * w2 * f1 + mass * w2 * fc + k_e * fc
    return np.vstack([r_moment, r_shear])


def _boundary_det(omega: float, ax: AxisParameters, groups: NondimensionalModel,
                  k_e: float) -> float:
    """det of :func:`_boundary_matrix` in scalar arithmetic (the frequency scan's hot loop).

    The same entries as :func:`_basis` at x̂ = 1 (same operations, math instead of numpy
    on one-element arrays, about 30 times faster); the 2 × 2 determinant as
    numpy.linalg.det forms it (LU with partial pivoting as LAPACK's getrf, multiplying by
    the pivot's reciprocal, then sign × exp of the summed log-magnitudes): bit for bit the
    same value.
    """
    s, jb, jm = ax.stiffness, ax.rotary_inertia, ax.body_inertia
    e, mass = groups.eccentricity, groups.mass_ratio
    lp, lm = _wavenumbers(omega, s, jb)
    scale = 1.0 / math.cosh(lm)
    sp, cp = math.sin(lp), math.cos(lp)
    sh, ch = math.sinh(lm), math.cosh(lm)
    ratio = lp / lm
    trig_s, trig_c = (sp, cp, -sp, -cp), (cp, -sp, -cp, sp)
    hyp_s, hyp_c = (sh, ch), (ch, sh)
    f1, f2 = [], []
    for d in range(4):
        f1.append((lp**d * trig_s[d] - ratio * lm**d * hyp_s[d % 2]) * scale)
        f2.append((lp**d * trig_c[d] - lm**d * hyp_c[d % 2]) * scale)
    w2 = omega**2
    fc1, fc2 = f1[0] + e * f1[1], f2[0] + e * f2[1]
    m1 = s * f1[2] - w2 * (e * mass * fc1 + jm * f1[1]) - e * k_e * fc1
    m2 = s * f2[2] - w2 * (e * mass * fc2 + jm * f2[1]) - e * k_e * fc2
    s1 = s * f1[3] + jb * w2 * f1[1] + mass * w2 * fc1 + k_e * fc1
    s2 = s * f2[3] + jb * w2 * f2[1] + mass * w2 * fc2 + k_e * fc2
    # LU with partial pivoting (LAPACK getrf), then sign * exp(Σ log|u_ii|) as numpy.linalg.det
    if abs(s1) > abs(m1):
        u0, u1, sign = s1, m2 - (m1 * (1.0 / s1)) * s2, -1.0
    elif m1 != 0.0:
        u0, u1, sign = m1, s2 - (s1 * (1.0 / m1)) * m2, 1.0
    else:
        return 0.0
    if u1 == 0.0:
        return 0.0
    sign = sign * math.copysign(1.0, u0) * math.copysign(1.0, u1)
    return sign * math.exp(math.log(abs(u0)) + math.log(abs(u1)))


@dataclass(frozen=True)
class ModeShape:
    """A normalised mode shape ψ(x̂) (∫₀¹ ψ² dx̂ = 1) with analytic derivatives.

    Call as ``shape(x, derivative=0)`` for x̂ in [0, 1] (derivative 0-4).

    Attributes
    ----------
    omega_hat : float
        Nondimensional angular frequency ω̂.
    lambda_plus, lambda_minus : float
        Wavenumbers λ₊ (trigonometric part) and λ₋ (hyperbolic part).
    coefficients : ndarray
        Weights of the two clamped basis functions f₁ = sin λ₊x − (λ₊/λ₋) sinh λ₋x and
        f₂ = cos λ₊x − cosh λ₋x (scaled by 1/cosh λ₋).
    eccentricity : float
        ê of the body (for the body-centre factor).
    """

    omega_hat: float
    lambda_plus: float
    lambda_minus: float
    coefficients: np.ndarray  # weights of the two scaled basis functions
    eccentricity: float = 0.0

    def __call__(self, x: np.ndarray | float, derivative: int = 0) -> np.ndarray:
        xs = np.asarray(x, dtype=float)
        vals = self.coefficients @ _basis(np.atleast_1d(xs).ravel(), self.lambda_plus,
                                          self.lambda_minus, derivative)
        return vals.reshape(xs.shape) if xs.ndim else vals[0]

    @property
    def center_value(self) -> float:
        """ψ_c = ψ(1) + ê ψ'(1), the body-centre displacement per unit modal coordinate."""
        return float(self(1.0) + self.eccentricity * self(1.0, 1))


_MU_LO, _MU_STEP, _MU_MAX = 1e-4, 0.02, 200.0


def _scan_roots(det: Callable[[float], float], count: int) -> list[float]:
    """The first ``count`` roots ω̂ of det(ω̂), scanning μ = sqrt(ω̂) upward from 0 (roots are
    nearly evenly spaced in μ, ≈ π apart in λ₊ ≈ μ) and refining each bracket by Brent."""
    roots: list[float] = []
    mu_prev, d_prev = _MU_LO, det(_MU_LO**2)
    mu = _MU_LO
    while len(roots) < count:
        mu += _MU_STEP
        d = det(mu**2)
        if d == 0.0:
            roots.append(mu**2)
        elif np.sign(d) != np.sign(d_prev):
            roots.append(brentq(lambda m: det(m * m), mu_prev, mu, xtol=1e-15, rtol=1e-15) ** 2)
        mu_prev, d_prev = mu, d
        if mu > _MU_MAX:
            break
    return roots


def _first_root_below(det: Callable[[float], float], mu_hi: float) -> float | None:
    """The largest root ω̂ of det below μ = ``mu_hi`` (scanning μ downward), or None.

    With ``mu_hi`` the first root at a lower DC voltage this is the first root now: the DC
    voltage only softens, so the first root moves down and no other root lies below it.
    """
    mu, d_hi = mu_hi, det(mu_hi**2)
    while mu > _MU_LO:
        lo = max(mu - _MU_STEP, _MU_LO)
        d_lo = det(lo**2)
        if d_lo == 0.0:
            return lo**2
        if np.sign(d_lo) != np.sign(d_hi):
            return brentq(lambda m: det(m * m), lo, mu, xtol=1e-15, rtol=1e-15) ** 2
        mu, d_hi = lo, d_lo
    return None


def axis_eigenproblem(
    groups: NondimensionalModel,
    ax: AxisParameters,
    electrostatic_stiffness: float = 0.0,
    count: int = 3,
) -> tuple[np.ndarray, list[ModeShape]]:
    """First ``count`` nondimensional frequencies ω̂ and normalised shapes of one axis.

    Parameters
    ----------
    groups : NondimensionalModel
        The device's nondimensional groups.
    ax : AxisParameters
        The axis (drive or sense).
    electrostatic_stiffness : float, optional
        The stiffness k̂ = dF̂/dŵ_c at the static equilibrium (≥ 0 softens).
    count : int, optional
        Number of modes.

    Returns
    -------
    tuple
        ``(omega_hat, shapes)``: the (count,) frequencies ω̂ and the :class:`ModeShape` list.
    """
    if count < 1:
        raise DeviceError(f"count = {count}: must be >= 1")

    def det(omega: float) -> float:
        return _boundary_det(omega, ax, groups, electrostatic_stiffness)

    roots = _scan_roots(det, count)
    x, w = gauss_legendre(240)
    shapes = []
    for omega in roots:
        bm = _boundary_matrix(omega, ax, groups, electrostatic_stiffness)
        _, _, vt = np.linalg.svd(bm)
        c = vt[-1]
        lp, lm = _wavenumbers(omega, ax.stiffness, ax.rotary_inertia)
        vals = c @ _basis(x, lp, lm, 0)
        norm = math.sqrt(float(np.sum(w * vals**2)))
        c = c / norm
        shape = ModeShape(omega, lp, lm, c, groups.eccentricity)
        ref = shape.center_value
        if abs(ref) < 1e-12:
            ref = float(shape(1.0))
        if ref < 0:
            shape = ModeShape(omega, lp, lm, -c, groups.eccentricity)
        shapes.append(shape)
    return np.array(roots), shapes


def electrostatic_stiffness(beta: float, voltage: float, center_deflection: float) -> float:
    """Electrostatic stiffness k̂ = dF̂/dŵ_c = 2 β V² / (1 − ŵ_c)³ (eqs. 3.27-3.28 linearised).

    Parameters
    ----------
    beta : float
        Electrostatic coefficient β of the axis.
    voltage : float
        DC voltage [V].
    center_deflection : float
        Static centre deflection ŵ_c (gap fraction).

    Returns
    -------
    float
        The stiffness k̂ (nondimensional).
    """
    return 2.0 * beta * voltage**2 / (1.0 - center_deflection) ** 3


@dataclass(frozen=True, eq=False, repr=False)
class ModesResult(Result):
    """Natural frequencies and mode shapes of one axis about its static equilibrium.

    Attributes
    ----------
    axis : "drive" or "sense".
    dc_voltage_v : DC voltage [V] of the linearisation.
    frequencies_hz : natural frequencies [Hz].
    omega_hat : nondimensional angular frequencies ω̂ = κ ω.
    mode_shapes : normalised shapes (callables ``shape(x, derivative=0)``).
    static_center_deflection : equilibrium ŵ_c (gap fraction, stable branch).
    electrostatic_stiffness : k̂ used.
    success, message : False with a reason when no stable equilibrium exists.
    """

    axis: Axis
    dc_voltage_v: float
    frequencies_hz: np.ndarray
    omega_hat: np.ndarray
    mode_shapes: list[ModeShape] = field(repr=False)
    static_center_deflection: float
    electrostatic_stiffness: float
    success: bool = True
    message: str = "ok"

    def to_dict(self) -> dict:
        """JSON-ready summary (the ``beamgyro modes --json`` shape)."""
        return {
            "axis": self.axis,
            "dc_voltage_v": self.dc_voltage_v,
            "frequencies_hz": [float(f) for f in self.frequencies_hz],
            "static_center_deflection": self.static_center_deflection,
            "success": self.success,
            "message": self.message,
        }

    def to_xarray(self, shape_points: int = 101):  # -> xarray.Dataset
        """Labelled dataset: frequencies per ``mode`` (1, 2, ...) and the mode shapes ψ(x̂)
        sampled at ``shape_points`` points of x̂ ∈ [0, 1]."""
        from beamgyro._core.serialize import dataset, var

        n = len(self.frequencies_hz)
        x = np.linspace(0.0, 1.0, shape_points)
        shapes = np.array([m(x) for m in self.mode_shapes]).reshape(n, shape_points)
        return dataset(
            {"frequencies_hz": var("mode", self.frequencies_hz, "Hz", "natural frequency"),
             "omega_hat": var("mode", self.omega_hat, "1",
                              "nondimensional angular frequency kappa*omega"),
             "mode_shape": var(("mode", "x_hat"), shapes, "1",
                               "normalised mode shape psi(x_hat), integral of psi^2 = 1"),
             "dc_voltage_v": var((), self.dc_voltage_v, "V", "DC voltage of the linearisation"),
             "static_center_deflection": var((), self.static_center_deflection, "1",
                                             "static body-centre deflection (gap fraction)"),
             "electrostatic_stiffness": var((), self.electrostatic_stiffness, "1",
                                            "nondimensional electrostatic stiffness k_e")},
            coords={"mode": var("mode", np.arange(1, n + 1), "1", "mode number"),
                    "x_hat": var("x_hat", x, "1", "position along the beam x/L")},
            attrs={"axis": self.axis, "success": self.success, "message": self.message})


def natural_frequencies(
    device: Device,
    axis: str = "drive",
    count: int = 3,
    dc_voltage: float | None = 0.0,
    *,
    groups: NondimensionalModel | None = None,
) -> ModesResult:
    """Exact natural frequencies of ``axis`` linearised about the static equilibrium at DC.

    Parameters
    ----------
    device : Device
        The device.
    axis : {"drive", "sense"}, optional
        "drive" (w, z) or "sense" (v, y).
    count : int, optional
        Number of modes.
    dc_voltage : float or None, optional
        DC voltage [V]; ``None`` takes the device's operating DC of that axis; 0 gives the
        unloaded modes used as assumed modes (thesis section 3.2.2).
    groups : NondimensionalModel, optional
        The nondimensional groups of ``device`` when the caller has them (default: computed).

    Returns
    -------
    ModesResult
        ``success`` is False (and no frequencies) at or beyond static pull-in.

    Examples
    --------
    >>> from beamgyro.device import Device
    >>> res = natural_frequencies(Device.thesis(), "drive", count=1)
    >>> round(float(res.frequencies_hz[0]), 1)
    20559.4
    """
    axis = check_axis(axis)
    groups = groups_of(device, groups)
    ax = groups.axis(axis)
    volts = ax.dc_voltage if dc_voltage is None else float(dc_voltage)
    if not math.isfinite(volts) or volts < 0:
        raise DeviceError(f"dc_voltage = {dc_voltage!r}: must be a finite number >= 0")
    st = static_structure(groups, ax, 0.0)
    stable, _ = equilibrium_deflections(st.compliance * ax.beta, volts)
    v_pi = pull_in_voltage(st.compliance, ax.beta)
    if not math.isfinite(stable) or volts >= v_pi * (1.0 - 1e-12):
        return ModesResult(axis, volts, np.array([]), np.array([]), [], float("nan"),
                           float("nan"), False,
                           f"dc_voltage = {volts:g} V is at or beyond static pull-in "
                           f"({v_pi:.6g} V): no stable equilibrium")
    k_e = electrostatic_stiffness(ax.beta, volts, stable)
    omegas, shapes = axis_eigenproblem(groups, ax, k_e, count)
    freqs = np.array([groups.hz_from_nondim(o) for o in omegas])
    ok = len(omegas) == count
    return ModesResult(axis, volts, freqs, omegas, shapes, stable, k_e, ok,
                       "ok" if ok else f"found {len(omegas)} of {count} modes")


@dataclass(frozen=True, eq=False, repr=False)
class FrequencyCurve(Result):
    """First natural frequency of one axis vs DC voltage up to static pull-in (Fig. 3.2 kind).

    Attributes
    ----------
    axis : {"drive", "sense"}
        The axis.
    voltage_v : ndarray
        DC voltages [V].
    frequency_hz : ndarray
        First natural frequency [Hz] at each voltage.
    pull_in_v : float
        Static pull-in voltage [V].
    """

    axis: Axis
    voltage_v: np.ndarray
    frequency_hz: np.ndarray
    pull_in_v: float

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: first natural frequency along ``voltage_v``."""
        from beamgyro._core.serialize import dataset, var

        return dataset(
            {"frequency_hz": var("voltage_v", self.frequency_hz, "Hz",
                                 "first natural frequency"),
             "pull_in_v": var((), self.pull_in_v, "V", "static pull-in voltage")},
            coords={"voltage_v": var("voltage_v", self.voltage_v, "V", "DC voltage")},
            attrs={"axis": self.axis})


def frequency_vs_dc(device: Device, axis: str = "drive", points: int = 60, *,
                    groups: NondimensionalModel | None = None) -> FrequencyCurve:
    """First exact natural frequency [Hz] of ``axis`` for DC voltages in [0, V_P).

    Parameters
    ----------
    device : Device
        The device.
    axis : {"drive", "sense"}, optional
        The axis.
    points : int, optional
        Number of voltage samples.
    groups : NondimensionalModel, optional
        The device's nondimensional groups, when already computed.

    Returns
    -------
    FrequencyCurve
        The voltages [V], the frequencies [Hz] and the pull-in voltage.
    """
    axis = check_axis(axis)
    groups = groups_of(device, groups)
    ax = groups.axis(axis)
    st = static_structure(groups, ax, 0.0)
    v_pi = pull_in_voltage(st.compliance, ax.beta)
    s = np.linspace(0.0, 1.0, points)
    volts = v_pi * (1.0 - (1.0 - s) ** 2) * (1.0 - 1e-9)
    freqs = []
    mu_prev: float | None = None
    for v in volts:
        stable, _ = equilibrium_deflections(st.compliance * ax.beta, float(v))
        k_e = electrostatic_stiffness(ax.beta, float(v), stable)

        def det(omega: float, k_e: float = k_e) -> float:
            return _boundary_det(omega, ax, groups, k_e)

        # frequencies only: start below the previous voltage's root (no full scan, no shapes)
        root = _first_root_below(det, mu_prev * (1.0 + 1e-9)) if mu_prev else None
        if root is None:
            roots = _scan_roots(det, 1)
            root = roots[0] if roots else None
        freqs.append(groups.hz_from_nondim(root) if root is not None else 0.0)
        mu_prev = math.sqrt(root) if root else None
    return FrequencyCurve(axis, volts, np.array(freqs), v_pi)
