"""Tests of flexoc.config: robot files, their normalisation and their error messages."""

import copy
import dataclasses
import math

import numpy as np
import pydantic
import pytest
import yaml

from flexoc.config import RobotSpec, format_validation_error, load_robot_spec
from flexoc.config.robot import RobotFileIn
from flexoc.errors import ConfigError


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture
def flexible_robot():
    """One flexible joint driving one flexible aluminium link."""
    return {
        "name": "flexible-arm",
        "gravity": [0, 0, -9.81],
        "parameters": ["joints.1.stiffness", "links.1.tip_mass"],
        "joints": [{"type": "flexible", "stiffness": 100.0, "damping": 0.5, "gear_ratio": 50, "rotor_inertia": 1e-4}],
        "links": [
            {
                "length": 0.5,
                "density": 2700.0,
                "area": 1e-4,
                "youngs_modulus": 7e10,
                "shear_modulus": 2.6e10,
                "Iy": 1e-10,
                "Iz": 2e-10,
                "J": 3e-10,
                "modes": {"bending_y": 2, "torsion": 1},
                "tip_mass": 0.2,
            }
        ],
    }


@pytest.fixture
def rigid_robot():
    """Two rigid joints and links: an explicit-inertia link and a slender rod."""
    return {
        "name": "rigid-2r",
        "joints": [
            {},
            {"origin": {"xyz": [0, 0, 0.1], "rpy": [0, 0, 0.5]}, "axis": [0, 1, 0], "mass": 0.3, "q0": 0.2},
        ],
        "links": [
            {"rigid": True, "length": 0.4, "mass": 2.0, "com": [0.2, 0, 0], "inertia": [0.01, 0.02, 0.02, 0, 0, 0]},
            {"rigid": True, "length": 0.3, "mass_per_length": 2.0},
        ],
    }


def error_of(source, **kwargs) -> str:
    """The message of the ConfigError raised by loading ``source``."""
    with pytest.raises(ConfigError) as info:
        load_robot_spec(source, **kwargs)
    return str(info.value)


# ------------------------------------------------------------------------ valid input
def test_flexible_robot_is_normalised(flexible_robot):
    spec = load_robot_spec(flexible_robot)
    assert spec.name == "flexible-arm" and spec.source == "<dict>"
    assert spec.gravity == (0.0, 0.0, -9.81)
    assert spec.foreshortening is True
    assert spec.parameters == ("joints.1.stiffness", "links.1.tip_mass")
    (joint,) = spec.joints
    assert joint.flexible and joint.stiffness == 100.0 and joint.damping == 0.5
    assert joint.axis == (0.0, 0.0, 1.0) and joint.xyz == (0.0, 0.0, 0.0) and joint.rpy == (0.0, 0.0, 0.0)
    assert joint.rotor_inertia_reflected == pytest.approx(50**2 * 1e-4)
    (link,) = spec.links
    assert not link.rigid
    assert link.mass_per_length == pytest.approx(2700.0 * 1e-4)
    assert link.mass == pytest.approx(2700.0 * 1e-4 * 0.5)
    assert link.EA == pytest.approx(7e10 * 1e-4)
    assert link.EIy == pytest.approx(7e10 * 1e-10)
    assert link.EIz == pytest.approx(7e10 * 2e-10)
    assert link.GJ == pytest.approx(2.6e10 * 3e-10)
    assert link.rho_Ip == pytest.approx(2700.0 * (1e-10 + 2e-10))  # Ip defaults to Iy + Iz
    assert (link.n_bending_y, link.n_bending_z, link.n_torsion, link.n_axial) == (2, 0, 1, 0)
    assert link.n_modes == 3
    assert link.com == pytest.approx((0.25, 0.0, 0.0))
    rod = link.mass * 0.5**2 / 12
    assert np.allclose(link.inertia, np.diag([link.rho_Ip * 0.5, rod, rod]))
    assert link.tip_mass == 0.2 and np.allclose(link.tip_inertia, 0.0)


