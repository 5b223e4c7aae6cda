"""Shooting for the asymmetric capsule (gamma_A below != gamma_B above, or gravity).

Both branches start at their apices and meet at the contact line, rest arc
length l from the lower apex (Appendix A/B of the paper). The upper branch is
integrated in its mirror image (z -> -z, rest arc u = pi - s0 from the upper
apex), so it obeys the same equations as a lower branch with gamma_B; in
physical orientation psi+ = pi - psi_B and q+ = -q_B.

Unknowns: the apex values of both branches, the common pressure p0 and the
node states of both branches' shooting segments. Conditions at the contact
line (z = 0 on both branches is built in):

- continuity of r (equivalent to the axial Neumann balance, which is left out),
- radial Neumann balance (q+ sin psi+ - tau+ cos psi+) - (q- sin psi- - tau- cos psi-) = sigma,
- shells: continuity of psi and of m_s,
- the total volume 4 pi / 3.

For the liquid the branch arc lengths are the unknowns instead of the apex
stretches (it has no rest shape), so l is part of the solution. For elastic
capsules l is an unknown too, fixed by the transversality condition (tau_s -
gamma continuous, eq. transversality2: dG/dl = 0, the minimum of the total free
energy G), with the inner nodes at fixed fractions of each branch's arc; it can
also be held fixed (``free_arc=False``) to probe G(l).

Under gravity (`_gravity`, docs/gravity.md) each branch has its own apex
pressure, and the meniscus amplitude is one more unknown; the contact line then
sits at z = -h_m on the meniscus, the radial balance has sigma cos theta, and two
conditions are added: one inside pressure for both branches, and the vertical
force balance (paper eq. theta) with the body force. The meniscus is integrated
like a third branch, on a mesh frozen with the others' (`_meniscus`). The
transversality condition still gives dG/dl = 0 (docs/gravity.md section 6).
"""

from __future__ import annotations

import math

import numpy as np

from . import _gravity, _meniscus
from .parameters import DimensionlessParameters
from ._state import AREA, BENDING, PSI, R, SHEAR, STRETCHING, TAU, VOLUME
from ._factored import factored_inverse
from ._shooting import SolverSettings, SymmetricShooting

TOTAL_VOLUME = 4.0 * math.pi / 3.0
#: typical magnitude of the meniscus amplitude (a depth, units of R0), for its finite-difference step
TYPICAL_DEPTH = 1e-3
#: finite-difference step of the contact line's rest arc length l (units of R0)
ARC_STEP = 1e-7
#: the first step of a branch's adaptive integrations, as a fraction of a segment: a segment takes 3-6
#: steps at rtol 1e-10, and from the symmetric solves' 1 % two of them went into growing the step (0.01,
#: 0.1 of the span). From 50 % a thin shell with gravity (128 segments, E_B = 2e-6 Y R0^2) took 9 walk
#: steps for 4 and moved by 1.4e-10; from 25 % it, the grid and the benchmark's cases walk as before
BRANCH_FIRST_STEP = 0.25


class Branch(SymmetricShooting):
    """One branch of the two-branch problem: a `SymmetricShooting` whose adaptive integrations start at a
    quarter of a segment, not 1 % of it (`BRANCH_FIRST_STEP`: meshes with ~15 % fewer points)."""

    first_step = BRANCH_FIRST_STEP


