"""Robot description files: validation and the normalised robot specification.

A robot is a serial chain: joint i drives link i, and joint i+1 is mounted at the
distal frame of link i. Everything is in SI units (m, kg, s, rad, N·m/rad,
N·m·s/rad, Pa, m^2, m^4, kg·m^2). A minimal file::

    name: one-link-arm
    gravity: [0, 0, -9.81]            # m/s^2, base frame (default [0, 0, 0])
    parameters: [joints.1.stiffness]  # values that become CasADi parameters
    joints:
      - type: flexible                # rigid (default) | flexible
        stiffness: 100.0              # N·m/rad, only (and always) for flexible joints
        damping: 0.5                  # N·m·s/rad, across the spring (Spong's model)
        rotor_inertia: 1.0e-4         # kg·m^2, on the motor side of the gear
        gear_ratio: 50
    links:
      - length: 0.5                   # m; flexible link (rigid: false) by default
        density: 2700                 # kg/m^3, with area; or mass_per_length (kg/m)
        area: 1.0e-4                  # m^2
        youngs_modulus: 7.0e10        # Pa, with Iy/Iz; or EIy/EIz (N·m^2) directly
        Iz: 1.0e-10                   # m^4
        modes: {bending_y: 2}

Keys
----
Top level: ``name`` (required), ``gravity``, ``geometry`` (the link model: ``exact``,
the default, ``second_order`` (the paper's) or ``linear``; see flexoc.model.links),
``foreshortening`` (``false`` is the ``linear`` model; kept for older files),
``parameters``, ``joints`` (non-empty list), ``links`` (one per joint).

Joint: ``origin: {xyz, rpy}`` (pose of the joint frame in the distal frame of the
previous link, or in the base frame for joint 1; URDF convention
R = Rz(yaw) Ry(pitch) Rx(roll)), ``axis`` (unit vector, default [0, 0, 1]),
``type``, ``stiffness`` (> 0), ``damping`` (>= 0), ``gear_ratio`` (> 0, default 1),
``rotor_inertia`` (>= 0), ``mass`` (>= 0, lumped at the proximal end of its link),
``q0`` (rad).

Rigid link (``rigid: true``): ``length`` (> 0; the distal frame is at (L, 0, 0) in
the link frame) or ``zero_length: true`` (the distal frame is the link frame itself, as
for a URDF link: the next joint's origin is given in the link frame) and EITHER ``mass``
(> 0) with ``com`` (default [0, 0, 0]) and ``inertia`` (about the centre of mass, link
axes; default zero, a point mass) OR ``mass_per_length`` (a uniform slender rod along x).

Flexible link (``rigid: false``, the default): ``length``; the mass as ``density``
with ``area`` OR ``mass_per_length``; the section either from the material,
``youngs_modulus`` E, ``shear_modulus`` G, ``Iy``, ``Iz``, ``J``, ``Ip`` (default
Iy + Iz), or given directly as ``EA``, ``EIy``, ``EIz``, ``GJ``, ``rho_Ip`` (never
both ways for the same quantity); ``modes``; a rigid payload on the distal frame,
either ``payload: {mass, com, inertia}`` (kg; centre of mass in m in the distal frame;
inertia about that centre, distal axes) or the shorthand ``tip_mass`` and
``tip_inertia`` (a payload centred on the tip point).

Mode families (``modes: {bending_y, bending_z, torsion, axial}``, 0 to 20 each)
---------------------------------------------------------------------------
* ``bending_y``: deflection along the link's y axis (bending in its x-y plane),
  stiffness E·Iz (``EIz``).
* ``bending_z``: deflection along the link's z axis (x-z plane), stiffness E·Iy
  (``EIy``).
* ``torsion``: twist about the link's x axis, stiffness G·J (``GJ``), rotary
  inertia per length rho·Ip (``rho_Ip``).
* ``axial``: stretching along x, stiffness E·A (``EA``).

Inertia matrices are written ``[ixx, iyy, izz, ixy, ixz, iyz]`` or as a 3x3 nested
list; ``ixy`` etc. are the off-diagonal entries of the matrix, as in URDF. They
must be symmetric, positive semidefinite and physically possible (each principal
moment at most the sum of the other two), all within 1e-12 relative.

Key paths in messages and in :meth:`RobotSpec.with_values` count list entries from
1, like the coordinates q1, q2: ``joints.1.stiffness`` is the first joint's.

Notes
-----
Files are read by :mod:`flexoc.config._yaml`: YAML floats such as ``2.1e11`` are read as
numbers (plain PyYAML reads them as strings), a key written twice in one mapping is an
error, and files beyond its size limits (aliases expanded) are refused.
"""

from __future__ import annotations

import copy
import difflib
import math
import os
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import (
    AfterValidator,
    BeforeValidator,
    Discriminator,
    Field,
    StrictBool,
    StrictStr,
    Tag,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    WithJsonSchema,
    field_validator,
    model_validator,
)

from flexoc.config._input import InputModel
from flexoc.config._messages import format_validation_error, issue, raise_issues, show
from flexoc.config._yaml import plain, read_yaml
from flexoc.errors import ConfigError

__all__ = [
    "MAX_MODES",
    "PARAMETER_PATHS",
    "UNITS",
    "JointSpec",
    "LinkSpec",
    "RobotSpec",
    "load_robot_spec",
]

