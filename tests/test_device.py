"""Tests of the device description: units, TOML round trip, validation, end-body models.

Expected values are computed by hand from SI numbers in this file (never copied from the
library's output).
"""

from __future__ import annotations

import copy
import math
import re
import string
import subprocess
import sys
import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamgyro._core import units
from beamgyro.device import Beam, Body, Device, DeviceError, Electrodes, Operation

UM = 1e-6

# section -> field -> (expected unit, kind) ; kind: "pos" (> 0), "nonneg" (>= 0), "any" (finite)
FIELDS: dict[str, dict[str, tuple[str, str]]] = {
    "beam": {"length": ("m", "pos"), "width": ("m", "pos"), "thickness": ("m", "pos")},
    "body": {
        "length": ("m", "pos"),
        "width": ("m", "pos"),
        "thickness": ("m", "pos"),
        "mass": ("kg", "pos"),
    },
    "material": {"youngs_modulus": ("Pa", "pos"), "density": ("kg/m^3", "pos")},
    "electrodes": {
        "width": ("m", "pos"),
        "length": ("m", "pos"),
        "drive_gap": ("m", "pos"),
        "sense_gap": ("m", "pos"),
        "permittivity": ("F/m", "pos"),
    },
    "operation": {
        "drive_dc": ("V", "nonneg"),
        "sense_dc": ("V", "nonneg"),
        "drive_ac": ("V", "nonneg"),
        "rotation_rate": ("rad/s", "any"),
        "quality_factor_drive": ("dimensionless", "pos"),
        "quality_factor_sense": ("dimensionless", "pos"),
    },
}
FIELD_LIST = [(sec, name) for sec, names in FIELDS.items() for name in names]

# units of a *different* dimension than the one expected (all genuinely dimensional)
WRONG_UNITS = {
    "m": ["V", "kg", "s", "Pa", "F/m", "kg/m^3", "m^2", "rad/s"],
    "kg": ["m", "V", "Pa", "s", "kg/m^3"],
    "Pa": ["m", "V", "kg/m^3", "N", "kg"],
    "kg/m^3": ["Pa", "m", "kg", "kg/m^2"],
    "F/m": ["F", "m", "V", "C/m", "Pa"],
    "V": ["m", "kg", "A", "Pa", "F"],
    "rad/s": ["m", "V", "m/s", "kg", "s"],
    "dimensionless": ["m", "V", "kg", "s", "Pa"],
}


def base_data() -> dict:
    """The reference device as a plain nested dict of SI numbers (TOML-like input)."""
    return Device.thesis().model_dump()


def with_value(section: str, field: str, value) -> dict:
    data = copy.deepcopy(base_data())
    data[section][field] = value
    return data


def assert_device_error(data: dict, *fragments: str) -> DeviceError:
    with pytest.raises(DeviceError) as info:
        Device.from_dict(data)
    msg = str(info.value)
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in error message {msg!r}"
    return info.value


# ----------------------------------------------------------------------------------------
# reference devices
# ----------------------------------------------------------------------------------------
def test_thesis_device_si_values():
    dev = Device.thesis()
    assert dev.beam.length == pytest.approx(400 * UM, rel=1e-14)
    assert dev.beam.width == pytest.approx(10 * UM, rel=1e-14)
    assert dev.beam.thickness == pytest.approx(10 * UM, rel=1e-14)
    assert dev.body.length == pytest.approx(80 * UM, rel=1e-14)
    assert dev.body.width == pytest.approx(150 * UM, rel=1e-14)
    assert dev.body.thickness == pytest.approx(10 * UM, rel=1e-14)
    assert dev.body.model == "rigid-body"
    assert dev.material.youngs_modulus == pytest.approx(169e9, rel=1e-14)
    assert dev.material.density == pytest.approx(2330.0, rel=1e-14)
    assert dev.electrodes.permittivity == pytest.approx(8.85e-12, rel=1e-14)
    assert dev.electrodes.length == pytest.approx(80 * UM, rel=1e-14)
    assert dev.electrodes.area == pytest.approx(80 * UM * 10 * UM, rel=1e-14)
    assert dev.electrodes.drive_gap == pytest.approx(2 * UM, rel=1e-14)
    assert dev.electrodes.sense_gap == pytest.approx(2 * UM, rel=1e-14)
    op = dev.operation
    assert op.drive_dc == pytest.approx(10.731)
    assert op.sense_dc == pytest.approx(3.0)
    assert op.rotation_rate == pytest.approx(18.0 * math.pi / 180.0, rel=1e-14)
    assert op.rotation_rate_deg_s == pytest.approx(18.0, rel=1e-14)


