"""Parameter sweeps: the same numbers serially, on Dask and after a kill; failures recorded;
bad specs reported; the metrics against closed forms.

The physics check runs a stiffness × damping sweep of a flexible joint driving a rigid link,
whose joint deflection e = q_motor − q_link obeys the linear two-inertia equation

    ë + c (1/B + 1/J) ė + k (1/B + 1/J) e = τ(t) / B,    B = n² J_r,  J = m L² / 3,

solved here independently of flexoc, by scipy's DOP853 at tolerance 1e-12.
"""

from __future__ import annotations

import csv
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import flexoc
from flexoc.config.sweep import SweepIn
from flexoc.errors import ConfigError
from flexoc.results.metrics import settling_time
from flexoc.runners.sweeps import STATUSES, load_sweep, read_table, run_sweep

ROOT = Path(__file__).resolve().parents[1]
SINGLE_LINK = ROOT / "configs" / "paper_single_link.yaml"
K, N_GEAR, JR, M, L = 80.0, 10.0, 7.0e-3, 1.2, 0.9


def problem_file(tmp_path, sweep, *, t_final=1.0, robot=SINGLE_LINK, torque="sin(pi*t)", name="tiny_sweep",
                 rtol=1e-8):
    """A simulation problem with a sweep section, written to tmp_path."""
    data = {"kind": "simulate", "name": name, "robot": str(robot), "t_final": t_final, "dt_out": 0.01,
            "solver": {"rtol": rtol, "atol": rtol * 1e-2}, "torque": {1: {"expression": torque, "from": 0, "to": 2}},
            "sweep": sweep}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


GRID = {"values": {"joints.1.stiffness": {"log": [20, 200], "num": 2}, "joints.1.damping": {"lin": [0, 1], "num": 2}},
        "metrics": ["peak_joint_deflection", "peak_tip_deflection", {"metric": "final", "signal": "q1_link"}],
        "batch": 1}
METRICS = ["peak_joint1_deflection", "peak_tip1_deflection", "final_q1_link"]


def metric_array(table, names=METRICS):
    return np.column_stack([np.asarray(table[n], dtype=float) for n in names])


# ------------------------------------------------------------------ execution
def test_dask_gives_the_serial_numbers(tmp_path):
    plan = load_sweep(problem_file(tmp_path, GRID))
    assert plan.parametric == ("joints.1.stiffness", "joints.1.damping")
    serial = run_sweep(plan, None, workers=1, progress=False, log=lambda *a: None)
    dask = run_sweep(plan, tmp_path / "dask", workers=2, progress=False, log=lambda *a: None)
    assert serial.counts["ok"] == dask.counts["ok"] == 4
    assert np.abs(metric_array(serial.table) - metric_array(dask.table)).max() <= 1e-12
    # the cases come in the grid's order: first path slowest
    assert list(dask.table["joints.1.stiffness"]) == [20.0, 20.0, 200.0, 200.0]
    assert list(dask.table["joints.1.damping"]) == [0.0, 1.0, 0.0, 1.0]


def test_an_existing_dask_cluster_gives_the_same_numbers(tmp_path):
    from dask.distributed import LocalCluster

    plan = load_sweep(problem_file(tmp_path, GRID))
    serial = run_sweep(plan, None, workers=1, progress=False, log=lambda *a: None)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = run_sweep(plan, None, scheduler=cluster.scheduler_address, progress=False, log=lambda *a: None)
    assert np.abs(metric_array(serial.table) - metric_array(remote.table)).max() <= 1e-12


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path, monkeypatch):
    import flexoc.runners.sweeps

    monkeypatch.setattr(flexoc.runners.sweeps, "SCHEDULER_TIMEOUT", "1s")
    plan = load_sweep(problem_file(tmp_path, GRID))
    with pytest.raises(ConfigError, match="cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'"):
        run_sweep(plan, None, scheduler="tcp://127.0.0.1:9", progress=False, log=lambda *a: None)
    with pytest.raises(ConfigError, match="either workers .* or scheduler"):
        run_sweep(plan, None, workers=2, scheduler="tcp://127.0.0.1:9", progress=False, log=lambda *a: None)


