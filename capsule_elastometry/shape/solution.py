"""The solved shape as a result object in the units of the input.

A `ShapeSolution` carries the whole closed contour, the scalar observables of
the paper (height, contact radius and angle, edge curvature, pressure, volume,
energies, adsorption energies), under gravity the meniscus and the forces on the
capsule, the validity warnings of docs/model.md section 11 and docs/gravity.md,
and the solver's verdict. Non-convergence is a value (``success`` False with a
message and NaN observables), never an exception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

from .parameters import ShapeParameters
from .theory import cap_contact_angle
from ._state import (
    AREA, BENDING, KAPPA_S, LAMBDA_PHI, LAMBDA_S, MOMENT, PSI, R, SHEAR, STRETCHING, TAU, TAU_PHI, VOLUME, Z,
)
from .models import MODELS

if TYPE_CHECKING:  # the compiled modules load only when a solution is packaged
    from ._gravity import Hydrostatics

#: |lambda - 1| beyond which the linearised Hookean law is outside its regime
STRAIN_WARNING = 0.3
#: tensions below -this * T count as compressive (rounding of the sphere's 0 does not)
COMPRESSION_THRESHOLD = 1e-9
#: below this every gravity group (Bond numbers) makes gravity negligible
NEGLIGIBLE_BOND = 1e-4

#: dimension of every contour field: (power of the length unit, power of the tension unit)
CONTOUR_DIMENSIONS = {
    "s0": (1, 0), "r": (1, 0), "z": (1, 0), "psi": (0, 0), "tau_s": (0, 1), "tau_phi": (0, 1),
    "m_s": (1, 1), "q": (0, 1), "lambda_s": (0, 0), "lambda_phi": (0, 0), "kappa_s": (-1, 0),
}


def si_unit(length_power: int, tension_power: int) -> str:
    """SI unit string of a quantity with the given powers of m and N/m."""
    newton = tension_power
    metre = length_power - tension_power
    parts = []
    if newton:
        parts.append("N" if newton == 1 else f"N^{newton}")
    if metre:
        parts.append("m" if metre == 1 else f"m^{metre}")
    return " ".join(parts) if parts else "1"


@dataclass(frozen=True)
class Contour:
    """Whole closed contour from the lower apex (s0 = 0) to the upper apex (s0 = pi R0).

    The contact-line point s0 = pi R0 / 2 appears twice, as the end of the
    lower branch and the start of the upper one, so kinks (psi) and jumps (q)
    are kept. Units follow `CONTOUR_DIMENSIONS` in the units of the input
    (SI: m, N/m, N for m_s, 1/m for kappa_s); psi in radians.
    """

    s0: np.ndarray
    r: np.ndarray
    z: np.ndarray
    psi: np.ndarray
    tau_s: np.ndarray
    tau_phi: np.ndarray
    m_s: np.ndarray
    q: np.ndarray
    lambda_s: np.ndarray
    lambda_phi: np.ndarray
    kappa_s: np.ndarray

    def as_dict(self) -> dict:
        """Field name -> array."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class Meniscus:
    """The liquid-liquid interface outside the capsule under gravity, z(r) for r >= r(l).

    In the units of the input (m); z = 0 is the far-field interface, which the
    meniscus approaches within ~1e-7 of its depth at the last point,
    r(l) + 16 L_c. A flat meniscus (no density contrast) is its two end points,
    out to r(l) + 16 R0.
    """

    r: np.ndarray
    z: np.ndarray


@dataclass(frozen=True)
class Energies:
    """Energy contributions of the whole capsule (units of tension x length^2, J in SI)."""

    stretching: float
    bending: float
    surface: float


