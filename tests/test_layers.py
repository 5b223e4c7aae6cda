"""The package's dependency rules, checked statically on every module's imports.

The checker (`tests/layer_rules.py`) reads the sources with `ast`, so imports inside
functions and methods (which the package uses to keep start-up fast) are checked too.
The synthetic cases prove that each rule actually fails on a forbidden import; the
real-tree test keeps the project clean; the packaging test keeps the wheel complete.
"""

from __future__ import annotations

import shutil
import textwrap
import tomllib
from pathlib import Path

import pytest

import layer_rules  # a helper next to the tests (pytest puts tests/ on sys.path, as for `independent`)
from layer_rules import LAYERS, PACKAGE, SOURCE_ROOTS, check_tree

ROOT = Path(__file__).resolve().parents[1]


def make_tree(root: Path, files: dict[str, str]) -> Path:
    """A fake project at `root`: every package folder gets an ``__init__.py``, then `files` are written."""
    for relative, source in files.items():
        file = root / relative
        for folder in file.relative_to(root).parents[:-1]:
            (root / folder).mkdir(parents=True, exist_ok=True)
            (root / folder / "__init__.py").touch()
        file.write_text(textwrap.dedent(source).lstrip("\n"), encoding="utf-8")
    return root


# (file, source, line of the violation, words of the reason)
FORBIDDEN_CASES = {
    "rule 1: library imports the CLI": (
        "capsule_elastometry/fitting/a.py", "from capsule_elastometry.cli import fit\n", 1, "fitting must not import cli"),
    "rule 1: library imports a top-level cli module": (
        "capsule_elastometry/studies/a.py", "import os\n\nimport cli.common\n", 3, "studies must not import cli"),
    "rule 1: the root facade imports the CLI (relative)": (
        "capsule_elastometry/__init__.py", "def f():\n    from .cli import study\n", 2, "root must not import cli"),
    "rule 2: contour imports shape inside a function": (
        "capsule_elastometry/contour/x.py", "def f():\n    from capsule_elastometry.shape.solver import solve_shape\n",
        2, "contour must not import shape"),
    "rule 2: imaging imports shape (relative)": (
        "capsule_elastometry/imaging/y.py", '"""Doc."""\nfrom ..shape import solver\n', 2, "imaging must not import shape"),
    "rule 2: contour imports a facade name (resolves to shape)": (
        "capsule_elastometry/contour/y.py", "from capsule_elastometry import solve_shape\n", 1,
        "contour must not import shape"),
    "rule 2: imaging imports fitting from the root package": (
        "capsule_elastometry/imaging/z.py", "from capsule_elastometry import fitting\n", 1,
        "imaging must not import fitting"),
    "rule 2: contour imports shape_output in a nested package": (
        "capsule_elastometry/contour/sub/w.py", "from ...shape_output import records\n", 1,
        "contour must not import shape_output"),
    "rule 3: shape imports io inside a method": (
        "capsule_elastometry/shape/m.py",
        "class A:\n    def save(self):\n        from ..io.atomic import write_atomically\n", 3, "shape must not import io"),
    "rule 3: shape imports imaging (plain import)": (
        "capsule_elastometry/shape/n.py", "import capsule_elastometry.imaging.rendering as r\n", 1,
        "shape must not import imaging"),
    "rule 4: io imports a facade name": (
        "capsule_elastometry/io/a.py", "from capsule_elastometry import __version__, ShapeParameters\n", 1,
        "io must not import shape"),
    "rule 4: io imports a sibling layer (relative)": (
        "capsule_elastometry/io/b.py", "def f():\n    from .. import contour\n", 2, "io must not import contour"),
    "rule 5: private module": (
        "capsule_elastometry/fitting/p.py", "from capsule_elastometry.shape._equations import R\n", 1,
        "fitting must not import private names of shape"),
    "rule 5: private name": (
        "capsule_elastometry/studies/p.py", "from capsule_elastometry.shape.theory import _X\n", 1,
        "studies must not import private names of shape"),
    "rule 5: private module by plain import": (
        "capsule_elastometry/fitting/q.py", "import capsule_elastometry.shape._shooting\n", 1,
        "fitting must not import private names of shape"),
    "rule 5: private attribute of an imported module": (
        "capsule_elastometry/studies/q.py",
        "from capsule_elastometry.shape import theory\n\ndef f():\n    return theory._SOMETHING + 1\n", 4,
        "studies must not use private names of shape"),
    "rule 5: private attribute through a dotted module": (
        "capsule_elastometry/fitting/r.py",
        "import capsule_elastometry.shape.theory\nx = capsule_elastometry.shape.theory._Y\n", 2,
        "fitting must not use private names of shape"),
    "rule 5: the CLI imports a private module (relative from cli/)": (
        "cli/x.py", "def main():\n    from ..studies import _sweeps\n", 2, "cli must not import private names of studies"),
}


