"""Many images through the pipeline: in parallel on any `concurrent.futures` executor, stored as they finish.

`run_batch` submits every `FitTask` to the executor it is given (a
ProcessPoolExecutor on a workstation; a dask ``Client.get_executor()`` on a
cluster), appends each result to the HDF5 store the moment it arrives (so an
interrupted batch keeps what it finished), reports progress through a callback,
and returns the results in input order. Each image is fitted on its own, from
its own stage-1 start, so the results do not depend on the number of workers or
the order of completion. `run_joint` then fits the successful images together
with shared moduli.
"""

from __future__ import annotations

from concurrent.futures import as_completed
from dataclasses import replace

from .pipeline import TaskResult, extract, run_task, task_key

__all__ = ["run_batch", "run_parallel", "run_joint", "store_entry", "worker_initializer"]


#: units of the arrays a task result carries (the fitted shape is dimensionless, in R0)
ARRAY_UNITS = {"contour/x": "px", "contour/y": "px", "model/x": "px", "model/y": "px", "residuals": "px",
               "shape/s0": "R0", "shape/r": "R0", "shape/z": "R0", "shape/psi": "rad",
               "values": "see record fit.parameter_units", "stderr": "see record fit.parameter_units",
               "systematic": "see record fit.parameter_units", "covariance": "products of fit.parameter_units",
               "systematic_covariance": "products of fit.parameter_units", "correlation": "1"}


def store_entry(result: TaskResult) -> dict:
    """The `FitStore` entry of a task result, with the units of its arrays."""
    units = {name: ARRAY_UNITS[name] for name in result.arrays if name in ARRAY_UNITS}
    return {"name": result.path, "key": result.key, "status": result.status, "record": result.record,
            "arrays": result.arrays, "units": units}


def _resumed(task, key, stored):
    entry = stored[key]
    return TaskResult(task.path, entry["status"], entry["record"].get("message", ""), entry["record"],
                      key=key)


def run_batch(tasks, executor=None, store=None, resume=False, on_result=None) -> list[TaskResult]:
    """Run every task; store and report each result as it arrives.

    Parameters
    ----------
    tasks : sequence of FitTask
    executor : concurrent.futures.Executor, optional
        Runs `run_task` (which must be importable in its workers); None: one by
        one in this process.
    store : FitStore, optional
        Each result is appended (and committed) as soon as it arrives; the store
        stays open for the caller to close (it is a context manager).
    resume : bool
        With a store, tasks whose key the store has completed are not run again;
        their stored records are returned instead.
    on_result : callable, optional
        Called with each TaskResult as it arrives (progress, logging).

    Returns
    -------
    list of TaskResult
        In the order of ``tasks``.
    """
    tasks = list(tasks)
    results = [None] * len(tasks)
    pending = list(range(len(tasks)))
    if resume and store is not None:
        pending = _skip_completed(tasks, store, results, on_result)

    def arrived(index, result):
        results[index] = result
        if store is not None:
            store.append(store_entry(result))
        if on_result is not None:
            on_result(result)

    if executor is None:
        for index in pending:
            arrived(index, run_task(tasks[index]))
    else:
        futures = {executor.submit(run_task, tasks[index]): index for index in pending}
        for future in as_completed(futures):
            arrived(futures[future], future.result())
    return results


def _skip_completed(tasks, store, results, on_result):
    done = store.completed()
    if not done:
        return list(range(len(tasks)))
    stored = {entry["key"]: entry for entry in store.entries(done, arrays=False)}
    pending = []
    for index, task in enumerate(tasks):
        key = task_key(task)
        if key in done:
            results[index] = _resumed(task, key, stored)
            if on_result is not None:
                on_result(results[index])
        else:
            pending.append(index)
    return pending


