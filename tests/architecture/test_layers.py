"""The package's layers import one way: each module imports only from its own layer or those below.

Layers, lowest first (STYLE.md): core types and helpers; the models (atmosphere, aircraft, control);
the loop; the engines; the studies; the reports, which read files; the command line. The test reads
every module's imports (``import`` statements anywhere in the file, lazy ones included) with ``ast``, so
an upward import fails it, with the line to look at.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "soarlab"

LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "core",
        (
            "soarlab", "soarlab.numerics", "soarlab.errors", "soarlab.units", "soarlab.seeding",
            "soarlab._numba", "soarlab.aircraft.base", "soarlab.control.base", "soarlab.runs",
            "soarlab.metrics", "soarlab.flight_analysis",
        ),
    ),
    ("models", ("soarlab.atmosphere", "soarlab.aircraft", "soarlab.control")),
    ("scenarios", ("soarlab.scenario",)),
    ("loop", ("soarlab.sim",)),
    ("engines", ("soarlab.fast", "soarlab.gym_env")),
    (
        "studies",
        (
            "soarlab.batch", "soarlab.sweep", "soarlab.convergence", "soarlab.polar", "soarlab.study",
            "soarlab.studies", "soarlab.regression",
        ),
    ),
    ("reports", ("soarlab.report", "soarlab.run_index")),
    ("cli", ("soarlab.cli", "soarlab.commands", "soarlab.kernel_cache")),
)  # fmt: skip
"""Each layer's module prefixes; a module belongs to the layer of its longest matching prefix. Scenarios
sit above the models because validating one asks the models' registries for their names."""

KNOWN_UPWARD: frozenset[str] = frozenset()
"""Upward imports that exist and are to go; the test fails on any other, and on one of these once it has
gone (so that the list only shrinks)."""


def layer_of(module: str) -> int:
    best, best_length = -1, -1
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best_length:
                best, best_length = index, len(prefix)
    return best


def module_name(path: Path, package: Path = PACKAGE) -> str:
    parts = path.relative_to(package.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(tree: ast.AST, module: str, is_package: bool, package: Path) -> list[tuple[str, int]]:
    """Every soarlab module ``tree`` imports, with its line (relative imports resolved); imports under
    ``if TYPE_CHECKING:`` are for annotations only and do not count."""
    found = []
    for node in _runtime_nodes(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = module.split(".")[: len(module.split(".")) - node.level + (1 if is_package else 0)]
                base = ".".join([*anchor, base] if base else anchor)
            found += [(_module_of(f"{base}.{alias.name}", package), node.lineno) for alias in node.names]
    return [(name, line) for name, line in found if name == "soarlab" or name.startswith("soarlab.")]


def _runtime_nodes(tree: ast.AST):
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                stack.extend(child.orelse)
            else:
                stack.append(child)


def upward_imports(package: Path = PACKAGE) -> list[str]:
    """``module:line imports target (layer a above layer b)`` for every upward import under ``package``
    (one line per imported module, the first place it is imported)."""
    problems = {}
    for path in sorted(package.rglob("*.py")):
        module = module_name(path, package)
        own = layer_of(module)
        tree = ast.parse(path.read_text(), filename=str(path))
        for target, line in imported_modules(tree, module, path.name == "__init__.py", package):
            theirs = layer_of(target)
            if theirs > own:
                problems.setdefault(
                    f"{module} imports {target}",
                    f"{module}:{line} imports {target} ({LAYERS[theirs][0]} is above {LAYERS[own][0]})",
                )
    return sorted(problems.values())


def _module_of(target: str, package: Path = PACKAGE) -> str:
    """The module part of an imported name (``soarlab.sim.build`` -> ``soarlab.sim``)."""
    parts = target.split(".")
    for end in range(len(parts), 0, -1):
        candidate = package.parent.joinpath(*parts[:end])
        if candidate.with_suffix(".py").exists() or (candidate / "__init__.py").exists():
            return ".".join(parts[:end])
    return target


def _key(problem: str) -> str:
    module, rest = problem.split(":", 1)
    return f"{module} imports {rest.split()[2]}"


def test_every_module_has_a_layer():
    unplaced = [module_name(p) for p in PACKAGE.rglob("*.py") if layer_of(module_name(p)) < 0]
    assert unplaced == []


def test_imports_run_downwards_only():
    found = upward_imports()
    assert [p for p in found if _key(p) not in KNOWN_UPWARD] == []
    assert {_key(p) for p in found} == KNOWN_UPWARD, "a known upward import has gone: strike it from the list"


def test_an_upward_import_is_caught(tmp_path):
    """The check itself: a model importing the loop is reported, with its line."""
    fake = tmp_path / "soarlab"
    (fake / "atmosphere").mkdir(parents=True)
    (fake / "__init__.py").write_text("")
    (fake / "sim.py").write_text("def build():\n    pass\n")
    (fake / "atmosphere" / "__init__.py").write_text("")
    (fake / "atmosphere" / "field.py").write_text("import math\n\nfrom soarlab.sim import build\n")
    (fake / "atmosphere" / "allen.py").write_text(
        "from typing import TYPE_CHECKING\n\nif TYPE_CHECKING:\n    from soarlab.sim import Flight\n"
    )
    assert upward_imports(fake) == ["soarlab.atmosphere.field:3 imports soarlab.sim (loop is above models)"]


@pytest.mark.parametrize(
    ("module", "layer"),
    [
        ("soarlab.aircraft.base", "core"),
        ("soarlab.aircraft.point_mass", "models"),
        ("soarlab.scenario.schema", "scenarios"),
        ("soarlab.fast.engine", "engines"),
    ],
)
def test_the_longest_prefix_decides(module, layer):
    assert LAYERS[layer_of(module)][0] == layer
