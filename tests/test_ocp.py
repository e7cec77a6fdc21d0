"""Optimal control: analytic minimum-effort move, vibration-free slew verified by IDAS, errors."""

import numpy as np
import pytest

import flexoc
from flexoc.solvers.ocp import OCP, solve_ocp


@pytest.mark.parametrize("form", ["linear", "collocation"])
def test_double_integrator_minimum_effort_is_the_cubic(form):
    """J θ̈ = τ, rest-to-rest 0 → θf in T, min ∫τ²: θ = θf(3s² − 2s³), τ = J θf (6/T² − 12t/T³).

    The collocation polynomials contain the exact cubic and either torque form the linear
    torque (and Radau of degree 3 integrates τ² exactly), so the optimum is reproduced to
    round-off; 1e-6 is the brief's bound. The collocation form is re-simulated with its
    piecewise-quadratic torque polynomials (flexoc.solvers.ocp.torque_input)."""
    J, T, thf = 0.5, 2.0, 1.0
    robot = flexoc.load_robot({"name": "di", "joints": [{"rotor_inertia": J}],
                               "links": [{"rigid": True, "length": 1.0, "mass": 1e-12}]})
    traj, stats = solve_ocp(OCP(robot, horizon=T, intervals=20, final={"q1": thf}, rest_to_rest=True, effort=1.0,
                                torque_form=form))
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
    from flexoc.model.variants import rigid_model
    from flexoc.solvers.ocp import torque_input

    robot, pb, (traj, _) = slew
    rig = rigid_model(robot)
    rtraj, rstats = solve_ocp(OCP(rig, horizon=2.0, intervals=100, final={"q1": np.pi / 2}, rest_to_rest=True,
                                  effort=1.0))
    amplitudes = {}
    for name, src in (("optimal", traj), ("rigid", rtraj)):
        run = flexoc.simulate(robot, 4.0, torque=torque_input(src, until=4.0), q0=traj.q[0], v0=traj.v[0],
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
                            ({"guess": "inverse"}, "guess: inverse needs guess_task"),
                            ({"compare_inverse": {"extra": []}}, "compare_inverse needs a path"),
                            ({"path_stabilization": 5.0}, "needs torque_form: collocation"),
                            ({"compare_inverse": {}, "initial": {"q1_link": 0.1},
                              "path": [{"joint": {"joint": 1, "value": 0.0}}]}, "remove initial"),
                            ({"torque_form": "cubic"}, "torque_form")]:
        with pytest.raises(flexoc.ConfigError, match=message):
            load_problem({**base, **change})


def test_minimum_time_move_saturates_the_torque_bound():
    """Bisection on T (the fallback of the free-time NLP): the shortest feasible rest-to-rest
    move under |τ| <= 3 N·m uses the whole torque range, and the trial just below it is
    infeasible."""
    from flexoc.solvers.ocp import minimum_time

    robot = flexoc.load_robot("configs/paper_single_link.yaml", overrides={"links.1.modes.bending_y": 1})
    pb = OCP(robot, horizon=3.0, intervals=60, degree=4, final={"q1_link": np.pi / 2, "q1_motor": np.pi / 2},
             rest_to_rest=True, effort=1.0, torque_bounds=(-3.0, 3.0), solver_options={"max_iter": 150})
    traj, stats, trials = minimum_time(pb, 1.5, 3.0, method="bisection", rel_tol=0.05)
    T = stats.horizon
    assert stats.verified and 2.0 < T < 2.2
    assert np.max(np.abs(traj.tau)) > 0.999 * 3.0
    below = [t for t, ok, _ in trials if not ok and t < T]
    assert below and max(below) > 0.95 * T          # infeasible within 5 % under T
    assert all(ok for t, ok, _ in trials if t >= T)


def test_torque_scale_does_not_change_the_solution(slew):
    """IPOPT sees τ / scale and the equations of motion divided by it: a conditioning
    choice only — the optimum is the same (to IPOPT's tolerance, 1e-9 relative here)."""
    _, pb, (traj, stats) = slew
    from dataclasses import replace

    again, s2 = solve_ocp(replace(pb, torque_scale=100.0))
    assert s2.success and s2.verified
    assert s2.cost == pytest.approx(stats.cost, rel=1e-8)
    assert np.max(np.abs(again.tau - traj.tau)) < 1e-6 * np.max(np.abs(traj.tau))


def _flexible_joint_link():
    return flexoc.load_robot({"name": "fj", "gravity": [0.0, 0.0, 0.0],
                              "joints": [{"type": "flexible", "stiffness": 50.0, "rotor_inertia": 0.02}],
                              "links": [{"rigid": True, "length": 1.0, "mass_per_length": 1.0}]})


