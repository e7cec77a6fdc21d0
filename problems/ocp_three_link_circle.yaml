# Fang et al. (2020), section 3: the three-link arm with flexible joints
# (configs/paper_three_link.yaml, k = 1330 N·m/rad, n^2 J_r = 5 kg·m^2) runs its end effector
# along the circle x = 10 + 5 cos(0.314 t - pi/2), y = 8 + 5 sin(0.314 t - pi/2) (m) — here
# the first quarter, 5 s (the paper: once round in 20 s; see below). Two constraints for three
# torques: problems/paper_three_link_circle.yaml resolves the
# redundancy by holding the end effector's heading at 0 (DAE inverse); here it is resolved by
# minimum effort, 1e-6 ∫|τ|² dt (the weight only brings the cost to order 10).
#
# The circle reaches the torques only through the springs: its relative degree is 4, and
# imposed as y(q_k) = ρ(t_k) at the nodes it is ill-posed on any grid fine enough to resolve
# the rotors' 16.3 rad/s oscillation (IPOPT does not converge). So it is imposed in its
# index-reduced form (as the DAE inverse does) at every collocation point, with the torques
# as collocation polynomials. The OCP starts from the DAE answer's initial state, so the DAE
# answer is one of its feasible motions, and from the DAE answer itself as its guess.
#
# Limits: without them the optimum costs 0.227 x the DAE answer's effort but gets there by
# ringing the rotors (motor 1 at up to 38 rad/s, the DAE answer never above 0.87 rad/s, its
# spring winding between +3.3 and -1.7 rad at 2.6 Hz): no real drive would run it. Under the
# drives' limits below it costs 0.34 x the DAE answer's (docs/ocp.md).
#
# Grid: the rotors oscillate at 16.3 rad/s against the springs; the re-simulation agrees to
# 1e-4 rad only with h <= 0.02 s (h = 0.04 s: 1.5e-3 rad). (Without limits, the whole 20-s
# circle with horizon: 20.0, intervals: 1000 was verified: 54 iterations, 508 s of IPOPT,
# effort 0.382 x the DAE answer's.) This file keeps the quarter circle so that it runs in the
# tests.
kind: ocp
name: ocp_three_link_circle
description: Three-link arm on the paper's circle, redundancy resolved by minimum effort vs the DAE's fixed heading
robot: ../configs/paper_three_link.yaml
horizon: 5.0
intervals: 270                # 250 of 19.8 ms after the first 40 ms (the re-simulation agrees to 1e-4 rad
                              # only with h <= 0.02 s)
degree: 3
path:
  - {circle: {center: [10.0, 8.0], radius: 5.0, omega: 0.314, phase: "-pi/2", plane: xy}}
path_stabilization: 5.0
torque_form: collocation
cost: {effort: 1.0e-6}
torque_scale: 1.0e+4        # N·m: the torques reach 4.4 kN·m; IPOPT works with τ / 1e4
# The drives' limits (the DAE answer keeps within every one: motor speeds up to 0.87 rad/s,
# spring wind-up up to 3.31 rad, torques up to 4.4 kN·m). The optimum takes motor 1 from the
# DAE answer's starting speed (0.57 rad/s) to its limit at once, with a torque that swings by
# 3.7 kN·m within the first interval: between its collocation points the speed overshoots,
# by 0.33 rad/s on 20-ms intervals and 0.18 rad/s on 10-ms ones (seen by the re-simulation).
# So the first 40 ms are in 20 intervals of 2 ms, and the limits are imposed 3 % inside at
# the collocation points; the re-simulation checks the limits themselves. (No torque-rate
# bound: the collocation torques may jump at the nodes, docs/ocp.md.)
torque_bounds: [-5000.0, 5000.0]          # N·m per joint
motor_speed_limit: 1.5                    # rad/s, link side of the gearbox
deflection_limit: 3.5                     # rad, the springs' rated wind-up
limit_margin: 0.03
refine_start: [20, 0.04]                  # 20 intervals over the first 0.04 s
guess: inverse              # the DAE answer (within the limits); from the rigid model's solution IPOPT had
                            # not converged after 80 iterations
solver_options: {tol: 1.0e-4}   # IPOPT's dual tolerance: at 1e-9 it dithers at 2e-4 for 100s of iterations
                                # with the effort converged to 7 digits (the re-simulation is the check)
compare_inverse:
  extra:
    - {orientation: {axis: z, value: 0.0}}
  q_guess: {q1_link: 0.3, q2_link: 1.2, q3_link: -1.5}     # elbow up (q2 > 0), as the paper
settle: 0.0
