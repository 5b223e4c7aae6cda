"""Plain records (the JSON keys of `capsule-fit --stage full`) and the terminal summaries of `capsule-fit`.

Units: tensions in N/m (the unit of the given sigma). Lengths in px, or in m
with a pixel size; E_B then in N m, and without one as the dimensionless
E_B / (Y_2D R0^2). Standard errors of derived values (E_B in N m, thickness H,
Y_3D = Y_2D / H, the Foppl-von Karman number Y_2D R0^2 / E_B) are propagated
through the fit's full covariance, so the correlation of Y_2D, E_B and R0 counts;
their systematic errors likewise through the fit's systematic covariance (the
extractor's error modes, `fitting.systematic`, move the parameters together).
Every value record carries ``stderr``, ``systematic`` and ``total_stderr`` (the
two in quadrature); the terminal prints all three.
A fit that did not converge has null values: its numbers are never reported.
The summaries print "n/a" for a quantity that does not apply (E_B of a membrane)
and "-" for a number the record lacks (a residual RMS or condition number that
could not be computed, as with a rank-deficient Jacobian, or a NaN made null by JSON).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from capsule_elastometry.shape.parameters import DIMENSIONLESS_GROUPS

from . import systematic_calibration
from .shape_fit import EDGE_BIAS, LABELS

__all__ = ["FitContext", "fit_record", "joint_record", "format_fit", "format_summary", "format_batch_row",
           "format_estimate", "format_contour"]

TENSION_UNIT = "N/m"
BENDING_UNIT = "N m"
REDUCED_BENDING_UNIT = "E_B/(Y_2D R0^2)"
#: the method note of a bending modulus in N m that a fit without a pixel size cannot give
NEEDS_PIXEL_SIZE = "needs --pixel-size (see reduced_bending)"
_GEOMETRY = ("axis_x", "interface_y", "rest_radius")


@dataclass(frozen=True)
class FitContext:
    """What the record needs besides the fit: units, fixed values and how the model was chosen.

    Attributes
    ----------
    pixel_size : float or None
        m per px.
    poisson : float
    rim_resolved : bool
        Whether the extracted rim curvature is resolved (edge radius >= ~2 px).
    bending_bound : (float, float or None) or None
        Stage-1 upper bound of E_B when the rim is not resolved: E_B/(Y_2D R0^2),
        and E_B in N m (None without a pixel size).
    notes : tuple of str
        Warnings from the pipeline (model choice, extraction) put before the fit's own.
    """

    pixel_size: float | None = None
    poisson: float = 0.5
    rim_resolved: bool = True
    bending_bound: tuple | None = None
    notes: tuple = ()

    @property
    def length_unit(self) -> str:
        return "px" if self.pixel_size is None else "m"

    @property
    def scale(self) -> float:
        return 1.0 if self.pixel_size is None else float(self.pixel_size)


def _finite(value):
    return float(value) if value is not None and math.isfinite(float(value)) else None


def _quantity(value, stderr, unit, fitted, systematic=None, **extra):
    """A value record: ``total_stderr`` is stderr and the extractor's systematic error in quadrature."""
    stderr, systematic = _finite(stderr), _finite(systematic)
    total = None if stderr is None or systematic is None else math.hypot(stderr, systematic)
    return {"value": _finite(value), "stderr": stderr, "systematic": systematic, "total_stderr": total,
            "unit": unit, "fitted": bool(fitted), **extra}


def _fitted(fit, name, unit):
    """The record of a fitted parameter: value, standard error and systematic error from the fit."""
    return _quantity(fit.value(name), fit.error(name), unit, True, systematic=fit.systematic_error(name))


