"""Cubic B-spline interpolation of an image: its coefficients and its values at arbitrary points, compiled.

`spline_coefficients` is the interpolating prefilter (the image extended by
mirror symmetry about its first and last pixels, as scipy.ndimage.spline_filter's
default mode); `sample_spline` then evaluates the spline like
``scipy.ndimage.map_coordinates(coefficients, ..., order=3, prefilter=False,
mode="nearest")`` (for points whose 4 x 4 support lies inside the array the
results agree to rounding; at the border the support indices are clamped),
about four times faster: the extractor samples ~1.5 million points per
megapixel image. Both are here, not in scipy.ndimage, because importing
scipy.ndimage alone takes ~0.5 s, a third of a one-image fit's start.
"""

import math

import numpy as np
from numba import njit

#: the pole of the cubic B-spline's inverse filter, sqrt(3) - 2
POLE = math.sqrt(3.0) - 2.0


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
        Cubic B-spline coefficients (`spline_coefficients` of the image).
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


@njit(cache=True)
def _prefilter_line(line):
    """Cubic B-spline coefficients of one mirror-extended line, in place (Unser's recursive filter).

    The interpolation condition (c[k-1] + 4 c[k] + c[k+1]) / 6 = x[k] is
    solved by a causal then an anticausal first-order recursion with pole z
    = sqrt(3) - 2 and gain (1 - z)(1 - 1/z) = 6. For the extension x[-k] =
    x[k], x[n-1+k] = x[n-1-k] (period 2n - 2) the causal start is the exact
    sum over one period and the anticausal start follows in closed form.
    """
    n = line.size
    if n == 1:
        return
    z = POLE
    for k in range(n):
        line[k] *= 6.0
    power, mirrored = z, z ** (n - 1)
    start = line[0] + mirrored * line[n - 1]
    mirrored *= mirrored / z
    for k in range(1, n - 1):
        start += (power + mirrored) * line[k]
        power *= z
        mirrored /= z
    line[0] = start / (1.0 - power * power)
    for k in range(1, n):
        line[k] += z * line[k - 1]
    line[n - 1] = z / (z * z - 1.0) * (z * line[n - 2] + line[n - 1])
    for k in range(n - 2, -1, -1):
        line[k] = z * (line[k + 1] - line[k])


@njit(cache=True)
def _prefilter_rows(array):
    for row in range(array.shape[0]):
        _prefilter_line(array[row])


def spline_coefficients(image) -> np.ndarray:
    """Cubic B-spline coefficients of an image, its values continued by mirror symmetry at the borders.

    Parameters
    ----------
    image : array_like of shape (height, width)

    Returns
    -------
    ndarray of shape (height, width), float64
        The coefficients for `sample_spline`: the spline through them takes
        the image's values at the pixel centres (scipy.ndimage.spline_filter
        with order=3 and mode='mirror' gives the same to rounding).
    """
    coefficients = np.array(image, dtype=np.float64, order="C")
    if coefficients.ndim != 2:
        raise ValueError(f"spline_coefficients needs a 2-D image, got shape {coefficients.shape}")
    _prefilter_rows(coefficients)
    transposed = np.ascontiguousarray(coefficients.T)
    _prefilter_rows(transposed)
    return np.ascontiguousarray(transposed.T)
