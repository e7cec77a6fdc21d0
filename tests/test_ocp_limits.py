"""Physical limits and robust (multi-model) optimal control: each limit holds in the
re-simulation and is reported as active when the optimum presses on it; one torque brings
several plants to rest; bad input is refused clearly."""

import numpy as np
import pytest

import flexoc
from flexoc.config.problem import load_problem
from flexoc.solvers.ocp import OCP, solve_ocp, torque_input
from flexoc.solvers.ocp import limits as ocp_limits

J, T, THF = 0.5, 2.0, 1.0


def double_integrator():
    return flexoc.load_robot({"name": "di", "joints": [{"rotor_inertia": J}],
                              "links": [{"rigid": True, "length": 1.0, "mass": 1e-12}]})


def flexible_joint(k=20.0):
    """One flexible joint driving a rigid link: two inertias and a spring (J_m = 0.1 kg·m²,
    J_l = 1 kg · (0.5 m)² = 0.25 kg·m², a point mass; fast to solve)."""
    return flexoc.load_robot({"name": "fj", "joints": [{"type": "flexible", "stiffness": k, "rotor_inertia": 0.1}],
                              "links": [{"rigid": True, "length": 1.0, "mass": 1.0, "com": [0.5, 0.0, 0.0]}]})


def use(stats, name):
    (u,) = [u for u in stats.limits if u.name.startswith(name)]
    return u


def test_speed_limit_on_the_double_integrator_is_the_trapezoid():
    """J θ̈ = τ, rest to rest 0 → θf in T, min ∫τ² with |θ̇| ≤ v: the unconstrained cubic peaks
    at 1.5 θf/T = 0.75 rad/s; under v = 0.6 rad/s the speed is capped. Minimum effort with a
    speed cap is a cubic-like speed-up, a cruise at v and a mirror-image slow-down; its
    length-independent signature: the speed stays at the cap over an interval, and the
    distance is still θf. The limit is reported active, the re-simulation (4 samples per
    interval) keeps within it to 1e-3 relative (the collocation polynomials between the
    points), and the effort exceeds the unconstrained 12 J² θf²/T³."""
    robot = double_integrator()
    traj, stats = solve_ocp(OCP(robot, horizon=T, intervals=40, final={"q1": THF}, rest_to_rest=True, effort=1.0,
                                motor_speed_limit=0.6))
    assert stats.verified
    u = use(stats, "v_q1 upper")
    assert u.active and not u.violated and u.peak_resimulated <= 0.6 * (1 + 1e-3)
    cruising = np.abs(traj.column("v_q1") - 0.6) < 1e-6
    assert cruising.sum() >= 5                      # a cruise, not a touch
    assert traj.column("q1")[-1] == pytest.approx(THF, abs=1e-9)
    assert stats.cost > 12 * J**2 * THF**2 / T**3
    # without the limit nothing is reported, and the speed goes to the cubic's 0.75 rad/s
    free, fstats = solve_ocp(OCP(robot, horizon=T, intervals=40, final={"q1": THF}, rest_to_rest=True, effort=1.0))
    assert fstats.limits == [] and np.max(free.column("v_q1")) == pytest.approx(0.75, rel=1e-6)


def test_spring_deflection_limit_holds_and_is_active():
    """A 1-rad rest-to-rest move of a flexible joint in 1.5 s: the minimum-effort motion winds
    the spring up to 0.053 rad; capped at 0.035 rad, the wind-up stays within the cap (in the
    re-simulation between the nodes too) and the limit is active; a loose cap (1 rad) is
    reported inactive."""
    robot = flexible_joint()
    base = dict(horizon=1.5, intervals=60, final={"q1_link": 1.0, "q1_motor": 1.0}, rest_to_rest=True, effort=1.0)
    free, _ = solve_ocp(OCP(robot, **base))
    free_peak = np.max(np.abs(free.joint_deflection(1)))
    assert free_peak > 0.045
    traj, stats = solve_ocp(OCP(robot, **base, deflection_limit=0.035))
    assert stats.verified
    u = use(stats, "spring deflection 1")
    assert u.active and not u.violated
    assert u.peak_resimulated <= 0.035 * (1 + 1e-3)
    assert np.max(np.abs(traj.joint_deflection(1))) <= 0.035 + 1e-9
    _, loose = solve_ocp(OCP(robot, **base, deflection_limit=1.0))
    assert not use(loose, "spring deflection 1").active


