"""Nondimensional groups of the beam - rigid body model and the one place for unit conversions.

Scaling (thesis eqs. 2.65-2.66, generalised to arbitrary electrodes and gaps):

* x̂ = x/L, t̂ = t/κ with κ² = 12 ρ L⁴ / (E b²) = m L⁴ / EI_w  (EI_w = E a b³/12),
* ŵ = w/g_w, v̂ = v/g_v (displacements are gap fractions),
* Δ = a/b, α = b²/(12 L²) (drive rotary inertia J_Bηη/(m L²); sense: α Δ²),
* M̂ = M/(m L), ê = e/L, Ĵ = J/(m L³), Ω̂ = κ Ω,
* β_w = ε A_w L³ / (2 EI_w g_w³), β_v = ε A_v L³ / (2 EI_w g_v³): the nondimensional
  electrostatic force at the body's centre of mass is F̂ = β V² / (1 − ŵ_c)², A_w and A_v the
  drive and sense electrode areas (``electrodes.drive_area``, ``electrodes.sense_area``: one
  area for both unless the device file gives per-axis electrode dimensions).

With the thesis' electrode of area A = e h (eq. 2.52) and a = Δ b, β_w = ν ê / Δ with ν of eq. 2.66
(the thesis multiplies every equation by Δ). Sense bending stiffness is Δ² times the drive one.

The drive and sense axes enter every analysis through :class:`AxisParameters`, so there is one
implementation per analysis, parameterised by axis.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal

from beamgyro._core.units import short_repr
from beamgyro.device import Device, DeviceError

__all__ = [
    "AXES",
    "Axis",
    "AxisParameters",
    "GEOMETRY_TABLES",
    "NondimensionalModel",
    "deg_s_from_rad_s",
    "groups_of",
    "nondimensionalize",
    "rad_s_from_deg_s",
    "same_geometry",
]

Axis = Literal["drive", "sense"]
AXES: tuple[Axis, Axis] = ("drive", "sense")


def rad_s_from_deg_s(rate_deg_s: float) -> float:
    """Convert a rotation rate from deg/s to rad/s.

    Parameters
    ----------
    rate_deg_s : float
        Rate [deg/s].

    Returns
    -------
    float
        Rate [rad/s].

    Examples
    --------
    >>> rad_s_from_deg_s(180.0)
    3.141592653589793
    """
    return math.radians(rate_deg_s)


def deg_s_from_rad_s(rate_rad_s: float) -> float:
    """Convert a rotation rate from rad/s to deg/s.

    Parameters
    ----------
    rate_rad_s : float
        Rate [rad/s].

    Returns
    -------
    float
        Rate [deg/s].
    """
    return math.degrees(rate_rad_s)


def check_axis(axis: str) -> Axis:
    """Validate an axis name (``"drive"`` or ``"sense"``)."""
    if axis not in AXES:
        raise ValueError(f"axis = {axis!r}: must be 'drive' or 'sense'")
    return axis  # type: ignore[return-value]


@dataclass(frozen=True)
class AxisParameters:
    """Nondimensional parameters of one bending axis (drive: w along z; sense: v along y).

    Attributes
    ----------
    axis : "drive" or "sense"
    stiffness : bending stiffness relative to EI_w (1 for drive, Δ² for sense).
    rotary_inertia : beam section rotary inertia J_B/(m L²) (α for drive, α Δ² for sense).
    body_inertia : body's central moment for rotation in this bending plane, Ĵ_ηη (drive) or
        Ĵ_ζζ (sense).
    spin_inertia_difference : Ĵ_ξξ − Ĵ_other, the body's coefficient of Ω̂² w'(1)² in the
        potential (Ĵ_ξξ − Ĵ_ζζ for drive, Ĵ_ξξ − Ĵ_ηη for sense; eqs. 3.41, 3.43).
    beam_spin_inertia : beam section analogue (J_Bξξ − J_Bother)/(m L²), equal to
        ``rotary_inertia`` for a rectangular section.
    beta : nondimensional electrostatic coefficient β (see module doc).
    gap : electrode gap [m].
    dc_voltage, ac_voltage : [V] (AC only on the drive axis).
    quality_factor : Q of this axis.
    """

    axis: Axis
    stiffness: float
    rotary_inertia: float
    body_inertia: float
    spin_inertia_difference: float
    beam_spin_inertia: float
    beta: float
    gap: float
    dc_voltage: float
    ac_voltage: float
    quality_factor: float


@dataclass(frozen=True)
class NondimensionalModel:
    """Nondimensional groups of a device (eqs. 2.65-2.66) and unit conversions.

    Attributes
    ----------
    device : the device the groups belong to.
    kappa : time scale κ [s]; t = κ t̂.
    alpha, delta : beam slenderness α and aspect ratio Δ = a/b.
    mass_ratio, eccentricity : body mass ratio M̂ and eccentricity ê.
    j_xi, j_eta, j_zeta : the body's nondimensional central moments Ĵ.
    gap_ratio : g_v / g_w.
    beta_drive, beta_sense : electrostatic coefficients β_w, β_v.
    beam_mass : m L [kg] (mass of the beam).
    drive_stiffness_scale : EI_w / L³ [N/m] (force per length scale).
    """

    device: Device
    kappa: float
    alpha: float
    delta: float
    mass_ratio: float
    eccentricity: float
    j_xi: float
    j_eta: float
    j_zeta: float
    gap_ratio: float
    beta_drive: float
    beta_sense: float
    beam_mass: float
    drive_stiffness_scale: float

    # -- axes -------------------------------------------------------------------------------
    def axis(self, axis: str) -> AxisParameters:
        """Parameters of ``axis`` ("drive" or "sense") at the device's operating point."""
        axis = check_axis(axis)
        op = self.device.operation
        if axis == "drive":
            return AxisParameters(
                axis="drive",
                stiffness=1.0,
                rotary_inertia=self.alpha,
                body_inertia=self.j_eta,
                spin_inertia_difference=self.j_xi - self.j_zeta,
                beam_spin_inertia=self.alpha,
                beta=self.beta_drive,
                gap=self.device.electrodes.drive_gap,
                dc_voltage=op.drive_dc,
                ac_voltage=op.drive_ac,
                quality_factor=op.quality_factor_drive,
            )
        return AxisParameters(
            axis="sense",
            stiffness=self.delta**2,
            rotary_inertia=self.alpha * self.delta**2,
            body_inertia=self.j_zeta,
            spin_inertia_difference=self.j_xi - self.j_eta,
            beam_spin_inertia=self.alpha * self.delta**2,
            beta=self.beta_sense,
            gap=self.device.electrodes.sense_gap,
            dc_voltage=op.sense_dc,
            ac_voltage=0.0,
            quality_factor=op.quality_factor_sense,
        )

    # -- conversions ------------------------------------------------------------------------
    def hz_from_nondim(self, omega_hat: float) -> float:
        """Frequency [Hz] from a nondimensional angular frequency ω̂ (ω = ω̂/κ)."""
        return omega_hat / (2.0 * math.pi * self.kappa)

    def nondim_from_hz(self, frequency_hz: float) -> float:
        """Nondimensional angular frequency ω̂ from a frequency [Hz]."""
        return 2.0 * math.pi * frequency_hz * self.kappa

    def rate_hat_from_rad_s(self, rate_rad_s: float) -> float:
        """Nondimensional rotation rate Ω̂ = κ Ω from rad/s (the device's SI value)."""
        return self.kappa * rate_rad_s

    def rate_hat_from_deg_s(self, rate_deg_s: float) -> float:
        """Nondimensional rotation rate Ω̂ = κ Ω from deg/s (a value at the user boundary)."""
        return self.kappa * rad_s_from_deg_s(rate_deg_s)

    @property
    def rate_hat(self) -> float:
        """Ω̂ = κ Ω of the device's operating rate (from its SI value in rad/s)."""
        return self.rate_hat_from_rad_s(self.device.operation.rotation_rate)

    def rate_deg_s_from_hat(self, rate_hat: float) -> float:
        """Rotation rate [deg/s] from the nondimensional Ω̂."""
        return deg_s_from_rad_s(rate_hat / self.kappa)

    def seconds_from_nondim(self, t_hat: float) -> float:
        """Physical time [s] from nondimensional time."""
        return t_hat * self.kappa

    # -- the same geometry at another operating point ---------------------------------------
    def for_device(self, device: Device) -> NondimensionalModel:
        """These groups bound to ``device``, which must have their geometry.

        The groups depend on the beam, body, material and electrodes only
        (:data:`GEOMETRY_TABLES`), not on the operating point or the imperfections: a device
        at another operating point has the same numbers, and only :meth:`axis` (voltages,
        Q) reads the device. Nothing is recomputed.

        Parameters
        ----------
        device : Device
            A device with the same geometry tables (any operating point, imperfections or
            name).

        Returns
        -------
        NondimensionalModel
            ``self`` when ``device`` is its device, else a copy bound to ``device``.

        Raises
        ------
        ValueError
            When ``device`` has another geometry (compute its groups instead).
        """
        if device is self.device:
            return self
        if not same_geometry(device, self.device):
            raise ValueError("groups were computed for another device geometry")
        return dataclasses.replace(self, device=device)


