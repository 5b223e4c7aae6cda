"""The bright background: a smooth illumination field per liquid, fitted robustly.

The two liquids may differ in gray level, so the image above and below the
interface line get separate low-order polynomial surfaces in x and y, fitted
on a coarse grid of pixels away from the line and the capsule with iterative
rejection of outliers (specks, the capsule before it is known). The result has
a sharp step at the line; dividing the image by it gives a transmission-like
image, 1 on the background, the same whatever the lighting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._background_kernel import divide_rows

#: grid step of the pixels the surfaces are fitted to, px
GRID_STEP = 4
#: polynomial degree in x and y together
DEGREE = 2


@dataclass(frozen=True)
class Background:
    """The two liquids' fitted surfaces over an image's pixel grid (`fit_background`), evaluated where used.

    Attributes
    ----------
    upper, lower : ndarray of shape (rows, degree + 1)
        Each row's coefficients of the polynomial in u (the column, centred and scaled), per liquid.
    u : ndarray of shape (columns,)
    floor : float
        The lowest value a surface takes (it divides the image).
    """

    upper: np.ndarray
    lower: np.ndarray
    u: np.ndarray
    floor: float

    def divide(self, image, line):
        """The field (the upper liquid's surface above ``line``, the lower one's below it) and ``image`` divided
        by it.

        A pixel the line crosses takes the two surfaces by the shares of its height above and below the line
        in its column (`_background_kernel.divide_rows`).

        Returns
        -------
        field, divided : ndarray of shape (height, width), float64
        """
        field, divided = np.empty(image.shape), np.empty(image.shape)
        divide_rows(image, self.upper, self.lower, self.u, self._heights(line), self.floor, 0, field, divided)
        return field, divided

    def divided(self, image, line=None, out=None):
        """`divide`'s ``divided`` alone (``image`` divided by the upper liquid's surface everywhere without a
        line), the field itself not kept; written to ``out`` (float64, the image's shape) if given."""
        divided = np.empty(image.shape) if out is None else out
        # the kernel writes each pixel's field value, then its quotient, to the same array
        divide_rows(image, self.upper, self.lower, self.u, self._heights(line), self.floor, 0, divided, divided)
        return divided

    def redivide(self, image, field, divided, before, line):
        """`divide`'s ``field`` and ``divided`` of the line ``before`` made those of ``line``, in place.

        Only the rows between the two lines' highest and lowest points can differ; only those are written.
        """
        heights = self._heights(line)
        both = np.concatenate([self._heights(before), heights])
        rows = image.shape[0]
        top, bottom = 0, rows
        if np.all(np.isfinite(both)):
            # the rows a line crosses (y - 0.5 ... y + 0.5 holds the line) mix the two surfaces
            top = int(np.clip(np.floor(np.min(both) + 0.5), 0, rows))
            bottom = int(np.clip(np.floor(np.max(both) + 0.5) + 1, top, rows))
        part = slice(top, bottom)
        divide_rows(image[part], self.upper[part], self.lower[part], self.u, heights, self.floor, top, field[part],
                    divided[part])

    def _heights(self, line):
        """The line's y in each column (+inf without a line: every pixel above it)."""
        columns = self.u.size
        return np.full(columns, np.inf) if line is None else np.asarray(line.y_at(np.arange(columns)), float)


def fit_background(image, line, excluded=None, band=8.0, degree=DEGREE):
    """Background surfaces of the two liquids, fitted on a grid of the image's pixels.

    Parameters
    ----------
    image : ndarray of shape (height, width)
    line : InterfaceLine
        Separates the two liquids; pixels within ``band`` px of it are not used.
    excluded : ndarray of bool, shape (height, width), optional
        Pixels not to use (the capsule and its surroundings).
    band : float
        Half-width of the strip around the line left out, px.
    degree : int

    Returns
    -------
    Background
        Each liquid's surface over the whole image (`Background.divide` joins them along a line).
    """
    rows, columns = image.shape
    # about 20,000 fitting points whatever the image size
    step = max(GRID_STEP, int(np.sqrt(rows * columns / 20000)))
    grid_y, grid_x = np.mgrid[step // 2:rows:step, step // 2:columns:step]
    grid_x, grid_y = grid_x.ravel(), grid_y.ravel()
    values = image[grid_y, grid_x]
    side = line.offset(grid_x, grid_y)
    usable = np.abs(side) > band
    if excluded is not None:
        usable &= ~excluded[grid_y, grid_x]
    surfaces = []
    for lower in (False, True):
        chosen = usable & ((side > 0) == lower)
        coefficients = _robust_surface(grid_x[chosen], grid_y[chosen], values[chosen], image.shape, degree)
        if coefficients is None:
            coefficients = _robust_surface(grid_x[usable], grid_y[usable], values[usable], image.shape, degree)
        if coefficients is None:
            coefficients = np.zeros((degree + 1) * (degree + 2) // 2)
            coefficients[0] = float(np.median(image))
        surfaces.append(_row_factors(coefficients, rows, degree))
    u = (np.arange(columns, dtype=float) - columns / 2) / max(columns, 1)
    return Background(*surfaces, u, 1e-12 * max(float(np.max(image)), 1.0))


def _row_factors(coefficients, rows, degree):
    """Each row's coefficients of u**0 ... u**degree of the polynomial in (u, v), shape (rows, degree + 1)."""
    v = (np.arange(rows, dtype=float) - rows / 2) / max(rows, 1)
    weights = np.zeros((degree + 1, degree + 1))  # weights[j, i] multiplies v**j u**i
    index = 0
    for i in range(degree + 1):
        for j in range(degree + 1 - i):
            weights[j, i] = coefficients[index]
            index += 1
    return np.ascontiguousarray(v[:, None] ** np.arange(degree + 1) @ weights)


def _design(x, y, shape, degree):
    rows, columns = shape
    u = (np.asarray(x, float) - columns / 2) / max(columns, 1)
    v = (np.asarray(y, float) - rows / 2) / max(rows, 1)
    return np.column_stack([u**i * v**j for i in range(degree + 1) for j in range(degree + 1 - i)])


def _robust_surface(x, y, values, shape, degree):
    """Least squares with rejection of dark outliers and of bright ones beyond 4 sd."""
    terms = (degree + 1) * (degree + 2) // 2
    if values.size < 3 * terms:
        return None
    design = _design(x, y, shape, degree)
    keep = np.ones(values.size, bool)
    # a plain median start keeps a large dark capsule from tilting the first fit
    keep &= values >= np.median(values) - 0.5 * (np.median(values) - np.min(values))
    coefficients = None
    for _ in range(6):
        if np.sum(keep) < 3 * terms:
            break
        chosen = design[keep]
        # normal equations: the design is small (<= 10 columns of centred, scaled monomials) and well conditioned
        coefficients = np.linalg.solve(chosen.T @ chosen, chosen.T @ values[keep])
        residual = values - design @ coefficients
        # residuals within 0.1% of the level are never outliers (noise-free, quantised images)
        spread = 1.4826 * np.median(np.abs(residual[keep])) + 1e-3 * abs(float(np.median(values[keep])))
        keep = (residual > -3.0 * spread) & (residual < 4.0 * spread)
    return coefficients
