"""The package layout's rules (docs/architecture.md), checked on the source tree by its AST.

- each package imports only from itself and the packages below it (``LAYERS``);
- no import cycle between modules;
- no private name (``_x``) imported from another module;
- an import inside a function is only for a heavy or optional dependency (torch, ray, franky,
  onnx, ... or a strawpush module that loads one when imported) and says why in a comment;
- argparse only in ``strawpush.cli``;
- no module over 400 lines, no function over 80 lines.
"""

from __future__ import annotations

import ast
import sys
from collections import defaultdict
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "src" / "strawpush"

# lowest first: a package may import from its own and the ones before it
LAYERS = (
    "core",
    "scene",
    "sim",
    "robots",
    "task",
    "data",
    "models",
    "control",
    "collect",
    "bench",
    "cli",
)
# third-party modules that may be imported inside a function: optional extras, or heavy ones a
# sim-only path must not load
HEAVY = {
    "torch",
    "ray",
    "franky",
    "onnx",
    "onnxruntime",
    "matplotlib",
    "dm_control",
    "gymnasium",
    "psutil",
    "threadpoolctl",
    "mujoco.viewer",  # the GUI viewer: GLFW and a display
    "scipy",  # scipy.stats takes 1.4 s to import: only the benchmark report's intervals need it
    "cv2",  # OpenCV: the real camera imports it when it opens, so importing strawpush.robots
    # (the hardware interfaces, a Franka-only setup) loads none (test_franka checks it)
}


def _is_heavy(target: str) -> bool:
    return any(target == h or target.startswith(h + ".") for h in HEAVY)


MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 80


