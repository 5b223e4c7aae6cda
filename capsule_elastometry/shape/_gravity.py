"""Gravity at the contact line: the meniscus there, the vertical force balance and the hydrostatic energy.

Conventions (docs/gravity.md): z points up and z = 0 is the far-field interface;
the contact line sits at z_c = -h_m. With a_A = (rho_A - rho_C) g R0^2 / T and
a_B = (rho_B - rho_C) g R0^2 / T (`DimensionlessParameters.hydrostatic_lower`,
``hydrostatic_upper``), the pressure across the wall is Pi + a_A z below the
contact line and Pi + a_B z above it, Pi its value at z = 0. Each branch is
integrated from its own apex with its own apex pressure p^- = Pi + a_A z_apex^-
(the mirrored upper branch: p^+ = Pi + a_B z_apex^+, falling by a_B per unit of
its height).

Everything here works on batches: arrays over the rows of a shooting batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._meniscus import end_values
from ._state import R, VOLUME, VOLUME_MOMENT, Z
from .parameters import DimensionlessParameters


@dataclass(frozen=True)
class ContactLine:
    """The contact line of a batch of two-branch solutions and the meniscus it meets (dimensionless).

    Attributes
    ----------
    radius : ndarray
        r_c (of the lower branch).
    depth, angle, excess_area, potential : ndarray
        Of the meniscus at r_c (`_meniscus.MeniscusEnds`).
    rise_lower, rise_upper : ndarray
        Height of the contact line above the lower apex, and depth below the upper apex.
    volume_lower, volume_upper : ndarray
        Volumes below and above the contact-line plane z = z_c.
    moment_lower, moment_upper : ndarray
        First moments of these volumes about their apex planes, in the branch's own
        height (the upper branch's counted downwards from its apex).
    """

    radius: np.ndarray
    depth: np.ndarray
    angle: np.ndarray
    excess_area: np.ndarray
    potential: np.ndarray
    rise_lower: np.ndarray
    rise_upper: np.ndarray
    volume_lower: np.ndarray
    volume_upper: np.ndarray
    moment_lower: np.ndarray
    moment_upper: np.ndarray

    @property
    def height(self) -> np.ndarray:
        """z_c = -h_m."""
        return -self.depth

    @property
    def apex_lower(self) -> np.ndarray:
        """z of the lower apex."""
        return self.height - self.rise_lower

    @property
    def apex_upper(self) -> np.ndarray:
        """z of the upper apex."""
        return self.height + self.rise_upper


def contact_line(lower_ends, upper_ends, meniscus_ends) -> ContactLine:
    """The contact line of a batch from the branches' segment ends and the meniscus' end states.

    Parameters
    ----------
    lower_ends, upper_ends : ndarray of shape (B, n_segments, N_STATE)
        Segment end states of the lower and of the mirrored upper branch (z carried across nodes).
    meniscus_ends : ndarray of shape (B, N_STATE)
        End states of the menisci at the contact line (`_meniscus`).
    """
    meniscus = end_values(meniscus_ends)
    return ContactLine(lower_ends[:, -1, R], meniscus.depth, meniscus.angle, meniscus.excess_area, meniscus.potential,
                       lower_ends[:, -1, Z], upper_ends[:, -1, Z],
                       lower_ends[:, :, VOLUME].sum(axis=1), upper_ends[:, :, VOLUME].sum(axis=1),
                       lower_ends[:, :, VOLUME_MOMENT].sum(axis=1), upper_ends[:, :, VOLUME_MOMENT].sum(axis=1))


def reference_pressure(params: DimensionlessParameters, line: ContactLine, lower_pressure):
    """Pi, the pressure across the wall extrapolated to z = 0, from the lower apex pressure."""
    return lower_pressure - params.hydrostatic_lower * line.apex_lower


def pressure_mismatch(params: DimensionlessParameters, line: ContactLine, lower_pressure, upper_pressure):
    """Pi from the lower branch minus Pi from the upper: zero when both branches share one inside pressure."""
    upper = upper_pressure - params.hydrostatic_upper * line.apex_upper
    return reference_pressure(params, line, lower_pressure) - upper


def body_force(params: DimensionlessParameters, line: ContactLine):
    """Buoyancy minus weight, positive upwards (units T R0): the hydrostatic pressure integrated over the wall.

    a_A V^- + a_B V^+ + (a_A - a_B) h_m pi r_c^2, i.e. g (rho_A - rho_C) V + g (rho_A - rho_B)
    (pi r_c^2 h_m - V^+) in physical units (docs/gravity.md; the paper's eq. fbody has
    rho_A - 2 rho_C in its first term).
    """
    return (params.hydrostatic_lower * line.volume_lower + params.hydrostatic_upper * line.volume_upper
            + params.capillary_gradient * line.depth * math.pi * line.radius**2)


def interface_load(params: DimensionlessParameters, line: ContactLine) -> tuple:
    """(radial, vertical) force per length of the meniscus on the contact line: sigma (cos theta, sin theta)."""
    return params.sigma * np.cos(line.angle), params.sigma * np.sin(line.angle)


def vertical_balance(params: DimensionlessParameters, line: ContactLine):
    """Paper eq. theta per length of contact line: f_body / (2 pi r_c) + sigma sin theta (zero in equilibrium)."""
    return body_force(params, line) / (2.0 * math.pi * line.radius) + interface_load(params, line)[1]


def gravitational_energy(params: DimensionlessParameters, line: ContactLine):
    """The free energy gravity adds (units T R0^2), against the flat interface at z = 0.

    sigma times the meniscus' excess area, the potential energy of the liquid it
    displaced (over r > r_c and under the contact line's disc), and that of the
    capsule's content against the liquid it displaced:
    sigma dA + b (int pi r z^2 dr + pi r_c^2 h_m^2 / 2) - a_A M^- - a_B M^+,
    M^+- the first moments of the volumes below and above the contact-line plane.
    """
    gradient = params.capillary_gradient
    moment_lower = line.apex_lower * line.volume_lower + line.moment_lower
    moment_upper = line.apex_upper * line.volume_upper - line.moment_upper
    return (params.sigma * line.excess_area
            + gradient * (line.potential + 0.5 * math.pi * line.radius**2 * line.depth**2)
            - params.hydrostatic_lower * moment_lower - params.hydrostatic_upper * moment_upper)


def equilibrium_failure(params: DimensionlessParameters) -> str | None:
    """Why no meniscus can hold the capsule whatever its shape, or None.

    With rho_A = rho_B the interface has no hydrostatic restoring force: a capsule that
    is not neutrally buoyant would need a meniscus z ~ ln r, which has no far-field level.
    """
    if not params.gravity or params.capillary_gradient != 0.0:
        return None
    return ("no equilibrium: the two liquids are equally dense (rho_A = rho_B) but the capsule is not "
            "(rho_C != rho_A): no finite meniscus can carry its net weight (it would sink or rise through "
            "the interface)")


@dataclass(frozen=True)
class Hydrostatics:
    """Gravity's part of one converged solution (dimensionless: R0, T).

    Attributes
    ----------
    branch_pressures : (float, float)
        Apex pressures p^- and p^+ of the lower and of the upper branch.
    branch_gradients : (float, float)
        dp/dz of each branch in its own (for the upper: mirrored) height: a_A and -a_B.
    reference_pressure : float
        Pi, the pressure across the wall at z = 0.
    contact_height : float
        z_c = -h_m.
    depth, angle : float
        h_m and theta of the meniscus at the contact line.
    amplitude : float
        The meniscus unknown (`_meniscus`).
    body_force : float
        Buoyancy minus weight, positive upwards.
    energy : float
        `gravitational_energy`.
    inverse_length_squared : float
        (R0 / L_c)^2.
    """

    branch_pressures: tuple
    branch_gradients: tuple
    reference_pressure: float
    contact_height: float
    depth: float
    angle: float
    amplitude: float
    body_force: float
    energy: float
    inverse_length_squared: float


def hydrostatics(params: DimensionlessParameters, line: ContactLine, lower_pressure: float, upper_pressure: float,
                 amplitude: float) -> Hydrostatics:
    """The `Hydrostatics` of a single solution (``line`` of one row)."""
    return Hydrostatics(
        branch_pressures=(float(lower_pressure), float(upper_pressure)),
        branch_gradients=(params.hydrostatic_lower, -params.hydrostatic_upper),
        reference_pressure=float(reference_pressure(params, line, lower_pressure)[0]),
        contact_height=float(line.height[0]), depth=float(line.depth[0]), angle=float(line.angle[0]),
        amplitude=float(amplitude), body_force=float(body_force(params, line)[0]),
        energy=float(gravitational_energy(params, line)[0]),
        inverse_length_squared=params.capillary_gradient / params.sigma)