def test_tip_deflection_limit_on_the_flexible_link():
    """The paper's slew (1 bending mode, k = 50, 90° in 2 s) bends the tip by 0.39 m; capped at
    0.3 m, the tip deflection (√(y² + z²) in the link's frame) stays within it in the
    re-simulation and the limit is active."""
    robot = flexoc.load_robot(flexoc.data("paper_single_link"),
                              overrides={"joints.1.stiffness": 50.0, "links.1.modes.bending_y": 1})
    base = dict(horizon=2.0, intervals=60, degree=3, final={"q1_link": np.pi / 2, "q1_motor": np.pi / 2},
                rest_to_rest=True, effort=1.0)
    free, _ = solve_ocp(OCP(robot, **base))
    assert np.max(np.abs(free.tip_deflection(1)[:, 1])) > 0.35
    traj, stats = solve_ocp(OCP(robot, **base, tip_deflection_limit=0.3))
    assert stats.verified
    u = use(stats, "tip deflection 1")
    assert u.active and not u.violated
    assert np.max(np.linalg.norm(traj.tip_deflection(1)[:, 1:], axis=1)) <= 0.3 + 1e-6


def test_a_margin_keeps_the_motion_between_the_points_within_the_limit():
    """limit_margin imposes a limit a fraction inside its value at the collocation points:
    the speed-capped double integrator with a 2 % margin cruises at 0.588 rad/s; the limit is
    active (the imposed value is reached) and not violated (the motion keeps below 0.6)."""
    traj, stats = solve_ocp(OCP(double_integrator(), horizon=T, intervals=40, final={"q1": THF}, rest_to_rest=True,
                                effort=1.0, motor_speed_limit=0.6, limit_margin=0.02))
    u = use(stats, "v_q1 upper")
    assert stats.verified and u.active and not u.violated and u.peak_resimulated < 0.6
    assert np.max(traj.column("v_q1")) == pytest.approx(0.588, abs=1e-6)


def test_torque_and_rate_limits_hold_in_the_resimulation():
    """The unconstrained minimum-effort torque J θf (6/T² − 12t/T³) starts at 0.75 N·m and
    changes at 0.75 N·m/s. Under |τ| ≤ 0.6 N·m it must fall faster; capped at 0.9 N·m/s,
    both limits are active and the re-simulated (piecewise-linear) torque keeps within them."""
    robot = double_integrator()
    traj, stats = solve_ocp(OCP(robot, horizon=T, intervals=40, final={"q1": THF}, rest_to_rest=True, effort=1.0,
                                torque_bounds=(-0.6, 0.6), torque_rate_bounds=(-0.9, 0.9)))
    assert stats.verified
    assert use(stats, "torque 1").active and np.max(np.abs(traj.tau)) <= 0.6 + 1e-9
    rate = use(stats, "torque rate 1")
    assert rate.active and not rate.violated


def test_urdf_limits_are_the_defaults(tmp_path):
    """A URDF's <limit effort velocity lower upper> become the OCP's torque bound, speed
    limits (motor and link) and link angle range where the problem sets none; the problem's
    own values win, and robot_limits=False drops them."""
    from test_urdf import ARM

    path = tmp_path / "arm.urdf"
    path.write_text(ARM)
    robot = flexoc.load_robot(path)
    lims = ocp_limits.resolve(OCP(robot, horizon=1.0, effort=1.0))
    assert lims.source["torque"] == "URDF"
    assert list(lims.torque[1][:2]) == [40.0, 20.0] and np.isinf(lims.torque[1][2])
    names = {lims.state_names[k]: v for k, v in lims.state.items()}
    first = robot.coordinates[robot.link_indices[0]]
    assert names[first] == (-2.0, 2.0) and names["v_" + first] == (-3.0, 3.0)
    own = ocp_limits.resolve(OCP(robot, horizon=1.0, effort=1.0, torque_bounds=(-5.0, 5.0), motor_speed_limit=1.0))
    assert own.source["torque"] == "problem" and list(own.torque[1]) == [5.0] * robot.nu
    assert {own.state_names[k]: v for k, v in own.state.items()}["v_" + first] == (-1.0, 1.0)
    none = ocp_limits.resolve(OCP(robot, horizon=1.0, effort=1.0, robot_limits=False))
    assert none.torque is None and none.state == {}


