"""The imports inside ``envs`` point one way: the generic base (every module outside a task's
folder ``envs/tasks/<task>/``) imports no task, so a second task adds a folder and edits none of
it. ``envs/__init__.py`` is where the ids are registered: it alone imports the task."""

from __future__ import annotations

import ast
from pathlib import Path

ENVS = Path(__file__).resolve().parents[1] / "envs"
TASKS = ENVS / "tasks"


def _imported_modules(path: Path) -> set[str]:
    """Every module a file imports (``from a.b import c`` counts as ``a.b`` and ``a.b.c``)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def test_the_base_imports_no_task():
    tasks = {p.name for p in TASKS.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    assert "peg_in_hole" in tasks
    base = [
        path
        for path in ENVS.rglob("*.py")
        if path != ENVS / "__init__.py" and not any(TASKS / t in path.parents for t in tasks)
    ]
    assert ENVS / "impedance_env.py" in base and ENVS / "config.py" in base
    for path in base:
        for module in _imported_modules(path):
            parts = module.split(".")
            assert parts[:2] != ["envs", "tasks"] or parts[2:3] in ([], ["base"]), (
                f"{path.relative_to(ENVS.parent)} imports the task module {module}"
            )