def test_rigid_robot_is_normalised(rigid_robot):
    spec = load_robot_spec(rigid_robot)
    first, second = spec.joints
    assert not first.flexible and first.stiffness == 0.0 and first.damping == 0.0 and first.gear_ratio == 1.0
    assert second.xyz == (0.0, 0.0, 0.1) and second.rpy == (0.0, 0.0, 0.5)
    assert second.axis == (0.0, 1.0, 0.0) and second.mass == 0.3 and second.q0 == 0.2
    explicit, rod = spec.links
    assert explicit.rigid and explicit.mass == 2.0 and explicit.com == (0.2, 0.0, 0.0)
    assert np.allclose(explicit.inertia, np.diag([0.01, 0.02, 0.02]))
    assert explicit.mass_per_length == 0.0 and explicit.n_modes == 0 and explicit.EIz == 0.0
    mass = 2.0 * 0.3
    assert rod.mass == pytest.approx(mass) and rod.com == pytest.approx((0.15, 0.0, 0.0))
    assert np.allclose(rod.inertia, np.diag([0.0, mass * 0.3**2 / 12, mass * 0.3**2 / 12]))
    assert spec.parameters == () and spec.gravity == (0.0, 0.0, 0.0)


def test_inertia_as_3x3_and_direct_stiffnesses(flexible_robot):
    flexible_robot["links"][0] = {
        "length": 1.0,
        "mass_per_length": 0.8,
        "EA": 1e6,
        "EIy": 20.0,
        "EIz": 30.0,
        "GJ": 10.0,
        "rho_Ip": 1e-5,
        "modes": {"axial": 1, "bending_y": 1, "bending_z": 1, "torsion": 1},
        "tip_inertia": [[1e-3, 1e-4, 0], [1e-4, 2e-3, 0], [0, 0, 2e-3]],
    }
    (link,) = load_robot_spec(flexible_robot).links
    assert (link.EA, link.EIy, link.EIz, link.GJ, link.rho_Ip) == (1e6, 20.0, 30.0, 10.0, 1e-5)
    assert link.mass == pytest.approx(0.8) and link.n_modes == 4
    assert link.tip_inertia[0][1] == 1e-4 and link.tip_inertia[1][0] == 1e-4


def test_axis_is_normalised_within_tolerance(rigid_robot):
    rigid_robot["joints"][0]["axis"] = [0.6, 0.8 + 1e-12, 0]
    axis = load_robot_spec(rigid_robot).joints[0].axis
    assert math.isclose(math.hypot(*axis), 1.0, abs_tol=1e-15)


def test_spec_is_frozen(rigid_robot):
    spec = load_robot_spec(rigid_robot)
    with pytest.raises(AttributeError):
        spec.name = "other"  # type: ignore[misc]


def test_with_values_replaces_and_revalidates(flexible_robot):
    spec = load_robot_spec(flexible_robot)
    changed = spec.with_values(
        {"joints.1.stiffness": np.float64(250.0), "links.1.tip_mass": 1, "gravity": np.array([0, -9.81, 0])}
    )
    assert isinstance(changed, RobotSpec)
    assert changed.joints[0].stiffness == 250.0 and changed.links[0].tip_mass == 1.0
    assert changed.gravity == (0.0, -9.81, 0.0)
    assert spec.joints[0].stiffness == 100.0  # the original is untouched
    assert changed.with_values({"joints.1.q0": 0.1}).joints[0].stiffness == 250.0  # changes accumulate
    assert "joints.1.stiffness: found -1" in error_of(flexible_robot, overrides={"joints.1.stiffness": -1})
    with pytest.raises(ConfigError, match=r"joints.1.stifness: unknown key 'stifness'; did you mean 'stiffness'"):
        spec.with_values({"joints.1.stifness": 3.0})
    with pytest.raises(ConfigError, match=r"invalid override 'joints.2.q0'.*joints has 1 entries \(numbered from 1\)"):
        spec.with_values({"joints.2.q0": 0.0})


def test_overrides_of_load(flexible_robot):
    spec = load_robot_spec(flexible_robot, overrides={"joints.1.damping": 2.0, "links.1.modes.axial": 1})
    assert spec.joints[0].damping == 2.0 and spec.links[0].n_axial == 1
    assert flexible_robot["joints"][0]["damping"] == 0.5  # the caller's dict is not modified


def test_yaml_round_trip(tmp_path, flexible_robot, rigid_robot):
    for robot in (flexible_robot, rigid_robot):
        path = tmp_path / f"{robot['name']}.yaml"
        path.write_text(yaml.safe_dump(robot, sort_keys=False))
        from_file = load_robot_spec(path)
        assert from_file.source == str(path)
        assert dataclasses.replace(from_file, source="<dict>") == load_robot_spec(robot)
        assert load_robot_spec(str(path)).with_values({"name": "x"}).name == "x"


