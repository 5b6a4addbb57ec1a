"""CLI of the rotating-frame capability: frequencies, fm-rate, scale-factor, instability, tune.

The JSON outputs are checked for their documented keys, for strict JSON, and for consistency
between commands and with independent library quantities (exact DC-loaded frequencies, the
split law split² = mismatch² + (kΩ)², λ ± Ω for the inertial frequencies).
"""

from __future__ import annotations

import json
import math
import re

import pytest
from typer.testing import CliRunner

from beamgyro import Device, natural_frequencies
from beamgyro.cli import app

runner = CliRunner()


def _strict(text: str) -> dict:
    def bad(name):
        raise AssertionError(f"non-strict JSON constant {name}")

    return json.loads(text, parse_constant=bad)


def _json(*args: str) -> dict:
    res = runner.invoke(app, [*args, "--json"])
    assert res.exit_code == 0, (args, res.output)
    return _strict(res.stdout)


def _fails(*args: str, match: str) -> str:
    res = runner.invoke(app, list(args))
    assert res.exit_code == 2, (args, res.output)
    assert "Traceback" not in res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    assert re.search(match, lines[0]), lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def at_180() -> dict:
    return _json("frequencies", "--rate", "180")


def test_frequencies_json(at_180):
    out = at_180
    assert set(out) == {"rate_deg_s", "lower_hz", "upper_hz", "split_hz", "inertial_hz",
                        "stable"}
    assert out["rate_deg_s"] == 180.0 and out["stable"] is True
    assert 0 < out["lower_hz"] < out["upper_hz"]
    assert out["split_hz"] == pytest.approx(out["upper_hz"] - out["lower_hz"], rel=1e-12)
    # inertial frame: λ ± Ω with Ω = 180 °/s = 0.5 Hz (eqs. 3.62-3.63)
    expected = sorted(f + s * 0.5 for f in (out["lower_hz"], out["upper_hz"]) for s in (-1, 1))
    assert out["inertial_hz"] == pytest.approx(expected, rel=1e-14)
    # the matched thesis device: both modes near the exact matched frequency (Table 4.1)
    f_v = natural_frequencies(Device.thesis(), "sense", 1, 3.0).frequencies_hz[0]
    assert out["lower_hz"] < f_v < out["upper_hz"]
    assert out["upper_hz"] - out["lower_hz"] < 2.0


def test_fm_rate_inverts_frequencies(at_180):
    out = _json("fm-rate", "--split-hz", repr(at_180["split_hz"]))
    assert set(out) == {"rate_deg_s", "split_hz"}
    assert out["split_hz"] == at_180["split_hz"]
    assert out["rate_deg_s"] == pytest.approx(180.0, rel=1e-7)


def test_scale_factor_json_is_consistent_with_frequencies(at_180):
    out = _json("scale-factor")
    assert set(out) == {"scale_factor_hz_per_deg_s", "split_at_1_deg_s_hz",
                        "split_change_at_1_deg_s_hz", "mismatch_hz"}
    k, s0 = out["scale_factor_hz_per_deg_s"], out["mismatch_hz"]
    assert k > 0 and s0 >= 0
    assert at_180["split_hz"] ** 2 == pytest.approx(s0**2 + (k * 180.0) ** 2, rel=1e-4)
    at_0 = _json("frequencies", "--rate", "0")
    assert at_0["split_hz"] == pytest.approx(s0, rel=1e-9, abs=1e-12)
    assert out["split_change_at_1_deg_s_hz"] == pytest.approx(
        out["split_at_1_deg_s_hz"] - s0, rel=1e-9)


def test_instability_json_band_is_unstable_inside():
    out = _json("instability")
    assert set(out) == {"lower_rate_deg_s", "upper_rate_deg_s"}
    lo, hi = out["lower_rate_deg_s"], out["upper_rate_deg_s"]
    assert 0 < lo < hi
    assert _json("frequencies", "--rate", repr(0.9 * lo))["stable"] is True
    # inside and beyond the band the operating point is outside the model's validity: the
    # CLI rejects it up front (issue 15); the library still reports the lost stability
    for rate in (0.5 * (lo + hi), 1.1 * hi):
        res = runner.invoke(app, ["frequencies", "--rate", repr(rate), "--json"])
        assert res.exit_code == 2 and res.stderr.startswith("error: "), res.output
    from beamgyro.rom.build import rom_at
    from beamgyro.rotating import modal_frequencies

    assert modal_frequencies(rom_at(Device.thesis()), 0.5 * (lo + hi)).stable is False


