"""Fast mode of the gallery scripts (``BEAMGYRO_GALLERY_FAST=1``): the test suite runs every
script once with coarser grids; the documentation build runs them at full resolution."""

import os

FAST = os.environ.get("BEAMGYRO_GALLERY_FAST", "") not in ("", "0")


def pick(full, fast):
    """``fast`` in fast mode, ``full`` otherwise."""
    return fast if FAST else full
