"""
Fabrication tolerances: Monte Carlo and yield
=============================================

Over-etch (one per design: every width narrows and every gap widens), device-layer thickness
and Young's modulus, sampled; each design's cheap metrics (closed forms and 1D root finds) and
the yield against a specification: DC tuning voltage at most 15 V, pull-in margin at least 2.
"""

import matplotlib.pyplot as plt

from beamgyro import plots
from beamgyro.design.montecarlo import MonteCarloOptions, monte_carlo
from beamgyro.design.spec import parse_spec
from beamgyro.device import Device

try:
    from _fast import pick
except ImportError:
    def pick(full, fast):
        return full

spec = parse_spec({"spec": {"max_tuning_voltage": "15 V", "min_pull_in_margin": 2}})
opts = MonteCarloOptions(samples=pick(400, 48), seed=1,
                         metrics=("mismatch", "tuning_voltage", "pull_in_margin", "arw"))
res = monte_carlo(Device.thesis(), options=opts, spec=spec, scheduler="synchronous")
print(f"yield {res.yield_result.yield_fraction:.2f} of {opts.samples} designs")
plots.montecarlo_histograms(res)
plt.show()