def test_yaml_exponents_without_dot_are_numbers(tmp_path):
    path = tmp_path / "arm.yaml"
    link = "{length: 1, mass_per_length: 1, EIz: 2e3, modes: {bending_y: 1}}"
    path.write_text(f"name: a\njoints: [{{}}]\nlinks:\n  - {link}\n")
    assert load_robot_spec(path).links[0].EIz == 2000.0


# ------------------------------------------------------------------- one test per error
def test_unknown_key_suggests_the_close_one(flexible_robot):
    flexible_robot["links"][0]["lenght"] = flexible_robot["links"][0].pop("length")
    message = error_of(flexible_robot)
    assert message.startswith("invalid robot file <dict>:\n")
    assert "links.1.lenght: unknown key 'lenght'; did you mean 'length'?" in message
    assert "links.1.length: required key is missing" in message


def test_unknown_top_level_key_lists_allowed_keys(rigid_robot):
    rigid_robot["colour"] = "red"
    assert "colour: unknown key 'colour'; expected one of: name, gravity" in error_of(rigid_robot)


def test_non_text_key(rigid_robot):
    rigid_robot["joints"][0][3] = 1.0
    assert "joints.1: found the key 3, which is not a name; expected keys among origin, axis" in error_of(rigid_robot)


def test_flexible_key_on_rigid_link(rigid_robot):
    rigid_robot["links"][0]["modes"] = {"bending_y": 1}
    rigid_robot["links"][0]["youngs_modulus"] = 7e10
    message = error_of(rigid_robot)
    assert "links.1.modes: key 'modes' is not allowed here: it belongs to flexible links (rigid: false)" in message
    assert "links.1.youngs_modulus: key 'youngs_modulus' is not allowed here: it belongs to flexible links" in message


def test_missing_name(rigid_robot):
    del rigid_robot["name"]
    assert "  name: required key is missing" in error_of(rigid_robot)


def test_missing_link_length(rigid_robot):
    del rigid_robot["links"][1]["length"]
    assert "  links.2.length: required key is missing" in error_of(rigid_robot)


def test_string_where_number(rigid_robot):
    rigid_robot["links"][0]["mass"] = "heavy"
    assert "links.1.mass: found 'heavy' (a string); expected a number (kg)" in error_of(rigid_robot)


def test_bool_where_number(flexible_robot):
    flexible_robot["joints"][0]["stiffness"] = True
    assert "joints.1.stiffness: found true (a boolean); expected a number (N·m/rad)" in error_of(flexible_robot)


def test_non_finite_number(rigid_robot):
    rigid_robot["gravity"] = [0, 0, float("nan")]
    assert "gravity.3: found nan; expected a finite number (m/s^2)" in error_of(rigid_robot)


def test_zero_length(rigid_robot):
    rigid_robot["links"][0]["length"] = 0
    assert "links.1.length: found 0; expected a number > 0 (m)" in error_of(rigid_robot)


def test_negative_stiffness(flexible_robot):
    flexible_robot["joints"][0]["stiffness"] = -5
    assert "joints.1.stiffness: found -5; expected a number > 0 (N·m/rad)" in error_of(flexible_robot)


def test_zero_mass_per_length(rigid_robot):
    rigid_robot["links"][1]["mass_per_length"] = 0
    assert "links.2.mass_per_length: found 0; expected a number > 0 (kg/m)" in error_of(rigid_robot)


def test_too_many_modes(flexible_robot):
    flexible_robot["links"][0]["modes"]["bending_y"] = 21
    assert "links.1.modes.bending_y: found 21; expected an integer <= 20" in error_of(flexible_robot)


def test_non_unit_axis(rigid_robot):
    rigid_robot["joints"][1]["axis"] = [0, 2, 0]
    message = error_of(rigid_robot)
    assert "joints.2.axis: found [0.0, 2.0, 0.0] with norm 2; expected a unit vector" in message
    assert "e.g. [0.0, 1.0, 0.0]" in message


