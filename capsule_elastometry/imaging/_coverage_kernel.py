"""Numba kernel of `coverage.polygon_coverage` (cell coordinates: cell j spans [j, j + 1))."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _ramp_integral(u):
    """Integral of clip(v, 0, 1) for v from -inf to u."""
    if u <= 0.0:
        return 0.0
    if u <= 1.0:
        return 0.5 * u * u
    return u - 0.5


@njit(cache=True)
def _add_row_segment(row, xa, xb, winding):
    """Add one scan-line piece of an edge, from x = xa to xb, of signed height `winding`."""
    low, high = min(xa, xb), max(xa, xb)
    first = int(math.floor(low))
    if high - low < 1e-12:
        fraction = low - first
        row[first] += winding * (1.0 - fraction)
        row[first + 1] += winding * fraction
        return
    inverse = 1.0 / (high - low)
    previous = 0.0
    for cell in range(first, int(math.floor(high)) + 2):
        # share of the piece's height lying left of the cell's right side
        covered = (_ramp_integral(cell + 1 - low) - _ramp_integral(cell + 1 - high)) * inverse
        row[cell] += winding * (covered - previous)
        previous = covered


@njit(cache=True)
def accumulate(x, y, height, columns):
    """Signed area increments per cell; the cumulative sum along rows is the winding coverage."""
    out = np.zeros((height, columns))
    count = x.size
    for k in range(count):
        x0, y0 = x[k], y[k]
        x1, y1 = x[(k + 1) % count], y[(k + 1) % count]
        if y0 == y1:
            continue
        direction = 1.0
        if y0 > y1:
            x0, y0, x1, y1 = x1, y1, x0, y0
            direction = -1.0
        if y1 <= 0.0 or y0 >= height:
            continue
        slope = (x1 - x0) / (y1 - y0)
        if y0 < 0.0:
            x0 += slope * (0.0 - y0)
            y0 = 0.0
        if y1 > height:
            y1 = float(height)
        xs = x0
        row = int(math.floor(y0))
        while row < height and row < y1:
            dy = min(row + 1.0, y1) - max(float(row), y0)
            xe = xs + slope * dy
            _add_row_segment(out[row], xs, xe, direction * dy)
            xs = xe
            row += 1
    return out


@njit(cache=True)
def coverage_from_increments(increments, first, width):
    """Columns [first, first + width) of the running sums along rows of `accumulate`'s increments, as
    area fractions: |sum| clipped to 1 (numpy's cumsum, abs and clip in one pass, the same arithmetic)."""
    rows, columns = increments.shape
    out = np.empty((rows, width))
    for row in range(rows):
        total = 0.0
        for column in range(min(first + width, columns)):
            total += increments[row, column]
            if column >= first:
                out[row, column - first] = min(abs(total), 1.0)
    return out
