"""The robustness study (kind: robustness, problems/robustness_single_link_slew.yaml): six torque
designs on the nominal robot replayed on plants whose spring stiffness is off, and the problem
file's validation."""

import csv
import json

import numpy as np
import pytest
import yaml

from flexoc.config.problem import load_problem
from flexoc.errors import ConfigError
from flexoc.runners import run_problem
from flexoc.runners.checks import check_problem

FILE = "problems/robustness_single_link_slew.yaml"
ERRORS = [-0.2, -0.1, 0.0, 0.1, 0.2]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The shipped study at equal move time with five plants over k ± 20 % instead of thirteen
    over ± 30 % (the same robot, grid, designs and replays: only fewer plants, and without the
    comparison at each method's own minimum time, for the test's run time)."""
    out = tmp_path_factory.mktemp("robustness")
    summary = run_problem(FILE, out_dir=out, overrides={"replay.errors": ERRORS, "minimum_time": None},
                          progress=False, log=lambda *a: None)
    with open(out / "robustness.csv") as fh:
        rows = list(csv.DictReader(fh))
    return summary, rows, out


def residuals(rows, method, column="residual_tip_m"):
    mine = [r for r in rows if r["method"] == method and r["comparison"] == "equal_time"]
    assert [float(r["error"]) for r in mine] == pytest.approx(ERRORS)
    return np.array([float(r[column]) for r in mine])


def test_every_design_is_solved_and_every_replay_runs(study):
    summary, rows, out = study
    assert summary["success"]
    assert len(rows) == 6 * len(ERRORS) and all(r["status"] == "ok" for r in rows)
    assert {p.name for p in out.iterdir()} >= {"robustness.csv", "designs.csv", "robustness.png", "summary.json"}
    # equal move time: T = 1.5 s + the EI shaper's duration, one period of the first mode
    f1 = summary["first_frequency_Hz"]
    assert summary["move_time_s"] == pytest.approx(1.5 + 1.0 / f1, rel=1e-9)
    for m in ("zv", "zvd", "ei"):
        d = summary["designs"][m]
        assert d["base_move_s"] + d["shaper"]["duration_s"] == pytest.approx(summary["move_time_s"], rel=1e-12)
        # the applied shaped torque is the rigid inverse dynamics of the shaped motion (a linear
        # rigid model, J q̈ = τ), jumps included: measured 2e-8 N·m of a 3-5 N·m peak (a torque
        # held one grid step too long at a jump, the bug this caught, was 0.9-3.9 N·m off)
        assert d["shaped_torque_vs_inverse_dynamics_Nm"] < 1e-6 * d["peak_torque_Nm"]
    # the plants are the nominal stiffness × (1 + error)
    assert [float(r["value"]) for r in rows if r["method"] == "rigid"] == pytest.approx([50 * (1 + e) for e in ERRORS])


def test_the_robust_ocp_leaves_under_5_percent_of_the_rigid_feedforwards_vibration_over_k_20_percent(study):
    _, rows, _ = study
    rigid, robust = residuals(rows, "rigid"), residuals(rows, "robust_ocp")
    assert np.all(rigid > 0.05)                  # the rigid feedforward leaves centimetres: a real test
    assert np.all(robust <= 0.05 * rigid), robust / rigid     # the criterion itself


def test_the_nominal_ocp_is_at_rest_on_its_own_model_and_not_elsewhere(study):
    _, rows, _ = study
    rigid, nominal = residuals(rows, "rigid"), residuals(rows, "nominal_ocp")
    at = ERRORS.index(0.0)
    # on its own model the optimum ends at rest up to its discretisation (re-simulation agrees to
    # ~1e-5 rad): measured 7e-5 of the rigid feedforward's; 1e-3 leaves a margin of 14x
    assert nominal[at] < 1e-3 * rigid[at]
    # off the model the vibration comes back: 10 % off leaves > 1000x more than at 0 % (measured 3400x)
    assert np.all(np.delete(nominal, at) > 1e3 * nominal[at])


def test_zvd_is_flatter_than_zv(study):
    """Shaping theory: ZV cancels the first mode only at its design frequency (V rises like
    |cos(π f/2f₀)|), ZVD has a double zero there, so its residual changes less across the
    stiffness range. Both leave the same floor from the 3.5 Hz mode neither is designed for,
    which is why the ZV residual at 0 % is not 0; the spread over ± 20 % shows the difference."""
    _, rows, _ = study
    zv, zvd = residuals(rows, "zv"), residuals(rows, "zvd")
    assert np.ptp(zvd) < 0.5 * np.ptp(zv)        # measured 0.35x
    assert zvd.max() < zv.max()
    at = ERRORS.index(0.0)
    assert zv[at] == zv.min()                    # ZV is best at its design point
    rigid = residuals(rows, "rigid")
    for m in ("zv", "zvd", "ei"):                # every shaper beats the unshaped move
        assert np.all(residuals(rows, m) < 0.5 * rigid)


# ------------------------------------------------------------------ bad input
def write(tmp_path, **changes):
    data = yaml.safe_load(open(FILE))
    data["robot"] = str((__import__("pathlib").Path(FILE).parent / data["robot"]).resolve())
    for key, value in changes.items():
        node = data
        parts = key.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        if value is None:
            node.pop(parts[-1], None)
        else:
            node[parts[-1]] = value
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("change, expected", [
    ({"slew": 0.0}, r"slew: .*found 0\.0.*non-zero angle"),
    ({"base_move": -1.0}, r"base_move: found -1\.0; expected a number > 0"),
    ({"replay.errors": [-1.5, 0.0]}, r"replay\.errors.*each above -1"),
    ({"replay.errors": [0.1, 0.0]}, r"replay\.errors.*increasing"),
    ({"replay.errors": {"from": 0.3, "to": -0.3, "count": 13}},
     r"replay\.errors: found \{from: 0\.3, to: -0\.3\}; expected to above from"),
    ({"replay.workers": 0}, r"replay\.workers: found 0; expected an integer >= 1"),
    ({"robust.factors": [1.0, 1.2]}, r"robust\.factors.*factor of 1 is the nominal robot"),
    ({"robust.mode": "minimax"}, r"robust\.mode.*'constraints' or 'penalty'"),
    ({"methods": ["rigid", "lqr"]}, r"methods\.2.*'rigid', 'zv', 'zvd', 'ei', 'nominal_ocp' or 'robust_ocp'"),
    ({"methods": ["rigid", "zv", "rigid"]}, r"methods: .*rigid more than once"),
    ({"shaper.damping_ratio": 1.5}, r"shaper\.damping_ratio: found 1\.5; expected a number < 1"),
    ({"parameter": "joints.1.stifness"},
     r"parameter: found 'joints\.1\.stifness'; expected a robot value that can be a symbolic parameter.*did you mean "
     r"'joints\.1\.stiffness'"),
    ({"parameter": "joints.1.gear_ratio"}, r"parameter: found 'joints\.1\.gear_ratio'"),
    ({"settle": 3.0}, r"settle: unknown key 'settle'"),
    ({"minimum_time": {"torque_bound": -3.0}}, r"minimum_time\.torque_bound: found -3\.0; expected a number > 0"),
    ({"minimum_time": {"torque_bound": 3.0, "bound": 1}}, r"minimum_time\.bound: unknown key"),
])
def test_bad_input_is_refused_with_the_file_the_key_and_what_is_expected(tmp_path, change, expected):
    path = write(tmp_path, **change)
    with pytest.raises(ConfigError, match=expected) as exc:
        load_problem(path)
    assert str(path) in str(exc.value)


def test_a_robot_of_two_joints_is_refused(tmp_path):
    path = write(tmp_path, robot=str(__import__("pathlib").Path("configs/paper_three_link.yaml").resolve()), set={})
    with pytest.raises(ConfigError, match=r"robot: found a robot with joints \['flexible', 'flexible', 'flexible'\]; "
                                          r".*exactly one flexible joint"):
        load_problem(path)


def test_a_rigid_joint_is_refused(tmp_path):
    path = write(tmp_path, set={"joints.1.type": "rigid", "joints.1.stiffness": None})
    with pytest.raises(ConfigError, match=r"exactly one flexible joint"):
        load_problem(path)


def test_the_shipped_file_passes_the_check():
    problem = load_problem(FILE)
    assert problem.errors == pytest.approx(np.linspace(-0.3, 0.3, 13)) and len(problem.methods) == 6
    assert [s.joints[0].stiffness for s in problem.robust_specs] == pytest.approx([40.0, 60.0])
    check_problem(problem)


def test_the_summary_is_json_and_names_its_files(study):
    summary, _, out = study
    assert json.loads((out / "summary.json").read_text())["move_time_s"] == summary["move_time_s"]
    worst = summary["replays"]["robust_ocp"]["worst_tip_ratio_to_rigid_within_20pct"]
    assert worst <= 0.05


def test_at_their_own_minimum_time_the_rigid_and_shaped_moves_are_bang_bang(tmp_path):
    """Under |τ| ≤ 3 N·m the rigid model's shortest slew is bang-bang over T_r = 2√(θ J / b),
    J = n²J_r + μL³/3 = 0.7 + 0.6915·1.8³/3 kg·m² (computed here from the data, not by flexoc);
    shaping it adds the shaper's duration and keeps the bound (positive amplitudes summing to
    1). The OCPs are left out here (their minimum time takes minutes; the shipped study has them)."""
    summary = run_problem(FILE, out_dir=tmp_path, progress=False, log=lambda *a: None, overrides={
        "methods": ["rigid", "zv", "zvd", "ei"], "replay.errors": [0.0, 0.2], "minimum_time": {"torque_bound": 3.0}})
    own = summary["own_minimum_time"]
    J = 10.0**2 * 7.0e-3 + 2766.0 * 2.5e-4 * 1.8**3 / 3
    T_r = 2 * np.sqrt(np.pi / 2 * J / 3.0)
    assert own["rigid_bang_bang_s"] == pytest.approx(T_r, rel=1e-9)
    f1 = summary["first_frequency_Hz"]
    durations = {"rigid": 0.0, "zv": 0.5 / f1, "zvd": 1.0 / f1, "ei": 1.0 / f1}     # undamped shapers
    for m, d in own["designs"].items():
        assert d["T_s"] == pytest.approx(T_r + durations[m], rel=1e-9)
        assert d["peak_torque_Nm"] <= 3.0 * (1 + 1e-9)
    assert own["designs"]["rigid"]["peak_torque_Nm"] == pytest.approx(3.0)
    rows = list(csv.DictReader(open(tmp_path / "robustness.csv")))
    mine = [r for r in rows if r["comparison"] == "own_minimum_time"]
    assert len(mine) == 8 and all(r["status"] == "ok" for r in mine)
    assert all(float(r["T_s"]) == pytest.approx(T_r + 1 / f1, rel=1e-9) for r in mine if r["method"] == "zvd")