SEPTIC = "(pi/2)*(0 if t < 0 else (1 if t > 2 else (t/2)**4*(35 - 84*(t/2) + 70*(t/2)**2 - 20*(t/2)**3)))"


def test_path_of_relative_degree_four_matches_the_dae_inverse():
    """A flexible joint driving a rigid link along a prescribed link angle: one torque,
    one constraint of relative degree 4, so the motion and torque are unique and the DAE
    inverse (flexoc.solvers.inverse, an independent method: IDAS on the index-reduced DAE) gives
    them. The OCP with the path in index-reduced form at the collocation points reproduces
    them: motor and link angles to 1e-6 rad (measured 1.7e-8 at 50 intervals), the torque
    at the collocation points to 1e-3 of its peak (measured 1.7e-4: the torque is the fourth
    derivative of the link angle, which the degree-3 state polynomials resolve less
    accurately than the angles); and the IDAS re-simulation verifies it."""
    from flexoc.solvers.inverse import inverse_dynamics
    from flexoc.solvers.ocp import torque_input
    from flexoc.solvers.tasks import JointLaw

    robot = _flexible_joint_link()
    law = JointLaw(joint=1, value=SEPTIC)
    dae = inverse_dynamics(robot, law, t_final=2.0, dt_out=0.04)
    pb = OCP(robot, horizon=2.0, intervals=50, degree=3, initial={c: dae.q[0, j] for j, c in
                                                                  enumerate(robot.coordinates)},
             path=[law], effort=1.0, torque_form="collocation", path_stabilization=5.0)
    traj, stats = solve_ocp(pb)
    assert stats.success and stats.verified
    assert np.max(np.abs(traj.q - dae.q)) < 1e-6
    tau = torque_input(traj)[0]
    tc = (traj.t[:-1, None] + np.asarray(traj.meta["torque_collocation"]["tau"][1:])[None, :] * 0.04).ravel()
    ref = inverse_dynamics(robot, law, t_final=2.0, t_eval=np.r_[0.0, tc[tc < 2.0 - 1e-9]])
    err = np.abs(np.array([tau(t) for t in ref.t[1:]]) - ref.tau[1:, 0])
    assert np.max(err) < 1e-3 * np.max(np.abs(ref.tau))


def test_path_stabilization_needs_collocation_torques_and_a_consistent_start():
    from flexoc.solvers.tasks import JointLaw

    robot = _flexible_joint_link()
    law = JointLaw(joint=1, value=SEPTIC)
    with pytest.raises(flexoc.ModelError, match="torque_form='collocation'"):
        OCP(robot, horizon=2.0, path=[law], effort=1.0, path_stabilization=5.0)
    with pytest.raises(flexoc.ModelError, match="torque_form"):
        OCP(robot, horizon=2.0, effort=1.0, torque_form="cubic")
    with pytest.raises(flexoc.ModelError, match="torque_scale"):
        OCP(robot, horizon=2.0, effort=1.0, torque_scale=-1.0)
    # starting 0.1 rad off the path: refused with what to do
    with pytest.raises(flexoc.ModelError, match="not consistent with the path"):
        solve_ocp(OCP(robot, horizon=2.0, intervals=10, initial={"q1_link": 0.1, "q1_motor": 0.1}, path=[law],
                      effort=1.0, torque_form="collocation", path_stabilization=5.0))