MAX_MODES = 20
"""Largest number of modes of one family on one link."""

AXIS_TOLERANCE = 1e-9
"""Allowed deviation of a joint axis norm from 1."""

INERTIA_TOLERANCE = 1e-12
"""Relative tolerance of the inertia checks (symmetry, PSD, triangle inequality)."""

PARAMETER_PATHS = (
    "joints.<i>.stiffness",
    "joints.<i>.damping",
    "joints.<i>.rotor_inertia",
    "joints.<i>.mass",
    "links.<i>.tip_mass",
    "gravity",
)
"""Forms of the entries of ``parameters`` (i counts from 1)."""

UNITS = {
    "gravity": "m/s^2",
    "xyz": "m",
    "rpy": "rad",
    "stiffness": "N·m/rad",
    "damping": "N·m·s/rad",
    "rotor_inertia": "kg·m^2",
    "mass": "kg",
    "q0": "rad",
    "length": "m",
    "com": "m",
    "inertia": "kg·m^2",
    "mass_per_length": "kg/m",
    "density": "kg/m^3",
    "area": "m^2",
    "youngs_modulus": "Pa",
    "shear_modulus": "Pa",
    "Iy": "m^4",
    "Iz": "m^4",
    "J": "m^4",
    "Ip": "m^4",
    "EA": "N",
    "EIy": "N·m^2",
    "EIz": "N·m^2",
    "GJ": "N·m^2",
    "rho_Ip": "kg·m",
    "tip_mass": "kg",
    "tip_inertia": "kg·m^2",
}
"""SI unit of each numeric key, used in messages."""

Vector3 = tuple[float, float, float]
Matrix3 = tuple[Vector3, Vector3, Vector3]


# ============================================================== value types
def _unit(info: ValidationInfo) -> str:
    unit = UNITS.get(info.field_name or "")
    return f" ({unit})" if unit else ""


def _three_entries(value: Any, info: ValidationInfo) -> Any:
    """Require a list of exactly three entries (checked before the numbers)."""
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise issue(f"found {show(value)}; expected a list of 3 numbers{_unit(info)}")
    return value


Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
"""A finite real number; ints are accepted, booleans and strings are not."""
Positive = Annotated[Number, Field(gt=0)]
NonNegative = Annotated[Number, Field(ge=0)]
ModeCount = Annotated[int, Field(strict=True, ge=0, le=MAX_MODES)]
Vec3 = Annotated[tuple[Number, Number, Number], BeforeValidator(_three_entries)]
_SIX_NUMBERS = TypeAdapter(tuple[Number, Number, Number, Number, Number, Number])


def _inertia_matrix(value: Any, info: ValidationInfo) -> Any:
    """Accept ``[ixx, iyy, izz, ixy, ixz, iyz]`` (turned into rows) or 3 rows."""
    if isinstance(value, (list, tuple)) and len(value) == 6:
        ixx, iyy, izz, ixy, ixz, iyz = _SIX_NUMBERS.validate_python(value)
        return ((ixx, ixy, ixz), (ixy, iyy, iyz), (ixz, iyz, izz))
    if isinstance(value, (list, tuple)) and len(value) == 3:
        return value
    raise issue(f"found {show(value)}; expected [ixx, iyy, izz, ixy, ixz, iyz] or a 3x3 nested list{_unit(info)}")


def _physical_inertia(matrix: Matrix3) -> Matrix3:
    """Check symmetry, positive semidefiniteness and the triangle inequality."""
    m = np.array(matrix, dtype=float)
    tol = INERTIA_TOLERANCE * float(np.max(np.abs(m)))
    found = f"found {show(matrix)}"
    if np.max(np.abs(m - m.T)) > tol:
        raise issue(f"{found}; expected a symmetric matrix (kg·m^2)")
    low, mid, high = np.linalg.eigvalsh(m)
    moments = ", ".join(f"{x:.6g}" for x in (low, mid, high))
    if low < -tol:
        raise issue(f"{found} with eigenvalues ({moments}); expected a positive semidefinite inertia matrix (kg·m^2)")
    if low + mid < high - tol:
        raise issue(
            f"{found} with principal moments ({moments}); expected each principal "
            "moment to be at most the sum of the other two (triangle inequality), "
            "as for every physical body"
        )
    return matrix


_ROW3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
Inertia = Annotated[
    tuple[Vec3, Vec3, Vec3],
    BeforeValidator(_inertia_matrix),
    AfterValidator(_physical_inertia),
    WithJsonSchema({"oneOf": [{"type": "array", "items": {"type": "number"}, "minItems": 6, "maxItems": 6},
                              {"type": "array", "items": _ROW3, "minItems": 3, "maxItems": 3}],
                    "description": "[ixx, iyy, izz, ixy, ixz, iyz] or a 3x3 nested list"}),
]
"""Inertia matrix in kg·m^2, as 6 entries or 3x3, physically possible."""

_Issue = tuple[tuple[str, ...], str, Any]  # (location, message, value) for raise_issues

_ZERO3: Vector3 = (0.0, 0.0, 0.0)
_ZERO33: Matrix3 = (_ZERO3, _ZERO3, _ZERO3)


def _diag(a: float, b: float, c: float) -> Matrix3:
    return ((a, 0.0, 0.0), (0.0, b, 0.0), (0.0, 0.0, c))


