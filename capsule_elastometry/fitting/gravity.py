"""Gravity in the shape fit: the liquids' densities, g, and the pixel size that makes R0 physical.

Without gravity the fitted shape depends on sigma / Y_2D, gamma / Y_2D and
E_B / (Y_2D R0^2) only, and R0 in px is a pure image scale. With gravity the
hydrostatic gradients (rho - rho_C) g R0^2 / Y_2D enter too (docs/gravity.md
section 1), so the solve depends on R0 in m = R0 px x pixel size, and on Y_2D
itself, not only on the ratios. The fit's model shapes are solved in the solver's
units (R0 = Y_2D = 1), where g becomes the group g R0^2 / Y_2D (m^3 kg^-1 with the
densities in kg m^-3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: the outputs of a gravity solve that the fit reports (`shape_output.records.GRAVITY_SCALARS`)
REPORTED = ("meniscus_depth", "meniscus_angle", "bond_number_capillary", "bond_number_elastic", "body_force")
#: the capillary Bond number (R0/L_c)^2 above which stage 1's weightless closed forms may be off by its order
WEIGHTLESS_LIMIT = 0.1


@dataclass(frozen=True)
class Gravity:
    """g, the densities of the lower (A) and upper (B) liquid and of the capsule's content (C), and the image scale.

    Attributes
    ----------
    gravity : float
        g, m s^-2, > 0.
    density_lower, density_upper, density_inside : float
        rho_A >= rho_B and rho_C, kg m^-3, >= 0.
    pixel_size : float
        m per px, > 0.
    """

    gravity: float
    density_lower: float
    density_upper: float
    density_inside: float
    pixel_size: float

    def __post_init__(self):
        for name in ("gravity", "pixel_size"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"`{name}` must be a positive finite number, got {value!r}")
        for name in ("density_lower", "density_upper", "density_inside"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"`{name}` must be a finite number >= 0 of kg m^-3, got {value!r}")
        if self.density_upper > self.density_lower:
            raise ValueError(f"`density_upper` ({self.density_upper!r}) must not exceed `density_lower` "
                             f"({self.density_lower!r}): a heavier upper liquid would overturn")

    def solver_fields(self, rest_radius_px: float, young_modulus: float) -> dict:
        """The `ShapeParameters` gravity fields of a solve in the solver's units (R0 = Y_2D = 1).

        Parameters
        ----------
        rest_radius_px : float
            R0 in px.
        young_modulus : float
            Y_2D, N/m.
        """
        radius = rest_radius_px * self.pixel_size
        return {"gravity": self.gravity * radius**2 / young_modulus, "density_lower": self.density_lower,
                "density_upper": self.density_upper, "density_inside": self.density_inside}

    def physical_fields(self) -> dict:
        """The `ShapeParameters` gravity fields in SI."""
        return {"gravity": self.gravity, "density_lower": self.density_lower, "density_upper": self.density_upper,
                "density_inside": self.density_inside}

    def record(self) -> dict:
        """JSON record of the inputs, with their units (those of `capsule-solve`)."""
        from capsule_elastometry.shape_output.records import GRAVITY_PARAMETER_UNITS

        return {**self.physical_fields(), "pixel_size": self.pixel_size,
                "units": {**GRAVITY_PARAMETER_UNITS, "pixel_size": "m"}}


def meniscus_tension(contour, gravity: Gravity):
    """Sigma from the extracted contour's traced meniscus (`MeniscusTension`; a failure where none was traced)."""
    from .meniscus_tension import MeniscusTension, fit_meniscus_tension

    if getattr(contour, "meniscus", None) is None:
        return MeniscusTension(False, "no meniscus: the extractor found the interface line straight next to the "
                                      "capsule (or could not trace it)")
    return fit_meniscus_tension(contour.meniscus, gravity.pixel_size, gravity.gravity, gravity.density_lower,
                                gravity.density_upper)


def measured_record(tension, gravity: Gravity, sigma_source: str) -> dict:
    """The record entries of a stage past the contour under gravity: sigma from the meniscus alone
    (``tension``, a `MeniscusTension`), where the sigma used came from, and the inputs."""
    return {"sigma_meniscus": tension.record(), "sigma_source": sigma_source, "gravity_parameters": gravity.record()}


