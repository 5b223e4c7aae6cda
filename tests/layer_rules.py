"""Static checker of capsule_elastometry's dependency rules (see `tests/test_layers.py`).

Every ``import`` / ``from ... import`` statement of every module, at module level
or inside functions and methods, is read with `ast` (nothing is imported), resolved
to an absolute module name and mapped to a layer. A violation names the offending
line as ``path:line: source text``.

The rules are data: `FORBIDDEN` maps an importing layer to the layers it must not
import; `LIBRARY_FORBIDDEN` applies to every layer of the library (not to the CLI).
A private name (a component starting with a single underscore) may only be imported,
or read as ``module._name`` from an imported module, inside its own layer.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

PACKAGE = "capsule_elastometry"

#: the package's sub-packages, bottom layer first
LAYERS = ("io", "shape", "imaging", "contour", "shape_output", "fitting", "studies", "cli")

#: source folder (relative to the project root) -> the package it installs as
SOURCE_ROOTS = {"capsule_elastometry": PACKAGE, "cli": f"{PACKAGE}.cli"}

#: rule 1: nothing in the library (any layer but `cli`, including the root facade) imports the CLI
LIBRARY_FORBIDDEN = frozenset({"cli"})

#: rules 2-4: importing layer -> layers it must not import
FORBIDDEN = {
    "contour": frozenset({"shape", "shape_output", "fitting", "studies"}),
    "imaging": frozenset({"shape", "shape_output", "fitting", "studies"}),
    "shape": frozenset({"contour", "imaging", "fitting", "io", "shape_output", "studies", "cli"}),
    "io": frozenset(LAYERS) - {"io"},  # the bottom layer: only `capsule_elastometry.__version__`
}


@dataclass(frozen=True)
class Violation:
    """One broken rule at one line of one file."""

    path: str
    line: int
    source: str
    reason: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.source}  [{self.reason}]"


def target_layer(module: str) -> str | None:
    """The layer an absolute module (or `module.name`) belongs to; None outside the project.

    ``capsule_elastometry`` itself and its ``__version__`` are the root ("root"); any
    other root name that is not a sub-package is one of the facade's lazy re-exports,
    which resolve to `shape`. A top-level ``cli`` module counts as the CLI.
    """
    parts = module.split(".")
    if parts[0] == "cli":
        return "cli"
    if parts[0] != PACKAGE:
        return None
    if len(parts) == 1 or parts[1] == "__version__":
        return "root"
    return parts[1] if parts[1] in LAYERS else "shape"


def is_private(name: str) -> bool:
    """True for ``_name`` (a single leading underscore), False for ``name`` and ``__dunder__``."""
    return name.startswith("_") and not name.startswith("__")


def forbidden_layers(layer: str) -> frozenset[str]:
    """The layers `layer` must not import (the table plus rule 1)."""
    return FORBIDDEN.get(layer, frozenset()) | (LIBRARY_FORBIDDEN if layer != "cli" else frozenset())


def imported_modules(node: ast.Import | ast.ImportFrom, package: str) -> list[tuple[str, str | None]]:
    """(absolute target, name it is bound to or None) pairs for one import statement.

    `package` is the importing module's package, for relative imports. For
    ``from A import b`` both ``A`` and ``A.b`` are targets (b may be a submodule);
    ``b`` is bound to ``A.b``. For ``import a.b`` the bound name ``a`` refers to ``a``.
    """
    if isinstance(node, ast.Import):
        return [(alias.name, alias.asname or None) for alias in node.names] + [
            (alias.name.split(".")[0], alias.name.split(".")[0]) for alias in node.names if not alias.asname]
    base = package.split(".")[:max(0, package.count(".") + 2 - node.level)] if node.level else []
    origin = ".".join(base + (node.module.split(".") if node.module else []))
    pairs: list[tuple[str, str | None]] = [(origin, None)]
    pairs += [(f"{origin}.{alias.name}", alias.asname or alias.name) for alias in node.names if alias.name != "*"]
    return pairs


def dotted(node: ast.expr) -> list[str] | None:
    """``a.b.c`` as ["a", "b", "c"]; None when the chain does not start at a plain name."""
    if isinstance(node, ast.Name):
        return [node.id]
    if isinstance(node, ast.Attribute):
        base = dotted(node.value)
        return None if base is None else base + [node.attr]
    return None


def check_source(source: str, path: str, module: str, layer: str, is_package: bool = False) -> list[Violation]:
    """The violations of one module's source.

    `module` is its absolute name, `layer` the layer it belongs to, `is_package`
    True for an ``__init__.py``; `path` is only used in the messages.
    """
    tree = ast.parse(source, filename=path)
    lines = source.splitlines()
    package = module if is_package else module.rpartition(".")[0]
    found: dict[tuple[int, str], Violation] = {}

    def flag(line: int, reason: str) -> None:
        found.setdefault((line, reason), Violation(path, line, lines[line - 1].strip(), reason))

    bound: dict[str, str] = {}  # name -> project module (or module.name) it was bound to by an import
    for node in ast.walk(tree):
        if not isinstance(node, (ast.Import, ast.ImportFrom)):
            continue
        for target, name in imported_modules(node, package):
            target_is = target_layer(target)
            if target_is is None:
                continue
            if name is not None:
                bound[name] = target
            if target_is in forbidden_layers(layer):
                flag(node.lineno, f"{layer} must not import {target_is}")
            if target_is != layer and any(map(is_private, target.split(".")[1:])):
                flag(node.lineno, f"{layer} must not import private names of {target_is}")

    for node in ast.walk(tree):  # rule 5 for attributes: `theory._X` where `theory` is another layer's module
        chain = dotted(node) if isinstance(node, ast.Attribute) and is_private(node.attr) else None
        if chain is None or chain[0] not in bound or any(map(is_private, chain[1:-1])):
            continue  # (a chain with an earlier private attribute is reported there)
        target = ".".join([bound[chain[0]]] + chain[1:])
        if target_layer(target) != layer:
            flag(node.lineno, f"{layer} must not use private names of {target_layer(target)}")
    return sorted(found.values(), key=lambda v: (v.path, v.line, v.reason))


def check_tree(root: Path, source_roots: dict[str, str] = SOURCE_ROOTS) -> list[Violation]:
    """The violations of every ``*.py`` file under the source folders of the project at `root`.

    A file's layer is the sub-package folder it is in (``cli`` for the CLI folder);
    files directly in the package folder belong to the root facade ("root").
    """
    violations: list[Violation] = []
    for folder, package in source_roots.items():
        for file in sorted((root / folder).rglob("*.py")):
            parts = file.relative_to(root / folder).with_suffix("").parts
            is_package = parts[-1] == "__init__"
            module = ".".join([package, *parts[:-1 if is_package else None]])
            if package != PACKAGE:
                layer = package.split(".")[1]
            else:
                layer = parts[0] if len(parts) > 1 else "root"
            path = file.relative_to(root).as_posix()
            violations += check_source(file.read_text(encoding="utf-8"), path, module, layer, is_package)
    return violations