def _propagate(function, values, covariances):
    """(f(values), its standard error under each covariance) by central differences of f."""
    centre = function(values)
    gradient = np.zeros(values.size)
    for index in range(values.size):
        step = 1e-6 * max(abs(values[index]), 1e-12)
        up, down = values.copy(), values.copy()
        up[index] += step
        down[index] -= step
        gradient[index] = (function(up) - function(down)) / (2 * step)
    variances = [float(gradient @ covariance @ gradient) for covariance in covariances]
    return centre, *(math.sqrt(v) if v >= 0 else math.nan for v in variances)


class _Parameters:
    """Named view of a fit's values and covariances (statistical, systematic), extended by the fixed moduli."""

    def __init__(self, fit, image):
        suffix = "" if len(fit.sigmas) == 1 else f"[{image}]"
        names = list(fit.names)
        self.values = np.array(fit.values, dtype=float)
        self.covariances = [np.array(fit.covariance, dtype=float), np.array(fit.systematic_covariance, dtype=float)]
        self.index = {name: names.index(name) for name in names if not name.endswith("]")}
        for name in _GEOMETRY:
            self.index[name] = names.index(name + suffix)
        for name, fixed in (("reduced_bending", fit.reduced_bending), ("surface_tension", fit.gamma)):
            if name not in self.index:
                self._append_fixed(name, fixed)

    def _append_fixed(self, name, value):
        self.index[name] = self.values.size
        self.values = np.append(self.values, value)
        for which, covariance in enumerate(self.covariances):
            grown = np.zeros((self.values.size,) * 2)
            grown[:-1, :-1] = covariance
            self.covariances[which] = grown

    def derived(self, function):
        """(value, stderr, systematic error) of ``function(get)`` where get(name) reads a parameter."""
        return _propagate(lambda v: function(lambda name: v[self.index[name]]), self.values, self.covariances)


def _moduli(fit, parameters, context):
    """young_modulus, reduced_bending, bending_modulus, surface_tension and the derived values as records.

    ``bending_modulus`` is E_B in N m, which needs the pixel size; without one its
    value is null and ``reduced_bending`` (E_B / (Y_2D R0^2)) carries the result.
    """
    scale, metric = context.scale, context.pixel_size is not None
    radius = (lambda get: get("rest_radius") * scale)
    record = {"young_modulus": _fitted(fit, "young_modulus", TENSION_UNIT),
              "surface_tension": (_fitted(fit, "surface_tension", TENSION_UNIT) if fit.fitted("surface_tension") else
                                  _quantity(fit.gamma, None, TENSION_UNIT, False, method="given"))}
    if fit.fitted("interface_tension"):  # sigma fitted too (under gravity, with the meniscus)
        record["interface_tension"] = _fitted(fit, "interface_tension", TENSION_UNIT)
    derived = {"thickness": None, "young_modulus_3d": None, "foppl_von_karman_number": None}
    if fit.model == "membrane":
        record.update(_membrane_bending(context.bending_bound))
        return record, derived
    free = fit.fitted("reduced_bending")
    reduced = (_fitted(fit, "reduced_bending", REDUCED_BENDING_UNIT) if free
               else _quantity(fit.reduced_bending, None, REDUCED_BENDING_UNIT, False))
    unresolved = not context.rim_resolved or fit.bending_at_floor
    record["reduced_bending"] = dict(reduced, **_bending_extra(reduced, free, unresolved))
    if metric:
        value, stderr, systematic = parameters.derived(
            lambda get: get("reduced_bending") * get("young_modulus") * radius(get) ** 2)
        bending = _quantity(value, stderr, BENDING_UNIT, free, systematic=systematic)
        record["bending_modulus"] = dict(bending, **_bending_extra(bending, free, unresolved))
    else:
        record["bending_modulus"] = _quantity(None, None, BENDING_UNIT, free, method=NEEDS_PIXEL_SIZE)
    factor = 12.0 * (1.0 - context.poisson**2)
    thickness = (lambda get: radius(get) * math.sqrt(factor * get("reduced_bending")))
    derived["thickness"] = _derived(parameters, thickness, context.length_unit, "eq. eb")
    if metric:
        derived["young_modulus_3d"] = _derived(parameters, lambda get: get("young_modulus") / thickness(get), "Pa",
                                               "Y_2D / H")
    derived["foppl_von_karman_number"] = _derived(parameters, lambda get: 1.0 / get("reduced_bending"), "",
                                                  "Y_2D R0^2 / E_B")
    return record, derived


