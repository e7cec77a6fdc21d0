"""Command line: ``flexoc run | sweep | check | info | export | schema`` — thin clients of the Python API.

Exit codes: 0 success, 1 a numerical failure (a solver failed, or a result is implausible),
2 invalid input (the message names file, key and expectation), 130 interrupted (Ctrl-C or
SIGTERM). See ``docs/guarantees.md``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import ConfigError, ModelError, SolverError

DESCRIPTION = "flexoc: dynamics, simulation and optimal control of robots with flexible joints and links."

#: what each problem kind does, for the help text (the kinds themselves: flexoc.config.problem.KINDS)
KIND_HELP = {
    "simulate": "forward simulation of one or more cases, or a parameter sweep (flexoc sweep)",
    "inverse": "joint torques that make the robot follow a task (DAE inverse dynamics)",
    "ocp": "optimal control: torques minimising a cost under bounds and paths (IPOPT)",
    "campbell": "natural frequencies about steady spins of a joint (a Campbell diagram)",
    "robustness": "torques designed six ways (rigid, ZV, ZVD, EI, nominal, robust OCP) replayed on plants that are off",
}


def _epilog() -> str:
    from .config.problem import KINDS

    kinds = "\n".join(f"  {kind:<10s} {KIND_HELP.get(kind, '')}" for kind in KINDS)
    return f"problem kinds (the `kind` key of a problem file):\n{kinds}\n" + EPILOG


EPILOG = """\

exit codes:
  0    success
  1    a numerical failure: a solver failed or a result is implausible (see summary.json, run.json)
  2    invalid input: the message names the file, the key, the value and what is expected
       (or a file that cannot be read or written)
  130  interrupted by Ctrl-C or SIGTERM: what was written is marked incomplete

every output folder holds one run, with a manifest run.json saying its state and files;
limits (output size, sweep cases, wall time per case) are keys of a problem's `limits`
section and can be raised with --set limits.<key>=<value>.
"""


def _read(path):
    """A YAML file's content through the one reader (errors name the file and line)."""
    from .config._yaml import read_yaml

    return read_yaml(path, kind="YAML")


def _robot(path, flex=None):
    from .config.problem import looks_like_problem
    from .model.load import load_robot
    from .runners.checks import check_robot

    if flex is not None or _is_urdf(path):
        robot = load_robot(path, flex=flex)
        check_robot(robot)
        return robot
    data = _read(path)
    if looks_like_problem(data):
        run = "flexoc sweep" if "sweep" in data else "flexoc run"
        raise ConfigError(f"{path} is a problem file (it has keys only problem files have, such as kind or robot); "
                          f"this command takes a robot file, e.g. the one its 'robot' key names — or use: {run} {path}")
    robot = load_robot(path)
    check_robot(robot)             # the same check as flexoc check (a joint without inertia about its axis)
    return robot


def _check_one(path, allow_outside: bool) -> str:
    """Check one robot or problem file as `flexoc run` would; the "ok" line."""
    from .config import load_robot_spec
    from .config.problem import load_problem, looks_like_problem

    if _is_urdf(path) or _is_sidecar(path) or not looks_like_problem(_read(path)):
        if _is_urdf(path) or _is_sidecar(path):
            from .config.urdf import load_urdf_spec, urdf_of_sidecar

            spec = load_urdf_spec(path) if _is_urdf(path) else load_urdf_spec(urdf_of_sidecar(path), path)
        else:
            spec = load_robot_spec(path)
        from .runners.checks import built_robot, check_robot

        check_robot(built_robot(spec))
        kinds = ", ".join("flexible" if j.flexible else "rigid" for j in spec.joints)
        modes = sum(lk.n_modes for lk in spec.links)
        return (f"ok: {path}: robot {spec.name!r}, {len(spec.joints)} joint(s) ({kinds}), "
                f"{modes} modal coordinate(s)")
    prob = load_problem(path, allow_outside=allow_outside)
    if getattr(prob, "sweep", None) is not None:
        from .runners.sweeps import load_sweep

        plan = load_sweep(path, allow_outside=allow_outside)
        what = (f"sweep ({plan.spec.method}) of {len(plan.cases)} cases over {', '.join(plan.paths)}; "
                f"parametric: {', '.join(plan.parametric) or 'none'}; metrics: "
                + ", ".join(f"{n} ({u})" for n, u in plan.metrics))
    else:
        from .runners.checks import check_problem

        check_problem(prob)
        if hasattr(prob, "cases"):
            what = f"{len(prob.cases)} case(s): " + ", ".join(c.name for c in prob.cases)
        else:
            what = f"robot {prob.robot_spec.name!r}"
    return f"ok: {path}: {prob.kind} problem {prob.name!r}, {what}"


