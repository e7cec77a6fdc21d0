"""flexoc's link models against the independent, converged, geometrically exact finite-
element reference of tests/ge_reference.py (Exudyn's ANCF cable for the planar cases, a
discrete Kirchhoff rod on pinocchio for the spatial one; no code shared with flexoc).

The reference is converged to ≥ 10× below every tolerance here (its own tests,
tests/test_ge_reference.py). The tolerances are those of the issue that asked for the
exact geometry: 2e-5 rad and 2e-5 m over 10 s on the paper's link, 0.2 % of the peak on
Kane's spin-up, 1e-4 L on the spatial tube, each with the mode counts the shipped files
use. Measured (exact geometry): the link within 6.7e-7 rad (motor), 3.2e-6 rad (link),
5.8e-6 m (tip); the spin-up within 0.018 / 0.017 / 0.062 % of the peak; the tube within
4.4e-5 L (tip) and 6.8e-5 L (the payload's centre of mass), mode truncation dominating
(3 + 3 bending and 1 torsion modes; 7 + 7 + 4 give 7.7e-6 and 2.1e-5 L). The paper's
second-order field is off by 9.4e-3 rad at k = 10 (asserted > 5e-3, so that the
comparison shows why the exact geometry is the default).
"""

from __future__ import annotations

import numpy as np
import pytest

import flexoc
from flexoc.config.problem import load_problem
from flexoc.runners.simulate import simulate_case

ge = pytest.importorskip("ge_reference")

ROBOT = "configs/paper_single_link.yaml"
TORQUE = [{"expression": "sin(pi*t)", "from": 0, "to": 2}]
# (k N·m/rad, c N·m·s/rad) of the paper's studies; None: a rigid joint
CASES = [(10.0, 0.0), (50.0, 0.0), (200.0, 0.0), (None, 0.0), (50.0, 0.5), (50.0, 2.0), (50.0, 5.0)]


@pytest.fixture(scope="module")
def flexible_joint_link():
    """The paper's link with k and c as parameters: one graph (one compilation) serves
    every flexible-joint case."""
    return flexoc.load_robot(ROBOT, parameters=["joints.1.stiffness", "joints.1.damping"])


@pytest.fixture(scope="module")
def rigid_joint_link():
    return flexoc.load_robot(ROBOT, overrides={"joints.1.type": "rigid", "joints.1.stiffness": None})


def single_link(robot, k, c):
    p = None if k is None else [k, c]
    traj = flexoc.simulate(robot, 10.0, torque=TORQUE, p=p)
    assert traj.success, traj.message
    return traj


@pytest.mark.parametrize("k, c", CASES, ids=[("rigid" if k is None else f"k{k:g}_c{c:g}") for k, c in CASES])
def test_the_papers_link_matches_the_geometrically_exact_beam(k, c, flexible_joint_link, rigid_joint_link):
    robot = rigid_joint_link if k is None else flexible_joint_link
    assert robot.spec.geometry == "exact" and robot.spec.links[0].n_bending_y == 3
    traj = single_link(robot, k, c)
    ref = ge.single_link(k=0.0 if k is None else k, c=c, rigid_joint=k is None)
    np.testing.assert_allclose(traj.t, ref["t"], rtol=0, atol=1e-12)
    motor = "q1" if k is None else "q1_motor"
    link = "q1" if k is None else "q1_link"
    assert np.max(np.abs(traj.column(motor) - ref["motor"])) < 2e-5
    assert np.max(np.abs(traj.column(link) - ref["link"])) < 2e-5
    assert np.max(np.abs(traj.column("tip1_y") - ref["tip_y"])) < 2e-5


def test_the_papers_second_order_field_drifts_at_these_deflections():
    """k = 10: the second-order field's quartic kinetic terms without their strain
    partners make the motor angle drift by ~1e-2 rad over 10 s (9.4e-3 measured)."""
    robot = flexoc.load_robot(ROBOT, overrides={"geometry": "second_order", "joints.1.stiffness": 10.0})
    traj = single_link(robot, None, None)
    ref = ge.single_link(k=10.0, c=0.0)
    assert np.max(np.abs(traj.column("q1_motor") - ref["motor"])) > 5e-3


@pytest.mark.parametrize("omega_s, name", [(4.0, "spin4"), (6.0, "spin6"), (10.0, "spin10")])
def test_kane_spin_up_matches_the_geometrically_exact_beam(omega_s, name):
    problem = load_problem("problems/spin_up_beam.yaml")
    case = next(c for c in problem.cases if c.name == name)
    assert case.robot_spec.geometry == "exact"
    traj = simulate_case(problem, case)
    ref = ge.spin_up(omega_s)
    np.testing.assert_allclose(traj.t, ref["t"], rtol=0, atol=1e-12)
    peak = np.max(np.abs(ref["tip_y"]))
    assert np.max(np.abs(traj.column("tip1_y") - ref["tip_y"])) < 2e-3 * peak