def _derived(parameters, function, unit, method):
    """The record of a derived value, its standard and systematic errors propagated from the fit's."""
    value, stderr, systematic = parameters.derived(function)
    return _quantity(value, stderr, unit, False, systematic=systematic, method=method)


def _bending_extra(bending, free, unresolved) -> dict:
    """How E_B was obtained: given (a thickness), or an upper bound (value + 2 total errors) where the rim is not
    resolved (``unresolved``: in the extraction, or the fit ended on its E_B floor)."""
    if unresolved:
        error = bending["total_stderr"] if bending["total_stderr"] is not None else bending["stderr"]
        return {"bound": "upper", "upper_bound": _finite(bending["value"] + 2 * (error or 0))}
    return {} if free else {"method": "given thickness"}


def _membrane_bending(bound) -> dict:
    """E_B of a membrane fit: 0 by the model, or the stage-1 upper bound where the rim was not resolved."""
    reduced, physical = bound if bound is not None else (None, None)
    method = "membrane model (E_B = 0)" if bound is None else "rim curvature not resolved: upper bound from stage 1"
    flag = "upper" if bound is not None else None
    physical_method = method if bound is None or physical is not None else NEEDS_PIXEL_SIZE
    return {"reduced_bending": _quantity(reduced, None, REDUCED_BENDING_UNIT, False, bound=flag, method=method),
            "bending_modulus": _quantity(physical, None, BENDING_UNIT, False, bound=flag if physical else None,
                                         method=physical_method)}


def _shape(fit, parameters, image, context):
    """Fitted geometry of image ``image`` (model values) in the length unit."""
    scale = context.scale
    solution = fit.solutions[image]
    radius_px = parameters.values[parameters.index["rest_radius"]]
    kappa = solution.edge_curvature
    residuals = fit.residuals[image]
    index = parameters.index["rest_radius"]
    return {"rest_radius": _quantity(radius_px * scale, fit.stderr[index] * scale, context.length_unit, True,
                                     systematic=fit.systematic[index] * scale),
            "height": _finite(solution.height * radius_px * scale),
            "contact_radius": _finite(solution.contact_radius * radius_px * scale),
            "edge_curvature": None if kappa is None else _finite(kappa / (radius_px * scale)),
            "axis_x": _finite(parameters.values[parameters.index["axis_x"]] * scale),
            "interface_y": _finite(parameters.values[parameters.index["interface_y"]] * scale),
            "residual_rms_px": _finite(np.sqrt(np.mean(residuals**2)))}


def _law(fit) -> dict:
    """The stretching law of the fit (with psi where the law has one as a parameter)."""
    record = {"law": fit.law}
    if fit.law == "mooney-rivlin":
        record["mooney_rivlin_psi"] = fit.mooney_rivlin_psi
    return record


def _empty(model, stage, message, warnings, units):
    nothing = {"value": None, "stderr": None, "systematic": None, "total_stderr": None, "unit": None,
               "fitted": False}
    return {"kind": "image", "stage": stage, "model": model, "converged": False, "message": message,
            "warnings": list(warnings), "units": units,
            "young_modulus": dict(nothing, unit=TENSION_UNIT), "reduced_bending": dict(nothing),
            "bending_modulus": dict(nothing, unit=BENDING_UNIT),
            "surface_tension": dict(nothing, unit=TENSION_UNIT), "rest_radius": None, "height": None,
            "contact_radius": None, "edge_curvature": None, "residual_rms_px": None}


