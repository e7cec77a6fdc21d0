# Tip tracking of a flexible link — non-minimum phase, so the causal DAE inverse refuses
# it (flexoc.inverse raises NonMinimumPhaseError). Over the whole horizon an optimal
# control problem solves it: the tip of the paper's link (k = 200 N·m/rad, 2 bending modes)
# must rise smoothly from y = 0 to y = 0.6 m between t = 1 s and t = 3 s (septic law) and
# stay; the horizon [0, 4] s leaves a pre-actuation interval (the torque starts before the
# tip moves) and a post-actuation interval. Cost: 1e4 ∫|y_tip − y_ref|² dt + 1e-3 ∫τ² dt.
# Compared with the rigid model's answer (rigid joint, rigid link) applied to the flexible
# robot: the causal rigid-model feedforward.
kind: ocp
name: ocp_tip_tracking
description: Non-causal tip tracking of the flexible link with pre- and post-actuation
robot: ../configs/paper_single_link.yaml
set: {joints.1.stiffness: 200.0, links.1.modes.bending_y: 2}
horizon: 4.0
intervals: 100
degree: 3
rest_to_rest: true
cost:
  effort: 1.0e-3
  tracking:
    - task: {coordinate: {axis: y, value: "0.6*(0 if t < 1 else (1 if t > 3 else ((t-1)/2)**4*(35 - 84*((t-1)/2) + 70*((t-1)/2)**2 - 20*((t-1)/2)**3)))"}}
      weight: 1.0e4
compare_rigid: true
settle: 1.0