# ============================================================== input models


class OriginIn(InputModel):
    """Pose of a joint frame: position ``xyz`` (m) and URDF angles ``rpy`` (rad)."""

    xyz: Vec3 = _ZERO3
    """Position of the joint frame in the previous link's distal frame (the base frame for joint 1)."""
    rpy: Vec3 = _ZERO3
    """Roll, pitch, yaw of the joint frame, URDF convention R = Rz(yaw) Ry(pitch) Rx(roll)."""


class JointIn(InputModel):
    """One joint as written in the robot file (see the module docstring)."""

    origin: OriginIn = OriginIn()
    """Pose of the joint frame in the previous link's distal frame (the base frame for joint 1)."""
    axis: Vec3 = (0.0, 0.0, 1.0)
    """Rotation axis in the joint frame, a unit vector."""
    type: Literal["rigid", "flexible"] = "rigid"
    """rigid: one angle q{i}; flexible (Spong): motor angle q{i}_motor and link angle q{i}_link with a spring between
    them."""
    stiffness: Positive | None = Field(None, validate_default=True)
    """Spring stiffness k between motor and link; required for a flexible joint, refused for a rigid one."""
    damping: NonNegative = 0.0
    """Damper c across the spring (flexible joints only)."""
    gear_ratio: Positive = 1.0
    """Gear ratio n between rotor and joint (dimensionless)."""
    rotor_inertia: NonNegative = Field(0.0, validate_default=True)
    """Rotor inertia J_r on the motor side, seen at the joint as n² J_r; > 0 for a flexible joint."""
    mass: NonNegative = 0.0
    """Joint mass, lumped at the proximal end of its link."""
    q0: Number = 0.0
    """Initial (reference) joint angle; motor and link angle of a flexible joint."""

    @field_validator("axis")
    @classmethod
    def _unit_axis(cls, axis: Vector3) -> Vector3:
        norm = math.hypot(*axis)
        if norm == 0.0:
            raise issue(f"found {show(axis)}; expected a unit vector, not zero")
        if abs(norm - 1.0) > AXIS_TOLERANCE:
            unit = [float(f"{a / norm:.12g}") for a in axis]
            raise issue(
                f"found {show(axis)} with norm {norm:.12g}; expected a unit vector "
                f"(norm 1 within {AXIS_TOLERANCE:g}), e.g. {show(unit)}"
            )
        return (axis[0] / norm, axis[1] / norm, axis[2] / norm)

    @field_validator("stiffness")
    @classmethod
    def _spring_iff_flexible(cls, k: float | None, info: ValidationInfo) -> float | None:
        kind = info.data.get("type")
        if kind == "flexible" and k is None:
            raise issue("required key is missing; a flexible joint needs its spring stiffness, a number > 0 (N·m/rad)")
        if kind == "rigid" and k is not None:
            raise issue(
                f"found {show(k)}; a rigid joint has no spring, so it takes no "
                "stiffness; remove it or use type: flexible"
            )
        return k

    @field_validator("rotor_inertia")
    @classmethod
    def _rotor_behind_spring(cls, jr: float, info: ValidationInfo) -> float:
        if info.data.get("type") == "flexible" and jr == 0.0:
            raise issue(
                "found 0 (the default); a flexible joint's motor coordinate q_i1 moves only "
                "through the rotor, so it needs rotor_inertia > 0 (kg·m², reflected as "
                "gear_ratio² · rotor_inertia)"
            )
        return jr

    @field_validator("damping")
    @classmethod
    def _damper_needs_spring(cls, c: float, info: ValidationInfo) -> float:
        if info.data.get("type") == "rigid" and c != 0.0:
            raise issue(
                f"found {show(c)}; joint damping acts across the joint spring "
                "(Spong's model), so a rigid joint has none; remove it or use "
                "type: flexible"
            )
        return c

    def to_spec(self) -> JointSpec:
        """The normalised joint."""
        return JointSpec(
            xyz=self.origin.xyz,
            rpy=self.origin.rpy,
            axis=self.axis,
            flexible=self.type == "flexible",
            stiffness=self.stiffness or 0.0,
            damping=self.damping,
            gear_ratio=self.gear_ratio,
            rotor_inertia=self.rotor_inertia,
            mass=self.mass,
            q0=self.q0,
        )


class ModesIn(InputModel):
    """Number of assumed modes of each family (see the module docstring)."""

    bending_y: ModeCount = 0
    """Bending modes deflecting along the link's y axis (stiffness EIz), 0 to 20."""
    bending_z: ModeCount = 0
    """Bending modes deflecting along the link's z axis (stiffness EIy), 0 to 20."""
    torsion: ModeCount = 0
    """Torsion modes about the link's x axis (stiffness GJ, rotary inertia rho_Ip), 0 to 20."""
    axial: ModeCount = 0
    """Axial (stretching) modes along x (stiffness EA), 0 to 20; kHz for metal links, so stiff equations."""


class _LinkIn(InputModel):
    """Common part of the two kinds of link."""

    _other_kind: ClassVar[str]

    @classmethod
    def key_hint(cls, key: Any) -> str | None:
        if key == "type":
            return "the kind of a link is chosen with rigid: true or rigid: false"
        other = RigidLinkIn if cls is FlexibleLinkIn else FlexibleLinkIn
        if key in other.model_fields and key not in cls.model_fields:
            return f"it belongs to {cls._other_kind}"
        return None


