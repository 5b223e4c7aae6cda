"""Solved shapes as plain records, text reports and files.

One table, `SCALARS`, names every scalar output of a `ShapeSolution` with its
dimension and a description; the JSON record, the HDF5 file and the printed
reports are all built from it, so a quantity added there appears everywhere
with its unit.

Units: every number is in the units of the input (any consistent system). The
unit names given here assume SI input (lengths in m, tensions in N/m, bending
modulus in N m): pressures are then in N m^-2 (Pa) and energies in N m (J).
Angles are in radians.
"""

from __future__ import annotations

from typing import Iterable

import numpy as np

from capsule_elastometry import __version__
from capsule_elastometry.io.json_format import json_ready
from capsule_elastometry.shape.models import MODELS
from capsule_elastometry.shape.parameters import DIMENSIONLESS_GROUPS
from capsule_elastometry.shape.solution import CONTOUR_DIMENSIONS, ShapeSolution, si_unit

#: dimension marker for angles (radians)
ANGLE = "rad"

#: scalar outputs: (name, dimension, description); dimension is (length power,
#: tension power) or ANGLE; "energy/stretching" is the field stretching of the
#: solution's `energy`
SCALARS = (
    ("height", (1, 0), "height h of the upper apex above the interface"),
    ("height_lower", (1, 0), "depth of the lower apex below the interface"),
    ("contact_radius", (1, 0), "contact radius r(l)"),
    ("contact_arclength", (1, 0), "rest arc length l of the contact line from the lower apex"),
    ("contact_angle", ANGLE, "contact angle theta = psi^-(l) (kinked models)"),
    ("effective_contact_angle", ANGLE, "effective contact angle theta_eff from h"),
    ("edge_curvature", (-1, 0), "edge curvature kappa_s(l) (shell)"),
    ("pressure", (-1, 1), "pressure p0 (Lagrange multiplier of the volume)"),
    ("volume", (3, 0), "enclosed volume V"),
    ("energy/stretching", (2, 1), "stretching energy"),
    ("energy/bending", (2, 1), "bending energy"),
    ("energy/surface", (2, 1), "surface energy gamma (A - A0)"),
    ("adsorption_energy", (2, 1), "adsorption energy dE_soft (from the preferred liquid)"),
    ("adsorption_energy_from_lower", (2, 1), "G - 4 pi R0^2 gamma_A (from liquid A, below)"),
    ("adsorption_energy_from_upper", (2, 1), "G - 4 pi R0^2 gamma_B (from liquid B, above)"),
    ("hard_adsorption_energy", (2, 1), "hard-sphere adsorption energy (-sigma pi R0^2 when symmetric)"),
    ("adsorption_ratio", (0, 0), "dE_soft / dE_hard"),
    ("lambda_s_range", (0, 0), "meridional stretch lambda_s (min, max)"),
    ("lambda_phi_range", (0, 0), "hoop stretch lambda_phi (min, max)"),
    ("min_tension", (0, 1), "smallest tension min(tau_s, tau_phi)"),
    ("transversality_residual", (0, 1), "(tau_s+ - gamma_B) - (tau_s- - gamma_A) at the contact line"),
)

#: the scalar outputs of gravity, in the records only of solutions with gravity
GRAVITY_SCALARS = (
    ("meniscus_depth", (1, 0), "depth h_m of the contact line below the far-field interface"),
    ("meniscus_angle", ANGLE, "meniscus slope theta at the contact line (> 0: descends to the capsule)"),
    ("bond_number_capillary", (0, 0), "(R0/L_c)^2 = (rho_A - rho_B) g R0^2 / sigma"),
    ("bond_number_elastic", (0, 0), "(R0/L_g)^2 = Delta rho g R0^2 / Y_2D"),
    ("body_force", (1, 1), "buoyancy minus weight, positive upwards"),
    ("gravitational_energy", (2, 1), "meniscus area and hydrostatic energies in G"),
)