def test_thesis_as_printed_values():
    dev = Device.thesis_as_printed()
    ref = Device.thesis()
    assert dev.material.youngs_modulus == pytest.approx(160e9, rel=1e-14)
    assert dev.electrodes.permittivity == pytest.approx(8.854e-12, rel=1e-14)
    assert dev.electrodes.length == pytest.approx(40 * UM, rel=1e-14)
    # electrode length e = L_M / 2 = eccentricity of the body (A = e h, eq. 2.66)
    assert dev.electrodes.length == pytest.approx(dev.eccentricity, rel=1e-12)
    assert dev.electrodes.area == pytest.approx(40 * UM * 10 * UM, rel=1e-14)
    # everything else as in the reference reading
    assert dev.beam == ref.beam
    assert dev.body == ref.body
    assert dev.material.density == ref.material.density
    assert dev.electrodes.drive_gap == ref.electrodes.drive_gap
    assert dev.operation == ref.operation


# ----------------------------------------------------------------------------------------
# units
# ----------------------------------------------------------------------------------------
def test_unit_parsing_equivalent_lengths():
    a = Beam(length="0.4 mm", width="10 um", thickness="10 um")
    b = Beam(length="400 um", width="10 um", thickness="10 um")
    c = Beam(length=4e-4, width=1e-5, thickness=1e-5)  # bare numbers are SI
    assert a.length == pytest.approx(b.length, rel=1e-15)
    assert a.length == pytest.approx(4e-4, rel=1e-15)
    assert c.length == pytest.approx(b.length, rel=1e-15)
    assert Beam(length="40000 nm", width="1 um", thickness="1 um").length == pytest.approx(4e-5)


def test_unit_parsing_rates_and_other_quantities():
    op = Operation(rotation_rate="18 deg/s")
    assert op.rotation_rate == pytest.approx(18.0 * math.pi / 180.0, rel=1e-14)
    assert Operation(rotation_rate="2 rad/s").rotation_rate == pytest.approx(2.0)
    assert Operation(rotation_rate="60 rpm").rotation_rate == pytest.approx(2 * math.pi)
    assert Operation(drive_dc="3000 mV").drive_dc == pytest.approx(3.0)
    el = Electrodes(width="10 um", length="80 um", drive_gap="2 um", sense_gap="2 um",
                    permittivity="8.85 pF/m")
    assert el.permittivity == pytest.approx(8.85e-12, rel=1e-14)
    assert Body(length="1 um", width="1 um", thickness="1 um", mass="2 ng").mass == (
        pytest.approx(2e-12, rel=1e-14)
    )
    dev = Device.from_dict(with_value("material", "youngs_modulus", "0.169 TPa"))
    assert dev.material.youngs_modulus == pytest.approx(169e9, rel=1e-14)
    dev = Device.from_dict(with_value("material", "density", "2.33 g/cm^3"))
    assert dev.material.density == pytest.approx(2330.0, rel=1e-14)


# ----------------------------------------------------------------------------------------
# TOML round trip
# ----------------------------------------------------------------------------------------
def _variants() -> list[Device]:
    ref = Device.thesis()
    data = ref.model_dump()
    bare = copy.deepcopy(data)
    bare.pop("body")
    bare["name"] = "bare"
    point = copy.deepcopy(data)
    point["body"]["model"] = "tip-point-mass"
    point["body"]["mass"] = 3.3e-10
    point["name"] = "point"
    ecc = copy.deepcopy(data)
    ecc["body"]["model"] = "eccentric-point-mass"
    ecc["name"] = "ecc"
    return [ref, Device.thesis_as_printed(), Device(**bare), Device(**point), Device(**ecc)]


@pytest.mark.parametrize("dev", _variants(), ids=lambda d: d.name)
def test_toml_round_trip(dev, tmp_path):
    text = dev.to_toml()
    # through from_dict
    assert Device.from_dict(tomllib.loads(text)) == dev
    # through a file (the name is stored in the file, so the stem does not override it)
    path = tmp_path / "other_stem.toml"
    dev.save_toml(path)
    assert Device.from_toml(path) == dev


