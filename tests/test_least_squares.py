"""The extractor's bounded least squares (contour/_least_squares.py) against scipy's, an independent solver.

Both solve the same problems to their own tolerances (1e-8 on the relative
cost reduction), so their costs agree to ~1e-8 relative, and their minimisers
to the square root of that along well-determined directions: the tolerances
below are those with a factor ~10 of room. The analytic Jacobian of the edge
profiles is checked against central differences (truncation error ~h^2 f''' ~
1e-10 at h = 1e-6).
"""

import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from capsule_elastometry.contour._least_squares import bounded_least_squares
from capsule_elastometry.contour.edges import EdgeModel, _model_profile, _profile_terms

TIMES = np.linspace(0.0, 4.0, 80)
NOISE = np.random.default_rng(1).normal(size=TIMES.size)


def rosenbrock(p):
    return np.array([10.0 * (p[1] - p[0] ** 2), 1.0 - p[0]])


def decay(p):
    return p[0] * np.exp(-p[1] * TIMES) + p[2] - (2.5 * np.exp(-1.3 * TIMES) + 0.5 + 0.01 * NOISE)


def blurred_step(p):
    """A blurred step with a free level: the extractor's kind of problem."""
    from scipy.special import ndtr

    offsets = np.linspace(-10, 10, 201)
    truth = 0.3 + 0.7 * ndtr((offsets - 0.4) / 1.7) + 0.002 * np.sin(7 * offsets)
    return p[2] + (1.0 - p[2]) * ndtr((offsets - p[0]) / p[1]) - truth


CASES = {
    "Rosenbrock, unbounded": (rosenbrock, [-1.2, 1.0], -np.inf, np.inf),
    "Rosenbrock, minimum on two bounds": (rosenbrock, [-1.2, 1.0], [-2.0, -2.0], [0.5, 2.0]),
    "decay, unbounded": (decay, [1.0, 1.0, 0.0], -np.inf, np.inf),
    "decay, offset held on its bound": (decay, [1.0, 1.0, 1.0], [0.0, 0.0, 0.6], [10.0, 10.0, 5.0]),
    "blurred step, bounds inactive": (blurred_step, [0.0, 1.5, 0.1], [-5, 0.3, -0.5], [5, 20, 0.98]),
    "blurred step, blur held on its bound": (blurred_step, [0.0, 3.0, 0.1], [-5, 2.0, -0.5], [5, 20, 0.98]),
}


@pytest.mark.parametrize("name", CASES)
def test_same_minimum_as_scipy(name):
    residual, start, lower, upper = CASES[name]
    reference = least_squares(residual, start, bounds=(lower, upper))
    fit = bounded_least_squares(residual, start, lower=lower, upper=upper)
    assert fit.success, fit.message
    assert fit.cost == pytest.approx(reference.cost, rel=1e-7, abs=1e-14)
    np.testing.assert_allclose(fit.x, reference.x, rtol=1e-4, atol=1e-4)
    assert np.all(fit.x >= np.asarray(lower)) and np.all(fit.x <= np.asarray(upper))


def test_out_of_evaluations_is_not_success():
    fit = bounded_least_squares(rosenbrock, [-1.2, 1.0], max_evaluations=3)
    assert not fit.success and fit.status == 0 and "evaluations" in fit.message


def test_not_finite_at_start_raises():
    with pytest.raises(ValueError, match="not finite"):
        bounded_least_squares(lambda p: np.array([math.nan, p[0]]), [1.0])


@pytest.mark.parametrize("width", [4.0, math.inf])
def test_profile_jacobian_matches_central_differences(width):
    offsets = np.linspace(-20.0, 10.0, 301)
    parameters = np.array([0.3, 1.7, 0.2, 0.85 if math.isfinite(width) else 0.2, width])
    values, partials = _profile_terms(offsets, *parameters)
    model = EdgeModel("rim", 0.0, parameters[2], parameters[3], width)
    np.testing.assert_allclose(values, _model_profile(model, offsets, 0.3, 1.7), rtol=0, atol=1e-15)
    for k in range(5 if math.isfinite(width) else 4):
        step = np.zeros(5)
        step[k] = 1e-6
        central = (_profile_terms(offsets, *(parameters + step))[0]
                   - _profile_terms(offsets, *(parameters - step))[0]) / 2e-6
        np.testing.assert_allclose(partials[:, k], central, rtol=0, atol=1e-8)
