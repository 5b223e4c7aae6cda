"""The asymmetric capsule: continuation in gamma_B and the contact line at the energy minimum.

Starting from the symmetric solution with gamma_B = gamma_A (and l = pi/2), the
upper tension is walked to its target. At every step of the walk the contact
line l of an elastic capsule is moved to the minimum of the total free energy
G(l) (eq. min-energy): a secant iteration on the central difference
dG/dl ~ (G(l + h) - G(l - h)) / 2h, each G a converged shooting solve. The
transversality residual (eq. transversality2) is not used to find l, so it
remains an independent check of the optimum. The liquid has no rest shape: its
contact line is part of the shooting solution and needs no minimisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .asymmetric import AsymmetricShooting
from .continuation import solve_by_continuation
from .parameters import DimensionlessParameters
from .shooting import NewtonOutcome, SolverSettings, newton

#: half-width of the central difference of G in l (G ~ 1e-12 accurate -> dG/dl ~ 1e-8)
ENERGY_STEP = 1e-4
#: the secant on dG/dl stops when l moves less than this
ARC_TOLERANCE = 1e-9
MAX_SECANT_STEPS = 12
MIN_GAMMA_STEP = 1e-3


@dataclass
class AsymmetricSolution:
    """Converged (or failed) asymmetric solve, dimensionless."""

    problem: AsymmetricShooting | None
    outcome: NewtonOutcome | None
    success: bool
    message: str
    free_energy: float = math.nan
    transversality_residual: float = math.nan
    energy_derivative: float = math.nan
    continuation_steps: int = 0
    solves: int = 0


def adsorption_failure(params: DimensionlessParameters) -> str | None:
    """Why the capsule does not adsorb (sigma <= |gamma_A - gamma_B|), or None if it does."""
    gamma_a, gamma_b = params.gamma, params.upper_gamma
    if params.sigma > abs(gamma_a - gamma_b):
        return None
    stays = "B (upper)" if gamma_a > gamma_b else "A (lower)"
    return (f"the capsule does not adsorb: sigma <= |gamma_A - gamma_B| "
            f"({params.sigma:.6g} <= {abs(gamma_a - gamma_b):.6g} in units of T); it stays in liquid {stays}")


def solve_asymmetric_dimensionless(target: DimensionlessParameters, settings: SolverSettings,
                                   n_segments: int) -> AsymmetricSolution:
    """Solve the two-branch problem for ``target``, walking gamma_B from gamma_A."""
    reason = adsorption_failure(target)
    if reason is not None:
        return AsymmetricSolution(None, None, False, reason)
    symmetric = solve_by_continuation(target.replace(gamma_b=None), settings, n_segments)
    if not symmetric.success:
        return AsymmetricSolution(None, symmetric.outcome, False,
                                  f"the symmetric start (gamma_B = gamma_A) failed: {symmetric.outcome.message}")
    x_sym = symmetric.outcome.x
    start = target.replace(gamma_b=target.gamma)
    problem = AsymmetricShooting(start, settings, n_segments)
    state = _solve_at(problem, problem.global_unknowns(x_sym, x_sym))
    return _walk_upper_gamma(start, target, state, settings, n_segments)


@dataclass
class _State:
    """A converged point of the walk: problem, Newton outcome and G."""

    problem: AsymmetricShooting
    outcome: NewtonOutcome
    free_energy: float
    solves: int = 1


def _solve_at(problem: AsymmetricShooting, x0, inverse_jacobian=None) -> _State | None:
    outcome = newton(problem, x0, inverse_jacobian=inverse_jacobian)
    if not outcome.success:
        return None
    ends = problem.evaluate(outcome.x, outcome.meshes)[1]
    return _State(problem, outcome, problem.free_energy(ends))


def _walk_upper_gamma(start, target, state, settings, n_segments) -> AsymmetricSolution:
    """Continuation in gamma_B with the contact line re-minimised at every step."""
    if state is None:
        return AsymmetricSolution(None, None, False, "the asymmetric start at gamma_B = gamma_A did not converge")
    t, dt, steps, solves = 0.0, 1.0, 0, 1
    derivative = 0.0
    while True:
        t_new = min(1.0, t + dt)
        params = start.replace(gamma_b=start.gamma + t_new * (target.upper_gamma - start.gamma))
        trial, derivative, used = _minimise_energy(params, settings, n_segments, state)
        steps, solves = steps + 1, solves + used
        if trial is not None:
            state, t = trial, t_new
            if t == 1.0:
                return _finish(state, derivative, steps, solves)
            dt = min(2.0 * dt, 1.0 - t)
            continue
        dt *= 0.25
        if dt < MIN_GAMMA_STEP:
            gamma_b = start.gamma + t * (target.upper_gamma - start.gamma)
            return AsymmetricSolution(None, None, False, f"continuation in gamma_B stalled after gamma_B/T = "
                                      f"{gamma_b:.6g}: no equilibrium contact line found beyond it",
                                      continuation_steps=steps, solves=solves)


def _minimise_energy(params, settings, n_segments, previous: _State):
    """Contact line at the minimum of G for ``params``, from the previous state.

    Returns (state or None, dG/dl at the answer, number of shooting solves).
    """
    if params.model == "liquid":
        problem = AsymmetricShooting(params, settings, n_segments)
        state = _solve_at(problem, previous.outcome.x, previous.outcome.inverse_jacobian)
        return state, 0.0, 1
    solves = 0

    def solve(arc, guess: _State):
        nonlocal solves
        solves += 1
        problem = AsymmetricShooting(params, settings, n_segments, arc)
        return _solve_at(problem, guess.outcome.x, guess.outcome.inverse_jacobian)

    def slope(arc, guess):
        ahead, behind = solve(arc + ENERGY_STEP, guess), solve(arc - ENERGY_STEP, guess)
        if ahead is None or behind is None:
            return None, None
        return (ahead.free_energy - behind.free_energy) / (2 * ENERGY_STEP), ahead

    arc = previous.problem.contact_arc
    g, guess = slope(arc, previous)
    if g is None:
        return None, math.nan, solves
    # first step along -dG/dl with a unit curvature guess, then secant steps
    arc_prev, g_prev = arc, g
    arc = arc - math.copysign(min(abs(g), 0.05), g)
    for _ in range(MAX_SECANT_STEPS):
        g, ahead = slope(arc, guess)
        if g is None:
            return None, math.nan, solves
        guess = ahead
        if g == g_prev:
            break
        arc_next = arc - g * (arc - arc_prev) / (g - g_prev)
        arc_next = min(max(arc_next, arc - 0.1), arc + 0.1)
        arc_prev, g_prev, arc = arc, g, arc_next
        if abs(arc - arc_prev) < ARC_TOLERANCE:
            break
    else:
        return None, g, solves
    state = solve(arc, guess)
    if state is not None:
        state.solves = solves
    return state, g, solves


def _finish(state: _State, derivative: float, steps: int, solves: int) -> AsymmetricSolution:
    ends = state.problem.evaluate(state.outcome.x, state.outcome.meshes)[1]
    return AsymmetricSolution(state.problem, state.outcome, True, "converged", free_energy=state.free_energy,
                              transversality_residual=float(state.problem.transversality_residual(ends)),
                              energy_derivative=float(derivative), continuation_steps=steps, solves=solves)
