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


@njit(cache=True, inline="always")
def _weights(t):
    """Cubic B-spline weights of the four nodes around a point at fraction t in [0, 1)."""
    s = 1.0 - t
    return (s * s * s / 6.0, (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0,
            (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0, t * t * t / 6.0)


@njit(cache=True, inline="always")
def _row_sum(row, ix, wx):
    """Weighted sum of the four coefficients of a row from ix - 1 on (no bounds to clamp)."""
    return wx[0] * row[ix - 1] + wx[1] * row[ix] + wx[2] * row[ix + 1] + wx[3] * row[ix + 2]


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
    out = np.empty(rows.size)
    for n in range(rows.size):
        out[n] = _sample(coefficients, rows[n], columns[n])
    return out


@njit(cache=True)
def sample_on_normals(coefficients, x, y, normal_x, normal_y, offsets, origin_x, origin_y):
    """The spline at ``offsets`` along each point's normal: array of shape (M, K).

    Sample k of point m lies at (x + offsets[k] normal_x - origin_x, y + offsets[k]
    normal_y - origin_y) in array coordinates; the positions are not stored (the
    extractor samples ~1.5 million a megapixel image).

    Parameters
    ----------
    coefficients : ndarray of shape (height, width), float64
        Cubic B-spline coefficients (`spline_coefficients` of the image).
    x, y, normal_x, normal_y : ndarray of shape (M,)
        Points (px) and their unit normals.
    offsets : ndarray of shape (K,)
        Distances along the normals, px.
    origin_x, origin_y : float
        Position of the coefficients' [0, 0].
    """
    out = np.empty((x.size, offsets.size))
    for m in range(x.size):
        for k in range(offsets.size):
            out[m, k] = _sample(coefficients, y[m] + offsets[k] * normal_y[m] - origin_y,
                                x[m] + offsets[k] * normal_x[m] - origin_x)
    return out


@njit(cache=True, inline="always")
def _sample(coefficients, y, x):
    """The spline at one point (row y, column x)."""
    height, width = coefficients.shape
    iy, ix = int(np.floor(y)), int(np.floor(x))
    wy, wx = _weights(y - iy), _weights(x - ix)
    if 1 <= iy < height - 2 and 1 <= ix < width - 2:  # the 4 x 4 support inside: nothing to clamp
        return (wy[0] * _row_sum(coefficients[iy - 1], ix, wx) + wy[1] * _row_sum(coefficients[iy], ix, wx)
                + wy[2] * _row_sum(coefficients[iy + 1], ix, wx) + wy[3] * _row_sum(coefficients[iy + 2], ix, wx))
    return _clamped_sample(coefficients, iy, ix, wy, wx)


@njit(cache=True)
def _clamped_sample(coefficients, iy, ix, wy, wx):
    """The spline at a point whose support leaves the array: indices clamped to its border."""
    height, width = coefficients.shape
    total = 0.0
    for a in range(4):
        r = min(max(iy - 1 + a, 0), height - 1)
        row_sum = 0.0
        for b in range(4):
            row_sum += wx[b] * coefficients[r, min(max(ix - 1 + b, 0), width - 1)]
        total += wy[a] * row_sum
    return total


#: terms of the causal start kept: |z|^HORIZON ~ 1e-23, far below rounding
HORIZON = 40


@njit(cache=True)
def _causal_start_weights(n):
    """Weights w[k] of the causal start c+[0] = sum_k w[k] x[k] of a mirror-extended line of n > 1 samples.

    The extension x[-k] = x[k], x[n-1+k] = x[n-1-k] has period 2n - 2, so
    c+[0] = sum over one period of z^j x[-j] / (1 - z^(2n-2)): x[0] and
    x[n-1] appear once, the others twice (z^k and z^(2n-2-k)). Beyond
    `HORIZON` samples the weights are below rounding and are left out.
    """
    z = POLE
    count = min(n, HORIZON)
    weights = np.empty(count)
    scale = 1.0 / (1.0 - z ** (2 * n - 2))
    for k in range(count):
        if k == 0 or k == n - 1:
            weights[k] = z ** k * scale
        else:
            weights[k] = (z ** k + z ** (2 * n - 2 - k)) * scale
    return weights


@njit(cache=True)
def _prefilter_rows(array):
    """Cubic B-spline prefilter along axis 1, in place (Unser's recursive filter).

    The interpolation condition (c[k-1] + 4 c[k] + c[k+1]) / 6 = x[k] is
    solved by a causal then an anticausal first-order recursion with pole z
    = sqrt(3) - 2 and gain (1 - z)(1 - 1/z) = 6; for the mirror extension the
    anticausal start is z / (z^2 - 1) (z c+[n-2] + c+[n-1]).
    """
    rows, n = array.shape
    if n == 1:
        return
    z = POLE
    weights = _causal_start_weights(n)
    for row in range(rows):
        line = array[row]
        start = 0.0
        for k in range(weights.size):
            start += weights[k] * line[k]
        line[0] = 6.0 * start
        for k in range(1, n):
            line[k] = 6.0 * line[k] + z * line[k - 1]
        line[n - 1] = z / (z * z - 1.0) * (z * line[n - 2] + line[n - 1])
        for k in range(n - 2, -1, -1):
            line[k] = z * (line[k + 1] - line[k])


@njit(cache=True)
def _prefilter_columns(array):
    """As `_prefilter_rows` along axis 0, sweeping whole rows at a time (row-major memory order)."""
    n, columns = array.shape
    if n == 1:
        return
    z = POLE
    weights = _causal_start_weights(n)
    start = np.zeros(columns)
    for k in range(weights.size):
        for j in range(columns):
            start[j] += weights[k] * array[k, j]
    for j in range(columns):
        array[0, j] = 6.0 * start[j]
    for k in range(1, n):
        for j in range(columns):
            array[k, j] = 6.0 * array[k, j] + z * array[k - 1, j]
    for j in range(columns):
        array[n - 1, j] = z / (z * z - 1.0) * (z * array[n - 2, j] + array[n - 1, j])
    for k in range(n - 2, -1, -1):
        for j in range(columns):
            array[k, j] = z * (array[k + 1, j] - array[k, j])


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
    _prefilter_columns(coefficients)
    return coefficients
