"""The asymmetric capsule: continuation in gamma_B, the contact line at the energy minimum.

Starting from the symmetric solution with gamma_B = gamma_A (and l = pi/2), the
upper tension is walked to its target, one shooting solve per step. The contact
line's rest arc l of an elastic capsule is an unknown of that solve, fixed by the
transversality condition (eq. transversality2, tau_s - gamma continuous across
the contact line), which is dG/dl = 0 for the total free energy G (eq.
min-energy): the contact line sits at the minimum of G(l) (checked by perturbation
in the tests). The liquid has no rest shape: its branch arcs are unknowns of the
shooting.

Gravity is walked in along the same path: the hydrostatic gradients grow with
gamma_B from 0 (the symmetric start has none) to their targets. G then includes
the meniscus and the hydrostatic energies, and the transversality condition is
still dG/dl = 0 (docs/gravity.md section 6).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ._asymmetric import AsymmetricShooting
from ._gravity import equilibrium_failure
from ._continuation import extrapolated, solve_by_continuation
from .parameters import DimensionlessParameters
from ._factored import factored_inverse
from ._shooting import NewtonOutcome, SolverSettings, SymmetricShooting, newton
from .models import MODELS

MIN_GAMMA_STEP = 1e-3
#: integration tolerance and residual of the walk's symmetric start and intermediate points
COARSE_RTOL = 1e-8
COARSE_TOLERANCE = 1e-6
#: step in the walk's fraction t of the forward difference dF/dt for the tangent at its start
TANGENT_STEP = 1e-6
#: first continuation step in gamma_B, as a fraction of sigma: at sigma = 1 the walk to
#: gamma_A/gamma_B = 2 and 5 is then one step; a whole first step to 10 cost more than two
FIRST_GAMMA_STEP = 0.5
#: Newton iterations per continuation step of the symmetric start (its default of 12 left
#: shells at gamma_A = 0.2 and 0.5 a few iterations short of converging in one step, and the
#: step halving then took 4-14 steps)
START_ITERATIONS = 25
#: Newton iterations per shooting solve of the walk (a step that needs more is retried shorter)
SOLVE_ITERATIONS = 15
#: the first step of the symmetric start's adaptive integrations, as a fraction of a segment (the symmetric
#: solves' 1 % spent two steps of a segment's 3-6 growing the step); from 20 % on, a shell with 128 segments
#: (E_B = 2e-6 Y R0^2, sigma 1, gamma 0.2/0.1) found no first step of the walk
START_FIRST_STEP = 0.05


@dataclass
class AsymmetricSolution:
    """Converged (or failed) asymmetric solve, dimensionless."""

    problem: AsymmetricShooting | None
    outcome: NewtonOutcome | None
    success: bool
    message: str
    free_energy: float = math.nan
    transversality_residual: float = math.nan
    continuation_steps: int = 0


def adsorption_failure(params: DimensionlessParameters) -> str | None:
    """Why the capsule does not adsorb (sigma <= |gamma_A - gamma_B|), or None if it does."""
    gamma_a, gamma_b = params.gamma, params.upper_gamma
    if params.sigma > abs(gamma_a - gamma_b):
        return None
    stays = "B (upper)" if gamma_a > gamma_b else "A (lower)"
    return (f"the capsule does not adsorb: sigma <= |gamma_A - gamma_B| "
            f"({params.sigma:.6g} <= {abs(gamma_a - gamma_b):.6g} in units of T); it stays in liquid {stays}")


def solve_asymmetric_dimensionless(target: DimensionlessParameters, settings: SolverSettings, n_segments: int,
                                   start: AsymmetricSolution | None = None) -> AsymmetricSolution:
    """Solve the two-branch problem for ``target``, walking gamma_B from gamma_A (and gravity from 0).

    With ``start``, a converged solution of nearby parameters (same model), one
    shooting solve from it is tried first.
    """
    reason = adsorption_failure(target) or equilibrium_failure(target)
    if reason is not None:
        return AsymmetricSolution(None, None, False, reason)
    continued = None if start is None else _continued(start, target, settings, n_segments)
    if continued is not None:
        return continued
    weightless = target.replace(hydrostatic_lower=0.0, hydrostatic_upper=0.0)
    symmetric = solve_by_continuation(weightless.replace(gamma_b=None), _coarse(settings), n_segments,
                                      step_iterations=START_ITERATIONS, problem_type=_StartShooting)
    if not symmetric.success:
        return AsymmetricSolution(None, symmetric.outcome, False,
                                  f"the symmetric start (gamma_B = gamma_A) failed: {symmetric.outcome.message}")
    start = weightless.replace(gamma_b=target.gamma)
    return _walk_upper_gamma(start, target, _mirrored_start(start, target, symmetric.outcome, settings, n_segments),
                             settings, n_segments)


def _mirrored_start(start, target, symmetric: NewtonOutcome, settings, n_segments) -> _State:
    """The walk's first point: the symmetric solution as both branches, l = pi/2, not solved again.

    It solves the two-branch problem to the symmetric solve's tolerance (the two
    halves double the volume's residual, which a Newton step would only polish).
    Each branch is the symmetric problem itself (the upper one mirrored), so the
    symmetric solve's end states and meshes serve both, not integrated again.
    Without gravity it carries the walk's tangent for the first prediction.
    """
    problem = AsymmetricShooting(start, _coarse(settings), n_segments)
    x = problem.global_unknowns(symmetric.x, symmetric.x)
    ends, meshes = (symmetric.ends, symmetric.ends), (symmetric.meshes, symmetric.meshes)
    residual = problem.residual(x, ends)
    state = _State(problem, NewtonOutcome(x, meshes, True, "the symmetric solution", 0,
                                          float(np.max(np.abs(residual))), ends=ends), problem.free_energy(ends))
    if target.gravity:  # gravity switches on in the first step: another layout of the unknowns
        return state
    return _with_tangent(state, residual, _along(start, target, TANGENT_STEP))


class _StartShooting(SymmetricShooting):
    """The symmetric problem of the walk's start, with Jacobians as the walk's own: on thinned meshes, their node
    mismatches' rows assembled from the segments each unknown moves, kept as LU factors; its adaptive
    integrations start at `START_FIRST_STEP` of a segment.

    (`AsymmetricShooting.jacobian`, `factored_inverse`.) The start only seeds the walk; the symmetric solves keep
    their integration and Jacobians, and so their results.
    """

    inverse = staticmethod(factored_inverse)
    first_step = START_FIRST_STEP

    def jacobian(self, x, ends, meshes) -> np.ndarray:
        ends, meshes = self.on_thinned_mesh(x, meshes) or (ends, meshes)
        steps = self.steps(x)
        segment_ends = self.perturbed_segment_ends(x, meshes, steps)
        conditions = (self.end_residuals(self.perturbed_ends(ends, segment_ends)) - self.end_residuals(ends[None]))
        jacobian = np.zeros((self.n_unknowns, self.n_unknowns))
        mismatches, unknowns, values = self.mismatch_jacobian(ends, segment_ends, steps)
        jacobian[mismatches, unknowns] = values
        jacobian[self.node_scale.size:] = (conditions / steps[:, None]).T
        return jacobian


@dataclass
class _State:
    """A point of the walk: problem, Newton outcome and G (and the walk's tangent dx/dt, if known)."""

    problem: AsymmetricShooting
    outcome: NewtonOutcome
    free_energy: float
    tangent: np.ndarray | None = None


def _with_tangent(state: _State, residual, ahead: DimensionlessParameters) -> _State:
    """``state`` with the tangent dx/dt = -J^-1 dF/dt of the walk, and J^-1 to start the first step.

    dF/dt is a forward difference to ``ahead``, the walk at t = TANGENT_STEP, on the
    same mesh; J is the finite-difference Jacobian the first step would build anyway.
    """
    problem, outcome = state.problem, state.outcome
    inverse = problem.inverse(problem.jacobian(outcome.x, outcome.ends, outcome.meshes))
    shifted = problem.moved_to(problem.contact_arc, ahead).evaluate(outcome.x, outcome.meshes)[0]
    if inverse is None or shifted is None:
        return state
    tangent = -(inverse @ ((shifted - residual) / TANGENT_STEP))
    return _State(problem, dataclasses.replace(outcome, inverse_jacobian=inverse), state.free_energy, tangent)


def _solve_at(problem: AsymmetricShooting, x0, inverse_jacobian=None) -> _State | None:
    outcome = newton(problem, x0, max_iterations=SOLVE_ITERATIONS, inverse_jacobian=inverse_jacobian)
    if not outcome.success:
        return None
    return _State(problem, outcome, problem.free_energy(outcome.ends))


def _walk_upper_gamma(start, target, state, settings, n_segments) -> AsymmetricSolution:
    """Continuation in gamma_B (and gravity), one shooting solve per step, with an adaptive step."""
    change = abs(target.upper_gamma - start.gamma)
    t, steps = 0.0, 0
    dt = 1.0 if change == 0 else min(1.0, FIRST_GAMMA_STEP * abs(target.sigma) / change)
    history = [(0.0, state)]
    while True:
        t_new = min(1.0, t + dt)
        trial = _solve_step(_along(start, target, t_new), settings if t_new == 1.0 else _coarse(settings),
                            n_segments, _predicted(history, t_new))
        steps += 1
        if trial is not None:
            state, t = trial, t_new
            history = (history + [(t, state)])[-3:]
            if t == 1.0:
                return _finish(state, steps)
            dt = min(2.0 * dt, 1.0 - t)
            continue
        dt *= 0.25
        if dt < MIN_GAMMA_STEP:
            return AsymmetricSolution(None, None, False, _stalled(start, target, t, state), continuation_steps=steps)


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
    reached = state.problem.hydrostatics(state.outcome.x, state.outcome.ends)
    heavy = reached.body_force < 0 if reached is not None else target.hydrostatic_lower + target.hydrostatic_upper < 0
    fate = ("sink through the interface (the meniscus cannot carry its net weight)" if heavy else
            "rise through the interface into liquid B (the meniscus cannot hold its net buoyancy down)")
    return (f"no equilibrium: the solution could be followed only to {t:.3g} of the gravity (gamma_B/T = "
            f"{gamma_b:.6g}); beyond it the capsule would {fate}, or the solver lost the branch")


def _predicted(history, t_new) -> _State:
    """The unknowns (the contact line's arc among them) extrapolated to t_new.

    Through the last three states (a quadratic: near a detachment the contact
    line's path bends, and a line through two overshot it out of the physical
    domain), or two, or from the first one along its tangent.
    """
    t1, last = history[-1]
    if len(history) < 2:
        if last.tangent is None:
            return last
        x = last.outcome.x + (t_new - t1) * last.tangent
    else:
        points = [(t, state.outcome.x) for t, state in history if state.outcome.x.shape == last.outcome.x.shape]
        if len(points) < 2:  # gravity switched on in between
            return last
        x = extrapolated(points, t_new)
    return _State(last.problem, dataclasses.replace(last.outcome, x=x, ends=None), last.free_energy)


def _solve_step(params, settings, n_segments, previous: _State) -> _State | None:
    """One shooting solve at ``params`` from ``previous``, the contact line an unknown of it.

    The liquid's branch arcs are its unknowns; an elastic capsule's l is one, fixed
    by the transversality condition (dG/dl = 0; docs/gravity.md section 6), and
    its inner nodes are spread at the previous fractions of the arcs at the guessed l.
    """
    if not MODELS[params.model].elastic:
        problem = AsymmetricShooting(params, settings, n_segments)
    else:
        problem = previous.problem.moved_to(previous.problem.arc_of(previous.outcome.x), params, settings=settings)
    x0 = problem.unknowns_from(previous.problem, previous.outcome.x, previous.outcome.meshes)
    return _solve_at(problem, x0, previous.outcome.inverse_jacobian)


def _continued(start: AsymmetricSolution, target, settings, n_segments) -> AsymmetricSolution | None:
    """One shooting solve at ``target`` from the converged ``start``; None if it does not converge.

    It needs the same segment count and unknowns (gravity on or off in both).
    """
    problem = start.problem
    if problem.lower.n_segments != n_segments or problem.gravity != target.gravity:
        return None
    state = _solve_step(target, settings, n_segments, _State(problem, start.outcome, start.free_energy))
    return None if state is None else _finish(state, 1)


def _coarse(settings: SolverSettings) -> SolverSettings:
    """The settings of the walk's start and intermediate points, which only seed the next step."""
    rtol = max(settings.rtol, COARSE_RTOL)
    return dataclasses.replace(settings, rtol=rtol, atol=settings.atol * rtol / settings.rtol,
                               tolerance=max(settings.tolerance, COARSE_TOLERANCE))


def _finish(state: _State, steps: int) -> AsymmetricSolution:
    return AsymmetricSolution(state.problem, state.outcome, True, "converged", free_energy=state.free_energy,
                              transversality_residual=float(state.problem.transversality_residual(
                                  state.outcome.ends)),
                              continuation_steps=steps)
