"""Forward shape solver: physical parameters in, `ShapeSolution` out.

This is the public entry point of the symmetric solver. It non-dimensionalises
the problem, walks by continuation from the sphere (or from a previous
solution), and packages the result in the input's units.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache
from typing import Callable, Iterable

import numpy as np

from ._contact_line import solve_asymmetric_dimensionless
from ._continuation import ShootingSolution, solve_by_continuation
from .parameters import ShapeParameters
from ._shooting import SolverSettings, default_segments
from .solution import ShapeSolution, failed_solution, package_solution

__all__ = ["SolverSettings", "kernels_compiled", "single_threaded_blas", "solve_asymmetric", "solve_shape",
           "solve_sweep", "output_mesh", "resolve_on_mesh"]


def solve_shape(parameters: ShapeParameters, settings: SolverSettings | None = None,
                start: ShapeSolution | None = None) -> ShapeSolution:
    """Solve the symmetric capsule shape for the given physical parameters.

    Parameters
    ----------
    parameters : ShapeParameters
        Model, loads and moduli (gamma_A = gamma_B = gamma).
    settings : SolverSettings, optional
        Numerical settings; defaults are tight enough for fitting.
    start : ShapeSolution, optional
        A converged solution of the same model to continue from (sweeps, fits); by
        default the continuation starts from the undeformed sphere. An asymmetric
        solve (or one under gravity) continues from an asymmetric ``start`` as
        `solve_asymmetric` does.

    Returns
    -------
    ShapeSolution
        ``success`` False with a message if the shooting did not converge.
    """
    settings = settings or SolverSettings()
    if not parameters.symmetric:
        return solve_asymmetric(parameters, settings, start)
    shooting = _solve_dimensionless(parameters, settings, None if start is None else start.warm_start)
    return _package(parameters, shooting)


def solve_asymmetric(parameters: ShapeParameters, settings: SolverSettings | None = None,
                     start: ShapeSolution | None = None) -> ShapeSolution:
    """Solve with both branches integrated from their apices (gamma_A != gamma_B allowed).

    `solve_shape` takes this path by itself when the capsule tensions differ;
    called directly with gamma_A = gamma_B it must reproduce the symmetric
    solution (a test of both paths). The contact line of an elastic capsule is
    placed at the minimum of the total free energy.

    Under gravity (`ShapeParameters.gravity` with a density contrast) this is the
    path taken: the meniscus, the hydrostatic pressures and the vertical force
    balance are part of the two-branch problem (docs/gravity.md).

    Parameters
    ----------
    parameters : ShapeParameters
    settings : SolverSettings, optional
    start : ShapeSolution, optional
        A converged asymmetric solution of the same model and stretching law, of
        nearby parameters (a fit's): one shooting solve from its state, with the
        same segment count and with gravity on or off in both. If that fails, or
        by default, the walk from the symmetric solution runs (docs/gravity.md
        section 12).

    Returns
    -------
    ShapeSolution
        ``success`` False with the reason if the capsule does not adsorb
        (sigma <= |gamma_A - gamma_B|), has no equilibrium under gravity (it
        would sink or rise through the interface), or the solve did not converge.
    """
    settings = settings or SolverSettings()
    target = parameters.dimensionless()
    n_segments = settings.n_segments or default_segments(target.replace(gamma=max(target.gamma, target.upper_gamma)))
    previous = None if start is None else start.two_branch_start
    if previous is not None and not _same_material(previous.problem.params, target):
        previous = None
    with single_threaded_blas():
        result = solve_asymmetric_dimensionless(target, settings, n_segments, previous)
    counters = dict(continuation_steps=result.continuation_steps, n_segments=n_segments)
    if not result.success:
        return failed_solution(parameters, result.message, **counters)
    problem, outcome = result.problem, result.outcome
    lower, upper = problem.profiles(outcome.x, outcome.meshes)
    hydrostatics = problem.hydrostatics(outcome.x, outcome.ends) if problem.gravity else None
    return package_solution(parameters, lower, upper, outcome.x[problem.pressure], problem.arc_of(outcome.x),
                            hydrostatics=hydrostatics, residual_norm=outcome.residual_norm,
                            iterations=outcome.iterations, two_branch_start=result, **counters)


def solve_sweep(parameters: ShapeParameters, sigmas: Iterable[float], settings: SolverSettings | None = None,
                progress: Callable[[ShapeSolution], None] | None = None) -> list[ShapeSolution]:
    """Solve a sequence of interface loads by continuation, one after the other.

    Each value starts from the previous converged solution; after a failure the
    next value starts again from the sphere, so one bad point does not end the sweep.

    Parameters
    ----------
    parameters : ShapeParameters
        Everything but sigma (its sigma is ignored).
    sigmas : iterable of float
        Interface loads, in the units of ``parameters``.
    progress : callable, optional
        Called with each solution as it is found.
    """
    settings = settings or SolverSettings()
    previous = None
    solutions = []
    for sigma in sigmas:
        point = replace(parameters, sigma=float(sigma))
        if point.symmetric:
            shooting = _solve_dimensionless(point, settings, previous)
            solution = _package(point, shooting)
            previous = shooting if shooting.success else None
        else:  # each asymmetric point walks from its own symmetric solution
            solution = solve_asymmetric(point, settings)
        solutions.append(solution)
        if progress is not None:
            progress(solution)
    return solutions


def _solve_dimensionless(parameters: ShapeParameters, settings: SolverSettings,
                         start: ShootingSolution | None) -> ShootingSolution:
    target = parameters.dimensionless()
    if start is not None and not _same_material(start.params, target):
        start = None
    n_segments = settings.n_segments or _segments_for(target, start)
    with single_threaded_blas():
        return solve_by_continuation(target, settings, n_segments, start)


def _same_material(a, b) -> bool:
    """Whether a solution for ``a`` can start a continuation to ``b``: one model and one stretching law."""
    return (a.model, a.law, a.mooney_rivlin_psi) == (b.model, b.law, b.mooney_rivlin_psi)


def _segments_for(target, start) -> int:
    """Default segment count, kept from a warm start unless the target needs many more.

    Keeping the count lets a continuation reuse the previous Jacobian and
    extrapolate the unknowns (the heuristic count changes with sigma).
    """
    needed = default_segments(target)
    if start is not None and needed <= 1.5 * start.problem.n_segments:
        return start.problem.n_segments
    return needed


def single_threaded_blas():
    """A context in which BLAS and LAPACK run on one thread.

    The solver's shooting systems (<= ~250 unknowns) and the fit's least-squares
    problems (a few thousand rows, <= ~10 columns) are too small to gain from
    threads: threaded BLAS only adds contention, which made solves up to 10x
    slower on a loaded 2-core machine, and a batch's worker processes already
    fill the cores.
    """
    return _blas_controller().limit(limits=1, user_api="blas")


@lru_cache(maxsize=1)
def _blas_controller():
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def output_mesh(solution: ShapeSolution, subdivisions: int = 4):
    """The integration mesh of a converged symmetric solution, each step cut into ``subdivisions``.

    Pass it to `resolve_on_mesh` for other solutions of nearby parameters: on one
    fixed mesh the contour is a smooth function of the parameters (an adaptive mesh
    moves its nodes from solve to solve, and the outline jumps with them by up to
    ~1e-5 R0), and the finer steps make its spline interpolation error negligible.

    Parameters
    ----------
    solution : ShapeSolution
        Converged, from `solve_shape` (symmetric).
    subdivisions : int

    Returns
    -------
    (ndarray, ndarray of int)
        The flat mesh and the segment offsets into it.
    """
    flat, offsets = solution.warm_start.outcome.meshes
    parts = []
    for k in range(offsets.size - 1):
        part = flat[offsets[k]:offsets[k + 1]]
        nodes = np.arange(part.size)
        parts.append(np.interp(np.linspace(0, part.size - 1, (part.size - 1) * subdivisions + 1), nodes, part))
    return np.concatenate(parts), np.concatenate([[0], np.cumsum([p.size for p in parts])]).astype(offsets.dtype)


def resolve_on_mesh(solution: ShapeSolution, mesh) -> ShapeSolution | None:
    """The converged ``solution`` with its contour integrated again on ``mesh`` (from `output_mesh`).

    Each segment's part of the mesh is stretched onto the segment, so a mesh taken
    from a solution with other parameters fits. Returns None when the segment
    counts differ or the replay leaves the physical domain.
    """
    shooting = solution.warm_start
    if shooting is None or mesh[1].size - 1 != shooting.problem.n_segments:
        return None
    solution = _package(solution.parameters, shooting, mesh)
    return solution if solution.success and np.all(np.isfinite(solution.contour.r)) else None


def _package(parameters: ShapeParameters, shooting: ShootingSolution, meshes=None) -> ShapeSolution:
    outcome = shooting.outcome
    counters = dict(residual_norm=outcome.residual_norm, iterations=outcome.iterations,
                    continuation_steps=shooting.continuation_steps,
                    n_segments=shooting.problem.n_segments)
    if not outcome.success:
        return failed_solution(parameters, outcome.message, **counters)
    s0, states = shooting.problem.profile(outcome.x, outcome.meshes if meshes is None else meshes)
    pressure = outcome.x[shooting.problem.pressure_index()]
    return package_solution(parameters, (s0, states), (s0, states), pressure, warm_start=shooting, **counters)


def kernels_compiled() -> bool:
    """Whether numba's on-disk cache holds the solver's main kernel.

    False means that the next solve compiles the kernels first (~15 s, once
    after an installation). Read from the cache folder numba reports; where
    that cannot be read, True (nothing to announce).
    """
    import os

    from . import _segments

    kernel = _segments.integrate_segments_adaptive
    try:
        folder = kernel._cache.cache_path
        prefix = f"_segments.{kernel.__name__}-"
        return any(name.startswith(prefix) and name.endswith(".nbi") for name in os.listdir(folder))
    except (AttributeError, OSError):
        return True
