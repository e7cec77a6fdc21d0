"""Ctrl-C and SIGTERM stop `flexoc run` at once, with exit code 130, in every kind of problem,
also when the signal arrives inside SUNDIALS or IPOPT (which catch it and report a failure);
what is left is marked incomplete in the output folder's manifest, and no summary claims a
finished run. (Sweeps: tests/test_sweep.py.)

Each test starts the CLI in a subprocess, waits until the run has written its first result
file (so that the signal lands in the middle of the next solve), sends the signal and times
how long the process takes to stop.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]

#: seconds from the signal to the end of the process: "at once", with room for a loaded machine
STOPS_WITHIN = 15.0


def run_and_signal(args, trigger: Path, *, sig=signal.SIGINT, delay=1.0, timeout=300):
    """Start ``flexoc run ARGS``, send ``sig`` ``delay`` s after ``trigger`` appears; return
    (exit code, output, seconds from the signal to the exit)."""
    proc = subprocess.Popen([sys.executable, "-m", "flexoc.cli", "run", *map(str, args)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    deadline = time.monotonic() + timeout
    while not trigger.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail("the run ended before it could be interrupted:\n" + proc.communicate()[0].decode())
        time.sleep(0.02)
    time.sleep(delay)
    assert proc.poll() is None, "the run ended before the signal:\n" + proc.communicate()[0].decode()
    sent = time.monotonic()
    proc.send_signal(sig)
    out = proc.communicate(timeout=timeout)[0].decode()
    return proc.returncode, out, time.monotonic() - sent


def assert_interrupted(out_dir: Path, output: str, code: int, seconds: float, written: list[str]):
    assert code == 130, output
    assert seconds < STOPS_WITHIN, f"took {seconds:.1f} s to stop"
    manifest = json.loads((out_dir / "run.json").read_text())
    assert manifest["state"] == "interrupted" and manifest["success"] is False
    assert manifest["files"] == sorted(written)
    assert sorted(p.name for p in out_dir.iterdir()) == sorted([*written, "run.json"])
    assert "interrupted: what was written is in" in output
    assert "solver failure" not in output and "Traceback" not in output


def long_simulation(tmp_path, t_final=300.0):
    """Two cases of a four-mode flexible link, each a few seconds of integration."""
    data = {"kind": "simulate", "name": "long", "robot": str(ROOT / "configs" / "paper_single_link.yaml"),
            "set": {"links.1.modes.bending_y": 4}, "t_final": t_final, "dt_out": 0.01,
            "torque": {1: "sin(3*t)"}, "cases": [{"name": "first"}, {"name": "second"}]}
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_inside_sundials_stops_a_simulation(tmp_path, sig):
    out = tmp_path / "out"
    code, text, seconds = run_and_signal([long_simulation(tmp_path), "--out", out, "--quiet"], out / "first.csv",
                                         sig=sig)
    assert_interrupted(out, text, code, seconds, ["first.csv"])
    assert "IDAS failed" not in text


@pytest.mark.slow
def test_ctrl_c_inside_the_inverse_solve_stops_an_inverse_problem(tmp_path):
    out = tmp_path / "out"
    problem = ROOT / "problems" / "paper_three_link_circle.yaml"
    code, text, seconds = run_and_signal([problem, "--out", out, "--quiet", "--set", "t_final=400"],
                                         out / "inverse_rigid_joints.csv")
    assert_interrupted(out, text, code, seconds, ["inverse_rigid_joints.csv"])


@pytest.mark.slow
def test_ctrl_c_inside_ipopt_stops_an_optimal_control_problem(tmp_path):
    out = tmp_path / "out"
    problem = ROOT / "problems" / "ocp_three_link_circle.yaml"
    code, text, seconds = run_and_signal([problem, "--out", out, "--quiet"], out / "inverse_reference.csv")
    assert_interrupted(out, text, code, seconds, ["inverse_reference.csv"])
    assert "NonIpopt_Exception_Thrown" not in text


def test_an_interrupt_before_any_result_keeps_the_earlier_folder(tmp_path, monkeypatch):
    """Ctrl-C before the first result file: the earlier run's folder stays as it was, and no
    empty folder is left behind."""
    from flexoc.cli import main

    path = long_simulation(tmp_path, t_final=0.5)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    import flexoc.runners.simulate as runner

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "simulate", interrupted)
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 130
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    fresh = tmp_path / "fresh"
    assert main(["run", str(path), "--out", str(fresh), "--quiet"]) == 130
    assert not fresh.exists()


DOP853_RUN = r"""
import time, flexoc
robot = flexoc.load_robot("configs/paper_single_link.yaml",
                          overrides={"joints.1.stiffness": 2e5, "joints.1.damping": 500.0})
flexoc.simulate(robot, 0.01, integrator="dop853")            # compiled before the timed part
print("running", flush=True)
t0 = time.perf_counter()
try:
    flexoc.simulate(robot, 100.0, torque={1: "sin(3*t)"}, integrator="dop853")   # ~90 s of 25-us steps
    print("finished", flush=True)
except KeyboardInterrupt:
    print(f"interrupted {time.perf_counter() - t0:.2f}", flush=True)
"""


@pytest.mark.slow
def test_ctrl_c_stops_the_compiled_dop853_loop_at_once():
    """DOP853's integration loop runs in C through ctypes, where Python cannot handle a
    signal; it asks a Python callback every 64 steps whether to go on, so Ctrl-C stops a
    run that would take ~90 s within a fraction of a second, as a KeyboardInterrupt."""
    proc = subprocess.Popen([sys.executable, "-c", DOP853_RUN], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    for line in proc.stdout:
        if line.startswith("running"):
            break
    time.sleep(1.0)
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out = proc.communicate(timeout=120)[0]
    assert "interrupted" in out and "finished" not in out, out
    assert time.monotonic() - sent < STOPS_WITHIN