def _is_urdf(path) -> bool:
    return str(path).lower().endswith(".urdf")


def _is_sidecar(path) -> bool:
    return str(path).lower().endswith((".flex.yaml", ".flex.yml"))


def cmd_check(args) -> int:
    status = 0
    for path in args.files:
        try:
            print(_check_one(path, args.allow_outside))
        except (ConfigError, ModelError) as exc:
            print(str(exc), file=sys.stderr)
            status = 2
    return status


def cmd_info(args) -> int:
    import numpy as np

    robot = _robot(args.robot, args.flex)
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
        except (ModelError, np.linalg.LinAlgError) as exc:
            out.append(f"  motors {motors}: not available: {exc}")
    print("\n".join(out))
    return 0


def cmd_export(args) -> int:
    robot = _robot(args.robot, args.flex)
    paths = robot.export_c(args.out, prefix=args.prefix)
    for p in paths:
        print(f"wrote {p}")
    return 0


def parse_sets(items) -> dict:
    """``KEY=VALUE`` strings of ``--set`` as {key: value}, each value read as YAML by the one
    reader (``5``, ``1e-6``, ``[0, 0, -9.81]``, ``true``)."""
    from .config._messages import show
    from .config._yaml import parse_yaml

    values = {}
    for item in items or []:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"--set {show(item)}: expected KEY=VALUE, e.g. --set t_final=5 or "
                              "--set joints.1.stiffness=200")
        values[key] = parse_yaml(raw, source=f"--set {key}", kind="value")
    return values


def cmd_run(args) -> int:
    from .runners import run_problem

    print(f"flexoc run {args.problem}")
    summary = run_problem(args.problem, out_dir=args.out, overrides=parse_sets(args.set),
                          progress=not args.quiet, allow_outside=args.allow_outside)
    if not summary["success"]:
        if "cases" in summary:
            failed = [n for n, c in summary["cases"].items() if not c["success"]]
            print(f"solver failure in case(s) {', '.join(failed)}; their partial results are marked "
                  ".incomplete", file=sys.stderr)
        else:
            reason = summary.get("ocp", {}).get("message") or "see summary.json"
            print(f"solver failure or unverified result: {reason}", file=sys.stderr)
        return 1
    return 0


def cmd_sweep(args) -> int:
    from ._common import interruptible
    from .runners.outputs import check_out_dir
    from .runners.sweeps import load_sweep, run_sweep

    print("flexoc " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["sweep"] else f"flexoc sweep {args.problem}")
    with interruptible():
        plan = load_sweep(args.problem, overrides=parse_sets(args.set), allow_outside=args.allow_outside)
        out = args.out or Path("out") / plan.name
        check_out_dir(out, kind="sweep")
        result = run_sweep(plan, out, workers=args.workers, scheduler=args.scheduler, resume=not args.fresh,
                           retry_failed=args.retry_failed, progress=not args.quiet)
    bad = result.counts["failed"] + result.counts["invalid"]
    if bad:
        print(f"{bad} of {len(plan.cases)} cases did not give results; see the status and message columns of "
              f"{out / 'sweep.csv'}", file=sys.stderr)
    return 0