class RigidLinkIn(_LinkIn):
    """A rigid link: length and either explicit mass properties or a slender rod."""

    _other_kind: ClassVar[str] = "flexible links (rigid: false)"

    rigid: Literal[True]
    """true: a rigid link (false or absent: a flexible beam)."""
    length: Positive | None = None
    """Link length L; the distal frame is at (L, 0, 0) in the link frame."""
    zero_length: StrictBool = False
    """true: the distal frame is the link frame itself (as for a URDF link); replaces length."""
    mass: Positive | None = None
    """Link mass (with com and inertia); or give mass_per_length."""
    com: Vec3 | None = None
    """Centre of mass in the link frame (default the origin)."""
    inertia: Inertia | None = None
    """Inertia about the centre of mass, link axes: [ixx, iyy, izz, ixy, ixz, iyz] or 3x3 (default zero)."""
    mass_per_length: Positive | None = None
    """A uniform slender rod along x of this mass per length (instead of mass, com, inertia)."""

    @model_validator(mode="after")
    def _one_length_form(self) -> RigidLinkIn:
        """``length`` (> 0), or ``zero_length: true``: the distal frame is the link frame."""
        if self.zero_length and self.length is not None:
            raise_issues("RigidLinkIn", [(("length",), f"found {show(self.length)} with zero_length: true; give "
                                          "either length (m) or zero_length: true, not both", self.length)])
        if self.zero_length and self.mass_per_length is not None:
            raise_issues("RigidLinkIn", [(("mass_per_length",), f"found {show(self.mass_per_length)} with "
                                          "zero_length: true; a rod of no length has no mass: give mass, com and "
                                          "inertia", self.mass_per_length)])
        if not self.zero_length and self.length is None:
            raise_issues("RigidLinkIn", [(("length",), "required key is missing; give length (m > 0), or "
                                          "zero_length: true for a distal frame at the link frame", None)])
        return self

    @model_validator(mode="after")
    def _one_mass_form(self) -> RigidLinkIn:
        mu = self.mass_per_length
        explicit = " and ".join(k for k in ("mass", "com", "inertia") if getattr(self, k) is not None)
        if mu is not None and explicit:
            message = (
                f"found {show(mu)} together with {explicit}; give either mass (with com and inertia) "
                "or mass_per_length (a uniform slender rod), not both"
            )
            raise_issues("RigidLinkIn", [(("mass_per_length",), message, mu)])
        if self.mass is None and mu is None:
            raise issue(
                "no mass given; a rigid link needs mass (kg, with com and inertia) "
                "or mass_per_length (kg/m, a uniform slender rod)"
            )
        return self

    def to_spec(self) -> LinkSpec:
        """The normalised link (flexible-link quantities are zero)."""
        length = 0.0 if self.zero_length else self.length
        if self.mass_per_length is not None:
            mass = self.mass_per_length * length
            com: Vector3 = (length / 2, 0.0, 0.0)
            rod = mass * length**2 / 12
            inertia = _diag(0.0, rod, rod)
        else:
            mass, com, inertia = self.mass, self.com or _ZERO3, self.inertia or _ZERO33
        return LinkSpec(
            length=length,
            rigid=True,
            mass=mass,
            com=com,
            inertia=inertia,
            mass_per_length=0.0,
            EA=0.0,
            EIy=0.0,
            EIz=0.0,
            GJ=0.0,
            rho_Ip=0.0,
            n_axial=0,
            n_bending_y=0,
            n_bending_z=0,
            n_torsion=0,
            tip_mass=0.0,
            tip_com=_ZERO3,
            tip_inertia=_ZERO33,
        )


# quantity -> the two material keys whose product gives it
_MATERIAL_FORM = {
    "EA": ("youngs_modulus", "area"),
    "EIy": ("youngs_modulus", "Iy"),
    "EIz": ("youngs_modulus", "Iz"),
    "GJ": ("shear_modulus", "J"),
    "rho_Ip": ("density", "Ip"),
}
# how to supply a section quantity, for messages
_SUPPLY = {q: f"give {q}, or {a} and {b}" for q, (a, b) in _MATERIAL_FORM.items()}
_SUPPLY["rho_Ip"] += " (Ip defaults to Iy + Iz)"
# mode family -> section quantities it needs
_MODE_NEEDS = {
    "bending_y": ("EIz",),
    "bending_z": ("EIy",),
    "torsion": ("GJ", "rho_Ip"),
    "axial": ("EA",),
}


class PayloadIn(InputModel):
    """A rigid body carried by the distal frame of a flexible link (gripper, tool, load)."""

    mass: NonNegative
    """Payload mass."""
    com: Vec3 = _ZERO3
    """Payload centre of mass from the tip-section centre, distal frame."""
    inertia: Inertia | None = None
    """Payload inertia about its centre of mass, distal axes: [ixx, iyy, izz, ixy, ixz, iyz] or 3x3."""


