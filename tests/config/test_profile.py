import math
import textwrap

import pytest

from mufric_ecu.config.inputs import INPUT_INDEX
from mufric_ecu.config.profile import load_profile
from mufric_ecu.config.units import G0
from mufric_ecu.config.vehicle import load_vehicle
from mufric_ecu.errors import ConfigError
from mufric_ecu.resources import data_dir


def write(tmp_path, text, name="p.yaml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_shipped_profiles_load_by_name_and_path():
    for name in ("native", "ford_fusion_2017", "bosch_mm5_abs"):
        p = load_profile(name)
        assert p.name == name
        assert load_profile(data_dir("profiles") / f"{name}.yaml").sha256 == p.sha256


def test_absent_inputs_declared():
    ford = load_profile("ford_fusion_2017")
    assert ford.inputs[INPUT_INDEX["pitch_rate"]] is None
    bosch = load_profile("bosch_mm5_abs")
    assert bosch.inputs[INPUT_INDEX["steer_wheel_deg"]] is None and bosch.inputs[INPUT_INDEX["pitch_rate"]] is None
    assert bosch.present.sum() == 9


def test_unit_conversions_bosch():
    v = load_vehicle("bmw_320i")
    b = load_profile("bosch_mm5_abs", v)
    assert b.inputs[INPUT_INDEX["ax"]].k == G0
    assert b.inputs[INPUT_INDEX["yaw_rate"]].k == pytest.approx(math.pi / 180)
    assert b.inputs[INPUT_INDEX["w_fl"]].k == pytest.approx(1 / v.rolling_radius_m)


def test_timeouts_derive_from_rate():
    ford = load_profile("ford_fusion_2017")
    t = ford.slot_timeout_ns()
    assert t[INPUT_INDEX["ax"]] == 10 * 10_000_000  # 10 missed periods at 100 Hz
    assert t[INPUT_INDEX["steer_wheel_deg"]] == 10 * 20_000_000  # 50 Hz
    assert t[INPUT_INDEX["pitch_rate"]] == 0


BASE = """\
name: t
dbc: abs.dbc
messages:
  MM5_10_TX1: {rate_hz: 100}
  MM5_10_TX2: {rate_hz: 100}
  BREMSE_33: {rate_hz: 100}
inputs:
  ax: {message: MM5_10_TX2, signal: AX1}
  ay: {message: MM5_10_TX1, signal: AY1}
  az: absent
  roll_rate: absent
  pitch_rate: absent
  yaw_rate: {message: MM5_10_TX1, signal: Yaw_Rate}
  w_fl: {message: BREMSE_33, signal: whlspeed_FL}
  w_fr: {message: BREMSE_33, signal: whlspeed_FR}
  w_rl: {message: BREMSE_33, signal: whlspeed_RL}
  w_rr: {message: BREMSE_33, signal: whlspeed_RR}
  steer_wheel_deg: absent
  steer_wheel_rate_degps: absent
  torque_fl: absent
  torque_fr: absent
  torque_rl: absent
  torque_rr: absent
"""


def test_base_fixture_is_valid(tmp_path):
    assert load_profile(write(tmp_path, BASE)).name == "t"


@pytest.mark.parametrize("old,new,match,line", [
    ("MM5_10_TX2: {rate_hz: 100}", "NOPE_MSG: {rate_hz: 100}", "unknown message 'NOPE_MSG'", 5),
    ("signal: AX1}", "signal: AX9}", "has no signal 'AX9'", 8),
    ("ax: {message: MM5_10_TX2, signal: AX1}", "ax: absent", "'ax' is required", 8),
    ("  torque_rr: absent\n", "", "'torque_rr' is not mapped", 7),
    ("ay: {message: MM5_10_TX1, signal: AY1}", "ay: {message: MM5_10_TX1, signal: AY1, unit: furlong}",
     "cannot convert unit 'furlong'", 9),
    ("ay: {message: MM5_10_TX1, signal: AY1}", "ay: {message: MM5_10_TX2, signal: AX1}", "overlapping bits", 9),
    ("name: t\n", "name: t\ncolour: red\n", "unknown key 'colour'", 2),
    ("  az: absent", "  az: absent\n  wheel_z: absent", "unknown logical input 'wheel_z'", 11),
    ("{rate_hz: 100}\n  BREMSE_33", "{rate_hz: -5}\n  BREMSE_33", "out of range", 5),
    ("dbc: abs.dbc", "dbc: missing.dbc", "missing.dbc", 2),
    ("ay: {message: MM5_10_TX1, signal: AY1}", "ay: {message: MM5_10_TX1, signal: AY1, relative: true}",
     "only the steering-wheel angle may be relative", 9),
    ("ay: {message: MM5_10_TX1, signal: AY1}", "ay: {message: MM5_10_TX1, signal: AY1, relative: 1}",
     "relative must be true or false", 9),
])
def test_profile_errors_name_file_line_and_key(tmp_path, old, new, match, line):
    assert old in BASE
    p = write(tmp_path, BASE.replace(old, new, 1))
    with pytest.raises(ConfigError, match=match) as ei:
        load_profile(p)
    assert str(ei.value).startswith(f"{p}:{line}:"), str(ei.value)


def test_multiplexed_signal_refused(tmp_path):
    text = BASE.replace("  BREMSE_33: {rate_hz: 100}", "  BREMSE_33: {rate_hz: 100}\n  BREMSE_52: {rate_hz: 10}")
    with pytest.raises(ConfigError, match="multiplexed"):
        load_profile(write(tmp_path, text))


def test_invalid_yaml_names_line(tmp_path):
    p = write(tmp_path, BASE.replace("inputs:", "inputs: [unclosed"))
    with pytest.raises(ConfigError, match=rf"{p}:\d+: invalid YAML"):
        load_profile(p)


def test_unknown_shipped_name_lists_choices():
    with pytest.raises(ConfigError, match="shipped: bosch_mm5_abs, ford_fusion_2017, native"):
        load_profile("nonesuch")


def test_vehicle_errors(tmp_path):
    good = (data_dir("vehicles") / "bmw_320i.yaml").read_text()
    p = write(tmp_path, good.replace("lf_m: 1.1562", "lf_m: -3"), "v.yaml")
    with pytest.raises(ConfigError, match=r"v.yaml:\d+: 'lf_m' = -3 out of range"):
        load_vehicle(p)
    p = write(tmp_path, good.replace("cg_height_m: 0.57487", "cg_height_m: high"), "v.yaml")
    with pytest.raises(ConfigError, match="'cg_height_m' must be a number"):
        load_vehicle(p)


@pytest.mark.parametrize("text, match", [("? {a: 1}\n: 2\n", "not a mapping"), ("? [1, 2]\n: 3\n", "not a list"),
                                         ("name: x\x1f\n", "invalid YAML")])
def test_yaml_that_no_configuration_can_be_is_a_configuration_error(tmp_path, text, match):
    """Found by the fuzzer (tests/fuzz): a mapping or list as a key raised TypeError (unhashable), a control
    character yaml's ReaderError; both are configuration errors naming the file."""
    from mufric_ecu.config.yamlio import load_yaml
    from mufric_ecu.errors import ConfigError

    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match) as exc:
        load_yaml(p)
    assert str(p) in str(exc.value) and "\n" not in str(exc.value)