#: solver counters: (name, description); all dimensionless
SOLVER_COUNTERS = (
    ("residual_norm", "largest residual of the shooting conditions (dimensionless)"),
    ("iterations", "Newton iterations of the last continuation step"),
    ("continuation_steps", "continuation steps from the start shape"),
    ("n_segments", "shooting segments per half contour"),
)

#: dimension of each input parameter (length power, tension power)
PARAMETER_DIMENSIONS = {
    "sigma": (0, 1), "surface_tension": (0, 1), "young_modulus": (0, 1), "bending_modulus": (2, 1),
    "poisson": (0, 0), "radius": (1, 0), "surface_tension_b": (0, 1), "mooney_rivlin_psi": (0, 0),
    "volume_ratio": (0, 0),
}
#: units of the gravity parameters, which are not powers of m and N/m
GRAVITY_PARAMETER_UNITS = {"gravity": "m s^-2", "density_lower": "kg m^-3", "density_upper": "kg m^-3",
                           "density_inside": "kg m^-3"}
#: input parameters that are names, not numbers
TEXT_PARAMETERS = ("model", "law")


def unit_name(dimension) -> str:
    """SI unit name of a dimension from `SCALARS` or `CONTOUR_DIMENSIONS` ('1' if dimensionless)."""
    return ANGLE if dimension == ANGLE else si_unit(*dimension)


def contour_units() -> dict:
    """Contour field -> unit name (psi in radians)."""
    return {name: ANGLE if name == "psi" else unit_name(dimension)
            for name, dimension in CONTOUR_DIMENSIONS.items()}


def parameter_units(gravity: bool = False) -> dict:
    """Input parameter -> unit name (with the gravity parameters if ``gravity``)."""
    units = {name: unit_name(dimension) for name, dimension in PARAMETER_DIMENSIONS.items()}
    return {**units, **GRAVITY_PARAMETER_UNITS} if gravity else units


def scalar_table(solution: ShapeSolution) -> tuple:
    """The (name, dimension, description) rows of a solution: `SCALARS`, and `GRAVITY_SCALARS` under gravity."""
    return SCALARS + GRAVITY_SCALARS if solution.parameters.has_gravity else SCALARS


def tension_scale_name(model: str) -> str:
    """Which input is the tension unit T of the dimensionless problem."""
    return MODELS[model].tension_scale_name


def dimensionless_groups(parameters) -> dict:
    """sigma/T, gamma/T and E_B/(T R0^2) under the keys of `DIMENSIONLESS_GROUPS`."""
    reduced = parameters.dimensionless()
    return {key: getattr(reduced, field) for key, (_, field) in DIMENSIONLESS_GROUPS.items()}


def scalar_quantities(solution: ShapeSolution) -> dict:
    """Flat name -> (value, unit) of every scalar output, solver counters included.

    Names are those of `scalar_table`, ``dimensionless/<key>`` and ``solver/<name>``.
    Values are as the solution holds them: NaN after a failure, None for a
    quantity the model does not have (contact angle of a shell, edge curvature
    of a kinked model), a (min, max) pair for the stretch ranges.
    """
    quantities = {}
    for name, dimension, _ in scalar_table(solution):
        value = solution
        for part in name.split("/"):
            value = getattr(value, part)
        quantities[name] = (value, unit_name(dimension))
    for key, value in dimensionless_groups(solution.parameters).items():
        quantities[f"dimensionless/{key}"] = (value, "1")
    for name, _ in SOLVER_COUNTERS:
        quantities[f"solver/{name}"] = (getattr(solution, name), "1")
    return quantities


def solution_record(solution: ShapeSolution) -> dict:
    """JSON-ready description of one solution (plain floats; NaN and absent -> None).

    Keys: model, parameters, converged, message, warnings, the scalars of
    `scalar_table` (energy as an object with stretching, bending, surface),
    dimensionless (sigma/T, gamma/T, E_B/(T R0^2) and which input is T),
    solver (counters), software_version and units (the unit of every number,
    with the same nesting). The contour is not included (see `hdf5_io`).
    """
    parameters = solution.parameters
    quantities = scalar_quantities(solution)
    record = {
        "model": parameters.model,
        "parameters": parameters.as_dict(),
        "converged": bool(solution.success),
        "message": str(solution.message),
        "warnings": list(solution.warnings),
        **_nest({name: value for name, (value, _) in quantities.items()}),
        "software_version": __version__,
        "units": {"parameters": parameter_units(parameters.has_gravity),
                  **_nest({name: unit for name, (_, unit) in quantities.items()})},
    }
    record["dimensionless"] = {"tension_scale": tension_scale_name(parameters.model), **record["dimensionless"]}
    return json_ready(record)






