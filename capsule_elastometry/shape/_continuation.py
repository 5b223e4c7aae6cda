"""Parameter continuation from the undeformed sphere to the requested shape.

Hard cases (large sigma, small E_B, a membrane with gamma -> 0) are reached by
walking from an easy problem with a known solution, the sphere at sigma = 0,
along a path in parameter space, with an adaptive step and a secant predictor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .parameters import DimensionlessParameters
from ._shooting import NewtonOutcome, SolverSettings, SymmetricShooting, newton
from ._state import N_STATE, PSI, R, TAU
from .models import MODELS

MIN_STEP = 1e-4
#: Newton iterations per continuation step before the step is retried shorter
STEP_ITERATIONS = 12


@dataclass
class ShootingSolution:
    """A converged (or failed) shooting solution with what a warm start needs."""

    params: DimensionlessParameters
    problem: SymmetricShooting
    outcome: NewtonOutcome
    continuation_steps: int
    #: (params, unknowns) of up to two solutions this one was continued from, oldest
    #: first, for the extrapolating predictor of the next warm start
    predecessors: tuple = ()

    @property
    def success(self) -> bool:
        return self.outcome.success


def sphere_unknowns(problem: SymmetricShooting) -> np.ndarray:
    """Unknowns of the exact sphere solution at sigma = 0 (lambda = 1, tau = gamma, p0 = 2 gamma)."""
    gamma = problem.params.gamma
    s0 = np.linspace(0.0, 0.5 * math.pi, 65)
    states = np.zeros((s0.size, N_STATE))
    states[:, R] = np.sin(s0)
    states[:, PSI] = s0
    states[:, TAU] = gamma
    return problem.unknowns_from_profile(s0, states, problem.spec.sphere_apex(gamma))


def start_parameters(target: DimensionlessParameters) -> DimensionlessParameters:
    """The sphere problem that the continuation starts from.

    The unit sphere with lambda = 1, tau = gamma, p0 = 2 gamma solves every model
    and law at sigma = 0 and the rest volume for any E_B, so only a model with a
    positive ``start_gamma`` (the membrane, whose tensions are singular at
    gamma = 0) starts elsewhere.
    """
    return target.replace(sigma=0.0, gamma=max(target.gamma, MODELS[target.model].start_gamma), volume_ratio=1.0)


def interpolate(a: DimensionlessParameters, b: DimensionlessParameters, t: float) -> DimensionlessParameters:
    """Point at fraction t of the straight path a -> b (E_B geometrically)."""
    if a.reduced_bending > 0 and b.reduced_bending > 0:
        bending = a.reduced_bending * (b.reduced_bending / a.reduced_bending) ** t
    else:
        bending = a.reduced_bending + t * (b.reduced_bending - a.reduced_bending)
    return a.replace(
        sigma=a.sigma + t * (b.sigma - a.sigma),
        gamma=a.gamma + t * (b.gamma - a.gamma),
        reduced_bending=bending,
        poisson=a.poisson + t * (b.poisson - a.poisson),
        volume_ratio=a.volume_ratio + t * (b.volume_ratio - a.volume_ratio),
    )


def solve_by_continuation(target: DimensionlessParameters, settings: SolverSettings, n_segments: int,
                          start: ShootingSolution | None = None, step_iterations: int = STEP_ITERATIONS,
                          problem_type: type = SymmetricShooting) -> ShootingSolution:
    """Solve ``target``, continuing from ``start`` or else from the sphere.

    From the sphere the path runs first in sigma (at the starting gamma), then
    in gamma and the volume to the target values. ``step_iterations`` bounds the
    Newton iterations of each step before it is retried shorter. ``problem_type``
    is the shooting problem solved (a `SymmetricShooting` or a subclass).
    """
    inverse_jacobian, predecessors = None, ()
    if start is None:
        easy = start_parameters(target)
        problem = problem_type(easy, settings, n_segments)
        x = sphere_unknowns(problem)
        waypoints = [easy, easy.replace(sigma=target.sigma), target]
        history = [(0.0, x)]
    else:
        problem = problem_type(start.params, settings, n_segments)
        x = _transfer(start, problem)
        waypoints = [start.params, target]
        history = _warm_history(start, target, x)
        if start.problem.n_segments == n_segments:
            inverse_jacobian = start.outcome.inverse_jacobian
            predecessors = (start.predecessors + ((start.params, start.outcome.x),))[-2:]
    total_steps = 0
    outcome = None
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        if a == b and outcome is not None:
            continue  # nothing to walk (the sphere is not solved for itself)
        outcome, steps = _continue_leg(a, b, history, settings, n_segments, inverse_jacobian, step_iterations,
                                       problem_type)
        total_steps += steps
        if not outcome.success:
            break
        history, inverse_jacobian = [(0.0, outcome.x)], outcome.inverse_jacobian
    final_problem = problem_type(target, settings, n_segments)
    return ShootingSolution(target, final_problem, outcome, total_steps, predecessors)


def _warm_history(start: ShootingSolution, target: DimensionlessParameters, x: np.ndarray) -> list:
    """Points (t, x) behind a warm start on the path start -> target, for the predictor.

    Earlier solutions are used when they lie on the same path, i.e. differ from
    start and target in sigma only.
    """
    history = [(0.0, x)]
    span = target.sigma - start.params.sigma
    if span == 0.0 or target.replace(sigma=start.params.sigma) != start.params:
        return history
    for params, unknowns in reversed(start.predecessors):
        on_path = params.replace(sigma=start.params.sigma) == start.params
        if not on_path or unknowns.shape != x.shape or any(params.sigma == start.params.sigma + t * span
                                                             for t, _ in history):
            break
        history.insert(0, ((params.sigma - start.params.sigma) / span, unknowns))
    return history


def _transfer(start: ShootingSolution, problem: SymmetricShooting) -> np.ndarray:
    """Unknowns for ``problem`` from a solution with possibly other segments."""
    old = start.problem
    if old.n_segments == problem.n_segments:
        return start.outcome.x.copy()
    s0, states = old.profile(start.outcome.x, start.outcome.meshes)
    return problem.unknowns_from_profile(s0, states, start.outcome.x[: old.n_apex])


def _continue_leg(a, b, history, settings, n_segments, inverse_jacobian=None, step_iterations=STEP_ITERATIONS,
                  problem_type=SymmetricShooting):
    """Walk t from 0 to 1 on the path a -> b with an adaptive step.

    ``history`` holds converged points (t, x), the last one at t = 0 (it is only
    solved for when a == b); ``inverse_jacobian`` approximates the inverse shooting
    Jacobian there.
    Returns the outcome at t = 1 (or the first failure) and the number of steps.
    """
    if a == b:
        problem = problem_type(b, settings, n_segments)
        return newton(problem, history[-1][1], inverse_jacobian=inverse_jacobian), 1
    t, dt, steps = 0.0, 1.0, 0
    while True:
        t_new = min(1.0, t + dt)
        problem = problem_type(interpolate(a, b, t_new), settings, n_segments)
        trial = newton(problem, extrapolated(history, t_new), max_iterations=step_iterations,
                       inverse_jacobian=inverse_jacobian)
        steps += 1
        if trial.success:
            if t_new == 1.0:
                return trial, steps
            t, inverse_jacobian = t_new, trial.inverse_jacobian
            history = (history + [(t, trial.x)])[-3:]
            dt = min(2.0 * dt, 1.0) if trial.iterations <= 8 else dt
            continue
        dt *= 0.25
        if dt < MIN_STEP:
            sigma = interpolate(a, b, t).sigma
            trial.message = (f"continuation stalled after sigma/T = {sigma:.6g} "
                             f"(no solution found beyond it): {trial.message}")
            return trial, steps


def extrapolated(history, t_new):
    """Polynomial extrapolation (Lagrange, degree <= 2) to t_new of the last three points (t, x) of ``history``."""
    points = history[-3:]
    prediction = np.zeros_like(points[-1][1])
    for i, (t_i, x_i) in enumerate(points):
        weight = 1.0
        for j, (t_j, _) in enumerate(points):
            if j != i:
                weight *= (t_new - t_j) / (t_i - t_j)
        prediction += weight * x_i
    return prediction