@settings(max_examples=30, deadline=None)
@given(
    scale=st.lists(st.floats(0.2, 5.0), min_size=6, max_size=6),
    model=st.sampled_from(["rigid-body", "eccentric-point-mass", "tip-point-mass"]),
    rate=st.floats(-1e4, 1e4),
    dc=st.floats(0.0, 50.0),
)
def test_toml_round_trip_random_devices(scale, model, rate, dc):
    data = base_data()
    data["beam"]["length"] *= scale[0]
    data["beam"]["width"] *= scale[1]
    data["body"]["length"] *= scale[2]
    data["body"]["model"] = model
    data["material"]["youngs_modulus"] *= scale[3]
    data["electrodes"]["drive_gap"] *= scale[4]
    data["electrodes"]["sense_gap"] *= scale[5]
    data["operation"]["rotation_rate"] = math.radians(rate)
    data["operation"]["drive_dc"] = dc
    dev = Device(**data)
    back = Device.from_dict(tomllib.loads(dev.to_toml()))
    # to_toml writes 10 significant digits
    a, b = dev.model_dump(), back.model_dump()
    assert a.keys() == b.keys()
    for sec in FIELDS:
        for key, val in a[sec].items():
            if isinstance(val, float):
                assert b[sec][key] == pytest.approx(val, rel=1e-9, abs=1e-300), (sec, key)
            else:
                assert b[sec][key] == val


def test_toml_round_trip_name_with_special_characters(tmp_path):
    dev = Device.thesis().model_copy(update={"name": 'gyro "B" C:\\designs'})
    back = Device.from_dict(tomllib.loads(dev.to_toml()))
    assert back == dev


def test_from_toml_file_without_name_takes_stem(tmp_path):
    text = Device.thesis().to_toml().replace('name = "thesis"', "")
    path = tmp_path / "my_gyro.toml"
    path.write_text(text)
    dev = Device.from_toml(path)
    assert dev.name == "my_gyro"
    assert dev.beam == Device.thesis().beam