def test_slew_problem_ends_with_less_than_1e_8_joule(tmp_path):
    """The issue's bound on the residual vibration energy (kinetic + elastic) at T of the
    re-simulated slew (problems/ocp_single_link_slew.yaml: 200 intervals of degree 4;
    measured 1.4e-9 J — degree 3 leaves 2.7e-7 J, from the 38 Hz mode): the optimiser's model
    ends at exactly zero, so this is the transcription's error seen by IDAS. The rigid
    model's torques leave about 1 J."""
    import json

    from flexoc.cli import main

    assert main(["run", "problems/ocp_single_link_slew.yaml", "--out", str(tmp_path), "--quiet"]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["ocp"]["verified"]
    assert s["optimal_torques"]["energy_at_T_J"] < 1e-8
    assert s["rigid_model_torques"]["energy_at_T_J"] > 0.1


def test_three_link_circle_by_minimum_effort_within_the_drives_limits(tmp_path):
    """problems/ocp_three_link_circle.yaml (the first quarter of the paper's circle, 5 s) with
    the drives' limits (|τ| ≤ 5 kN·m, motor speeds ≤ 1.5 rad/s, spring wind-up ≤ 3.5 rad —
    the DAE answer keeps within all of them; imposed 3 % inside): the minimum-effort motion
    stays on the circle to 1e-6 m (optimiser at the nodes, and the IDAS re-simulation of its
    torques), agrees with its re-simulation to 1e-4 rad / 1e-4 m, violates no limit in the
    re-simulation (4 samples per interval), and costs less than the fixed-heading DAE answer,
    which starts from the same state and is one of its feasible motions (measured 0.338 × its
    effort). Without limits the optimum (0.227 × the DAE effort) rang the rotors at up to
    38 rad/s; with them motor 1 runs at its speed limit. The problem does not end at rest, so
    no residual vibration is reported."""
    import json

    from flexoc.cli import main

    assert main(["run", "problems/ocp_three_link_circle.yaml", "--out", str(tmp_path), "--quiet"]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    o = s["ocp"]
    assert o["success"] and o["verified"]
    assert o["resimulation_error_rad"] < 1e-4 and o["resimulation_error_m"] < 1e-4
    assert o["path_error_nodes_max_m"] < 1e-6
    assert s["optimal_torques"]["path1_error_max"] < 1e-6
    assert o["effort_N2m2s"] < s["inverse_reference"]["effort_N2m2s"]
    assert s["inverse_reference"]["path_error_max_m"] < 1e-6 and s["inverse_reference"]["within_limits"]
    names = {u["name"] for u in o["limits"]}
    assert {"torque 1", "v_q1_motor upper", "spring deflection 1"} <= names
    assert "v_q1_motor lower" in o["active_limits"]
    assert not [u for u in o["limits"] if u["violated"]]
    speeds = [u for u in o["limits"] if u["name"].startswith("v_q") and "motor" in u["name"]]
    assert max(max(abs(u["peak_resimulated"]), abs(u["peak"])) for u in speeds) <= 1.5 * (1 + 1e-3)
    assert not [k for k in s["optimal_torques"] if k.startswith("residual") or k == "energy_at_T_J"]
    for figure in ("heading.png", "path_error.png", "drives.png"):
        assert (tmp_path / figure).exists()


def test_free_final_time_gives_the_bang_bang_time_of_the_double_integrator():
    """J θ̈ = τ, |τ| ≤ τ_max, rest to rest over θf in the least time: bang-bang, switching at
    T*/2, T* = 2 √(θf J / τ_max) = √2 s here. One NLP with a free final time finds it to
    0.1 % on 40 intervals (measured 1.4148 s: the grid cannot switch between the nodes, and the small
    effort weight 1e-4 that fixes the torques costs a little time)."""
    J = 0.5
    robot = flexoc.load_robot({"name": "di", "joints": [{"rotor_inertia": J}],
                               "links": [{"rigid": True, "length": 1.0, "mass": 1e-12}]})
    traj, stats = solve_ocp(OCP(robot, horizon=2.0, intervals=40, final={"q1": 1.0}, rest_to_rest=True,
                                free_time=True, time_bounds=(0.5, 3.0), time_weight=1.0, effort=1e-4,
                                torque_bounds=(-1.0, 1.0)))
    assert stats.verified
    assert stats.horizon == pytest.approx(2 * np.sqrt(J * 1.0 / 1.0), rel=1e-3)
    early, late = traj.t < 0.45 * stats.horizon, traj.t > 0.55 * stats.horizon
    assert np.all(traj.tau[early, 0] > 0.99) and np.all(traj.tau[late, 0] < -0.99)


def test_minimum_time_by_one_free_time_nlp_matches_the_bisection_bracket():
    """problems/ocp_time_optimal.yaml (the slew under |τ| ≤ 3 N·m, 2 bending modes) by the
    free-time NLP: verified, the torque saturates, and T is within 1 % of the shortest move:
    the fixed-horizon problem 1 % below it is infeasible (IPOPT proves it). (The bisection
    brackets the optimum between 2.0859 s, infeasible, and 2.0938 s; the NLP gives 2.0868 s.)"""
    from dataclasses import replace

    from flexoc.config.problem import load_problem
    from flexoc.solvers.ocp import minimum_time

    problem = load_problem("problems/ocp_time_optimal.yaml")
    pb = OCP(flexoc.Robot(problem.robot_spec), **problem.options)
    traj, stats, trials = minimum_time(pb, *problem.options["time_bounds"], method="nlp")
    assert stats.verified and [how for _, _, how in trials][-1] == "free"
    T = stats.horizon
    assert 2.0 < T < 2.2
    assert np.max(np.abs(traj.tau)) > 0.999 * 3.0
    _, below = solve_ocp(replace(pb, horizon=0.99 * T), guess=traj)
    assert below.return_status == "Infeasible_Problem_Detected"
