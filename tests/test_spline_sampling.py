"""The extractor's own cubic-spline interpolation and periodic smoothing, checked against scipy.ndimage.

scipy.ndimage is a second implementation (C, written independently of this
code) of the same definitions; the extractor stopped importing it because the
import alone costs ~0.5 s. Tolerances are rounding: the recursions run over at
most a few hundred samples of values ~255, so 1e-12 relative is ~100 ulp.
"""

import numpy as np
import pytest
from scipy import ndimage

from capsule_elastometry.contour.edges import smooth_periodic
from capsule_elastometry.contour.spline_sampling import sample_spline, spline_coefficients


@pytest.mark.parametrize("shape", [(1, 1), (1, 6), (2, 2), (3, 7), (41, 33), (200, 150)])
def test_spline_coefficients_equal_scipy_mirror_prefilter(shape):
    image = np.random.default_rng(sum(shape)).random(shape) * 255.0
    expected = ndimage.spline_filter(image, order=3, mode="mirror")
    np.testing.assert_allclose(spline_coefficients(image), expected, rtol=0, atol=1e-12 * 255.0)


def test_spline_through_coefficients_interpolates_the_pixels():
    # away from the outermost pixels, where sample_spline clamps the support instead of mirroring it
    image = np.random.default_rng(3).random((30, 40))
    rows, columns = np.meshgrid(np.arange(1.0, 29.0), np.arange(1.0, 39.0), indexing="ij")
    values = sample_spline(spline_coefficients(image), rows.ravel(), columns.ravel())
    np.testing.assert_allclose(values.reshape(rows.shape), image[1:-1, 1:-1], atol=1e-12)


def test_sample_spline_equals_map_coordinates_inside():
    image = np.random.default_rng(4).random((50, 60))
    coefficients = spline_coefficients(image)
    rng = np.random.default_rng(5)
    rows, columns = rng.uniform(2.0, 47.0, 500), rng.uniform(2.0, 57.0, 500)
    expected = ndimage.map_coordinates(coefficients, [rows, columns], order=3, prefilter=False, mode="nearest")
    np.testing.assert_allclose(sample_spline(coefficients, rows, columns), expected, atol=1e-12)


def test_spline_coefficients_reject_non_images():
    with pytest.raises(ValueError, match="2-D"):
        spline_coefficients(np.ones(5))


@pytest.mark.parametrize("size, sd", [(50, 0.7), (64, 3.0), (9, 4.0)])
def test_smooth_periodic_equals_gaussian_filter1d_wrap(size, sd):
    # sd = 4 on 9 samples: the kernel (radius 16) wraps around the period more than once
    values = np.random.default_rng(size).random(size)
    expected = ndimage.gaussian_filter1d(values, sd, mode="wrap")
    np.testing.assert_allclose(smooth_periodic(values, sd), expected, atol=1e-13)