def test_one_torque_brings_every_plant_to_rest():
    """Multi-model robust control: one torque, the spring at 16, 20 and 24 N·m/rad (±20 %),
    every model rest to rest at T. Replayed on each the residual spring deflection is nil,
    where the nominal-only optimum leaves the ±20 % plants ringing (2.5e-2 rad at k = 18);
    between the design points (k = 18 and 22) it is cut to a quarter (measured 0.24 and
    0.17 ×) — the multi-model problem guarantees the points it is given, and only reduces
    the error between them."""
    nominal, plants = flexible_joint(20.0), [flexible_joint(16.0), flexible_joint(24.0)]
    base = dict(horizon=2.0, intervals=80, final={"q1_link": 1.0, "q1_motor": 1.0}, rest_to_rest=True, effort=1.0)
    robust, rstats = solve_ocp(OCP(nominal, **base, plants=plants))
    assert rstats.verified and rstats.plants == 2 and len(rstats.plant_solutions) == 2
    plain, _ = solve_ocp(OCP(nominal, **base))

    def residual(src, k):
        run = flexoc.simulate(flexible_joint(k), 4.0, torque=torque_input(src, until=4.0), dt_out=0.01,
                              rtol=1e-10, atol=1e-12)
        return np.max(np.abs(run.joint_deflection(1)[run.t >= 2.0]))

    for k in (16.0, 24.0):
        assert residual(robust, k) < 1e-5           # at rest by construction (verified to 1e-4 rad)
        assert residual(plain, k) > 10 * max(residual(robust, k), 1e-6)
    for k in (18.0, 22.0):
        assert residual(robust, k) < 0.4 * residual(plain, k), k
    # the penalty form: the plants' residual energy in the cost instead of their end state
    # (weight 1e3: measured 6e-4 × the nominal-only residual at k = 24)
    pen, pstats = solve_ocp(OCP(nominal, **base, plants=plants, robust="penalty", robust_weight=1e3))
    assert pstats.verified
    assert residual(pen, 24.0) < 0.01 * residual(plain, 24.0)


def test_limits_and_robust_input_errors_are_clear(tmp_path):
    robot = double_integrator()
    with pytest.raises(flexoc.ModelError, match="motor_speed_limit.*positive"):
        OCP(robot, horizon=1.0, effort=1.0, motor_speed_limit=-1.0)
    with pytest.raises(flexoc.ModelError, match="deflection_limit.*1 numbers"):
        OCP(robot, horizon=1.0, effort=1.0, deflection_limit=[1.0, 2.0])
    with pytest.raises(flexoc.ModelError, match="torque_rate_bounds.*jump at the grid nodes"):
        OCP(robot, horizon=1.0, effort=1.0, torque_rate_bounds=(-1.0, 1.0), torque_form="collocation")
    with pytest.raises(flexoc.ModelError, match="refine_start"):
        OCP(robot, horizon=1.0, effort=1.0, intervals=10, refine_start=(10, 0.1))
    with pytest.raises(flexoc.ModelError, match=r"limit_margin.*\[0, 0.5\)"):
        OCP(robot, horizon=1.0, effort=1.0, limit_margin=0.7)
    with pytest.raises(flexoc.ModelError, match="robust.*constraints, penalty"):
        OCP(robot, horizon=1.0, effort=1.0, robust="minimax")
    with pytest.raises(flexoc.ModelError, match="plants"):
        OCP(robot, horizon=1.0, effort=1.0, robust="penalty")
    with pytest.raises(flexoc.ModelError, match=r"plants\[1\].*coordinates"):
        OCP(flexible_joint(), horizon=1.0, effort=1.0, plants=[robot])
    base = {"kind": "ocp", "name": "x", "robot": str(flexoc.data("paper_single_link")), "horizon": 1.0,
            "cost": {"effort": 1.0}}
    for change, message in [
        ({"method": "shooting"}, "shooting was removed"),
        ({"motor_speed_limit": -2}, "motor_speed_limit"),
        ({"robust": {"plants": []}}, "robust.plants"),
        ({"robust": {"plants": [{"joints.1.stiffness": 8.0}]}}, r"robust.plants.1: expected \{set:"),
        ({"robust": {"plants": [{"set": {"joints.9.stiffness": 8.0}}]}}, r"robust.plants.1.set"),
        ({"robust": {"plants": [{"set": {"joints.1.stiffness": 8.0}}], "mode": "minimax"}}, "robust.mode"),
        ({"minimum_time": "golden"}, "minimum_time"),
        ({"limit_margin": -0.1}, "limit_margin"),
        ({"torque_rate_bounds": [-1, 1], "torque_form": "collocation"}, "torque_rate_bounds need torque_form: linear"),
    ]:
        with pytest.raises(flexoc.ConfigError, match=message):
            load_problem({**base, **change})
    spec = load_problem({**base, "robust": {"plants": [{"set": {"joints.1.stiffness": 8.0}}], "mode": "penalty"}})
    assert spec.plant_specs[0].joints[0].stiffness == 8.0 and spec.options["robust"] == "penalty"
