"""The interface line's profile with the PSF's own shape, compiled (see `interface.fit_line_shape`).

The scene across the line, at x px from its centre along the downward normal:
each liquid's level on its side of a sharp step at x = 0 (the upper liquid's
for x < 0), and on each side a band of that side's own depth, either a uniform
band of width ``width`` (each node of the fine grid covered in proportion) or a
Gaussian of sd ``width``. The four columns (upper side, lower side, the band on
the upper side, on the lower) are convolved with the line spread of the PSF
(`_edge_profile_kernel.line_spread`, the pixel's width included) on the fine grid
and read at the offsets (linear interpolation); their levels are linear.
"""

import math

import numpy as np
from numba import njit

from ._edge_profile_kernel import convolve_row, fine_nodes, line_spread, read_at

#: band shapes (codes)
UNIFORM, GAUSSIAN = 0, 1


@njit(cache=True)
def _band(shape, width, x, grid):
    """The band's value at node ``x``: the share of the node's cell within the uniform band, or the Gaussian."""
    if shape == UNIFORM:
        low, high = max(x - 0.5 * grid, -0.5 * width), min(x + 0.5 * grid, 0.5 * width)
        return max(high - low, 0.0) / grid
    return math.exp(-0.5 * (x / width) ** 2)


@njit(cache=True)
def line_columns(shape, width, psf, size, at, grid, pixel, airy_x, airy_y):
    """The four columns blurred and read at ``at`` (px from the line's centre): shape (4, len(at))."""
    spread = line_spread(psf, size, grid, pixel, airy_x, airy_y)
    reach = spread.size // 2
    first, last = fine_nodes(at, grid)
    wide = last - first + 1 + 2 * reach
    scene = np.empty((4, wide))
    for j in range(wide):
        index = first - reach + j
        # the step's own node holds the mean over its cell: half of each side
        upper = 1.0 if index < 0 else (0.5 if index == 0 else 0.0)
        band = _band(shape, width, index * grid, grid)
        scene[0, j], scene[1, j] = upper, 1.0 - upper
        scene[2, j], scene[3, j] = band * upper, band * (1.0 - upper)
    blurred = np.zeros((4, last - first + 1))
    for c in range(4):
        convolve_row(scene[c], spread, blurred[c])
    return read_at(blurred, at, grid, first)
