"""Validated configuration files of flexoc.

:func:`load_robot_spec` reads a robot description (YAML file or dict) into a
:class:`RobotSpec`; any invalid input raises :class:`flexoc.errors.ConfigError`
listing every problem with its dotted, 1-based key path (``joints.1.stiffness``
is the first joint's stiffness). :func:`format_validation_error` renders a
pydantic ``ValidationError`` the same way for other kinds of files.
"""

from flexoc.config._messages import format_validation_error
from flexoc.config.robot import JointSpec, LinkSpec, RobotSpec, load_robot_spec

__all__ = [
    "JointSpec",
    "LinkSpec",
    "RobotSpec",
    "format_validation_error",
    "load_robot_spec",
]