def test_rigid_joint_with_stiffness(rigid_robot):
    rigid_robot["joints"][0]["stiffness"] = 10.0
    message = error_of(rigid_robot)
    assert "joints.1.stiffness: found 10.0; a rigid joint has no spring" in message
    assert "use type: flexible" in message


def test_rigid_joint_with_damping(rigid_robot):
    rigid_robot["joints"][1]["damping"] = 0.1
    message = error_of(rigid_robot)
    assert "joints.2.damping: found 0.1; joint damping acts across the joint spring" in message
    assert "use type: flexible" in message


def test_rigid_joint_with_zero_damping_is_fine(rigid_robot):
    rigid_robot["joints"][1]["damping"] = 0
    assert load_robot_spec(rigid_robot).joints[1].damping == 0.0


def test_flexible_joint_without_stiffness(flexible_robot):
    del flexible_robot["joints"][0]["stiffness"]
    message = error_of(flexible_robot)
    assert "joints.1.stiffness: required key is missing; a flexible joint needs its spring stiffness" in message


def test_flexible_joint_without_rotor_inertia(flexible_robot):
    flexible_robot["joints"][0].pop("rotor_inertia", None)
    message = error_of(flexible_robot)
    assert "joints.1.rotor_inertia: found 0 (the default)" in message
    assert "needs rotor_inertia > 0" in message


def test_unknown_joint_type(rigid_robot):
    rigid_robot["joints"][0]["type"] = "elastic"
    assert "joints.1.type: found 'elastic'; expected 'rigid' or 'flexible'" in error_of(rigid_robot)


def test_mismatched_list_lengths(rigid_robot):
    rigid_robot["links"].pop()
    assert "links: found 1 links for 2 joints; expected one link per joint" in error_of(rigid_robot)


def test_no_joints(rigid_robot):
    rigid_robot["joints"] = []
    assert "joints: found []; expected at least one joint" in error_of(rigid_robot)


def test_both_density_and_mass_per_length(flexible_robot):
    flexible_robot["links"][0]["mass_per_length"] = 0.27
    message = error_of(flexible_robot)
    assert "links.1.mass_per_length: found 0.27 together with density" in message
    assert "not both" in message


def test_flexible_link_without_mass(flexible_robot):
    del flexible_robot["links"][0]["density"]
    assert "links.1: no mass given; a flexible link needs density" in error_of(flexible_robot)


def test_rigid_link_with_both_mass_forms(rigid_robot):
    rigid_robot["links"][0]["mass_per_length"] = 1.0
    message = error_of(rigid_robot)
    assert "links.1.mass_per_length: found 1.0 together with mass and com and inertia" in message


def test_direct_and_material_stiffness_mixed(flexible_robot):
    flexible_robot["links"][0]["EIz"] = 14.0
    message = error_of(flexible_robot)
    assert "links.1.EIz: found 14.0 together with youngs_modulus and Iz" in message


def test_bending_modes_without_stiffness(flexible_robot):
    del flexible_robot["links"][0]["Iz"]
    flexible_robot["links"][0]["Ip"] = 3e-10  # torsion still has its rho_Ip
    message = error_of(flexible_robot)
    assert "links.1.modes.bending_y: found 2; bending_y modes need EIz" in message
    assert "give EIz, or youngs_modulus and Iz" in message


def test_torsion_modes_without_rho_ip(flexible_robot):
    link = flexible_robot["links"][0]
    link["mass_per_length"] = link.pop("density") * link.pop("area")
    message = error_of(flexible_robot)
    assert "links.1.modes.torsion: found 1; torsion modes need rho_Ip" in message


def test_inertia_not_positive_semidefinite(rigid_robot):
    rigid_robot["links"][0]["inertia"] = [0.01, 0.02, -0.02, 0, 0, 0]
    message = error_of(rigid_robot)
    assert "links.1.inertia: found [[0.01, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, -0.02]]" in message
    assert "expected a positive semidefinite inertia matrix" in message


def test_inertia_violating_triangle_inequality(rigid_robot):
    rigid_robot["links"][0]["inertia"] = [0.01, 0.01, 0.05, 0, 0, 0]
    assert "triangle inequality" in error_of(rigid_robot)


