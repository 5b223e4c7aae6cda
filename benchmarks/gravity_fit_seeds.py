"""Bias and scatter of the fit under gravity over noise seeds, against its reported errors; printed, not a test.

    python benchmarks/gravity_fit_seeds.py              # the three cases, 8 seeds each (~5 min on 2 cores)
    python benchmarks/gravity_fit_seeds.py --seeds 4 --case "heavy, Bond 1"

The images are the independent microscope model's of `tests/meniscus_cases.py` (a
shell at Bond numbers 1, 0.3 and 0.05, in the solver's units R0 = Y_2D = g = 1, sigma = 0.1,
gamma = 0.05 given, E_B = 1e-2), each seed its own camera noise. For each seed:
sigma from the meniscus alone (`fit_meniscus_tension`), the shape fit with sigma
given and the one with sigma free. Per value it prints the mean error, the scatter
(sd over the seeds), the mean reported error (total: standard and systematic) and
their ratio, and the mean error in units of the reported one (docs/gravity.md section 14).
"""

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests"))

from meniscus_cases import CASES, SHELL, meniscus_image  # noqa: E402

from capsule_elastometry.contour import extract_contour  # noqa: E402
from capsule_elastometry.fitting.gravity import Gravity  # noqa: E402
from capsule_elastometry.fitting.meniscus_tension import fit_meniscus_tension  # noqa: E402
from capsule_elastometry.fitting.shape_fit import fit_shape  # noqa: E402

TRUTH = {"young_modulus": 1.0, "reduced_bending": SHELL["bending_modulus"], "interface_tension": SHELL["sigma"]}


def one_seed(name, seed):
    """(label, error, reported error) of every value measured on one seed's image."""
    densities, radius_px, _ = CASES[name]
    _, image, _ = meniscus_image(name, seed=seed)
    contour = extract_contour(image)
    gravity = Gravity(SHELL["gravity"], densities["density_lower"], densities["density_upper"],
                      densities["density_inside"], 1.0 / radius_px)
    alone = fit_meniscus_tension(contour.meniscus, 1.0 / radius_px, SHELL["gravity"], densities["density_lower"],
                                 densities["density_upper"])
    rows = [("sigma, meniscus alone", alone.surface_tension - SHELL["sigma"], alone.surface_tension_error)]
    for label, sigma, free in (("sigma given", SHELL["sigma"], False), ("sigma free", alone.surface_tension, True)):
        fit = fit_shape(contour, sigma, SHELL["surface_tension"], model="shell", gravity=gravity, sigma_free=free)
        for key, truth in TRUTH.items():
            if fit.fitted(key):
                rows.append((f"{key}, {label}", fit.value(key) - truth, fit.total_error(key)))
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--case", choices=list(CASES), action="append")
    arguments = parser.parse_args()
    for name in arguments.case or list(CASES):
        table = {}
        for seed in range(1, arguments.seeds + 1):
            for label, error, reported in one_seed(name, seed):
                table.setdefault(label, []).append((error, reported))
        print(name)
        for label, pairs in table.items():
            error, reported = np.array(pairs).T
            scatter = error.std(ddof=1)
            print(f"  {label:<34s} mean error {error.mean():+.2e}  scatter {scatter:.2e}  reported {reported.mean():.2e}"
                  f"  scatter/reported {scatter / reported.mean():.2f}  mean error/reported {np.mean(error / reported):+.2f}")


if __name__ == "__main__":
    main()