def test_tune_json_matches_exact_frequencies():
    out = _json("tune", "--sense-dc", "3")
    assert {"drive_dc_v", "sense_dc_v", "frequency_hz", "pull_in_v", "pull_in_margin",
            "warnings", "success"} <= set(out)
    assert out["success"] is True and out["pull_in_margin"] > 1 / 0.9
    assert out["sense_dc_v"] == 3.0
    assert out["drive_dc_v"] == pytest.approx(10.731, abs=1e-3)  # thesis §4.4.1
    dev = Device.thesis()
    f_w = natural_frequencies(dev, "drive", 1, out["drive_dc_v"]).frequencies_hz[0]
    assert out["frequency_hz"] == pytest.approx(f_w, abs=1e-6)
    inverse = _json("tune", "--drive-dc", repr(out["drive_dc_v"]))
    assert inverse["sense_dc_v"] == pytest.approx(3.0, abs=1e-8)


def test_bad_values_exit_2_with_one_line():
    _fails("fm-rate", "--split-hz", "-1", "--json", match="split_hz")
    _fails("fm-rate", "--split-hz", "nan", match="split_hz")
    _fails("fm-rate", "--split-hz", "1e-6", match="split_hz")  # below the 0.023 Hz mismatch
    _fails("tune", "--json", match="exactly one")
    _fails("tune", "--sense-dc", "3", "--drive-dc", "10", match="exactly one")
    _fails("tune", "--sense-dc", "50", "--json", match="sense_dc")
    _fails("tune", "--drive-dc", "0", match="drive_dc")  # sense cannot reach the drive freq.
    _fails("frequencies", "--dc-drive", "45", match="--drive-dc = 45 V.*pull-in")  # V_P = 40.77 V
    _fails("scale-factor", "--device", "/nonexistent/device.toml", match="device file")


def test_tables_without_json():
    for args in (["frequencies", "--rate", "18"], ["scale-factor"], ["instability"],
                 ["tune", "--sense-dc", "3"], ["fm-rate", "--split-hz", "1"]):
        res = runner.invoke(app, args)
        assert res.exit_code == 0, (args, res.output)
        assert res.stdout.strip() and not res.stdout.lstrip().startswith("{")


def test_user_device_file(tmp_path):
    path = tmp_path / "mine.toml"
    res = runner.invoke(app, ["device", "init", str(path)])
    assert res.exit_code == 0 and path.exists(), res.output
    text = path.read_text()
    edited, n = re.subn(r'^drive_dc = .*$', 'drive_dc = "3 V"', text, flags=re.M)
    assert n == 1
    path.write_text(edited)
    dev = Device.from_toml(path)
    assert dev.operation.drive_dc == 3.0 and dev.operation.sense_dc == 3.0

    at_0 = _json("frequencies", "--rate", "0", "--device", str(path))
    # mismatched now: the split at zero rate is the exact frequency difference at 3 V / 3 V
    f_w = natural_frequencies(dev, "drive", 1, 3.0).frequencies_hz[0]
    f_v = natural_frequencies(dev, "sense", 1, 3.0).frequencies_hz[0]
    assert f_w - f_v > 100.0
    assert at_0["split_hz"] == pytest.approx(f_w - f_v, rel=1e-6)
    assert at_0["upper_hz"] == pytest.approx(f_w, rel=1e-8)
    assert at_0["lower_hz"] == pytest.approx(f_v, rel=1e-8)

    sf = _json("scale-factor", "--device", str(path))
    assert sf["mismatch_hz"] == pytest.approx(at_0["split_hz"], rel=1e-9)
    at_2000 = _json("frequencies", "--rate", "2000", "--device", str(path))
    assert at_2000["split_hz"] ** 2 - at_0["split_hz"] ** 2 == pytest.approx(
        (sf["scale_factor_hz_per_deg_s"] * 2000) ** 2, rel=1e-4)
    back = _json("fm-rate", "--split-hz", repr(at_2000["split_hz"]), "--device", str(path))
    assert back["rate_deg_s"] == pytest.approx(2000.0, rel=1e-6)
    _fails("fm-rate", "--split-hz", "1", "--device", str(path), match="mismatch")
    # geometry unchanged: the matched drive voltage for 3 V is the thesis one
    tuned = _json("tune", "--sense-dc", "3", "--device", str(path))
    assert tuned["drive_dc_v"] == pytest.approx(_json("tune", "--sense-dc", "3")["drive_dc_v"],
                                                rel=1e-12)


def test_frequencies_plot(tmp_path):
    png = tmp_path / "freq.png"
    res = runner.invoke(app, ["frequencies", "--rate", "100", "--rate-max", "2000",
                              "--plot", str(png), "--json"])
    assert res.exit_code == 0, res.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert math.isfinite(_strict(res.stdout)["split_hz"])
