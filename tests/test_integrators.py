"""The simulator's shape: back-end contract and registry, options shared by the API and
problem files, what is built once and kept."""

import gc
import os
import weakref

import casadi as ca
import numpy as np
import pytest

import flexoc
from flexoc.config.problem import load_problem
from flexoc.model import codegen
from flexoc.solvers.integration import integrate, time_grid
from flexoc.solvers.integrators import INTEGRATORS, DynamicSystem, IntegrationFailure, Integrator, integrator_class
from flexoc.solvers.simulate import cache_info, simulate
from flexoc.solvers.simulator_options import SimulatorOptions

PAPER = "configs/paper_single_link.yaml"
PULSE = {"expression": "sin(pi*t)", "from": 0, "to": 2}
RIGID = {"name": "rigid", "joints": [{"gear_ratio": 10, "rotor_inertia": 7e-3}],
         "links": [{"rigid": True, "length": 1.8, "mass_per_length": 0.6915}]}
J_RIGID = 0.7 + 0.6915 * 1.8**3 / 3           # n² J_r + ρA L³/3, kg·m²


def rigid_angle(t):
    """J θ̈ = sin(πt) on [0, 2], 0 after, from rest: θ (rad)."""
    return np.where(t <= 2, (t / np.pi - np.sin(np.pi * t) / np.pi**2) / J_RIGID, 2 / (np.pi * J_RIGID))


class ClassicalRK4(Integrator):
    """A back-end written against the contract alone: fixed-step RK4 on the explicit form,
    the step h = max_step, four stages per step."""

    name = "rk4"
    form = "ode"
    description = "classical Runge-Kutta, fixed step"

    def __init__(self, system, grid, **kw):
        super().__init__(system, grid, **kw)
        s = system
        f = ca.Function("f", [s.t, s.x, s.p], [s.explicit])
        t, x, p, h = ca.MX.sym("t"), ca.MX.sym("x", s.nx), ca.MX.sym("p", s.p.numel()), ca.MX.sym("h")
        k1 = f(t, x, p)
        k2 = f(t + h / 2, x + h / 2 * k1, p)
        k3 = f(t + h / 2, x + h / 2 * k2, p)
        k4 = f(t + h, x + h * k3, p)
        self.step = ca.Function("rk4", [t, x, p, h], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])

    def _run(self, x0, z0, p):
        xs, x, steps = [], x0, 0
        for a, b in zip(self.grid[:-1], self.grid[1:]):
            n = max(1, int(np.ceil((b - a) / self.max_step - 1e-9)))
            for k in range(n):
                x = np.array(self.step(a + k * (b - a) / n, x, p, (b - a) / n)).ravel()
            steps += n
            if not np.all(np.isfinite(x)):
                raise IntegrationFailure("non-finite state")
            xs.append(x)
        return np.array(xs).T, {"steps": steps, "residual_evals": 4 * steps}


def test_the_registry_takes_a_name_or_a_class_and_lists_the_names():
    assert list(INTEGRATORS)[:2] == ["idas", "cvodes"]
    assert integrator_class("IDAS") is INTEGRATORS["idas"]
    assert integrator_class(ClassicalRK4) is ClassicalRK4
    with pytest.raises(flexoc.ModelError, match="must be one of idas, cvodes.* or an Integrator subclass, got 'rk45'"):
        integrator_class("rk45")
    with pytest.raises(flexoc.ModelError, match="must be one of"):
        integrator_class(dict)


def test_a_back_end_written_to_the_contract_plugs_into_simulate():
    """RK4 at h = 1 ms on J θ̈ = sin(πt): global error ~ h⁴ θ⁽⁵⁾ T ≈ 1e-12 rad."""
    robot = flexoc.load_robot(RIGID)
    traj = simulate(robot, 4.0, torque=[PULSE], dt_out=0.05, integrator=ClassicalRK4, max_step=1e-3)
    assert traj.success and traj.stats["integrator"] == "rk4" and traj.stats["steps"] == 4000
    assert np.max(np.abs(traj.column("q1") - rigid_angle(traj.t))) < 1e-10