def test_inertia_not_symmetric(flexible_robot):
    flexible_robot["links"][0]["tip_inertia"] = [[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]
    assert "links.1.tip_inertia: found [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]; expected a symmetric" in (
        error_of(flexible_robot)
    )


def test_inertia_of_wrong_shape(rigid_robot):
    rigid_robot["links"][0]["inertia"] = [1, 2]
    assert "links.1.inertia: found [1, 2]; expected [ixx, iyy, izz, ixy, ixz, iyz] or a 3x3" in error_of(rigid_robot)


def test_vector_of_wrong_length(rigid_robot):
    rigid_robot["joints"][1]["origin"]["xyz"] = [0, 0]
    assert "joints.2.origin.xyz: found [0, 0]; expected a list of 3 numbers (m)" in error_of(rigid_robot)


@pytest.mark.parametrize(
    ("path", "expected"),
    [
        ("joints.1.stifness", "found 'joints.1.stifness'; did you mean 'joints.1.stiffness'?"),
        ("joints.3.mass", "found 'joints.3.mass'; expected an index from 1 to 1"),
        ("joints.0.mass", "found 'joints.0.mass'; expected an index from 1 to 1"),
        ("links.1.length", "found 'links.1.length'; did you mean 'links.1.tip_mass'? expected one of"),
        ("speed", "found 'speed'; expected one of joints.<i>.stiffness, joints.<i>.damping"),
    ],
)
def test_bad_parameter_path(flexible_robot, path, expected):
    flexible_robot["parameters"] = [path]
    assert f"parameters.1: {expected}" in error_of(flexible_robot)


def test_parameter_of_rigid_joint(rigid_robot):
    rigid_robot["parameters"] = ["joints.2.mass", "joints.2.damping"]
    assert "parameters.2: found 'joints.2.damping'; joint 2 is rigid" in error_of(rigid_robot)


def test_duplicate_parameter(flexible_robot):
    flexible_robot["parameters"] = ["gravity", "joints.1.stiffness", "gravity"]
    assert "parameters.3: found 'gravity'; already listed as parameters.1" in error_of(flexible_robot)


def test_yaml_syntax_error(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: arm\njoints:\n  - type: flexible\n    stiffness: [1, 2\nlinks: []\n")
    message = error_of(path)
    assert str(path) in message and "YAML syntax error at line 5, column 6" in message
    assert "which started at line 4" in message
    assert message.count("\n") == 0  # one line, no traceback


def test_yaml_duplicate_key(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text("name: arm\nname: other\njoints: [{}]\nlinks: [{rigid: true, length: 1, mass: 1}]\n")
    assert "line 2, column 1: duplicate key 'name' (first at line 1)" in error_of(path)


def test_missing_file(tmp_path):
    path = tmp_path / "nowhere.yaml"
    message = error_of(path)
    assert "robot file" in message and str(path) in message and "not found" in message


def test_empty_file(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("# nothing here\n")
    assert "the file is empty" in error_of(path)


def test_file_name_in_validation_errors(tmp_path, rigid_robot):
    rigid_robot["links"][0]["length"] = -1
    path = tmp_path / "arm.yaml"
    path.write_text(yaml.safe_dump(rigid_robot))
    assert error_of(path).startswith(f"invalid robot file {path}:\n  links.1.length: found -1;")


def test_several_errors_are_reported_together(flexible_robot):
    del flexible_robot["name"]
    flexible_robot["joints"][0]["stiffness"] = -5
    flexible_robot["links"][0]["lenght"] = 1.0
    flexible_robot["gravity"] = [0, 0, "down"]
    lines = error_of(flexible_robot).splitlines()
    assert lines[0] == "invalid robot file <dict>:"
    assert len(lines) == 5
    body = "\n".join(lines[1:])
    for expected in ("name: required", "joints.1.stiffness: found -5", "links.1.lenght: unknown", "gravity.3: found"):
        assert expected in body
    assert "Traceback" not in body and "pydantic" not in body and "errors.pydantic.dev" not in body


def test_format_validation_error_for_other_files(rigid_robot):
    bad = copy.deepcopy(rigid_robot)
    bad["joints"][1]["gear_ratio"] = 0
    with pytest.raises(pydantic.ValidationError) as info:
        RobotFileIn.model_validate(bad)
    message = format_validation_error(info.value, "problem.yaml", kind="problem")
    assert message == "invalid problem file problem.yaml:\n  joints.2.gear_ratio: found 0; expected a number > 0"
