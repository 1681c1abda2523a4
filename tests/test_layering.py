"""The layering, read from the source with ``ast`` (nothing is imported): the core does not
import the CLI, Typer or Rich, and no esail modules import each other in a cycle (issue 13).

Every import counts, at module level or inside a function (a lazy import is still a
dependency), relative or absolute, and ``importlib.import_module("esail...")`` too.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "src" / "esail"

CLI_ONLY = ("esail.cli", "typer", "rich")
"""What only the CLI may import."""

ENTRY_POINTS = {"esail.__main__"}
"""Outside esail/cli/ but part of the CLI: ``python -m esail`` runs the Typer app."""


def _modules() -> dict:
    """{dotted module name: (path, is a package)} for every .py under src/esail."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        package = parts[-1] == "__init__"
        found[".".join(parts[:-1] if package else parts)] = (path, package)
    return found


def _imports(name: str, path: Path, package: bool, modules: dict) -> set:
    """{(imported module, line)}. ``from a import b`` is an import of ``a.b`` when that is a
    module, else of ``a``; the parent packages a submodule import runs are not counted (every
    module would then depend on its package's ``__init__``)."""
    here = name if package else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {(alias.name, node.lineno) for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = here.split(".")[: len(here.split(".")) - (node.level - 1)]
                base = ".".join(anchor + ([node.module] if node.module else []))
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.add((sub if sub in modules else base, node.lineno))
        elif isinstance(node, ast.Call) and _named_import(node):
            found.add((node.args[0].value, node.lineno))
    return found


def _named_import(call: ast.Call) -> bool:
    """``importlib.import_module("...")`` or ``import_module("...")`` with a literal name."""
    func = getattr(call.func, "attr", getattr(call.func, "id", None))
    return (func == "import_module" and bool(call.args) and isinstance(call.args[0], ast.Constant)
            and isinstance(call.args[0].value, str))


def _graph() -> tuple[dict, dict]:
    """({module: {esail modules it imports}}, {(module, anything it imports): first line})."""
    modules = _modules()
    edges, lines = {m: set() for m in modules}, {}
    for name, (path, package) in modules.items():
        for target, line in _imports(name, path, package, modules):
            lines.setdefault((name, target), line)
            if target in modules and target != name:
                edges[name].add(target)
    return edges, lines


def _cycle(edges: dict) -> list | None:
    """One import cycle, as [a, b, ..., a], or None (depth-first search, iterative)."""
    state = {}  # 1: on the current path, 2: done
    for root in sorted(edges):
        if root in state:
            continue
        path, stack = [root], [iter(sorted(edges[root]))]
        state[root] = 1
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif nxt not in state:
                state[nxt] = 1
                path.append(nxt)
                stack.append(iter(sorted(edges[nxt])))
    return None


def _inside(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def test_the_core_imports_neither_the_cli_nor_typer_nor_rich():
    _, lines = _graph()
    offenders = sorted(f"{src}:{line} imports {dst}" for (src, dst), line in lines.items()
                       if not _inside(src, "esail.cli") and src not in ENTRY_POINTS
                       and any(_inside(dst, banned) for banned in CLI_ONLY))
    assert offenders == [], "the core must not depend on the CLI layer:\n" + "\n".join(offenders)


def test_no_esail_modules_import_each_other_in_a_cycle():
    edges, lines = _graph()
    cycle = _cycle(edges)
    hops = [] if cycle is None else [f"{a} -> {b} (line {lines[a, b]})" for a, b in zip(cycle, cycle[1:])]
    assert cycle is None, "import cycle:\n" + "\n".join(hops)


def test_the_checks_see_lazy_relative_and_named_imports(tmp_path):
    # The graph must not miss the imports that made the old cycles: inside a function,
    # relative with dots, "from . import submodule", and by name.
    (tmp_path / "m.py").write_text("def f():\n    from .sub import x\n    from .. import cli\n"
                                   "    from . import sub\n    importlib.import_module('esail.z')\n")
    modules = {"esail.pkg.m": None, "esail.pkg.sub": None, "esail.cli": None}
    assert {t for t, _ in _imports("esail.pkg.m", tmp_path / "m.py", False, modules)} == {
        "esail.pkg.sub", "esail.cli", "esail.z"}
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
