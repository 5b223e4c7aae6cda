"""capsule-elastometry: shapes and elastic moduli of capsules at liquid-liquid interfaces.

Public names are re-exported here; heavy modules (numba kernels, matplotlib)
load on first use so that command-line help answers at once.
"""

__version__ = "0.1.0"

__all__ = ["ShapeParameters", "ShapeSolution", "SolverSettings", "solve_shape", "solve_sweep", "__version__"]


def __getattr__(name):
    if name == "ShapeParameters":
        from .parameters import ShapeParameters
        return ShapeParameters
    if name == "ShapeSolution":
        from .solution import ShapeSolution
        return ShapeSolution
    if name in ("SolverSettings", "solve_shape", "solve_sweep"):
        from . import solver
        return getattr(solver, name)
    raise AttributeError(f"module 'capsule_elastometry' has no attribute {name!r}")