def format_summary(solution: ShapeSolution) -> str:
    """Readable report of one solution: parameters, dimensionless groups, verdict, scalars, warnings."""
    parameters = solution.parameters
    units = parameter_units(parameters.has_gravity)
    lines = [f"capsule-elastometry {__version__}: model {parameters.model}", "Parameters"]
    for name, value in parameters.as_dict().items():
        if name != "model":
            lines.append(f"  {name:<18} {_number(value):>14}  {units.get(name, '')}".rstrip())
    lines.append(f"Dimensionless groups (T = {tension_scale_name(parameters.model)})")
    for key, value in dimensionless_groups(parameters).items():
        lines.append(f"  {DIMENSIONLESS_GROUPS[key][0]:<14} {_number(value):>14}")
    lines.append(_verdict(solution))
    if solution.success:
        lines.append("Results")
        quantities = scalar_quantities(solution)
        for name, _, description in scalar_table(solution):
            value, unit = quantities[name]
            if value is not None:
                lines.append(f"  {name.replace('/', ' '):<24} {_number(value):>28}  {unit:<7} {description}")
    if solution.warnings:
        lines.append("Warnings")
        lines.extend(f"  - {warning}" for warning in solution.warnings)
    return "\n".join(lines)


def format_table(solutions: Iterable[ShapeSolution]) -> str:
    """One row per solution of a sweep, then the failures and warnings by sigma."""
    solutions = list(solutions)
    if not solutions:
        return "(no solutions)"
    model = solutions[0].parameters.model
    angle = "edge_curvature" if model == "shell" else "contact_angle"
    columns = ["height", "contact_radius", angle, "pressure", "adsorption_energy", "adsorption_ratio"]
    if solutions[0].parameters.has_gravity:
        columns += ["meniscus_depth", "meniscus_angle"]
    units = {name: unit_name(dimension) for name, dimension, _ in SCALARS + GRAVITY_SCALARS}
    header = [f"sigma [{parameter_units()['sigma']}]", "converged"] + [f"{name} [{units[name]}]" for name in columns]
    rows = [[_number(s.parameters.sigma), "yes" if s.success else "NO"]
            + [_number(getattr(s, name)) if s.success else "-" for name in columns] for s in solutions]
    widths = [max(len(row[i]) for row in [header] + rows) for i in range(len(header))]
    lines = ["  ".join(cell.rjust(width) for cell, width in zip(row, widths)) for row in [header] + rows]
    for solution in solutions:
        label = f"sigma = {_number(solution.parameters.sigma)}"
        if not solution.success:
            lines.append(f"{label}: did not converge: {solution.message}")
        lines.extend(f"{label}: warning: {warning}" for warning in solution.warnings)
    return "\n".join(lines)


def _verdict(solution: ShapeSolution) -> str:
    counters = (f"residual {solution.residual_norm:.3g}, {solution.iterations} Newton iterations, "
                f"{solution.continuation_steps} continuation steps, {solution.n_segments} segments")
    if solution.success:
        return f"Converged ({counters})"
    return f"DID NOT CONVERGE: {solution.message}\n  ({counters}); no results"


def _number(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    if isinstance(value, tuple):
        return "(" + ", ".join(_number(v) for v in value) + ")"
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return str(value)
    return f"{float(value):.10g}"


def _nest(flat: dict) -> dict:
    """{'a/b': 1} -> {'a': {'b': 1}}, keeping the order of first appearance."""
    nested = {}
    for name, value in flat.items():
        *groups, leaf = name.split("/")
        target = nested
        for group in groups:
            target = target.setdefault(group, {})
        target[leaf] = value
    return nested
