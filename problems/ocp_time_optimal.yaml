# The 90-degree rest-to-rest slew of ocp_single_link_slew.yaml (2 bending modes here) in
# minimum time under |tau| <= 3 N·m: bisection on the horizon over [1, 3] s, each trial a
# bounded minimum-effort problem (feasible or not); the shortest feasible move saturates
# the torque bound. (A single NLP with a free final time finds local optima only.)
kind: ocp
name: ocp_time_optimal
description: Minimum-time vibration-free slew under a torque bound
robot: ../configs/paper_single_link.yaml
set: {joints.1.stiffness: 50.0, links.1.modes.bending_y: 2}
horizon: 3.0
minimum_time: true
time_bounds: [1.0, 3.0]
intervals: 100
degree: 4
final: {q1_link: 1.5707963267948966, q1_motor: 1.5707963267948966}
rest_to_rest: true
torque_bounds: [-3.0, 3.0]
cost: {effort: 1.0}
compare_rigid: false
settle: 2.0
solver_options: {max_iter: 300}