class Module:
    def __init__(self, name: str, path: Path):
        self.name = name
        self.path = path
        self.lines = path.read_text().splitlines()
        self.tree = ast.parse("\n".join(self.lines), filename=str(path))
        self.is_package = path.name == "__init__.py"
        # (target module, imported names, lineno, inside a function)
        self.imports: list[tuple[str, list[str], int, bool]] = []
        self._collect()

    @property
    def layer(self) -> str:
        parts = self.name.split(".")
        return parts[1] if len(parts) > 1 else ""

    def _collect(self) -> None:
        local: set[int] = set()
        for node in ast.walk(self.tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for sub in ast.walk(node):
                    if isinstance(sub, (ast.Import, ast.ImportFrom)):
                        local.add(id(sub))
        for node in ast.walk(self.tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    self.imports.append((a.name, [], node.lineno, id(node) in local))
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = self.name.split(".")
                    if not self.is_package:
                        base = base[:-1]
                    base = base[: len(base) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                names = [a.name for a in node.names]
                self.imports.append((target, names, node.lineno, id(node) in local))


def _modules() -> dict[str, Module]:
    mods = {}
    for p in sorted(PKG.rglob("*.py")):
        parts = list(p.relative_to(PKG.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        name = ".".join(parts)
        mods[name] = Module(name, p)
    return mods


MODULES = _modules()


def _resolve(target: str, names: list[str]) -> list[str]:
    """The strawpush modules an import statement loads (``from a import b`` may name module b)."""
    if not (target == "strawpush" or target.startswith("strawpush.")):
        return []
    out = []
    for n in names or [""]:
        full = f"{target}.{n}" if n else target
        out.append(full if full in MODULES else target)
    return [m for m in out if m in MODULES]


def _graph(top_level_only: bool) -> dict[str, set[str]]:
    g: dict[str, set[str]] = defaultdict(set)
    for m in MODULES.values():
        for target, names, _, local in m.imports:
            if top_level_only and local:
                continue
            for dep in _resolve(target, names):
                if dep != m.name:
                    g[m.name].add(dep)
    return g


def _heavy_modules() -> set[str]:
    """strawpush modules that load a HEAVY dependency when imported (transitively)."""
    direct = {
        m.name
        for m in MODULES.values()
        for target, _, _, local in m.imports
        if not local and _is_heavy(target)
    }
    g = _graph(top_level_only=True)
    heavy = set(direct)
    changed = True
    while changed:
        changed = False
        for a, deps in g.items():
            if a not in heavy and deps & heavy:
                heavy.add(a)
                changed = True
    return heavy


def test_layers_are_known():
    unknown = {m.layer for m in MODULES.values() if m.layer and m.layer not in LAYERS}
    assert not unknown, f"packages not in LAYERS: {sorted(unknown)}"


def test_no_upward_import():
    rank = {name: i for i, name in enumerate(LAYERS)}
    bad = []
    for m in MODULES.values():
        if not m.layer:
            continue
        for target, names, line, _ in m.imports:
            for dep in _resolve(target, names):
                layer = MODULES[dep].layer
                if layer and rank[layer] > rank[m.layer]:
                    bad.append(f"{m.name}:{line} imports {dep} ({m.layer} < {layer})")
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_no_import_cycle():
    g = _graph(top_level_only=False)
    # a package's __init__ re-exporting its own modules is not a cycle with them
    for a in list(g):
        g[a] = {b for b in g[a] if not (MODULES[b].is_package and a.startswith(b + "."))}
    sys.setrecursionlimit(10000)
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(a: str) -> None:
        state[a] = 1
        stack.append(a)
        for b in sorted(g.get(a, ())):
            if state.get(b) == 1:
                cycles.append([*stack[stack.index(b) :], b])
            elif b not in state:
                visit(b)
        stack.pop()
        state[a] = 2

    for a in sorted(MODULES):
        if a not in state:
            visit(a)
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_no_private_name_imported_from_another_module():
    bad = []
    for m in MODULES.values():
        for target, names, line, _ in m.imports:
            if not target.startswith("strawpush"):
                continue
            for n in names:
                if n.startswith("_") and not n.startswith("__") and f"{target}.{n}" not in MODULES:
                    bad.append(f"{m.name}:{line} imports {target}.{n}")
    assert not bad, "private names imported across modules:\n" + "\n".join(bad)


def test_function_local_imports_are_heavy_and_explained():
    heavy = _heavy_modules()
    bad = []
    for m in MODULES.values():
        for target, names, line, local in m.imports:
            if not local:
                continue
            deps = _resolve(target, names)
            ok = _is_heavy(target) or (deps and all(d in heavy for d in deps))
            text = m.lines[line - 1]
            explained = "#" in text or m.lines[line - 2].strip().startswith("#")
            if not ok:
                bad.append(f"{m.name}:{line} imports {target} inside a function (not heavy)")
            elif not explained:
                bad.append(f"{m.name}:{line} lazy import of {target} without a reason comment")
    assert not bad, "\n".join(bad)


def test_argparse_only_in_cli():
    bad = [
        f"{m.name}:{line}"
        for m in MODULES.values()
        for target, _, line, _ in m.imports
        if target == "argparse" and m.layer != "cli"
    ]
    assert not bad, "argparse outside strawpush.cli: " + ", ".join(bad)


def test_module_and_function_sizes():
    bad = []
    for m in MODULES.values():
        if len(m.lines) > MAX_MODULE_LINES:
            bad.append(f"{m.path.relative_to(PKG.parent)}: {len(m.lines)} lines")
        for node in ast.walk(m.tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = (node.end_lineno or node.lineno) - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    bad.append(f"{m.name}.{node.name}: {n} lines")
    assert not bad, "too large:\n" + "\n".join(bad)


@pytest.mark.parametrize("rule", ["upward", "cycle"])
def test_the_checks_catch_a_violation(rule, monkeypatch):
    """The graph checks fail on a planted violation (so a green run means something)."""
    core = MODULES["strawpush.core.errors"]
    planted = ("strawpush.cli", ["main"], 1, False)
    monkeypatch.setattr(core, "imports", [*core.imports, planted])
    check = test_no_upward_import if rule == "upward" else test_no_import_cycle
    with pytest.raises(AssertionError):
        check()
