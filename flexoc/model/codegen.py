"""Compile CasADi Functions to native code with the system C compiler."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from ..errors import ModelError

DEFAULT_FLAGS = ("-O3", "-ffp-contract=off", "-fPIC", "-shared")


def c_compiler() -> str:
    """Path of the C compiler (``$CC``, else cc/gcc/clang on PATH)."""
    for cand in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    raise ModelError("no C compiler found (set $CC or install gcc) — needed to compile CasADi Functions")


def compile_function(fn: ca.Function, directory: str | os.PathLike | None = None,
                     flags: tuple[str, ...] = DEFAULT_FLAGS, *, with_jacobian: bool = False) -> ca.Function:
    """Generate C for ``fn``, compile it into a shared library and load it back as a
    casadi.Function with the same signature.

    With ``with_jacobian`` the library also holds ``jac_<name>``, the Jacobian of every
    output with respect to every input, which CasADi then uses for derivatives (as the
    SUNDIALS integrators need). The library is cached by a hash of the generated source
    and flags in ``directory`` (default: a per-user cache folder), so a second call with
    the same graph is instant.
    """
    directory = Path(directory) if directory else Path(tempfile.gettempdir()) / f"flexoc-cache-{os.getuid()}"
    directory.mkdir(parents=True, exist_ok=True)
    name = fn.name()
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        cg.add(fn)
        if with_jacobian:
            cg.add(fn.jacobian())
        cg.generate(tmp + os.sep)
        src = Path(tmp, f"{name}.c").read_text()
    digest = hashlib.sha1((src + " ".join(flags)).encode()).hexdigest()[:16]
    lib = directory / f"{name}_{digest}.so"
    if not lib.exists():
        c_path = directory / f"{name}_{digest}.c"
        c_path.write_text(src)
        tmp_lib = directory / f".{name}_{digest}.{os.getpid()}.so"
        proc = subprocess.run([c_compiler(), *flags, str(c_path), "-o", str(tmp_lib), "-lm"],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise ModelError(f"compiling {name} failed:\n{proc.stderr[-2000:]}")
        os.replace(tmp_lib, lib)
    return ca.external(name, str(lib))