#: the tables of a device the nondimensional groups are computed from
GEOMETRY_TABLES = ("beam", "body", "material", "electrodes")


def same_geometry(a: Device, b: Device) -> bool:
    """Whether two devices have the same :data:`GEOMETRY_TABLES` (hence the same groups).

    Parameters
    ----------
    a, b : Device
        The devices.

    Returns
    -------
    bool
        True when beam, body, material and electrodes are equal (operating point,
        imperfections and name may differ).
    """
    return a is b or all(getattr(a, t) == getattr(b, t) for t in GEOMETRY_TABLES)


def groups_of(device: Device, groups: NondimensionalModel | None = None
              ) -> NondimensionalModel:
    """The nondimensional groups of ``device``, computed unless the caller has them.

    The one place the walk of a device decides whether to compute its groups: a function
    that takes a ``device`` and an optional ``groups`` calls this, so groups computed once
    (by :func:`beamgyro.rom.build.rom_at`, the validity check or the caller) are passed down
    instead of computed again.

    Parameters
    ----------
    device : Device
        The device.
    groups : NondimensionalModel, optional
        Groups already computed for ``device``, or for a device of the same geometry at
        another operating point (bound to ``device`` by
        :meth:`NondimensionalModel.for_device`, nothing recomputed).

    Returns
    -------
    NondimensionalModel
        ``groups`` (bound to ``device``), or :func:`nondimensionalize` of ``device``.

    Raises
    ------
    ValueError
        When ``groups`` belong to another geometry.
    """
    if groups is None:
        return nondimensionalize(device)
    if not isinstance(groups, NondimensionalModel):
        raise TypeError(f"groups must be a NondimensionalModel, not {type(groups).__name__}")
    return groups.for_device(device)