def test_structural_values_build_one_model_each_and_parameters_share_it(tmp_path):
    import flexoc.runners.sweeps

    sweep = {"values": {"links.1.modes.bending_y": [1, 2], "joints.1.stiffness": [20.0, 50.0, 80.0]},
             "metrics": ["peak_tip_deflection"]}
    plan = load_sweep(problem_file(tmp_path, sweep))
    assert plan.parametric == ("joints.1.stiffness",)
    flexoc.runners.sweeps._WORKERS.clear()
    table = run_sweep(plan, None, workers=1, progress=False, log=lambda *a: None).table
    (worker,) = flexoc.runners.sweeps._WORKERS.values()
    assert len(worker._models) == 2                    # one per mode count, 3 stiffnesses each
    for i in (1, 5):
        values = {"links.1.modes.bending_y": int(table["links.1.modes.bending_y"][i]),
                  "joints.1.stiffness": table["joints.1.stiffness"][i]}
        robot = flexoc.load_robot(SINGLE_LINK, overrides=values)
        traj = flexoc.simulate(robot, 1.0, torque={1: {"expression": "sin(pi*t)", "from": 0, "to": 2}})
        peak = np.linalg.norm(traj.tip_deflection(1)[:, 1:], axis=1).max()
        assert table["peak_tip1_deflection"][i] == pytest.approx(peak, rel=1e-6)


def test_one_parametric_graph_gives_the_numbers_of_a_model_built_per_case(tmp_path):
    """p only changes values in one graph: a robot built with the values as constants and
    simulated directly agrees to the integrator's tolerance."""
    plan = load_sweep(problem_file(tmp_path, GRID))
    table = run_sweep(plan, None, workers=1, progress=False, log=lambda *a: None).table
    for i in range(4):
        k, c = table["joints.1.stiffness"][i], table["joints.1.damping"][i]
        robot = flexoc.load_robot(SINGLE_LINK, overrides={"joints.1.stiffness": k, "joints.1.damping": c})
        traj = flexoc.simulate(robot, 1.0, torque={1: {"expression": "sin(pi*t)", "from": 0, "to": 2}})
        peak = np.abs(traj.joint_deflection(1)).max()
        # rtol 1e-8 per step, accumulated over ~10^3 steps
        assert table["peak_joint1_deflection"][i] == pytest.approx(peak, rel=1e-6)


def test_two_inertia_deflection_matches_the_closed_form_equation(tmp_path):
    from scipy.integrate import solve_ivp

    robot = tmp_path / "two_inertia.yaml"
    robot.write_text(yaml.safe_dump({
        "name": "two_inertia", "gravity": [0, 0, -9.81],
        "joints": [{"type": "flexible", "axis": [0, 0, 1], "stiffness": K, "gear_ratio": N_GEAR,
                    "rotor_inertia": JR}],
        "links": [{"rigid": True, "length": L, "mass_per_length": M / L}]}))
    sweep = {"values": {"joints.1.stiffness": [20.0, 80.0, 400.0], "joints.1.damping": [0.0, 0.5]},
             "metrics": [{"metric": "peak_joint_deflection", "name": "peak"},
                         {"metric": "final", "signal": "joint1_deflection", "name": "final"}]}
    table = flexoc.sweep(problem_file(tmp_path, sweep, t_final=3.0, robot=robot, rtol=1e-10), workers=1,
                         progress=False)
    B, J = N_GEAR**2 * JR, M * L**2 / 3
    grid = np.linspace(0, 3.0, 301)
    for i in range(len(table["peak"])):
        k, c = table["joints.1.stiffness"][i], table["joints.1.damping"][i]
        s = 1 / B + 1 / J

        def rhs(t, y, k=k, c=c, s=s):
            tau = math.sin(math.pi * t) if t <= 2 else 0.0
            return [y[1], tau / B - k * s * y[0] - c * s * y[1]]

        ref = solve_ivp(rhs, (0, 3.0), [0.0, 0.0], t_eval=grid, method="DOP853", rtol=1e-12, atol=1e-14,
                        max_step=0.01)
        peak = np.abs(ref.y[0]).max()
        # BDF's global error at rtol 1e-10 over the 20 cycles of the stiffest case: 1.4e-6
        # of the amplitude (5e-5 at rtol 1e-8, so it is the integrator's, not the model's);
        # the final value is judged against the amplitude, as it may sit near a zero crossing
        assert table["peak"][i] == pytest.approx(peak, rel=1e-5)
        assert table["final"][i] == pytest.approx(ref.y[0][-1], abs=1e-5 * peak)


