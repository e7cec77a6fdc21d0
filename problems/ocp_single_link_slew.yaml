# The paper's single flexible-joint, flexible-link robot (k = 50 N·m/rad) turns its link by
# 90 degrees rest-to-rest in 2 s with minimum effort and no residual vibration: at T the
# velocities, the modal coordinates and the spring deflection q1 - q2 are all zero.
# Compared with the rigid model's minimum-effort torque for the same move (rigid joint,
# rigid link) applied to the flexible robot, which leaves it vibrating after T.
# Degree 4 on 200 intervals: the 38 Hz bending mode is resolved well enough that the
# re-simulated robot ends with 1.4e-9 J of vibration energy (degree 3: 2.7e-7 J).
kind: ocp
name: ocp_single_link_slew
description: 90-degree rest-to-rest slew of the flexible single link, vibration-free, minimum effort
robot: ../configs/paper_single_link.yaml
set: {joints.1.stiffness: 50.0}
horizon: 2.0
intervals: 200
degree: 4
final: {q1_link: 1.5707963267948966, q1_motor: 1.5707963267948966}
rest_to_rest: true
cost: {effort: 1.0}
compare_rigid: true
settle: 3.0
