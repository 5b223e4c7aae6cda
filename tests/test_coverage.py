"""Are the fit's error bars honest? A two-sided coverage test at four parameter points (issue 11, part 4).

At each point, TRIALS images of one capsule come from the independent microscope
model (dark edge, Gaussian PSF 1 px, read noise 4 grey levels, R0 = 100 px), each
with its own noise seed, and are fitted with gamma given. For honest error bars
z = (value - truth) / stderr has sd 1.

Power: the sd of z is tested two-sided by chi-square at level 0.01 (a correct
error bar fails with probability 1%). With TRIALS = 60 the accepted band is
[0.77, 1.24] for the sample sd, and a factor-1.5 miscalibration either way (true
sd 1.5 or 1/1.5) is rejected with probability 0.97 and 0.95
(`benchmarks/coverage.py` prints the same calculation). The mean of z must lie
within 4 / sqrt(TRIALS) of 0 (a bias of ~0.5 standard errors is caught).

Known shortfall (strict xfail, so that a fix shows): at sigma/Y = 1 with a
membrane the error bars are ~1.4x too large (measured sd 0.73 over 60 trials).
"""

import math

import numpy as np
import pytest
from scipy import stats

from independent.microscope import microscope_image

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.fitting.shape_fit import fit_shape
from capsule_elastometry.shape import ShapeParameters, solve_shape

TRIALS = 60
LEVEL = 0.01
REST_RADIUS_PX = 100.0
POINTS = [
    pytest.param(("shell", 0.5, 0.1, 1e-3), id="shell"),
    pytest.param(("membrane", 0.2, 2.0, 0.0), id="gamma-dominated membrane"),
    pytest.param(("shell", 1.0, 0.1, 0.1), id="thick shell"),
    pytest.param(("membrane", 1.0, 0.05, 0.0), id="membrane at sigma/Y = 1",
                 marks=pytest.mark.xfail(strict=True, reason="error bars ~1.4x too large (sd of z 0.73)")),
]


def _band(trials):
    dof = trials - 1
    low, high = stats.chi2.ppf([LEVEL / 2, 1 - LEVEL / 2], dof)
    return math.sqrt(low / dof), math.sqrt(high / dof)


def test_the_band_has_the_stated_power():
    # the calculation the docstring states, so that a change of TRIALS or LEVEL cannot weaken it unseen
    low, high = _band(TRIALS)
    dof = TRIALS - 1
    for true_sd in (1.5, 1 / 1.5):
        rejected = stats.chi2.cdf(low**2 * dof / true_sd**2, dof) + stats.chi2.sf(high**2 * dof / true_sd**2, dof)
        assert rejected >= 0.95, (true_sd, rejected)


@pytest.mark.slow
@pytest.mark.parametrize("point", POINTS)
def test_error_bars_cover_the_truth(point):
    model, sigma, gamma, bending = point
    contour = solve_shape(ShapeParameters(model, sigma, surface_tension=gamma, young_modulus=1.0,
                                          bending_modulus=bending)).contour
    size = (int(2 * contour.r.max() * REST_RADIUS_PX + 120), int(np.ptp(contour.z) * REST_RADIUS_PX + 120))
    truths = {"young_modulus": 1.0} | ({"reduced_bending": bending} if model == "shell" else {})
    scores = []
    for seed in range(TRIALS):
        image, _ = microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=REST_RADIUS_PX,
                                    size=size, seed=seed, camera={"bits": 8, "read_noise": 4.0})
        fit = fit_shape(extract_contour(image), sigma, gamma, model=model)
        assert fit.success, fit.message
        scores.append([(fit.value(name) - truth) / fit.error(name) for name, truth in truths.items()])
    scores = np.array(scores)
    low, high = _band(TRIALS)
    for column, name in enumerate(truths):
        sd, mean = float(np.std(scores[:, column], ddof=1)), float(np.mean(scores[:, column]))
        print(f"{name}: mean z {mean:+.2f}, sd z {sd:.2f} (band [{low:.2f}, {high:.2f}])")
        assert low <= sd <= high, (name, sd)
        assert abs(mean) < 4.0 / math.sqrt(TRIALS), (name, mean)
