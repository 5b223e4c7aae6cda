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
from .shooting import NewtonOutcome, SolverSettings, SymmetricShooting, newton
from .shape_equations import N_STATE, PSI, R, TAU

#: a membrane's equations are singular at tau_s = 0, so its sphere needs gamma > 0
MEMBRANE_START_GAMMA = 0.05
#: shells start from this E_B and are continued down to smaller ones
SHELL_START_BENDING = 1e-2
MIN_STEP = 1e-4


@dataclass
class ShootingSolution:
    """A converged (or failed) shooting solution with what a warm start needs."""

    params: DimensionlessParameters
    problem: SymmetricShooting
    outcome: NewtonOutcome
    continuation_steps: int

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
    if problem.model == 0:
        apex = [2.0 * gamma, 0.5 * math.pi]
    elif problem.n_apex == 2:
        apex = [1.0, 2.0 * gamma]
    else:
        apex = [1.0, 1.0, 2.0 * gamma]
    return problem.unknowns_from_profile(s0, states, apex)


def start_parameters(target: DimensionlessParameters) -> DimensionlessParameters:
    """The easy sphere problem that the continuation starts from."""
    gamma, bending = target.gamma, target.bending
    if target.model == "membrane":
        gamma = max(gamma, MEMBRANE_START_GAMMA)
    if target.model == "shell":
        bending = max(bending, SHELL_START_BENDING)
    return target.replace(sigma=0.0, gamma=gamma, bending=bending)


def interpolate(a: DimensionlessParameters, b: DimensionlessParameters, t: float) -> DimensionlessParameters:
    """Point at fraction t of the straight path a -> b (E_B geometrically)."""
    if a.bending > 0 and b.bending > 0:
        bending = a.bending * (b.bending / a.bending) ** t
    else:
        bending = a.bending + t * (b.bending - a.bending)
    return a.replace(
        sigma=a.sigma + t * (b.sigma - a.sigma),
        gamma=a.gamma + t * (b.gamma - a.gamma),
        bending=bending,
        poisson=a.poisson + t * (b.poisson - a.poisson),
    )


def solve_by_continuation(target: DimensionlessParameters, settings: SolverSettings, n_segments: int,
                          start: ShootingSolution | None = None) -> ShootingSolution:
    """Solve ``target``, continuing from ``start`` or else from the sphere.

    From the sphere the path runs first in sigma (at the easy gamma and E_B),
    then in gamma and E_B to the target values.
    """
    if start is None:
        easy = start_parameters(target)
        problem = SymmetricShooting(easy, settings, n_segments)
        x = sphere_unknowns(problem)
        waypoints = [easy, easy.replace(sigma=target.sigma), target]
    else:
        problem = SymmetricShooting(start.params, settings, n_segments)
        x = _transfer(start, problem)
        waypoints = [start.params, target]
    total_steps = 0
    outcome = None
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        if a == b and outcome is not None:
            continue
        outcome, steps = _continue_leg(a, b, x, settings, n_segments)
        total_steps += steps
        if not outcome.success:
            break
        x = outcome.x
    final_problem = SymmetricShooting(target, settings, n_segments)
    return ShootingSolution(target, final_problem, outcome, total_steps)


def _transfer(start: ShootingSolution, problem: SymmetricShooting) -> np.ndarray:
    """Unknowns for ``problem`` from a solution with possibly other segments."""
    old = start.problem
    if old.n_segments == problem.n_segments:
        return start.outcome.x.copy()
    s0, states = old.profile(start.outcome.x, start.outcome.meshes)
    return problem.unknowns_from_profile(s0, states, start.outcome.x[: old.n_apex])


def _continue_leg(a, b, x, settings, n_segments):
    """Walk t from 0 to 1 on the path a -> b with an adaptive step.

    Returns the outcome at t = 1 (or the first failure) and the number of steps.
    """
    history = []  # (t, x) of converged points, for the secant predictor
    t, dt, steps = 0.0, 1.0, 0
    outcome = newton(SymmetricShooting(a, settings, n_segments), x)
    if not outcome.success:
        return outcome, steps
    history.append((0.0, outcome.x))
    while t < 1.0:
        t_new = min(1.0, t + dt)
        problem = SymmetricShooting(interpolate(a, b, t_new), settings, n_segments)
        trial = newton(problem, _predict(history, t_new), max_iterations=12)
        steps += 1
        if trial.success:
            t, outcome = t_new, trial
            history = (history + [(t, trial.x)])[-2:]
            dt = min(2.0 * dt, 1.0) if trial.iterations <= 5 else dt
            continue
        dt *= 0.25
        if dt < MIN_STEP:
            sigma = interpolate(a, b, t).sigma
            trial.message = (f"continuation stalled after sigma/T = {sigma:.6g} "
                             f"(no solution found beyond it): {trial.message}")
            return trial, steps
    return outcome, steps


def _predict(history, t_new):
    """Secant extrapolation of the unknowns to t_new from the last two points."""
    if len(history) < 2:
        return history[-1][1]
    (t0, x0), (t1, x1) = history
    return x1 + (x1 - x0) * ((t_new - t1) / (t1 - t0))
