# Fang, Guo, Li & Zhang (2020), section 3: three rigid links, three flexible joints,
# moving in the horizontal plane (joint axes vertical; gravity along the axes does no work).
# Each link: L = 7.11 m, uniform slender rod with rho*S = 44.287 kg/m.
# The paper gives only the reflected rotor inertia n^2 J_r = 5 kg·m^2, so n = 1, J_r = 5.
# k = 1330 N·m/rad is the paper's flexible-joint stiffness; the rigid-joint case of the
# paper is the same robot with the joints made rigid (inverse dynamics, joints="rigid").
name: paper_three_link
gravity: [0.0, 0.0, -9.81]
joints:
  - {type: flexible, stiffness: 1330.0, gear_ratio: 1.0, rotor_inertia: 5.0}
  - {type: flexible, stiffness: 1330.0, gear_ratio: 1.0, rotor_inertia: 5.0}
  - {type: flexible, stiffness: 1330.0, gear_ratio: 1.0, rotor_inertia: 5.0}
links:
  - {rigid: true, length: 7.11, mass_per_length: 44.287}
  - {rigid: true, length: 7.11, mass_per_length: 44.287}
  - {rigid: true, length: 7.11, mass_per_length: 44.287}
