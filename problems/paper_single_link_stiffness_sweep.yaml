# Fang et al. (2020), section 2.2.1, figs. 5-7 as a sweep: the joint stiffness k over 50
# log-spaced values from 5 to 1000 N·m/rad (the paper shows 10, 50 and 200), no damping.
# tau(t) = sin(pi t) N·m for 0 <= t <= 2 s, then 0, over 10 s. Per case: the peak joint
# deflection |q1 - q2| (fig. 7), the peak tip deflection, the peak and final link angle q2
# (fig. 6) and the RMS of q1 - q2 once the torque has ended.
#   flexoc sweep problems/paper_single_link_stiffness_sweep.yaml
kind: simulate
name: paper_single_link_stiffness_sweep
description: Single flexible-joint flexible-link robot, joint stiffness sweep (paper figs. 5-7)
robot: ../configs/paper_single_link.yaml
t_final: 10.0
dt_out: 0.01
solver: {integrator: idas, rtol: 1.0e-8, atol: 1.0e-10}
torque:
  1: {expression: "sin(pi*t)", from: 0, to: 2}
sweep:
  method: grid
  values:
    joints.1.stiffness: {log: [5, 1000], num: 50}     # k, N·m/rad
  metrics:
    - {metric: peak_joint_deflection, joint: 1, name: peak_deflection}
    - {metric: peak_tip_deflection, link: 1, name: peak_tip_deflection}
    - {metric: peak, signal: q1_link, name: peak_link_angle}
    - {metric: final, signal: q1_link, name: final_link_angle}
    - {metric: residual_vibration_rms, signal: joint1_deflection, after: 2.0, name: residual_rms}
  batch: 5
