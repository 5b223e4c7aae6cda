"""The crossing of each profile's mid level nearest to offset 0, compiled (see `edges.crossings`).

In numpy the search built six temporaries of the profiles' size (~1.5 million
samples a megapixel image) per call; the loop reads each sample once.
"""

import math

import numpy as np
from numba import njit

from .spline_sampling import _sample


@njit(cache=True)
def nearest_crossings(profiles, offsets, middle, direction, low, high):
    """Offset of the upward crossing of ``middle`` nearest to 0 in each row, within [low, high] (inf if none).

    Parameters
    ----------
    profiles : ndarray of shape (M, K)
        Values at ``offsets`` (shape (K,), increasing, px).
    middle, direction : ndarray of shape (M,)
        Each row's mid level, and +1 (-1) where the profile rises (falls) through it.
    low, high : float
        The crossing's interval [offsets[k], offsets[k + 1]] must lie within [low, high] (1e-9 px slack).

    Returns
    -------
    ndarray of shape (M,)
        Linear interpolation between the samples either side; inf where no crossing.
    """
    rows, count = profiles.shape
    found = np.full(rows, np.inf)
    for m in range(rows):
        nearest = np.inf
        for k in range(count - 1):
            if not (offsets[k] >= low - 1e-9 and offsets[k + 1] <= high + 1e-9):
                continue
            first = (profiles[m, k] - middle[m]) * direction[m]
            second = (profiles[m, k + 1] - middle[m]) * direction[m]
            if first < 0 and second >= 0:
                position = offsets[k] + first / (first - second) * (offsets[k + 1] - offsets[k])
                if math.fabs(position) < nearest:
                    nearest = math.fabs(position)
                    found[m] = position
    return found


@njit(cache=True)
def crossings_on_normals(coefficients, x, y, normal_x, normal_y, offsets, origin_x, origin_y, inner, outer,
                         low, high, weak):
    """`edges.crossings` of the spline's profiles along the normals, sampling only what the search reads.

    The same numbers as sampling every offset (`spline_sampling.sample_on_normals`)
    and searching the profiles (`nearest_crossings`), bit for bit: each row's
    levels are the means of its samples at ``inner`` and ``outer`` (summed in
    order, as numpy sums fewer than 8 values), and its intervals are searched
    nearest to offset 0 first, up to the first whose near end lies beyond the
    nearest crossing found. The outline's refinement reads ~15 of ~70 samples a
    profile this way.

    Parameters
    ----------
    coefficients, x, y, normal_x, normal_y, offsets, origin_x, origin_y
        As `spline_sampling.sample_on_normals`.
    inner, outer : ndarray of int
        Indices of the offsets whose samples give the inside and outside levels.
    low, high : float
        As `nearest_crossings`.
    weak : float
        Rows whose levels differ by less have no crossing.

    Returns
    -------
    ndarray of shape (M,)
        The crossing's offset, px; NaN where there is none or the row is weak.
    """
    count = offsets.size
    order, near_end = _intervals_by_distance(offsets, low, high)
    found = np.full(x.size, np.nan)
    values = np.empty(count)
    sampled = np.zeros(count, np.bool_)
    for m in range(x.size):
        sampled[:] = False
        level_in = _mean_level(coefficients, x[m], y[m], normal_x[m], normal_y[m], offsets, origin_x, origin_y,
                               inner, values, sampled)
        level_out = _mean_level(coefficients, x[m], y[m], normal_x[m], normal_y[m], offsets, origin_x, origin_y,
                                outer, values, sampled)
        if math.fabs(level_out - level_in) < weak:
            continue
        middle = 0.5 * (level_in + level_out)
        direction = 1.0 if level_out > level_in else -1.0
        nearest, best, best_k = np.inf, np.nan, count
        for j in range(order.size):
            if near_end[j] > nearest + 1e-9:  # every later interval lies farther out than the crossing found
                break
            k = order[j]
            first = (_value(coefficients, x[m], y[m], normal_x[m], normal_y[m], offsets, origin_x, origin_y, k,
                            values, sampled) - middle) * direction
            second = (_value(coefficients, x[m], y[m], normal_x[m], normal_y[m], offsets, origin_x, origin_y, k + 1,
                             values, sampled) - middle) * direction
            if first < 0 and second >= 0:
                position = offsets[k] + first / (first - second) * (offsets[k + 1] - offsets[k])
                distance = math.fabs(position)
                # a tie goes to the lower interval, as the search over all of them in order gives it
                if distance < nearest or (distance == nearest and k < best_k):
                    nearest, best, best_k = distance, position, k
        found[m] = best
    return found


@njit(cache=True)
def _intervals_by_distance(offsets, low, high):
    """The intervals [offsets[k], offsets[k + 1]] within [low, high], nearest to 0 first, and their near ends' |offset|."""
    usable = np.flatnonzero((offsets[:-1] >= low - 1e-9) & (offsets[1:] <= high + 1e-9))
    near = np.where((offsets[usable] <= 0.0) & (offsets[usable + 1] >= 0.0), 0.0,
                    np.minimum(np.abs(offsets[usable]), np.abs(offsets[usable + 1])))
    ranked = np.argsort(near, kind="mergesort")
    return usable[ranked], near[ranked]


@njit(cache=True, inline="always")
def _value(coefficients, x, y, normal_x, normal_y, offsets, origin_x, origin_y, k, values, sampled):
    """The profile's sample k, computed on first use (as `sample_on_normals` computes it)."""
    if not sampled[k]:
        values[k] = _sample(coefficients, y + offsets[k] * normal_y - origin_y, x + offsets[k] * normal_x - origin_x)
        sampled[k] = True
    return values[k]


@njit(cache=True, inline="always")
def _mean_level(coefficients, x, y, normal_x, normal_y, offsets, origin_x, origin_y, chosen, values, sampled):
    """Mean of the profile's samples at the indices ``chosen``."""
    total = _value(coefficients, x, y, normal_x, normal_y, offsets, origin_x, origin_y, chosen[0], values, sampled)
    for k in chosen[1:]:
        total += _value(coefficients, x, y, normal_x, normal_y, offsets, origin_x, origin_y, k, values, sampled)
    return total / chosen.size
