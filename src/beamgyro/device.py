"""Device description: geometry, material, electrodes, damping and operating point.

A :class:`Device` is the single SI-valued, validated input of every analysis. It is loaded from
and saved to TOML files whose values are unit strings parsed by pint (``"400 um"``, ``"169 GPa"``,
``"18 deg/s"``). Bare numbers are taken as SI base units (m, Pa, kg/m^3, F/m, V, rad/s).

End-body models (thesis sections 2.5-2.6)
-----------------------------------------
The ``[body]`` table describes the rigid end body by its box dimensions; its ``model`` key selects
how it enters the equations:

``"rigid-body"`` (default)
    mass, eccentricity e = length/2 and the three central moments of inertia of the box
    (the beam - rigid body gyroscope of the thesis, eqs. 2.43, 2.75-2.76).
``"eccentric-point-mass"``
    the same mass at the same eccentricity, moments of inertia set to zero (eqs. 2.78-2.79).
``"tip-point-mass"``
    the same mass at the beam tip: e = 0 and no moments of inertia (eqs. 2.80-2.81).

An optional ``mass`` overrides density x volume (useful for point masses). Omitting ``[body]``
gives a bare cantilever. The electrode force always acts at the body's centre of mass; the
electrode area is ``electrodes.length * electrodes.width`` and is independent of the body model.

Validity ranges (SI, inclusive; ``_Section.RANGES``)
----------------------------------------------------
Every quantity must lie in the range the model is meant for; outside it a :class:`DeviceError`
reads ``beam.length = 1e+300 m: must be <= 1 m (the model's validity range)``.

==========================================  ===================  =================
field                                       lowest               highest
==========================================  ===================  =================
lengths, widths, thicknesses, gaps          1 nm                 1 m
body.mass                                   1e-18 kg (1 ag)      1 kg
material.youngs_modulus                     1 kPa                10 TPa
material.density                            1 kg/m^3             1e5 kg/m^3
electrodes.permittivity                     1e-13 F/m            1e-8 F/m
drive_dc, sense_dc, drive_ac                0 V                  10 kV
operation.rotation_rate                     -1e7 rad/s           1e7 rad/s
quality_factor_drive, quality_factor_sense  1e-3                 1e15 (undamped)
imperfections.damping_coupling              -1 (exclusive)       1 (exclusive)
imperfections.stiffness_coupling            -1 (exclusive)       1 (exclusive)
imperfections.sidewall_skew                 -10 deg              10 deg
imperfections.drive_force_leak              -1                   1
==========================================  ===================  =================

The optional ``[imperfections]`` table: :class:`Imperfections` and docs/imperfections.md.

Input rules
-----------
A device file is a regular file of at most 1 MiB of UTF-8 TOML; the name is at most 200
characters without control characters. Quantity strings are at most 100 characters and are
parsed in linear time (:mod:`beamgyro.units`). Every error is one :class:`DeviceError` line
that names the field and echoes at most 60 characters of the value.
"""

from __future__ import annotations

import json
import math
import os
import stat
import tomllib
from pathlib import Path
from typing import Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .units import (  # noqa: F401 - the parser's internals stay importable from here
    _FAST_FACTORS,
    _SIGNIFICANT_DIGITS,
    _pint_to_float,
    _to_float,
    _unit_registry,
    parse_quantity,
    short_repr,
    short_text,
)

__all__ = [
    "Beam",
    "Body",
    "check_number",
    "Device",
    "DeviceError",
    "Electrodes",
    "Imperfections",
    "Material",
    "Operation",
]


