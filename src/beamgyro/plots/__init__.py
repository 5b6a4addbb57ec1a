"""Matplotlib figures: one function per figure kind, grouped by capability.

Each function takes result objects and returns a :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from .statics import frequency_vs_dc, static_deflection, stationary_comparison  # noqa: E402

__all__ = ["frequency_vs_dc", "static_deflection", "stationary_comparison"]
