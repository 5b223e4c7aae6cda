"""The liquids' polynomial background on the pixel grid, and the image divided by it, compiled (see
`background.Background.divide`).

In numpy, Horner's rule over a 12-megapixel image made one pass over the array per
multiplication and per addition, the floor another, joining the two liquids' surfaces
another and the division one more; the loop writes each pixel of both results once, with
the same operations in the same order.
"""

from numba import njit


@njit(cache=True)
def _surface(factors, i, u):
    """Row ``i``'s polynomial of ``factors`` at ``u`` (Horner's rule)."""
    degree = factors.shape[1] - 1
    value = factors[i, degree]
    for k in range(degree - 1, -1, -1):
        value = value * u + factors[i, k]
    return value


@njit(cache=True)
def divide_rows(image, upper, lower, u, heights, floor, top, field, divided):
    """Write rows ``top`` ... of the background field (each pixel its liquids' polynomials by the share of its area
    on either side of the line, at least ``floor``) and of ``image`` divided by it.

    Parameters
    ----------
    image : ndarray of shape (rows, columns)
        The image's rows from ``top`` on.
    upper, lower : ndarray of shape (rows, degree + 1)
        Those rows' coefficients of u**0 ... u**degree, of the liquid above and of the one below the line.
    u : ndarray of shape (columns,)
    heights : ndarray of shape (columns,)
        The line's y in each column. Pixel (row, column) spans row - 0.5 ... row + 0.5: the share
        row + 0.5 - height of it (clipped to 0 ... 1) lies below the line and takes ``lower``, the rest ``upper``;
        the row the line crosses mixes the two, so that the field steps where the line is, not at a pixel's edge.
    floor : float
    top : int
        The image row of the arrays' first row.
    field, divided : ndarray of shape (rows, columns)
        Written in place.
    """
    rows, columns = image.shape
    for i in range(rows):
        for j in range(columns):
            below = top + i + 0.5 - heights[j]
            if below >= 1.0:
                value = _surface(lower, i, u[j])
            elif below > 0.0:
                value = below * _surface(lower, i, u[j]) + (1.0 - below) * _surface(upper, i, u[j])
            else:
                value = _surface(upper, i, u[j])
            value = floor if value < floor else value
            field[i, j] = value
            divided[i, j] = image[i, j] / value