class AsymmetricShooting:
    """Residuals of the two-branch shooting problem with the contact line at rest arc l.

    Parameters
    ----------
    params : DimensionlessParameters
        With ``gamma`` = gamma_A / T and ``gamma_b`` = gamma_B / T.
    settings : SolverSettings
    n_segments : int
        Shooting segments per branch.
    contact_arc : float
        Rest arc length l of the contact line from the lower apex (elastic models).
    inner_nodes : (sequence, sequence), optional
        Inner shooting nodes of the lower and of the mirrored upper branch
        (default: equally spaced).
    free_arc : bool, optional
        Whether l is an unknown (then ``contact_arc`` is its start); by default
        it is for elastic capsules. False keeps l at ``contact_arc`` (to probe G(l)).
    """

    def __init__(self, params: DimensionlessParameters, settings: SolverSettings, n_segments: int,
                 contact_arc: float = 0.5 * math.pi, inner_nodes=(None, None), free_arc: bool | None = None):
        self.params = params
        self.settings = settings
        self.contact_arc = contact_arc
        self.gravity = params.gravity
        self.lower = Branch(params.replace(gamma_b=None), settings, n_segments, contact_arc, inner_nodes[0])
        self.upper = Branch(_mirrored(params), settings, n_segments, math.pi - contact_arc, inner_nodes[1])
        self.model = self.lower.model
        self.branches = (self.lower, self.upper)
        self.n_branch_apex = self.lower.n_apex - 1  # apex unknowns of a branch besides p0
        self.pressure = 2 * self.n_branch_apex
        n_shared = 1 + sum(branch.n_unknowns - 1 for branch in self.branches)
        # under gravity: the upper branch's own apex pressure and the meniscus amplitude;
        # then (elastic models) the contact line's rest arc, last
        self.free_arc = self.lower.spec.elastic if free_arc is None else free_arc
        self.upper_pressure, self.amplitude = (n_shared, n_shared + 1) if self.gravity else (self.pressure, None)
        self.arc = n_shared + (2 if self.gravity else 0) if self.free_arc else None
        self.n_unknowns = n_shared + (2 if self.gravity else 0) + (1 if self.free_arc else 0)
        self._moved = (math.nan, None)  # the last arc `branches_at` was asked for, and its branches
        self.maps, self.node_columns = self._maps()
        # the residuals start with the branches' node mismatches, one per node unknown
        first = self.node_columns[0].start
        self.mismatch_rows = tuple(slice(columns.start - first, columns.stop - first) for columns in self.node_columns)
        self.tension_ref = max(self.lower.tension_ref, self.upper.tension_ref)
        self.inverse_length_squared = params.capillary_gradient / params.sigma if self.gravity else None

    def moved_to(self, contact_arc: float, params: DimensionlessParameters | None = None,
                 free_arc: bool | None = None, settings: SolverSettings | None = None) -> "AsymmetricShooting":
        """The same problem (or ``params``, ``settings``; ``free_arc`` as in the constructor) with the
        contact line at ``contact_arc``.

        The inner nodes keep their fractions of each branch's arc, so this problem's
        unknowns remain a close guess (the rim's boundary layer stays inside the last
        segment, where the shooting is stable).
        """
        inner = [branch.moved_end(end).nodes[1:-1] if branch.n_segments > 1 else None
                 for branch, end in zip(self.branches, (contact_arc, math.pi - contact_arc))]
        return AsymmetricShooting(params or self.params, settings or self.settings, self.lower.n_segments,
                                  contact_arc, tuple(inner), free_arc)

    def arc_of(self, x: np.ndarray) -> float:
        """The contact line's rest arc l at the unknowns x (an unknown itself with ``free_arc``)."""
        return float(x[self.arc]) if self.free_arc else self.contact_arc

    def branches_at(self, x: np.ndarray) -> tuple:
        """The two branches with the contact line at x's arc (the problem's own if l is held)."""
        if not self.free_arc:
            return self.branches
        arc = float(x[self.arc])
        if arc != self._moved[0]:  # an evaluation and the Jacobian at one x ask for the same arc
            self._moved = (arc, (self.lower.moved_end(arc), self.upper.moved_end(math.pi - arc)))
        return self._moved[1]

    def _maps(self) -> tuple:
        """For each branch, the global index of each of its local unknowns, and the slice of x its node unknowns
        fill (they are contiguous)."""
        maps, node_columns, nodes_start = [], [], 2 * self.n_branch_apex + 1
        for b, branch in enumerate(self.branches):
            apex = list(range(b * self.n_branch_apex, (b + 1) * self.n_branch_apex))
            apex.insert(branch.pressure_index(), (self.pressure, self.upper_pressure)[b])
            n_nodes = branch.n_unknowns - branch.n_apex
            maps.append(np.array(apex + list(range(nodes_start, nodes_start + n_nodes))))
            node_columns.append(slice(nodes_start, nodes_start + n_nodes))
            nodes_start += n_nodes
        return tuple(maps), tuple(node_columns)

    def local(self, x: np.ndarray, b: int) -> np.ndarray:
        """Unknowns of branch b in its own (symmetric-problem) layout; x may be a batch."""
        return x[..., self.maps[b]]

    def global_unknowns(self, lower: np.ndarray, upper: np.ndarray, amplitude: float = 0.0) -> np.ndarray:
        """Global unknowns from both branches' local ones (a shared p0 taken from the lower)."""
        x = np.empty(self.n_unknowns)
        x[self.maps[1]] = upper
        x[self.maps[0]] = lower
        if self.gravity:
            x[self.amplitude] = amplitude
        if self.free_arc:
            x[self.arc] = self.contact_arc
        return x

    def unknowns_from(self, problem: "AsymmetricShooting", x: np.ndarray, meshes) -> np.ndarray:
        """Unknowns for this problem from a solution ``x`` of ``problem`` (same layout: x itself).

        When gravity switches on, the nodes gain z, read from the branch profiles;
        the upper branch keeps its apex pressure and the meniscus starts flat.
        """
        if problem.n_unknowns == self.n_unknowns and problem.gravity == self.gravity:
            return x
        local = []
        for b, (own, other) in enumerate(zip(self.branches, problem.branches_at(x))):
            s0, states = other.profile(problem.local(x, b), meshes[b])
            local.append(own.unknowns_from_profile(s0, states, problem.local(x, b)[: other.n_apex]))
        amplitude = x[problem.amplitude] if problem.gravity else 0.0
        return self.global_unknowns(*local, amplitude)

    # ---- residuals ---------------------------------------------------------
    def evaluate(self, x, meshes=None, rtol=None):
        """Residuals at x (see `SymmetricShooting.evaluate`).

        ends and meshes are per-branch pairs; under gravity a third entry is the
        meniscus' end state and its mesh.
        """
        results = [branch.integrate(self.local(x, b), None if meshes is None else meshes[b], rtol)
                   for b, branch in enumerate(self.branches_at(x))]
        if any(ends is None for ends, _ in results):
            return None, None, None
        if self.gravity:
            meniscus = self._meniscus(x, results[0][0], None if meshes is None else meshes[2], rtol)
            if meniscus is None:
                return None, None, None  # the meniscus turned vertical: no such contact line
            results.append(meniscus)
        ends = tuple(ends for ends, _ in results)
        return self.residual(x, ends), ends, tuple(mesh for _, mesh in results)

    def _meniscus(self, x, lower_ends, mesh, rtol):
        """(end state, mesh) of the meniscus at x's contact line: adaptive, or replayed on ``mesh``."""
        radius, amplitude = lower_ends[-1, R], x[self.amplitude]
        if mesh is None:
            end, mesh = _meniscus.integrate(radius, amplitude, self.inverse_length_squared,
                                            self.settings.rtol if rtol is None else rtol)
        else:
            end = _meniscus.replay(radius, amplitude, self.inverse_length_squared, mesh)[0]
        return None if mesh is None or not np.all(np.isfinite(end)) else (end, mesh)

    def residual(self, x, ends) -> np.ndarray:
        """Node mismatches of both branches, then the contact-line conditions."""
        return self.residuals(x[None], _batch(ends))[0]

    def residuals(self, xs, ends) -> np.ndarray:
        """Batch version: xs of shape (B, n), ends a pair of (B, n_segments, N_STATE) arrays
        (under gravity with the (B, N_STATE) meniscus end states third)."""
        out = np.empty((xs.shape[0], self.n_unknowns))
        for branch, columns, rows, branch_ends in zip(self.branches, self.node_columns, self.mismatch_rows, ends):
            branch.mismatches(xs[:, columns], branch_ends, out[:, rows])
        for row, condition in enumerate(self._conditions(xs, ends), start=self.mismatch_rows[1].stop):
            out[:, row] = condition
        return out

    def _conditions(self, xs, ends) -> list:
        """The contact-line conditions of a batch (`residuals`' arguments), one array of shape (B,) each.

        Only gravity's conditions read the unknowns ``xs`` (their apex pressures): None will do without.
        """
        lower, upper = ends[0][:, -1], ends[1][:, -1]
        volume = (ends[0][:, :, VOLUME].sum(axis=1) + ends[1][:, :, VOLUME].sum(axis=1)
                  - TOTAL_VOLUME * self.params.volume_ratio)
        radial_load, hydrostatic = self.params.sigma, []
        if self.gravity:
            line = _gravity.contact_line(*ends)
            radial_load = _gravity.interface_load(self.params, line)[0]
            hydrostatic = [_gravity.pressure_mismatch(self.params, line, xs[:, self.pressure],
                                                     xs[:, self.upper_pressure]) / self.tension_ref,
                           _gravity.vertical_balance(self.params, line) / self.tension_ref]
        transversality = [self._transversality(lower, upper) / self.tension_ref] if self.free_arc else []
        radial = (-upper[:, SHEAR] * np.sin(upper[:, PSI]) + upper[:, TAU] * np.cos(upper[:, PSI])
                  - lower[:, SHEAR] * np.sin(lower[:, PSI]) + lower[:, TAU] * np.cos(lower[:, PSI])
                  - radial_load) / self.tension_ref
        return [lower[:, R] - upper[:, R], radial, *self.lower.spec.contact_conditions(lower, upper), volume,
                *hydrostatic, *transversality]

    def jacobian(self, x, ends, meshes) -> np.ndarray:
        """Forward differences; each branch replays its own perturbed trajectories (the meniscus too).

        The branches replay on half their meshes' points, about x itself too (`_thinned_base`).
        The node mismatches' rows are assembled from the segments each unknown moves
        (`SymmetricShooting.mismatch_jacobian`); the contact-line conditions' rows from
        the perturbed end states of all unknowns.
        """
        ends, meshes = self._thinned_base(x, ends, meshes)
        steps = np.empty(self.n_unknowns)
        branches = self.branches_at(x)
        for b, branch in enumerate(branches):
            steps[self.maps[b]] = branch.steps(self.local(x, b))
        if self.gravity:
            steps[self.amplitude] = 1e-7 * max(abs(x[self.amplitude]), TYPICAL_DEPTH)
        if self.free_arc:
            steps[self.arc] = ARC_STEP
        # row j: x with unknown j moved; only gravity's conditions read it (apex pressures, amplitude)
        perturbed = x + np.diag(steps) if self.gravity else None
        jacobian = np.zeros((self.n_unknowns, self.n_unknowns))
        batches, segment_ends = [], None
        for b, branch in enumerate(branches):
            local_x, local_steps = self.local(x, b), steps[self.maps[b]]
            if b == 0 or not _mirror_images(branches, [self.local(x, 0), self.local(x, 1)], meshes):
                segment_ends = branch.perturbed_segment_ends(local_x, meshes[b], local_steps)
            mismatches, unknowns, values = branch.mismatch_jacobian(ends[b], segment_ends, local_steps)
            jacobian[self.mismatch_rows[b].start + mismatches, self.maps[b][unknowns]] = values
            columns, segments = branch.perturbed_rows[:2]
            batches.append(self._condensed_batch(ends[b], self.maps[b][columns], segments, segment_ends))
        if self.free_arc:  # moving l moves every segment of both branches
            moved_arc = x.copy()
            moved_arc[self.arc] += ARC_STEP
            for b, branch in enumerate(self.branches_at(moved_arc)):
                moved = branch.integrate(self.local(x, b), meshes[b])[0]
                moved = np.full_like(ends[b], np.nan) if moved is None else moved
                batches[b][self.arc] = _condensed(moved)
                nodes = x[None, self.node_columns[b]]
                jacobian[self.mismatch_rows[b], self.arc] = (branch.mismatches(nodes, moved[None])
                                                             - branch.mismatches(nodes, ends[b][None]))[0] / ARC_STEP
        if self.gravity:
            batches.append(self._meniscus_batch(x, perturbed, batches[0], ends[0], ends[2], meshes[2]))
        conditions = np.column_stack(self._conditions(perturbed, tuple(batches)))
        base = np.column_stack(self._conditions(x[None], (*_batch(map(_condensed, ends[:2])), *_batch(ends[2:]))))
        jacobian[self.mismatch_rows[1].stop:] = ((conditions - base) / steps[:, None]).T
        return jacobian

    def _condensed_batch(self, ends, columns, segments, segment_ends) -> np.ndarray:
        """`_condensed` end states of a branch for every perturbed unknown, shape (n_unknowns, 2, N_STATE).

        Row r of ``segment_ends`` (`SymmetricShooting.perturbed_segment_ends`) is the end of
        segment ``segments[r]`` with unknown ``columns[r]`` moved; a moved segment before
        the last changes the sum by its change (p0 moves all of them: its changes are summed
        first, by one reduction over the rows sorted by unknown, for np.add.at's 3 times the cost).
        """
        batch = np.repeat(_condensed(ends)[None], self.n_unknowns, axis=0)
        last = segments == ends.shape[0] - 1
        batch[columns[last], 1] = segment_ends[last]
        if last.all():  # a single segment
            return batch
        order = np.argsort(columns[~last], kind="stable")
        moved = columns[~last][order]
        first = np.flatnonzero(np.concatenate([[True], moved[1:] != moved[:-1]]))
        changes = (segment_ends[~last] - ends[segments[~last]])[order]
        batch[moved[first], 0] += np.add.reduceat(changes, first, axis=0)
        return batch

    def _thinned_base(self, x, ends, meshes) -> tuple:
        """(ends, meshes) at x with each branch's mesh thinned to every other point (`thinned_mesh`).

        A Jacobian only steers Newton's steps: on half the points it steers as well
        (the same iterations over the benchmark's grid and its gravity cases, one
        evaluation more in one of 66) at half the cost. It differs from the one on the
        whole mesh by about as much as Jacobians on meshes built at rtol 1e-8 and
        1e-10 differ (up to 2e-2 of the largest entry for a thin shell, 3e-6 for the
        benchmark's shell), and Newton already mixes those. Its differences must be
        taken on one mesh, so x itself is integrated on the thinned meshes too (and the
        meniscus, on its own mesh, from that contact radius). The given ``ends`` and
        ``meshes`` if a thinned integration fails.
        """
        branches = [branch.on_thinned_mesh(self.local(x, b), meshes[b]) for b, branch in enumerate(self.branches_at(x))]
        if any(branch is None for branch in branches):
            return ends, meshes
        thinned_ends, thinned = (list(parts) for parts in zip(*branches))
        if self.gravity:
            meniscus = self._meniscus(x, thinned_ends[0], meshes[2], None)
            if meniscus is None:
                return ends, meshes
            thinned_ends.append(meniscus[0])
            thinned.append(meshes[2])
        return tuple(thinned_ends), tuple(thinned)

    def inverse(self, jacobian: np.ndarray) -> np.ndarray | None:
        """Inverse of a Jacobian of this problem (`factored_inverse`), None if it is singular."""
        return factored_inverse(jacobian)

    def _meniscus_batch(self, x, xs, lower_ends, base_lower_ends, base_end, mesh) -> np.ndarray:
        """Meniscus end states of a batch of unknowns ``xs`` about x: replayed on ``mesh`` for
        the rows whose contact radius or amplitude moved, the base end state for the others."""
        radii, amplitudes = lower_ends[:, -1, R], xs[:, self.amplitude]
        moved = (radii != base_lower_ends[-1, R]) | (amplitudes != x[self.amplitude])
        batch = np.repeat(base_end[None], len(xs), axis=0)
        if moved.any():
            pairs, inverse = np.unique(np.column_stack([radii[moved], amplitudes[moved]]), axis=0,
                                       return_inverse=True)
            batch[moved] = _meniscus.replay(pairs[:, 0], pairs[:, 1], self.inverse_length_squared,
                                            mesh)[inverse.ravel()]
        return batch

    # ---- results -------------------------------------------------------------
    def profiles(self, x, meshes) -> tuple:
        """(s0, states) of the lower branch and of the mirrored upper branch."""
        return tuple(branch.profile(self.local(x, b), meshes[b]) for b, branch in enumerate(self.branches_at(x)))

    def free_energy(self, ends) -> float:
        """Total free energy G = elastic + gamma_A A_A + gamma_B A_B - sigma pi r(l)^2 (units T R0^2).

        Under gravity G also holds the meniscus' excess area and the hydrostatic
        energies (`_gravity.gravitational_energy`).
        """
        total = 0.0
        for branch, branch_ends in zip(self.branches, ends):
            final = branch_ends.sum(axis=0)  # running integrals restart at 0 in every segment
            total += final[STRETCHING] + final[BENDING] + branch.params.gamma * final[AREA]
        total -= self.params.sigma * math.pi * ends[0][-1, R] ** 2
        if self.gravity:
            total += float(_gravity.gravitational_energy(self.params, _gravity.contact_line(*_batch(ends)))[0])
        return total

    def hydrostatics(self, x, ends) -> "_gravity.Hydrostatics | None":
        """Gravity's part of the solution at x (None without gravity)."""
        if not self.gravity:
            return None
        line = _gravity.contact_line(*_batch(ends))
        return _gravity.hydrostatics(self.params, line, x[self.pressure], x[self.upper_pressure], x[self.amplitude])

    def transversality_residual(self, ends) -> float:
        """(tau_s+ - gamma_B) - (tau_s- - gamma_A) at the contact line: 0 where dG/dl = 0."""
        return self._transversality(ends[0][-1], ends[1][-1])

    def _transversality(self, lower, upper):
        """(tau_s+ - gamma_B) - (tau_s- - gamma_A) from the contact-line states (batches or single)."""
        return (upper[..., TAU] - self.upper.params.gamma) - (lower[..., TAU] - self.lower.params.gamma)


