"""Every optimal solution re-simulated: its torques, exactly as the optimiser used them, drive
each model (the robot and every plant of a robust problem) with IDAS from the same initial
state; the motion is compared on the grid and checked against every limit."""

from __future__ import annotations

import numpy as np

from . import limits as limits_mod
from .torques import torque_input

SAMPLES_PER_INTERVAL = 4
"""The re-simulation is sampled this many times per grid interval to check the limits
between the nodes."""


def verify(traj, stats, tol, solutions):
    """Re-simulate ``solutions`` ([(Trajectory, constrained, its ResolvedLimits)], the robot's
    first) and fill in
    ``stats``: re-simulation errors (the worst over the models), limit use (the robot's,
    with the worst peak over the models that carry the limits), verified and the message.
    ``traj`` (the robot's) is marked failed if the re-simulation drifts by more than ``tol``
    (rad for the joint angles, m for the end effector) or violates a limit."""
    from ..simulate import simulate

    T = float(traj.t[-1])
    m = SAMPLES_PER_INTERVAL
    nodes = traj.t
    dense = np.r_[(nodes[:-1, None] + np.diff(nodes)[:, None] * np.arange(m)[None, :] / m).ravel(), T]
    joint_err = tip_err = 0.0
    uses = None
    for k, (sol, constrained, lims) in enumerate(solutions):
        robot = sol.robot
        re = simulate(robot, T, torque=torque_input(sol), q0=sol.q[0], v0=sol.v[0], t_eval=dense,
                      rtol=1e-10, atol=1e-12)
        what = "the robot" if k == 0 else f"plant {k}"
        if not re.success:
            stats.message = f"re-simulation of {what} failed: {re.message}"
            traj.success, traj.message = False, stats.message
            stats.limits = limits_mod.use(solutions[0][2], traj.robot, traj)
            return
        at_nodes = re.q[::SAMPLES_PER_INTERVAL]
        joints = sorted(set(robot.motor_indices) | set(robot.link_indices))
        joint_err = max(joint_err, float(np.max(np.abs(at_nodes[:, joints] - sol.q[:, joints]))))
        ee = re.end_effector[::SAMPLES_PER_INTERVAL]
        err = np.linalg.norm(ee - sol.end_effector, axis=1)
        tip_err = max(tip_err, float(np.max(err)))
        if k == 0:
            traj.extra["resimulated_ee_error"] = err
        if constrained:
            uses = _worst(uses, limits_mod.use(lims, robot, sol, re))
    stats.resimulation_error_rad, stats.resimulation_error_m = joint_err, tip_err
    stats.limits = uses or []
    violated = [u.name for u in stats.limits if u.violated]
    stats.verified = joint_err <= tol and tip_err <= tol and not violated
    models = f" on all {len(solutions)} models" if len(solutions) > 1 else ""
    if joint_err > tol or tip_err > tol:
        stats.message = (f"the optimal torques, re-simulated with IDAS{models}, drift from the optimiser's trajectory "
                         f"by {joint_err:.2e} rad (joint angles) and {tip_err:.2e} m (end effector), above {tol:g}: "
                         "the "
                         "transcription is too coarse — use more intervals or a higher degree")
    elif violated:
        stats.message = (f"the re-simulation violates the limits {', '.join(violated)} between the grid points: use "
                         "more intervals, or tighten those limits slightly")
    else:
        stats.message = (f"IPOPT converged in {stats.iterations} iterations; verified by re-simulation{models} "
                         f"(within {joint_err:.1e} rad / {tip_err:.1e} m)")
    if not stats.verified:
        traj.success, traj.message = False, stats.message


def _worst(uses, new):
    """Merge the limit use of another model: the worse peak of each limit."""
    if uses is None:
        return new
    for u, n in zip(uses, new):
        if u.sense * (n.peak_resimulated - u.peak_resimulated) > 0:
            u.peak, u.peak_resimulated = n.peak, n.peak_resimulated
        u.active = u.active or n.active
        u.violated = u.violated or n.violated
    return uses
