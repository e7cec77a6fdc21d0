"""Forward simulation against analytic solutions, energy balance and linear frequencies."""

import numpy as np
import pytest
from scipy.integrate import simpson

import flexoc
from flexoc.results.trajectory import Trajectory
from flexoc.solvers.simulate import simulate

PAPER = "configs/paper_single_link.yaml"
PULSE = {"expression": "sin(pi*t)", "from": 0, "to": 2}


def test_rigid_link_rigid_joint_under_the_sine_pulse():
    """J θ̈ = sin(πt) on [0, 2], 0 after: θ = (t/π − sin(πt)/π²)/J, then constant.

    rtol 1e-10 makes the integration error ~1e-10 rad; we assert 1e-7 as the brief."""
    J = 0.7 + 0.6915 * 1.8**3 / 3
    robot = flexoc.load_robot({
        "name": "rigid", "joints": [{"gear_ratio": 10, "rotor_inertia": 7e-3}],
        "links": [{"rigid": True, "length": 1.8, "mass_per_length": 0.6915}],
    })
    traj = simulate(robot, 4.0, torque=[PULSE], dt_out=0.01, rtol=1e-10, atol=1e-12)
    t = traj.t
    exact = np.where(t <= 2, (t / np.pi - np.sin(np.pi * t) / np.pi**2) / J, 2 / (np.pi * J))
    assert traj.success
    assert np.max(np.abs(traj.column("q1") - exact)) < 1e-7
    assert np.allclose(traj.column("tau_1"), np.where(t <= 2, np.sin(np.pi * t), 0.0), atol=1e-15)


def test_energy_is_conserved_without_damping_or_input():
    """From a deformed start, free and undamped: K + V constant to 1e-6 relative over 10 s.

    IDAS is a BDF method, which damps oscillations numerically: the drift over 10 s scales
    like rtol^0.8 (measured: 8.6e-5 at rtol 1e-8, 1.7e-6 at 1e-10, 6.4e-7 at 3e-11), so
    this conservation check runs at rtol 3e-11."""
    robot = flexoc.load_robot(PAPER)
    q0 = robot.q0()
    q0[robot.coordinates.index("d1_1")] = 0.1
    q0[robot.coordinates.index("d1_2")] = -0.01
    q0[robot.coordinates.index("q1_motor")] = 0.05
    traj = simulate(robot, 10.0, q0=q0, dt_out=0.01, rtol=3e-11, atol=3e-13)
    E = traj.energy["total"]
    assert traj.success
    assert np.max(np.abs(E - E[0])) < 1e-6 * E[0]


def test_energy_lost_equals_the_damping_work():
    """E(0) − E(t) = ∫ c (q̇1 − q̇2)² dt, to 1e-5 of the energy lost.

    The damping power has fast content (the motor–link spring mode): Simpson's rule on a
    0.2 ms output grid integrates it to ~1e-6; on a 1 ms grid it would err by 1e-3."""
    robot = flexoc.load_robot(PAPER, overrides={"joints.1.damping": 2.0})
    q0 = robot.q0()
    q0[robot.coordinates.index("d1_1")] = 0.1
    q0[robot.coordinates.index("q1_motor")] = 0.05
    traj = simulate(robot, 4.0, q0=q0, dt_out=0.0002, rtol=1e-10, atol=1e-12)
    E = traj.energy["total"]
    rate = 2.0 * (traj.column("v_q1_motor") - traj.column("v_q1_link")) ** 2
    dissipated = simpson(rate, x=traj.t)
    lost = E[0] - E[-1]
    assert lost > 0.5 * E[0]                  # the damper did take most of the energy
    assert abs(lost - dissipated) < 1e-5 * lost


def test_small_free_vibration_has_the_linearised_frequency():
    """Started along the first flexible eigenvector, the free response oscillates at the
    frequency natural_frequencies() gives (zero crossings over 8 periods, 0.5 %)."""
    robot = flexoc.load_robot(PAPER)
    import scipy.linalg

    q = robot.q0()
    K = np.array(robot.functions["stiffness"](q, robot.p0)[0])
    M = robot.mass_matrix(q)
    lam, vec = scipy.linalg.eigh(0.5 * (K + K.T), M)
    k = int(np.argmax(lam > 1e-8 * lam.max()))
    f_lin = robot.natural_frequencies()[k]
    mode = vec[:, k] / np.max(np.abs(vec[:, k])) * 1e-4
    traj = simulate(robot, 8.0 / f_lin, q0=q + mode, t_eval=np.linspace(0, 8.0 / f_lin, 4001))
    y = traj.column("d1_1")
    crossings = traj.t[:-1][np.sign(y[:-1]) != np.sign(y[1:])]
    period = 2 * np.mean(np.diff(crossings))
    assert 1 / period == pytest.approx(f_lin, rel=5e-3)