def _fit_details(fit):
    moduli = [name for name in fit.names if name in ("young_modulus", "reduced_bending", "surface_tension")]
    count = len(moduli)
    shifts = {name: _finite(fit.edge_bias_shift[i] / fit.values[i]) for i, name in enumerate(moduli)}
    return {"parameters": list(fit.names), "parameter_units": list(fit.units),
            "edge_bias_px": EDGE_BIAS, "edge_bias_relative_shift": shifts,
            "systematic_modes_px": list(fit.systematic_modes),
            "systematic_calibration": {"date": systematic_calibration.CALIBRATED,
                                       "extractor_commit": systematic_calibration.EXTRACTOR_COMMIT},
            "correlation": [[_finite(c) for c in row] for row in fit.correlation[:count, :count]],
            "correlation_names": moduli, "rank": fit.rank, "condition_number": _finite(fit.condition_number),
            "iterations": fit.iterations, "jacobian_evaluations": fit.jacobian_evaluations,
            "minimum_check": fit.minimum_check}


def fit_record(fit, context: FitContext, image: int = 0) -> dict:
    """The JSON record of one image from a shape fit.

    Parameters
    ----------
    fit : ShapeFit
    context : FitContext
    image : int
        Which image of a joint fit (0 for a single one).

    Returns
    -------
    dict
        Keys young_modulus, reduced_bending (E_B / (Y_2D R0^2)), bending_modulus
        (N m; null without a pixel size), surface_tension (each value, stderr,
        systematic (the extractor's systematic error, `fitting.systematic`),
        total_stderr (the two in quadrature), unit, fitted), rest_radius,
        height, contact_radius, edge_curvature, residual_rms_px, converged,
        message, warnings, model, stage, derived (with the same errors), fit
        (parameters, correlation of the moduli, rank, condition number,
        iterations, the systematic modes' amplitudes and calibration) and units.
    """
    warnings = list(context.notes) + list(fit.warnings)
    if not fit.success:
        return dict(_empty(fit.model, "full", fit.message, warnings, context.length_unit), **_law(fit))
    # the fitted shape's own validity warnings (large strains, compressive tensions)
    warnings += [f"fitted shape: {w}" for w in dict.fromkeys(w for s in fit.solutions for w in s.warnings)]
    parameters = _Parameters(fit, image)
    moduli, derived = _moduli(fit, parameters, context)
    young = fit.young_modulus
    # in units of T = Y_2D, under the keys that `capsule-solve` uses too
    reduced = {"sigma": fit.sigmas[image] / young, "gamma": fit.gamma / young, "reduced_bending": fit.reduced_bending}
    groups = {key: reduced[field] for key, (_, field) in DIMENSIONLESS_GROUPS.items()}
    record = {"kind": "image", "stage": "full", "model": fit.model, **_law(fit), "converged": True,
              "message": fit.message, "warnings": warnings, "units": context.length_unit, "sigma": fit.sigmas[image],
              **moduli,
              **_shape(fit, parameters, image, context), "derived": derived, "dimensionless": groups,
              "fit": _fit_details(fit)}
    if len(fit.sigmas) == 1:
        record["residual_rms_px"] = _finite(fit.residual_rms_px)
    return record


def joint_record(fit, context: FitContext, sources) -> dict:
    """The JSON record of a joint fit: shared moduli, and per image its sigma, R0 and residual RMS."""
    record = fit_record(fit, context, 0)
    record["kind"] = "joint"
    record["stage"] = "joint"
    record["sources"] = list(sources)
    if not fit.success:
        return record
    record["residual_rms_px"] = _finite(fit.residual_rms_px)
    record["images"] = []
    for image, source in enumerate(sources):
        shape = _shape(fit, _Parameters(fit, image), image, context)
        record["images"].append({"source": source, "sigma": fit.sigmas[image], **_image_tension(fit, image),
                                 **shape})
    for key in ("rest_radius", "height", "contact_radius", "edge_curvature", "axis_x", "interface_y"):
        record.pop(key, None)
    record["rest_radius"] = record["images"][0]["rest_radius"]
    record["height"] = record["contact_radius"] = record["edge_curvature"] = None
    return record