def run_joint(tasks, results, gamma=None, model="shell", thickness=None, poisson=0.5, pixel_size=None):
    """Fit the successfully extracted images of one capsule jointly with shared moduli.

    Parameters
    ----------
    tasks : sequence of FitTask
        Their ``sigma`` differ from image to image.
    results : sequence of TaskResult
        The per-image results (their contours are reused; resumed ones are extracted again).
    gamma, model, thickness, poisson, pixel_size
        As for the single fits; model 'auto' is a shell unless any image's rim is
        not resolved. With the tasks' gravity options, the fit is under gravity
        (each image's traced meniscus is data too) and the record adds what
        gravity brings (`gravity.add_joint_gravity`). With sigma free each image's
        sigma is fitted, started from its meniscus alone; an extracted image
        without sigma from its meniscus makes the joint fit a failure naming it.

    Returns
    -------
    TaskResult
        Path 'joint', record from `report.joint_record`.
    """
    from .gravity import add_joint_gravity, meniscus_tension
    from .pipeline import choose_model, fixed_bending, gravity_inputs
    from .report import FitContext, joint_record
    from .shape_fit import fit_joint

    used = [(task, result) for task, result in zip(tasks, results) if result.status == "ok"]
    weight = gravity_inputs(replace(tasks[0], pixel_size=pixel_size)) if tasks else None
    free = weight is not None and tasks[0].sigma_free
    refusal = _without_meniscus_sigma(tasks, results, weight) if free else ""
    if refusal:
        return _joint_failure(refusal)
    if len(used) < 2:
        return _joint_failure(f"a joint fit needs at least two fitted images, got {len(used)}")
    contours = []
    for task, result in used:
        contours.append(result.contour if result.contour is not None else extract(task))
    notes = []
    if model == "auto":
        chosen = [choose_model(task, contour) for (task, _), contour in zip(used, contours)]
        model = "membrane" if any(m == "membrane" for m, _ in chosen) else "shell"
        notes = sorted({note for _, n in chosen for note in n})
    first = replace(used[0][0], thickness=thickness, pixel_size=pixel_size, poisson=poisson)
    tensions = None if weight is None else [meniscus_tension(contour, weight) for contour in contours]
    sigmas = [t.surface_tension for t in tensions] if free else [task.sigma for task, _ in used]
    fit = fit_joint(contours, sigmas, gamma=gamma, model=model, poisson=poisson,
                    reduced_bending=fixed_bending(first, contours[0]), law=first.law,
                    mooney_rivlin_psi=first.mooney_rivlin_psi, gravity=weight, sigma_free=free)
    resolved = all(bool(c.profile.edge_resolved) for c in contours)
    record = joint_record(fit, FitContext(pixel_size=pixel_size, poisson=poisson, rim_resolved=resolved,
                                          notes=tuple(notes)), [task.path for task, _ in used])
    if weight is not None:
        add_joint_gravity(record, fit, tensions, weight, poisson, free)
    status = "ok" if fit.success else "not_converged"
    arrays = {"values": fit.values, "stderr": fit.stderr, "systematic": fit.systematic,
              "covariance": fit.covariance, "systematic_covariance": fit.systematic_covariance,
              "correlation": fit.correlation} if fit.success else {}
    return TaskResult("joint", status, fit.message, record, arrays,
                      key="joint:" + ":".join(r.key for _, r in used))


def _without_meniscus_sigma(tasks, results, gravity):
    """Why a joint fit with sigma free cannot run: the first extracted image without sigma from its meniscus
    ('' if there is none).

    Its own fit failed for that reason; the joint fit names it rather than going on
    without it, since sigma free asks every image's meniscus to measure its sigma.
    """
    from .gravity import meniscus_tension
    from .report import input_label

    for result in results:
        contour = result.contour
        if result.status == "ok" or contour is None or not contour.success:
            continue
        tension = meniscus_tension(contour, gravity)
        if not tension.success:
            return (f"{input_label(result)}: --sigma free in a joint fit needs sigma from every image's meniscus, "
                    f"and this image has none ({tension.message})")
    return ""


def _joint_failure(message):
    record = {"kind": "joint", "stage": "joint", "converged": False, "status": "failed", "message": message,
              "warnings": []}
    return TaskResult("joint", "failed", message, record, key="joint:none")


def worker_initializer():
    """One OpenCV thread in this process, since the worker processes already fill the cores.

    For a pool of spawned workers (or a cluster's). Never call it in a forked
    child of a process that used OpenCV: it waits for threads the fork did not copy.
    """
    import cv2

    cv2.setNumThreads(1)


def run_parallel(tasks, jobs, store=None, resume=False, on_result=None) -> list[TaskResult]:
    """`run_batch` on a local pool of ``jobs`` processes that start warm.

    The first task runs in this process, which loads the compiled kernels and
    the solver table; the pool is then forked (on Linux) so that every worker
    inherits them instead of paying ~1.5 s each to load them again. OpenCV's
    threads are limited to one in the parent first, and the forked children
    leave OpenCV's thread settings alone: a child that touches the thread pool it
    inherited deadlocks. Elsewhere the pool spawns fresh workers, which set one
    OpenCV thread each. The children also inherit the store's open file, which
    they never touch (they return their results to this process, which writes
    them, and end without closing what they inherited).

    Parameters
    ----------
    tasks : sequence of FitTask
    jobs : int
        Worker processes, >= 1.
    store, resume, on_result
        As in `run_batch`.

    Returns
    -------
    list of TaskResult
        In the order of ``tasks``.
    """
    import multiprocessing
    import sys
    from concurrent.futures import ProcessPoolExecutor

    from capsule_elastometry.contour.video import close_videos

    tasks = list(tasks)
    if jobs <= 1 or len(tasks) <= 1:
        return run_batch(tasks, None, store, resume, on_result)
    worker_initializer()
    head = run_batch(tasks[:1], None, store, resume, on_result)
    fork = sys.platform.startswith("linux")
    if fork:
        close_videos()  # a video decoder's threads are not copied by the fork
    with ProcessPoolExecutor(max_workers=min(jobs, len(tasks) - 1), initializer=None if fork else worker_initializer,
                             mp_context=multiprocessing.get_context("fork" if fork else "spawn")) as pool:
        return head + run_batch(tasks[1:], pool, store, resume, on_result)
