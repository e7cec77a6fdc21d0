# Design map of the paper's single flexible-joint flexible-link robot (Fang et al. 2020,
# section 2.2, figs. 5-10 generalised): joint stiffness k x joint damping c, 40 x 40 cases.
# tau(t) = sin(pi t) N·m for 0 <= t <= 2 s, then 0, over 10 s. Per case: the peak joint
# deflection |q1 - q2| and the time after which q1 - q2 stays within 2 % of its peak.
#   flexoc sweep problems/paper_single_link_design_map.yaml            # one worker per core
#   flexoc sweep problems/paper_single_link_design_map.yaml --workers 1
kind: simulate
name: paper_single_link_design_map
description: Stiffness x damping map of the single flexible-joint flexible-link robot
robot: ../configs/paper_single_link.yaml
t_final: 10.0
dt_out: 0.01
# compiled: each worker compiles the parametric DAE once (k and c are symbolic parameters)
solver: {integrator: idas, rtol: 1.0e-8, atol: 1.0e-10, compiled: true}
torque:
  1: {expression: "sin(pi*t)", from: 0, to: 2}
sweep:
  method: grid
  values:
    joints.1.stiffness: {log: [10, 1000], num: 40}    # k, N·m/rad
    joints.1.damping: {lin: [0, 5], num: 40}          # c, N·m·s/rad
  metrics:
    - {metric: peak_joint_deflection, joint: 1, name: peak_deflection}
    - {metric: settling_time, signal: joint1_deflection, band: 0.02, name: settling_time_2pc}
    - {metric: residual_vibration_rms, signal: joint1_deflection, after: 2.0, name: residual_rms}
  batch: 20
