# Fang et al. (2020), section 2.2.1, figs. 5-7: effect of the joint stiffness.
# tau(t) = sin(pi t) N·m for 0 <= t <= 2 s, then 0; no damping; k in {10, 50, 200} N·m/rad
# and a rigid joint (whose drive and actual angles coincide).
kind: simulate
name: paper_single_link_stiffness
description: Single flexible-joint flexible-link robot, joint stiffness study (paper figs. 5-7)
robot: ../configs/paper_single_link.yaml
t_final: 10.0
dt_out: 0.01
solver: {integrator: auto}   # the default: DOP853 (rtol 1e-7, atol 1e-8) on this non-stiff model, compiled
torque:
  1: {expression: "sin(pi*t)", from: 0, to: 2}
cases:
  - {name: k10, label: "k = 10 N·m/rad", set: {joints.1.stiffness: 10.0}}
  - {name: k50, label: "k = 50 N·m/rad", set: {joints.1.stiffness: 50.0}}
  - {name: k200, label: "k = 200 N·m/rad", set: {joints.1.stiffness: 200.0}}
  - {name: rigid, label: "rigid joint", set: {joints.1.type: rigid, joints.1.stiffness: null}}
plots:
  - {file: fig5_drive_angle.png, y: q1_motor, title: "Drive angle q1 (paper fig. 5)", ylabel: "q1 (rad)"}
  - {file: fig6_actual_angle.png, y: q1_link, title: "Actual angle q2 (paper fig. 6)", ylabel: "q2 (rad)"}
  - {file: fig7_difference.png, y: joint1_deflection, title: "q1 - q2 (paper fig. 7)", ylabel: "q1 - q2 (rad)"}
  - {file: tip_deflection.png, y: tip1_y, title: "Tip deflection of the link in its own frame", ylabel: "w(L) (m)"}