def _image_tension(fit, image) -> dict:
    """An image's fitted sigma in a joint fit with sigma free (under gravity), as `interface_tension`; {} if given."""
    name = f"interface_tension[{image}]"
    return {"interface_tension": _fitted(fit, name, TENSION_UNIT)} if fit.fitted(name) else {}


def _number(quantity):
    if quantity is None or quantity.get("value") is None:
        return "n/a"
    text = f"{quantity['value']:.5g}"
    if quantity.get("stderr") is not None:
        text += f" +- {quantity['stderr']:.2g}"
    if quantity.get("total_stderr") is not None:
        text += f" (systematic {quantity['systematic']:.2g}, total +- {quantity['total_stderr']:.2g})"
    if quantity.get("unit"):
        text += f" {quantity['unit']}"
    if quantity.get("bound") == "upper":
        text += " (upper bound)"
    if quantity.get("method") == "given":
        text += " (given)"
    return text


def _formatted(value, spec, unit=""):
    """``value`` in the format ``spec``, then its unit; "-" if the value is missing (None)."""
    return "-" if value is None else f"{value:{spec}} {unit}".rstrip()


def _moduli_rows(record):
    """(label, quantity) of Y_2D, E_B and gamma: E_B in N m where known, else in units of Y_2D R0^2."""
    bending = record.get("bending_modulus") or {}
    physical = bending.get("value") is not None or record.get("reduced_bending") is None
    return (("Y_2D", record.get("young_modulus")), ("E_B", bending if physical else record.get("reduced_bending")),
            ("gamma", record.get("surface_tension")))


def format_fit(record) -> str:
    """Readable terminal table of a full-fit (or joint) record: values +- errors with units, and warnings.

    Parameters
    ----------
    record : dict
        From `fit_record` or `joint_record` (or read back from JSON, where NaN is null).

    Returns
    -------
    str
        The model and source, the moduli and derived values (value +- standard
        error, then the systematic and the total error), dimensionless groups,
        geometry, the systematic edge-bias shifts, the residual RMS and the
        warnings; for a fit that did not converge only its message and warnings.
    """
    title = record.get("source") or ", ".join(record.get("sources", []))
    law = record.get("law", "hooke")
    material = record["model"] + ("" if law == "hooke" else f", {law}")
    head = f"{'joint fit' if record['kind'] == 'joint' else 'shape fit'} ({material}): {title}"
    warnings = [f"  warning: {warning}" for warning in record["warnings"]]
    if not record["converged"]:
        return "\n".join([head, f"  did not converge: {record['message']}", *warnings])
    return "\n".join([head, *_value_lines(record), *_gravity_lines(record), *_quality_lines(record),
                      *_comparison_lines(record), *warnings])


def _value_lines(record):
    """Lines of the moduli, the derived values, the dimensionless groups and the geometry."""
    lines = []
    for label, quantity in _moduli_rows(record):
        lines.append(f"  {label:<24s} {_number(quantity)}")
    for label, key in (("thickness H", "thickness"), ("Y_3D", "young_modulus_3d"),
                       ("FvK number", "foppl_von_karman_number")):
        if record["derived"].get(key) is not None:
            lines.append(f"  {label:<24s} {_number(record['derived'][key])}")
    groups = {key: _formatted(value, ".4g") for key, value in record["dimensionless"].items()}
    lines.append(f"  {'sigma/Y_2D, gamma/Y_2D':<24s} {groups['reduced_sigma']}, {groups['reduced_surface_tension']}"
                 + (f"; E_B/(Y_2D R0^2) {groups['reduced_bending']}" if record["model"] == "shell" else ""))
    lines.append(f"  {'rest radius R0':<24s} {_number(record['rest_radius'])}")
    units = record["units"]
    for label, key, unit in (("height", "height", units), ("contact radius", "contact_radius", units),
                             ("edge curvature", "edge_curvature", f"1/{units}")):
        if record.get(key) is not None:
            lines.append(f"  {label:<24s} {record[key]:.5g} {unit}")
    return lines


