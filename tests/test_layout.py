"""Project-wide rules checked on the source: scripts and tests import the installed package,
never a path hack; every script ends in the shared one-line error handler; no module of
pursuit_env or planners imports one that imports it back (imports inside functions included);
no compiled kernel takes over 10 parameters and no class of planners spans over 200 lines."""

from __future__ import annotations

import ast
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


# -- size limits: compiled kernels take bundles, a class is one concern -------------------------
MAX_KERNEL_PARAMS = 10  # a kernel with more takes bundles (CityArrays, a batch-state NamedTuple)
MAX_CLASS_LINES = 200  # a class over this is several classes
_JIT = ("njit", "jit")


def _package_files(*packages: str) -> list[Path]:
    return [p for pkg in packages for p in sorted((ROOT / pkg).rglob("*.py"))]


def _label(path: Path) -> str:
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def _compiled_functions(tree: ast.Module) -> list[ast.FunctionDef | ast.AsyncFunctionDef]:
    """The functions of a module that numba compiles: decorated with ``njit`` or ``jit`` in any
    form (``@njit``, ``@numba.njit``, ``@nb.jit(...)``, ``@fast`` after ``from numba import
    njit as fast``; nested functions included) or passed to one (``numba.njit(f)``,
    ``numba.njit(cache=True)(f)``)."""
    bare = set(_JIT)  # the plain names bound to numba's jit decorators
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "numba":
            bare |= {a.asname or a.name for a in node.names if a.name in _JIT}

    def is_jit(expr: ast.expr) -> bool:
        target = expr.func if isinstance(expr, ast.Call) else expr  # @njit(cache=True)
        if isinstance(target, ast.Attribute):  # @numba.njit, @nb.jit
            return target.attr in _JIT
        return isinstance(target, ast.Name) and target.id in bare

    wrapped = {  # numba.njit(f), numba.njit(cache=True)(f): f
        arg.id
        for node in ast.walk(tree)
        if isinstance(node, ast.Call) and is_jit(node.func)
        for arg in node.args
        if isinstance(arg, ast.Name)
    }
    return [
        node
        for node in ast.walk(tree)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
        and (any(is_jit(d) for d in node.decorator_list) or node.name in wrapped)
    ]


def _parameter_count(f: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    a = f.args
    starred = (a.vararg is not None) + (a.kwarg is not None)
    return len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + starred


def oversized_kernels(paths: list[Path], limit: int = MAX_KERNEL_PARAMS) -> list[str]:
    """``file:line name: N parameters`` for every numba-compiled function in ``paths`` that
    takes more than ``limit`` parameters (``*args`` and ``**kwargs`` count one each)."""
    return [
        f"{_label(path)}:{f.lineno} {f.name}: {_parameter_count(f)} parameters"
        for path in paths
        for f in _compiled_functions(ast.parse(path.read_text(), str(path)))
        if _parameter_count(f) > limit
    ]


def oversized_classes(paths: list[Path], limit: int = MAX_CLASS_LINES) -> list[str]:
    """``file:line name: N lines`` for every class in ``paths`` (nested ones included) that
    spans more than ``limit`` lines, from its first decorator to its last line."""
    hits = []
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ClassDef):
                first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
                span = (node.end_lineno or node.lineno) - first + 1
                if span > limit:
                    hits.append(f"{_label(path)}:{first} {node.name}: {span} lines")
    return hits


def test_compiled_kernels_take_at_most_10_parameters() -> None:
    """A numba kernel of pursuit_env or planners (subpackages included) takes at most 10
    parameters: arrays travel in bundles (``CityArrays``, one batch-state NamedTuple)."""
    hits = oversized_kernels(_package_files(*PACKAGES))
    assert hits == [], f"compiled kernels over {MAX_KERNEL_PARAMS} parameters: " + "; ".join(hits)


_SCALAR_RETURNS = {"bool", "int", "float", "None", "Any", "tuple"}


def _is_leaf(decorator: ast.expr) -> bool:
    """``@numba.njit(**LEAF)`` (pursuit_env.kernel_cache.LEAF: no reference counting)."""
    return isinstance(decorator, ast.Call) and any(
        k.arg is None and isinstance(k.value, ast.Name) and k.value.id == "LEAF"
        for k in decorator.keywords
    )


def leaf_kernels_returning_arrays(paths: list[Path]) -> list[str]:
    """``file:line name: annotation`` for every leaf kernel in ``paths`` whose return
    annotation is missing or names anything but scalars (a leaf has no reference counting, so
    an array it returned would reach its caller uncounted)."""
    hits = []
    for path in paths:
        for f in _compiled_functions(ast.parse(path.read_text(), str(path))):
            if not any(_is_leaf(d) for d in f.decorator_list):
                continue
            ann = ast.unparse(f.returns) if f.returns is not None else ""
            words = set(re.findall(r"[A-Za-z_][A-Za-z_0-9.]*", ann))
            if not ann or not words <= _SCALAR_RETURNS:
                hits.append(f"{_label(path)}:{f.lineno} {f.name}: -> {ann or '(none)'}")
    return hits


