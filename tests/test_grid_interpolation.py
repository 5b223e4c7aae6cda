"""The contact scene's table lookup (contour/_grid_interpolation.py) against numpy.interp, an independent one.

Both interpolate linearly between the same two entries; they differ in how they
form the weight, by rounding only (~1e-16 of the table's range; 1e-14 leaves room).
"""

import math

import numpy as np

from capsule_elastometry.contour._grid_interpolation import interpolate_on_grid


def test_the_lookup_is_numpy_interp_on_the_grid():
    start, step = -64.0 + 0.5 / 32.0, 1.0 / 32.0
    grid = start + step * np.arange(4096)
    table = np.exp(-np.maximum(-grid, 0.0) / 3.0) * np.cos(grid)
    at = np.random.default_rng(2).uniform(-80.0, 80.0, (70, 45))
    at[0, :5] = [math.inf, -math.inf, grid[0], grid[-1], grid[17]]
    np.testing.assert_allclose(interpolate_on_grid(at, start, step, table), np.interp(at, grid, table),
                               rtol=0, atol=1e-14)


def test_nan_stays_nan():
    out = interpolate_on_grid(np.array([math.nan, 0.5]), 0.0, 1.0, np.array([0.0, 2.0]))
    assert math.isnan(out[0]) and out[1] == 1.0
