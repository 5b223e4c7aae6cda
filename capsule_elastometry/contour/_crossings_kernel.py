"""The crossing of each profile's mid level nearest to offset 0, compiled (see `edges.crossings`).

In numpy the search built six temporaries of the profiles' size (~1.5 million
samples a megapixel image) per call; the loop reads each sample once.
"""

import math

import numpy as np
from numba import njit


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
