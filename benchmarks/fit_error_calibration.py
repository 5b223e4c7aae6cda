"""Do the reported standard errors match the scatter? z-scores of 30 gamma-free shell fits.

Usage: python benchmarks/fit_error_calibration.py [realisations]

Rendered shells (R0 = 150 px, blur 1.5 px, noise 2%, sigma/Y = 0.5, gamma/Y = 0.1,
E_B/(Y R0^2) = 1e-3), each with its own noise seed, fitted with Y_2D, E_B and gamma
free. For calibrated errors the z-scores (fit - truth) / stderr have sd ~1 and
mean ~0; with n realisations the sd itself is known to about 1/sqrt(2 n).
"""

import sys

import numpy as np

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.fitting.shape_fit import fit_shape
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
from capsule_elastometry.shape.solver import solve_shape

TRUTH = {"young_modulus": 1.0, "surface_tension": 0.1, "reduced_bending": 1e-3}


def main(count=30):
    solution = solve_shape(ShapeParameters(model="shell", sigma=0.5, surface_tension=0.1, young_modulus=1.0,
                                           bending_modulus=1e-3))
    geometry = ImageGeometry(rest_radius=150.0, width=560, height=340)
    scores = []
    for seed in range(100, 100 + count):
        image = render_shape(solution, geometry, Appearance(blur=1.5, noise=0.02, seed=seed)).image
        fit = fit_shape(extract_contour(image), 0.5, None, model="shell")
        scores.append([(fit.value(name) - truth) / fit.error(name) for name, truth in TRUTH.items()])
    scores = np.array(scores)
    for index, name in enumerate(TRUTH):
        print(f"{name:16s} z-score sd {scores[:, index].std(ddof=1):.2f}, mean {scores[:, index].mean():+.2f} "
              f"(n = {count}, sd known to +-{1 / np.sqrt(2 * count):.2f})")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 30)
