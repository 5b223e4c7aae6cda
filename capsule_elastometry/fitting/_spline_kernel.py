"""A not-a-knot cubic spline through (x, y) columns, evaluated at sorted points, compiled.

The same spline as ``scipy.interpolate.CubicSpline(x, y)`` (its default boundary
condition), to rounding: the knot slopes solve the tridiagonal system that scipy
solves, and each interval is the cubic Hermite polynomial of its end values and
slopes. scipy's class spends ~1 ms a call checking its input, and the fit builds
two splines for every model outline it evaluates (~25 a fit).
"""

import numpy as np
from numba import njit


@njit(cache=True)
def knot_slopes(x, y):
    """dy/dx at the knots of the not-a-knot cubic spline through (x, y): shape of ``y`` (N, C), N >= 2.

    Two knots give the line through them and three the parabola, as in scipy.
    """
    n, columns = y.shape
    dx = x[1:] - x[:-1]
    slope = (y[1:] - y[:-1]) / dx.reshape(-1, 1)
    if n == 2:
        return np.vstack((slope, slope))
    if n == 3:
        curvature = (slope[1] - slope[0]) / (x[2] - x[0])  # half the parabola's second derivative
        out = np.empty((3, columns))
        out[0] = slope[0] - curvature * dx[0]
        out[1] = slope[0] + curvature * dx[0]
        out[2] = slope[1] + curvature * dx[1]
        return out
    lower, diagonal, upper = np.zeros(n), np.zeros(n), np.zeros(n)
    rhs = np.zeros((n, columns))
    for i in range(1, n - 1):
        lower[i], diagonal[i], upper[i] = dx[i], 2.0 * (dx[i - 1] + dx[i]), dx[i - 1]
        rhs[i] = 3.0 * (dx[i] * slope[i - 1] + dx[i - 1] * slope[i])
    # not-a-knot: the third derivative is continuous at the second and the last but one knot
    span = x[2] - x[0]
    diagonal[0], upper[0] = dx[1], span
    rhs[0] = ((dx[0] + 2.0 * span) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / span
    span = x[n - 1] - x[n - 3]
    lower[n - 1], diagonal[n - 1] = span, dx[n - 3]
    rhs[n - 1] = (dx[n - 2] ** 2 * slope[n - 3] + (2.0 * span + dx[n - 2]) * dx[n - 3] * slope[n - 2]) / span
    return _tridiagonal_solve(lower, diagonal, upper, rhs)


@njit(cache=True)
def _tridiagonal_solve(lower, diagonal, upper, rhs):
    """Solve the tridiagonal system (row i: lower[i] u[i-1] + diagonal[i] u[i] + upper[i] u[i+1]) by elimination."""
    n = diagonal.size
    d = diagonal.copy()
    b = rhs.copy()
    for i in range(1, n):
        factor = lower[i] / d[i - 1]
        d[i] -= factor * upper[i - 1]
        b[i] -= factor * b[i - 1]
    out = np.empty_like(b)
    out[n - 1] = b[n - 1] / d[n - 1]
    for i in range(n - 2, -1, -1):
        out[i] = (b[i] - upper[i] * out[i + 1]) / d[i]
    return out


@njit(cache=True)
def evaluate_spline(x, y, slopes, at):
    """The cubic Hermite interpolant of (x, y, slopes) at the increasing points ``at``: shape (len(at), C)."""
    n, columns = y.shape
    out = np.empty((at.size, columns))
    i = 0
    for k in range(at.size):
        while i < n - 2 and at[k] > x[i + 1]:
            i += 1
        h = x[i + 1] - x[i]
        t = at[k] - x[i]
        for c in range(columns):
            secant = (y[i + 1, c] - y[i, c]) / h
            c2 = (3.0 * secant - 2.0 * slopes[i, c] - slopes[i + 1, c]) / h
            c3 = (slopes[i, c] + slopes[i + 1, c] - 2.0 * secant) / (h * h)
            out[k, c] = y[i, c] + t * (slopes[i, c] + t * (c2 + t * c3))
    return out
