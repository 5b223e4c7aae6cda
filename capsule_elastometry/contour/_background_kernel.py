"""The liquids' polynomial background on the pixel grid, and the image divided by it, compiled (see
`background.Background.divide`).

In numpy, Horner's rule over a 12-megapixel image made one pass over the array per
multiplication and per addition, the floor another, joining the two liquids' surfaces
another and the division one more; the loop writes each pixel of both results once, with
the same operations in the same order.
"""

from numba import njit


@njit(cache=True)
def divide_rows(image, upper, lower, u, heights, floor, top, field, divided):
    """Write rows ``top`` ... of the background field (each pixel its liquid's polynomial, at least ``floor``) and
    of ``image`` divided by it.

    Parameters
    ----------
    image : ndarray of shape (rows, columns)
        The image's rows from ``top`` on.
    upper, lower : ndarray of shape (rows, degree + 1)
        Those rows' coefficients of u**0 ... u**degree, of the liquid above and of the one below the line.
    u : ndarray of shape (columns,)
    heights : ndarray of shape (columns,)
        The line's y in each column: pixels of image rows below it (top + row > height) take ``lower``.
    floor : float
    top : int
        The image row of the arrays' first row.
    field, divided : ndarray of shape (rows, columns)
        Written in place.
    """
    rows, columns = image.shape
    degree = upper.shape[1] - 1
    for i in range(rows):
        for j in range(columns):
            factors = lower if top + i > heights[j] else upper
            value = factors[i, degree]
            for k in range(degree - 1, -1, -1):
                value = value * u[j] + factors[i, k]
            value = floor if value < floor else value
            field[i, j] = value
            divided[i, j] = image[i, j] / value
