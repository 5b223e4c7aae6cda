"""The fit's compiled not-a-knot spline (`fitting._spline_kernel`) against scipy's CubicSpline.

scipy is an independent implementation of the same spline (banded LAPACK solve,
piecewise polynomials); the two agree to rounding, so the tolerance is 1e-13 of
the values' scale (~1).
"""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from capsule_elastometry.fitting._spline_kernel import evaluate_spline, knot_slopes


@pytest.mark.parametrize("count", [2, 3, 4, 5, 17, 400])
def test_the_spline_equals_scipys_cubic_spline(count):
    rng = np.random.default_rng(count)
    knots = np.cumsum(rng.uniform(0.05, 1.0, count))  # uneven spacing, as the solver's mesh
    values = np.column_stack([np.sin(knots), np.cos(3 * knots) + rng.normal(0, 0.1, count)])
    at = np.linspace(knots[0], knots[-1], 1001)
    np.testing.assert_allclose(evaluate_spline(knots, values, knot_slopes(knots, values), at),
                               CubicSpline(knots, values)(at), rtol=0, atol=1e-13)


def test_a_cubic_is_reproduced_exactly():
    """A cubic satisfies the not-a-knot conditions, so its spline is itself (closed form)."""
    knots = np.array([0.0, 0.3, 1.1, 1.5, 2.6, 3.0])
    values = np.column_stack([knots**3 - 2 * knots, 0.5 * knots**2])
    at = np.linspace(0.0, 3.0, 301)
    np.testing.assert_allclose(evaluate_spline(knots, values, knot_slopes(knots, values), at),
                               np.column_stack([at**3 - 2 * at, 0.5 * at**2]), atol=1e-12)
