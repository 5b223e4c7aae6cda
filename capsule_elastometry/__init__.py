"""capsule-elastometry: shapes and elastic moduli of capsules at liquid-liquid interfaces.

The package is layered; each layer imports only the ones below it:

- `io`: atomic writes, JSON conversion, the HDF5 provenance header;
- `shape`: the forward problem (parameters, laws, equations, solver, solution, theory);
- `imaging`: the pixel convention, area coverage, scene composition and blur, the renderer;
- `contour`: the capsule's outline extracted from an image (imports `imaging` and `io` only);
- `shape_output`: records, HDF5 files and figures of solved shapes;
- `fitting`: the elastic moduli from an outline (estimates, shape fit, batches, fit store);
- `studies`: the paper's parameter studies and calibrations;
- `cli`: the command-line programs (nothing in the library imports it).

The names most users need are re-exported here. They load on first use, so
that command-line help answers at once.
"""

__version__ = "0.2.0"

__all__ = ["ShapeParameters", "ShapeSolution", "SolverSettings", "solve_asymmetric", "solve_shape", "solve_sweep",
           "__version__"]


def __getattr__(name):
    if name in __all__:
        from . import shape

        return getattr(shape, name)
    raise AttributeError(f"module 'capsule_elastometry' has no attribute {name!r}")