#: the inputs each group is computed from (named when a group is not finite)
_GROUP_SOURCES: dict[str, str] = {
    "kappa": "beam, material", "alpha": "beam.thickness, beam.length",
    "delta": "beam.width, beam.thickness", "mass_ratio": "body, material.density, beam",
    "eccentricity": "body.length, beam.length", "j_xi": "body, material.density, beam",
    "j_eta": "body, material.density, beam", "j_zeta": "body, material.density, beam",
    "gap_ratio": "electrodes.sense_gap, electrodes.drive_gap",
    "beta_drive": "electrodes, beam, material.youngs_modulus",
    "beta_sense": "electrodes, beam, material.youngs_modulus",
    "beam_mass": "material.density, beam", "drive_stiffness_scale": "material.youngs_modulus, beam",
}


def nondimensionalize(device: Device) -> NondimensionalModel:
    """Compute the nondimensional groups of ``device`` (thesis eqs. 2.65-2.66).

    Parameters
    ----------
    device : Device
        The device (SI values).

    Returns
    -------
    NondimensionalModel
        κ, α, Δ, M̂, ê, the Ĵ's, the β's and the unit conversions.

    Raises
    ------
    DeviceError
        When a group is not a finite number (values at the edges of the validity ranges of
        :mod:`beamgyro.device` that combine badly); the message names the group and its inputs.
    """
    try:
        groups = _groups(device)
    except (OverflowError, ZeroDivisionError) as exc:
        raise DeviceError(f"device {short_repr(device.name)}: the nondimensional groups cannot "
                          f"be computed ({type(exc).__name__}); its values combine outside the "
                          "model's range") from None
    for key, source in _GROUP_SOURCES.items():
        val = getattr(groups, key)
        if not (math.isfinite(val) and (val > 0 or key in _MAY_BE_ZERO and val == 0)):
            raise DeviceError(f"device {short_repr(device.name)}: {key} = {val!r} from {source}: "
                              "must be a finite positive number; the values combine outside the "
                              "model's range")
    return groups


#: groups that are 0 for a bare beam or a point mass
_MAY_BE_ZERO = frozenset({"mass_ratio", "eccentricity", "j_xi", "j_eta", "j_zeta"})


def _groups(device: Device) -> NondimensionalModel:
    beam, mat, el = device.beam, device.material, device.electrodes
    L, a, b = beam.length, beam.width, beam.thickness
    m = mat.density * a * b
    ei_w = mat.youngs_modulus * a * b**3 / 12.0
    kappa = math.sqrt(m * L**4 / ei_w)
    mL = m * L
    j_xi, j_eta, j_zeta = device.body_inertias
    return NondimensionalModel(
        device=device,
        kappa=kappa,
        alpha=b**2 / (12.0 * L**2),
        delta=a / b,
        mass_ratio=device.body_mass / mL,
        eccentricity=device.eccentricity / L,
        j_xi=j_xi / (mL * L**2),
        j_eta=j_eta / (mL * L**2),
        j_zeta=j_zeta / (mL * L**2),
        gap_ratio=el.sense_gap / el.drive_gap,
        beta_drive=el.permittivity * el.drive_area * L**3 / (2.0 * ei_w * el.drive_gap**3),
        beta_sense=el.permittivity * el.sense_area * L**3 / (2.0 * ei_w * el.sense_gap**3),
        beam_mass=mL,
        drive_stiffness_scale=ei_w / L**3,
    )
