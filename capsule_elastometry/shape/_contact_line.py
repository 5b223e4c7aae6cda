"""The asymmetric capsule: continuation in gamma_B and the contact line at the energy minimum.

Starting from the symmetric solution with gamma_B = gamma_A (and l = pi/2), the
upper tension is walked to its target. At every step of the walk the contact
line l of an elastic capsule is moved to the minimum of the total free energy
G(l) (eq. min-energy): Newton's method on the central differences
dG/dl ~ (G(l + h) - G(l - h)) / 2h and d2G/dl2, each G a converged shooting solve. The
transversality residual (eq. transversality2) is not used to find l, so it
remains an independent check of the optimum. The liquid has no rest shape: its
contact line is part of the shooting solution and needs no minimisation.

Gravity is walked in along the same path: the hydrostatic gradients grow with
gamma_B from 0 (the symmetric start has none) to their targets. G then includes
the meniscus and the hydrostatic energies, and its minimum in l is where the
transversality condition holds (docs/gravity.md section 6): under gravity l is
an unknown of the shooting fixed by that condition, one solve per step of the
walk instead of the probes of G (the minimum is checked by perturbation in the
tests).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass


from ._asymmetric import AsymmetricShooting
from ._gravity import equilibrium_failure
from ._continuation import solve_by_continuation
from .parameters import DimensionlessParameters
from ._shooting import NewtonOutcome, SolverSettings, newton
from .models import MODELS

#: half-width of the central difference of G in l (G ~ 1e-12 accurate -> dG/dl ~ 1e-8)
ENERGY_STEP = 1e-4
#: the Newton iteration on dG/dl stops when l moves less than this (the noise floor of dG/dl,
#: ~1e-8, divided by G'' ~ 1, makes smaller steps meaningless)
ARC_TOLERANCE = 3e-8
#: ... or when dG/dl is this small (its noise, ~1e-11 in G over 2h, is a few 1e-8)
SLOPE_TOLERANCE = 3e-8
MAX_NEWTON_STEPS = 12
#: largest move of the contact line in one Newton step
MAX_ARC_STEP = 0.15
MIN_GAMMA_STEP = 1e-3
#: first continuation step in gamma_B, as a fraction of sigma (a larger first
#: step of a strongly asymmetric case failed and cost more than the walk)
FIRST_GAMMA_STEP = 0.25
#: Newton iterations per shooting solve inside the energy minimisation
SOLVE_ITERATIONS = 15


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
    """Solve the two-branch problem for ``target``, walking gamma_B from gamma_A (and gravity from 0)."""
    reason = adsorption_failure(target) or equilibrium_failure(target)
    if reason is not None:
        return AsymmetricSolution(None, None, False, reason)
    weightless = target.replace(hydrostatic_lower=0.0, hydrostatic_upper=0.0)
    symmetric = solve_by_continuation(weightless.replace(gamma_b=None), settings, n_segments)
    if not symmetric.success:
        return AsymmetricSolution(None, symmetric.outcome, False,
                                  f"the symmetric start (gamma_B = gamma_A) failed: {symmetric.outcome.message}")
    x_sym = symmetric.outcome.x
    start = weightless.replace(gamma_b=target.gamma)
    problem = AsymmetricShooting(start, settings, n_segments)
    state = _solve_at(problem, problem.global_unknowns(x_sym, x_sym))
    return _walk_upper_gamma(start, target, state, settings, n_segments)


@dataclass
class _State:
    """A converged point of the walk: problem, Newton outcome and G."""

    problem: AsymmetricShooting
    outcome: NewtonOutcome
    free_energy: float


def _solve_at(problem: AsymmetricShooting, x0, inverse_jacobian=None) -> _State | None:
    outcome = newton(problem, x0, max_iterations=SOLVE_ITERATIONS, inverse_jacobian=inverse_jacobian)
    if not outcome.success:
        return None
    ends = problem.evaluate(outcome.x, outcome.meshes)[1]
    return _State(problem, outcome, problem.free_energy(ends))


def _walk_upper_gamma(start, target, state, settings, n_segments) -> AsymmetricSolution:
    """Continuation in gamma_B (and gravity); the contact line follows with one Newton
    step in l per intermediate step and is minimised fully at the target."""
    if state is None:
        return AsymmetricSolution(None, None, False, "the asymmetric start at gamma_B = gamma_A did not converge")
    change = abs(target.upper_gamma - start.gamma)
    t, steps, solves, curvature = 0.0, 0, 1, 1.0
    dt = 1.0 if change == 0 else min(1.0, FIRST_GAMMA_STEP * abs(target.sigma) / change)
    history = [(0.0, state)]
    while True:
        t_new = min(1.0, t + dt)
        params = _along(start, target, t_new)
        minimiser = _minimise_energy if t_new == 1.0 else _follow_minimum
        trial, derivative, used, curvature_new = minimiser(params, settings, n_segments,
                                                           _predicted(history, t_new), curvature)
        steps, solves = steps + 1, solves + used
        if trial is not None:
            state, t, curvature = trial, t_new, curvature_new
            history = (history + [(t, state)])[-2:]
            if t == 1.0:
                return _finish(state, derivative, steps, solves)
            dt = min(2.0 * dt, 1.0 - t)
            continue
        dt *= 0.25
        if dt < MIN_GAMMA_STEP:
            return AsymmetricSolution(None, None, False, _stalled(start, target, t, state),
                                      continuation_steps=steps, solves=solves)


def _along(start: DimensionlessParameters, target: DimensionlessParameters, t: float) -> DimensionlessParameters:
    """The point at fraction t of the walk: gamma_B and the hydrostatic gradients linear in t."""
    params = start.replace(gamma_b=start.gamma + t * (target.upper_gamma - start.gamma))
    if not target.gravity:
        return params
    return params.replace(hydrostatic_lower=t * target.hydrostatic_lower, hydrostatic_upper=t * target.hydrostatic_upper)


def _stalled(start, target, t, state: _State) -> str:
    """Why the walk stopped at fraction t: no contact line, or under gravity no equilibrium at all."""
    gamma_b = start.gamma + t * (target.upper_gamma - start.gamma)
    if not target.gravity:
        return (f"continuation in gamma_B stalled after gamma_B/T = {gamma_b:.6g}: no equilibrium contact line "
                "found beyond it")
    reached = state.problem.hydrostatics(state.outcome.x, state.problem.evaluate(state.outcome.x,
                                                                                 state.outcome.meshes)[1])
    heavy = reached.body_force < 0 if reached is not None else target.hydrostatic_lower + target.hydrostatic_upper < 0
    fate = ("sink through the interface (the meniscus cannot carry its net weight)" if heavy else
            "rise through the interface into liquid B (the meniscus cannot hold its net buoyancy down)")
    return (f"no equilibrium: the solution could be followed only to {t:.3g} of the gravity (gamma_B/T = "
            f"{gamma_b:.6g}); beyond it the capsule would {fate}, or the solver lost the branch")


def _predicted(history, t_new) -> _State:
    """Linear extrapolation of the unknowns and the contact line from the last two states.

    Measured on shells (sigma = 1, gamma_B = 0.1): it halves the cost at
    gamma_A/gamma_B = 10 and raises it at 5; extrapolating l alone was worse.
    """
    t1, last = history[-1]
    t0, before = history[0]
    if len(history) < 2 or before.outcome.x.shape != last.outcome.x.shape:  # gravity switched on in between
        return last
    weight = (t_new - t1) / (t1 - t0)
    x = last.outcome.x + weight * (last.outcome.x - before.outcome.x)
    arcs = last.problem.arc_of(last.outcome.x), before.problem.arc_of(before.outcome.x)
    arc = arcs[0] + weight * (arcs[0] - arcs[1])
    return _State(last.problem.moved_to(arc), dataclasses.replace(last.outcome, x=x), last.free_energy)


class _EnergyProbe:
    """Shooting solves at trial contact lines for fixed parameters, counting them."""

    def __init__(self, params, settings, n_segments):
        self.params, self.settings, self.n_segments = params, settings, n_segments
        self.solves = 0

    def solve(self, arc, guess: _State) -> _State | None:
        self.solves += 1
        problem = guess.problem.moved_to(arc, self.params)
        x0 = problem.unknowns_from(guess.problem, guess.outcome.x, guess.outcome.meshes)
        return _solve_at(problem, x0, guess.outcome.inverse_jacobian)

    def local_quadratic(self, arc, guess: _State):
        """G solved at arc and at arc +- h: (state at arc, dG/dl, d2G/dl2), or (None, nan, nan).

        The probes start from the centre solution, a distance h away, and
        converge in a few iterations.
        """
        centre = self.solve(arc, guess)
        ahead = None if centre is None else self.solve(arc + ENERGY_STEP, centre)
        behind = None if ahead is None else self.solve(arc - ENERGY_STEP, centre)
        if behind is None:
            return None, math.nan, math.nan
        slope = (ahead.free_energy - behind.free_energy) / (2 * ENERGY_STEP)
        second = (ahead.free_energy - 2 * centre.free_energy + behind.free_energy) / ENERGY_STEP**2
        return centre, slope, second


def _newton_step(arc, g, curvature):
    """Step to the minimum of a parabola with slope g and curvature G'' (at most MAX_ARC_STEP in l)."""
    step = g / curvature if curvature > 0 else math.copysign(MAX_ARC_STEP, g)
    return arc - max(-MAX_ARC_STEP, min(MAX_ARC_STEP, step))


def _follow_minimum(params, settings, n_segments, previous: _State, curvature: float):
    """One Newton step of l towards the minimum of G for ``params``.

    Returns (state or None, dG/dl before the step, solves, curvature).
    """
    if _solved_contact_line(params):
        return _solve_with_contact_line(params, settings, n_segments, previous, curvature)
    probe = _EnergyProbe(params, settings, n_segments)
    arc = previous.problem.contact_arc
    centre, g, second = probe.local_quadratic(arc, previous)
    if centre is None:
        return None, math.nan, probe.solves, curvature
    curvature = second if second > 0 else curvature
    state = probe.solve(_newton_step(arc, g, curvature), centre)
    return state, g, probe.solves, curvature


def _minimise_energy(params, settings, n_segments, previous: _State, curvature: float):
    """Contact line at the minimum of G for ``params``: Newton's method on dG/dl.

    dG/dl and G'' come from central differences of converged shooting solves
    (the transversality condition is not used). Stops when dG/dl reaches its
    noise floor or l moves less than ARC_TOLERANCE.

    Returns (state or None, dG/dl at the answer, number of shooting solves, G'' estimate).
    """
    if _solved_contact_line(params):
        return _solve_with_contact_line(params, settings, n_segments, previous, curvature)
    probe = _EnergyProbe(params, settings, n_segments)
    arc, guess = previous.problem.contact_arc, previous
    for _ in range(MAX_NEWTON_STEPS):
        centre, g, second = probe.local_quadratic(arc, guess)
        if centre is None:
            return None, math.nan, probe.solves, curvature
        curvature = second if second > 0 else curvature
        arc_new = _newton_step(arc, g, curvature)
        if abs(g) < SLOPE_TOLERANCE or abs(arc_new - arc) < ARC_TOLERANCE:
            return centre, g, probe.solves, curvature
        arc, guess = arc_new, centre
    return None, g, probe.solves, curvature


def _solved_contact_line(params: DimensionlessParameters) -> bool:
    """Whether the contact line is an unknown of the shooting: the liquid's, and any under gravity."""
    return not MODELS[params.model].elastic or params.gravity


