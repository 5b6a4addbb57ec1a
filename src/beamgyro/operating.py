"""The one owner of the operating point: (device, operating-point overrides) -> ROM, cached.

Every CLI command and report section gets its :class:`~beamgyro.rom.model.ReducedOrderModel`
from :func:`rom_at`. The cache is keyed on the device's canonical serialisation
(``Device.model_dump_json``, pydantic, deterministic) and the number of modes:

* the same device and operating point return the *same* ROM object;
* the same geometry at another operating point reuses the modal coefficients of a ROM already
  built (:meth:`ReducedOrderModel.with_operation`: no eigenproblem, no derivation), which is
  numerically identical to :meth:`ReducedOrderModel.from_device` at that point.

:func:`memo` is the companion result cache for expensive analyses of one ROM shared between
report sections (frequency-responses, slow flows, attractors, ...): keyed on the function, the
ROM's canonical key (device serialisation and modes) and the arguments.

Both caches are bounded (LRU) and process-wide; :func:`clear` empties them.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

from .device import Device

if TYPE_CHECKING:
    from .rom.model import ReducedOrderModel

__all__ = ["OperatingPoint", "clear", "device_at", "memo", "rom_at", "rom_key"]

T = TypeVar("T")

_ROM_CACHE_SIZE = 64
_BASE_CACHE_SIZE = 16
_RESULT_CACHE_SIZE = 256


@dataclass(frozen=True)
class OperatingPoint:
    """Operating-point overrides; ``None`` keeps the device's value.

    Voltages in V, ``rate_deg_s`` in deg/s (about the beam axis), quality factors
    dimensionless. ``quality_factor`` sets both axes; ``quality_factor_drive`` /
    ``quality_factor_sense`` override it per axis.
    """

    drive_dc: float | None = None
    sense_dc: float | None = None
    drive_ac: float | None = None
    rate_deg_s: float | None = None
    quality_factor: float | None = None
    quality_factor_drive: float | None = None
    quality_factor_sense: float | None = None

    def changes(self) -> dict[str, Any]:
        """The overrides as :class:`~beamgyro.device.Operation` field changes."""
        out: dict[str, Any] = {}
        for name in ("drive_dc", "sense_dc", "drive_ac"):
            val = getattr(self, name)
            if val is not None:
                out[name] = val
        if self.rate_deg_s is not None:
            out["rotation_rate"] = f"{self.rate_deg_s} deg/s"
        if self.quality_factor is not None:
            out["quality_factor_drive"] = self.quality_factor
            out["quality_factor_sense"] = self.quality_factor
        if self.quality_factor_drive is not None:
            out["quality_factor_drive"] = self.quality_factor_drive
        if self.quality_factor_sense is not None:
            out["quality_factor_sense"] = self.quality_factor_sense
        return out

    def apply(self, device: Device) -> Device:
        """``device`` at this operating point (the device itself when nothing is overridden)."""
        if not isinstance(device, Device):
            raise TypeError(f"device must be a Device, not {type(device).__name__}")
        ch = self.changes()
        return device.with_operation(**ch) if ch else device


def device_at(device: Device, point: OperatingPoint | None = None) -> Device:
    """``device`` with the overrides of ``point`` (validated; bad values raise DeviceError)."""
    return device if point is None else point.apply(device)


def _modes(n_modes: int | tuple[int, int]) -> tuple[int, int]:
    from .rom.model import _modes_pair

    return _modes_pair(n_modes)


class _LRU(OrderedDict):
    def __init__(self, size: int) -> None:
        super().__init__()
        self.size = size

    def get_lru(self, key: Hashable) -> Any:
        if key in self:
            self.move_to_end(key)
            return self[key]
        return _MISSING

    def put(self, key: Hashable, value: Any) -> None:
        self[key] = value
        self.move_to_end(key)
        while len(self) > self.size:
            self.popitem(last=False)


_MISSING = object()
_ROMS = _LRU(_ROM_CACHE_SIZE)
_BASES = _LRU(_BASE_CACHE_SIZE)
_RESULTS = _LRU(_RESULT_CACHE_SIZE)


def clear() -> None:
    """Empty the ROM and result caches."""
    _ROMS.clear()
    _BASES.clear()
    _RESULTS.clear()


def _geometry_key(device: Device) -> str:
    # the modal coefficients depend on neither the operating point nor the imperfections
    return device.model_dump_json(exclude={"operation", "imperfections"})


def rom_at(device: Device, point: OperatingPoint | None = None, *,
           n_modes: int | tuple[int, int] = 1) -> ReducedOrderModel:
    """The ROM of ``device`` at ``point`` (None: the device's own operating point), cached.

    Raises :class:`~beamgyro.device.DeviceError` for an operating point outside the model's
    validity (:func:`beamgyro.validity.check_operating_point`: a non-finite or negative
    override, a rotation rate beyond the structure's stability limit, a DC voltage at or
    beyond static pull-in), naming the CLI option of an overridden value (``--drive-dc``).
    """
    from .rom.model import ReducedOrderModel
    from .validity import check_operating_point

    if point is not None and not isinstance(point, OperatingPoint):
        raise TypeError(f"point must be an OperatingPoint or None, not {type(point).__name__}")
    if point is not None:  # the overrides' own rules first, named by their CLI options
        check_operating_point(device, point)
    target = device_at(device, point)
    nd, ns = _modes(n_modes)
    key = (target.model_dump_json(), nd, ns)
    rom = _ROMS.get_lru(key)
    if rom is not _MISSING:
        return rom
    gkey = (_geometry_key(target), nd, ns)
    base = _BASES.get_lru(gkey)
    if base is _MISSING:
        rom = ReducedOrderModel.from_device(target, n_modes)
        _BASES.put(gkey, rom)
    else:
        rom = base.at_device(target)
    _ROMS.put(key, rom)
    return rom


def rom_key(rom: ReducedOrderModel) -> tuple:
    """Canonical key of a ROM: its device serialisation, modes and whether it is damped.

    Two ROMs with the same key are numerically the same model (the damping matrix follows
    from Q unless it was zeroed, as :func:`beamgyro.dynamics.model.forcing_model` does).
    """
    undamped = not bool(rom.damping.any())
    return (rom.device.model_dump_json(), rom.n_drive, rom.n_sense, undamped)


def _freeze(value: Any) -> Hashable:
    """A hashable stand-in for an argument (floats by value, sequences as tuples)."""
    if isinstance(value, dict):
        return tuple(sorted((k, _freeze(v)) for k, v in value.items()))
    if isinstance(value, list | tuple):
        return tuple(_freeze(v) for v in value)
    if isinstance(value, float) and math.isnan(value):
        return ("nan",)
    if hasattr(value, "tolist"):
        return _freeze(value.tolist())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (type(value).__qualname__, _freeze(dataclasses.asdict(value)))
    hash(value)
    return value


def memo(fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)``, computed once per (function, canonical arguments).

    The result cache for deterministic analyses shared between report sections and rows
    (a frequency-response, a slow flow, attractors, ...). Arguments are bound to ``fn``'s
    signature with its defaults, so ``f(rom, 1.2)`` and ``f(rom, vac=1.2)`` share a result.
    A ROM argument is keyed by :func:`rom_key`, a Device by its serialisation; other
    arguments must be numbers, strings, None, sequences of them or dataclasses. A call that
    raises is not cached; the result is shared, so it must not be mutated.
    """
    try:
        sig: inspect.Signature | None = inspect.signature(fn)
    except (TypeError, ValueError):  # no introspectable signature: key on the call as given
        sig = None
    if sig is not None:
        bound = sig.bind(*args, **kwargs)
        bound.apply_defaults()
        items: tuple = tuple((k, _arg_key(v)) for k, v in bound.arguments.items())
    else:
        items = (tuple(_arg_key(a) for a in args),
                 tuple(sorted((k, _arg_key(v)) for k, v in kwargs.items())))
    key = (getattr(fn, "__module__", ""), getattr(fn, "__qualname__", repr(fn)), items)
    hit = _RESULTS.get_lru(key)
    if hit is not _MISSING:
        return hit
    out = fn(*args, **kwargs)
    _RESULTS.put(key, out)
    return out


def _arg_key(value: Any) -> Hashable:
    from .rom.model import ReducedOrderModel

    if isinstance(value, ReducedOrderModel):
        return ("rom",) + rom_key(value)
    if isinstance(value, Device):
        return ("device", value.model_dump_json())
    return _freeze(value)
