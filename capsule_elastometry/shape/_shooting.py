"""Multiple shooting for the symmetric capsule (gamma_A = gamma_B).

By mirror symmetry only the lower half, rest arc length s0 in [eps, pi/2], is
integrated (docs/model.md section 12). The half is cut into M segments; the unknowns
are the apex values, the pressure p0 and the coupled state at every inner node:

- liquid:   (p0, l)             conditions 2 cos psi(l) = sigma/gamma, V = 2 pi/3
- membrane: (lambda0, p0)       conditions 2 tau_s cos psi = sigma, V = 2 pi/3
- shell:    (lambda0, kappa0, p0) conditions psi = pi/2, q = -sigma/2, V = 2 pi/3

plus continuity of the coupled state at every inner node. Newton's method runs
on a frozen integration mesh (built adaptively close to the solution and
replayed for the finite-difference Jacobian), with a backtracking line search.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import _integrator as integ
from . import _segments as kernels
from ._factored import FactoredInverse
from .parameters import DimensionlessParameters
from ._state import INTEGRALS, MOMENT, N_STATE, SHEAR, TAU, VOLUME, Z
from .models import HALF_ARC, MODELS

HALF_VOLUME = 2.0 * math.pi / 3.0
#: integration tolerance of Newton iterates far from the solution (residual > 1e-3)
LOOSE_RTOL = 1e-8
#: a residual below this that a fresh Jacobian cannot reduce is rounding-limited (e.g.
#: tensions ~1e5 Y_2D carry absolute rounding ~1e-11): accepted as converged, saying so
NOISE_FLOOR = 1e-9


@dataclass(frozen=True)
class SolverSettings:
    """Numerical settings of the shooting solver (dimensionless).

    Attributes
    ----------
    rtol, atol : float
        Local error tolerances of the adaptive integrator.
    apex_offset : float
        Rest arc length eps at which the series start hands over to the integrator.
    tolerance : float
        Newton stops when the largest residual (dimensionless) is below this.
    max_iterations : int
        Newton iterations per solve (per continuation step).
    n_segments : int or None
        Shooting segments per half contour; None chooses from the bending length.
    integrator : {'compiled', 'scipy'}
        Compiled Dormand-Prince (fast) or scipy DOP853 on the Python right-hand side.
    max_steps : int
        Step budget of one adaptive integration.
    """

    rtol: float = 1e-10
    atol: float = 1e-12
    apex_offset: float = 1e-4
    tolerance: float = 1e-11
    max_iterations: int = 25
    n_segments: int | None = None
    integrator: str = "compiled"
    max_steps: int = 50000


def default_segments(params: DimensionlessParameters) -> int:
    """Number of shooting segments for a half contour (the model's rule, see `models`)."""
    return MODELS[params.model].segments(params)


class SymmetricShooting:
    """Residuals of the symmetric shooting problem as a function of the unknowns.

    The same object integrates one branch (apex to contact line) of an
    asymmetric capsule: then ``end_arc`` is the branch's rest arc length and
    only `integrate`, `mismatches` and `perturbed_ends` are used. Under gravity
    the branch's pressure grows with its height by ``params.hydrostatic_lower``
    per unit z from its apex, and z is carried across the nodes.

    Parameters
    ----------
    params : DimensionlessParameters
    settings : SolverSettings
    n_segments : int
    end_arc : float
        Rest arc length of the contact line from this branch's apex (pi/2 by symmetry).
    inner_nodes : sequence of float, optional
        The n_segments - 1 inner node positions (default: equally spaced). Keeping
        them while ``end_arc`` moves keeps the node unknowns meaningful.
    """

    #: the first step of a segment's adaptive integration, as a fraction of its span
    first_step = integ.FIRST_STEP

    def __init__(self, params: DimensionlessParameters, settings: SolverSettings, n_segments: int,
                 end_arc: float = HALF_ARC, inner_nodes=None):
        self.params = params
        self.settings = settings
        self.spec = MODELS[params.model]
        self.model = self.spec.code
        # the liquid's single segment ends at its unknown contact arc
        self.n_segments = n_segments if self.spec.elastic else 1
        # a hydrostatic pressure needs the height itself: then z is carried across the nodes
        carried = self.spec.coupled + ((Z,) if params.gravity else ())
        self.coupled = np.array(carried)
        self.integrals = np.array([entry for entry in INTEGRALS if entry not in carried])
        self.n_apex = self.spec.n_apex
        self.n_unknowns = self.n_apex + len(self.coupled) * (self.n_segments - 1)
        eps = settings.apex_offset
        if inner_nodes is None or not self.spec.elastic:
            self.nodes = np.linspace(eps, end_arc, self.n_segments + 1)
        else:
            self.nodes = np.concatenate([[eps], inner_nodes, [end_arc]])
        #: where each segment's two bounds sit among the nodes
        self.bound_index = np.arange(self.n_segments)[:, None] + np.array([0, 1])
        self.node_bounds = self.nodes[self.bound_index]
        # tension-like residuals are measured relative to the largest tension in play
        self.tension_ref = max(1.0, params.gamma, abs(params.sigma))
        node_scales = [self.tension_ref if entry in (TAU, SHEAR) else 1.0 for entry in carried]
        end_scales = [self.tension_ref if tension else 1.0 for tension in self.spec.tension_like_ends] + [1.0]
        self.residual_scale = np.array(node_scales * (self.n_segments - 1) + end_scales)
        self.node_scale = self.residual_scale[:len(carried) * (self.n_segments - 1)]
        # the right-hand side's parameters but p0 (`par`)
        self.fixed_par = np.array([0.0, params.gamma, params.reduced_bending, params.poisson, *params.law_constants(),
                                   params.hydrostatic_lower])
        self.columns_moving, self.perturbed_rows, self.row_offsets = _jacobian_layout(
            self.n_apex, tuple(carried), self.n_segments, self.pressure_index())
        self.typical = self._typical_magnitudes()
        # where each node unknown's entry sits among the flattened end states of the segments before it
        self.matched_entries = (np.arange(self.n_segments - 1)[:, None] * N_STATE + self.coupled).ravel()

    def moved_end(self, end_arc: float) -> "SymmetricShooting":
        """The same branch ending at ``end_arc`` (elastic models), its inner nodes at the same fractions of its arc."""
        moved = object.__new__(type(self))  # a shallow copy (copy.copy takes three times as long)
        moved.__dict__.update(self.__dict__)
        eps = self.settings.apex_offset
        nodes = eps + (self.nodes - eps) * ((end_arc - eps) / (self.nodes[-1] - eps))
        nodes[0], nodes[-1] = eps, end_arc
        moved.nodes = nodes
        moved.node_bounds = nodes[self.bound_index]
        return moved

    # ---- unpacking -------------------------------------------------------
    def pressure_index(self) -> int:
        """Position of p0 in the unknown vector."""
        return self.spec.pressure_index

    def par(self, x: np.ndarray) -> np.ndarray:
        """Right-hand-side parameter array (p0, gamma, E_B, nu, law code, psi, hydrostatic gradient)."""
        par = self.fixed_par.copy()
        par[0] = x[self.pressure_index()]
        return par

    def bounds(self, x: np.ndarray) -> np.ndarray:
        """Rest arc-length interval of every segment, shape (n_segments, 2).

        The liquid's single segment ends at the unknown arc length l.
        """
        if not self.spec.elastic:
            return np.array([[self.settings.apex_offset, float(x[1])]])
        return self.node_bounds

    def starts(self, x: np.ndarray, par: np.ndarray) -> np.ndarray:
        """Initial states of all segments, shape (n_segments, N_STATE)."""
        return kernels.segment_starts(self.model, x, self.n_apex, self.coupled, self.n_segments, par,
                                      self.settings.apex_offset)

    # ---- integration -----------------------------------------------------
    def evaluate(self, x, meshes=None, rtol=None):
        """Residuals at x, integrating adaptively (meshes None) or replaying ``meshes``.

        ``meshes`` is the pair (flat mesh, offsets) that an adaptive evaluation
        returns; the scipy reference path always integrates adaptively.
        ``rtol`` overrides the settings' tolerance of an adaptive integration
        (Newton iterates far from the solution need no 1e-10 accuracy).

        Returns
        -------
        residual : ndarray or None (None if the integration left the physical domain)
        ends : ndarray of shape (n_segments, N_STATE), end state of every segment
        meshes : (ndarray, ndarray of int)
        """
        ends, meshes = self.integrate(x, meshes, rtol)
        if ends is None:
            return None, None, None
        return self.residual(x, ends), ends, meshes

    def integrate(self, x, meshes=None, rtol=None):
        """End state of every segment and the meshes (both None outside the physical domain)."""
        par = self.par(x)
        starts, bounds = self.starts(x, par), self.bounds(x)
        st = self.settings
        rtol = st.rtol if rtol is None else rtol
        if st.integrator == "scipy":
            ends, meshes, ok = self._evaluate_scipy(par, starts, bounds)
        elif meshes is None:
            ends, flat, offsets, ok = kernels.integrate_segments_adaptive(
                self.model, par, starts, bounds, rtol, st.atol * rtol / st.rtol, st.max_steps, self.first_step)
            meshes = (flat, offsets)
        else:
            ends, ok = kernels.integrate_segments_on_mesh(self.model, par, starts, bounds, *meshes)
        return (ends, meshes) if ok else (None, None)

    def _evaluate_scipy(self, par, starts, bounds):
        st = self.settings
        ends, parts = np.empty_like(starts), []
        for k in range(self.n_segments):
            mesh, states, status = integ.integrate_scipy(self.model, par, starts[k], bounds[k, 0], bounds[k, 1],
                                                         st.rtol, st.atol)
            if status != integ.OK:
                return None, None, False
            ends[k] = states[-1]
            parts.append(mesh)
        offsets = np.concatenate([[0], np.cumsum([part.size for part in parts])])
        return ends, (np.concatenate(parts), offsets), True

    def segment_mesh(self, meshes, k, bounds) -> np.ndarray:
        """Mesh of segment k mapped onto its (possibly moved) bounds."""
        flat, offsets = meshes
        return kernels.stretch_mesh(flat[offsets[k]:offsets[k + 1]], bounds[k, 0], bounds[k, 1])

    def residual(self, x, ends) -> np.ndarray:
        """Continuity mismatches at inner nodes followed by the end conditions.

        ``ends`` is the array of segment end states, shape (n_segments, N_STATE).
        """
        return self.residuals(x[None], ends[None])[0]

    def mismatches(self, node_values, ends, out=None) -> np.ndarray:
        """Scaled continuity mismatches at the inner nodes, shape (B, n_c (n_segments - 1)), into ``out`` if given.

        node_values of shape (B, n_c (n_segments - 1)) (the node unknowns), ends of shape (B, n_segments, N_STATE).
        """
        # one flat gather: indexing segments and entries in turn cost ~twice as much (this runs per evaluation)
        matched = ends.reshape(node_values.shape[0], -1).take(self.matched_entries, axis=1)
        return np.divide(np.subtract(matched, node_values, out=out), self.node_scale, out=out)

    def residuals(self, xs, ends) -> np.ndarray:
        """`residual` for a batch: xs of shape (B, n_unknowns), ends of shape (B, n_segments, N_STATE)."""
        return np.concatenate([self.mismatches(xs[:, self.n_apex:], ends), self.end_residuals(ends)], axis=1)

    def end_residuals(self, ends) -> np.ndarray:
        """The scaled end conditions, the volume's last, of a batch of segment end states; shape (B, conditions)."""
        volume = ends[:, :, VOLUME].sum(axis=1) - HALF_VOLUME * self.params.volume_ratio
        conditions = self.spec.end_conditions(ends[:, -1], self.params) + [volume]
        return np.column_stack(conditions) / self.residual_scale[self.node_scale.size:]

    def jacobian(self, x, ends, meshes) -> np.ndarray:
        """Forward-difference Jacobian, replaying the frozen meshes.

        A node unknown only moves its own segment; p0 moves all of them; the
        other apex unknowns move the first segment. On the compiled path all
        perturbed trajectories of one segment are replayed in one call.
        """
        steps = self.steps(x)
        perturbed = x + np.diag(steps)  # row j: x with unknown j moved
        all_ends = self.perturbed_ends(ends, self.perturbed_segment_ends(x, meshes, steps))
        return ((self.residuals(perturbed, all_ends) - self.residual(x, ends)) / steps[:, None]).T

    def inverse(self, jacobian: np.ndarray) -> np.ndarray | None:
        """Inverse of a Jacobian of this problem (`jacobian_inverse`), None if it is singular."""
        return jacobian_inverse(jacobian)

    def on_thinned_mesh(self, x, mesh) -> tuple | None:
        """(end states, mesh) of x replayed on `thinned_mesh` of ``mesh``, for a cheaper Jacobian; None if that
        integration fails."""
        thinned = thinned_mesh(mesh)
        ends = self.integrate(x, thinned)[0]
        return None if ends is None else (ends, thinned)

    def steps(self, x) -> np.ndarray:
        """Finite-difference step of every unknown (1e-7 of its typical magnitude)."""
        return 1e-7 * np.maximum(np.abs(x), self.typical)

    def perturbed_ends(self, ends, segment_ends) -> np.ndarray:
        """Segment end states with each unknown moved, shape (n_unknowns, n_segments, N_STATE): ``ends`` but for
        the segments it moves, from `perturbed_segment_ends`."""
        all_ends = np.repeat(ends[None], self.n_unknowns, axis=0)
        columns, segments = self.perturbed_rows[:2]
        all_ends[columns, segments] = segment_ends
        return all_ends

    def perturbed_segment_ends(self, x, meshes, steps) -> np.ndarray:
        """The end state of each segment that an unknown j moved by steps[j] moves, shape (rows, N_STATE).

        Row r is unknown ``perturbed_rows[0][r]`` moved and segment ``perturbed_rows[1][r]`` (`_perturbed_rows`).
        """
        columns, segments, node_rows, node_entries, first = self.perturbed_rows
        if self.settings.integrator == "scipy" or not self.spec.elastic:
            # the liquid's segment end moves with an unknown: no replay on a fixed mesh
            return np.array([self._end_of(x, j, steps[j], k, meshes) for j, k in zip(columns, segments)])
        par = self.par(x)
        pressure = self.pressure_index()
        pars = np.repeat(par[None], columns.size, axis=0)
        pars[columns == pressure, 0] = x[pressure] + steps[pressure]
        starts = self.starts(x, par)[segments]
        starts[node_rows, node_entries] += steps[columns[node_rows]]
        for row in range(first):  # the apex unknowns shape the first segment's start
            perturbed = x.copy()
            perturbed[columns[row]] += steps[columns[row]]
            starts[row] = self.starts(perturbed, pars[row])[0]
        return kernels.integrate_rows_on_mesh(self.model, pars, starts, self.row_offsets, self.bounds(x), *meshes)

    def mismatch_jacobian(self, ends, segment_ends, steps) -> tuple:
        """Forward differences of the node mismatches from `perturbed_segment_ends`, as the Jacobian's nonzero
        entries (mismatch, unknown, value), three arrays.

        A row moves one segment: its end enters the mismatch at the node it ends at (none
        for the last segment); a node unknown enters its own node's mismatch with -1
        (scaled), exactly. Only these entries are formed, not the mismatches of every
        perturbed unknown.
        """
        columns, segments = self.perturbed_rows[:2]
        inner = np.flatnonzero(segments < self.n_segments - 1)
        n_c = len(self.coupled)
        entries = segments[inner, None] * n_c + np.arange(n_c)
        changes = segment_ends[inner][:, self.coupled] - ends[segments[inner]][:, self.coupled]
        values = changes / self.node_scale[entries] / steps[columns[inner], None]
        nodes = np.arange(self.node_scale.size)
        return (np.concatenate([entries.ravel(), nodes]),
                np.concatenate([np.repeat(columns[inner], n_c), self.n_apex + nodes]),
                np.concatenate([values.ravel(), -1.0 / self.node_scale]))

    def _end_of(self, x, j, step, k, meshes):
        """End state of segment k with unknown j moved by step (one trajectory)."""
        xp = x.copy()
        xp[j] += step
        par = self.par(xp)
        bounds = self.bounds(xp)
        if self.settings.integrator == "scipy":
            return integ.integrate_scipy(self.model, par, self.starts(xp, par)[k], bounds[k, 0], bounds[k, 1],
                                         self.settings.rtol, self.settings.atol)[1][-1]
        return integ.integrate_on_mesh(self.model, par, self.starts(xp, par)[k],
                                       self.segment_mesh(meshes, k, bounds))[-1]

    def _typical_magnitudes(self) -> np.ndarray:
        """Typical magnitude of every unknown, setting its finite-difference step."""
        node = [max(self.params.reduced_bending, 1e-6) if entry == MOMENT else
                self.tension_ref if entry in (TAU, SHEAR) else 1.0 for entry in self.coupled]
        return np.array([1.0] * self.n_apex + node * (self.n_segments - 1))

    # ---- profile -----------------------------------------------------------
    def profile(self, x, meshes):
        """Whole lower-half profile on the meshes, integrals accumulated across segments.

        Returns
        -------
        s0 : ndarray of shape (N,), states : ndarray of shape (N, N_STATE)
        """
        par = self.par(x)
        starts, bounds = self.starts(x, par), self.bounds(x)
        st = self.settings
        if st.integrator == "compiled":
            return kernels.profile_on_mesh(self.model, par, starts, bounds, *meshes, self.integrals)
        s_parts, y_parts = [], []
        offset = np.zeros(N_STATE)
        for k in range(self.n_segments):
            mesh, states, _ = integ.integrate_scipy(self.model, par, starts[k], bounds[k, 0], bounds[k, 1],
                                                    st.rtol, st.atol)
            states[:, self.integrals] += offset[self.integrals]
            offset = states[-1].copy()
            keep = slice(0, None) if k == 0 else slice(1, None)
            s_parts.append(mesh[keep])
            y_parts.append(states[keep])
        return np.concatenate(s_parts), np.concatenate(y_parts)

    def unknowns_from_profile(self, s0, states, apex) -> np.ndarray:
        """Unknown vector from apex values and a profile sampled at increasing s0."""
        x = np.empty(self.n_unknowns)
        x[: self.n_apex] = apex
        nodes = x[self.n_apex:].reshape(self.n_segments - 1, len(self.coupled))
        for i, entry in enumerate(self.coupled):
            nodes[:, i] = np.interp(self.nodes[1:-1], s0, states[:, entry])
        return x


@functools.lru_cache(maxsize=None)
def _jacobian_layout(n_apex: int, coupled: tuple, n_segments: int, pressure: int) -> tuple:
    """Which unknowns move which segments, shared (read-only) by all problems of one layout.

    Returns (columns_moving, perturbed_rows, row_offsets), see `_moving_columns`
    and `_perturbed_rows`. A walk builds a problem per step and per moved contact
    line, and setting this up each time cost more than an evaluation of the residuals.
    """
    columns_moving = _moving_columns(n_apex, len(coupled), n_segments, pressure)
    perturbed_rows, row_offsets = _perturbed_rows(columns_moving, n_apex, np.array(coupled), n_segments, pressure)
    for array in (*columns_moving, *perturbed_rows[:-1], row_offsets):
        array.flags.writeable = False
    return columns_moving, perturbed_rows, row_offsets


def _moving_columns(n_apex: int, n_c: int, n_segments: int, pressure: int) -> list:
    """For every segment, the unknowns its integration depends on.

    p0 (unknown ``pressure``) moves all segments, the other apex unknowns the
    first one, and a node unknown (n_c of them per inner node) only the segment
    that starts at its node.
    """
    columns = []
    for k in range(n_segments):
        own = list(range(n_apex)) if k == 0 else list(range(n_apex + n_c * (k - 1), n_apex + n_c * k))
        if k > 0:
            own.append(pressure)
        columns.append(np.array(sorted(own)))
    return columns


def _perturbed_rows(columns_moving, n_apex: int, coupled: np.ndarray, n_segments: int, pressure: int) -> tuple:
    """The Jacobian's perturbed trajectories, segment after segment, and where each segment's rows start.

    Returns ((columns, segments, node_rows, node_entries, first), row_offsets):
    the unknown moved in each row and the segment it moves; the rows whose
    unknown is a node state, and that state's entry; the number of rows of the
    first segment (its start comes from the apex series).
    """
    columns = np.concatenate(columns_moving)
    sizes = [len(own) for own in columns_moving]
    segments = np.repeat(np.arange(n_segments), sizes)
    node_rows = np.flatnonzero((segments > 0) & (columns != pressure))
    node_entries = coupled[(columns[node_rows] - n_apex) % len(coupled)]
    row_offsets = np.concatenate([[0], np.cumsum(sizes)])
    return (columns, segments, node_rows, node_entries, sizes[0]), row_offsets


@dataclass
class NewtonOutcome:
    """Result of one Newton solve on the shooting residuals."""

    x: np.ndarray
    meshes: tuple | None
    success: bool
    message: str
    iterations: int
    residual_norm: float
    #: inverse shooting Jacobian at x (Broyden-updated), for a warm start
    inverse_jacobian: np.ndarray | FactoredInverse | None = None
    #: the segment end states at x on ``meshes`` (as `evaluate` returns them), so that
    #: what is derived from the solution needs no integration again
    ends: object = None


def newton(problem: SymmetricShooting, x0: np.ndarray, max_iterations: int | None = None,
           inverse_jacobian: np.ndarray | FactoredInverse | None = None) -> NewtonOutcome:
    """Damped quasi-Newton iteration on a frozen (periodically rebuilt) integration mesh.

    The Jacobian is computed by finite differences when none is given or when
    the last step did not reduce the residual well; otherwise its inverse is
    updated with Broyden's rank-one formula (Sherman-Morrison form), so each
    iteration costs one integration and a matrix-vector product. Far from the
    solution the integration runs at a looser tolerance, tied to the residual;
    convergence is only accepted on a mesh built at the settings' rtol.
    ``inverse_jacobian`` seeds the iteration (a warm start's).
    """
    st = problem.settings
    max_iterations = st.max_iterations if max_iterations is None else max_iterations
    x = np.array(x0, dtype=float)
    mesh_rtol = st.rtol
    residual, ends, meshes = problem.evaluate(x)
    if residual is None:
        return NewtonOutcome(x, None, False, "the starting shape leaves the physical domain", 0, math.inf)
    usable = inverse_jacobian is not None and inverse_jacobian.shape == (x.size, x.size)
    inverse = inverse_jacobian if usable else None  # never changed in place
    fresh = False
    for iteration in range(max_iterations + 1):
        norm = float(np.max(np.abs(residual)))
        rtol = _working_rtol(norm, st.rtol)
        if rtol < mesh_rtol:
            # refine first, so that the line search compares residuals on one mesh
            residual, ends, meshes = problem.evaluate(x, None, rtol)
            if residual is None:
                return NewtonOutcome(x, None, False, "the shape left the physical domain on a finer mesh",
                                     iteration, math.inf)
            norm, mesh_rtol = float(np.max(np.abs(residual))), rtol
        if norm < st.tolerance and mesh_rtol == st.rtol:
            return NewtonOutcome(x, meshes, True, "converged", iteration, norm, inverse, ends)
        if iteration == max_iterations:
            break
        if inverse is None:
            inverse, fresh = problem.inverse(problem.jacobian(x, ends, meshes)), True
        step = None if inverse is None else -(inverse @ residual)
        accepted = None if step is None else _line_search(problem, x, step, residual, meshes, rtol,
                                                          full_only=not fresh)
        if accepted is None:
            if fresh and step is not None and norm < NOISE_FLOOR and mesh_rtol == st.rtol:
                # rounding, not the method, stops the decrease this close to the solution
                return NewtonOutcome(x, meshes, True, f"converged to the rounding floor (residual {norm:.1e})",
                                     iteration, norm, inverse, ends)
            if fresh or step is None:
                message = "singular shooting Jacobian" if step is None else \
                    "line search failed: no decrease of the residual"
                return NewtonOutcome(x, meshes, False, message, iteration, norm)
            inverse = None  # the updated Jacobian was poor: rebuild it and retry
            continue
        x_new, new_residual, ends, new_meshes = accepted
        if new_meshes is not meshes:
            meshes, mesh_rtol = new_meshes, rtol
        if np.linalg.norm(new_residual) > 0.5 * np.linalg.norm(residual):
            inverse = None
        else:
            inverse = _broyden_inverse_update(inverse, x_new - x, new_residual - residual)
            fresh = False
        x, residual = x_new, new_residual
    return NewtonOutcome(x, meshes, False, f"no convergence in {max_iterations} Newton iterations "
                         f"(residual {norm:.2e})", max_iterations, norm)


def jacobian_inverse(jacobian: np.ndarray) -> np.ndarray | None:
    """Inverse of a shooting Jacobian, None if it is singular."""
    try:
        return np.linalg.inv(jacobian)
    except np.linalg.LinAlgError:
        return None


def thinned_mesh(mesh: tuple) -> tuple:
    """A flat segment mesh (points, offsets) with every other point of each segment, both its ends kept.

    The asymmetric walk's Jacobians (its symmetric start's too) replay on it.
    """
    return kernels.thinned_mesh(*mesh)


def _broyden_inverse_update(inverse, dx, df):
    """Good Broyden update of an inverse Jacobian (dense or a `FactoredInverse`): the new one maps df to dx."""
    h_df = inverse @ df
    denominator = dx @ h_df
    if denominator == 0.0:
        return inverse
    if isinstance(inverse, FactoredInverse):
        return inverse.plus_outer(dx - h_df, dx @ inverse, denominator)
    return _plus_outer_over(inverse, dx - h_df, dx @ inverse, denominator)


@njit(cache=True, error_model="numpy")
def _plus_outer_over(matrix, u, v, denominator):
    """matrix + outer(u, v) / denominator, rounded as numpy rounds it, in one pass (numpy's takes three)."""
    result = np.empty_like(matrix)
    for i in range(u.size):
        for j in range(v.size):
            result[i, j] = matrix[i, j] + u[i] * v[j] / denominator
    return result


def _working_rtol(residual_norm: float, rtol: float) -> float:
    """Integration tolerance for the next iterate: LOOSE_RTOL while the residual is
    above 1e-3, then the settings' rtol (two levels, so at most one refinement)."""
    return max(rtol, LOOSE_RTOL) if residual_norm > 1e-3 else rtol


def _line_search(problem, x, step, residual, meshes, rtol, full_only=False):
    """Backtracking on the residual 2-norm; re-mesh adaptively (at ``rtol``) while steps are large.

    With ``full_only`` only the full step is tried (a quasi-Newton step that
    fails is better answered by a fresh Jacobian than by backtracking).
    """
    norm = float(np.linalg.norm(residual))
    tolerance = problem.settings.tolerance
    t = 1.0
    while t > (0.75 if full_only else 1e-3):
        trial = x + t * step
        rebuild = float(np.max(np.abs(t * step))) > 1e-5
        new_residual, ends, new_meshes = problem.evaluate(trial, None if rebuild else meshes, rtol)
        if new_residual is not None:
            new_norm = float(np.linalg.norm(new_residual))
            if new_norm <= (1.0 - 1e-4 * t) * norm or np.max(np.abs(new_residual)) < tolerance:
                return trial, new_residual, ends, new_meshes
        t *= 0.5
    return None