def test_leaf_kernels_return_scalars_only() -> None:
    """Every ``@numba.njit(**LEAF)`` kernel of pursuit_env or planners is annotated to return
    scalars (bool, int, float, None, Any for numba's integers, or tuples of them)."""
    paths = _package_files(*PACKAGES)
    assert any("(**LEAF)" in p.read_text() for p in paths)  # the check has kernels to check
    assert leaf_kernels_returning_arrays(paths) == []


def test_leaf_check_flags_array_returns(tmp_path: Path) -> None:
    """The leaf check itself: array, NamedTuple and missing return annotations are flagged,
    scalar ones and non-leaf kernels are not."""
    src = tmp_path / "mod.py"
    src.write_text(
        "import numba\nimport numpy as np\nLEAF = {}\n\n"
        "@numba.njit(**LEAF)\ndef ok(a: np.ndarray) -> tuple[float, bool]:\n    return 0.0, True\n\n"
        "@numba.njit(**LEAF)\ndef arr(a: np.ndarray) -> np.ndarray:\n    return a\n\n"
        "@numba.njit(**LEAF)\ndef nt(a: np.ndarray) -> Nearby:\n    return a\n\n"
        "@numba.njit(**LEAF)\ndef bare(a):\n    return a\n\n"
        "@numba.njit(cache=True)\ndef normal(a: np.ndarray) -> np.ndarray:\n    return a\n"
    )
    hits = leaf_kernels_returning_arrays([src])
    assert [h.split()[1] for h in hits] == ["arr:", "nt:", "bare:"]


def test_no_class_of_planners_spans_over_200_lines() -> None:
    """A class of planners (subpackages included) spans at most 200 lines."""
    hits = oversized_classes(_package_files("planners"))
    assert hits == [], f"classes over {MAX_CLASS_LINES} lines: " + "; ".join(hits)


def test_the_size_checks_name_each_violation(tmp_path: Path) -> None:
    """The checks above find an 11-parameter kernel in every decorator form and a class of
    201 lines, name them, and pass a 10-parameter kernel, a plain function and a class of 200
    lines; the kernel checks see the real kernels (no vacuous pass)."""
    eleven = ", ".join(f"a{i}" for i in range(11))
    ten = ", ".join(f"a{i}" for i in range(10))
    nine_and_stars = ", ".join(f"a{i}" for i in range(9)) + ", *rest, **kw"

    def kernel(decorator: str, name: str, params: str) -> str:
        return f"{decorator}\ndef {name}({params}):\n    return 0\n\n\n"

    def cls(name: str, lines: int) -> str:  # "class X:" and lines - 1 body lines
        return f"class {name}:\n" + "".join(f"    x{i} = {i}\n" for i in range(lines - 1)) + "\n\n"

    src = tmp_path / "synthetic.py"
    src.write_text(
        "import numba\nimport numba as nb\nfrom numba import jit as fast\nfrom numba import njit\n"
        "\n\n"
        + kernel("@numba.njit(cache=True)", "k_called", eleven)
        + kernel("@njit", "k_bare", eleven)
        + kernel("@nb.jit(nopython=True)", "k_module_alias", nine_and_stars)
        + kernel("@fast(cache=True)", "k_name_alias", eleven)
        + kernel("", "k_wrapped", eleven)
        + "k_compiled = numba.njit(cache=True)(k_wrapped)\n\n\n"
        + f"def outer():\n    @numba.jit\n    def k_nested({eleven}):\n        return 0\n\n"
        + "    return k_nested\n\n\n"
        + kernel("@numba.njit(cache=True)", "ok_ten", ten)
        + kernel("", "ok_plain", eleven)
        + cls("Big", 201)
        + cls("Fits", 200)
    )
    kernels = oversized_kernels([src])
    named = [hit.split()[1] for hit in kernels]
    assert named == [
        "k_called:",
        "k_bare:",
        "k_module_alias:",
        "k_name_alias:",
        "k_wrapped:",
        "k_nested:",
    ], kernels
    assert kernels[0].startswith(f"{src}:") and kernels[0].endswith(" k_called: 11 parameters")
    (big,) = oversized_classes([src])
    assert big.startswith(f"{src}:") and big.endswith(" Big: 201 lines")
    assert oversized_classes([src], limit=201) == []
    # the checks see the project's kernels: lower the limit and the largest ones show up
    assert len(oversized_kernels(_package_files(*PACKAGES), limit=8)) >= 5
