"""
The gyroscope in closed loop and its datasheet
==============================================

The thesis device run as a gyroscope (``beamgyro gyro``, docs/gyro.md): from rest, a PLL holds
the drive at its nonlinear resonance and an AGC holds its amplitude at 0.1 gap; once locked
(about 0.11 s) a 100 °/s rate step is read out by open-loop AM demodulation, on the
carrier-resolved ROM (exact electrostatic force) and on the envelope model, and by
force-to-rebalance. The datasheet (``beamgyro datasheet``) then measures the IEEE-1431-style
figures on the simulated gyroscope: scale-factor nonlinearity, rate bandwidth and the zero-rate
Allan deviation.
"""

import matplotlib.pyplot as plt

from beamgyro import plots
from beamgyro.device import Device
from beamgyro.gyro import DatasheetOptions, GyroOptions, datasheet, simulate_gyro
from beamgyro.rom.build import rom_at

try:
    from _fast import pick
except ImportError:
    def pick(full, fast):
        return full

rom = rom_at(Device.thesis())
step = "step:0:100:0.2"                       # 0 -> 100 °/s at t = 0.2 s
am = simulate_gyro(rom, GyroOptions(readout="am", rate=step, duration_s=0.35))
f, lp = am.figures, am.to_dict()["loops"]
print(f"drive locked at {f['drive_frequency_hz']:.2f} Hz after {f['lock_time_s']:.3f} s, "
      f"V_AC {f['vac_v']:.4f} V, amplitude {f['drive_dynamic_amplitude']:.4f} gap")
print(f"loops: PLL {lp['pll_bandwidth_hz']:.1f} Hz ({lp['pll_phase_margin_deg']:.1f}° margin), "
      f"AGC {lp['agc_bandwidth_hz']:.1f} Hz ({lp['agc_phase_margin_deg']:.1f}°)")
print(f"AM readout: {f['rate_estimate_deg_s']:.3f} °/s for {f['true_rate_deg_s']:g} °/s, "
      f"quadrature {f['quadrature_deg_s']:.3f} °/s")
plots.gyro_run(am)

runs = {"AM, carrier-resolved": am,
        "AM, envelope": simulate_gyro(rom, GyroOptions(readout="am", rate=step, duration_s=0.35,
                                                       fidelity="envelope")),
        "force-to-rebalance": simulate_gyro(rom, GyroOptions(readout="rebalance", rate=step,
                                                             duration_s=0.35))}
for label, run in runs.items():
    print(f"{label}: {run.figures['rate_estimate_deg_s']:.3f} °/s")
plots.rate_response(runs)

# %%
# The datasheet: nine constant rates over ±1000 °/s (scale factor and its nonlinearity, bias
# and quadrature from the zero-rate run), sine rates at log-spaced frequencies (bandwidth) and
# a zero-rate record with the thermal force (ARW, bias instability). The fast mode of the test
# suite uses fewer points, the envelope model and a shorter record.
opts = DatasheetOptions(readout="am", sf_points=pick(9, 5), sf_fidelity=pick("full", "envelope"),
                        bw_points=pick(9, 5), noise_duration_s=pick(600.0, 60.0))
ds = datasheet(rom, opts)
d = ds.figures
print(f"scale factor {d['scale_factor']:.6g} ({d['scale_factor_units']}), "
      f"nonlinearity {d['scale_factor_nonlinearity_ppm']:.0f} ppm, "
      f"range ±{d['input_range_deg_s']:g} °/s ({d['input_range_limited_by']})")
print(f"bias {d['bias_deg_s']:.3g} °/s, quadrature {d['quadrature_deg_s']:.3g} °/s, "
      f"bandwidth {d['bandwidth_hz']:.2f} Hz (predicted {ds.predictions['bandwidth_hz']:.2f} Hz)")
bound = "" if d["bias_instability_resolved"] else "< "    # white-noise limited: an upper bound
print(f"ARW {d['arw_deg_per_sqrt_h']:.2f} °/√h (predicted "
      f"{ds.predictions['arw_deg_per_sqrt_h']:.2f}), bias instability "
      f"{bound}{d['bias_instability_deg_per_h']:.0f} °/h")
plots.datasheet_curves(ds)
plt.show()
