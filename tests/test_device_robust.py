"""Robustness of device files and unit strings (issue 15): no hang, no traceback, short messages.

The contract: reading a device either gives a :class:`Device` or raises one :class:`DeviceError`
whose message is one short line naming the field; parsing takes linear time; values outside
the model's validity range are rejected when read, and the nondimensional groups of every
device that loads are finite numbers.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import string
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from beamgyro.cli import app
from beamgyro.device import Device, DeviceError, check_number
from beamgyro.structure.groups import nondimensionalize

THESIS_TOML = Device.thesis().to_toml()
HANG = "1 " + "m" * 30 + "!"  # exponential backtracking in the old unit pattern


@contextlib.contextmanager
def deadline(seconds: float) -> Iterator[None]:
    """Fail (TimeoutError) instead of hanging when the block runs longer than ``seconds``
    (SIGALRM interrupts a regular-expression match, too)."""

    def _expired(*_: object) -> None:
        raise TimeoutError(f"took longer than {seconds} s")

    old = signal.signal(signal.SIGALRM, _expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def device_error(data: dict) -> str:
    """The message of the DeviceError that ``data`` raises (one line, asserted)."""
    with deadline(5.0), pytest.raises(DeviceError) as info:
        Device.from_dict(data)
    msg = str(info.value)
    assert "\n" not in msg, msg
    return msg


def with_value(section: str, field: str, value: object) -> dict:
    data = Device.thesis().model_dump()
    data[section] = dict(data[section], **{field: value})
    return data


def file_error(path: Path) -> str:
    with deadline(5.0), pytest.raises(DeviceError) as info:
        Device.from_toml(path)
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 300, msg
    return msg


# ----------------------------------------------------------------------------------------
# (a) parsing takes linear time
# ----------------------------------------------------------------------------------------
def test_backtracking_unit_string_is_rejected_fast():
    """The 30-letter string took minutes (doubling per letter); in a child process so that a
    regression fails instead of hanging the suite."""
    code = (
        "import time\nfrom beamgyro.device import Device, DeviceError\n"
        f"d = Device.thesis().model_dump(); d['beam']['length'] = {HANG!r}\n"
        "t = time.perf_counter()\n"
        "try:\n    Device.from_dict(d)\nexcept DeviceError as exc:\n    print('DeviceError', exc)\n"
        "print(time.perf_counter() - t)\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    try:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=30, env=env)
    except subprocess.TimeoutExpired:
        pytest.fail(f"parsing {HANG!r} did not finish within 30 s")
    lines = out.stdout.strip().splitlines()
    assert lines and lines[0].startswith("DeviceError beam.length"), out.stderr
    assert float(lines[-1]) < 0.5


@pytest.mark.parametrize("text", [
    HANG,
    "1 " + "m" * 10_000,
    "1 " + "m" * 10_000 + "!",
    "1 " + "m " * 49 + "!",
    "1 " + "m^2" * 33 + "!",
    "1 " + "µ" * 90 + "?",
    " " * 5000 + "1 m",
], ids=["30-letters", "10k-letters", "10k-letters-junk", "spaced", "exponents", "micro", "pad"])
def test_pathological_unit_strings_are_rejected_fast(text):
    t = time.perf_counter()
    msg = device_error(with_value("beam", "length", text))
    assert time.perf_counter() - t < 0.5
    assert msg.startswith("beam.length = ") and len(msg) < 300, msg


def test_long_strings_are_rejected_before_parsing():
    msg = device_error(with_value("beam", "length", "4" * 101 + " um"))
    assert "too long" in msg and "100" in msg


@pytest.mark.parametrize("text,unit,expected", [
    ("2330 kg/m^3", "kg/m^3", 2330.0), ("8.85e-12 F/m", "F/m", 8.85e-12),
    ("18 deg/s", "rad/s", 0.314159265358979), ("3 1/s", "rad/s", 3.0),
    ("1 kg m^-3", "kg/m^3", 1.0), ("2 g/cm^3", "kg/m^3", 2000.0), ("1 N/m^2", "Pa", 1.0),
    ("1 N·m/m^3", "Pa", 1.0), ("5 µm", "m", 5e-6), ("5 μm", "m", 5e-6),
    ("180 °/s", "rad/s", 3.14159265358979), ("1 m^2kg/m^2/kg*m", "m", 1.0),
    ("1 m * m / m", "m", 1.0), ("  7   um  ", "m", 7e-6),
])
def test_accepted_spellings_still_parse(text, unit, expected):
    from beamgyro._core.units import _to_float

    assert _to_float(text, unit) == pytest.approx(expected, rel=1e-14)


# ----------------------------------------------------------------------------------------
# (b) messages echo at most a short piece of the value
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("value", [
    "x" * 1_000_000, "1 " + "m" * 1_000_000, list(range(1_000_000)), [[[[[[1]]]]]] * 100_000,
    {"k" * 100_000: "v" * 100_000}, 10**5000, -(10**400), b"\xff" * 10_000, 1e400j,
], ids=["1MB-str", "1MB-unit", "huge-list", "nested-lists", "huge-table", "huge-int",
        "long-int", "bytes", "complex"])
def test_messages_are_short_for_huge_values(value):
    msg = device_error(with_value("beam", "length", value))
    assert msg.startswith("beam.length = ") and len(msg) < 300, msg


def test_messages_are_short_for_huge_keys_and_names():
    data = Device.thesis().model_dump()
    data["k" * 1_000_000] = ["v" * 1000] * 1000
    msg = device_error(data)
    assert "unknown key" in msg and len(msg) < 300, msg
    data = Device.thesis().model_dump()
    data["beam"] = dict(data["beam"], **{"q" * 1_000_000: 1})
    msg = device_error(data)
    assert msg.startswith("beam.qqq") and "unknown key" in msg and len(msg) < 300, msg
    msg = device_error(dict(Device.thesis().model_dump(), name="n" * 1_000_000))
    assert msg.startswith("name = ") and "200" in msg and len(msg) < 300, msg


def test_many_problems_are_counted_not_listed():
    data = Device.thesis().model_dump()
    data.update({f"extra_{i}": i for i in range(10_000)})
    msg = device_error(data)
    assert len(msg) < 400 and "more problems" in msg, msg


def test_check_number_messages_are_short():
    for value in ("x" * 1_000_000, [0] * 1_000_000, "nan" + " " * 1_000_000):
        with pytest.raises(DeviceError) as info:
            check_number("drive_dc", value)
        assert len(str(info.value)) < 300 and "\n" not in str(info.value)


# ----------------------------------------------------------------------------------------
# (c) device files
# ----------------------------------------------------------------------------------------
def test_non_utf8_file(tmp_path):
    path = tmp_path / "x.toml"
    path.write_bytes(b"\xff\xfe" + THESIS_TOML.encode())
    msg = file_error(path)
    assert "not UTF-8" in msg and "0xff" in msg and "offset 0" in msg, msg


def test_utf8_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + THESIS_TOML.encode())
    assert Device.from_toml(path) == Device.thesis()


def test_oversize_file(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text(THESIS_TOML + "#" * (2 << 20))
    assert "too large" in file_error(path)


def test_directory_missing_fifo_and_device_paths(tmp_path):
    assert "directory" in file_error(tmp_path)
    assert "No such file" in file_error(tmp_path / "missing.toml")
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)  # opening it would block until a writer comes
    assert "not a regular file" in file_error(fifo)
    if Path("/dev/zero").exists():
        assert "not a regular file" in file_error(Path("/dev/zero"))
    assert "not a valid path" in file_error(Path("a\0b.toml"))


def test_deeply_nested_toml(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("x = " + "[" * 100_000 + "]" * 100_000 + "\n")
    assert "not valid TOML" in file_error(path)


@pytest.mark.parametrize("change,field", [
    (("[beam]", "beam = 3\n[beam_]"), "beam"),
    (('length = "400 um"', 'length = ["1 um"]'), "beam.length"),
    (("[operation]", "operation = []\n[operation_]"), "operation"),
    (('length = "400 um"', "length = { value = 400, unit = 'um' }"), "beam.length"),
    (('name = "thesis"', "name = 5"), "name"),
    (('name = "thesis"', f'name = "{"n" * 5000}"'), "name"),
    (('density = "2330 kg/m^3"', "density = 1979-05-27T07:32:00Z"), "material.density"),
    (('model = "rigid-body"', "model = ['rigid-body']"), "body.model"),
    (('drive_gap = "2 um"', "[electrodes.drive_gap]\nvalue = 2"), "electrodes"),
])
def test_wrong_types_name_the_field(tmp_path, change, field):
    old, new = change
    assert old in THESIS_TOML
    path = tmp_path / "x.toml"
    path.write_text(THESIS_TOML.replace(old, new, 1))
    msg = file_error(path)
    assert field in msg, msg


# ----------------------------------------------------------------------------------------
# (d) validity ranges
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("section,field,value,limit", [
    ("beam", "length", "1e300 m", "must be <= 1 m"),
    ("beam", "length", 1e300, "must be <= 1 m"),
    ("beam", "width", "1e-300 m", "must be >= 1e-09 m"),
    ("body", "mass", "1e30 kg", "must be <= 1 kg"),
    ("material", "youngs_modulus", "1e30 GPa", "must be <= 1e+13 Pa"),
    ("material", "density", "1e-9 kg/m^3", "must be >= 1 kg/m^3"),
    ("electrodes", "permittivity", "1 F/m", "must be <= 1e-08 F/m"),
    ("electrodes", "drive_gap", "1e-20 m", "must be >= 1e-09 m"),
    ("operation", "drive_dc", "1e300 V", "must be <= 10000 V"),
    ("operation", "rotation_rate", "-1e300 rad/s", "must be >= -1e+07 rad/s"),
    ("operation", "quality_factor_sense", 1e-300, "must be >= 0.001"),
    ("operation", "quality_factor_drive", 1e300, "must be <= 1e+15"),
])
def test_out_of_range_values_name_field_and_limit(section, field, value, limit):
    msg = device_error(with_value(section, field, value))
    assert msg.startswith(f"{section}.{field} = "), msg
    assert limit in msg and "validity range" in msg, msg


def test_out_of_range_operation_via_with_operation():
    with pytest.raises(DeviceError, match=r"operation.rotation_rate = .*must be <="):
        Device.thesis().with_operation(rotation_rate="1e300 deg/s")
    with pytest.raises(DeviceError, match=r"operation.sense_dc = .*must be <= 10000 V"):
        Device.thesis().with_operation(sense_dc=1e9)
    # fast rotation used by the instability analyses stays valid
    assert Device.thesis().with_operation(rotation_rate="18000 deg/s").operation.rotation_rate


def test_extreme_in_range_devices_have_finite_groups():
    """Corners of the validity ranges: every group finite, or a DeviceError."""
    lo = {"beam": dict(length=1e-9, width=1e-9, thickness=1e-9),
          "body": dict(length=1e-9, width=1e-9, thickness=1e-9),
          "material": dict(youngs_modulus=1e3, density=1.0),
          "electrodes": dict(width=1.0, length=1.0, drive_gap=1e-9, sense_gap=1e-9,
                             permittivity=1e-8)}
    hi = {"beam": dict(length=1.0, width=1e-9, thickness=1e-9),
          "body": dict(length=1.0, width=1.0, thickness=1.0),
          "material": dict(youngs_modulus=1e3, density=1e5),
          "electrodes": dict(width=1.0, length=1.0, drive_gap=1e-9, sense_gap=1.0,
                             permittivity=1e-8)}
    for data in (lo, hi):
        groups = nondimensionalize(Device(**data))
        for key, val in vars(groups).items():
            if isinstance(val, float):
                assert math.isfinite(val), key


def test_nondimensionalize_rejects_non_finite_groups():
    """Belt and braces: a device built around the validators still cannot give inf."""
    dev = Device.thesis()
    beam = dev.beam.model_construct(length=1e300, width=1e-5, thickness=1e-5)
    broken = dev.model_construct(**dict(dev.__dict__, beam=beam))
    with pytest.raises(DeviceError, match="thesis") as info:
        nondimensionalize(broken)
    assert "\n" not in str(info.value)


# ----------------------------------------------------------------------------------------
# (e) fuzzing device files
# ----------------------------------------------------------------------------------------
_LINES = THESIS_TOML.splitlines()
_VALUE_LINES = [i for i, line in enumerate(_LINES) if " = " in line]
_TABLE_LINES = [i for i, line in enumerate(_LINES) if line.startswith("[")]
_UNITS = ["m", "um", "µm", "nm", "kg", "ng", "GPa", "Pa", "kg/m^3", "g/cm^3", "F/m", "V", "mV",
          "deg/s", "rad/s", "rpm", "Hz", "m^2", "1/s", "kg m^-3", "N·m", "°/s", "s", ""]
_NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-400, 400).map(lambda e: f"1e{e}"),
    st.integers(-10**30, 10**30).map(str),
    st.sampled_from(["nan", "inf", "-inf", "-1", "0", "", "1e99999", "10**400", "9**9**9"]),
)
_WORDS = st.text(alphabet=string.ascii_letters + "µ°_^", max_size=14)
_JUNK = st.text(alphabet=string.printable + "µμ°Ω·\u00a0\u2028", max_size=30)
_QUANTITY = st.one_of(
    st.tuples(_NUMBERS, st.sampled_from(_UNITS)).map(lambda t: f"{t[0]} {t[1]}"),
    st.tuples(_NUMBERS, _WORDS, _JUNK).map(lambda t: f"{t[0]} {t[1]}{t[2][:2]}"),
    _JUNK,
)


def _toml_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


_VALUE = st.one_of(
    _QUANTITY.map(_toml_string),
    _NUMBERS.filter(lambda s: s.lstrip("+-").replace(".", "").replace("e", "").isdigit()),
    st.sampled_from(["nan", "inf", "-inf", "true", "[]", '["1 um"]', "{}", "{ a = 1 }",
                     "1979-05-27", '""', "[[1], [2]]", "0x10", "1_000"]),
    _JUNK,
)


@st.composite
def corrupted_device_file(draw) -> bytes:
    """The thesis device file with one to three random corruptions."""
    lines = list(_LINES)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["value", "delete", "add", "rename", "to-value", "to-table",
                                   "to-array", "duplicate", "bytes"]))
        if op == "bytes":
            break  # byte corruption last, on the encoded text
        i = draw(st.sampled_from(_VALUE_LINES))
        if i >= len(lines) or " = " not in lines[i]:
            continue
        key = lines[i].split(" = ", 1)[0]
        if op == "value":
            lines[i] = f"{key} = {draw(_VALUE)}"
        elif op == "delete":
            lines[i] = ""
        elif op == "add":
            lines.insert(i, f"{draw(_WORDS) or 'k'} = {draw(_VALUE)}")
        elif op == "rename":
            lines[i] = lines[i].replace(key, draw(_WORDS) or "x", 1)
        elif op == "to-table":
            lines[i] = f"{key} = {{ value = {draw(_VALUE)} }}"
        elif op == "to-array":
            lines[i] = f"{key} = [{draw(_VALUE)}]"
        else:
            t = draw(st.sampled_from(_TABLE_LINES))
            name = _LINES[t].split("]")[0].strip("[")
            if op == "to-value":
                lines[t] = f"{name} = {draw(_VALUE)}\n[{name}_moved]"
            else:  # duplicate the table (TOML rejects it)
                lines.append(f"[{name}]\n{draw(_WORDS) or 'k'} = {draw(_VALUE)}")
    raw = bytearray("\n".join(lines).encode())
    if draw(st.booleans()):
        for _ in range(draw(st.integers(1, 4))):
            pos = draw(st.integers(0, len(raw) - 1))
            kind = draw(st.sampled_from(["flip", "insert", "delete"]))
            if kind == "flip":
                raw[pos] = draw(st.integers(0, 255))
            elif kind == "insert":
                raw[pos:pos] = draw(st.binary(min_size=1, max_size=8))
            else:
                del raw[pos:pos + draw(st.integers(1, 16))]
    return bytes(raw)


_FUZZ_DIR = tempfile.TemporaryDirectory(prefix="beamgyro-fuzz-")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(raw=corrupted_device_file())
def test_fuzzed_device_files_keep_the_contract(raw):
    path = Path(_FUZZ_DIR.name) / "fuzz.toml"
    path.write_bytes(raw)
    t = time.perf_counter()
    try:
        with deadline(2.0):
            dev = Device.from_toml(path)
    except DeviceError as exc:
        msg = str(exc)
        assert "\n" not in msg and len(msg) < 400, msg
        return
    finally:
        assert time.perf_counter() - t < 2.0
    try:
        groups = nondimensionalize(dev)
    except DeviceError as exc:
        assert "\n" not in str(exc) and len(str(exc)) < 400, str(exc)
        return
    for key, val in vars(groups).items():
        if isinstance(val, float):
            assert math.isfinite(val), (key, val)


# ----------------------------------------------------------------------------------------
# the CLI: exit 2 and one line on stderr
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("content", [
    b"\xff\xfe" + THESIS_TOML.encode(),
    THESIS_TOML.replace('length = "400 um"', f"length = {HANG!r}", 1).encode(),
    THESIS_TOML.replace('length = "400 um"', 'length = "1e300 m"', 1).encode(),
    THESIS_TOML.replace('length = "400 um"', f'length = "{"9" * 1_000_000} um"', 1).encode(),
    THESIS_TOML.replace("[beam]", "beam = 3\n[beam_]", 1).encode(),
], ids=["non-utf8", "hang", "overflow", "megabyte-value", "wrong-type"])
def test_cli_reports_bad_device_files_in_one_line(tmp_path, content):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    with deadline(30.0):
        res = CliRunner().invoke(app, ["modes", "--device", str(path), "--json"])
    assert res.exit_code == 2, (res.exit_code, res.output)
    err = res.stderr
    assert err.startswith("error: ") and err.count("\n") == 1 and len(err) < 400, err
    assert "Traceback" not in res.output and res.stdout == ""
