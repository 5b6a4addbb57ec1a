"""The error of bad input and the one numeric-option validator.

:class:`DeviceError` is what every layer raises for an invalid device, operating point or
option: one line ``"<field> = <value>: <rule>"`` that the CLI prints with exit status 2
(docs/robustness.md). It lives here, below every layer, so that file output
(:mod:`beamgyro._core.files`) and the device (:mod:`beamgyro.device`) share it without an
import cycle; its public home is :mod:`beamgyro.device`.
"""

from __future__ import annotations

import math
from typing import Any

from beamgyro._core.units import short_repr

__all__ = ["DeviceError", "check_number"]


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
    beamgyro._core.errors.DeviceError: vac = -1: must be >= 0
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

