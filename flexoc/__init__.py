"""flexoc — dynamics, simulation and control of robots with flexible joints and links.

The data flow is one way: YAML (or dict) → validated spec (:mod:`flexoc.config`) →
CasADi model (:mod:`flexoc.model`) → numerical tools → results, files and figures.
"""

from .errors import ConfigError, FlexocError, ModelError, SolverError
from .model.robot import Robot
from .robot_io import load_robot

__version__ = "0.1.0"

__all__ = ["ConfigError", "FlexocError", "ModelError", "Robot", "SolverError", "load_robot", "__version__"]
