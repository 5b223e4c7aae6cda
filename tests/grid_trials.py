"""The grid of issue 11 over the paper's parameter space, shared by benchmarks/fit_grid.py and
tests/test_fit_grid.py.

A fixed Latin-hypercube design (`design`) of shells (2/3 of the points) and membranes
over sigma/Y_2D in [0.05, 2], gamma/Y_2D in {0} and [0.01, 10], E_B/(Y_2D R0^2) in
[1e-4, 0.1] (shells), R0 in [60, 300] px and camera read noise in [1, 8] grey levels,
with three edge profiles (dark, exponential rim, uniform band; each with shells and
membranes) and Gaussian blurs of 0.8-1.8 px. Every image comes from the independent
microscope model (`independent.microscope`), not from the renderer the extractor was
designed with; the truth is the solver's outline. Where the extractor finds no
interface line it is given the true line's height (`--interface-y`, as a user would):
the grid measures the fit, not the line search.

`run_point` fits one point with gamma given and with gamma free (`fit_point`): per
fit whether it converged (or why not), the relative error of Y_2D, E_B and gamma, the
error in units of the fit's own standard error, the Cramer-Rao bound at that point
(`shape_fit.cramer_rao_covariance`, relative) and the time.
"""

from __future__ import annotations

import math
import time

import numpy as np

from independent.microscope import microscope_image

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.fitting.shape_fit import UNDETERMINED, cramer_rao_covariance, fit_shape
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_shape

EDGES = ({"kind": "dark"}, {"kind": "rim", "width": 3.0}, {"kind": "band", "width": 2.0})
#: accuracy targets of issue 11 with gamma given: relative error of Y_2D and of E_B
TARGETS = {"young_modulus": 0.005, "reduced_bending": 0.03}
#: the moduli whose errors are recorded
MODULI = ("young_modulus", "reduced_bending", "surface_tension")


def design(count, seed=2026):
    """The grid: one dict of truth and image settings per point (Latin hypercube, fixed seed)."""
    rng = np.random.default_rng(seed)
    unit = (rng.permuted(np.tile(np.arange(count), (5, 1)), axis=1).T + rng.random((count, 5))) / count
    points = []
    for index, (a, b, c, d, e) in enumerate(unit):
        shell = index % 3 != 2
        gamma = 0.0 if index % 4 == 0 else 10 ** (-2 + 3 * b)
        points.append({"index": index, "model": "shell" if shell else "membrane",
                       "sigma": 10 ** (math.log10(0.05) + a * math.log10(40)), "gamma": gamma,
                       "bending": 10 ** (-4 + 3 * c) if shell else 0.0, "rest_radius_px": 60 + 240 * d,
                       "noise": 1 + 7 * e, "edge": EDGES[(index // 3) % 3], "blur": 0.8 + 1.0 * ((index * 7) % 10) / 9})
    return points


def render(point, solution):
    """The point's image from the independent microscope model, and its truth."""
    contour = solution.contour
    radius = point["rest_radius_px"]
    width = int(2 * np.max(contour.r) * radius + 120)
    height = int((np.max(contour.z) - np.min(contour.z)) * radius + 120)
    return microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=radius, size=(width, height),
                            psf=("gaussian", point["blur"]), edge=point["edge"],
                            camera={"bits": 8, "read_noise": point["noise"]}, seed=point["index"])


def fit_point(point, contour, truth, gamma_free):
    """One fit of one point: convergence, relative errors, error/SE, the relative CR bound, time."""
    start = time.perf_counter()
    gamma = None if gamma_free else point["gamma"]
    fit = fit_shape(contour, point["sigma"], gamma, model=point["model"])
    elapsed = time.perf_counter() - start
    names, covariance = cramer_rao_covariance(contour, point["sigma"], truth, gamma_free=gamma_free,
                                              model=point["model"])
    outcome = {"gamma_free": gamma_free, "converged": bool(fit.success), "message": fit.message, "seconds": elapsed,
               "warnings": list(fit.warnings), "at_floor": bool(fit.bending_at_floor),
               "minimum_check": fit.minimum_check, "quantities": {}}
    for name in names:
        if name not in MODULI:
            continue
        value, true = truth[name], truth[name]
        bound = math.sqrt(covariance[names.index(name), names.index(name)])
        entry = {"truth": true, "bound": bound / abs(true) if true else bound}
        if fit.success:
            value, stderr = fit.value(name), fit.error(name)
            entry.update(value=value, relative_error=(value - true) / true if true else value - true,
                         error_over_se=(value - true) / stderr if stderr > 0 else math.nan,
                         error_over_bound=(value - true) / bound if bound > 0 else math.nan)
        outcome["quantities"][name] = entry
    # relative bounds (absolute, in units of Y_2D = 1, for a true gamma of 0); NaN: the Jacobian is rank deficient
    outcome["identifiable"] = all(q["bound"] < UNDETERMINED for q in outcome["quantities"].values())
    return outcome


def run_point(point):
    """The point with its two fits (gamma given, gamma free), or with ``error`` if it has no solution or contour."""
    prepared = extracted(point)
    if "error" in prepared:
        return dict(point, error=prepared["error"])
    contour, truth = prepared["contour"], prepared["truth"]
    return dict(point, interface_hint=prepared["interface_hint"],
                fits=[fit_point(point, contour, truth, free) for free in (False, True)])


def extracted(point):
    """The point's extracted contour, the truth (moduli and image geometry) and whether the line was given.

    A dict with ``contour``, ``truth`` and ``interface_hint``, or with ``error`` if the point
    has no forward solution or no contour.
    """
    solution = solve_shape(ShapeParameters(point["model"], point["sigma"], surface_tension=point["gamma"],
                                           young_modulus=1.0, bending_modulus=point["bending"]))
    if not solution.success:
        return {"error": f"no forward solution: {solution.message}"}
    image, truth_image = render(point, solution)
    contour = extract_contour(image)
    hinted = not contour.success and contour.message.startswith("interface line")
    if hinted:
        contour = extract_contour(image, interface_y=truth_image["interface_y"])
    if not contour.success:
        return {"error": f"extraction failed: {contour.message}"}
    truth = {"young_modulus": 1.0, "reduced_bending": point["bending"], "surface_tension": point["gamma"],
             "axis_x": truth_image["centre"][0], "interface_y": truth_image["interface_y"],
             "rest_radius": truth_image["rest_radius"]}
    return {"contour": contour, "truth": truth, "interface_hint": hinted}