@dataclass(frozen=True)
class ShapeSolution:
    """A solved (or failed) capsule shape; lengths, tensions, energies in the input's units.

    Attributes
    ----------
    height : float
        z of the upper apex above the interface.
    contact_radius : float
        r at the contact line.
    contact_angle : float or None
        psi^-(l) in radians (liquid, membrane); None for the smooth shell.
    effective_contact_angle : float
        From the height via cos(theta_eff) = 2 (1 - h^3) / (2 + h^3), h = height/R0.
    edge_curvature : float or None
        Meridional curvature kappa_s at the contact line (shell); None if kinked.
    pressure : float
        Lagrange multiplier p0 of the volume constraint.
    volume : float
    energy : Energies
        Stretching, bending and surface gamma (A - A0).
    adsorption_energy : float
        dE_soft = -sigma pi r(l)^2 + integral (w - gamma) dA0 (eq. Esoft).
    hard_adsorption_energy : float
        dE_hard = -sigma pi R0^2.
    adsorption_ratio : float
        dE_soft / dE_hard (NaN at sigma = 0).
    adsorption_energy_from_lower, adsorption_energy_from_upper : float
        G minus the free energy 4 pi R0^2 gamma of an undeformed capsule in the
        lower liquid A or the upper liquid B. ``adsorption_energy`` is the one
        against the liquid the free capsule prefers (the smaller gamma), so it is
        the energy gained by adsorbing from its best bulk state.
    height_lower : float
        Depth of the lower apex below the interface.
    contact_arclength : float
        Rest arc length l of the contact line from the lower apex (pi R0 / 2 when symmetric).
    transversality_residual : float
        (tau_s+ - gamma_B) - (tau_s- - gamma_A) at the contact line, from the returned
        profiles; zero at the energy-minimising l (eq. transversality2), where the
        solver imposes it.
    lambda_s_range, lambda_phi_range : tuple of float
        (min, max) stretches along the contour.
    min_tension : float
        Smallest of tau_s and tau_phi along the contour.
    meniscus_depth, meniscus_angle : float or None
        Under gravity (else None): h_m, the depth of the contact line below the
        far-field interface, and theta, the meniscus' slope angle there (rad,
        positive when it descends towards the capsule).
    body_force : float or None
        Buoyancy minus weight of the capsule, positive upwards (N); it balances
        the meniscus' pull 2 pi r(l) sigma sin(theta).
    gravitational_energy : float or None
        What gravity adds to the free energy G (J): the meniscus' excess area
        energy and the hydrostatic energies against the flat interface.
    meniscus : Meniscus or None
        The meniscus profile.

    Under gravity z = 0 is the far-field interface (in the contour too): height
    and height_lower are measured from it, pressure is the pressure across the
    wall at z = 0, and the effective contact angle is that of the cap above the
    contact-line plane.
    """

    parameters: ShapeParameters
    success: bool
    message: str
    warnings: tuple = ()
    contour: Contour | None = None
    height: float = math.nan
    contact_radius: float = math.nan
    contact_angle: float | None = math.nan
    effective_contact_angle: float = math.nan
    edge_curvature: float | None = math.nan
    pressure: float = math.nan
    volume: float = math.nan
    energy: Energies = field(default_factory=lambda: Energies(math.nan, math.nan, math.nan))
    adsorption_energy: float = math.nan
    hard_adsorption_energy: float = math.nan
    adsorption_ratio: float = math.nan
    adsorption_energy_from_lower: float = math.nan
    adsorption_energy_from_upper: float = math.nan
    height_lower: float = math.nan
    contact_arclength: float = math.nan
    transversality_residual: float = math.nan
    lambda_s_range: tuple = (math.nan, math.nan)
    lambda_phi_range: tuple = (math.nan, math.nan)
    min_tension: float = math.nan
    meniscus_depth: float | None = None
    meniscus_angle: float | None = None
    body_force: float | None = None
    gravitational_energy: float | None = None
    meniscus: Meniscus | None = None
    residual_norm: float = math.nan
    iterations: int = 0
    continuation_steps: int = 0
    n_segments: int = 0
    #: solver state for continuing from this solution (opaque; not part of the output)
    warm_start: object = field(default=None, repr=False, compare=False)
    #: the same for an asymmetric solve (its two-branch state; opaque, not part of the output)
    two_branch_start: object = field(default=None, repr=False, compare=False)

    def __bool__(self) -> bool:
        return self.success

    @property
    def bond_number_capillary(self) -> float | None:
        """(R0 / L_c)^2 under gravity (`ShapeParameters.bond_number_capillary`), else None."""
        return self.parameters.bond_number_capillary if self.parameters.has_gravity else None

    @property
    def bond_number_elastic(self) -> float | None:
        """(R0 / L_g)^2 under gravity (`ShapeParameters.bond_number_elastic`; None for a liquid), else None."""
        return self.parameters.bond_number_elastic if self.parameters.has_gravity else None