class FlexibleLinkIn(_LinkIn):
    """A flexible (Euler-Bernoulli) link; see the module docstring for the keys."""

    _other_kind: ClassVar[str] = "rigid links (rigid: true)"

    rigid: StrictBool = Field(False, json_schema_extra={"const": False})  # rigid: true selects RigidLinkIn
    """false (the default): a flexible Euler–Bernoulli beam with assumed modes."""
    length: Positive
    """Beam length L."""
    density: Positive | None = None
    """Material density, with area (or give mass_per_length)."""
    area: Positive | None = None
    """Cross-section area, with density (and with youngs_modulus for EA)."""
    mass_per_length: Positive | None = None
    """Mass per length mu (instead of density and area)."""
    youngs_modulus: Positive | None = None
    """Young's modulus E, with Iy, Iz (bending) and area (axial); or give EIy, EIz, EA."""
    shear_modulus: Positive | None = None
    """Shear modulus G, with J (torsion); or give GJ."""
    Iy: Positive | None = None
    """Second moment of area about y (bending_z uses E·Iy)."""
    Iz: Positive | None = None
    """Second moment of area about z (bending_y uses E·Iz)."""
    J: Positive | None = None
    """Torsion constant (GJ = G·J)."""
    Ip: Positive | None = None
    """Polar moment of area (rho_Ip = density·Ip); default Iy + Iz."""
    EA: Positive | None = None
    """Axial stiffness (instead of youngs_modulus and area)."""
    EIy: Positive | None = None
    """Bending stiffness about y, used by bending_z (instead of youngs_modulus and Iy)."""
    EIz: Positive | None = None
    """Bending stiffness about z, used by bending_y (instead of youngs_modulus and Iz)."""
    GJ: Positive | None = None
    """Torsional stiffness (instead of shear_modulus and J)."""
    rho_Ip: Positive | None = None
    """Polar mass moment per length (instead of density and Ip)."""
    modes: ModesIn = ModesIn()
    """Number of assumed modes of each family."""
    tip_mass: NonNegative | None = None
    """Point mass on the tip (shorthand for a payload centred on the tip; not with payload)."""
    tip_inertia: Inertia | None = None
    """Inertia of the tip mass about the tip, distal axes: [ixx, iyy, izz, ixy, ixz, iyz] or 3x3."""
    payload: PayloadIn | None = None
    """A rigid body on the distal frame with its centre of mass anywhere (not with tip_mass/tip_inertia)."""

    def section(self, quantity: str) -> float | None:
        """``EA``, ``EIy``, ``EIz``, ``GJ`` or ``rho_Ip``, given or from the material.

        Returns None when neither form is given. ``Ip`` defaults to Iy + Iz.
        """
        direct = getattr(self, quantity)
        if direct is not None:
            return direct
        a, b = (self._factor(key) for key in _MATERIAL_FORM[quantity])
        return a * b if a is not None and b is not None else None

    def _factor(self, key: str) -> float | None:
        if key == "Ip" and self.Ip is None and self.Iy is not None and self.Iz is not None:
            return self.Iy + self.Iz
        return getattr(self, key)

    @property
    def mass_per_length_value(self) -> float:
        """Mass per length in kg/m (valid links only)."""
        if self.mass_per_length is not None:
            return self.mass_per_length
        return self.density * self.area

    @model_validator(mode="after")
    def _consistent(self) -> FlexibleLinkIn:
        raise_issues("FlexibleLinkIn", [*self._mass_issues(), *self._section_issues(), *self._payload_issues()])
        return self

    def _payload_issues(self) -> Iterator[_Issue]:
        """The payload is given once: as ``payload`` or as tip_mass/tip_inertia."""
        if self.payload is None:
            return
        for key in ("tip_mass", "tip_inertia"):
            value = getattr(self, key)
            if value is not None:
                yield ((key,), f"found {show(value)} together with payload; give the tip body either as payload "
                       "(mass, com, inertia) or as tip_mass/tip_inertia (centred on the tip), not both", value)

    def _mass_issues(self) -> Iterator[_Issue]:
        """The mass is density·area or mass_per_length, exactly one of them."""
        mu, density = self.mass_per_length, self.density
        if density is not None and mu is not None:
            message = "give the mass either as density and area or as mass_per_length, not both"
            yield ("mass_per_length",), f"found {show(mu)} together with density; {message}", mu
        elif density is None and mu is None:
            message = "a flexible link needs density (kg/m^3) and area (m^2), or mass_per_length (kg/m)"
            yield (), f"no mass given; {message}", None
        elif density is not None and self.area is None:
            message = "the mass per length is density·area, so give area (m^2) too, or mass_per_length instead"
            yield ("density",), f"found {show(density)} but no area; {message}", density

    def _section_issues(self) -> Iterator[_Issue]:
        """No quantity given twice; every requested mode family has its stiffness."""
        for quantity, (a, b) in _MATERIAL_FORM.items():
            direct = getattr(self, quantity)
            if direct is not None and getattr(self, a) is not None and getattr(self, b) is not None:
                message = f"give {quantity} either directly or as {a}·{b}, not both"
                yield (quantity,), f"found {show(direct)} together with {a} and {b}; {message}", direct
        for family, needs in _MODE_NEEDS.items():
            count = getattr(self.modes, family)
            missing = [q for q in needs if self.section(q) is None]
            if count > 0 and missing:
                supply = " and ".join(f"{q} ({UNITS[q]}; {_SUPPLY[q]})" for q in missing)
                yield ("modes", family), f"found {count}; {family} modes need {supply}", count

    def to_spec(self) -> LinkSpec:
        """The normalised link (mass properties of the undeformed beam filled in)."""
        length, mu = self.length, self.mass_per_length_value
        mass = mu * length
        rod = mass * length**2 / 12
        rho_ip = self.section("rho_Ip") or 0.0
        return LinkSpec(
            length=length,
            rigid=False,
            mass=mass,
            com=(length / 2, 0.0, 0.0),
            inertia=_diag(rho_ip * length, rod, rod),
            mass_per_length=mu,
            EA=self.section("EA") or 0.0,
            EIy=self.section("EIy") or 0.0,
            EIz=self.section("EIz") or 0.0,
            GJ=self.section("GJ") or 0.0,
            rho_Ip=rho_ip,
            n_axial=self.modes.axial,
            n_bending_y=self.modes.bending_y,
            n_bending_z=self.modes.bending_z,
            n_torsion=self.modes.torsion,
            tip_mass=self.payload.mass if self.payload else (self.tip_mass or 0.0),
            tip_com=self.payload.com if self.payload else _ZERO3,
            tip_inertia=(self.payload.inertia if self.payload else self.tip_inertia) or _ZERO33,
        )


