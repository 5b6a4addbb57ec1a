"""Test configuration: single-threaded BLAS (the tests are many small problems on 2 cores)."""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

#: Devices that are not the thesis one (issue 22): every designer-level layer is tried on them.
#: designer: square 600 x 30 x 30 um beam, 300 um body, Q = 1000, drive DC-tuned (matched);
#: lowq_rect: rectangular beam (a/b = 0.67), Q = 100/150, 3.2 kHz mismatch, unequal gaps;
#: highq_tuned: nearly square beam, Q = 10,000, drive DC-tuned to the sense frequency.
DEVICE_DIR = Path(__file__).parent / "devices"
OTHER_DEVICES = ("designer", "lowq_rect", "highq_tuned")


def other_device(name: str):
    """The named non-thesis device of ``tests/devices`` (a :class:`beamgyro.Device`)."""
    from beamgyro.device import Device

    return Device.from_toml(DEVICE_DIR / f"{name}.toml")


@pytest.fixture(params=OTHER_DEVICES)
def any_device(request):
    """Each non-thesis device in turn."""
    return other_device(request.param)