def effective_contact_angle(reduced_height: float) -> float:
    """theta_eff from cos(theta_eff) = 2 (1 - h^3) / (2 + h^3) (`theory.cap_contact_angle`);
    NaN where no cap of that height exists (h > 4^(1/3))."""
    try:
        return float(cap_contact_angle(reduced_height))
    except ValueError:
        return math.nan


def failed_solution(parameters: ShapeParameters, message: str, **counters) -> ShapeSolution:
    """A ShapeSolution for a solve that did not converge."""
    return ShapeSolution(parameters=parameters, success=False, message=message, **counters)


def package_solution(parameters: ShapeParameters, lower: tuple, upper: tuple, pressure: float,
                     contact_arc: float = 0.5 * math.pi, hydrostatics: Hydrostatics | None = None,
                     **counters) -> ShapeSolution:
    """Build the result from the converged dimensionless branch profiles.

    Parameters
    ----------
    parameters : ShapeParameters
        The physical problem.
    lower, upper : (ndarray of shape (N,), ndarray of shape (N, N_STATE))
        Rest arc length from the branch's apex and the integrated states of the
        lower branch and of the mirrored upper branch (the same profile twice
        in the symmetric case).
    pressure : float
        Dimensionless p0.
    contact_arc : float
        Rest arc length l of the contact line from the lower apex (units of R0;
        the liquid has no rest contour and reports NaN).
    hydrostatics : Hydrostatics, optional
        Gravity's part of the solution (each branch's pressure, the meniscus);
        None without a density contrast.
    counters
        residual_norm, iterations, continuation_steps, n_segments.
    """
    from ._equations import profile_closure

    dimless = parameters.dimensionless()
    model = MODELS[parameters.model].code
    pressures, gradients = ((pressure, pressure), (0.0, 0.0)) if hydrostatics is None else \
        (hydrostatics.branch_pressures, hydrostatics.branch_gradients)
    branches = []
    for (s0, states), gamma, p0, gradient in zip((lower, upper), (dimless.gamma, dimless.upper_gamma), pressures,
                                                gradients):
        par = np.array([p0, gamma, dimless.reduced_bending, dimless.poisson, *dimless.law_constants(), gradient])
        branches.append((s0, states, profile_closure(model, s0, states, par)))
    contour = _whole_contour(branches, parameters, hydrostatics)
    scalars = _scalars(parameters, branches, pressure, contact_arc, hydrostatics)
    warnings = _warnings(parameters, contour)
    if parameters.has_gravity:
        scalars.update(_gravity_outputs(parameters, hydrostatics, lower[1][-1, R]))
        warnings += _gravity_warnings(parameters)
    return ShapeSolution(parameters=parameters, success=True, message="converged",
                         warnings=warnings, contour=contour, **scalars, **counters)


#: contour fields in order, with the column they come from: ("state", index) or ("closure", index)
_CONTOUR_SOURCES = (
    ("s0", None, None), ("r", "state", R), ("z", "state", Z), ("psi", "state", PSI),
    ("tau_s", "state", TAU), ("tau_phi", "closure", TAU_PHI), ("m_s", "state", MOMENT),
    ("q", "state", SHEAR), ("lambda_s", "closure", LAMBDA_S), ("lambda_phi", "closure", LAMBDA_PHI),
    ("kappa_s", "closure", KAPPA_S),
)
_FIELD = {name: column for column, (name, _, _) in enumerate(_CONTOUR_SOURCES)}


def _half_array(s0, states, closure) -> np.ndarray:
    """One branch as an (N + 1, n_fields) array, apex point prepended, contact line at z = 0."""
    half = np.empty((s0.size + 1, len(_CONTOUR_SOURCES)))
    for column, (name, source, index) in enumerate(_CONTOUR_SOURCES):
        values = s0 if source is None else (states if source == "state" else closure)[:, index]
        half[1:, column] = values
        half[0, column] = values[0]
    for name in ("s0", "r", "z", "psi", "q"):
        half[0, _FIELD[name]] = 0.0  # the apex is isotropic and on the axis
    half[:, _FIELD["z"]] -= states[-1, Z]
    return half