def test_an_ode_back_end_refuses_a_system_without_explicit_form():
    t, x, z, p = ca.SX.sym("t"), ca.SX.sym("x"), ca.SX.sym("z"), ca.SX.sym("t0")
    system = DynamicSystem(t, x, z, p, ode=z, alg=z - x, explicit=None, consistent_z=lambda *a: np.zeros(1))
    with pytest.raises(flexoc.ModelError, match="use integrator='idas'"):
        INTEGRATORS["cvodes"](system, np.linspace(0, 1, 3), rtol=1e-8, atol=1e-10)
    # the DAE x' = z, 0 = z − x is x = e^t
    res = integrate(system, "idas", [1.0], time_grid(1.0, dt_out=0.25), np.zeros(0), rtol=1e-10, atol=1e-12)
    assert res.success and np.allclose(res.x[0], np.exp(res.t), rtol=1e-8)


def test_options_are_one_frozen_object_with_checked_fields():
    opts = SimulatorOptions(rtol=1e-6)
    with pytest.raises(AttributeError):
        opts.rtol = 1e-3
    assert SimulatorOptions.build(opts, integrator="CVODES") == SimulatorOptions(rtol=1e-6, integrator="cvodes")
    with pytest.raises(flexoc.ModelError, match=r"unknown simulator option\(s\) 'rtoll' \(did you mean 'rtol'\?\)"):
        SimulatorOptions.build(rtoll=1e-6)
    for key, bad in (("rtol", -1.0), ("atol", float("nan")), ("max_step", 0.0), ("compiled", 1),
                     ("max_num_steps", 2.5), ("integrator", "euler")):
        with pytest.raises(flexoc.ModelError, match=f"`{key}` must be"):
            SimulatorOptions(**{key: bad})
    robot = flexoc.load_robot(RIGID)
    with pytest.raises(flexoc.ModelError, match="did you mean 'max_step'"):
        simulate(robot, 1.0, max_stp=0.1)


def test_problem_files_build_the_same_options_object():
    base = {"kind": "simulate", "name": "x", "robot": PAPER, "t_final": 1.0}
    problem = load_problem({**base, "solver": {"integrator": "CVODES", "rtol": 1e-6}})
    assert problem.solver == SimulatorOptions(integrator="cvodes", rtol=1e-6)
    assert load_problem(base).solver == SimulatorOptions()          # one list of defaults
    for solver, message in (({"integrator": "euler"},
                             "solver.integrator: found 'euler'; expected one of auto, idas, cvodes"),
                            ({"rtoll": 1e-6}, "solver.rtoll: unknown key 'rtoll'; did you mean 'rtol'?"),
                            ({"atol": 0}, "solver.atol: found 0.0; expected a positive number")):
        with pytest.raises(flexoc.ConfigError) as err:
            load_problem({**base, "solver": solver})
        assert message in str(err.value)


def test_a_second_call_builds_nothing_and_the_caches_go_with_the_robot():
    robot = flexoc.load_robot(PAPER)
    a = simulate(robot, 0.5, torque=[PULSE])
    info = cache_info(robot)
    b = simulate(robot, 0.5, torque=[PULSE])
    assert cache_info(robot) == info == {"robots": 1, "setups": 1, "backends": 1, "kernels": info["kernels"]}
    assert np.array_equal(a.q, b.q)
    simulate(robot, 0.5, torque=[PULSE], rtol=1e-6)          # new tolerances: a new back-end, same set-up
    assert cache_info(robot)["setups"] == 1 and cache_info(robot)["backends"] == 2
    alive = weakref.ref(robot)
    del robot, a, b
    gc.collect()
    assert alive() is None                # the caches hold no strong reference to the robot