def _solve_with_contact_line(params, settings, n_segments, previous: _State, curvature: float):
    """One shooting solve that places the contact line itself.

    The liquid's branch arcs are its unknowns; under gravity l is one, fixed by the
    transversality condition (dG/dl = 0; docs/gravity.md section 6), so that no
    probing of G is needed. Returns (state or None, dG/dl (0 for the liquid, not
    measured under gravity), 1 solve, curvature).
    """
    if not MODELS[params.model].elastic:
        problem = AsymmetricShooting(params, settings, n_segments)
    else:
        problem = previous.problem.moved_to(previous.problem.arc_of(previous.outcome.x), params)
    x0 = problem.unknowns_from(previous.problem, previous.outcome.x, previous.outcome.meshes)
    state = _solve_at(problem, x0, previous.outcome.inverse_jacobian)
    return state, (0.0 if not MODELS[params.model].elastic else math.nan), 1, curvature


def _finish(state: _State, derivative: float, steps: int, solves: int) -> AsymmetricSolution:
    ends = state.problem.evaluate(state.outcome.x, state.outcome.meshes)[1]
    return AsymmetricSolution(state.problem, state.outcome, True, "converged", free_energy=state.free_energy,
                              transversality_residual=float(state.problem.transversality_residual(ends)),
                              energy_derivative=float(derivative), continuation_steps=steps, solves=solves)
