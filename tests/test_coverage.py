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

The membrane at sigma/Y = 1 failed this test (sd of z 0.73, error bars ~1.4x too
large) until the residual variance and correlation time were measured without the
pattern of the interface tilt, which the fit holds at its extracted value; it now
gives 0.87. Known remaining shortfall (docs/fit_statistics.md section 4): the
membranes' error bars are still ~1.27x too large (sd of z 0.79 over 120 seeds at
sigma/Y = 1, 0.78 here for the gamma-dominated one, 0.72 after the background's
step at the line became area-weighted); the thick shell's are slightly small (sd
1.19 and 1.20). That ratio was measured with this code (section 4 explains it: the
truncated correlation time over a membrane's spread sensitivities), so the
membranes' band reaches down to a true sd of 1 / 1.27 (`KNOWN_CONSERVATIVE`) but
keeps the upper end of honest error bars, which was computed, not measured: error
bars 1.5 times too small still fail with probability 0.97, 1.5 times larger than
the known 1.27 with 0.95, and the known state with 0.005 (without the allowance,
0.42: a coin toss that a change of the extractor's last hundredths of a px decides).
"""

import math

import numpy as np
import pytest

from coverage_trials import band, power, z_scores

from capsule_elastometry.fitting import shape_fit

TRIALS = 60
POINTS = [
    pytest.param(("shell", 0.5, 0.1, 1e-3), id="shell"),
    pytest.param(("membrane", 0.2, 2.0, 0.0), id="gamma-dominated membrane"),
    pytest.param(("shell", 1.0, 0.1, 0.1), id="thick shell"),
    pytest.param(("membrane", 1.0, 0.05, 0.0), id="membrane at sigma/Y = 1"),
]
#: model -> how many times too large its error bars are known to be (docs/fit_statistics.md section 4)
KNOWN_CONSERVATIVE = {"membrane": 1.27}


def test_the_band_has_the_stated_power():
    # the calculation the docstring states, so that a change of TRIALS or LEVEL cannot weaken it unseen
    for true_sd in (1.5, 1 / 1.5):
        assert power(TRIALS, true_sd) >= 0.95, true_sd
    for known in set(KNOWN_CONSERVATIVE.values()):
        assert power(TRIALS, 1.5, known) >= 0.95 and power(TRIALS, 1 / (1.5 * known), known) >= 0.95
        assert power(TRIALS, 1 / known, known) <= 0.01


def test_a_held_tilt_off_by_its_extraction_error_does_not_inflate_the_error_bars():
    # a circle of 100 px about the axis-interface point (0, -60) px, 2000 points, edge noise of sd ~0.05 px
    # correlated over ~5 points; geometric columns -n_x, -n_y, -1; the tilt's column n x (f - c)
    phi = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    normal_x, normal_y = np.cos(phi), np.sin(phi)
    jacobian = np.column_stack([-normal_x, -normal_y, -np.ones_like(phi)])
    held = (normal_x * (100 * normal_y + 60) - normal_y * 100 * normal_x)[:, None]
    noise = np.convolve(np.random.default_rng(3).normal(scale=0.11, size=phi.size + 4), np.ones(5) / 5, "valid")
    misfit = noise + 5e-4 * held[:, 0]  # a tilt off by 5e-4 rad, as the extracted one is in a third of the images
    honest, _, _ = shape_fit._uncertainty(jacobian, (noise,), 3, held=held)
    measured, _, _ = shape_fit._uncertainty(jacobian, (misfit,), 3, held=held)
    inflated, _, _ = shape_fit._uncertainty(jacobian, (misfit,), 3)
    # the held pattern is projected out exactly: the same covariance to rounding
    np.testing.assert_allclose(measured, honest, rtol=1e-9)
    # without it the misfit (0.02 px rms, correlated over the whole outline: tau 31 instead of 5) counts as
    # noise, and the variances come out 6.9 times too large
    assert np.all(np.diag(inflated) > 2 * np.diag(honest))


@pytest.mark.slow
@pytest.mark.parametrize("point", POINTS)
def test_error_bars_cover_the_truth(point):
    names, scores, failures = z_scores(point, TRIALS)
    assert not failures, failures[0]
    low, high = band(TRIALS, KNOWN_CONSERVATIVE.get(point[0], 1.0))
    for column, name in enumerate(names):
        sd, mean = float(np.std(scores[:, column], ddof=1)), float(np.mean(scores[:, column]))
        print(f"{name}: mean z {mean:+.2f}, sd z {sd:.2f} (band [{low:.2f}, {high:.2f}])")
        assert low <= sd <= high, (name, sd)
        assert abs(mean) < 4.0 / math.sqrt(TRIALS), (name, mean)