def _whole_contour(branches, parameters: ShapeParameters, hydrostatics: Hydrostatics | None) -> Contour:
    """Closed contour in physical units from the lower and the mirrored upper branch.

    The upper branch is mirrored back (z -> -z) with its traversal reversed:
    s0 -> pi - s0, psi -> pi - psi, q -> -q. The contact line appears twice, at
    z = 0 or, under gravity, at z = -h_m below the far-field interface.
    """
    lower, upper = (_half_array(*branch) for branch in branches)
    upper = upper[::-1].copy()
    upper[:, _FIELD["s0"]] = math.pi - upper[:, _FIELD["s0"]]
    upper[:, _FIELD["psi"]] = math.pi - upper[:, _FIELD["psi"]]
    upper[:, _FIELD["z"]] *= -1.0
    upper[:, _FIELD["q"]] *= -1.0
    if hydrostatics is not None:
        for half in (lower, upper):
            half[:, _FIELD["z"]] += hydrostatics.contact_height
    length, tension = parameters.radius, parameters.tension_scale
    units = np.array([length**CONTOUR_DIMENSIONS[name][0] * tension**CONTOUR_DIMENSIONS[name][1]
                      for name, _, _ in _CONTOUR_SOURCES])
    whole = np.asfortranarray(np.concatenate([lower, upper]) * units)  # contiguous columns
    return Contour(**{name: whole[:, column] for column, (name, _, _) in enumerate(_CONTOUR_SOURCES)})


def hard_adsorption_energy(sigma: float, gamma_a: float, gamma_b: float) -> float:
    """Adsorption energy of a hard sphere (R0 = 1) from its preferred liquid.

    -pi sigma (1 - |cos theta|)^2 with Young's cos theta = (gamma_A - gamma_B) / sigma;
    -pi sigma in the symmetric case.
    """
    cosine = (gamma_a - gamma_b) / sigma if sigma != 0 else 0.0
    return -math.pi * sigma * (1.0 - abs(cosine)) ** 2


def _scalars(parameters: ShapeParameters, branches, pressure, contact_arc, hydrostatics) -> dict:
    """Scalar observables in physical units from the dimensionless branch profiles."""
    dimless = parameters.dimensionless()
    model = MODELS[parameters.model]
    length, tension = parameters.radius, parameters.tension_scale
    energy_unit = tension * length**2
    (_, lower, lower_closure), (_, upper, upper_closure) = branches
    gamma_a, gamma_b = dimless.gamma, dimless.upper_gamma
    contact_radius = lower[-1, R]
    stretching = lower[-1, STRETCHING] + upper[-1, STRETCHING]
    bending = lower[-1, BENDING] + upper[-1, BENDING]
    surface_energy = gamma_a * lower[-1, AREA] + gamma_b * upper[-1, AREA]
    if not model.elastic:  # no rest shape: relative to the sphere in the preferred liquid
        surface = surface_energy - 4 * math.pi * min(gamma_a, gamma_b)
    else:
        rest_lower, rest_upper = 2 * math.pi * (1 - math.cos(contact_arc)), 2 * math.pi * (1 + math.cos(contact_arc))
        surface = surface_energy - gamma_a * rest_lower - gamma_b * rest_upper
    free_energy = stretching + bending + surface_energy - dimless.sigma * math.pi * contact_radius**2
    cap_height = upper[-1, Z]  # each branch's series starts at its apex with z = 0
    height, depth_lower = cap_height, lower[-1, Z]
    if hydrostatics is not None:
        free_energy += hydrostatics.energy
        height, depth_lower = height + hydrostatics.contact_height, depth_lower - hydrostatics.contact_height
        pressure = hydrostatics.reference_pressure
    from_lower, from_upper = free_energy - 4 * math.pi * gamma_a, free_energy - 4 * math.pi * gamma_b
    adsorption = from_lower if gamma_a <= gamma_b else from_upper
    hard = hard_adsorption_energy(dimless.sigma, gamma_a, gamma_b)
    kinked = not model.bends
    tensions = np.concatenate([branch[:, TAU] for branch in (lower, upper)]
                              + [closure[:, TAU_PHI] for closure in (lower_closure, upper_closure)])
    stretches = {name: np.concatenate([lower_closure[:, column], upper_closure[:, column]])
                 for name, column in (("lambda_s", LAMBDA_S), ("lambda_phi", LAMBDA_PHI))}
    transversality = (upper[-1, TAU] - gamma_b) - (lower[-1, TAU] - gamma_a)
    return {
        "height": height * length,
        "height_lower": depth_lower * length,
        "contact_radius": contact_radius * length,
        "contact_angle": float(lower[-1, PSI]) if kinked else None,
        "effective_contact_angle": effective_contact_angle(cap_height),
        "edge_curvature": None if kinked else float(lower_closure[-1, KAPPA_S]) / length,
        "pressure": pressure * tension / length,
        "volume": (lower[-1, VOLUME] + upper[-1, VOLUME]) * length**3,
        "energy": Energies(stretching * energy_unit, bending * energy_unit, surface * energy_unit),
        "adsorption_energy": adsorption * energy_unit,
        "adsorption_energy_from_lower": from_lower * energy_unit,
        "adsorption_energy_from_upper": from_upper * energy_unit,
        "hard_adsorption_energy": hard * energy_unit,
        "adsorption_ratio": adsorption / hard if hard != 0 else math.nan,
        "lambda_s_range": (float(stretches["lambda_s"].min()), float(stretches["lambda_s"].max())),
        "lambda_phi_range": (float(stretches["lambda_phi"].min()), float(stretches["lambda_phi"].max())),
        "min_tension": float(tensions.min()) * tension,
        "contact_arclength": contact_arc * length if model.elastic else math.nan,
        "transversality_residual": float(transversality) * tension,
    }


