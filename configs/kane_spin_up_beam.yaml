# Kane, Ryan & Banerjee (1987), "Dynamics of a cantilever beam attached to a moving base",
# J. Guidance, Control, and Dynamics 10(2):139-151: the spin-up benchmark. A uniform beam
# clamped to a hub that turns about a fixed vertical axis; the hub angle is prescribed
# (see problems/spin_up_beam.yaml), gravity is absent. With the second-order axial
# shortening term (foreshortening: true) the centrifugal stiffening keeps the in-plane
# deflection small; the zero-order ("linear") model softens without bound and diverges
# once the spin rate passes the first bending frequency (~ 4.1 rad/s here).
#
# SI units: m, kg/m, N·m², N, rad. The paper's data: L = 10 m, rho·A = 1.2 kg/m,
# EI = 1.4e4 N·m², EA = 2.8e7 N (hub radius 0, no tip mass).
name: kane_spin_up_beam
gravity: [0.0, 0.0, 0.0]
foreshortening: true         # the problem file switches it per case
joints:
  - type: rigid              # the hub: its angle theta(t) is prescribed
    axis: [0, 0, 1]
    gear_ratio: 1.0
    rotor_inertia: 0.0
links:
  - length: 10.0             # L, m
    mass_per_length: 1.2     # rho·A, kg/m
    EA: 2.8e7                # N (used only if axial modes are added; the link is axially rigid here)
    EIy: 1.4e4               # N·m², out-of-plane (same section; not excited)
    EIz: 1.4e4               # N·m², in-plane bending (bending_y uses EIz)
    modes:
      # In-plane bending only. Convergence check (Omega_s = 6 rad/s, foreshortening, 0-20 s,
      # the tip deflection against 6 cantilever modes, relative to its peak of ~ ? m):
      # PLACEHOLDER
      bending_y: 3
