"""The liquids' polynomial background on the whole pixel grid, and the image divided by it, compiled (see
`background.Background.divide`).

In numpy, Horner's rule over a 12-megapixel image made one pass over the array per
multiplication and per addition, the floor another, joining the two liquids' surfaces
another and the division one more; the loop writes each pixel of both results once, with
the same operations in the same order.
"""

import numpy as np
from numba import njit


@njit(cache=True)
def divided_by_surfaces(image, upper, lower, u, heights, floor):
    """The background field (each pixel its liquid's polynomial, at least ``floor``) and ``image`` divided by it.

    Parameters
    ----------
    image : ndarray of shape (rows, columns)
    upper, lower : ndarray of shape (rows, degree + 1)
        Each row's coefficients of u**0 ... u**degree, of the liquid above and of the one below the line.
    u : ndarray of shape (columns,)
    heights : ndarray of shape (columns,)
        The line's y in each column: pixels of rows below it (row > height) take ``lower``.
    floor : float

    Returns
    -------
    field, divided : ndarray of shape (rows, columns)
    """
    rows, columns = image.shape
    degree = upper.shape[1] - 1
    field, divided = np.empty((rows, columns)), np.empty((rows, columns))
    for i in range(rows):
        for j in range(columns):
            factors = lower if i > heights[j] else upper
            value = factors[i, degree]
            for k in range(degree - 1, -1, -1):
                value = value * u[j] + factors[i, k]
            value = floor if value < floor else value
            field[i, j] = value
            divided[i, j] = image[i, j] / value
    return field, divided
