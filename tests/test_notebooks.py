"""The notebooks are tutorials: stored, executed outputs (nbmake re-executes them in the test
run; refresh the stored outputs with ``jupyter execute --inplace notebooks/NAME.ipynb``; each notebook
starts with ``%matplotlib inline`` so that its figures are stored even under ``MPLBACKEND=Agg``), the
public API only, paths that work from any folder (``flexoc.data(name)``), each study loaded
from its problem file, assertions on the key figures, cell ids, and printed numbers without
``np.float64(...)``."""

import ast
import re
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
OWNED_ELSEWHERE = {}
NOTEBOOKS = [pytest.param(p, marks=pytest.mark.xfail(strict=True, reason=OWNED_ELSEWHERE[p.name]))
             if p.name in OWNED_ELSEWHERE else p for p in sorted((ROOT / "notebooks").glob("*.ipynb"))]


def code_cells(path):
    return [c for c in nbformat.read(path, as_version=4).cells if c.cell_type == "code"]


def private_imports(source: str) -> list[str]:
    """Underscore names reached in flexoc: ``from flexoc.x import _y``, ``import flexoc._x``,
    ``flexoc.x._y`` in an expression."""
    found = []
    python = "\n".join("" if line.lstrip().startswith(("%", "!")) else line for line in source.splitlines())
    for node in ast.walk(ast.parse(python)):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("flexoc"):
            parts = node.module.split(".") + [a.name for a in node.names]
            found += [f"from {node.module} import {a.name}" for a in node.names if any(p.startswith("_") for p in
                                                                                     parts)]
        elif isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.startswith("flexoc") and "._" in a.name]
    found += re.findall(r"\bflexoc(?:\.\w+)*\._\w+", source)
    return list(dict.fromkeys(found))


def place_dependent_paths(source: str) -> list[str]:
    """String literals naming repository files relative to a working folder."""
    return [s for s in re.findall(r"""["']([^"'\n]*)["']""", source)
            if re.search(r"(^|/)(\.\./|configs/|problems/)", s) or s.startswith("notebooks/")]


def test_the_checks_catch_what_they_look_for():
    assert private_imports("from flexoc.problems import _piecewise_linear") == [
        "from flexoc.problems import _piecewise_linear"]
    assert private_imports("import flexoc._common") == ["flexoc._common"]
    assert private_imports("x = flexoc.solvers.inverse._grid(1)") == ["flexoc.solvers.inverse._grid"]
    assert not private_imports("from flexoc.solvers.tasks import Circle\nimport flexoc")
    assert place_dependent_paths('C = "../configs/paper_single_link.yaml"') == ["../configs/paper_single_link.yaml"]
    assert place_dependent_paths('flexoc.load_problem("problems/x.yaml")') == ["problems/x.yaml"]
    assert not place_dependent_paths('flexoc.data("paper_single_link")')


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_a_tutorial(path):
    nb = nbformat.read(path, as_version=4)
    cells = nb.cells
    assert all("id" in c for c in cells), "cells without an id"
    code = [c for c in cells if c.cell_type == "code"]
    source = "\n".join(c.source for c in code)
    assert not private_imports(source), f"private names: {private_imports(source)}"
    assert not place_dependent_paths(source), (f"paths that depend on the working folder: "
                                               f"{place_dependent_paths(source)}; use flexoc.data(name)")
    assert all(c.execution_count for c in code), ("outputs not stored: run "
                                                  f"`jupyter execute --inplace notebooks/{path.name}`")
    outputs = [o for c in code for o in c.outputs]
    assert not [o for o in outputs if o.get("output_type") == "error"], "a stored output is an error"
    text = "\n".join(str(o.get("text", "")) + str(o.get("data", {}).get("text/plain", "")) for o in outputs)
    assert "np.float64(" not in text, "printed numbers show as np.float64(...): convert with float()"
    assert any(o.get("data", {}).get("image/png") for o in outputs), "no stored figure"
    assert "assert " in source, "the notebook asserts nothing about its figures"


STUDIES = {"paper_single_link.ipynb": ["paper_single_link_stiffness", "paper_single_link_damping",
                                       "paper_single_link_stiffness_sweep"],
           "paper_three_link_control.ipynb": ["paper_three_link_circle", "paper_three_link_circle_damped"]}


@pytest.mark.parametrize("name, problems", STUDIES.items())
def test_each_study_loads_its_problem_file(name, problems):
    source = "\n".join(c.source for c in code_cells(ROOT / "notebooks" / name))
    assert "flexoc.load_problem(flexoc.data(" in source or "flexoc.sweep(flexoc.data(" in source
    for problem in problems:
        assert f'"{problem}"' in source, f"{name} does not load problems/{problem}.yaml"
