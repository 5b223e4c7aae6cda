"""Elastic moduli from extracted capsule outlines: stage-1 estimates, the shape fit, batches and their storage.

Public names (they load on first use):

- `estimate_moduli`: closed-form and solver-table estimates (stage 1);
- `fit_shape`, `fit_joint`, `ShapeFit`: least-squares fit of the solver's outline to one
  image, or to several images sharing the moduli;
- `FitTask`, `run_task`: one image through the whole chain, never raising;
- `run_batch`, `run_parallel`, `run_joint`: batches on any `concurrent.futures` executor;
- `FitStore`, `read_fit_store`: the HDF5 store of fit results.

The statistical model of the fit is described in docs/fit_statistics.md.
"""

__all__ = ["FitStore", "FitTask", "ShapeFit", "estimate_moduli", "fit_joint", "fit_shape", "read_fit_store",
           "run_batch", "run_joint", "run_parallel", "run_task"]

_HOMES = {"estimate_moduli": "estimates", "fit_shape": "shape_fit", "fit_joint": "shape_fit", "ShapeFit": "shape_fit",
          "FitTask": "pipeline", "run_task": "pipeline", "run_batch": "batch", "run_parallel": "batch",
          "run_joint": "batch", "FitStore": "fit_store", "read_fit_store": "fit_store"}


def __getattr__(name):
    if name in _HOMES:
        from importlib import import_module

        return getattr(import_module(f"{__name__}.{_HOMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