@pytest.mark.parametrize("case", FORBIDDEN_CASES, ids=list(FORBIDDEN_CASES))
def test_checker_reports_forbidden_import(tmp_path, case):
    """Each rule must FAIL on an added forbidden import, naming `path:line: source text`.

    Without this, a checker that silently resolves nothing would pass on any tree.
    """
    file, source, line, reason = FORBIDDEN_CASES[case]
    violations = check_tree(make_tree(tmp_path, {file: source}))
    text = source.splitlines()[line - 1].strip()
    assert [(v.path, v.line, v.reason) for v in violations] == [(file, line, reason)], violations
    assert str(violations[0]).startswith(f"{file}:{line}: {text}")


ALLOWED_CASES = {
    "io may import __version__": ("capsule_elastometry/io/a.py", "from capsule_elastometry import __version__\n"),
    "contour may import imaging and io": (
        "capsule_elastometry/contour/a.py",
        "from ..imaging.coverage import polygon_coverage\nfrom capsule_elastometry.io import atomic\n"),
    "a layer may import its own private modules": (
        "capsule_elastometry/shape/a.py", "from . import _integrator as integ\nfrom ._equations import R\nx = integ._K\n"),
    "the CLI may import any layer and its own modules": (
        "cli/a.py", "from .common import InputError\nfrom capsule_elastometry.shape.solver import solve_shape\n"),
    "self._x and third-party privates are not the package's": (
        "capsule_elastometry/fitting/a.py", "import numpy as np\n\nclass A:\n    def f(self):\n        return self._x, np._y\n"),
}


@pytest.mark.parametrize("case", ALLOWED_CASES, ids=list(ALLOWED_CASES))
def test_checker_allows_permitted_import(tmp_path, case):
    """Permitted imports must pass, so that the rules stay exactly the documented ones."""
    file, source = ALLOWED_CASES[case]
    assert check_tree(make_tree(tmp_path, {file: source})) == []


def test_checker_finds_import_added_to_real_tree(tmp_path):
    """On a copy of the real sources, one added function-level import is the one violation reported.

    This ties the synthetic cases to the real layout (the cli/ folder, nested files).
    """
    for folder in SOURCE_ROOTS:
        shutil.copytree(ROOT / folder, tmp_path / folder, ignore=shutil.ignore_patterns("__pycache__"))
    target = tmp_path / "capsule_elastometry" / "contour" / "extract.py"
    source = target.read_text(encoding="utf-8")
    target.write_text(source + "\n\ndef _added():\n    from ..fitting import shape_fit\n", encoding="utf-8")
    line = len(source.splitlines()) + 4
    before = {(v.path, v.line, v.reason) for v in check_tree(ROOT)}
    after = {(v.path, v.line, v.reason) for v in check_tree(tmp_path)}
    assert after - before == {("capsule_elastometry/contour/extract.py", line, "contour must not import fitting")}


def test_real_tree_has_no_violations():
    """The layering documented in capsule_elastometry/__init__.py holds for every module today."""
    violations = check_tree(ROOT)
    assert not violations, "dependency rules broken:\n" + "\n".join(map(str, violations))


def pyproject_setuptools() -> dict:
    """The ``[tool.setuptools]`` table of the project's pyproject.toml."""
    with open(ROOT / "pyproject.toml", "rb") as file:
        return tomllib.load(file)["tool"]["setuptools"]


def test_every_package_is_in_the_wheel():
    """A new package folder left out of `packages` would be missing from the wheel (not from an editable install)."""
    found = {".".join(init.parent.relative_to(ROOT).parts) for init in (ROOT / PACKAGE).rglob("__init__.py")}
    found.add(f"{PACKAGE}.cli")
    missing = sorted(found - set(pyproject_setuptools()["packages"]))
    assert not missing, f"add to [tool.setuptools] packages in pyproject.toml: {missing}"


def test_checker_scans_the_installed_layout():
    """The checker's source folders must match pyproject's `package-dir`, or it would check the wrong files."""
    package_dir = pyproject_setuptools().get("package-dir", {})
    expected = {package: folder for folder, package in SOURCE_ROOTS.items() if folder != PACKAGE}
    assert package_dir == expected


def test_every_sub_package_is_a_known_layer():
    """A new sub-package must be placed in the layer table (`layer_rules.LAYERS`) to get its rules."""
    sub_packages = {init.parent.name for init in (ROOT / PACKAGE).glob("*/__init__.py")} | {"cli"}
    assert sub_packages <= set(LAYERS), f"add to layer_rules.LAYERS/FORBIDDEN: {sorted(sub_packages - set(LAYERS))}"
    assert set(layer_rules.FORBIDDEN) <= set(LAYERS)
