"""Independent continuation sweeps, run serially or on a `concurrent.futures` executor.

A study is a list of `SweepTask` (one continuation sweep in sigma each: one per
gamma, per model or per E_B). The sweeps are independent, so they are the unit
of parallelism; inside a sweep each point warm-starts from the previous one and
stays in one process. The worker `solve_task` is a top-level function and its
result pickles (the solver's warm-start state is stripped), so any executor
works: a local process pool, a thread pool, a dask executor.

A point that does not converge is a `ShapeSolution` with ``success`` False and
its message; `point_failures` turns those into `PointFailure` records. The
sweep goes on after a failure (the solver restarts the next point from the sphere).
"""

from __future__ import annotations

import contextlib
import dataclasses
import traceback
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass
from typing import Callable, Iterator, Sequence

from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solution import ShapeSolution, failed_solution


@dataclass(frozen=True)
class SweepTask:
    """One continuation sweep of a study.

    Attributes
    ----------
    label : str
        Names the sweep in failure records and plots, e.g. ``"membrane, gamma/Y = 0.1"``.
    parameters : ShapeParameters
        Everything but sigma (its sigma is ignored).
    sigmas : tuple of float
        Interface loads in the order they are solved (continuation order).
    settings : SolverSettings or None
        Solver settings; None for the defaults.
    """

    label: str
    parameters: ShapeParameters
    sigmas: tuple
    settings: object = None


@dataclass(frozen=True)
class PointFailure:
    """A study point that did not converge (or was not solved), with the reason.

    Attributes
    ----------
    label : str
        The sweep (or row) it belongs to.
    parameters : ShapeParameters
        The point's parameters (dimensionless: R0 = 1, Y_2D = 1; liquid: gamma = 1).
    message : str
        Why it failed, as the solver said.
    """

    label: str
    parameters: ShapeParameters
    message: str


def solve_task(task: SweepTask, progress: Callable[[ShapeSolution], None] | None = None) -> list[ShapeSolution]:
    """Solve one sweep by continuation; the worker function of `run_sweeps`.

    Parameters
    ----------
    task : SweepTask
    progress : callable, optional
        Called with each solution as it is found (serial runs only: a callback
        does not cross process boundaries).

    Returns
    -------
    list of ShapeSolution
        One per sigma of the task, in order, without warm-start state (so they
        pickle). Non-convergence is a failed solution, never an exception; an
        unexpected error inside the solver fails the rest of the sweep with the
        error as the message instead of ending the study.
    """
    from capsule_elastometry.shape.solver import solve_sweep

    solutions = []

    def collect(solution):
        solutions.append(dataclasses.replace(solution, warm_start=None, two_branch_start=None))
        if progress is not None:
            progress(solutions[-1])

    try:
        solve_sweep(task.parameters, task.sigmas, task.settings, progress=collect)
    except Exception as error:  # noqa: BLE001 - a study records, it does not stop
        reason = f"solver raised {type(error).__name__}: {error} ({_origin(error)})"
        for sigma in task.sigmas[len(solutions):]:
            collect(failed_solution(dataclasses.replace(task.parameters, sigma=float(sigma)), reason))
    return solutions


def run_sweeps(tasks: Sequence, executor: Executor | None = None, progress: Callable[[int], None] | None = None,
               worker: Callable = solve_task) -> list[list[ShapeSolution]]:
    """Run independent sweeps, serially or on ``executor``; results in the order of ``tasks``.

    Parameters
    ----------
    tasks : sequence of SweepTask
        (or of whatever ``worker`` takes).
    executor : concurrent.futures.Executor, optional
        Runs one task per submission; None runs them one after the other in
        this process. The numbers do not depend on the choice.
    progress : callable, optional
        Called as progress(n) with the number of points just finished: after
        each point when serial, after each sweep on an executor.
    worker : callable
        Top-level function task -> list of ShapeSolution (picklable); it must
        accept ``progress=`` as a keyword when run serially.
    """
    if executor is None:
        point_done = None if progress is None else (lambda solution: progress(1))
        return [worker(task, progress=point_done) for task in tasks]
    futures = [executor.submit(worker, task) for task in tasks]
    results = []
    for future in futures:
        results.append(future.result())
        if progress is not None:
            progress(len(results[-1]))
    return results


def point_failures(label: str, solutions: Sequence[ShapeSolution]) -> list[PointFailure]:
    """The failed points of one sweep as `PointFailure` records."""
    return [PointFailure(label, solution.parameters, str(solution.message))
            for solution in solutions if not solution.success]


def count_points(tasks: Sequence[SweepTask]) -> int:
    """Number of points of a list of sweeps (for a progress bar's length)."""
    return sum(len(task.sigmas) for task in tasks)


@contextlib.contextmanager
def study_executor(jobs: int) -> Iterator[Executor | None]:
    """The executor `--jobs N` asks for: None (serial) for 1, a process pool of N otherwise.

    Parameters
    ----------
    jobs : int
        Number of worker processes, >= 1.
    """
    if jobs < 1:
        raise ValueError(f"`jobs` must be at least 1, got {jobs}")
    if jobs == 1:
        yield None
        return
    with ProcessPoolExecutor(max_workers=jobs) as executor:
        yield executor


def _origin(error: BaseException) -> str:
    frame = traceback.extract_tb(error.__traceback__)[-1:]
    return f"{frame[0].filename}:{frame[0].lineno}" if frame else "unknown origin"
