"""The imports inside ``envs`` point one way: the generic base (every module outside a task's
folder ``envs/tasks/<task>/``) imports no task, so a second task adds a folder and edits none of
it. ``envs/__init__.py`` is where the ids are registered: it alone imports the task. Every script
with a ``main`` is a console script and imports the installed packages (no ``sys.path`` edit); no
module of the packages is over 400 lines."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENVS = ROOT / "envs"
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


def _defines_main(path: Path) -> bool:
    tree = ast.parse(path.read_text())
    return any(isinstance(node, ast.FunctionDef) and node.name == "main" for node in tree.body)


def test_every_script_with_a_main_is_a_console_script():
    section = (ROOT / "pyproject.toml").read_text().split("[project.scripts]")[1].split("\n[")[0]
    declared = dict(re.findall(r'^([\w-]+) = "([\w.:]+)"$', section, re.MULTILINE))
    scripts = {
        f"{path.parent.name}.{path.stem}:main"
        for folder in ("train", "scripts", "benchmarks")
        for path in (ROOT / folder).glob("*.py")
        if _defines_main(path)
    }
    assert set(declared.values()) == scripts
    for name, target in declared.items():
        assert name == "impedance-" + target.split(".")[1].removesuffix(":main").replace("_", "-")
    for folder in ("scripts", "benchmarks"):  # importable as packages, for the console scripts
        assert (ROOT / folder / "__init__.py").is_file()


def test_no_script_edits_sys_path():
    for folder in ("envs", "agents", "train", "human_prior", "scripts", "benchmarks"):
        for path in (ROOT / folder).rglob("*.py"):
            code = path.read_text()
            # study_speed.py's child runs another checkout's code: its sys.path picks which
            assert "sys.path.insert" not in code or path.name == "study_speed.py", path


def test_no_module_is_over_400_lines():
    for folder in ("envs", "agents", "train", "human_prior"):
        for path in (ROOT / folder).rglob("*.py"):
            lines = len(path.read_text().splitlines())
            assert lines <= 400, f"{path.relative_to(ROOT)}: {lines} lines"
