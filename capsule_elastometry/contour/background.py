"""The bright background: a smooth illumination field per liquid, fitted robustly.

The two liquids may differ in gray level, so the image above and below the
interface line get separate low-order polynomial surfaces in x and y, fitted
on a coarse grid of pixels away from the line and the capsule with iterative
rejection of outliers (specks, the capsule before it is known). The result has
a sharp step at the line; dividing the image by it gives a transmission-like
image, 1 on the background, the same whatever the lighting.
"""

from __future__ import annotations

import math

import numpy as np

from ._background_kernel import polynomial_rows

#: grid step of the pixels the surfaces are fitted to, px
GRID_STEP = 4
#: polynomial degree in x and y together
DEGREE = 2


def fit_background(image, line, excluded=None, band=8.0, degree=DEGREE):
    """Background surfaces of the two liquids, each the shape of the image.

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
    upper, lower : ndarray of shape (height, width), float64
        Each liquid's surface evaluated over the whole image (`join` makes the
        field of both, each on its side of the line).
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
    floor = 1e-12 * max(float(np.max(image)), 1.0)
    surfaces = []
    for lower in (False, True):
        chosen = usable & ((side > 0) == lower)
        coefficients = _robust_surface(grid_x[chosen], grid_y[chosen], values[chosen], image.shape, degree)
        if coefficients is None:
            coefficients = _robust_surface(grid_x[usable], grid_y[usable], values[usable], image.shape, degree)
        if coefficients is None:
            coefficients = np.zeros((degree + 1) * (degree + 2) // 2)
            coefficients[0] = float(np.median(image))
        surfaces.append(_evaluate(coefficients, image.shape, degree, floor))
    upper, lower = surfaces
    return upper, lower


def join(upper, lower, line):
    """The upper liquid's surface above the line and the lower one's below it (on the line: the upper one).

    Parameters
    ----------
    upper, lower : ndarray of shape (height, width)
    line : InterfaceLine

    Returns
    -------
    ndarray of shape (height, width)
    """
    rows, columns = upper.shape
    heights = line.y_at(np.arange(columns))
    if not np.all(np.isfinite(heights)):
        return np.where(line.below(upper.shape), lower, upper)
    # rows at or above the line's highest point lie above it in every column, rows below its lowest point below:
    # only the rows between need the per-pixel comparison
    top = int(np.clip(math.floor(heights.min()) + 1, 0, rows))
    bottom = int(np.clip(math.floor(heights.max()) + 1, top, rows))
    joined = np.empty_like(upper)
    joined[:top] = upper[:top]
    joined[bottom:] = lower[bottom:]
    between = line.below((bottom - top, columns), origin=(0, top))
    joined[top:bottom] = np.where(between, lower[top:bottom], upper[top:bottom])
    return joined


def _evaluate(coefficients, shape, degree, floor):
    """The polynomial on the whole pixel grid, at least ``floor``: per row, a polynomial in x by Horner's rule."""
    rows, columns = shape
    u = (np.arange(columns, dtype=float) - columns / 2) / max(columns, 1)
    v = (np.arange(rows, dtype=float) - rows / 2) / max(rows, 1)
    weights = np.zeros((degree + 1, degree + 1))  # weights[j, i] multiplies v**j u**i
    index = 0
    for i in range(degree + 1):
        for j in range(degree + 1 - i):
            weights[j, i] = coefficients[index]
            index += 1
    factors = v[:, None] ** np.arange(degree + 1) @ weights  # factors[:, i] multiplies u**i
    return polynomial_rows(np.ascontiguousarray(factors), u, floor)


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
