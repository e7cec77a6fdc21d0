# Fang et al. (2020), section 2.2.2, figs. 8-10: effect of the joint damping, k = 50 N·m/rad.
kind: simulate
name: paper_single_link_damping
description: Single flexible-joint flexible-link robot, joint damping study (paper figs. 8-10)
robot: ../configs/paper_single_link.yaml
set: {joints.1.stiffness: 50.0}
t_final: 10.0
dt_out: 0.01
solver: {integrator: auto}   # the default: DOP853 (rtol 1e-7, atol 1e-8) on this non-stiff model, compiled
torque:
  1: {expression: "sin(pi*t)", from: 0, to: 2}
cases:
  - {name: c0, label: "c = 0", set: {joints.1.damping: 0.0}}
  - {name: c0.5, label: "c = 0.5 N·m·s/rad", set: {joints.1.damping: 0.5}}
  - {name: c2, label: "c = 2 N·m·s/rad", set: {joints.1.damping: 2.0}}
  - {name: c5, label: "c = 5 N·m·s/rad", set: {joints.1.damping: 5.0}}
plots:
  - {file: fig8_drive_angle.png, y: q1_motor, title: "Drive angle q1 (paper fig. 8)", ylabel: "q1 (rad)"}
  - {file: fig9_actual_angle.png, y: q1_link, title: "Actual angle q2 (paper fig. 9)", ylabel: "q2 (rad)"}
  - {file: fig10_difference.png, y: joint1_deflection, title: "q1 - q2 (paper fig. 10)", ylabel: "q1 - q2 (rad)"}
  - {file: tip_deflection.png, y: tip1_y, title: "Tip deflection of the link in its own frame", ylabel: "w(L) (m)"}
