"""Design margins relative to the design's own operating point (issue 22, item 6).

``tuned_pull_in_margin`` and the re-tuned sweeps / Monte Carlo / optimiser on devices that
are not the thesis one. References: the single-device functions called directly (static
pull-in, the linear tuning ``tune_drive_dc``) and the exact DC-loaded eigenproblem (a
re-tuned design has no mismatch), the ``tune`` command run on the written device.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import DEVICE_DIR, other_device
from typer.testing import CliRunner

from beamgyro.cli import app
from beamgyro.design.engine import run_designs
from beamgyro.design.fields import apply_changes
from beamgyro.design.metrics import evaluate
from beamgyro.device import Device, DeviceError
from beamgyro.statics import pull_in
from beamgyro.statics.tuning import tune_drive_dc
from beamgyro.structure.modes import natural_frequencies

runner = CliRunner()


def _independent_margin(dev: Device) -> float:
    return (pull_in(dev, "drive").voltage_v
            / tune_drive_dc(dev, dev.operation.sense_dc).drive_dc_v)


def test_tuned_pull_in_margin_is_pull_in_over_the_designs_tuning_voltage(any_device):
    rec = evaluate(any_device, ["tuned_pull_in_margin", "pull_in_margin"])
    assert rec.values["tuned_pull_in_margin"] == pytest.approx(
        _independent_margin(any_device), rel=1e-12)
    # the file's drive DC is not the tuning voltage on lowq_rect (mismatched): the two differ
    tuned = rec.values["tuned_pull_in_margin"] / rec.values["pull_in_margin"]
    ratio = any_device.operation.drive_dc / tune_drive_dc(
        any_device, any_device.operation.sense_dc).drive_dc_v
    assert tuned == pytest.approx(ratio, rel=1e-12)
    listed = runner.invoke(app, ["metrics", "--list", "--json"])
    assert "tuned_pull_in_margin" in [m["name"] for m in json.loads(listed.stdout)["metrics"]]


def test_tuned_pull_in_margin_of_an_untunable_design_is_nan_with_the_reason():
    # a beam wider than thick: the sense axis is the stiffer one, the drive DC cannot lower
    # the drive frequency onto it
    dev = apply_changes(other_device("lowq_rect"), {"beam.width": "16 um"})
    assert natural_frequencies(dev, "sense", 1, 2.0).frequencies_hz[0] > \
        natural_frequencies(dev, "drive", 1, 0.0).frequencies_hz[0]
    rec = evaluate(dev, ["tuned_pull_in_margin", "pull_in"])
    assert math.isnan(rec.values["tuned_pull_in_margin"])
    assert rec.reasons["tuned_pull_in_margin"].startswith("not tunable")
    assert math.isfinite(rec.values["pull_in"])
    every = evaluate(dev, ["pull_in", "pull_in_margin"], retune=True)
    assert all(math.isnan(v) for v in every.values.values())
    assert all(r.startswith("retune: not tunable") for r in every.reasons.values())


def test_retuned_sweep_measures_each_design_at_its_own_tuning_voltage():
    base = other_device("designer")
    widths = [24e-6, 27e-6, 30e-6]
    changes = [{"beam.width": w} for w in widths]
    names = ["pull_in_margin", "tuned_pull_in_margin", "mismatch", "drive_frequency_dc"]
    ds = run_designs(base, changes, names, scheduler="synchronous", retune=True)
    plain = run_designs(base, changes, names, scheduler="synchronous")
    assert ds.attrs["retune"] == 1 and plain.attrs["retune"] == 0
    for i, w in enumerate(widths):
        dev = apply_changes(base, {"beam.width": w})
        ref = _independent_margin(dev)
        assert float(ds["pull_in_margin"][i]) == pytest.approx(ref, rel=1e-12)
        assert float(ds["tuned_pull_in_margin"][i]) == pytest.approx(ref, rel=1e-12)
        assert float(plain["tuned_pull_in_margin"][i]) == pytest.approx(ref, rel=1e-12)
        assert abs(float(ds["mismatch"][i])) < 1e-6  # a re-tuned design is matched
    # without re-tuning, the other widths keep the file's 14.6 V: wrong margins, mismatched
    assert abs(float(plain["pull_in_margin"][0]) - float(ds["pull_in_margin"][0])) > 0.1
    assert abs(float(plain["mismatch"][0])) > 100.0
    with pytest.raises(DeviceError, match="operation.drive_dc"):
        run_designs(base, [{"operation.drive_dc": 10.0}], names, scheduler="synchronous",
                    retune=True)


def test_optimize_out_with_retune_writes_the_tuning_voltage(tmp_path):
    path = DEVICE_DIR / "designer.toml"
    out = tmp_path / "best.toml"
    common = ["optimize", "--vary", "beam.width=28um:30um", "--objective", "arw",
              "--constraint", "pull_in_margin>=2", "--population", "8", "--generations", "3",
              "--scheduler", "synchronous", "--device", str(path), "--json"]
    res = runner.invoke(app, [*common, "--retune", "--out", str(out)])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    best = Device.from_toml(out)
    assert best.beam.width == pytest.approx(data["best"]["beam.width"], rel=1e-14)
    tuned = runner.invoke(app, ["tune", "--sense-dc", repr(best.operation.sense_dc),
                                "--device", str(out), "--json"])
    assert tuned.exit_code == 0, tuned.output
    v_tune = json.loads(tuned.stdout)["drive_dc_v"]
    assert best.operation.drive_dc == pytest.approx(v_tune, rel=1e-12)
    assert data["retune"] is True and data["drive_dc_v"] == pytest.approx(v_tune, rel=1e-12)
    # the reported margin is the real one, at the written (tuned) drive DC
    margin = pull_in(best, "drive").voltage_v / best.operation.drive_dc
    assert data["metrics"]["pull_in_margin"] == pytest.approx(margin, rel=1e-9)
    assert margin >= 2
    # without --retune the written design keeps the file's drive DC, which does not tune it
    out2 = tmp_path / "plain.toml"
    plain = runner.invoke(app, [*common, "--out", str(out2)])
    assert plain.exit_code == 0, plain.output
    kept = Device.from_toml(out2)
    assert kept.operation.drive_dc == other_device("designer").operation.drive_dc
    assert abs(tune_drive_dc(kept, 3.0).drive_dc_v - kept.operation.drive_dc) > 0.1
    # ... and its "met" constraint is not met at the design's own tuning voltage (the issue's
    # wrong decision: a margin of 3.3 reported, under 2 in truth)
    assert json.loads(plain.stdout)["constraints"][0]["met"] is True
    assert _independent_margin(kept) < 2 < json.loads(plain.stdout)["metrics"]["pull_in_margin"]


def test_retuned_montecarlo_samples_are_tuned():
    base = other_device("highq_tuned")
    res = runner.invoke(app, ["montecarlo", "--samples", "6", "--metrics",
                              "pull_in_margin,tuned_pull_in_margin,mismatch", "--retune",
                              "--scheduler", "synchronous", "--device",
                              str(DEVICE_DIR / "highq_tuned.toml"), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert data["retune"] is True
    m = data["metrics"]
    assert m["pull_in_margin"]["mean"] == pytest.approx(m["tuned_pull_in_margin"]["mean"],
                                                        rel=1e-12)
    assert max(abs(m["mismatch"]["min"]), abs(m["mismatch"]["max"])) < 1e-6
    assert m["pull_in_margin"]["valid"] == 6
    assert np.isfinite(_independent_margin(base))
