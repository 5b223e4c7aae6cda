"""Cubic B-spline sampling of an image at arbitrary points, compiled.

The same evaluation as ``scipy.ndimage.map_coordinates(coefficients, ..., order=3,
prefilter=False, mode="nearest")`` on coefficients from ``scipy.ndimage.spline_filter``
(for points whose 4 x 4 support lies inside the array the results agree to
rounding; at the border the support indices are clamped), about four times
faster: the extractor samples ~1.5 million points per megapixel image.
"""

import numpy as np
from numba import njit


@njit(cache=True)
def _weights(t, out):
    """Cubic B-spline weights of the four nodes around a point at fraction t in [0, 1)."""
    s = 1.0 - t
    out[0] = s * s * s / 6.0
    out[1] = (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0
    out[2] = (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0
    out[3] = t * t * t / 6.0


@njit(cache=True)
def sample_spline(coefficients, rows, columns):
    """Values of the cubic spline with ``coefficients`` at (rows, columns), arrays of equal size.

    Parameters
    ----------
    coefficients : ndarray of shape (height, width), float64
        Cubic B-spline coefficients (scipy.ndimage.spline_filter of the image).
    rows, columns : ndarray of shape (N,)
        Sample positions in array coordinates (row = y, column = x; pixel centres at integers).

    Returns
    -------
    ndarray of shape (N,)
    """
    height, width = coefficients.shape
    out = np.empty(rows.size)
    wy = np.empty(4)
    wx = np.empty(4)
    for n in range(rows.size):
        y, x = rows[n], columns[n]
        iy, ix = int(np.floor(y)), int(np.floor(x))
        _weights(y - iy, wy)
        _weights(x - ix, wx)
        total = 0.0
        for a in range(4):
            r = min(max(iy - 1 + a, 0), height - 1)
            row_sum = 0.0
            for b in range(4):
                c = min(max(ix - 1 + b, 0), width - 1)
                row_sum += wx[b] * coefficients[r, c]
            total += wy[a] * row_sum
        out[n] = total
    return out