def _gravity_lines(record, width=24):
    """Lines of a fit (or stage 1) under gravity: sigma used and from the meniscus, and the meniscus' outputs
    (none without); the labels ``width`` wide."""
    if "sigma_meniscus" not in record:
        return []
    meniscus = record["sigma_meniscus"]
    found = (f"{_number(meniscus)} ({meniscus['points']} traced points)" if meniscus["success"]
             else f"n/a ({meniscus['message']})")
    used = (f"{_number(record['interface_tension'])} (fitted with the meniscus)" if "interface_tension" in record
            else f"{record['sigma']:.5g} N/m ({record['sigma_source']})")
    lines = [f"  {'sigma':<{width}s} {used}", f"  {'sigma from the meniscus':<{width}s} {found} (the meniscus alone)"]
    for label, key in (("meniscus depth", "meniscus_depth"), ("meniscus angle", "meniscus_angle"),
                       ("Bond number (R0/L_c)^2", "bond_number_capillary"),
                       ("Bond number (R0/L_g)^2", "bond_number_elastic"), ("body force", "body_force")):
        if key in record:
            lines.append(f"  {label:<{width}s} {_number(record[key])}")
    return lines


def _image_gravity(image):
    """What gravity adds to an image's line of a joint fit: sigma from its meniscus, its depth ('' without)."""
    if "sigma_meniscus" not in image:
        return ""
    meniscus = image["sigma_meniscus"]
    found = _number(meniscus) if meniscus["success"] else f"n/a ({meniscus['message']})"
    return f", sigma from the meniscus {found}, meniscus depth {_number(image.get('meniscus_depth'))}"


def _image_sigma(image):
    """An image's sigma in its line of a joint fit: the given one, or the fitted one with its errors."""
    if "interface_tension" in image:
        return f"{_number(image['interface_tension'])} (fitted with the meniscus)"
    return f"{image['sigma']:.4g} N/m"


def _quality_lines(record):
    """Lines of each image of a joint fit, the edge-bias shifts and the residual RMS."""
    lines = [f"  {image['source']}: sigma {_image_sigma(image)}, R0 {_number(image['rest_radius'])}, "
             f"residual RMS {_formatted(image['residual_rms_px'], '.3f', 'px')}{_image_gravity(image)}"
             for image in record.get("images", [])]
    fit = record["fit"]
    lines.append(f"  {'edge bias ' + str(fit['edge_bias_px']) + ' px moves':<24s} "
                 + ", ".join(f"{LABELS[k]} {abs(v):.2%}" for k, v in fit["edge_bias_relative_shift"].items()
                             if v is not None)
                 + " (a smooth bias pattern, not in the errors)")
    lines.append(f"  {'residual RMS':<24s} {_formatted(record['residual_rms_px'], '.3f', 'px')} "
                 f"({fit['iterations']} evaluations, condition number {_formatted(fit['condition_number'], '.3g')})")
    if fit.get("contact_rounding_px"):
        lines.append(f"  {'contact points':<24s} extracted again, their corner rounded as the fitted shell's "
                     f"(apex radius {fit['contact_rounding_px']:.3g} px)")
    return lines