_RIGID_TAG, _FLEXIBLE_TAG = "<rigid link>", "<flexible link>"


def _link_kind(value: Any) -> str:
    """``rigid: true`` selects a rigid link; anything else a flexible one."""
    if isinstance(value, RigidLinkIn):
        return _RIGID_TAG
    rigid = value.get("rigid") if isinstance(value, Mapping) else None
    return _RIGID_TAG if rigid is True else _FLEXIBLE_TAG


LinkIn = Annotated[
    Annotated[RigidLinkIn, Tag(_RIGID_TAG)] | Annotated[FlexibleLinkIn, Tag(_FLEXIBLE_TAG)],
    Discriminator(_link_kind),
]


def _non_empty(value: Any, info: ValidationInfo) -> Any:
    """Refuse an empty list of joints or links (checked before the entries)."""
    if isinstance(value, (list, tuple)) and not value:
        raise issue(f"found []; expected at least one {str(info.field_name)[:-1]}")
    return value


class RobotFileIn(InputModel):
    """A whole robot file as written (see the module docstring)."""

    name: Annotated[StrictStr, Field(min_length=1)]
    """Robot name (also the default prefix of exported C code)."""
    gravity: Vec3 = _ZERO3
    """Gravity in the base frame."""
    geometry: Literal["exact", "second_order", "linear"] | None = None
    """Link model of the flexible links: exact (default), second_order (the paper's) or linear."""
    foreshortening: StrictBool | None = None
    """false is the linear geometry (kept for older files); give geometry instead."""
    joints: Annotated[tuple[JointIn, ...], BeforeValidator(_non_empty)]
    """The joints, base to tip; joint i drives link i."""
    links: Annotated[tuple[LinkIn, ...], BeforeValidator(_non_empty)]
    """The links, one per joint: rigid (rigid: true) or flexible beams."""
    parameters: tuple[StrictStr, ...] = ()
    """Key paths of values that become symbolic CasADi parameters p (joints.<i>.stiffness, joints.<i>.damping,
    joints.<i>.rotor_inertia, joints.<i>.mass, links.<i>.tip_mass, gravity)."""

    @field_validator("links")
    @classmethod
    def _one_link_per_joint(cls, links: tuple, info: ValidationInfo) -> tuple:
        joints = info.data.get("joints")
        if joints is not None and len(joints) != len(links):
            raise issue(
                f"found {len(links)} links for {len(joints)} joints; expected one "
                "link per joint (joint i drives link i)"
            )
        return links

    @field_validator("parameters")
    @classmethod
    def _known_parameters(cls, paths: tuple[str, ...], info: ValidationInfo) -> tuple:
        joints, links = info.data.get("joints"), info.data.get("links")
        first: dict[str, int] = {}
        issues = []
        for k, path in enumerate(paths):
            problem = _parameter_problem(path, joints, links)
            if problem is None and path in first:
                problem = f"already listed as parameters.{first[path] + 1}"
            first.setdefault(path, k)
            if problem:
                issues.append(((k,), f"found {show(path)}; {problem}", path))
        raise_issues("parameters", issues)
        return paths

    @model_validator(mode="after")
    def _one_geometry(self) -> RobotFileIn:
        """``foreshortening: false`` is the linear model; it cannot go with another geometry."""
        g, f = self.geometry, self.foreshortening
        if f is not None and g is not None and (g == "linear") == f:
            raise_issues("RobotFileIn", [(("foreshortening",), f"found {f} with geometry: {g}; foreshortening: "
                                          "false is the linear model, true any other: give geometry alone", f)])
        return self

    @property
    def link_geometry(self) -> str:
        """The geometry chosen (``exact`` unless said otherwise)."""
        if self.geometry is not None:
            return self.geometry
        return "linear" if self.foreshortening is False else "exact"

    def to_spec(self, source: str, raw: Mapping[str, Any]) -> RobotSpec:
        """The normalised robot, remembering its input for :meth:`RobotSpec.with_values`."""
        return RobotSpec(
            name=self.name,
            gravity=self.gravity,
            geometry=self.link_geometry,
            joints=tuple(j.to_spec() for j in self.joints),
            links=tuple(link.to_spec() for link in self.links),
            parameters=self.parameters,
            source=source,
            _raw=raw,
        )