def test_from_toml_bad_files_raise_device_error(tmp_path):
    with pytest.raises(DeviceError):
        Device.from_toml(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[beam\nlength = ")
    with pytest.raises(DeviceError):
        Device.from_toml(bad)
    nan = tmp_path / "nan.toml"
    nan.write_text(Device.thesis().to_toml().replace('length = "400 um"', "length = nan"))
    with pytest.raises(DeviceError, match="beam.length"):
        Device.from_toml(nan)


# ----------------------------------------------------------------------------------------
# validation: bad values always raise DeviceError naming the field
# ----------------------------------------------------------------------------------------
def _nonpositive_value(draw, unit: str, kind: str):
    if kind == "pos":
        x = draw(st.floats(max_value=0.0, allow_nan=False))
    else:  # nonneg: strictly negative
        x = draw(st.floats(max_value=-1e-300, allow_nan=False))
    as_string = draw(st.booleans()) and math.isfinite(x)
    if as_string:
        return f"{x!r} {unit}" if unit != "dimensionless" else repr(x)
    return x


@st.composite
def bad_numeric(draw):
    sec, name = draw(st.sampled_from(FIELD_LIST))
    unit, kind = FIELDS[sec][name]
    choice = draw(st.sampled_from(["sign", "nan", "inf"]) if kind != "any"
                  else st.sampled_from(["nan", "inf"]))
    if choice == "sign":
        val = _nonpositive_value(draw, unit, kind)
    else:
        x = float("nan") if choice == "nan" else draw(st.sampled_from([math.inf, -math.inf]))
        val = draw(st.sampled_from([x, f"{x} {unit}" if unit != "dimensionless" else str(x)]))
    return sec, name, val


@settings(max_examples=50, deadline=None)
@given(case=bad_numeric())
def test_bad_numeric_values_raise_device_error(case):
    sec, name, val = case
    assert_device_error(with_value(sec, name, val), f"{sec}.{name}")


@settings(max_examples=50, deadline=None)
@given(
    field=st.sampled_from(FIELD_LIST),
    mag=st.floats(0.1, 1e3),
    data=st.data(),
)
def test_wrong_dimension_units_raise_device_error(field, mag, data):
    sec, name = field
    unit = FIELDS[sec][name][0]
    wrong = data.draw(st.sampled_from(WRONG_UNITS[unit]))
    assert_device_error(with_value(sec, name, f"{mag:g} {wrong}"), f"{sec}.{name}")


@settings(max_examples=30, deadline=None)
@given(
    field=st.sampled_from([f for f in FIELD_LIST if FIELDS[f[0]][f[1]][0] != "dimensionless"]),
    mag=st.floats(0.1, 1e3),
)
def test_missing_unit_raises_device_error(field, mag):
    sec, name = field
    assert_device_error(with_value(sec, name, f"{mag:g}"), f"{sec}.{name}", "unit")


# Text that is not a quantity by construction: no digits, and always one character that
# is not part of any unit expression.
_JUNK = "?$!&|;@"
_TEXT_ALPHABET = string.ascii_letters + " ()+-/.:<>=[]{}_~'" + _JUNK


@st.composite
def junk_text(draw, unit: str):
    """Random text, or a valid quantity string, with one stray character inserted."""
    if draw(st.booleans()):
        body = draw(st.text(alphabet=_TEXT_ALPHABET, max_size=10))
    else:
        mag = draw(st.floats(0.5, 500.0))
        body = f"{mag:.4g}" + ("" if unit == "dimensionless" else f" {unit}")
    pos = draw(st.integers(0, len(body)))
    return body[:pos] + draw(st.sampled_from(_JUNK)) + body[pos:]


@settings(max_examples=50, deadline=None)
@given(field=st.sampled_from(FIELD_LIST), data=st.data())
def test_non_numeric_text_raises_device_error(field, data):
    sec, name = field
    text = data.draw(junk_text(FIELDS[sec][name][0]))
    assert_device_error(with_value(sec, name, text), f"{sec}.{name}")


@pytest.mark.parametrize(
    "text",
    ["400 um?", "400 um;", "400$ um", "400 um!", "400 um, 3", "400 um = 3", "m?", "? 400 um"],
)
def test_stray_characters_in_quantities_are_rejected(text):
    """A typo must not be silently read as a (different) length."""
    assert_device_error(with_value("beam", "length", text), "beam.length")


@pytest.mark.parametrize("text", ["abc", "(", "", "   ", "1/0 m", "um um um", "nan", "[1]"])
def test_non_numeric_strings_raise_device_error(text):
    assert_device_error(with_value("electrodes", "drive_gap", text), "electrodes.drive_gap")


@pytest.mark.parametrize("value", ["10**400 m", "2**2000 um", 10**400], ids=["str", "str2", "int"])
def test_overflowing_values_raise_device_error(value):
    assert_device_error(with_value("beam", "length", value), "beam.length")


def test_huge_power_expression_does_not_hang():
    """Parsing '9**9**9 m' must fail fast with DeviceError, not compute a 370-million-digit int."""
    code = (
        "from beamgyro.device import Device, DeviceError\n"
        "d = Device.thesis().model_dump(); d['beam']['length'] = '9**9**9 m'\n"
        "try:\n    Device.from_dict(d)\nexcept DeviceError:\n    print('DeviceError')\n"
    )
    try:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=5)
    except subprocess.TimeoutExpired:
        pytest.fail("parsing '9**9**9 m' did not finish within 5 s")
    assert "DeviceError" in out.stdout, out.stderr


def test_zero_gap_and_nonpositive_sizes():
    assert_device_error(with_value("electrodes", "drive_gap", "0 um"), "electrodes.drive_gap")
    assert_device_error(with_value("electrodes", "sense_gap", 0.0), "electrodes.sense_gap")
    assert_device_error(with_value("beam", "thickness", "-10 um"), "beam.thickness")
    assert_device_error(with_value("body", "width", -1.0), "body.width")
    assert_device_error(with_value("body", "mass", 0.0), "body.mass")
    # negative voltages are rejected, zero is allowed
    assert_device_error(with_value("operation", "drive_dc", "-1 V"), "operation.drive_dc")
    assert Device.from_dict(with_value("operation", "drive_dc", 0.0)).operation.drive_dc == 0.0
    # a negative rotation rate is a valid (opposite) rate
    dev = Device.from_dict(with_value("operation", "rotation_rate", "-18 deg/s"))
    assert dev.operation.rotation_rate == pytest.approx(-math.radians(18.0))


def test_booleans_and_non_quantities_rejected():
    assert_device_error(with_value("beam", "length", True), "beam.length")
    assert_device_error(with_value("beam", "length", [1.0]), "beam.length")
    assert_device_error(with_value("beam", "length", None), "beam.length")
    assert_device_error(with_value("body", "model", "cube"), "body.model")


_KEY = st.text(alphabet=string.ascii_lowercase + "_", min_size=1, max_size=12)


@settings(max_examples=30, deadline=None)
@given(key=_KEY, where=st.sampled_from(["top", *FIELDS]))
def test_unknown_keys_raise_device_error(key, where):
    data = base_data()
    target = data if where == "top" else data[where]
    if key in target:  # a known key is not an unknown one
        return
    target[key] = "1 um"
    frag = key if where == "top" else f"{where}.{key}"
    assert_device_error(data, frag, "unknown")


@pytest.mark.parametrize("table", ["beam", "material", "electrodes"])
def test_missing_required_tables_raise_device_error(table):
    data = base_data()
    data.pop(table)
    assert_device_error(data, table, "missing")


@pytest.mark.parametrize(
    "section,field",
    [("beam", "length"), ("material", "density"), ("electrodes", "drive_gap"),
     ("body", "thickness")],
)
def test_missing_required_fields_raise_device_error(section, field):
    data = base_data()
    data[section].pop(field)
    assert_device_error(data, f"{section}.{field}", "missing")


def test_optional_tables_have_defaults():
    data = base_data()
    data.pop("operation")
    data.pop("body")
    dev = Device.from_dict(data)
    assert dev.body is None
    assert dev.operation.drive_dc == 0.0
    assert dev.operation.quality_factor_drive > 0


def test_section_constructors_raise_device_error_with_prefix():
    with pytest.raises(DeviceError, match="beam.length"):
        Beam(length="-1 um", width="1 um", thickness="1 um")
    with pytest.raises(DeviceError, match="electrodes.sense_gap"):
        Electrodes(width="1 um", length="1 um", drive_gap="1 um", sense_gap="3 V")
    with pytest.raises(DeviceError, match="operation.quality_factor_sense"):
        Operation(quality_factor_sense=0)


def test_copies_are_revalidated():
    dev = Device.thesis()
    with pytest.raises(DeviceError, match="beam.length"):
        dev.model_copy(update={"beam": dev.beam.model_dump() | {"length": -1.0}})
    with pytest.raises(DeviceError, match="operation.drive_dc"):
        dev.with_operation(drive_dc="3 m")
    dev2 = dev.with_operation(drive_dc="12 V", rotation_rate="36 deg/s")
    assert dev2.operation.drive_dc == pytest.approx(12.0)
    assert dev2.operation.rotation_rate == pytest.approx(math.radians(36.0))
    assert dev2.beam == dev.beam


# ----------------------------------------------------------------------------------------
# end-body models
# ----------------------------------------------------------------------------------------
def test_rigid_body_mass_eccentricity_inertias():
    dev = Device.thesis()
    rho = 2330.0
    lx, ly, lz = 80 * UM, 150 * UM, 10 * UM
    mass = rho * lx * ly * lz
    assert dev.body_mass == pytest.approx(mass, rel=1e-12)
    assert dev.eccentricity == pytest.approx(40 * UM, rel=1e-12)
    j_xi, j_eta, j_zeta = dev.body_inertias
    assert j_xi == pytest.approx(mass * (ly**2 + lz**2) / 12, rel=1e-12)
    assert j_eta == pytest.approx(mass * (lx**2 + lz**2) / 12, rel=1e-12)
    assert j_zeta == pytest.approx(mass * (lx**2 + ly**2) / 12, rel=1e-12)


def _with_body(**changes) -> Device:
    data = base_data()
    data["body"].update(changes)
    return Device(**data)


def test_eccentric_point_mass_model():
    dev = _with_body(model="eccentric-point-mass")
    assert dev.body_inertias == (0.0, 0.0, 0.0)
    assert dev.eccentricity == pytest.approx(0.5 * 80 * UM, rel=1e-12)
    assert dev.body_mass == pytest.approx(2330.0 * 80 * 150 * 10 * UM**3, rel=1e-12)


def test_tip_point_mass_model():
    dev = _with_body(model="tip-point-mass")
    assert dev.eccentricity == 0.0
    assert dev.body_inertias == (0.0, 0.0, 0.0)
    assert dev.body_mass == pytest.approx(2330.0 * 80 * 150 * 10 * UM**3, rel=1e-12)


@pytest.mark.parametrize("model", ["rigid-body", "eccentric-point-mass", "tip-point-mass"])
def test_mass_override(model):
    dev = _with_body(model=model, mass="5 ng")
    assert dev.body_mass == pytest.approx(5e-12, rel=1e-12)
    if model == "rigid-body":
        # the inertias of the box scale with the overriding mass
        j_eta = dev.body_inertias[1]
        assert j_eta == pytest.approx(5e-12 * ((80 * UM) ** 2 + (10 * UM) ** 2) / 12, rel=1e-12)


def test_bare_beam_has_no_body():
    data = base_data()
    data.pop("body")
    dev = Device(**data)
    assert dev.body_mass == 0.0
    assert dev.eccentricity == 0.0
    assert dev.body_inertias == (0.0, 0.0, 0.0)


# ----------------------------------------------------------------------------------------
# fast unit path (no pint for the common units) == pint, bit for bit
# ----------------------------------------------------------------------------------------
def test_fast_unit_factors_are_pints_factors():
    from beamgyro._core import units as dv

    for (text, unit), factor in dv._FAST_FACTORS.items():
        assert dv._pint_to_float(1.0, text, unit) == factor, (text, unit)


@settings(max_examples=200, deadline=None)
@given(key=st.sampled_from(sorted(units._FAST_FACTORS)),
       mag=st.floats(-1e6, 1e6, allow_nan=False), digits=st.integers(1, 17),
       scale=st.integers(-8, 8))
def test_fast_unit_path_equals_pint(key, mag, digits, scale):
    """Every value parsed by the fast path is the float pint gives (including the rounding)."""
    from beamgyro._core import units as dv

    text, unit = key
    num = repr(float(f"{mag:.{digits}g}") * 10.0**scale)
    quantity = f"{num} {text}" if text else num
    fast = dv._to_float(quantity, unit)
    slow = float(f"{dv._pint_to_float(float(num), text, unit):.{dv._SIGNIFICANT_DIGITS}g}")
    assert math.copysign(1.0, fast) == math.copysign(1.0, slow)
    assert fast == slow, (quantity, unit)


def test_thesis_device_and_cli_import_need_neither_pint_nor_sympy():
    """Start-up: the common units skip pint; sympy, numba, matplotlib load on first use."""
    code = ("import sys, beamgyro.cli\nfrom beamgyro import Device\n"
            "d = Device.thesis().with_operation(rotation_rate='36.5 deg/s')\n"
            "print(sorted(m for m in ('pint', 'sympy', 'numba', 'matplotlib', 'dask')"
            " if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_with_fields_sets_toml_paths_like_a_device_file():
    """``Device.with_fields`` equals the device file with those lines edited (issue 22)."""
    import tomllib

    from beamgyro.device import Device, DeviceError

    dev = Device.thesis()
    new = dev.with_fields({"beam.width": "9 um", "operation.drive_dc": 12.0,
                           "imperfections.stiffness_coupling": 1e-5})
    data = tomllib.loads(dev.to_toml())
    data["beam"]["width"] = "9 um"
    data["operation"]["drive_dc"] = "12 V"
    data.setdefault("imperfections", {})["stiffness_coupling"] = 1e-5
    assert new == Device.from_dict(data)
    assert new.beam.width == 9e-6 and dev.beam.width == 10e-6  # the original is unchanged
    assert dev.with_fields({}) is dev
    for bad, words in (({"beam": 1}, "field = 'beam'"), ({"beamx.width": 1}, "table of"),
                       ({"beam.widthx": 1}, "beam.widthx = 1: unknown key"),
                       ({"beam.width": "9 V"}, "beam.width"), ({"beam.width": -1}, "> 0")):
        with pytest.raises(DeviceError, match=re.escape(words)):
            dev.with_fields(bad)
    bare = dev.model_copy(update={"body": None})
    with pytest.raises(DeviceError, match=re.escape("no [body] table")):
        bare.with_fields({"body.width": "1 um"})