def _comparison_lines(record):
    """Lines of a `--law compare` run: each law's residual RMS, moduli and outline distance, then the verdict."""
    comparison = record.get("law_comparison")
    if not comparison:
        return []
    lines = ["  laws compared (residual RMS; Y_2D; outline distance from the preferred law's, max):"]
    for name, entry in comparison["laws"].items():
        if "not_fitted" in entry:
            lines.append(f"    {name:<14s} not fitted: {entry['not_fitted']}")
        elif not entry["converged"]:
            lines.append(f"    {name:<14s} did not converge: {entry['message']}")
        else:
            young = entry["young_modulus"]
            error = f" +- {young['stderr']:.2g}" if young["stderr"] is not None else ""
            lines.append(f"    {name:<14s} {_formatted(entry['residual_rms_px'], '.4f', 'px')}; "
                         f"Y_2D {young['value']:.5g}{error} N/m; "
                         f"{_formatted(entry['outline_difference_px']['max'], '.3g', 'px')}")
    lines.append(f"  {comparison['verdict']}")
    return lines


def format_summary(results, joint_result, stage) -> str:
    """The terminal summary of a `capsule-fit` run.

    Parameters
    ----------
    results : list of TaskResult
        One per image: ``path``, ``status`` ("ok", "failed" or "not_converged"),
        ``message`` and ``record``.
    joint_result : TaskResult or None
        The joint fit of the images, if one was run.
    stage : {"contour", "estimate", "full"}

    Returns
    -------
    str
        For a single image its table (`format_fit`, `format_estimate` or
        `format_contour`; empty if the image failed); for several, one row per
        image (`format_batch_row`), the joint fit's table and a count.
    """
    if len(results) == 1 and joint_result is None:
        return _single_summary(results[0], stage)
    lines = [format_batch_row(result) for result in results]
    if joint_result is not None:
        lines.append(format_fit(joint_result.record) if joint_result.record.get("model")
                     else f"joint fit: {joint_result.message}")
    failed = sum(result.status != "ok" for result in results)
    lines.append(f"{len(results) - failed} of {len(results)} images done" + (f", {failed} failed" if failed else ""))
    return "\n".join(lines)


def _single_summary(result, stage):
    """The table of one image for its stage, and the plot it wrote; empty if the image failed."""
    if result.status == "failed":
        return ""
    record = result.record
    text = {"full": format_fit, "estimate": format_estimate, "contour": format_contour}[stage](record)
    if record.get("plot"):
        text += f"\nwrote plot: {record['plot']}"
    return text


def input_label(result) -> str:
    """How a result names its input: the path, with the frame index for a frame of a video."""
    frame = result.record.get("frame")
    return result.path if frame is None else f"{result.path} frame {frame}"


def format_batch_row(result) -> str:
    """One line of a batch summary: the image and its moduli +- errors and residual RMS, or why it failed.

    Parameters
    ----------
    result : TaskResult
        ``path``, ``status``, ``message`` and ``record`` of one image.

    Returns
    -------
    str
        ``PATH: Y_2D V +- SE (total T), E_B ..., gamma ..., RMS ... px`` (T the
        standard and systematic errors in quadrature; ``E_B <= ...`` for an upper bound), ``PATH: R0 ...`` at the contour stage, or
        ``PATH: failed: ...`` / ``PATH: did not converge: ...``.
    """
    name = input_label(result)
    if result.status == "failed":
        return f"{name}: failed: {result.message}"
    record = result.record
    if result.status == "not_converged":
        return f"{name}: did not converge: {result.message}"
    if record.get("stage") == "contour":
        return f"{name}: R0 {_formatted(record['rest_radius'], '.6g', record['units'])}"
    parts = []
    for label, quantity in _moduli_rows(record):
        quantity = quantity or {}
        if quantity.get("value") is not None:
            error = f" +- {quantity['stderr']:.2g}" if quantity.get("stderr") is not None else ""
            if quantity.get("total_stderr") is not None:
                error += f" (total {quantity['total_stderr']:.2g})"
            relation = " <= " if quantity.get("bound") == "upper" else " "
            parts.append(f"{label}{relation}{quantity['value']:.5g}{error}")
    rms = record.get("residual_rms_px")
    law = record.get("law", "hooke")
    preferred = " (preferred of the laws compared)" if record.get("law_comparison") else ""
    law_note = f", law {law}{preferred}" if law != "hooke" or preferred else ""
    return f"{name}: " + ", ".join(parts) + (f", RMS {rms:.3f} px" if rms is not None else "") + law_note


