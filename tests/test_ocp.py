"""Optimal control: analytic minimum-effort move, vibration-free slew verified by IDAS, errors."""

import numpy as np
import pytest

import flexoc
from flexoc.ocp import OCP, solve_ocp


def test_double_integrator_minimum_effort_is_the_cubic():
    """J θ̈ = τ, rest-to-rest 0 → θf in T, min ∫τ²: θ = θf(3s² − 2s³), τ = J θf (6/T² − 12t/T³).

    The collocation polynomials contain the exact cubic, so the optimum is reproduced to
    round-off; 1e-6 is the brief's bound."""
    J, T, thf = 0.5, 2.0, 1.0
    robot = flexoc.load_robot({"name": "di", "joints": [{"rotor_inertia": J}],
                               "links": [{"rigid": True, "length": 1.0, "mass": 1e-12}]})
    traj, stats = solve_ocp(OCP(robot, horizon=T, intervals=20, final={"q1": thf}, rest_to_rest=True, effort=1.0))
    t = traj.t
    assert stats.success and stats.verified
    assert np.max(np.abs(traj.column("q1") - thf * (3 * (t / T) ** 2 - 2 * (t / T) ** 3))) < 1e-6
    assert np.max(np.abs(traj.tau[:, 0] - J * thf * (6 / T**2 - 12 * t / T**3))) < 1e-6
    assert stats.cost == pytest.approx(12 * J**2 * thf**2 / T**3, rel=1e-9)


@pytest.fixture(scope="module")
def slew():
    robot = flexoc.load_robot("configs/paper_single_link.yaml", overrides={"links.1.modes.bending_y": 2})
    pb = OCP(robot, horizon=2.0, intervals=100, degree=4, final={"q1_link": np.pi / 2, "q1_motor": np.pi / 2},
             rest_to_rest=True, effort=1.0)
    return robot, pb, solve_ocp(pb)


def test_vibration_free_slew_is_verified_by_resimulation(slew):
    robot, _, (traj, stats) = slew
    assert stats.success and stats.verified
    assert stats.resimulation_error_rad < 1e-4 and stats.resimulation_error_m < 1e-4
    # the end state is at rest and undeformed
    end = traj.energy
    assert end["kinetic"][-1] + end["elastic"][-1] < 1e-12
    assert abs(traj.column("q1_link")[-1] - np.pi / 2) < 1e-9


def test_rigid_model_torques_leave_the_flexible_link_vibrating(slew):
    from flexoc.problems import _piecewise_linear, rigid_model

    robot, pb, (traj, _) = slew
    rig = rigid_model(robot)
    rtraj, rstats = solve_ocp(OCP(rig, horizon=2.0, intervals=100, final={"q1": np.pi / 2}, rest_to_rest=True,
                                  effort=1.0))
    amplitudes = {}
    for name, src in (("optimal", traj), ("rigid", rtraj)):
        run = flexoc.simulate(robot, 4.0, torque=_piecewise_linear(src, until=4.0), q0=traj.q[0], v0=traj.v[0],
                              dt_out=0.02,
                              rtol=1e-10, atol=1e-12)
        amplitudes[name] = np.max(np.abs(run.column("tip1_y")[run.t >= 2.0]))
    assert amplitudes["rigid"] > 0.1                   # decimetres of residual vibration
    assert amplitudes["optimal"] < 1e-3 * amplitudes["rigid"]


def test_warm_start_from_the_previous_solution(slew):
    _, pb, (traj, stats) = slew
    again, s2 = solve_ocp(pb, guess=traj)
    assert s2.success and s2.iterations <= stats.iterations
    assert s2.cost == pytest.approx(stats.cost, rel=1e-8)


def test_bad_problems_are_reported():
    robot = flexoc.load_robot("configs/paper_single_link.yaml")
    with pytest.raises(flexoc.ModelError, match="no cost"):
        OCP(robot, horizon=1.0)
    with pytest.raises(flexoc.ModelError, match="unknown state 'q9'"):
        solve_ocp(OCP(robot, horizon=1.0, intervals=5, final={"q9": 1.0}, effort=1.0))
    with pytest.raises(flexoc.ModelError, match="lower bound above upper bound"):
        solve_ocp(OCP(robot, horizon=1.0, intervals=5, torque_bounds=(1.0, -1.0), effort=1.0))
    traj, stats = solve_ocp(OCP(robot, horizon=0.2, intervals=10, final={"q1_link": 3.0}, rest_to_rest=True,
                                torque_bounds=(-0.01, 0.01), effort=1.0, solver_options={"max_iter": 50}))
    assert not stats.success and not traj.success
    assert "IPOPT did not converge" in stats.message and "Try:" in stats.message


def test_tip_tracking_is_solved_over_the_whole_horizon(tmp_path):
    """The causal inverse refuses tip tracking (non-minimum phase); the optimal-control
    problem tracks the tip to micrometres, with torque before the tip moves (pre-actuation),
    while the rigid model's answer applied to the flexible robot misses by centimetres."""
    import json

    from flexoc.cli import main

    assert main(["run", "problems/ocp_tip_tracking.yaml", "--out", str(tmp_path), "--quiet"]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["ocp"]["verified"]
    optimal, rigid = s["optimal_torques"], s["rigid_model_torques"]
    assert optimal["tracking1_error_max"] < 1e-4
    assert rigid["tracking1_error_max"] > 100 * optimal["tracking1_error_max"]
    traj = flexoc.Trajectory.from_csv(tmp_path / "ocp_solution.csv")
    assert np.max(np.abs(traj.tau[traj.t < 0.9, 0])) > 0.05          # acts before the tip starts at t = 1 s


def test_ocp_problem_file_errors_are_clear(tmp_path):
    from flexoc.config.problem import load_problem

    base = {"kind": "ocp", "name": "x", "robot": str(__import__("pathlib").Path("configs/paper_single_link.yaml")
                                                       .resolve()), "horizon": 1.0, "cost": {"effort": 1.0}}
    for change, message in [({"cost": {}}, "no cost"),
                            ({"torque_bounds": [2.0, -2.0]}, "torque_bounds: lower"),
                            ({"free_time": True, "time_bounds": [2.0, 3.0]}, "outside time_bounds"),
                            ({"intervals": 0}, "intervals"),
                            ({"guess": "inverse"}, "guess: inverse needs guess_task")]:
        with pytest.raises(flexoc.ConfigError, match=message):
            load_problem({**base, **change})


def test_minimum_time_move_saturates_the_torque_bound():
    """Bisection on T: the shortest feasible rest-to-rest move under |τ| <= 3 N·m uses the
    whole torque range, and the trial just below it is infeasible."""
    from flexoc.ocp import minimum_time

    robot = flexoc.load_robot("configs/paper_single_link.yaml", overrides={"links.1.modes.bending_y": 2})
    pb = OCP(robot, horizon=3.0, intervals=100, degree=4, final={"q1_link": np.pi / 2, "q1_motor": np.pi / 2},
             rest_to_rest=True, effort=1.0, torque_bounds=(-3.0, 3.0), solver_options={"max_iter": 300})
    traj, stats, trials = minimum_time(pb, 1.0, 3.0, rel_tol=0.05)
    T = stats.horizon
    assert stats.verified and 2.0 < T < 2.2
    assert np.max(np.abs(traj.tau)) > 0.999 * 3.0
    below = [t for t, ok in trials if not ok and t < T]
    assert below and max(below) > 0.95 * T          # infeasible within 5 % under T
    assert all(ok for t, ok in trials if t >= T)
