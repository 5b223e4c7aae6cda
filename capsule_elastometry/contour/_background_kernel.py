"""A liquid's polynomial background on the whole pixel grid, compiled (see `background.fit_background`).

In numpy, Horner's rule over a 12-megapixel image made one pass over the array per
multiplication and per addition, and the floor another; the loop writes each pixel once,
with the same operations in the same order.
"""

import numpy as np
from numba import njit


@njit(cache=True)
def polynomial_rows(factors, u, floor):
    """Per row i, the polynomial sum_k factors[i, k] u**k by Horner's rule, at least ``floor``.

    Parameters
    ----------
    factors : ndarray of shape (rows, degree + 1)
        Each row's coefficients of u**0 ... u**degree.
    u : ndarray of shape (columns,)
    floor : float

    Returns
    -------
    ndarray of shape (rows, columns)
    """
    rows, degree = factors.shape[0], factors.shape[1] - 1
    surface = np.empty((rows, u.size))
    for i in range(rows):
        for j in range(u.size):
            value = factors[i, degree]
            for k in range(degree - 1, -1, -1):
                value = value * u[j] + factors[i, k]
            surface[i, j] = floor if value < floor else value
    return surface
