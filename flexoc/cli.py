"""Command line: ``flexoc check | info | export`` — thin clients of the Python API.

Exit codes: 0 success, 2 invalid input (the message names file, key and expectation),
1 a numerical failure.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import ConfigError, ModelError, SolverError


def _robot(path):
    from .robot_io import load_robot

    return load_robot(path)


def cmd_check(args) -> int:
    from .config import load_robot_spec

    status = 0
    for path in args.files:
        try:
            spec = load_robot_spec(path)
        except ConfigError as exc:
            print(str(exc), file=sys.stderr)
            status = 2
            continue
        kinds = ", ".join("flexible" if j.flexible else "rigid" for j in spec.joints)
        modes = sum(lk.n_modes for lk in spec.links)
        print(f"ok: {path}: robot {spec.name!r}, {len(spec.joints)} joint(s) ({kinds}), "
              f"{modes} modal coordinate(s)")
    return status


def cmd_info(args) -> int:
    import numpy as np

    robot = _robot(args.robot)
    out = [f"robot {robot.name!r} ({args.robot})", f"  {robot.nq} coordinates, {robot.nu} joint torque(s)",
           "", "coordinates (q):"]
    for k, (name, what, unit) in enumerate(robot.coordinate_info()):
        out.append(f"  {k:3d}  {name:<10s} {what} [{unit}]")
    out += ["", "masses (kg):"]
    out += [f"  {k:<8s} {v:.6g}" for k, v in robot.masses().items() if v or k == "total"]
    if robot.parameters:
        out += ["", "symbolic parameters (p):"]
        out += [f"  {n} = {v:.6g}" for n, v in zip(robot.parameters, robot.p0)]
    lf = robot.link_frequencies()
    if lf:
        out += ["", "clamped-free frequencies of each flexible link alone (Hz):"]
        out += [f"  link {i} {fam} {k}: {f:.6g}" for i, fam, k, f in lf]
    out += ["", "natural frequencies of the robot about q0, static equilibrium (Hz):"]
    for motors in ("locked", "free"):
        try:
            f = robot.natural_frequencies(motors=motors)
            shown = np.array2string(f, precision=5, max_line_width=100)
            out.append(f"  motors {motors}: {shown}")
        except ModelError as exc:
            out.append(f"  motors {motors}: not available: {exc}")
    print("\n".join(out))
    return 0


def cmd_export(args) -> int:
    robot = _robot(args.robot)
    paths = robot.export_c(args.out)
    for p in paths:
        print(f"wrote {p}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="flexoc", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("check", help="validate robot files (exit 0 valid, 2 invalid)")
    p.add_argument("files", nargs="+", type=Path)
    p.set_defaults(func=cmd_check)
    p = sub.add_parser("info", help="print coordinates, masses and natural frequencies of a robot")
    p.add_argument("robot", type=Path)
    p.set_defaults(func=cmd_info)
    p = sub.add_parser("export", help="write the robot's CasADi Functions as C code with a header")
    p.add_argument("robot", type=Path)
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.set_defaults(func=cmd_export)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, ModelError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SolverError as exc:
        print(f"solver failure: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