def _mirrored(params: DimensionlessParameters) -> DimensionlessParameters:
    """The upper branch's problem: seen mirrored (z -> -z) it is a lower branch, in liquid B.

    Its pressure falls with its own height by a_B, and the liquid below it in the mirror is B.
    """
    mirrored = params.replace(gamma=params.upper_gamma, gamma_b=None)
    if not params.gravity:
        return mirrored
    return mirrored.replace(hydrostatic_lower=-params.hydrostatic_upper, hydrostatic_upper=-params.hydrostatic_lower)


def _mirror_images(branches, local_unknowns, meshes) -> bool:
    """Whether the upper branch is the lower one's exact mirror image (the walk's symmetric start).

    Then its perturbed trajectories are the lower branch's, bit for bit, and are not integrated again.
    """
    lower, upper = branches
    return (lower.params == upper.params and np.array_equal(lower.nodes, upper.nodes)
            and np.array_equal(*local_unknowns) and all(np.array_equal(a, b) for a, b in zip(*meshes[:2])))


def _condensed(ends: np.ndarray) -> np.ndarray:
    """A branch's segment end states, shape (n_segments, N_STATE), as two: the sum of all but the last, and the last.

    The contact-line conditions read a branch's ends only through its last segment's end
    and the totals of its running integrals (which restart in every segment), and so see
    the same branch in the two (up to rounding in the totals): the Jacobian's batch of
    perturbed branches is then two states per unknown, not one per segment.
    """
    return np.stack([ends[:-1].sum(axis=0), ends[-1]])


def _batch(ends) -> tuple:
    """The ends of one evaluation (two segment-end arrays, under gravity the meniscus end) as a batch of one."""
    return tuple(part[None] for part in ends)