_PARAMETER_RE = re.compile(r"(?P<group>joints|links)\.(?P<index>\d+)\.(?P<key>[a-z_]+)|gravity")
_PARAMETER_KEYS = {"joints": ("stiffness", "damping", "rotor_inertia", "mass"), "links": ("tip_mass",)}


def _parameter_problem(path: str, joints: tuple | None, links: tuple | None) -> str | None:
    """What is wrong with one entry of ``parameters`` (None if it is fine).

    Index and joint-kind checks are skipped when the joints or links are invalid.
    """
    match = _PARAMETER_RE.fullmatch(path)
    if not match or (match["key"] and match["key"] not in _PARAMETER_KEYS[match["group"]]):
        known = [
            p.replace("<i>", str(i))
            for p in PARAMETER_PATHS
            for i in range(1, 1 + len((joints if p.startswith("j") else links) or [1]))
        ]
        close = difflib.get_close_matches(path, known, n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        return f"{hint}expected one of {', '.join(PARAMETER_PATHS)} (i counts from 1)"
    if path == "gravity":
        return None
    group, index, key = match["group"], int(match["index"]), match["key"]
    items = joints if group == "joints" else links
    if items is None:
        return None
    if not 1 <= index <= len(items):
        return f"expected an index from 1 to {len(items)} ({group} are numbered from 1)"
    item = items[index - 1]
    if key in ("stiffness", "damping") and item.type != "flexible":
        return f"joint {index} is rigid, so it has no {key}; use type: flexible"
    if key == "tip_mass" and isinstance(item, RigidLinkIn):
        return f"link {index} is rigid; tip_mass exists only on flexible links"
    return None


# ============================================================== normalised spec
@dataclass(frozen=True)
class JointSpec:
    """A validated joint, SI units.

    Attributes
    ----------
    xyz, rpy
        Pose of the joint frame in the previous link's distal frame (base frame for
        joint 1): position in m, roll-pitch-yaw in rad, R = Rz(y) Ry(p) Rx(r).
    axis
        Unit rotation axis in the joint frame.
    flexible
        Whether the joint has a spring between motor and link (Spong's model).
    stiffness, damping
        Spring k in N·m/rad and damper c in N·m·s/rad across it (0.0 if rigid).
    gear_ratio, rotor_inertia
        Gear ratio n (-) and rotor inertia J_r in kg·m^2 on the motor side.
    mass
        Lumped mass in kg at the proximal end of the link.
    q0
        Initial / reference joint angle in rad.
    """

    xyz: Vector3
    rpy: Vector3
    axis: Vector3
    flexible: bool
    stiffness: float
    damping: float
    gear_ratio: float
    rotor_inertia: float
    mass: float
    q0: float

    @property
    def rotor_inertia_reflected(self) -> float:
        """Rotor inertia seen at the joint, n^2·J_r, in kg·m^2."""
        return self.reflect(self.rotor_inertia)

    def reflect(self, rotor_inertia):
        """n^2·J_r: a rotor inertia J_r (kg·m^2; a number or a CasADi symbol) seen at the
        joint through the gear ratio n (paper eq. 13)."""
        return self.gear_ratio**2 * rotor_inertia


@dataclass(frozen=True)
class LinkSpec:
    """A validated link, SI units, link frame at the joint, x along the link.

    Attributes
    ----------
    length
        L in m; the distal frame is at (L, 0, 0).
    rigid
        Link kind.
    mass, com, inertia
        Mass in kg, centre of mass in m and 3x3 inertia about it in kg·m^2 (link
        axes). Always filled; for a flexible link those of the undeformed beam:
        mu·L, (L/2, 0, 0), diag(rho_Ip·L, m·L^2/12, m·L^2/12).
    mass_per_length
        mu in kg/m (0.0 for rigid links).
    EA, EIy, EIz, GJ, rho_Ip
        Axial (N), bending (N·m^2, about y and z), torsional (N·m^2) stiffness and
        polar mass moment per length (kg·m); 0.0 when not given / rigid.
    n_axial, n_bending_y, n_bending_z, n_torsion
        Number of modes per family (bending_y deflects along y, uses EIz;
        bending_z deflects along z, uses EIy).
    tip_mass, tip_com, tip_inertia
        Rigid payload on the distal frame: mass in kg, centre of mass in m (distal
        frame) and 3x3 inertia in kg·m^2 about that centre (distal axes).
    """

    length: float
    rigid: bool
    mass: float
    com: Vector3
    inertia: Matrix3
    mass_per_length: float
    EA: float
    EIy: float
    EIz: float
    GJ: float
    rho_Ip: float
    n_axial: int
    n_bending_y: int
    n_bending_z: int
    n_torsion: int
    tip_mass: float
    tip_com: Vector3
    tip_inertia: Matrix3

    @property
    def n_modes(self) -> int:
        """Total number of elastic coordinates of the link."""
        return self.n_axial + self.n_bending_y + self.n_bending_z + self.n_torsion


@dataclass(frozen=True)
class RobotSpec:
    """A validated robot.

    Attributes
    ----------
    name
        Robot name.
    gravity
        Gravity in m/s^2, base frame.
    geometry
        The link model: ``exact``, ``second_order`` (the paper's) or ``linear`` (no
        foreshortening); see :mod:`flexoc.model.links`.
    joints, links
        Joint i drives link i.
    parameters
        Key paths (1-based) of values to make symbolic CasADi parameters.
    source
        File the robot came from, ``'<dict>'`` for a dict.
    """

    name: str
    """Robot name (also the default prefix of exported C code)."""
    gravity: Vector3
    """Gravity in the base frame."""
    geometry: str
    """Link model of the flexible links: exact (default), second_order (the paper's) or linear."""
    joints: tuple[JointSpec, ...]
    """The joints, base to tip; joint i drives link i."""
    links: tuple[LinkSpec, ...]
    """The links, one per joint: rigid (rigid: true) or flexible beams."""
    parameters: tuple[str, ...]
    """Key paths of values that become symbolic CasADi parameters p (joints.<i>.stiffness, joints.<i>.damping,
    joints.<i>.rotor_inertia, joints.<i>.mass, links.<i>.tip_mass, gravity)."""
    source: str
    _raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def foreshortening(self) -> bool:
        """Whether the axial shortening caused by bending is modelled (every geometry
        but ``linear``)."""
        return self.geometry != "linear"

    def with_values(self, values: Mapping[str, Any]) -> RobotSpec:
        """A new spec with some input values replaced, validated again.

        Parameters
        ----------
        values
            Map from a dotted key path of the robot file, list entries counted
            from 1 (``'joints.1.stiffness'``, ``'links.2.tip_mass'``,
            ``'gravity'``, ``'joints.1.origin.xyz'``), to its new value (numbers,
            lists, numpy values accepted). Missing keys are added.

        Raises
        ------
        ConfigError
            If a path does not lead into the file, or the result is invalid.
        """
        return _spec_from_data(self._raw, self.source, values)


# ============================================================== loading
def load_robot_spec(
    source: str | os.PathLike[str] | Mapping[str, Any],
    *,
    overrides: Mapping[str, Any] | None = None,
) -> RobotSpec:
    """Read, validate and normalise a robot description.

    Parameters
    ----------
    source
        Path of a YAML robot file, or the same content as a dict.
    overrides
        Values replacing those of the file before validation, as for
        :meth:`RobotSpec.with_values`.

    Returns
    -------
    RobotSpec
        The normalised robot (SI units).

    Raises
    ------
    ConfigError
        If the file is missing or unreadable, is not valid YAML, or the robot is
        invalid; the message lists every problem with its 1-based key path.
    """
    if isinstance(source, Mapping):
        data, file = plain(source), "<dict>"
    elif isinstance(source, (str, os.PathLike)):
        data, file = read_yaml(Path(source), kind="robot"), os.fspath(source)
    else:
        raise TypeError(f"source must be a path or a dict, not {type(source).__name__}")
    return _spec_from_data(data, file, overrides)


def _spec_from_data(data: Any, file: str, overrides: Mapping[str, Any] | None) -> RobotSpec:
    if not (isinstance(data, Mapping) and {"name", "joints", "links"} & set(data)):
        # not a robot description at all (a file named by mistake, or on purpose): its
        # content is not quoted, so that no message shows what a foreign file holds
        raise ConfigError(f"invalid robot file {file}: not a robot description; expected a mapping with the keys "
                          "name, joints and links (the file's content is not shown)")
    label = file
    if overrides:
        data, label = _with_overrides(data, overrides, file), f"{file} (with overrides)"
    try:
        robot = RobotFileIn.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, label, units=UNITS)) from None
    return robot.to_spec(source=file, raw=copy.deepcopy(data))


