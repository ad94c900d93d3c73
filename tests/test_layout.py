"""Project-wide rules checked on the source: scripts and tests import the installed package,
never a path hack; every script ends in the shared one-line error handler; no module of
pursuit_env or planners imports one that imports it back (imports inside functions included)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted((ROOT / "scripts").glob("*.py"))


def test_no_sys_path_hacks_anywhere():
    hits = [
        f"{p.relative_to(ROOT)}:{i}"
        for folder in ("scripts", "tests", "planners", "pursuit_env")
        for p in sorted((ROOT / folder).rglob("*.py"))
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if re.search(r"sys\.path\.(insert|append)", line) and p.name != "test_layout.py"
    ]
    assert hits == []


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_every_script_reports_errors_in_one_line(script: Path):
    src = script.read_text()
    assert "run_cli(main)" in src and "add_debug_flag(" in src


# -- no import cycles between the project's modules ---------------------------------------------
PACKAGES = ("pursuit_env", "planners")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _import_graph() -> dict[str, set[str]]:
    """Module -> the project's modules it imports, from every ``import`` statement anywhere in
    its source (top level, inside functions and classes, under ``if TYPE_CHECKING``).

    ``from P import X`` is an import of the module ``P.X`` where that is a module, else of
    ``P`` (the names of a package come from its ``__init__``); a package's ``__init__`` is not
    counted as imported by its submodules (Python runs it first, but it cannot import them back
    half-done through that).
    """
    import ast

    files = {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*anchor, base] if base else anchor)
                targets = [
                    f"{base}.{a.name}" if f"{base}.{a.name}" in files else base for a in node.names
                ]
            else:
                continue
            for target in targets:
                while target and target not in files:  # import a.b.c -> the module a.b.c
                    target = target.rpartition(".")[0]
                if target and target != name:
                    deps.add(target)
        graph[name] = deps
    return graph


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                return [*stack[stack.index(dep) :], dep]
            if dep not in state and (cycle := visit(dep)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_the_import_graph_sees_imports_inside_functions() -> None:
    graph = _import_graph()
    assert "pursuit_env.vector" in graph["pursuit_env.pursuit_v0"]  # imported inside a function
    assert "planners.ompl_backend" in graph["planners.rrt"]  # under TYPE_CHECKING / in methods
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_module_imports_one_that_imports_it_back() -> None:
    """No cycle in the import graph of pursuit_env and planners, counting the imports inside
    functions (a lazy import hides a cycle from the interpreter, not from the design)."""
    cycle = _find_cycle(_import_graph())
    assert cycle is None, " -> ".join(cycle or [])


# -- docstrings state contracts; measured figures belong in results/ ----------------------------
MEASURED = re.compile(
    r"\d[\d,.]*\s?(µs|us|ms|ns)\b"  # a timing
    r"|\d[\d,.]*\s?(plans|steps|decisions|episodes|calls)/s\b"  # a rate
    r"|\d[\d.]*\s?[x×]\s(faster|slower|quicker)"  # a speed-up
    r"|\b(none|no \w+) in [\d,]{3,}"  # a count over a run ("none in 1,000 pairs")
    r"|\babout \d[\d.]*\s?%",  # a measured share
    re.IGNORECASE,
)


def test_docstrings_state_contracts_not_measurements() -> None:
    """A docstring of pursuit_env or planners says what the code guarantees, not what one run
    measured (timings, rates, speed-ups, counts over a run: those go to results/, checked or
    not by a test)."""
    import ast

    hits = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(
                    node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)
                ):
                    doc = ast.get_docstring(node, clean=False) or ""
                    hits += [
                        f"{path.relative_to(ROOT)}: {getattr(node, 'name', '<module>')}: {m[0]!r}"
                        for m in MEASURED.finditer(doc)
                    ]
    assert hits == []


def test_no_test_imports_conftest() -> None:
    """Plain helpers live in tests/helpers.py (``from helpers import ...``); conftest.py holds
    the fixtures and hooks, a plugin that pytest loads itself and that tests do not import."""
    import ast

    hits = []
    for path in sorted((ROOT / "tests").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else []
            )
            if "conftest" in names:
                hits.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert hits == []


def test_the_readme_layout_table_names_every_module():
    """Every module of the packages and every script appears (in backticks) in the README's
    layout table, and the table names no module that does not exist."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    table = readme[readme.index("## Layout") : readme.index("\nExtras:")]
    named = set(re.findall(r"`([a-z_0-9]+\.py)`", table))
    have = {
        p.name
        for d in (
            "pursuit_env",
            "planners",
            "planners/agent",
            "planners/experiments",
            "planners/paths",
            "scripts",
        )
        for p in (ROOT / d).glob("*.py")
        if p.name != "__init__.py"
    }
    assert have - named == set(), "modules missing from the README's layout table"
    assert named - have - {"helpers.py", "conftest.py"} == set(), (
        "the table names modules that do not exist"
    )


def test_only_the_ompl_backend_imports_ompl() -> None:
    """planners/ompl_backend.py is the one module of the packages and scripts that imports
    OMPL (measurements of OMPL itself go through it too)."""
    import ast

    hits = []
    for folder in ("pursuit_env", "planners", "scripts"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                names = (
                    [a.name for a in node.names]
                    if isinstance(node, ast.Import)
                    else [node.module or ""]
                    if isinstance(node, ast.ImportFrom)
                    else []
                )
                if any(n == "ompl" or n.startswith("ompl.") for n in names):
                    hits.append(str(path.relative_to(ROOT)))
    assert sorted(set(hits)) == ["planners/ompl_backend.py"]
