"""The one set of continuation settings, embedded in every method's options.

:class:`ContinuationOptions` holds the settings of a pseudo-arclength run of
:func:`~beamgyro.continuation.continue_branch` that the response methods share (steps, step
bounds, number of steps, parameter scale, corrector tolerance, two-sided sweeps). Each
method's options (``ShootingOptions``, ``HarmonicOptions``, ``PerturbationOptions``,
``SwitchOptions``) embeds one as its field ``continuation`` with the method's own defaults,
through :func:`embeds_continuation`, which keeps the flat keyword names of the past working:
``ShootingOptions(ds=0.01)``, ``shooting_options(ds=0.01)``, ``dataclasses.replace(o,
ds=0.01)`` and the attribute ``o.ds`` all read or write ``o.continuation.ds``.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

__all__ = ["CONTINUATION_NAMES", "ContinuationOptions", "embeds_continuation"]

T = TypeVar("T")


@dataclass(frozen=True)
class ContinuationOptions:
    """Settings of one continuation run (the arclength is scaled by ``parameter_scale``).

    Attributes
    ----------
    ds : float or None
        Initial arclength step (None: the method's default).
    ds_min : float
        Smallest step; a correction that fails at it ends the branch.
    ds_max : float or None
        Largest step (None: the method's default).
    max_steps : int
        Most continuation steps per branch.
    parameter_scale : float or None
        Parameter unit in the arclength ``ds² = |du|² + (dp/scale)²`` (None: the method's
        default, e.g. the bandwidth f_q/Q_D for σ, 0.5 V for V_AC).
    tol : float
        Newton tolerance of the corrector (relative step size, ``max|dz| <= tol (1 +
        max|z|)``); the methods use it for their single-point Newton too.
    two_sided : bool
        Also continue from the other end of the window when the first branch does not return
        to the solution found there (methods with windowed sweeps).
    """

    ds: float | None = None
    ds_min: float = 1e-6
    ds_max: float | None = None
    max_steps: int = 3000
    parameter_scale: float | None = None
    tol: float = 1e-10
    two_sided: bool = True

    def engine_keywords(self, ds: float, ds_max: float, parameter_scale: float | None = None
                        ) -> dict[str, Any]:
        """Keywords of :func:`~beamgyro.continuation.continue_branch` for this run.

        Parameters
        ----------
        ds, ds_max : float
            The method's initial and largest step, used where :attr:`ds` / :attr:`ds_max`
            are None (or zero).
        parameter_scale : float, optional
            The method's parameter scale, used where :attr:`parameter_scale` is None.

        Returns
        -------
        dict
            ``ds``, ``ds_min``, ``ds_max``, ``max_steps``, ``tol`` and (when known)
            ``parameter_scale``.
        """
        out: dict[str, Any] = {"ds": self.ds or ds, "ds_min": self.ds_min,
                               "ds_max": self.ds_max or ds_max, "max_steps": self.max_steps,
                               "tol": self.tol}
        scale = self.parameter_scale or parameter_scale
        if scale is not None:
            out["parameter_scale"] = scale
        return out


CONTINUATION_NAMES = tuple(f.name for f in dataclasses.fields(ContinuationOptions))
"""The flat keyword names of :class:`ContinuationOptions`' fields."""


def _flat_property(name: str) -> property:
    def get(self: Any) -> Any:
        return getattr(self.continuation, name)

    get.__doc__ = f"``continuation.{name}`` (:class:`ContinuationOptions`)."
    return property(get)


def embeds_continuation(defaults: ContinuationOptions, names: tuple[str, ...]
                        ) -> Callable[[type[T]], type[T]]:
    """Class decorator: a frozen options dataclass with a ``continuation`` field, flat names kept.

    The decorated class's ``__init__`` takes the flat keywords ``names`` (fields of
    :class:`ContinuationOptions`) and applies them to ``continuation`` (``defaults`` when not
    given); each flat name reads back as a property. Use it on top of ``@dataclass``.

    Parameters
    ----------
    defaults : ContinuationOptions
        The method's default settings.
    names : tuple of str
        The flat keywords the method has always accepted.

    Returns
    -------
    callable
        The decorator.
    """
    unknown = set(names) - set(CONTINUATION_NAMES)
    if unknown:
        raise ValueError(f"not ContinuationOptions fields: {sorted(unknown)}")

    def decorate(cls: type[T]) -> type[T]:
        init = cls.__init__

        def __init__(self: Any, *args: Any, continuation: ContinuationOptions | None = None,
                     **kw: Any) -> None:
            base = defaults if continuation is None else continuation
            if not isinstance(base, ContinuationOptions):
                raise TypeError(f"continuation = {base!r}: must be a ContinuationOptions")
            flat = {k: kw.pop(k) for k in names if k in kw}
            init(self, *args, continuation=dataclasses.replace(base, **flat) if flat else base,
                 **kw)

        __init__.__doc__ = init.__doc__
        sig = inspect.signature(init)
        __init__.__signature__ = sig.replace(parameters=[  # type: ignore[attr-defined]
            *sig.parameters.values(),
            *(inspect.Parameter(k, inspect.Parameter.KEYWORD_ONLY,
                                default=getattr(defaults, k)) for k in names)])
        cls.__init__ = __init__  # type: ignore[method-assign]
        cls.flat_continuation_names = tuple(names)  # type: ignore[attr-defined]
        for name in names:
            setattr(cls, name, _flat_property(name))
        return cls

    return decorate
