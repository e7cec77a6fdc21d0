# How much vibration is left when the robot is not the model: the paper's single flexible-joint,
# flexible-link robot (k = 50 N·m/rad) turns by 90 degrees rest-to-rest. Six torques are designed on
# the nominal robot -- the rigid model's minimum-effort feedforward, that move shaped by ZV, ZVD and
# EI shapers (designed from the first natural frequency, 0.885 Hz), the nominal minimum-effort OCP and
# the robust OCP over k x 0.8 and x 1.2 -- all ending at the same move time T = 1.5 s + the EI
# shaper's duration (one period, 1.13 s) = 2.63 s. Each is replayed on plants with k off by -30 % ...
# +30 % (13 plants), and the residual tip vibration over the 3 s after T is compared; then again
# with each method at its own minimum time under a torque bound.
# Two bending modes (frequencies 0.885, 3.47 and 19.3 Hz with the joint), for run time: the robust
# OCP takes ~45 s with two (three were not timed). Three modes give 0.885, 3.47, 9.85 and 38.2 Hz:
# the two-mode model lacks the 9.85 Hz mode; tests/test_ge_links.py replays the robust torque on the
# converged, geometrically exact beam, which has it (docs/studies.md).
kind: robustness
name: robustness_single_link_slew
description: 90-degree slew of the flexible single link, k off by -30 ... +30 %
robot: ../configs/paper_single_link.yaml
set: {joints.1.stiffness: 50.0, links.1.modes.bending_y: 2}
slew: 1.5707963267948966
base_move: 1.5
parameter: joints.1.stiffness
ocp: {intervals: 150, degree: 4}
# robust OCP: the plants' vibration energy at T penalised (mode: penalty). mode: constraints (every
# plant ends at rest too) does not converge here: IPOPT creeps with step 1/8 (150 iterations, 53 s
# on a 60-interval grid, constraint violation 6e-6) -- docs/studies.md
robust: {factors: [0.8, 1.2], mode: penalty, weight: 1.0e4}
replay: {errors: {from: -0.3, to: 0.3, count: 13}, settle: 3.0}
# second comparison: each method at its own shortest move under |tau| <= 3 N·m (the rigid bang-bang,
# 2.07 s, applied or shaped; the OCPs by flexoc.solvers.ocp.minimum_time)
minimum_time: {torque_bound: 3.0}