def estimate_bond_numbers(estimate, sigma: float, gravity: Gravity) -> dict:
    """The Bond numbers of stage 1's capsule, name -> (value, unit) as `gravity_outputs` gives them.

    Parameters
    ----------
    estimate : Estimate
        A successful stage 1 with a pixel size (its R0 in m).
    sigma : float
        The sigma it used, N/m.
    gravity : Gravity

    Returns
    -------
    dict
        ``bond_number_capillary`` (R0/L_c)^2 from R0 and sigma; ``bond_number_elastic``
        (R0/L_g)^2 from stage 1's Y_2D, None where that is only an upper bound (gamma unknown).
    """
    from capsule_elastometry.shape.parameters import ShapeParameters

    young = estimate.young_modulus
    known = young.bound is None and math.isfinite(young.value) and young.value > 0
    # without a Y_2D any stands in: (R0/L_c)^2 does not depend on it
    parameters = ShapeParameters(model="membrane", sigma=sigma, young_modulus=young.value if known else sigma,
                                 radius=estimate.rest_radius, **gravity.physical_fields())
    elastic = parameters.bond_number_elastic if known else None
    return {"bond_number_capillary": (parameters.bond_number_capillary, "1"), "bond_number_elastic": (elastic, "1")}


def weightless_warning(bond_numbers: dict) -> str:
    """The warning of stage 1 under gravity: its closed forms neglect it, at the capillary Bond number given."""
    capillary = bond_numbers["bond_number_capillary"][0]
    text = (f"the closed-form estimates neglect gravity (capillary Bond number (R0/L_c)^2 = {capillary:.2g}): they "
            "take the interface flat and the capsule up-down symmetric, which the meniscus and the capsule's weight "
            "break (its heights above and below the interface differ by that too), and use its mean height")
    if capillary > WEIGHTLESS_LIMIT:
        text += (f"; above (R0/L_c)^2 ~ {WEIGHTLESS_LIMIT:g} they may be off by the order of the Bond number, "
                 f"{capillary:.0%}")
    return text + "; --stage full fits the shape with gravity"


def outputs_record(outputs: dict) -> dict:
    """The gravity outputs of `gravity_outputs` as record entries {name: {"value", "unit"}}."""
    return {name: {"value": float(value) if value is not None and math.isfinite(value) else None, "unit": unit}
            for name, (value, unit) in outputs.items()}


def gravity_outputs(fit, sigma: float, gravity: Gravity, poisson: float, image: int = 0) -> dict:
    """The gravity outputs of the fitted capsule in SI, from one solve at the fitted values.

    Parameters
    ----------
    fit : ShapeFit
        A converged fit under gravity (sigma in N/m).
    sigma : float
        The interface tension the fit used, N/m.
    gravity : Gravity
    poisson : float
    image : int
        Which image of a joint fit (its own R0 in px; 0 for a single one).

    Returns
    -------
    dict
        name -> (value, unit) for the names of `REPORTED`; {} if the solve fails.
    """
    from capsule_elastometry.shape.parameters import ShapeParameters
    from capsule_elastometry.shape.solver import solve_shape
    from capsule_elastometry.shape_output.records import scalar_quantities

    radius = fit.value("rest_radius" if len(fit.sigmas) == 1 else f"rest_radius[{image}]") * gravity.pixel_size
    young = fit.young_modulus
    parameters = ShapeParameters(model=fit.model, sigma=sigma, surface_tension=fit.gamma, young_modulus=young,
                                 bending_modulus=fit.reduced_bending * young * radius**2 if fit.model == "shell"
                                 else 0.0, poisson=poisson, radius=radius, law=fit.law,
                                 mooney_rivlin_psi=fit.mooney_rivlin_psi, **gravity.physical_fields())
    solution = solve_shape(parameters)
    if not solution.success:
        return {}
    quantities = scalar_quantities(solution)
    return {name: quantities[name] for name in REPORTED}


def add_joint_gravity(record: dict, fit, tensions, gravity: Gravity, poisson: float, sigma_free: bool) -> None:
    """Add to a joint fit's record (`report.joint_record`) what gravity brings, per image as for a single fit.

    The inputs and sigma's source (given, or fitted with ``sigma_free``) at the top; in
    each image's entry, sigma's source, sigma from that image's meniscus alone
    (``tensions``, a `MeniscusTension` per image) and the outputs of one solve in SI at
    the shared moduli, that image's sigma and R0 (`gravity_outputs`).
    """
    source = "fitted" if sigma_free else "given"
    record.update(sigma_source=source, gravity_parameters=gravity.record())
    for image, entry in enumerate(record.get("images", [])):
        entry.update(sigma_source=source, sigma_meniscus=tensions[image].record())
        entry.update(outputs_record(gravity_outputs(fit, fit.sigmas[image], gravity, poisson, image)))
