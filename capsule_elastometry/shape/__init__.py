"""The forward problem: the shape of a capsule at a liquid-liquid interface.

Public modules: `parameters` (`ShapeParameters`), `laws` (stretching and
bending laws), `models` (what distinguishes a liquid, a membrane and a
shell), `solver` (`solve_shape`, `solve_asymmetric`, `solve_sweep`),
`solution` (`ShapeSolution`) and `theory` (closed forms), and `meniscus_profile`
(the exact meniscus z(r) of `_meniscus`, which the fit of a traced meniscus uses). The modules whose
names start with an underscore (equations, integrator, shooting,
continuation, asymmetric shooting, contact line) are internal.

The names below load on first use, so that importing the package (and the
command-line help) does not compile the numba kernels.
"""

__all__ = ["Contour", "DimensionlessParameters", "ShapeParameters", "ShapeSolution", "SolverSettings",
           "meniscus_profile", "output_mesh", "resolve_on_mesh", "solve_asymmetric", "solve_shape", "solve_sweep"]

_HOMES = {
    "ShapeParameters": "parameters", "DimensionlessParameters": "parameters",
    "ShapeSolution": "solution", "Contour": "solution",
    "SolverSettings": "solver", "solve_shape": "solver", "solve_asymmetric": "solver", "solve_sweep": "solver",
    "output_mesh": "solver", "resolve_on_mesh": "solver", "meniscus_profile": "_meniscus",
}


def __getattr__(name):
    if name in _HOMES:
        from importlib import import_module

        return getattr(import_module(f"{__name__}.{_HOMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