def _gravity_outputs(parameters: ShapeParameters, hydrostatics: Hydrostatics | None, contact_radius: float) -> dict:
    """The gravity fields of a solution in physical units (zeros and a flat meniscus without a density contrast)."""
    from ._meniscus import FAR_FIELD, meniscus_profile

    length, tension = parameters.radius, parameters.tension_scale
    if hydrostatics is None:
        depth = angle = force = energy = 0.0
        r, z = np.array([contact_radius, contact_radius + FAR_FIELD]), np.zeros(2)
    else:
        depth, angle, force, energy = (hydrostatics.depth, hydrostatics.angle, hydrostatics.body_force,
                                       hydrostatics.energy)
        r, z = meniscus_profile(contact_radius, hydrostatics.amplitude, hydrostatics.inverse_length_squared)
    return {"meniscus_depth": depth * length, "meniscus_angle": angle, "body_force": force * tension * length,
            "gravitational_energy": energy * tension * length**2, "meniscus": Meniscus(r * length, z * length)}


def _gravity_warnings(parameters: ShapeParameters) -> tuple:
    """Say where gravity is negligible: every gravity group below NEGLIGIBLE_BOND."""
    groups = {"(R0/L_c)^2": parameters.bond_number_capillary,
              "Delta rho g R0^2/sigma": parameters.density_contrast * parameters.gravity * parameters.radius**2
              / parameters.sigma}
    if parameters.bond_number_elastic is not None:
        groups["(R0/L_g)^2"] = parameters.bond_number_elastic
    if max(groups.values()) >= NEGLIGIBLE_BOND:
        return ()
    listed = ", ".join(f"{name} = {value:.3g}" for name, value in groups.items())
    return (f"gravity is negligible here: {listed}, all below {NEGLIGIBLE_BOND:g}; the shape is that without "
            "gravity to about that fraction",)


def _warnings(parameters: ShapeParameters, contour: Contour) -> tuple:
    """Validity warnings of docs/model.md section 11 (elastic models only)."""
    if not MODELS[parameters.model].elastic:
        return ()
    messages = []
    strain = max(abs(contour.lambda_s - 1.0).max(), abs(contour.lambda_phi - 1.0).max())
    if strain > STRAIN_WARNING and parameters.law == "hooke":
        messages.append(f"large strain: max |lambda - 1| = {strain:.3g} > {STRAIN_WARNING}, "
                        "beyond the small-strain regime of the Hookean law (see --law)")
    min_tension = min(contour.tau_s.min(), contour.tau_phi.min())
    if min_tension < -COMPRESSION_THRESHOLD * parameters.tension_scale:
        messages.append(f"compressive tension: min(tau_s, tau_phi) = {min_tension:.3g} < 0; "
                        "the shell would wrinkle there, which the model does not describe")
    return tuple(messages)