def format_estimate(record) -> str:
    """Terminal table of a `capsule-fit --stage estimate` record.

    Parameters
    ----------
    record : dict
        The closed-form estimates (stage 1) of one image.

    Returns
    -------
    str
        Each modulus with its unit and method ("n/a" where it does not apply),
        the geometry, under gravity the sigma used, sigma from the meniscus and the
        Bond numbers, and the warnings.
    """
    units = record["units"]
    lines = [f"closed-form estimates (stage 1), lengths in {units}"]
    metric = record.get("bending_modulus") is not None
    bending_rows = ([("E_B", "bending_modulus"), ("E_B (paper prefactor)", "bending_modulus_paper")] if metric else
                    [("E_B", "reduced_bending"), ("E_B (paper prefactor)", "reduced_bending_paper")])
    rows = [("Y_2D", "young_modulus"), ("Y_2D (cap theory)", "young_modulus_cap_theory"), *bending_rows,
            ("gamma", "surface_tension"), ("rim tension", "rim_tension"), ("thickness H", "thickness")]
    for label, key in rows:
        quantity = record[key]
        if quantity is None or quantity["value"] is None:
            lines.append(f"  {label:<22s} n/a")
            continue
        bound = " (upper bound)" if quantity.get("bound") == "upper" else ""
        lines.append(f"  {label:<22s} {quantity['value']:.6g} {quantity['unit']}{bound}   [{quantity['method']}]")
    for label, key, unit in (("rest radius R0", "rest_radius", units), ("height h", "height", units),
                             ("h/R0", "reduced_height", ""), ("contact radius", "contact_radius", units),
                             ("edge curvature", "edge_curvature", f"1/{units}")):
        value = record[key]
        lines.append(f"  {label:<22s} {'n/a' if value is None else f'{value:.6g}'} {unit}")
    lines += _gravity_lines(record, width=22)
    lines += [f"  warning: {warning}" for warning in record["warnings"]]
    return "\n".join(lines)


def format_contour(record) -> str:
    """Terminal table of a `capsule-fit --stage contour` record.

    Parameters
    ----------
    record : dict
        The extracted outline's geometry of one image.

    Returns
    -------
    str
        Source and appearance, each length with its unit ("n/a" where it does
        not apply), and the warnings.
    """
    units = record["units"]
    lines = [f"capsule contour ({record['source']}, {record.get('appearance') or 'contour'}), lengths in {units}"]
    rows = [("rest radius R0", "rest_radius", units), ("height above interface", "height_upper", units),
            ("height below interface", "height_lower", units), ("contact radius", "contact_radius", units),
            ("edge curvature", "edge_curvature", f"1/{units}"), ("interface tilt", "interface_tilt", "rad"),
            ("axis x", "axis_x", units), ("interface y at axis", "interface_y", units),
            ("asymmetry (RMS)", "asymmetry", units)]
    # a traced meniscus (an interface that curves near the capsule), and sigma from it under gravity
    rows += [(label, key, units) for label, key in (("meniscus depth", "meniscus_depth"),
                                                    ("meniscus contact radius", "meniscus_contact_radius"))
             if key in record]
    for label, key, unit in rows:
        value = record[key]
        lines.append(f"  {label:<24s} {'n/a' if value is None else f'{value:.6g}'} {unit}")
    if "sigma_meniscus" in record:
        meniscus = record["sigma_meniscus"]
        found = _number(meniscus) if meniscus["success"] else f"n/a ({meniscus['message']})"
        lines.append(f"  {'sigma from the meniscus':<24s} {found}")
    lines += [f"  warning: {warning}" for warning in record["warnings"]]
    return "\n".join(lines)
