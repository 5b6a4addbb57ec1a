"""Device description: geometry, material, electrodes, damping and operating point.

A :class:`Device` is the single SI-valued, validated input of every analysis. It is loaded from
and saved to TOML files whose values are unit strings parsed by pint (``"400 um"``, ``"169 GPa"``,
``"18 deg/s"``). Bare numbers are taken as SI base units (m, Pa, kg/m^3, F/m, V, rad/s).

End-body models (thesis sections 2.5-2.6)
----------------------------------------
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
"""

from __future__ import annotations

import functools
import json
import math
import re
import tomllib
from pathlib import Path
from typing import Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

__all__ = [
    "Beam",
    "Body",
    "check_number",
    "Device",
    "DeviceError",
    "Electrodes",
    "Material",
    "Operation",
]



@functools.lru_cache(maxsize=1)
def _unit_registry() -> Any:
    """The pint unit registry, built on first use (importing pint and building it costs about
    0.4 s, so a device that uses only the common units of :data:`_FAST_FACTORS` never does)."""
    import pint

    return pint.UnitRegistry()


class DeviceError(ValueError):
    """An invalid device or operating point; the message names the field, the value and the rule."""


def check_number(name: str, value: Any, *, positive: bool = False,
                 nonnegative: bool = False) -> float:
    """``value`` as a finite float, or :class:`DeviceError` naming ``name``, the value and the rule.

    The one validator for numeric analysis options (voltages, detunings, rates, ...).
    """
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise DeviceError(f"{name} = {value!r}: must be a number") from None
    if not math.isfinite(v):
        raise DeviceError(f"{name} = {value!r}: must be finite")
    if positive and not v > 0:
        raise DeviceError(f"{name} = {value!r}: must be > 0")
    if nonnegative and not v >= 0:
        raise DeviceError(f"{name} = {value!r}: must be >= 0")
    return v


def _parse_quantity(value: Any, unit: str, field: str) -> float:
    """Convert ``value`` (unit string or bare SI number) to a float in ``unit``."""
    try:
        return _to_float(value, unit)
    except ValueError as exc:
        raise ValueError(f"{field} = {value!r}: {exc}") from None


_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:inf|nan)"
_UNIT_TOKEN = r"[A-Za-zµμ°Ω_]+(?:\^[+-]?\d+)?"
_UNIT = rf"(?:1\s*/\s*)?{_UNIT_TOKEN}(?:\s*[*/·]?\s*{_UNIT_TOKEN})*"
_QUANTITY_RE = re.compile(rf"^\s*(?P<num>{_NUMBER})\s*(?P<unit>{_UNIT})?\s*$")
_SIGNIFICANT_DIGITS = 15  # parsed values are rounded so that TOML round trips are exact


#: (unit text, target unit) -> conversion factor, for the common units of device files. pint
#: converts a multiplicative unit as ``magnitude * factor``; these are its factors (checked
#: bit for bit against pint in tests/test_device.py), so the fast path gives pint's floats.
#: Any other unit text, and every error, goes through pint.
_FAST_FACTORS: dict[tuple[str, str], float] = {
    ("m", "m"): 1.0, ("mm", "m"): 0.001, ("um", "m"): 1e-06, ("µm", "m"): 1e-06,
    ("μm", "m"): 1e-06, ("nm", "m"): 1e-09,
    ("kg", "kg"): 1.0, ("g", "kg"): 0.001, ("mg", "kg"): 1e-06, ("ug", "kg"): 1e-09,
    ("ng", "kg"): 1.0000000000000002e-12,
    ("Pa", "Pa"): 1.0, ("MPa", "Pa"): 1000000.0, ("GPa", "Pa"): 1000000000.0,
    ("kg/m^3", "kg/m^3"): 1.0, ("F/m", "F/m"): 1.0, ("pF/m", "F/m"): 1e-12,
    ("V", "V"): 1.0, ("mV", "V"): 0.001,
    ("rad/s", "rad/s"): 1.0, ("deg/s", "rad/s"): 0.017453292519943295,
    ("rpm", "rad/s"): 0.10471975511965977, ("", "dimensionless"): 1.0,
}


def _pint_to_float(number: float, unit_text: str | None, unit: str) -> float:
    """``number unit_text`` in ``unit`` by pint (ValueError with the rule when impossible)."""
    import pint

    try:
        q = _unit_registry().Quantity(number, unit_text or "")
    except Exception as exc:  # pint raises many exception kinds
        raise ValueError(f"cannot parse as a quantity ({exc.__class__.__name__})") from None
    if not unit_text and unit != "dimensionless":
        raise ValueError(f"missing unit; expected a quantity in {unit}")
    try:
        return float(q.to(unit).magnitude)
    except (pint.DimensionalityError, OverflowError):
        raise ValueError(f"wrong unit; expected a quantity convertible to {unit}") from None


