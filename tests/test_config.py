"""Loader errors: one line naming file, key path, value and expectation; CLI exit 2, no traceback."""

import subprocess
import sys
import textwrap

import pytest
import yaml

from jumpopt import ConfigError, load_config

from .conftest import CONFIGS


def _write(tmp_path, mutate, name="bad.yaml"):
    data = yaml.safe_load((CONFIGS / "base.yaml").read_text())
    mutate(data)
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def _set(path, value):
    def mutate(d):
        keys = path.split(".")
        for k in keys[:-1]:
            d = d.setdefault(k, {})
        d[keys[-1]] = value
    return mutate


def _del(path):
    def mutate(d):
        keys = path.split(".")
        for k in keys[:-1]:
            d = d[k]
        del d[keys[-1]]
    return mutate


CASES = [
    ("unknown key", _set("robot.links.thigh.colour", "red"), "robot.links.thigh.colour", "unknown key"),
    ("wrong type", _set("robot.links.thigh.mass_g", "heavy"), "robot.links.thigh.mass_g", "finite number"),
    ("missing key", _del("robot.motor.resistance_ohm"), "robot.motor.resistance_ohm", "required"),
    ("zero mass", _set("robot.links.foot.mass_g", 0), "robot.links.foot.mass_g", "> 0"),
    ("negative length", _set("robot.links.shin.length_mm", -90), "robot.links.shin.length_mm", "> 0"),
    ("negative inertia", _set("robot.links.body.inertia_kg_m2", -1e-4), "robot.links.body.inertia_kg_m2", "> 0"),
    ("joint limits", _set("robot.joints.knee.min_deg", 140), "robot.joints.knee.min_deg", "below"),
    ("mu", _set("robot.friction_coefficient", 0), "robot.friction_coefficient", "> 0"),
    ("spring k", _set("robot.spring.stiffness_N_per_mm", -2.1), "robot.spring.stiffness_N_per_mm", ">= 0"),
    ("spring r", _set("robot.spring.knee_pulley_radius_mm", -1), "robot.spring.knee_pulley_radius_mm", ">= 0"),
    ("gear", _set("robot.motor.gear_ratio", 0), "robot.motor.gear_ratio", "> 0"),
    ("bool as number", _set("robot.gravity_m_per_s2", True), "robot.gravity_m_per_s2", "finite number"),
    ("scheme", _set("problem.scheme", "euler"), "problem.scheme", "hermite-simpson"),
    ("solver", _set("solver.name", "snopt"), "solver.name", "ipopt or fatrop"),
]


@pytest.mark.parametrize("label,mutate,key,expect", CASES, ids=[c[0] for c in CASES])
def test_loader_error_names_file_key_value(tmp_path, label, mutate, key, expect):
    p = _write(tmp_path, mutate)
    with pytest.raises(ConfigError) as ei:
        load_config(p)
    msg = str(ei.value)
    assert "\n" not in msg
    assert str(p) in msg and key in msg and expect in msg


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.yaml")


def test_yaml_syntax_error(tmp_path):
    p = tmp_path / "syntax.yaml"
    p.write_text("name: x\nrobot: {links: [1, 2\n")
    with pytest.raises(ConfigError, match=r"yaml syntax.*line \d+"):
        load_config(p)


def test_extends_shares_numbers(cfg_a, cfg_b):
    assert cfg_a.robot.links == cfg_b.robot.links and cfg_a.robot.motor == cfg_b.robot.motor
    assert cfg_a.robot.spring is not None and cfg_b.robot.spring is None
    # the model configs carry no robot numbers of their own
    assert "links" not in (CONFIGS / "model_a.yaml").read_text()
    assert "links" not in (CONFIGS / "model_b.yaml").read_text()


def test_units_are_converted_once(cfg_a):
    raw = yaml.safe_load((CONFIGS / "base.yaml").read_text())["robot"]
    assert cfg_a.robot.links.thigh.length == pytest.approx(raw["links"]["thigh"]["length_mm"] / 1000)
    assert cfg_a.robot.links.body.mass == pytest.approx(raw["links"]["body"]["mass_g"] / 1000)
    assert cfg_a.robot.spring.stiffness == pytest.approx(raw["spring"]["stiffness_N_per_mm"] * 1000)
    import math
    assert cfg_a.robot.joints.hip.min == pytest.approx(math.radians(raw["joints"]["hip"]["min_deg"]))


def test_cli_bad_config_exit_2_one_line(tmp_path):
    p = _write(tmp_path, _set("robot.links.foot.mass_g", -3))
    r = subprocess.run([sys.executable, "-m", "jumpopt", "statics", str(p), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert "robot.links.foot.mass_g" in lines[0] and "-3" in lines[0]


def test_cli_missing_file_exit_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "jumpopt", "statics", str(tmp_path / "x.yaml")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_resolved_config_round_trip(tmp_path, cfg_a):
    from jumpopt.config.schema import dump_config
    p = tmp_path / "resolved.yaml"
    p.write_text(dump_config(cfg_a))
    again = load_config(p)
    assert again.robot == cfg_a.robot and again.problem == cfg_a.problem


def test_extends_inherits_and_overrides(tmp_path):
    p = tmp_path / "child.yaml"
    p.write_text(textwrap.dedent(f"""
        extends: {CONFIGS / 'model_a.yaml'}
        name: stiff
        robot: {{spring: {{stiffness_N_per_mm: 3.0}}}}
    """))
    c = load_config(p)
    assert c.robot.spring.stiffness == pytest.approx(3000.0)
    assert c.robot.spring.pretension == pytest.approx(load_config(CONFIGS / "model_a.yaml").robot.spring.pretension)