def test_response_converges_as_modes_are_added():
    """Paper case k = 50: the link angle and the tip deflection change less and less from 1
    to 4 bending modes (the README gives the numbers)."""
    runs = {}
    for n in (1, 2, 3, 4):
        robot = flexoc.load_robot(PAPER, overrides={"links.1.modes.bending_y": n})
        runs[n] = simulate(robot, 4.0, torque=[PULSE], dt_out=0.01, rtol=1e-7, atol=1e-9)
    diff = {n: np.max(np.abs(runs[n].column("tip1_y") - runs[4].column("tip1_y"))) for n in (1, 2, 3)}
    peak = np.max(np.abs(runs[4].column("tip1_y")))
    assert diff[1] > diff[2] > diff[3]
    assert diff[3] < 0.02 * peak


def test_prescribed_motion_reports_the_reaction_torque():
    """A rigid link driven along θ = 0.3 t² needs τ = J θ̈ = 0.6 J."""
    robot = flexoc.load_robot({
        "name": "rigid", "joints": [{"gear_ratio": 10, "rotor_inertia": 7e-3}],
        "links": [{"rigid": True, "length": 1.8, "mass_per_length": 0.6915}],
    })
    J = 0.7 + 0.6915 * 1.8**3 / 3
    traj = simulate(robot, 1.0, prescribed={1: "0.3*t**2"}, dt_out=0.1)
    assert np.allclose(traj.column("q1"), 0.3 * traj.t**2, rtol=0, atol=1e-14)
    assert np.allclose(traj.column("tau_1"), 0.6 * J, rtol=1e-12)


def test_a_failed_integration_returns_the_partial_trajectory():
    """The torque log(1 − t) is singular at t = 1 s: each back-end fails there and says
    when (IDAS with max_num_steps 2e4: with the default 1e6 it takes 33 s to give up in the
    same place; DOP853, the default's choice here, stops at the non-finite derivative)."""
    robot = flexoc.load_robot(PAPER)
    for integrator in ("auto", "idas"):
        traj = simulate(robot, 2.0, torque=["log(1 - t)"], dt_out=0.01, progress=True, max_num_steps=20_000,
                        integrator=integrator)
        assert not traj.success and traj.status == -1
        name = traj.stats["integrator"].upper()
        assert name == {"auto": "DOP853", "idas": "IDAS"}[integrator]
        assert f"{name} failed between t = " in traj.message and "Try:" in traj.message
        assert 0.5 < traj.t[-1] < 1.0 + 1e-9
    with pytest.raises(flexoc.SolverError, match="failed between"):
        simulate(robot, 2.0, torque=["log(1 - t)"], dt_out=0.01, raise_on_failure=True, max_num_steps=20_000)


def test_idas_and_cvodes_agree():
    robot = flexoc.load_robot(PAPER)
    a = simulate(robot, 3.0, torque=[PULSE], rtol=1e-9, atol=1e-11)
    b = simulate(robot, 3.0, torque=[PULSE], rtol=1e-9, atol=1e-11, integrator="cvodes")
    assert np.max(np.abs(a.q - b.q)) < 1e-6


def test_trajectory_files_round_trip(tmp_path):
    robot = flexoc.load_robot(PAPER)
    traj = simulate(robot, 0.5, torque=[PULSE], dt_out=0.05)
    path = traj.to_csv(tmp_path / "run.csv")
    header = path.read_text().splitlines()[1].split(",")
    assert header[:6] == ["t", "q1_motor", "q1_link", "d1_1", "d1_2", "d1_3"]
    assert "v_q1_motor" in header and "tau_1" in header and "tip1_y" in header and "energy_total" in header
    back = Trajectory.from_csv(path)
    assert back.success and back.coordinates == robot.coordinates
    assert np.array_equal(back.q, traj.q) and np.array_equal(back.tau, traj.tau)
    assert np.array_equal(back.column("tip1_y"), traj.column("tip1_y"))
    npz = Trajectory.from_npz(traj.to_npz(tmp_path / "run.npz"))
    assert np.array_equal(npz.a, traj.a)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.npz"]     # no temporaries left


def test_bad_arguments_are_reported():
    robot = flexoc.load_robot(PAPER)
    with pytest.raises(flexoc.ModelError, match="`integrator` must be one of auto, idas, cvodes"):
        simulate(robot, 1.0, integrator="euler")
    with pytest.raises(flexoc.ModelError, match="not a multiple of `dt_out`"):
        simulate(robot, 1.005, dt_out=0.01)
    with pytest.raises(flexoc.ModelError, match="`torque` has 2 entries; the robot has 1"):
        simulate(robot, 1.0, torque=[0.0, 1.0])
    with pytest.raises(flexoc.ConfigError, match="unknown name 'x'"):
        simulate(robot, 1.0, torque=["sin(x)"])


