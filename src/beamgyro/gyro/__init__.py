"""The gyroscope in operation: drive loop, readouts, rate inputs, two fidelities, datasheet.

- :mod:`~beamgyro.gyro.inputs` — rate inputs (constant, step, sine, ramp, CSV) and their spec;
- :mod:`~beamgyro.gyro.plant` — the ROM as the electronics see it (packed, linearised);
- :mod:`~beamgyro.gyro.loops` — PLL, AGC and rebalance loop design (python-control margins);
- :mod:`~beamgyro.gyro.readout` — AM, force-to-rebalance and FM readouts;
- :mod:`~beamgyro.gyro.electronics` — the compiled discrete-time electronics and plant drivers;
- :mod:`~beamgyro.gyro.simulate` — the carrier-resolved closed loop, :class:`GyroRun`;
- :mod:`~beamgyro.gyro.envelope` — the envelope (slow-time) model with thermal and
  electronics noise;
- :mod:`~beamgyro.gyro.settling` — lock and settling time from the device; runs until locked
  and settled;
- :mod:`~beamgyro.gyro.closed_forms` — the datasheet's predictions (linear 2-DOF with the
  imperfections, linear noise);
- :mod:`~beamgyro.gyro.characterize` — IEEE-1431-style figures measured on the simulated gyro
  (:func:`datasheet`; the module is not named ``datasheet`` so that ``beamgyro.gyro.datasheet``
  is always the function).

Importing this package loads no numba; the submodules load on first attribute access.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["GyroOptions", "GyroRun", "LoopOptions", "RateInput", "parse_rate", "simulate_gyro",
           "datasheet", "DatasheetOptions", "Datasheet"]

_WHERE = {"GyroOptions": "simulate", "GyroRun": "simulate", "simulate_gyro": "simulate",
          "LoopOptions": "loops", "RateInput": "inputs", "parse_rate": "inputs",
          "datasheet": "characterize", "DatasheetOptions": "characterize",
          "Datasheet": "characterize"}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(name)
