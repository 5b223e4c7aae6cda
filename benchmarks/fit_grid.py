"""The fit across the paper's parameter space, printed; not a test (issue 11, part 1).

    python benchmarks/fit_grid.py [--points N] [--json FILE]

The grid and the fits are those of tests/grid_trials.py (a Latin hypercube of shells
and membranes over the paper's parameter space, images from the independent microscope
model, each point fitted with gamma given and with gamma free). Per fit it prints:
whether it converged (or why not, and whether the Cramer-Rao bound calls the point
identifiable), the relative error of Y_2D, E_B and gamma, the error in units of the
fit's own standard error (error/SE), the Cramer-Rao bound at that point (relative) and
the time. The summary gives the convergence rate, the fraction of gamma-given fits
within 0.5% (Y_2D) and 3% (E_B) where the bound allows it (bound below a third of the
target), and the RMS of error/bound and of error/SE over the converged fits
(efficiency and calibration: 1 is ideal).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

from grid_trials import TARGETS, design, run_point  # noqa: E402

LABELS = {"young_modulus": "Y", "reduced_bending": "b", "surface_tension": "g"}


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
            lines += [f"        warning: {warning}" for warning in fit["warnings"]]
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
        lines.append(f"gamma given, {LABELS[name]} within {target:.1%} where the bound allows it: "
                     f"{within} of {len(allowed)}")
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