def _with_overrides(data: Any, overrides: Mapping[str, Any], file: str) -> Any:
    """Copy of ``data`` with the values at the dotted 1-based paths replaced."""
    data = plain(data)
    for path, value in overrides.items():
        # geometry and foreshortening name the same choice: an override of one replaces both
        other = {"geometry": "foreshortening", "foreshortening": "geometry"}.get(path)
        if other and isinstance(data, dict):
            data.pop(other, None)
        problem = _set_path(data, path, plain(value))
        if problem:
            raise ConfigError(f"invalid override {show(path)} for robot file {file}: {problem}")
    return data


def _set_path(data: Any, path: Any, value: Any) -> str | None:
    """Set ``value`` at a dotted 1-based ``path`` of ``data``; the problem, if any.

    Missing keys of mappings are created (as mappings when the path goes on).
    """
    if not isinstance(path, str) or not path:
        return "expected a dotted key path such as 'joints.1.stiffness'"
    keys = path.split(".")
    node = data
    for depth, key in enumerate(keys):
        where = ".".join(keys[:depth]) or "the top level"
        if isinstance(node, list):
            if not key.isdigit() or not 1 <= int(key) <= len(node):
                return f"{where} has {len(node)} entries (numbered from 1); found {show(key)}"
            key = int(key) - 1
        elif not isinstance(node, dict):
            return f"{where} is {show(node)}, not a mapping or a list"
        if depth == len(keys) - 1:
            node[key] = value
        elif isinstance(node, dict):
            node = node.setdefault(key, {})
        else:
            node = node[key]
    return None
