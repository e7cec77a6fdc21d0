"""Optimal control of flexible robots: direct collocation + IPOPT.

The causal DAE inverse cannot give a vibration-free move of a flexible arm, nor track the
tip of a flexible link (non-minimum phase); an optimal control problem over the whole
horizon can. Every solution is re-simulated to prove it is dynamically feasible, and states
its use of every physical limit.

- :mod:`.problem` — :class:`OCP` (the problem, its limits, robust plants) and :class:`OCPStats`;
- :mod:`.limits` — the limits resolved (the problem's, else the URDF's) and their use;
- :mod:`.transcription` — :func:`solve_ocp`, the collocation NLP;
- :mod:`.verify` — the re-simulation of every solution;
- :mod:`.minimum_time` — the shortest move: one free-time NLP, bisection as the fallback;
- :mod:`.torques` — :func:`torque_input`, :func:`effort`, :func:`guess_from_rigid`.
"""

from .minimum_time import minimum_time
from .problem import OCP, LimitUse, OCPStats
from .torques import effort, guess_from_rigid, torque_input
from .transcription import solve_ocp

__all__ = ["OCP", "LimitUse", "OCPStats", "effort", "guess_from_rigid", "minimum_time", "solve_ocp",
           "torque_input"]
