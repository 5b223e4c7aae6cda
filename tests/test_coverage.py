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

from coverage_trials import band, power, z_scores

TRIALS = 60
POINTS = [
    pytest.param(("shell", 0.5, 0.1, 1e-3), id="shell"),
    pytest.param(("membrane", 0.2, 2.0, 0.0), id="gamma-dominated membrane"),
    pytest.param(("shell", 1.0, 0.1, 0.1), id="thick shell"),
    pytest.param(("membrane", 1.0, 0.05, 0.0), id="membrane at sigma/Y = 1",
                 marks=pytest.mark.xfail(strict=True, reason="error bars ~1.4x too large (sd of z 0.73)")),
]


def test_the_band_has_the_stated_power():
    # the calculation the docstring states, so that a change of TRIALS or LEVEL cannot weaken it unseen
    for true_sd in (1.5, 1 / 1.5):
        assert power(TRIALS, true_sd) >= 0.95, true_sd


@pytest.mark.slow
@pytest.mark.parametrize("point", POINTS)
def test_error_bars_cover_the_truth(point):
    names, scores, failures = z_scores(point, TRIALS)
    assert not failures, failures[0]
    low, high = band(TRIALS)
    for column, name in enumerate(names):
        sd, mean = float(np.std(scores[:, column], ddof=1)), float(np.mean(scores[:, column]))
        print(f"{name}: mean z {mean:+.2f}, sd z {sd:.2f} (band [{low:.2f}, {high:.2f}])")
        assert low <= sd <= high, (name, sd)
        assert abs(mean) < 4.0 / math.sqrt(TRIALS), (name, mean)