def _to_float(value: Any, unit: str) -> float:
    if isinstance(value, bool):
        raise ValueError(f"expected a quantity in {unit}, got {value!r}")
    if isinstance(value, int | float):
        try:
            out = float(value)
        except OverflowError:
            raise ValueError("number too large") from None
    elif isinstance(value, str):
        match = _QUANTITY_RE.match(value)
        if match is None:
            raise ValueError(
                f"cannot parse as a quantity; write a number and a unit such as '10 um' "
                f"(expected a quantity in {unit})"
            )
        unit_text = match.group("unit")
        if unit_text and unit == "rad/s" and re.search(r"\bk?Hz\b", unit_text):
            raise ValueError("ambiguous unit Hz for a rotation rate; use deg/s, rad/s or rpm")
        factor = _FAST_FACTORS.get((unit_text or "", unit))
        if factor is not None:  # exactly what pint computes: magnitude * factor
            out = float(match.group("num")) * factor
        else:
            out = _pint_to_float(float(match.group("num")), unit_text, unit)
    else:
        raise ValueError(f"expected a quantity in {unit}, got {value!r}")
    if not math.isfinite(out):
        raise ValueError("must be a finite number")
    return float(f"{out:.{_SIGNIFICANT_DIGITS}g}")


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_assignment=True)
    UNITS: ClassVar[dict[str, str]] = {}
    POSITIVE: ClassVar[tuple[str, ...]] = ()
    NONNEGATIVE: ClassVar[tuple[str, ...]] = ()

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
                out[key] = _parse_quantity(out[key], unit, key)
        return out

    @model_validator(mode="after")
    def _check_signs(self) -> _Section:
        for key in self.POSITIVE:
            val = getattr(self, key)
            if val is not None and not val > 0:
                raise ValueError(f"{key} = {val!r}: must be > 0")
        for key in self.NONNEGATIVE:
            val = getattr(self, key)
            if val is not None and not val >= 0:
                raise ValueError(f"{key} = {val!r}: must be >= 0")
        return self


class Beam(_Section):
    """Cantilever beam [m]: ``width`` a along y (sense), ``thickness`` b along z (drive)."""

    length: float
    width: float
    thickness: float
    UNITS = {"length": "m", "width": "m", "thickness": "m"}
    POSITIVE = ("length", "width", "thickness")


class Body(_Section):
    """Rigid end body [m]; its centroid lies ``length/2`` beyond the beam tip (see module doc)."""

    length: float
    width: float
    thickness: float
    model: Literal["rigid-body", "eccentric-point-mass", "tip-point-mass"] = "rigid-body"
    mass: float | None = None
    UNITS = {"length": "m", "width": "m", "thickness": "m", "mass": "kg"}
    POSITIVE = ("length", "width", "thickness", "mass")


class Material(_Section):
    """Linear elastic material: Young's modulus [Pa] and density [kg/m^3]."""

    youngs_modulus: float
    density: float
    UNITS = {"youngs_modulus": "Pa", "density": "kg/m^3"}
    POSITIVE = ("youngs_modulus", "density")


class Electrodes(_Section):
    """Parallel-plate electrodes acting at the body's centre of mass (area = length x width)."""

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

    @property
    def area(self) -> float:
        """Electrode area A = length * width [m^2]."""
        return self.length * self.width


class Operation(_Section):
    """Operating point: DC/AC voltages [V], base rotation rate [rad/s], quality factors [-]."""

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

    @property
    def rotation_rate_deg_s(self) -> float:
        """Base rotation rate Ω [deg/s] (to 12 significant digits: the rad/s value is stored
        rounded to 15, so 18 °/s reads back as 18.0 rather than 17.99999999999998)."""
        return float(f"{math.degrees(self.rotation_rate):.12g}")


def _format_validation_error(exc: ValidationError, prefix: str = "") -> str:
    """One line per problem: ``section.field = value: rule``."""
    parts = []
    for err in exc.errors():
        inner = (err.get("ctx") or {}).get("error")
        if isinstance(inner, DeviceError):
            parts.append(str(inner))
            continue
        loc = prefix + ".".join(str(p) for p in err["loc"])
        loc = loc.rstrip(".")
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            parts.append(f"{loc} = {err.get('input')!r}: unknown key")
        elif err["type"] == "missing":
            parts.append(f"{loc}: required value is missing")
        elif err["type"] == "value_error":
            # our validators phrase messages as "field = value: rule"
            head = loc.rsplit(".", 1)[0] + "." if "." in loc or prefix else ""
            parts.append(f"{prefix}{msg}" if prefix and not err["loc"] else f"{head}{msg}")
        else:
            parts.append(f"{loc} = {err.get('input')!r}: {msg}")
    return "; ".join(parts)


class Device(BaseModel):
    """A beam - rigid body gyroscope (SI units throughout).

    Construct from keyword sections, :meth:`from_toml`, :meth:`thesis` (reference device that
    reproduces the thesis tables) or :meth:`thesis_as_printed` (Table 3.1 exactly as printed).
    Invalid values raise :class:`DeviceError`.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = "device"
    beam: Beam
    body: Body | None = None
    material: Material
    electrodes: Electrodes
    operation: Operation = Operation()

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise DeviceError(_format_validation_error(exc)) from None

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
        data = dict(data)
        if name is not None and "name" not in data:
            data["name"] = name
        return cls(**data)

    @classmethod
    def from_toml(cls, path: str | Path) -> Device:
        """Load a device file (format: see ``beamgyro device init``)."""
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise DeviceError(f"cannot read device file {str(path)!r}: {exc.strerror}") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise DeviceError(f"{path}: not valid TOML ({exc})") from None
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
