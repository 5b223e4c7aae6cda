"""Are the fit's error bars honest? z-scores over noise realisations at several parameter points; not a test.

    python benchmarks/coverage.py [TRIALS]

At each point (a shell, a gamma-dominated membrane, a thick shell, a membrane at
a large load), TRIALS images (default 60) of the same capsule are drawn by the
independent microscope model (tests/independent/microscope.py: dark edge,
Gaussian PSF 1 px, read noise 4 grey levels, R0 = 100 px), each with its own
noise seed, and fitted with gamma given. For each free modulus it prints the
mean and the standard deviation of z = (value - truth) / stderr; honest error
bars give sd 1.

The verdict uses a two-sided chi-square test of that sd at level 0.01. With 60
trials the acceptance band for the sd is about [0.77, 1.25]: a factor 1.5
miscalibration either way (sd 1.5 or 0.67) falls outside it with probability
>= 0.95 (the power issue 11 asks of its coverage tests; printed per point).
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np
from scipy import stats

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

from independent.microscope import microscope_image  # noqa: E402

from capsule_elastometry.contour import extract_contour  # noqa: E402
from capsule_elastometry.fitting.shape_fit import fit_shape  # noqa: E402
from capsule_elastometry.shape import ShapeParameters, solve_shape  # noqa: E402

#: (model, sigma/Y, gamma/Y, E_B/(Y R0^2)) of the points
POINTS = (("shell", 0.5, 0.1, 1e-3), ("membrane", 0.2, 2.0, 0.0), ("shell", 1.0, 0.1, 0.1),
          ("membrane", 1.0, 0.05, 0.0))
REST_RADIUS_PX = 100.0
LEVEL = 0.01


def acceptance(trials):
    """The band of sample sd that a two-sided chi-square test at `LEVEL` accepts for a true sd of 1."""
    dof = trials - 1
    low, high = stats.chi2.ppf([LEVEL / 2, 1 - LEVEL / 2], dof)
    return math.sqrt(low / dof), math.sqrt(high / dof)


def power(trials, true_sd):
    """Probability that the test rejects when the z-scores' true sd is ``true_sd``."""
    low, high = acceptance(trials)
    dof = trials - 1
    return float(stats.chi2.cdf(low**2 * dof / true_sd**2, dof) + stats.chi2.sf(high**2 * dof / true_sd**2, dof))


def z_scores(point, trials):
    model, sigma, gamma, bending = point
    contour = solve_shape(ShapeParameters(model, sigma, surface_tension=gamma, young_modulus=1.0,
                                          bending_modulus=bending)).contour
    size = (int(2 * contour.r.max() * REST_RADIUS_PX + 120), int(np.ptp(contour.z) * REST_RADIUS_PX + 120))
    truths = {"young_modulus": 1.0} | ({"reduced_bending": bending} if model == "shell" else {})
    scores, failures = [], 0
    for seed in range(trials):
        image, _ = microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=REST_RADIUS_PX,
                                    size=size, seed=seed, camera={"bits": 8, "read_noise": 4.0})
        extracted = extract_contour(image)
        fit = fit_shape(extracted, sigma, gamma, model=model) if extracted.success else None
        if fit is None or not fit.success:
            failures += 1
            continue
        scores.append([(fit.value(name) - truth) / fit.error(name) for name, truth in truths.items()])
    return list(truths), np.array(scores), failures


def main():
    trials = int(sys.argv[1]) if len(sys.argv) > 1 else 60
    low, high = acceptance(trials)
    print(f"{trials} trials a point: sd of z accepted in [{low:.2f}, {high:.2f}] (two-sided, level {LEVEL}); "
          f"power against sd 1.5: {power(trials, 1.5):.2f}, against sd 1/1.5: {power(trials, 1 / 1.5):.2f}")
    for point in POINTS:
        start = time.perf_counter()
        names, scores, failures = z_scores(point, trials)
        head = f"{point[0]:8s} sigma/Y {point[1]:4.2f} gamma/Y {point[2]:4.2f} E_B/(Y R0^2) {point[3]:6.0e}"
        if scores.size == 0:
            print(f"{head}: no fit of {trials}")
            continue
        parts = []
        for column, name in enumerate(names):
            sd = float(np.std(scores[:, column], ddof=1))
            verdict = "ok" if low <= sd <= high else ("error bars too large" if sd < low else "error bars too small")
            parts.append(f"{name}: mean z {np.mean(scores[:, column]):+.2f}, sd z {sd:.2f} ({verdict})")
        print(f"{head}: " + "; ".join(parts) + f"  [{len(scores)} fits, {failures} failed, "
              f"{time.perf_counter() - start:.0f} s]")


if __name__ == "__main__":
    main()