def test_compiled_dae_gives_the_same_trajectory():
    """The C-compiled DAE (and Jacobian) runs the same arithmetic as CasADi's VM."""
    robot = flexoc.load_robot(PAPER)
    a = simulate(robot, 1.0, torque=[PULSE])
    b = simulate(robot, 1.0, torque=[PULSE], compiled=True)
    assert b.success and np.max(np.abs(a.q - b.q)) < 1e-12


def test_replaying_the_three_link_circle_starts_from_the_trajectory():
    """Issue 12: the flexible-joint inverse solution of problems/paper_three_link_circle.yaml
    replayed with no q0/v0 starts from its own first state, says so, and keeps the end
    effector on the circle to 1e-5 m over 20 s (measured 1.4e-6 m at rtol 1e-9/atol 1e-11,
    1.6e-8 m at 1e-10/1e-12; the default's IDAS, 1e-8/1e-10, drifts 1.9e-5 m in this open-loop
    replay, DOP853 at its defaults 7e-8 m); from the robot file's q0 it would miss by 23.6 m."""
    from flexoc.config.problem import load_problem
    from flexoc.solvers.inverse import inverse_dynamics, path_error
    from flexoc.solvers.simulate import state_at

    problem = load_problem("problems/paper_three_link_circle.yaml")
    arm = flexoc.Robot(problem.robot_spec)
    s = problem.solver
    solution = inverse_dynamics(arm, problem.task, extra=problem.extra, joints="flexible", t_final=problem.t_final,
                                dt_out=problem.dt_out, rtol=s["rtol"], atol=s["atol"],
                                stabilization=s["stabilization"], q_guess=problem.q_guess)
    replay = simulate(arm, problem.t_final, torque=solution, dt_out=problem.dt_out, rtol=1e-9, atol=1e-11)
    assert replay.success and path_error(replay, problem.task)["max"] < 1e-5
    assert "q0 and v0 from the torque trajectory at t = 0 s" in replay.message
    assert replay.meta["initial_state"].startswith("q0 and v0 from the torque trajectory")
    q0, v0 = state_at(arm, solution, 0)
    assert np.array_equal(replay.q[0], q0) and np.array_equal(replay.v[0], v0)
    given = simulate(arm, 1.0, torque=solution, q0=q0, v0=v0, dt_out=problem.dt_out)
    assert "initial_state" not in given.meta and "Initial state" not in given.message


def test_state_at_maps_rigid_and_flexible_joint_models():
    """A rigid joint's q1 feeds motor and link angles; a flexible joint's link angle feeds q1."""
    from flexoc.solvers.simulate import state_at

    flex = flexoc.load_robot(PAPER)
    rigid = flexoc.load_robot(PAPER, overrides={"joints.1.type": "rigid", "joints.1.stiffness": None})
    t = np.array([0.0, 0.1])
    q = np.zeros((2, rigid.nq))
    q[:, rigid.coordinates.index("q1")] = [0.3, 0.4]
    q[:, rigid.coordinates.index("d1_1")] = [0.01, 0.02]
    traj = Trajectory(t, q, 2 * q, 0 * q, np.zeros((2, 1)), rigid.coordinates, robot=rigid)
    qf, vf = state_at(flex, traj, 1)
    assert qf[flex.coordinates.index("q1_motor")] == qf[flex.coordinates.index("q1_link")] == 0.4
    assert qf[flex.coordinates.index("d1_1")] == 0.02 and vf[flex.coordinates.index("d1_1")] == 0.04
    back = simulate(flex, 0.1, torque=[0.0], dt_out=0.1)
    qr, _ = state_at(rigid, back, 1)
    assert qr[rigid.coordinates.index("q1")] == back.column("q1_link")[1]


def test_a_robot_without_inertia_about_a_joint_axis_is_refused_by_name():
    """A rigid rod turning about its own axis has no inertia there: simulate says which
    joint and why, instead of a singular solve deep in the integrator."""
    robot = flexoc.load_robot({"name": "spinning_rod", "joints": [{"axis": [1, 0, 0]}],
                               "links": [{"rigid": True, "length": 1.0, "mass": 1.0}]})
    with pytest.raises(flexoc.ConfigError, match=r"joints\.1: nothing that it turns has inertia about its axis"):
        flexoc.simulate(robot, 1.0)
    # prescribed, the joint needs no inertia of its own
    assert flexoc.simulate(robot, 0.1, prescribed={1: "t"}).success