def test_progress_restarts_only_for_long_runs():
    """A short run goes in one call after its timed first piece; pieces agree with one call."""
    robot = flexoc.load_robot(PAPER)
    one = simulate(robot, 2.0, torque=[PULSE])
    bar = simulate(robot, 2.0, torque=[PULSE], progress=True)
    assert one.stats["runs"] == 1 and bar.stats["runs"] == 2
    assert np.max(np.abs(one.q - bar.q)) < 1e-6


# ------------------------------------------------------------------ the DOP853 back-end
needs_cc = pytest.mark.skipif(codegen.find_c_compiler() is None, reason="no C compiler")


@needs_cc
def test_dop853_integrates_the_rigid_link_to_its_tolerance():
    """J θ̈ = sin(πt): global error tracks rtol (measured 2e-11 rad at rtol 1e-10); work is
    bounded by the 8th order: far fewer steps than the 1 ms RK4 above."""
    robot = flexoc.load_robot(RIGID)
    for rtol, bound in ((1e-6, 1e-6), (1e-10, 1e-9)):
        traj = simulate(robot, 4.0, torque=[PULSE], dt_out=0.05, integrator="dop853", rtol=rtol, atol=rtol * 1e-2)
        assert traj.success and traj.stats["integrator"] == "dop853"
        assert np.max(np.abs(traj.column("q1") - rigid_angle(traj.t))) < bound
        assert traj.stats["residual_evals"] >= 12 * traj.stats["steps"]        # 12 new stages per step
    assert traj.stats["steps"] < 1000


@needs_cc
def test_dop853_agrees_with_idas_on_the_flexible_link_in_fewer_steps():
    """The paper's link, 4 s: DOP853 at rtol 1e-8/atol 1e-10 within 1e-8 m and rad of a
    tight IDAS reference (its own error is ~4e-10, the reference's ~1e-11), with < 1/3 of
    the steps IDAS takes at the same tolerances (the problem is not stiff: 63 Hz at most)."""
    robot = flexoc.load_robot(PAPER)
    ref = simulate(robot, 4.0, torque=[PULSE], integrator="idas", rtol=1e-12, atol=1e-14)
    bdf = simulate(robot, 4.0, torque=[PULSE], integrator="idas", rtol=1e-8, atol=1e-10)
    rk = simulate(robot, 4.0, torque=[PULSE], integrator="dop853", rtol=1e-8, atol=1e-10)
    assert rk.success
    assert np.max(np.abs(rk.column("tip1_y") - ref.column("tip1_y"))) < 1e-8
    assert np.max(np.abs(rk.q - ref.q)) < 1e-8
    assert rk.stats["steps"] < bdf.stats["steps"] / 3


@needs_cc
def test_dop853_keeps_the_energy_of_a_free_undamped_link():
    """From a deformed start, free and undamped: K + V constant to 1e-8 relative over 10 s
    at rtol 1e-10 (BDF needs rtol 3e-11 for 1e-6, see test_simulate)."""
    robot = flexoc.load_robot(PAPER)
    q0 = robot.q0()
    q0[robot.coordinates.index("d1_1")] = 0.1
    q0[robot.coordinates.index("d1_2")] = -0.01
    q0[robot.coordinates.index("q1_motor")] = 0.05
    traj = simulate(robot, 10.0, q0=q0, integrator="dop853", rtol=1e-10, atol=1e-12)
    E = traj.energy["total"]
    assert traj.success and np.max(np.abs(E - E[0])) < 1e-8 * E[0]


@needs_cc
def test_dop853_prescribed_motion_and_failures():
    rigid = flexoc.load_robot(RIGID)
    traj = simulate(rigid, 1.0, prescribed={1: "0.3*t**2"}, dt_out=0.1, integrator="dop853")
    assert np.allclose(traj.column("tau_1"), 0.6 * J_RIGID, rtol=1e-12)
    robot = flexoc.load_robot(PAPER)
    bad = simulate(robot, 2.0, torque=["log(1 - t)"], integrator="dop853")
    assert not bad.success and "DOP853 failed between t = " in bad.message and "Try:" in bad.message
    assert 0.5 < bad.t[-1] < 1.0 + 1e-9
    with pytest.raises(flexoc.ModelError, match="integrator='idas'"):
        simulate(robot, 0.1, torque=lambda t: [0.0], integrator="dop853")