#: validity ranges in SI, (lowest, highest) inclusive, of the quantity fields (see module doc)
LENGTH_RANGE = (1e-9, 1.0)  # m
MASS_RANGE = (1e-18, 1.0)  # kg
MODULUS_RANGE = (1e3, 1e13)  # Pa
DENSITY_RANGE = (1.0, 1e5)  # kg/m^3
PERMITTIVITY_RANGE = (1e-13, 1e-8)  # F/m
VOLTAGE_RANGE = (0.0, 1e4)  # V
RATE_RANGE = (-1e7, 1e7)  # rad/s
QUALITY_RANGE = (1e-3, 1e15)  # 1e15 stands for "undamped"
COUPLING_RANGE = (-1.0, 1.0)  # dimensionless; |ζ| = 1 is excluded (indefinite pair)
SKEW_RANGE = (-math.radians(10.0), math.radians(10.0))  # rad
LEAK_RANGE = (-1.0, 1.0)  # dimensionless
#: longest device name [characters]
MAX_NAME_CHARS = 200
#: largest device file [bytes]
MAX_FILE_BYTES = 1 << 20


class DeviceError(ValueError):
    """An invalid device or operating point; the message names the field, the value and the rule."""


def check_number(name: str, value: Any, *, positive: bool = False,
                 nonnegative: bool = False, low: float | None = None,
                 high: float | None = None) -> float:
    """``value`` as a finite float, or :class:`DeviceError` naming ``name``, the value and the rule.

    The one validator for numeric analysis options (voltages, detunings, rates, ...).

    Parameters
    ----------
    name : str
        Name of the option or field in the message.
    value : object
        The value to check (a number, or anything that ``float`` accepts).
    positive, nonnegative : bool, optional
        Require > 0 or >= 0.
    low, high : float, optional
        Inclusive bounds of the model's validity range.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    DeviceError
        ``"<name> = <value>: <rule>"``.

    Examples
    --------
    >>> check_number("sigma_hz", "12.5")
    12.5
    >>> check_number("vac", -1, nonnegative=True)
    Traceback (most recent call last):
    ...
    beamgyro.device.DeviceError: vac = -1: must be >= 0
    """
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise DeviceError(f"{name} = {short_repr(value)}: must be a number") from None
    if not math.isfinite(v):
        raise DeviceError(f"{name} = {short_repr(value)}: must be finite")
    if positive and not v > 0:
        raise DeviceError(f"{name} = {short_repr(value)}: must be > 0")
    if nonnegative and not v >= 0:
        raise DeviceError(f"{name} = {short_repr(value)}: must be >= 0")
    if low is not None and not v >= low:
        raise DeviceError(f"{name} = {short_repr(value)}: must be >= {low:g}")
    if high is not None and not v <= high:
        raise DeviceError(f"{name} = {short_repr(value)}: must be <= {high:g}")
    return v


