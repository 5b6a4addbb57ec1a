"""Result types shared by every frequency- and force-response method (perturbation, shooting).

Amplitude convention (the thesis plots the body centre): ``drive_amplitude`` is the largest
value of w_c over one forcing period (static + dynamic, fraction of the gap), ``sense_amplitude``
likewise for v_c; ``drive_dynamic_amplitude`` / ``sense_dynamic_amplitude`` are (max − min)/2.
The detuning σ is in Hz relative to the effective drive frequency ω_q of the ROM's linearisation
(``ReducedOrderModel.effective_frequencies_hz()[0]``): Ω_e = 2π (f_q + σ). The thesis labels
σ in "kHz" where the magnitudes only make sense in Hz (docs/errata.md).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

__all__ = ["ResponseBranch", "ResponsePoint", "ResponseResult"]

ParameterName = Literal["sigma_hz", "vac_v"]


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, np.generic):
        return _jsonable(x.item())
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


@dataclass(frozen=True, eq=False)
class ResponseBranch:
    """One continued branch of steady periodic responses.

    Attributes
    ----------
    parameter_name : "sigma_hz" (frequency-response) or "vac_v" (force-response).
    parameter : σ [Hz] or V_AC [V] along the branch.
    drive_amplitude, sense_amplitude : max over a period of w_c, v_c [gap fraction].
    drive_dynamic_amplitude, sense_dynamic_amplitude : (max − min)/2 [gap fraction].
    stable : stability of each point.
    multipliers_abs_max : largest Floquet multiplier modulus (shooting only).
    """

    parameter_name: ParameterName
    parameter: np.ndarray
    drive_amplitude: np.ndarray
    sense_amplitude: np.ndarray
    drive_dynamic_amplitude: np.ndarray
    sense_dynamic_amplitude: np.ndarray
    stable: np.ndarray
    multipliers_abs_max: np.ndarray | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON shape of one branch (``beamgyro frequency-response --json``)."""
        out = {
            self.parameter_name: self.parameter,
            "drive_amplitude": self.drive_amplitude,
            "sense_amplitude": self.sense_amplitude,
            "stable": [bool(s) for s in self.stable],
            "drive_dynamic_amplitude": self.drive_dynamic_amplitude,
            "sense_dynamic_amplitude": self.sense_dynamic_amplitude,
        }
        if self.multipliers_abs_max is not None:
            out["multipliers_abs_max"] = self.multipliers_abs_max
        return _jsonable(out)


@dataclass(frozen=True)
class ResponsePoint:
    """A special point (fold / jump, period-doubling, ...) of a response curve."""

    parameter_name: ParameterName
    parameter: float
    drive_amplitude: float
    sense_amplitude: float
    kind: str = "fold"

    def to_dict(self) -> dict:
        """JSON shape: ``{"sigma_hz": ..., "drive_amplitude": ..., "sense_amplitude": ...}``."""
        return _jsonable({
            self.parameter_name: self.parameter,
            "drive_amplitude": self.drive_amplitude,
            "sense_amplitude": self.sense_amplitude,
            "kind": self.kind,
        })


@dataclass(frozen=True, eq=False)
class ResponseResult:
    """A frequency-response (σ swept) or force-response (V_AC swept) with all branches.

    ``fixed`` holds the fixed parameters (e.g. ``{"vac_v": 1.2}`` or ``{"sigma_hz": -245}``),
    ``folds`` the fold (jump) points, ``special_points`` every other located bifurcation.
    """

    kind: Literal["frequency-response", "force-response"]
    method: Literal["perturbation", "shooting"]
    branches: list[ResponseBranch]
    folds: list[ResponsePoint]
    fixed: dict[str, float]
    success: bool
    message: str
    special_points: list[ResponsePoint] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def n_points(self) -> int:
        """Total number of computed points over all branches."""
        return int(sum(len(b.parameter) for b in self.branches))

    def to_dict(self) -> dict:
        """The JSON shape of the ``frequency-response`` / ``force-response`` commands."""
        return _jsonable({
            "kind": self.kind,
            "method": self.method,
            "fixed": self.fixed,
            "branches": [b.to_dict() for b in self.branches],
            "folds": [f.to_dict() for f in self.folds],
            "special_points": [p.to_dict() for p in self.special_points],
            "success": self.success,
            "message": self.message,
            "n_points": self.n_points,
            "seconds": self.seconds,
        })

    def to_json(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as JSON."""
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=1))
        return path

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: one variable per quantity, dimension ``point`` with a branch index."""
        import xarray as xr

        data: dict[str, list] = {k: [] for k in (
            "parameter", "drive_amplitude", "sense_amplitude", "drive_dynamic_amplitude",
            "sense_dynamic_amplitude", "stable", "branch")}
        for i, b in enumerate(self.branches):
            for k in list(data)[:-1]:
                data[k].extend(np.asarray(getattr(b, k)).tolist())
            data["branch"].extend([i] * len(b.parameter))
        pname = self.branches[0].parameter_name if self.branches else "parameter"
        ds = xr.Dataset({k: ("point", np.asarray(v)) for k, v in data.items()})
        ds = ds.rename({"parameter": pname})
        ds.attrs.update({"kind": self.kind, "method": self.method, "message": self.message,
                         **{f"fixed_{k}": v for k, v in self.fixed.items()}})
        return ds