def test_a_cached_set_up_follows_its_inputs(tmp_path):
    """Set-ups are reused by the value of their inputs: a changed array or a rewritten
    table file is a new set-up, never the old graph."""
    robot = flexoc.load_robot(RIGID)
    times = np.linspace(0, 1, 2001)
    a = simulate(robot, 1.0, torque=[{"times": times, "values": np.zeros_like(times)}], dt_out=0.5)
    values = np.zeros_like(times)
    values[500:1500] = 1.0                    # the middle changed: numpy's summary of the array is the same
    b = simulate(robot, 1.0, torque=[{"times": times, "values": values}], dt_out=0.5)
    assert a.q[-1, 0] == 0.0 and b.q[-1, 0] > 0.0
    table = tmp_path / "tau.csv"
    table.write_text("t,tau\n0,0\n1,0\n")
    c = simulate(robot, 1.0, torque=[{"table": str(table), "column": "tau"}], dt_out=0.5)
    table.write_text("t,tau\n0,1\n1,1\n")
    os.utime(table, ns=(table.stat().st_mtime_ns + 10**9,) * 2)
    d = simulate(robot, 1.0, torque=[{"table": str(table), "column": "tau"}], dt_out=0.5)
    assert c.q[-1, 0] == 0.0 and d.q[-1, 0] == pytest.approx(0.5 / J_RIGID, rel=1e-6)


# ------------------------------------------------------------------ integrator="auto"
@needs_cc
def test_auto_runs_dop853_on_the_paper_link_within_the_accuracy_target():
    """The default call on the shipped single link, 10 s (the README's case): DOP853 at its
    own default tolerances (rtol 1e-7, atol 1e-8), with the tip deflection within 7.5e-8 m
    and the angles within 5e-8 rad of IDAS at rtol 1e-12 — the target of the tolerance study
    that chose those defaults (measured 2.4e-8 m and 1.3e-8 rad)."""
    robot = flexoc.load_robot(PAPER)
    ref = simulate(robot, 10.0, torque=[PULSE], integrator="idas", rtol=1e-12, atol=1e-14)
    traj = simulate(robot, 10.0, torque=[PULSE])
    assert traj.stats["integrator"] == "dop853" and traj.stats["integrator_choice"] == "DOP853"
    assert (traj.stats["rtol"], traj.stats["atol"]) == (1e-7, 1e-8)
    assert np.max(np.abs(traj.column("tip1_y") - ref.column("tip1_y"))) <= 7.5e-8
    assert np.max(np.abs(traj.q[:, :2] - ref.q[:, :2])) <= 5e-8
    idas = simulate(robot, 10.0, torque=[PULSE], integrator="idas")
    assert (idas.stats["rtol"], idas.stats["atol"]) == (1e-8, 1e-10)        # IDAS's own defaults


