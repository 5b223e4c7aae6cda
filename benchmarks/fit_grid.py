"""The fit across the paper's parameter space, printed; not a test (issue 11, part 1).

    python benchmarks/fit_grid.py [--points N] [--json FILE]

A fixed Latin-hypercube design of shells (2/3 of the points) and membranes over
sigma/Y_2D in [0.05, 2], gamma/Y_2D in {0} and [0.01, 10], E_B/(Y_2D R0^2) in
[1e-4, 0.1] (shells), R0 in [60, 300] px and camera read noise in [1, 8] grey
levels, cycling through three edge profiles (dark, exponential rim, uniform
band; each with shells and membranes) and Gaussian blurs of 0.8-1.8 px. Where the
extractor finds no interface line, it is given the true line's height
(`--interface-y`, as a user would): the grid measures the fit, not the line search. Every image comes from the independent
microscope model of tests/independent/microscope.py, not from the renderer the
extractor was designed with; the truth is the solver's outline.

Each point is fitted with gamma given and with gamma free. Per fit it prints:
whether it converged (or why not), the relative error of Y_2D, E_B and gamma,
the error in units of the fit's own standard error (error/SE), the Cramer-Rao
bound at that point (`shape_fit.cramer_rao_covariance`, relative) and the time.
The summary gives the convergence rate, the fraction of gamma-given fits within
0.5% (Y_2D) and 3% (E_B) where the bound allows it (bound below a third of the
target), and the RMS of error/bound and of error/SE over the converged fits
(efficiency and calibration: 1 is ideal).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

from independent.microscope import microscope_image  # noqa: E402

from capsule_elastometry.contour import extract_contour  # noqa: E402
from capsule_elastometry.fitting.shape_fit import UNDETERMINED, cramer_rao_covariance, fit_shape  # noqa: E402
from capsule_elastometry.shape.parameters import ShapeParameters  # noqa: E402
from capsule_elastometry.shape.solver import solve_shape  # noqa: E402

EDGES = ({"kind": "dark"}, {"kind": "rim", "width": 3.0}, {"kind": "band", "width": 2.0})
#: accuracy targets of issue 11 with gamma given: relative error of Y_2D and of E_B
TARGETS = {"young_modulus": 0.005, "reduced_bending": 0.03}
LABELS = {"young_modulus": "Y", "reduced_bending": "b", "surface_tension": "g"}


def design(count, seed=2026):
    """The grid: one dict of truth and image settings per point (Latin hypercube, fixed seed)."""
    rng = np.random.default_rng(seed)
    unit = (rng.permuted(np.tile(np.arange(count), (5, 1)), axis=1).T + rng.random((count, 5))) / count
    points = []
    for index, (a, b, c, d, e) in enumerate(unit):
        shell = index % 3 != 2
        gamma = 0.0 if index % 4 == 0 else 10 ** (-2 + 3 * b)
        points.append({"index": index, "model": "shell" if shell else "membrane", "sigma": 10 ** (math.log10(0.05) + a * math.log10(40)),
                       "gamma": gamma, "bending": 10 ** (-4 + 3 * c) if shell else 0.0, "rest_radius_px": 60 + 240 * d,
                       "noise": 1 + 7 * e, "edge": EDGES[(index // 3) % 3], "blur": 0.8 + 1.0 * ((index * 7) % 10) / 9})
    return points


def render(point, solution):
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
               "warnings": list(fit.warnings), "at_floor": bool(fit.bending_at_floor), "quantities": {}}
    for name in names:
        if name not in LABELS:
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
    solution = solve_shape(ShapeParameters(point["model"], point["sigma"], surface_tension=point["gamma"],
                                           young_modulus=1.0, bending_modulus=point["bending"]))
    if not solution.success:
        return dict(point, error=f"no forward solution: {solution.message}")
    image, truth_image = render(point, solution)
    contour = extract_contour(image)
    hinted = not contour.success and contour.message.startswith("interface line")
    if hinted:
        contour = extract_contour(image, interface_y=truth_image["interface_y"])
    if not contour.success:
        return dict(point, error=f"extraction failed: {contour.message}")
    truth = {"young_modulus": 1.0, "reduced_bending": point["bending"], "surface_tension": point["gamma"],
             "axis_x": truth_image["centre"][0], "interface_y": truth_image["interface_y"],
             "rest_radius": truth_image["rest_radius"]}
    return dict(point, interface_hint=hinted, fits=[fit_point(point, contour, truth, free) for free in (False, True)])


def describe(result):
    head = (f"{result['index']:3d} {result['model']:8s} s/Y {result['sigma']:6.3f} g/Y {result['gamma']:7.3f} "
            f"b {result['bending']:8.1e} R0 {result['rest_radius_px']:5.0f} noise {result['noise']:3.1f} "
            f"{result['edge']['kind']:4s}")
    if "error" in result:
        return f"{head}  {result['error']}"
    lines = [head]
    for fit in result["fits"]:
        label = "gamma free " if fit["gamma_free"] else "gamma given"
        region = "identifiable" if fit["identifiable"] else "unidentifiable"
        if not fit["converged"]:
            lines.append(f"      {label}: NOT CONVERGED ({fit['message']}; the bound calls the point {region}) "
                         f"{fit['seconds']:.1f} s")
            continue
        parts = [f"{LABELS[n]} err {100 * q['relative_error']:+.2g}% ({q['error_over_se']:+.1f} SE, bound "
                 f"{100 * q['bound']:.2g}%)" for n, q in fit["quantities"].items()]
        floor = " [E_B on its floor]" if fit["at_floor"] else ""
        lines.append(f"      {label}: " + "; ".join(parts) + f"  {fit['seconds']:.1f} s{floor}")
    return "\n".join(lines)


def summary(results):
    fits = [fit for r in results if "fits" in r for fit in r["fits"]]
    converged = [fit for fit in fits if fit["converged"]]
    failed = [fit for fit in fits if not fit["converged"]]
    floored = [fit for fit in converged if fit["at_floor"]]
    lines = [f"{len(results)} points, {sum('error' in r for r in results)} without a contour or solution, "
             f"{sum(r.get('interface_hint', False) for r in results)} with the interface line given; "
             f"{len(converged)} of {len(fits)} fits converged",
             f"not converged: {len(failed)}, of them {sum(f['identifiable'] for f in failed)} where the bound calls "
             f"the point identifiable; reasons: {sorted(set(f['message'] for f in failed))}",
             f"converged on the E_B floor: {len(floored)}, of them {sum(f['identifiable'] for f in floored)} "
             f"identifiable"]
    for name, target in TARGETS.items():
        allowed = [f for f in converged if not f["gamma_free"] and name in f["quantities"]
                   and f["quantities"][name]["bound"] < target / 3]
        within = sum(abs(f["quantities"][name]["relative_error"]) <= target for f in allowed)
        lines.append(f"gamma given, {LABELS[name]} within {target:.1%} where the bound allows it: {within} of {len(allowed)}")
    for free in (False, True):
        for ratio in ("error_over_bound", "error_over_se"):
            values = [q[ratio] for f in converged if f["gamma_free"] == free for q in f["quantities"].values()
                      if math.isfinite(q.get(ratio, math.nan))]
            rms = math.sqrt(np.mean(np.square(values))) if values else math.nan
            lines.append(f"gamma {'free ' if free else 'given'}: RMS of {ratio} = {rms:.2f} over {len(values)}")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=60)
    parser.add_argument("--json", help="write every point's result to this file")
    arguments = parser.parse_args()
    results = []
    for point in design(arguments.points):
        results.append(run_point(point))
        print(describe(results[-1]), flush=True)
    print(summary(results))
    if arguments.json:
        with open(arguments.json, "w", encoding="utf-8") as file:
            json.dump(results, file, indent=1)


if __name__ == "__main__":
    main()