# ------------------------------------------------------------------ kill and resume
def start_sweep_until(tmp_path, n_cases, workers, rows=4):
    """A CLI sweep of n_cases 1-s cases in a subprocess, returned once ``rows`` are in its table."""
    sweep = {"values": {"joints.1.stiffness": {"log": [20, 200], "num": n_cases}},
             "metrics": ["peak_joint_deflection"], "batch": 1, "plots": False}
    path = problem_file(tmp_path, sweep, t_final=1.0)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "flexoc.cli", "sweep", str(path), "--workers", str(workers),
                             "--out", str(out), "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=ROOT, start_new_session=True)
    table = out / "sweep.csv"
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and not (table.exists() and len(table.read_text().splitlines()) >= 1 + rows):
        assert proc.poll() is None, proc.stderr.read().decode()
        time.sleep(0.01)
    return proc, path, out, table


def test_a_killed_sweep_resumes_without_losing_or_repeating_cases(tmp_path):
    proc, path, out, table = start_sweep_until(tmp_path, 30, workers=1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    # the table is whole: a header and complete rows of finished cases
    with open(table, newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    assert 4 <= len(body) < 30, "the sweep was not interrupted part-way"
    assert all(len(r) == len(header) and r[header.index("status")] in STATUSES for r in body)
    _, before = read_table(table)

    plan = load_sweep(path)
    resumed = run_sweep(plan, out, workers=1, progress=False, log=lambda *a: None)
    assert resumed.ran == 30 - len(before)
    _, after = read_table(table)
    assert sorted(after) == list(range(1, 31))
    for case, row in before.items():              # finished cases were kept, not run again
        assert after[case] == row
    fresh = run_sweep(plan, None, workers=1, progress=False, log=lambda *a: None).table
    assert np.array_equal(np.asarray(resumed.table["peak_joint1_deflection"], float),
                          np.asarray(fresh["peak_joint1_deflection"], float))
    # a third run has nothing left to do
    assert run_sweep(plan, out, workers=1, progress=False, log=lambda *a: None).ran == 0


def test_ctrl_c_stops_a_dask_sweep_cleanly_and_it_resumes(tmp_path):
    proc, path, out, table = start_sweep_until(tmp_path, 40, workers=2)
    proc.send_signal(signal.SIGINT)              # as Ctrl-C does, to the CLI process
    text = b"".join(proc.communicate(timeout=120)).decode()
    assert proc.returncode == 130, text
    assert "run the same command again to resume" in text
    assert sum("interrupted" in line for line in text.splitlines()) == 1          # said once
    _, before = read_table(table)
    assert 4 <= len(before) < 40
    assert yaml.safe_load((out / "sweep.json").read_text())["state"] == "interrupted"
    resumed = run_sweep(load_sweep(path), out, workers=1, progress=False, log=lambda *a: None)
    assert resumed.ran == 40 - len(before) and resumed.counts["ok"] == 40


def test_resuming_a_table_of_another_sweep_is_refused(tmp_path):
    out = tmp_path / "out"
    run_sweep(load_sweep(problem_file(tmp_path, GRID)), out, workers=1, progress=False, log=lambda *a: None)
    changed = {**GRID, "values": {"joints.1.stiffness": [30.0, 40.0]}}
    with pytest.raises(ConfigError, match="different sweep.*--fresh"):
        run_sweep(load_sweep(problem_file(tmp_path, changed)), out, workers=1, progress=False, log=lambda *a: None)
    fresh = run_sweep(load_sweep(problem_file(tmp_path, changed)), out, workers=1, resume=False, progress=False,
                      log=lambda *a: None)
    assert fresh.ran == 2
    # the batch size does not change the cases' numbers: resuming with another is fine
    rebatched = run_sweep(load_sweep(problem_file(tmp_path, {**changed, "batch": 5})), out, workers=1,
                          progress=False, log=lambda *a: None)
    assert rebatched.ran == 0


# ------------------------------------------------------------------ failures
def test_failed_and_invalid_cases_are_recorded_and_the_sweep_goes_on(tmp_path):
    # the second torque jumps to 1e15 N·m after 0.5 s: the integrator fails there; the others are fine
    # (a torque that is not finite, such as sqrt(0.5 - t), is refused when the sweep is read)
    sweep = {"method": "list", "cases": [{"torque.1.expression": "sin(pi*t)"},
                                         {"torque.1.expression": "1e15 if t > 0.5 else 0"},
                                         {"torque.1.expression": "cos(pi*t)"}],
             "metrics": ["peak_joint_deflection"]}
    table = flexoc.sweep(problem_file(tmp_path, sweep), workers=1, progress=False)
    assert list(table["status"]) == ["ok", "failed", "ok"]
    assert "failed between t = 0.5 s" in table["message"][1]
    assert math.isnan(table["peak_joint1_deflection"][1])
    assert table["peak_joint1_deflection"][2] > 0

    # normal samples of the stiffness may be negative: those cases are invalid, with the reason
    sweep = {"method": "random", "samples": 6, "seed": 3, "values": {"joints.1.stiffness": {"normal": [10, 40]}},
             "metrics": ["peak_joint_deflection"]}
    table = flexoc.sweep(problem_file(tmp_path, sweep), workers=1, progress=False)
    k = np.asarray(table["joints.1.stiffness"], float)
    assert (k < 0).any() and (k > 0).any()
    for ki, status, msg in zip(k, table["status"], table["message"]):
        assert status == ("ok" if ki > 0 else "invalid")
        if ki < 0:
            assert "joints.1.stiffness: found" in msg and "expected a number > 0" in msg


# ------------------------------------------------------------------ sampling
def test_random_and_latin_hypercube_samples_are_reproducible_and_stratified(tmp_path):
    values = {"joints.1.stiffness": {"loguniform": [10, 1000]}, "joints.1.damping": {"uniform": [0, 5]}}
    lhs = SweepIn(method="lhs", samples=20, seed=7, values=values)
    a, b = lhs.expand(7), lhs.expand(7)
    assert a == b and a != lhs.expand(8)
    # Latin hypercube: exactly one sample in each of the 20 equal-probability strata per path
    u_k = (np.log([c["joints.1.stiffness"] for c in a]) - np.log(10)) / (np.log(1000) - np.log(10))
    u_c = np.array([c["joints.1.damping"] for c in a]) / 5
    for u in (u_k, u_c):
        assert sorted(np.floor(u * 20).astype(int)) == list(range(20))
    # without a seed one is drawn and recorded; resuming uses it again
    path = problem_file(tmp_path, {"method": "random", "samples": 3, "values": values, "metrics": []})
    plan = load_sweep(path)
    assert plan.auto_seed and isinstance(plan.seed, int)
    out = tmp_path / "out"
    run_sweep(plan, out, workers=1, progress=False, log=lambda *a: None)
    again = load_sweep(path)                      # draws another seed ...
    result = run_sweep(again, out, workers=1, progress=False, log=lambda *a: None)
    assert result.ran == 0 and result.plan.seed == plan.seed      # ... but resumes with the recorded one


# ------------------------------------------------------------------ files
def test_table_sidecar_parquet_and_figures(tmp_path):
    pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    out = tmp_path / "out"
    result = run_sweep(load_sweep(problem_file(tmp_path, GRID)), out, workers=1, progress=False, log=lambda *a: None)
    side = yaml.safe_load((out / "sweep.json").read_text())
    assert side["state"] == "complete" and side["counts"]["ok"] == 4
    assert {"flexoc", "casadi", "numpy", "dask"} <= set(side["versions"])
    assert side["parametric"] == ["joints.1.stiffness", "joints.1.damping"]
    pa_table = pq.read_table(out / "sweep.parquet").to_pydict()
    assert pa_table["peak_joint1_deflection"] == list(result.table["peak_joint1_deflection"])
    for name in METRICS:                     # a heat map per metric of the 2-D grid
        assert (out / f"sweep_{name}.png").stat().st_size > 10_000


def test_per_case_trajectories_are_written_on_request(tmp_path):
    out = tmp_path / "out"
    hold = {"line": {"start": [1.8, 0.0], "end": [1.8, 0.0], "duration": 1.0}}     # stay at the tip's rest point
    metrics = ["peak_joint_deflection", {"metric": "path_error", "task": hold}]
    plan = load_sweep(problem_file(tmp_path, {**GRID, "metrics": metrics, "trajectories": True, "plots": False}))
    table = run_sweep(plan, out, workers=1, progress=False, log=lambda *a: None).table
    robot = flexoc.load_robot(SINGLE_LINK)
    for i, case in enumerate(table["case"]):
        traj = flexoc.Trajectory.from_npz(out / "trajectories" / f"case_{case:06d}.npz")
        deflection = traj.q[:, 0] - traj.q[:, 1]              # q1_motor - q1_link
        assert np.abs(deflection).max() == table["peak_joint1_deflection"][i]
        ee = np.array([robot.end_effector(q) for q in traj.q])
        assert table["path_error"][i] == pytest.approx(np.hypot(ee[:, 0] - 1.8, ee[:, 1]).max(), rel=1e-12)


def test_without_pandas_the_table_is_a_dict_of_arrays(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    table = flexoc.sweep(problem_file(tmp_path, GRID), workers=1, progress=False)
    assert isinstance(table, dict) and table["peak_joint1_deflection"].shape == (4,)
    assert table["case"].tolist() == [1, 2, 3, 4]


# ------------------------------------------------------------------ bad specs
@pytest.mark.parametrize("sweep, message", [
    ({"values": {"joints.1.stifness": [10, 20]}},
     "(?s)case 1 of the grid \\(joints.1.stifness = 10\\) is not valid.*did you mean 'stiffness'"),
    ({"method": "list", "cases": [{"joints.1.damping": 1}, {"joints.1.damping": -1}]},
     "(?s)sweep.cases.2 is not valid.*joints.1.damping: found -1"),
    ({"values": {"joints.2.stiffness": [10]}}, "joints has 1 entries"),
    ({"values": {"joints.1.stiffness": []}}, "values.joints.1.stiffness: empty range"),
    ({"values": {"joints.1.stiffness": {"lin": [5, 5], "num": 3}}}, "empty range: lin"),
    ({"values": {"joints.1.stiffness": {"uniform": [5, 1]}}, "method": "random", "samples": 3}, "empty range"),
    ({"values": {"joints.1.stiffness": ["stiff"]}}, "found 'stiff' \\(a string\\); expected a number"),
    ({"values": {"joints.1.stiffness": 50}}, "found 50; expected a grid axis"),
    ({"values": {"joints.1.stiffness": {"log": [10, 100]}}}, "needs num"),
    ({"values": {"joints.1.stiffness": {"uniform": [1, 2]}}}, "needs method random or lhs"),
    ({"values": {"joints.1.stiffness": {"uniform": [1, 2]}}, "method": "lhs"}, "needs `samples`"),
    ({"values": {"joints.1.stiffness": [10]}, "metrics": ["settle"]}, "sweep.metrics.1.metric: found 'settle'"),
    ({"values": {"joints.1.stiffness": [10]}, "metrics": [{"metric": "peak", "signal": "q9"}]}, "signal: found 'q9'"),
    ({"values": {"joints.1.stiffness": [10]}, "metrics": [{"metric": "residual_vibration_rms"}]}, "needs after"),
    ({"values": {"joints.1.stiffness": [10]}, "metrics": [{"metric": "residual_vibration_rms", "after": 5}]},
     "after: found 5 s; expected a time from 0 to below the problem's t_final = 1 s"),
    ({"values": {"joints.1.stiffness": [10]}, "metrics": [{"metric": "settling_time", "hold": "120%"}]},
     "hold: found '120%'"),
    ({"method": "list", "cases": [{"joints.1.stiffness": 10}, {"joints.1.damping": 1}]}, "same paths"),
    ({"values": {"joints.1.stiffness": [10]}, "batch": 0}, "sweep.batch"),
])
def test_bad_sweep_specs_are_clear_errors(tmp_path, sweep, message):
    path = problem_file(tmp_path, sweep)
    with pytest.raises(ConfigError, match=message) as err:
        load_sweep(path)
    assert str(path) in str(err.value)


def test_an_override_of_a_swept_value_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="joints.1.stiffness \\(--set\\) set value\\(s\\) the sweep varies"):
        load_sweep(problem_file(tmp_path, GRID), overrides={"joints.1.stiffness": 77.0})


def test_a_list_case_may_change_several_coupled_values_at_once(tmp_path):
    """The paper's rigid-joint case: the joint becomes rigid and loses its stiffness in one case;
    gravity, a vector, is swept whole."""
    sweep = {"method": "list", "metrics": [{"metric": "final", "signal": "q1_link"}],
             "cases": [{"joints.1.type": "flexible", "joints.1.stiffness": 50.0, "gravity": [0, 0, -9.81]},
                       {"joints.1.type": "rigid", "joints.1.stiffness": None, "gravity": [0, -9.81, 0]}]}
    out = tmp_path / "out"
    plan = load_sweep(problem_file(tmp_path, sweep))
    result = run_sweep(plan, out, workers=1, progress=False, log=lambda *a: None)
    table = result.table
    assert list(table["status"]) == ["ok", "ok"] and list(table["joints.1.type"]) == ["flexible", "rigid"]
    assert list(table["gravity"][1]) == [0, -9.81, 0]
    rigid = flexoc.load_robot(SINGLE_LINK, overrides={"joints.1.type": "rigid", "joints.1.stiffness": None,
                                                      "gravity": [0, -9.81, 0]})
    traj = flexoc.simulate(rigid, 1.0, torque={1: {"expression": "sin(pi*t)", "from": 0, "to": 2}})
    assert table["final_q1_link"][1] == pytest.approx(traj.column("q1_link")[-1], rel=1e-6)
    _, rows = read_table(out / "sweep.csv")                 # vectors are read back whole
    assert rows[2]["gravity"] == [0, -9.81, 0]
    assert run_sweep(plan, out, workers=1, progress=False, log=lambda *a: None).ran == 0


def test_ctrl_c_stops_a_sweep_in_this_process_without_recording_a_failure(tmp_path):
    proc, path, out, table = start_sweep_until(tmp_path, 40, workers=1)
    proc.send_signal(signal.SIGINT)
    text = b"".join(proc.communicate(timeout=60)).decode()
    assert proc.returncode == 130, text
    _, rows = read_table(table)
    assert 4 <= len(rows) < 40 and all(r["status"] == "ok" for r in rows.values())


def test_cli_runs_a_sweep_and_refuses_to_run_it_as_a_plain_problem(tmp_path, capsys):
    from flexoc.cli import main

    path = problem_file(tmp_path, GRID)
    assert main(["sweep", str(path), "--workers", "1", "--out", str(tmp_path / "o"), "--quiet"]) == 0
    assert (tmp_path / "o" / "sweep.csv").exists()
    assert main(["run", str(path)]) == 2
    assert "flexoc sweep" in capsys.readouterr().err
    assert main(["check", str(path)]) == 0
    assert "sweep (grid) of 4 cases" in capsys.readouterr().out


# ------------------------------------------------------------------ metrics
def test_settling_time_of_an_exponential_is_ln50_over_the_rate():
    t = np.linspace(0, 10, 100_001)
    assert settling_time(t, np.exp(-2 * t), band=0.02) == pytest.approx(math.log(50) / 2, abs=1e-4)
    assert math.isnan(settling_time(t, np.cos(t), band=0.02))          # still oscillating at the end
    assert settling_time(t, np.zeros_like(t), band=0.02) == 0.0
    # an undamped oscillation that happens to cross the band near the end has not settled
    y = np.cos(2 * np.pi * t)
    y[-1] = 0.0                                   # in the band at the last sample only
    assert settling_time(t, y, band=0.02) == pytest.approx(10.0)
    assert math.isnan(settling_time(t, y, band=0.02, hold=1.0))


# ------------------------------------------------------------------ damaged tables, limits
def damage(table: Path, edit) -> None:
    lines = table.read_text().splitlines()
    table.write_text("\n".join(edit(lines)) + "\n")


def test_damaged_rows_are_run_again_and_good_rows_kept(tmp_path):
    path = problem_file(tmp_path, GRID)
    out = tmp_path / "out"
    plan = load_sweep(path)
    first = run_sweep(plan, out, workers=1, progress=False, log=lambda *a: None)
    table = out / "sweep.csv"
    _, good = read_table(table)
    # row 1 cut to two columns, row 2 with a garbage metric, row 3 with an unknown status;
    # a duplicate of row 4 (identical: harmless) and a blank line
    damage(table, lambda ls: [ls[0], ",".join(ls[1].split(",")[:2]),
                              ls[2].replace(ls[2].split(",")[3], "banana", 1),
                              ls[3].replace(",ok,", ",maybe,"), ls[4], ls[4], ""])
    said = []
    resumed = run_sweep(load_sweep(path), out, workers=1, progress=False, log=said.append)
    assert resumed.ran == 3 and resumed.counts["ok"] == 4
    assert any("3 damaged row(s) dropped, their cases run again" in s for s in said)
    _, after = read_table(table)

    def numbers(rows):
        return {k: {c: v for c, v in r.items() if c != "wall_time_s"} for k, r in rows.items()}

    assert numbers(after) == numbers(good)                # re-run: the same numbers
    assert np.array_equal(metric_array(resumed.table), metric_array(first.table))


def test_two_different_rows_for_one_case_are_both_dropped(tmp_path):
    path = problem_file(tmp_path, GRID)
    out = tmp_path / "out"
    run_sweep(load_sweep(path), out, workers=1, progress=False, log=lambda *a: None)
    damage(out / "sweep.csv", lambda ls: [*ls, ls[1].replace(ls[1].split(",")[3], "0.5", 1)])
    said = []
    assert run_sweep(load_sweep(path), out, workers=1, progress=False, log=said.append).ran == 1
    assert any("a second, different row for case 1" in s for s in said)


@pytest.mark.parametrize("edit, message", [
    (lambda ls: [*ls, "9" + ls[1][1:]], "line 6: case 9 is not one of this sweep's cases 1..4"),
    (lambda ls: [ls[0], ls[1].replace("20.0", "25.0", 1), *ls[2:]],
     "line 2: case 1 has joints.1.stiffness = 25.0, but this sweep's case 1 has 20.0"),
    (lambda ls: [ls[0].replace("status", "state"), *ls[1:]], "has columns"),
])
def test_rows_of_another_sweep_are_refused_with_a_message(tmp_path, edit, message):
    path = problem_file(tmp_path, GRID)
    out = tmp_path / "out"
    run_sweep(load_sweep(path), out, workers=1, progress=False, log=lambda *a: None)
    damage(out / "sweep.csv", edit)
    with pytest.raises(ConfigError, match=re.escape(message) + ".*--fresh"):
        run_sweep(load_sweep(path), out, workers=1, progress=False, log=lambda *a: None)


@pytest.mark.parametrize("content", ["", "case,not,a,sweep\n", "\x00\x01 garbage \xff\n"])
def test_garbage_or_empty_tables_give_a_message_not_a_traceback(tmp_path, capsys, content):
    from flexoc.cli import main

    path = problem_file(tmp_path, GRID)
    out = tmp_path / "out"
    run_sweep(load_sweep(path), out, workers=1, progress=False, log=lambda *a: None)
    (out / "sweep.csv").write_bytes(content.encode("latin-1"))
    code = main(["sweep", str(path), "--workers", "1", "--out", str(out), "--quiet"])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    if content:
        assert code == 2 and "--fresh" in captured.err
    else:
        assert code == 0 and "is empty; every case runs" in captured.out
    assert main(["sweep", str(path), "--workers", "1", "--out", str(out), "--quiet", "--fresh"]) == 0


def test_garbage_case_ids_are_damage(tmp_path):
    path = problem_file(tmp_path, GRID)
    out = tmp_path / "out"
    run_sweep(load_sweep(path), out, workers=1, progress=False, log=lambda *a: None)
    damage(out / "sweep.csv", lambda ls: [ls[0], "x" + ls[1], "-3" + ls[2][1:], "2.5" + ls[3][1:], ls[4]])
    said = []
    assert run_sweep(load_sweep(path), out, workers=1, progress=False, log=said.append).ran == 3
    assert any("case id 'x1' is not a whole number" in s for s in said)


def test_a_fresh_sweep_leaves_no_file_of_the_earlier_one(tmp_path):
    out = tmp_path / "out"
    grid = {**GRID, "trajectories": True, "plots": True}
    run_sweep(load_sweep(problem_file(tmp_path, grid)), out, workers=1, progress=False, log=lambda *a: None)
    assert len(list((out / "trajectories").glob("case_*.npz"))) == 4
    fewer = {**grid, "values": {"joints.1.stiffness": [30.0]}, "metrics": ["peak_joint_deflection"]}
    run_sweep(load_sweep(problem_file(tmp_path, fewer)), out, workers=1, resume=False, progress=False,
              log=lambda *a: None)
    assert sorted(p.name for p in (out / "trajectories").iterdir()) == ["case_000001.npz"]
    assert sorted(p.name for p in out.glob("sweep_*.png")) == ["sweep_peak_joint1_deflection.png"]
    assert len(read_table(out / "sweep.csv")[1]) == 1


def test_a_grid_beyond_the_case_limit_is_refused_before_it_is_listed(tmp_path):
    import time

    huge = {"values": {"joints.1.stiffness": {"log": [1, 1000], "num": 100_000},
                       "joints.1.damping": {"lin": [0, 1], "num": 100_000}}}
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=r"sweep: 10,000,000,000 cases, more than limits.max_cases = 100,000"):
        load_sweep(problem_file(tmp_path, huge))
    with pytest.raises(ConfigError, match=r"sweep: 1,000,000,000,000 cases"):
        load_sweep(problem_file(tmp_path, {"method": "random", "samples": 10**12,
                                           "values": {"joints.1.stiffness": {"uniform": [1, 2]}}}))
    assert time.perf_counter() - start < 5
    with pytest.raises(ConfigError, match="sweep: 4 cases, more than limits.max_cases = 3"):
        load_sweep(problem_file(tmp_path, GRID), overrides={"limits.max_cases": 3})
