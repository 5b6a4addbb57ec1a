"""
Your own device: values derived from it, validity, tuning at amplitude
======================================================================

Everything beamgyro reports is computed for the device you give it, not for the thesis one
(issue 22). This example takes a device of its own — a 600 µm beam of 30 × 30 µm with a
300 µm square body, Q = 1000 — and derives its operating values the way ``beamgyro report``
does: its own onset of multi-valuedness, response families at multiples of it, the body-edge
contact limit every analysis checks, the validity flags of each response, and the DC tuning
that matches the sense frequency to the drive *backbone* at the operating amplitude instead
of to the linear drive frequency.
"""

import matplotlib.pyplot as plt

from beamgyro import plots
from beamgyro.device import Device
from beamgyro.harmonic.backbone_tuning import tune_drive_dc_at_amplitude
from beamgyro.perturbation import frequency_response, multivaluedness_onset
from beamgyro.rom.build import rom_at
from beamgyro.statics import contact_limit, pull_in
from beamgyro.statics.tuning import tune_drive_dc

try:
    from _fast import pick
except ImportError:  # run from elsewhere
    def pick(full, fast):
        return full

device = Device.thesis().with_fields({
    "beam.length": "600 um", "beam.width": "30 um", "beam.thickness": "30 um",
    "body.length": "300 um", "body.width": "300 um", "body.thickness": "30 um",
    "electrodes.length": "300 um", "electrodes.width": "30 um",
    "operation.quality_factor_drive": 1000, "operation.quality_factor_sense": 1000})

linear = tune_drive_dc(device, sense_dc=3.0)
print(f"linear tuning {linear.drive_dc_v:.4f} V, pull-in {linear.pull_in_v:.4f} V "
      f"(margin {linear.pull_in_margin:.3g}): {linear.message}")
device = device.with_fields({"operation.drive_dc": linear.drive_dc_v})
at_amp = tune_drive_dc_at_amplitude(device, sense_dc=3.0, amplitude=pick(0.1, 0.1),
                                    harmonics=pick(24, 12))
print(f"tuned at amplitude 0.1: {at_amp.drive_dc_v:.4f} V (the linear tuning leaves a "
      f"{at_amp.linear_phase_error_deg:.1f} deg sense phase error)")

rom = rom_at(device)
onset = multivaluedness_onset(rom)
edge = contact_limit(device).center_deflection
print(f"onset of multi-valuedness {onset.vac_v:.4g} V at sigma = {onset.sigma_hz:.4g} Hz; "
      f"the body edge touches at w_c = {edge:.3f} gap; static pull-in "
      f"{pull_in(device).voltage_v:.3f} V")

responses = {}
for k in pick((0.5, 1.5, 3.0, 8.0), (0.5, 3.0, 8.0)):
    res = frequency_response(rom, vac=k * onset.vac_v)
    responses[f"{k:g} × onset = {k * onset.vac_v:.3g} V"] = res
    verdict = "valid" if res.validity["valid"] else res.message.split("; ", 1)[-1]
    print(f"V_AC = {k:g} x onset: {len(res.folds)} folds, {verdict}")
    for line in res.warnings:
        print(f"    warning: {line}")
plots.frequency_response(responses, device=device,
                         title="response families at multiples of this device's onset")
plt.show()