@needs_cc
def test_auto_hands_a_stiff_model_to_idas(capsys):
    """A stiff damped joint (k = 2e5 N·m/rad, c = 500 N·m·s/rad) holds DOP853's step at its
    stability limit, 25 µs, from the start (over 10 s it takes 9.4 s where IDAS takes 0.044 s): "auto"
    gives the run to IDAS, which integrates it from the start exactly as when asked for, and
    remembers it for the next call; DOP853 asked for by name goes on and says IDAS is likely
    faster."""
    robot = flexoc.load_robot(PAPER, overrides={"joints.1.stiffness": 2e5, "joints.1.damping": 500.0})
    auto = simulate(robot, 0.5, torque=[PULSE])
    assert auto.success and auto.stats["integrator"] == "idas"
    assert auto.stats["integrator_choice"].startswith("IDAS: DOP853 found the model stiff at t = ")
    assert auto.stats["discarded_time"] > 0          # what the DOP853 attempt cost is counted
    idas = simulate(robot, 0.5, torque=[PULSE], integrator="idas")
    assert np.array_equal(auto.q, idas.q)
    again = simulate(robot, 0.5, torque=[PULSE])       # the verdict is kept: straight to IDAS
    assert again.stats["integrator_choice"].endswith("(an earlier call)") and again.stats["discarded_time"] == 0
    assert np.array_equal(again.q, idas.q)
    rk = simulate(robot, 0.5, torque=[PULSE], integrator="dop853")
    assert rk.success and "looks stiff from t = " in capsys.readouterr().err
    assert np.max(np.abs(rk.q - idas.q)) < 1e-6
    # an undamped axial mode (~2 kHz) holds DOP853 at 1-ms steps, where it is still 3.4x
    # faster than IDAS (which must resolve the excited mode): not handed over
    axial = flexoc.load_robot(PAPER, overrides={"links.1.modes.axial": 1})
    assert simulate(axial, 0.5, torque=[PULSE]).stats["integrator"] == "dop853"


def test_auto_keeps_idas_where_dop853_would_not_pay():
    """No compiled code, a sampled or Python torque (DOP853 compiles the inputs into its
    library: a new one for every trajectory), or a large robot (measured slower): IDAS."""
    from flexoc.solvers.simulate import AUTO_EXPLICIT_MAX_NQ, _auto_choice

    robot = flexoc.load_robot(PAPER)
    auto = SimulatorOptions()
    assert _auto_choice(robot, auto, [PULSE], None)[1] == ("DOP853" if codegen.find_c_compiler() else
                                                          "IDAS: no compiled code")
    assert _auto_choice(robot, SimulatorOptions(compiled=False), [PULSE], None)[1] == "IDAS: no compiled code"
    sampled = flexoc.Trajectory.at_rest(robot, 3)
    inline = [{"times": [0.0, 1.0], "values": [0.0, 1.0]}]
    for torque, feedback in ((lambda t: [0.0], None), (sampled, None), (None, {"reference": sampled}), (inline, None),
                             ({1: {"piecewise": [{"until": 1.0, "value": lambda t: t}, {"value": 0.0}]}}, None)):
        cls, why = _auto_choice(robot, auto, torque, feedback)
        assert cls is INTEGRATORS["idas"] and (why.startswith("IDAS: a sampled") or why.endswith("compiled code"))

    class Large:
        nq = AUTO_EXPLICIT_MAX_NQ + 1
    if codegen.find_c_compiler():
        assert _auto_choice(Large(), auto, [PULSE], None)[1].startswith(f"IDAS: {Large.nq} coordinates")


@needs_cc
def test_dop853_restarts_in_pieces_as_one_call():
    """A progress bar splits a run into pieces, each restarted on its own relative grid: a
    40-s forced run in 20 pieces agrees with one call (a step landing within round-off of an
    output once shrank the step to nothing: "step size fell below round-off" at t = 12.7 s)."""
    from flexoc.solvers import integration

    robot = flexoc.load_robot(PAPER, overrides={"links.1.modes.bending_y": 4})
    one = simulate(robot, 40.0, torque={1: "sin(3*t)"}, integrator="dop853")
    saved = integration.PROGRESS_MIN_WALL
    integration.PROGRESS_MIN_WALL = 0.0
    try:
        pieces = simulate(robot, 40.0, torque={1: "sin(3*t)"}, integrator="dop853", progress=True)
    finally:
        integration.PROGRESS_MIN_WALL = saved
    assert one.success and pieces.success and pieces.stats["runs"] > 10
    assert np.max(np.abs(pieces.q - one.q)) < 1e-7