def cmd_schema(args) -> int:
    import json

    if args.markdown is not None:
        from .docs import write_reference

        for path in write_reference(args.markdown):
            print(f"wrote {path}")
        return 0
    from .config.schema import json_schema

    print(json.dumps(json_schema(args.format), indent=2, ensure_ascii=False))
    return 0


def _add_common(p, *, out_help: str) -> None:
    p.add_argument("problem", type=Path)
    p.add_argument("--out", type=Path, default=None, help=out_help)
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a problem key (t_final=5, solver.rtol=1e-6, limits.max_wall_time=600) or a robot "
                        "value for every case (joints.1.stiffness=200); repeatable")
    p.add_argument("--allow-outside", action="store_true",
                   help="read robot and table files outside the problem's project and the working directory")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    epilog = _epilog()
    parser = argparse.ArgumentParser(prog="flexoc", description=DESCRIPTION, epilog=epilog,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    from . import __version__

    parser.add_argument("--version", action="version", version=f"flexoc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("run", help="run a problem file (simulate, inverse, ocp, campbell, robustness): CSV files, "
                                   "summary.json, figures", epilog=epilog,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_common(p, out_help="output folder (default out/<problem name>); a new or empty folder, or one of an "
                            "earlier run, which this run replaces")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("sweep", help="run a problem's parameter sweep (on Dask): one table row per case, figures; "
                                     "resumable", epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_common(p, out_help="output folder (default out/<problem name>); a sweep resumes from its table there")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None,
                       help="worker processes of a local Dask cluster (default: one per core); 1 runs in this "
                            "process without Dask")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="submit to an existing Dask cluster (e.g. tcp://10.0.0.5:8786)")
    p.add_argument("--fresh", action="store_true", help="start over instead of resuming from the table in --out")
    p.add_argument("--retry-failed", action="store_true", help="when resuming, run the failed cases again")
    p.set_defaults(func=cmd_sweep)
    p = sub.add_parser("check", help="validate robot and problem files as `run` does, without running "
                                     "(exit 0 valid, 2 invalid)")
    p.add_argument("files", nargs="+", type=Path)
    p.add_argument("--allow-outside", action="store_true",
                   help="accept robot and table files outside the problem's project and the working directory")
    p.set_defaults(func=cmd_check)
    flex_help = "flexibility side-car of a URDF robot (see docs/urdf.md)"
    p = sub.add_parser("info", help="print coordinates, masses and natural frequencies of a robot")
    p.add_argument("robot", type=Path)
    p.add_argument("--flex", type=Path, default=None, help=flex_help)
    p.set_defaults(func=cmd_info)
    p = sub.add_parser("export", help="write the robot's CasADi Functions as C code with a header")
    p.add_argument("robot", type=Path)
    p.add_argument("--flex", type=Path, default=None, help=flex_help)
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--prefix", default=None, metavar="NAME",
                   help="start of every exported C symbol (default: the robot's name and _; '' for none)")
    p.set_defaults(func=cmd_export)
    from .config.schema import FORMATS

    formats = [*FORMATS, "problem"]
    p = sub.add_parser("schema", help="print the JSON Schema of a file format (for editors), or write the "
                                      "Markdown reference of every format")
    p.add_argument("format", nargs="?", choices=formats, default="problem",
                   help=f"{', '.join(formats)} (default problem: any problem file)")
    p.add_argument("--markdown", type=Path, default=None, metavar="DIR",
                   help="write the reference (one page and one schema per format) into DIR, e.g. docs/reference")
    p.set_defaults(func=cmd_schema)
    return parser


def main(argv=None) -> int:
    """Run the command line; the exit code (see the module docstring)."""
    args = build_parser().parse_args(argv)
    from ._common import Interrupted

    try:
        return args.func(args)
    except (ConfigError, ModelError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SolverError as exc:
        print(f"solver failure: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:             # a file that cannot be read or written (permissions, a full disk)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: cannot read or write {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except Interrupted as exc:
        print(str(exc) or "interrupted", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
