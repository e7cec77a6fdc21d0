# The 90-degree rest-to-rest slew of ocp_single_link_slew.yaml (2 bending modes here) in
# minimum time under |tau| <= 3 N·m, T in [1, 3] s. minimum_time: nlp (true) — the
# fixed-horizon problem at 3 s, again at 1.1 x the rigid-body estimate of the shortest move,
# then one NLP with the final time free from there (T* = 2.0868 s); minimum_time: bisection —
# bisection on the horizon, each trial a bounded minimum-effort problem (feasible or not),
# T* within 0.5 % (2.0938 s), 11x slower (13.7 s against 150.9 s, benchmarks/bench_ocp.py). The shortest move
# saturates the torque bound. (From the 3-s solution directly, the free-time NLP takes 276
# iterations, or finds a local optimum at 2.60 s: docs/ocp.md.)
kind: ocp
name: ocp_time_optimal
description: Minimum-time vibration-free slew under a torque bound
robot: ../configs/paper_single_link.yaml
set: {joints.1.stiffness: 50.0, links.1.modes.bending_y: 2}
horizon: 3.0
minimum_time: nlp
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
