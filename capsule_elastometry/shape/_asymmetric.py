"""Shooting for the asymmetric capsule (gamma_A below != gamma_B above).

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
stretches (it has no rest shape), so l is part of the solution; for elastic
capsules l is fixed per solve and chosen where the total free energy G is
minimal (`contact_line.py`).

Under gravity (`_gravity`, docs/gravity.md) each branch has its own apex
pressure, and the meniscus amplitude is one more unknown; the contact line then
sits at z = -h_m on the meniscus, the radial balance has sigma cos theta, and two
conditions are added: one inside pressure for both branches, and the vertical
force balance (paper eq. theta) with the body force.
"""

from __future__ import annotations

import math

import numpy as np

from . import _gravity
from .parameters import DimensionlessParameters
from ._state import AREA, BENDING, PSI, R, SHEAR, STRETCHING, TAU, VOLUME
from ._shooting import SolverSettings, SymmetricShooting

TOTAL_VOLUME = 4.0 * math.pi / 3.0
#: contact-line moves up to this keep the inner shooting nodes in place
KEEP_NODES_MOVE = 0.01
#: typical magnitude of the meniscus amplitude (a depth, units of R0), for its finite-difference step
TYPICAL_DEPTH = 1e-3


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
    """

    def __init__(self, params: DimensionlessParameters, settings: SolverSettings, n_segments: int,
                 contact_arc: float = 0.5 * math.pi, inner_nodes=(None, None)):
        self.params = params
        self.settings = settings
        self.contact_arc = contact_arc
        self.gravity = params.gravity
        self.lower = SymmetricShooting(params.replace(gamma_b=None), settings, n_segments, contact_arc,
                                       inner_nodes[0])
        self.upper = SymmetricShooting(_mirrored(params), settings, n_segments, math.pi - contact_arc,
                                       inner_nodes[1])
        self.model = self.lower.model
        self.branches = (self.lower, self.upper)
        self.n_branch_apex = self.lower.n_apex - 1  # apex unknowns of a branch besides p0
        self.pressure = 2 * self.n_branch_apex
        n_shared = 1 + sum(branch.n_unknowns - 1 for branch in self.branches)
        # under gravity: the upper branch's own apex pressure and the meniscus amplitude, last
        self.upper_pressure, self.amplitude = (n_shared, n_shared + 1) if self.gravity else (self.pressure, None)
        self.n_unknowns = n_shared + (2 if self.gravity else 0)
        self.maps = self._maps()
        self.tension_ref = max(self.lower.tension_ref, self.upper.tension_ref)

    def moved_to(self, contact_arc: float, params: DimensionlessParameters | None = None) -> "AsymmetricShooting":
        """The same problem (or ``params``) with the contact line at ``contact_arc``.

        For a small move (the probes of dG/dl, the last secant steps) the inner
        nodes stay where they are, so this problem's unknowns remain a close
        guess (the rim's boundary layer stays inside the last segment). A larger
        move spreads the nodes evenly again, which keeps the layer at the end
        of the last segment, where the shooting is stable.
        """
        keep = abs(contact_arc - self.contact_arc) <= KEEP_NODES_MOVE
        inner = [branch.nodes[1:-1] if keep and branch.n_segments > 1 else None for branch in self.branches]
        return AsymmetricShooting(params or self.params, self.settings, self.lower.n_segments, contact_arc,
                                  tuple(inner))

    def _maps(self) -> tuple:
        """For each branch, the global index of each of its local unknowns."""
        maps, nodes_start = [], 2 * self.n_branch_apex + 1
        for b, branch in enumerate(self.branches):
            apex = list(range(b * self.n_branch_apex, (b + 1) * self.n_branch_apex))
            apex.insert(branch.pressure_index(), (self.pressure, self.upper_pressure)[b])
            n_nodes = branch.n_unknowns - branch.n_apex
            maps.append(np.array(apex + list(range(nodes_start, nodes_start + n_nodes))))
            nodes_start += n_nodes
        return tuple(maps)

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
        return x

    def unknowns_from(self, problem: "AsymmetricShooting", x: np.ndarray, meshes) -> np.ndarray:
        """Unknowns for this problem from a solution ``x`` of ``problem`` (same layout: x itself).

        When gravity switches on, the nodes gain z, read from the branch profiles;
        the upper branch keeps its apex pressure and the meniscus starts flat.
        """
        if problem.n_unknowns == self.n_unknowns and problem.gravity == self.gravity:
            return x
        local = []
        for b, (own, other) in enumerate(zip(self.branches, problem.branches)):
            s0, states = other.profile(problem.local(x, b), meshes[b])
            local.append(own.unknowns_from_profile(s0, states, problem.local(x, b)[: other.n_apex]))
        amplitude = x[problem.amplitude] if problem.gravity else 0.0
        return self.global_unknowns(*local, amplitude)

    # ---- residuals ---------------------------------------------------------
    def evaluate(self, x, meshes=None, rtol=None):
        """Residuals at x (see `SymmetricShooting.evaluate`); ends and meshes are per-branch pairs."""
        results = [branch.integrate(self.local(x, b), None if meshes is None else meshes[b], rtol)
                   for b, branch in enumerate(self.branches)]
        if any(ends is None for ends, _ in results):
            return None, None, None
        ends = tuple(ends for ends, _ in results)
        residual = self.residual(x, ends)
        if self.gravity and not np.all(np.isfinite(residual)):
            return None, None, None  # the meniscus turned vertical: no such contact line
        return residual, ends, tuple(mesh for _, mesh in results)

    def residual(self, x, ends) -> np.ndarray:
        """Node mismatches of both branches, then the contact-line conditions."""
        return self.residuals(x[None], (ends[0][None], ends[1][None]))[0]

    def residuals(self, xs, ends) -> np.ndarray:
        """Batch version: xs of shape (B, n), ends a pair of (B, n_segments, N_STATE) arrays."""
        mismatches = [branch.mismatches(self.local(xs, b), ends[b]) for b, branch in enumerate(self.branches)]
        lower, upper = ends[0][:, -1], ends[1][:, -1]
        volume = (ends[0][:, :, VOLUME].sum(axis=1) + ends[1][:, :, VOLUME].sum(axis=1)
                  - TOTAL_VOLUME * self.params.volume_ratio)
        radial_load, hydrostatic = self.params.sigma, []
        if self.gravity:
            line = self.contact_line(xs, ends)
            if line is None:
                return np.full((xs.shape[0], self.n_unknowns), np.nan)
            radial_load = _gravity.interface_load(self.params, line)[0]
            hydrostatic = [_gravity.pressure_mismatch(self.params, line, xs[:, self.pressure],
                                                     xs[:, self.upper_pressure]) / self.tension_ref,
                           _gravity.vertical_balance(self.params, line) / self.tension_ref]
        radial = (-upper[:, SHEAR] * np.sin(upper[:, PSI]) + upper[:, TAU] * np.cos(upper[:, PSI])
                  - lower[:, SHEAR] * np.sin(lower[:, PSI]) + lower[:, TAU] * np.cos(lower[:, PSI])
                  - radial_load) / self.tension_ref
        conditions = [lower[:, R] - upper[:, R], radial, *self.lower.spec.contact_conditions(lower, upper), volume,
                      *hydrostatic]
        return np.concatenate(mismatches + [np.column_stack(conditions)], axis=1)

    def contact_line(self, xs, ends) -> "_gravity.ContactLine | None":
        """The contact line and its meniscus for a batch (gravity only); None if the meniscus turns vertical."""
        return _gravity.contact_line(self.params, xs[:, self.amplitude], ends[0], ends[1], self.settings.rtol)

    def jacobian(self, x, ends, meshes) -> np.ndarray:
        """Forward differences; each branch replays its own perturbed trajectories."""
        steps = np.empty(self.n_unknowns)
        for b, branch in enumerate(self.branches):
            steps[self.maps[b]] = branch.steps(self.local(x, b))
        if self.gravity:
            steps[self.amplitude] = 1e-7 * max(abs(x[self.amplitude]), TYPICAL_DEPTH)
        perturbed = x + np.diag(steps)
        batches = []
        for b, branch in enumerate(self.branches):
            local_ends = branch.perturbed_ends(self.local(x, b), ends[b], meshes[b], steps[self.maps[b]])
            batch = np.repeat(ends[b][None], self.n_unknowns, axis=0)
            batch[self.maps[b]] = local_ends
            batches.append(batch)
        return ((self.residuals(perturbed, tuple(batches)) - self.residual(x, ends)) / steps[:, None]).T

    # ---- results -------------------------------------------------------------
    def profiles(self, x, meshes) -> tuple:
        """(s0, states) of the lower branch and of the mirrored upper branch."""
        return tuple(branch.profile(self.local(x, b), meshes[b]) for b, branch in enumerate(self.branches))

    def free_energy(self, ends, x=None) -> float:
        """Total free energy G = elastic + gamma_A A_A + gamma_B A_B - sigma pi r(l)^2 (units T R0^2).

        Under gravity (which needs the unknowns ``x``) G also holds the meniscus'
        excess area and the hydrostatic energies (`_gravity.gravitational_energy`).
        """
        total = 0.0
        for branch, branch_ends in zip(self.branches, ends):
            final = branch_ends.sum(axis=0)  # running integrals restart at 0 in every segment
            total += final[STRETCHING] + final[BENDING] + branch.params.gamma * final[AREA]
        total -= self.params.sigma * math.pi * ends[0][-1, R] ** 2
        if self.gravity:
            total += float(_gravity.gravitational_energy(self.params, self.contact_line(x[None], _batch(ends)))[0])
        return total

    def hydrostatics(self, x, ends) -> "_gravity.Hydrostatics | None":
        """Gravity's part of the solution at x (None without gravity)."""
        if not self.gravity:
            return None
        line = self.contact_line(x[None], _batch(ends))
        return _gravity.hydrostatics(self.params, line, x[self.pressure], x[self.upper_pressure], x[self.amplitude])

    def transversality_residual(self, ends) -> float:
        """(tau_s+ - gamma_B) - (tau_s- - gamma_A) at the contact line: 0 where dG/dl = 0."""
        return (ends[1][-1, TAU] - self.upper.params.gamma) - (ends[0][-1, TAU] - self.lower.params.gamma)


def _mirrored(params: DimensionlessParameters) -> DimensionlessParameters:
    """The upper branch's problem: seen mirrored (z -> -z) it is a lower branch, in liquid B.

    Its pressure falls with its own height by a_B, and the liquid below it in the mirror is B.
    """
    mirrored = params.replace(gamma=params.upper_gamma, gamma_b=None)
    if not params.gravity:
        return mirrored
    return mirrored.replace(hydrostatic_lower=-params.hydrostatic_upper, hydrostatic_upper=-params.hydrostatic_lower)


def _batch(ends) -> tuple:
    """A pair of segment-end arrays as a batch of one."""
    return ends[0][None], ends[1][None]
