"""A/B of the solver's outputs across a code change, printed; not a test.

    python benchmarks/solver_ab.py save before.npz      # with the old code on PYTHONPATH
    python benchmarks/solver_ab.py save after.npz       # with the new code
    python benchmarks/solver_ab.py compare before.npz after.npz

The cases: the solves of benchmarks/gravity_speed.py (symmetric, with gravity, asymmetric) and
its --grid, four more with gravity, a liquid, a thin shell and Mooney-Rivlin shells. `compare`
prints, per kind of case (sym, asym, grav, grid) and output, the largest relative change and its
case, and every change of success, iterations or walk steps. Contours are compared only for the
symmetric solves: elsewhere their points sit on meshes that may move.
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from gravity_speed import GRID_MATERIALS, GRID_SIGMAS, GRID_TENSIONS, HEAVY, MEMBRANE, SHELL  # noqa: E402

from capsule_elastometry.shape.parameters import ShapeParameters  # noqa: E402
from capsule_elastometry.shape.solver import solve_shape  # noqa: E402

SCALARS = ("height", "contact_radius", "contact_arclength", "pressure", "volume", "adsorption_energy",
           "height_lower", "meniscus_depth", "meniscus_angle", "gravitational_energy", "iterations",
           "continuation_steps")
COUNTS = ("iterations", "continuation_steps")


def cases() -> dict:
    """Name -> ShapeParameters; the name's first part is the kind of case."""
    out = {}
    for name, kwargs in (("shell", SHELL), ("membrane", MEMBRANE)):
        out[f"sym-{name}"] = ShapeParameters(**kwargs)
        out[f"grav-{name}"] = ShapeParameters(**kwargs, **HEAVY)
        for ratio in (2.0, 5.0, 10.0):
            out[f"asym-{name}-{ratio:g}"] = ShapeParameters(**dict(kwargs, surface_tension=0.1 * ratio),
                                                            surface_tension_b=0.1)
    out["grav-shell-asym"] = ShapeParameters(**SHELL, **HEAVY, surface_tension_b=0.05)
    out["grav-membrane-asym"] = ShapeParameters(**MEMBRANE, **HEAVY, surface_tension_b=0.3)
    out["grav-shell-light"] = ShapeParameters(**SHELL, **dict(HEAVY, density_inside=0.02))
    out["grav-shell-stiff"] = ShapeParameters(**dict(SHELL, bending_modulus=1e-2), **HEAVY)
    out["sym-liquid"] = ShapeParameters(model="liquid", sigma=0.05, surface_tension=0.1)
    out["asym-liquid"] = ShapeParameters(model="liquid", sigma=0.05, surface_tension=0.1, surface_tension_b=0.08)
    out["sym-thin"] = ShapeParameters(**dict(SHELL, bending_modulus=1e-4))
    out["sym-mr"] = ShapeParameters(**SHELL, law="mooney-rivlin", mooney_rivlin_psi=0.5)
    out["asym-mr"] = ShapeParameters(**dict(SHELL, surface_tension=0.3), surface_tension_b=0.1, law="mooney-rivlin",
                                     mooney_rivlin_psi=0.5)
    for model, bending in GRID_MATERIALS:
        extra = {} if bending is None else {"bending_modulus": bending}
        for sigma in GRID_SIGMAS:
            for gamma_a, gamma_b in GRID_TENSIONS:
                if sigma > abs(gamma_a - gamma_b):
                    out[f"grid-{model}-{bending}-{sigma}-{gamma_a}-{gamma_b}"] = ShapeParameters(
                        model=model, sigma=sigma, surface_tension=gamma_a, surface_tension_b=gamma_b,
                        young_modulus=1.0, **extra)
    return out


def save(path):
    """Solve every case and save its outputs (keys 'case|output')."""
    data = {}
    for name, parameters in cases().items():
        solution = solve_shape(parameters)
        data[f"{name}|success"] = np.array(solution.success)
        if not solution.success:
            print(name, "failed:", solution.message)
            continue
        for key in SCALARS:
            value = getattr(solution, key)
            data[f"{name}|{key}"] = np.array(np.nan if value is None else value, dtype=float)
        for key in ("stretching", "bending", "surface"):
            data[f"{name}|energy_{key}"] = np.array(getattr(solution.energy, key), dtype=float)
        data[f"{name}|r"], data[f"{name}|z"] = solution.contour.r, solution.contour.z
    np.savez(path, **data)


def relative_change(before: np.ndarray, after: np.ndarray) -> float:
    """Largest |after - before| over the largest |before| (0 for equal arrays, inf for other shapes)."""
    if before.shape != after.shape:
        return np.inf
    if np.array_equal(before, after, equal_nan=True):
        return 0.0
    return float(np.max(np.abs(after - before)) / np.max(np.abs(before)))


def compare(before_path, after_path):
    """Print the largest relative change of each output per kind of case, and changed counts."""
    before, after = np.load(before_path), np.load(after_path)
    worst = {}
    for key in before.files:
        name, output = key.split("|")
        kind = name.split("-")[0]
        if output == "success":
            if before[key] != after[key]:
                print(f"  {name}: success {before[key]} -> {after[key]}")
            continue
        if key not in after.files or (output in ("r", "z") and kind != "sym"):
            continue
        if output in COUNTS:
            if before[key] != after[key]:
                print(f"  {name}: {output} {before[key]:g} -> {after[key]:g}")
            continue
        change = relative_change(before[key], after[key])
        if change >= worst.get((kind, output), (-1.0, ""))[0]:
            worst[(kind, output)] = (change, name)
    for (kind, output), (change, name) in sorted(worst.items()):
        print(f"{kind:5s} {output:22s} {change:9.2e}  ({name})")


if __name__ == "__main__":
    {"save": save, "compare": compare}[sys.argv[1]](*sys.argv[2:])