def test_a_tube_bending_in_two_planes_and_twisting_matches_the_exact_rod():
    """problems/ge_tube_spin_up.yaml: from its static equilibrium under gravity, a tube with
    an eccentric payload spun up to 4 rad/s: tip-section centre and the payload's centre
    of mass (hub frame) within 1e-4 L of the reference over 4 s."""
    problem = load_problem("problems/ge_tube_spin_up.yaml")
    traj = simulate_case(problem, problem.cases[0])
    assert traj.success, traj.message
    ref = ge.spatial_case()
    np.testing.assert_allclose(traj.t, ref["t"], rtol=0, atol=1e-12)
    robot = traj.robot
    L = robot.spec.links[0].length
    com = np.asarray(robot.spec.links[0].tip_com)
    rel = [np.linalg.solve(robot.frame(q, "link1"), robot.frame(q, "link1_distal")) for q in traj.q]
    tip = np.array([T[:3, 3] for T in rel])
    body = np.array([T[:3, 3] + T[:3, :3] @ com for T in rel])
    # the case exercises what it is for: sag and swing of centimetres, a twist of mrad
    assert np.max(np.abs(ref["tip"][:, 2])) > 0.03 and np.max(np.abs(ref["tip"][:, 1])) > 0.005
    assert np.max(np.abs(ref["twist"])) > 1e-3
    assert np.max(np.linalg.norm(tip - ref["tip"], axis=1)) < 1e-4 * L
    assert np.max(np.linalg.norm(body - ref["com"], axis=1)) < 1e-4 * L


def test_the_optimal_slew_on_the_exact_model_leaves_the_real_beam_at_rest():
    """problems/ocp_single_link_slew.yaml (90° rest-to-rest in 2 s, k = 50 N·m/rad, the tip
    bending 0.40 m = 22 % of L on the way), solved on the exact model: its torque, replayed
    on the geometrically exact beam, leaves ≤ 1 mm of tip vibration over the 3 s after the
    move (measured 0.37 mm and 1.3e-4 rad of spring wind-up; the same problem solved on the
    paper's second-order field leaves 2.9 cm and 5.8e-3 rad)."""
    from flexoc.solvers.inputs import as_function
    from flexoc.solvers.ocp import OCP, solve_ocp, torque_input

    problem = load_problem("problems/ocp_single_link_slew.yaml")
    robot = flexoc.Robot(problem.robot_spec)
    assert robot.spec.geometry == "exact"
    traj, stats = solve_ocp(OCP(robot, tracking=list(problem.tracking), path=list(problem.path), **problem.options))
    assert stats.success and stats.verified
    T = stats.horizon
    optimal = as_function(torque_input(traj)[0])

    def torque(t):
        return optimal(t) if t <= T else 0.0        # no gravity in the plane: nothing to hold after T

    replay = ge.replay(torque, T, window=3.0, k=50.0)
    assert np.max(np.abs(replay["tip_y"])) > 0.3     # a large-deflection move
    assert replay["residual_tip"] < 1e-3
    assert replay["residual_deflection"] < 1e-3


GE_STIFFNESSES = [40.0, 45.0, 50.0, 55.0, 60.0]


@pytest.fixture(scope="module")
def robust_slew_designs():
    """The robust OCP's and the rigid feedforward's torques of problems/robustness_single_link_slew.yaml
    (designed on flexoc's nominal model, k = 50 N·m/rad, two bending modes; robust plants k = 40
    and 60), as tables, and their common move time T (s)."""
    from flexoc.runners.robustness import design

    problem = load_problem("problems/robustness_single_link_slew.yaml", overrides={"methods": ["rigid", "robust_ocp"]})
    assert [s.joints[0].stiffness for s in problem.robust_specs] == [40.0, 60.0]
    study = design(problem, flexoc.Robot(problem.robot_spec), log=lambda *a: None)
    assert study["summary"]["designs"]["robust_ocp"]["verified"]
    return {m: torque[0] for m, torque in study["designs"].items()}, study["T"], study["summary"]


@pytest.mark.parametrize("k", GE_STIFFNESSES)
def test_the_robust_slew_leaves_the_real_beam_at_rest_when_the_stiffness_is_off(k, robust_slew_designs):
    """Done means of the robustness issue, on the independently built plant: the robust OCP's
    torque (plants k = 40 and 60 N·m/rad, nominal 50), at the EI-shaped move's time T = 1.5 s +
    one period of the 0.885 Hz first mode = 2.6295 s, replayed on the geometrically exact beam
    (tests/ge_reference.py, Exudyn ANCF) whose spring is k, leaves ≤ 5 % of the residual tip
    vibration that the rigid-model feedforward (minimum effort over the same T, replayed on the
    same beam) leaves, over the 3 s after T.

    Measured (max |tip_y| over 3 s after T on the beam, m; robust / rigid):
        k = 40: 7.1e-4 / 0.227 = 0.31 %     k = 45: 5.3e-4 / 0.186 = 0.28 %
        k = 50: 4.5e-4 / 0.148 = 0.31 %     k = 55: 1.3e-3 / 0.115 = 1.14 %
        k = 60: 2.2e-3 / 0.086 = 2.60 %
    (residual spring deflection: robust 2.7e-4 ... 6.4e-4 rad, rigid 0.055 ... 0.014 rad). flexoc's
    own two-mode model gives 0.20, 0.40, 0.006, 1.17 and 2.3 %: on the beam the nominal case keeps
    0.45 mm, most likely from what the two-mode model lacks (its third frequency is 19.3 Hz, the converged
    one 9.85 Hz). The design takes ~40 s, each pair of beam runs 3.2-3.6 s.
    """
    torques, T, summary = robust_slew_designs
    assert T == pytest.approx(summary["base_move_s"] + 1.0 / summary["first_frequency_Hz"], rel=1e-9)
    runs = {m: ge.replay(ge.TabulatedTorque(tab["times"], tab["values"]), T, window=3.0, k=k)
            for m, tab in torques.items()}
    rigid, robust = runs["rigid"]["residual_tip"], runs["robust_ocp"]["residual_tip"]
    assert rigid > 0.05                     # the rigid feedforward leaves centimetres on the beam
    assert robust <= 0.05 * rigid, (robust, rigid)