class _Section(BaseModel):
    """A table of the device file: unit conversion (:data:`UNITS`), signs and the validity
    ranges (:data:`RANGES`, SI, inclusive) of its quantity fields."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_assignment=True)
    UNITS: ClassVar[dict[str, str]] = {}
    POSITIVE: ClassVar[tuple[str, ...]] = ()
    NONNEGATIVE: ClassVar[tuple[str, ...]] = ()
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {}

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise DeviceError(
                _format_validation_error(exc, prefix=f"{type(self).__name__.lower()}.")
            ) from None

    @model_validator(mode="before")
    @classmethod
    def _convert_units(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        out = dict(data)
        for key, unit in cls.UNITS.items():
            if key in out and out[key] is not None:
                out[key] = parse_quantity(out[key], unit, key)
        return out

    @model_validator(mode="after")
    def _check_ranges(self) -> _Section:
        for key in self.POSITIVE:
            val = getattr(self, key)
            if val is not None and not val > 0:
                raise ValueError(f"{key} = {val!r}: must be > 0")
        for key in self.NONNEGATIVE:
            val = getattr(self, key)
            if val is not None and not val >= 0:
                raise ValueError(f"{key} = {val!r}: must be >= 0")
        for key, (lo, hi) in self.RANGES.items():
            val = getattr(self, key)
            if val is None or lo <= val <= hi:
                continue
            unit = self.UNITS[key]
            unit = "" if unit == "dimensionless" else f" {unit}"
            rule = f"must be >= {lo:g}{unit}" if val < lo else f"must be <= {hi:g}{unit}"
            raise ValueError(f"{key} = {val:.6g}{unit}: {rule} (the model's validity range)")
        return self


class Beam(_Section):
    """Cantilever beam [m]: ``width`` a along y (sense), ``thickness`` b along z (drive).

    Attributes
    ----------
    length : float
        L [m], from the clamp to the body.
    width : float
        a [m], along y (the sense bending direction).
    thickness : float
        b [m], along z (the drive bending direction).
    """

    length: float
    width: float
    thickness: float
    UNITS = {"length": "m", "width": "m", "thickness": "m"}
    POSITIVE = ("length", "width", "thickness")
    RANGES = dict.fromkeys(UNITS, LENGTH_RANGE)


class Body(_Section):
    """Rigid end body [m]; its centroid lies ``length/2`` beyond the beam tip (see module doc).

    Attributes
    ----------
    length, width, thickness : float
        Box dimensions [m] along x, y and z.
    model : {"rigid-body", "eccentric-point-mass", "tip-point-mass"}
        How the body enters the equations (module doc).
    mass : float or None
        Overrides density x volume [kg] when given.
    """

    length: float
    width: float
    thickness: float
    model: Literal["rigid-body", "eccentric-point-mass", "tip-point-mass"] = "rigid-body"
    mass: float | None = None
    UNITS = {"length": "m", "width": "m", "thickness": "m", "mass": "kg"}
    POSITIVE = ("length", "width", "thickness", "mass")
    RANGES = dict.fromkeys(("length", "width", "thickness"), LENGTH_RANGE) | {"mass": MASS_RANGE}


class Material(_Section):
    """Linear elastic material: Young's modulus [Pa] and density [kg/m^3].

    Attributes
    ----------
    youngs_modulus : float
        E [Pa].
    density : float
        ρ [kg/m^3].
    """

    youngs_modulus: float
    density: float
    UNITS = {"youngs_modulus": "Pa", "density": "kg/m^3"}
    POSITIVE = ("youngs_modulus", "density")
    RANGES = {"youngs_modulus": MODULUS_RANGE, "density": DENSITY_RANGE}


class Electrodes(_Section):
    """Parallel-plate electrodes acting at the body's centre of mass (area = length x width).

    Attributes
    ----------
    width, length : float
        Electrode dimensions [m] (``length`` along x).
    drive_gap, sense_gap : float
        Gaps g_w and g_v [m] at rest.
    permittivity : float
        ε of the gap [F/m].
    """

    width: float
    length: float
    drive_gap: float
    sense_gap: float
    permittivity: float = 8.854187817e-12
    UNITS = {
        "width": "m",
        "length": "m",
        "drive_gap": "m",
        "sense_gap": "m",
        "permittivity": "F/m",
    }
    POSITIVE = ("width", "length", "drive_gap", "sense_gap", "permittivity")
    RANGES = dict.fromkeys(("width", "length", "drive_gap", "sense_gap"), LENGTH_RANGE) | {
        "permittivity": PERMITTIVITY_RANGE}

    @property
    def area(self) -> float:
        """Electrode area A = length * width [m^2]."""
        return self.length * self.width


class Operation(_Section):
    """Operating point: DC/AC voltages [V], base rotation rate [rad/s], quality factors [-].

    Attributes
    ----------
    drive_dc, sense_dc : float
        DC voltages V_w, V_v [V].
    drive_ac : float
        AC drive amplitude V_AC [V].
    rotation_rate : float
        Base rotation rate Ω about the beam axis [rad/s] (TOML: any rate unit).
    quality_factor_drive, quality_factor_sense : float
        Q of each axis.
    """

    drive_dc: float = 0.0
    sense_dc: float = 0.0
    drive_ac: float = 0.0
    rotation_rate: float = 0.0
    quality_factor_drive: float = 400.0
    quality_factor_sense: float = 400.0
    UNITS = {
        "drive_dc": "V",
        "sense_dc": "V",
        "drive_ac": "V",
        "rotation_rate": "rad/s",
        "quality_factor_drive": "dimensionless",
        "quality_factor_sense": "dimensionless",
    }
    POSITIVE = ("quality_factor_drive", "quality_factor_sense")
    NONNEGATIVE = ("drive_dc", "sense_dc", "drive_ac")
    RANGES = dict.fromkeys(("drive_dc", "sense_dc", "drive_ac"), VOLTAGE_RANGE) | {
        "rotation_rate": RATE_RANGE,
        "quality_factor_drive": QUALITY_RANGE,
        "quality_factor_sense": QUALITY_RANGE,
    }

    @property
    def rotation_rate_deg_s(self) -> float:
        """Base rotation rate Ω [deg/s] (to 12 significant digits: the rad/s value is stored
        rounded to 15, so 18 °/s reads back as 18.0 rather than 17.99999999999998)."""
        return float(f"{math.degrees(self.rotation_rate):.12g}")


class Imperfections(_Section):
    """Fabrication imperfections of the drive/sense pair (all zero: the perfect device).

    ``damping_coupling`` ζ_c, ``stiffness_coupling`` ζ_k (dimensionless, abs(ζ) < 1): symmetric
    coupling of the first drive and sense modes, c_qp = ζ_c √(c_q c_p), k_qp = ζ_k √(k_q k_p)
    (c: modal damping, k: DC-loaded modal stiffness at the operating point). ``sidewall_skew``
    [rad] (a unit string such as ``"0.1 deg"``): sidewall angle of a parallelogram beam section,
    I_yz = tan θ · a b³ / 12. ``drive_force_leak`` (dimensionless, abs(λ) ≤ 1): the sense axis
    feels λ times the drive electrode force. See docs/imperfections.md.

    Attributes
    ----------
    damping_coupling, stiffness_coupling : float
        ζ_c and ζ_k.
    sidewall_skew : float
        θ [rad].
    drive_force_leak : float
        λ.
    """

    damping_coupling: float = 0.0
    stiffness_coupling: float = 0.0
    sidewall_skew: float = 0.0
    drive_force_leak: float = 0.0
    UNITS = {
        "damping_coupling": "dimensionless",
        "stiffness_coupling": "dimensionless",
        "sidewall_skew": "rad",
        "drive_force_leak": "dimensionless",
    }
    RANGES = {"damping_coupling": COUPLING_RANGE, "stiffness_coupling": COUPLING_RANGE,
              "sidewall_skew": SKEW_RANGE, "drive_force_leak": LEAK_RANGE}

    @model_validator(mode="after")
    def _check_strict(self) -> Imperfections:
        for key in ("damping_coupling", "stiffness_coupling"):
            val = getattr(self, key)
            if abs(val) >= 1.0:
                raise ValueError(f"{key} = {val:.6g}: must satisfy |{key}| < 1 (a coupling "
                                 "of the drive/sense pair)")
        return self

    @property
    def any(self) -> bool:
        """True when some imperfection is non-zero."""
        return any(getattr(self, k) != 0.0 for k in self.UNITS)

    @property
    def sidewall_skew_deg(self) -> float:
        """Sidewall skew θ [deg] (to 12 significant digits, as ``rotation_rate_deg_s``)."""
        return float(f"{math.degrees(self.sidewall_skew):.12g}")


def _format_validation_error(exc: ValidationError, prefix: str = "") -> str:
    """The problems as one line, ``section.field = value: rule; ...``: keys and values are
    echoed by :func:`short_repr`, each problem is cut to 200 characters and problems beyond
    about 300 characters are counted, not listed."""
    parts = []
    for err in exc.errors():
        inner = (err.get("ctx") or {}).get("error")
        if isinstance(inner, DeviceError):
            parts.append(short_text(str(inner), 200))
            continue
        loc = prefix + ".".join(short_text(str(p)) for p in err["loc"])
        loc = loc.rstrip(".")
        msg = short_text(err["msg"].removeprefix("Value error, "), 160)
        value = short_repr(err.get("input"))
        if err["type"] == "extra_forbidden":
            part = f"{loc} = {value}: unknown key"
        elif err["type"] == "missing":
            part = f"{loc}: required value is missing"
        elif err["type"] == "value_error":
            # our validators phrase messages as "field = value: rule"
            head = loc.rsplit(".", 1)[0] + "." if "." in loc or prefix else ""
            part = f"{prefix}{msg}" if prefix and not err["loc"] else f"{head}{msg}"
        else:
            part = f"{loc} = {value}: {msg}"
        parts.append(short_text(part.replace("\n", " "), 200))
    shown = parts[:1]
    for part in parts[1:]:
        if len("; ".join([*shown, part])) > 300:
            break
        shown.append(part)
    more = len(parts) - len(shown)
    return "; ".join(shown) + (f" (and {more} more problem{'s' * (more > 1)})" if more else "")


def _read_device_text(path: Path) -> str:
    """The text of a device file: a regular file of at most :data:`MAX_FILE_BYTES` bytes of
    UTF-8 (a leading byte-order mark is dropped); :class:`DeviceError` otherwise. The file's
    type is checked before it is opened, so a FIFO or a device never blocks the reader."""
    where = f"device file {short_repr(str(path))}"
    try:
        info = path.stat()
        if stat.S_ISDIR(info.st_mode):
            raise DeviceError(f"{where}: is a directory, not a file")
        if not stat.S_ISREG(info.st_mode):
            raise DeviceError(f"{where}: not a regular file")
        if info.st_size > MAX_FILE_BYTES:
            raise DeviceError(f"{where}: too large ({info.st_size} bytes; at most "
                              f"{MAX_FILE_BYTES})")
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except DeviceError:
        raise
    except OSError as exc:
        raise DeviceError(f"{where}: cannot read ({exc.strerror or type(exc).__name__})") from None
    except ValueError:  # e.g. an embedded NUL byte in the path
        raise DeviceError(f"{where}: not a valid path") from None
    if len(raw) > MAX_FILE_BYTES:
        raise DeviceError(f"{where}: too large (more than {MAX_FILE_BYTES} bytes)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DeviceError(f"{where}: not UTF-8 text (invalid byte 0x{raw[exc.start]:02x} at "
                          f"offset {exc.start})") from None
    return text.removeprefix("\ufeff")


class Device(BaseModel):
    """A beam - rigid body gyroscope (SI units throughout).

    Construct from keyword sections, :meth:`from_toml`, :meth:`thesis` (reference device that
    reproduces the thesis tables) or :meth:`thesis_as_printed` (Table 3.1 exactly as printed).
    Invalid values raise :class:`DeviceError`.

    Attributes
    ----------
    name : str
        A name for reports (at most 200 characters).
    beam : Beam
        The cantilever.
    body : Body or None
        The end body (None: a bare cantilever).
    material : Material
        The material of beam and body.
    electrodes : Electrodes
        The drive and sense electrodes.
    operation : Operation
        The operating point.
    imperfections : Imperfections
        Fabrication imperfections (all zero by default).

    Examples
    --------
    >>> dev = Device.thesis()
    >>> dev.beam.length, dev.electrodes.drive_gap
    (0.0004, 2e-06)
    >>> dev.model_copy(update={"name": "mine"}).name
    'mine'
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field("device", max_length=MAX_NAME_CHARS)
    beam: Beam
    body: Body | None = None
    material: Material
    electrodes: Electrodes
    operation: Operation = Operation()
    imperfections: Imperfections = Imperfections()

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise DeviceError(_format_validation_error(exc)) from None

    @field_validator("name")
    @classmethod
    def _check_name(cls, name: str) -> str:
        if any(ord(c) < 32 or ord(c) == 127 for c in name):
            raise ValueError(f"name = {short_repr(name)}: must not contain control characters "
                             "(newline, tab, ...)")
        return name

    def model_copy(self, *, update: dict[str, Any] | None = None, deep: bool = False) -> Device:
        """Copy with ``update`` applied and *re-validated* (unlike pydantic's default)."""
        data = self.model_dump()
        for key, val in (update or {}).items():
            data[key] = val.model_dump() if isinstance(val, BaseModel) else val
        return Device(**data)

    def with_operation(self, **changes: Any) -> Device:
        """Copy with operating-point fields changed (values as unit strings or SI numbers)."""
        op = self.operation.model_dump()
        op.update(changes)
        return self.model_copy(update={"operation": op})

    # -- derived body properties -------------------------------------------------------------
    @property
    def body_mass(self) -> float:
        """End-body mass M [kg] (0 for a bare beam)."""
        if self.body is None:
            return 0.0
        if self.body.mass is not None:
            return self.body.mass
        b = self.body
        return self.material.density * b.length * b.width * b.thickness

    @property
    def eccentricity(self) -> float:
        """Distance e [m] from the beam tip to the body's centre of mass."""
        if self.body is None or self.body.model == "tip-point-mass":
            return 0.0
        return 0.5 * self.body.length

    @property
    def body_inertias(self) -> tuple[float, float, float]:
        """Central principal moments (J_ξξ, J_ηη, J_ζζ) [kg m^2] of the end body (eqs. 2.44-2.46).

        ξ along the beam axis x, η along y (width), ζ along z (thickness); J_ηη governs the
        body rotation in the drive (w, z) plane and J_ζζ in the sense (v, y) plane.
        """
        if self.body is None or self.body.model != "rigid-body":
            return (0.0, 0.0, 0.0)
        b, mass = self.body, self.body_mass
        lx, ly, lz = b.length, b.width, b.thickness
        return (
            mass * (ly**2 + lz**2) / 12.0,
            mass * (lx**2 + lz**2) / 12.0,
            mass * (lx**2 + ly**2) / 12.0,
        )

    # -- TOML --------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict[str, Any], name: str | None = None) -> Device:
        """Build from a nested dict as read from TOML (unit strings allowed)."""
        if not isinstance(data, dict):
            raise DeviceError(f"device = {short_repr(data)}: must be a table of sections")
        data = dict(data)
        if name is not None and "name" not in data:
            data["name"] = name
        return cls(**data)

    @classmethod
    def from_toml(cls, path: str | Path) -> Device:
        """Load a device file (format: see ``beamgyro device init``)."""
        path = Path(path)
        try:
            data = tomllib.loads(_read_device_text(path))
        except tomllib.TOMLDecodeError as exc:
            raise DeviceError(f"device file {short_repr(str(path))}: not valid TOML "
                              f"({short_text(str(exc), 120)})") from None
        except RecursionError:
            raise DeviceError(f"device file {short_repr(str(path))}: not valid TOML (nested "
                              "too deeply)") from None
        return cls.from_dict(data, name=path.stem)

    def to_toml(self) -> str:
        """Serialise to the TOML device format with explicit units."""
        lines = [f"name = {json.dumps(self.name)}", ""]

        def q(val: float, unit: str) -> str:
            return f'"{val:.15g} {unit}"'

        b = self.beam
        lines += [
            "[beam]        # a along y (sense), b along z (drive)",
            f"length = {q(b.length * 1e6, 'um')}",
            f"width = {q(b.width * 1e6, 'um')}",
            f"thickness = {q(b.thickness * 1e6, 'um')}",
            "",
        ]
        if self.body is not None:
            d = self.body
            lines += [
                "[body]        # rigid end body; centroid at length/2 beyond the beam tip",
                f"length = {q(d.length * 1e6, 'um')}        # along x",
                f"width = {q(d.width * 1e6, 'um')}",
                f"thickness = {q(d.thickness * 1e6, 'um')}",
                f'model = "{d.model}"   # or "eccentric-point-mass", "tip-point-mass"',
            ]
            if d.mass is not None:
                lines.append(f"mass = {q(d.mass, 'kg')}")
            lines.append("")
        m = self.material
        lines += [
            "[material]",
            f"youngs_modulus = {q(m.youngs_modulus / 1e9, 'GPa')}",
            f"density = {q(m.density, 'kg/m^3')}",
            "",
        ]
        e = self.electrodes
        lines += [
            "[electrodes]",
            f"width = {q(e.width * 1e6, 'um')}",
            f"length = {q(e.length * 1e6, 'um')}        # along x (area = length * width)",
            f"drive_gap = {q(e.drive_gap * 1e6, 'um')}",
            f"sense_gap = {q(e.sense_gap * 1e6, 'um')}",
            f"permittivity = {q(e.permittivity, 'F/m')}",
            "",
        ]
        o = self.operation
        lines += [
            "[operation]",
            f"drive_dc = {q(o.drive_dc, 'V')}",
            f"sense_dc = {q(o.sense_dc, 'V')}",
            f"drive_ac = {q(o.drive_ac, 'V')}",
            f"rotation_rate = {q(o.rotation_rate_deg_s, 'deg/s')}",
            f"quality_factor_drive = {o.quality_factor_drive:.15g}",
            f"quality_factor_sense = {o.quality_factor_sense:.15g}",
            "",
        ]
        imp = self.imperfections
        if imp.any:  # the perfect device writes no table (files stay as they were)
            lines += [
                "[imperfections]   # docs/imperfections.md",
                f"damping_coupling = {imp.damping_coupling:.15g}",
                f"stiffness_coupling = {imp.stiffness_coupling:.15g}",
                f"sidewall_skew = {q(imp.sidewall_skew_deg, 'deg')}",
                f"drive_force_leak = {imp.drive_force_leak:.15g}",
                "",
            ]
        return "\n".join(lines)

    def save_toml(self, path: str | Path) -> Path:
        """Write :meth:`to_toml` to ``path`` atomically (:func:`beamgyro.fileio.atomic_write`:
        a reader sees the old or the new file, never part of one); returns the path."""
        from .fileio import atomic_write

        return atomic_write(path, self.to_toml())

    # -- reference devices -------------------------------------------------------------------
    @classmethod
    def thesis(cls) -> Device:
        """Reference device reading that reproduces the thesis tables (the default everywhere).

        Table 3.1 geometry with E = 169 GPa, ε = 8.85e-12 F/m and an electrode as long as the
        body (A = L_M h = 2 e h). See docs/errata.md for the evidence.
        """
        return cls(
            name="thesis",
            beam={"length": "400 um", "width": "10 um", "thickness": "10 um"},
            body={"length": "80 um", "width": "150 um", "thickness": "10 um"},
            material={"youngs_modulus": "169 GPa", "density": "2330 kg/m^3"},
            electrodes={
                "width": "10 um",
                "length": "80 um",
                "drive_gap": "2 um",
                "sense_gap": "2 um",
                "permittivity": "8.85e-12 F/m",
            },
            operation={
                "drive_dc": "10.731 V",
                "sense_dc": "3 V",
                "drive_ac": "0.3 V",
                "rotation_rate": "18 deg/s",
                "quality_factor_drive": 400,
                "quality_factor_sense": 400,
            },
        )

    @classmethod
    def thesis_as_printed(cls) -> Device:
        """Table 3.1 exactly as printed: E = 160 GPa, ε = 8.854e-12 F/m, A = e h (eq. 2.66)."""
        ref = cls.thesis()
        return ref.model_copy(
            update={
                "name": "thesis-as-printed",
                "material": {"youngs_modulus": "160 GPa", "density": "2330 kg/m^3"},
                "electrodes": ref.electrodes.model_dump()
                | {"length": 40e-6, "permittivity": 8.854e-12},
            }
        )
