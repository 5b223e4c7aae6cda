"""Exact area coverage of polygons on the pixel grid.

PIXEL CONVENTION (used by every imaging module of this package)
---------------------------------------------------------------
**x points right (column index), y points down (row index), and pixel centres
sit at integer coordinates**: pixel ``image[i, j]`` is the unit square
``j - 0.5 <= x < j + 0.5``, ``i - 0.5 <= y < i + 0.5``. A polygon with corners
(-0.5, -0.5) and (0.5, 0.5) covers exactly pixel ``[0, 0]``.

`polygon_coverage` returns, for every pixel, the exact fraction of its area
inside a polygon (nonzero winding, any orientation), the area-averaged
anti-aliasing a camera pixel performs. It accumulates, edge by edge, the
signed area each edge adds to the cells of a scan line and integrates along
the row (the accumulation rasteriser of font renderers); the area is exact
for straight edges up to rounding.
"""

from __future__ import annotations

import math

import numpy as np


def polygon_coverage(x, y, shape) -> np.ndarray:
    """Fraction of each pixel's area inside a closed polygon.

    Parameters
    ----------
    x, y : array_like of shape (N,)
        Vertices in px (pixel convention of this module: x right, y down,
        pixel centres at integers). The polygon is closed implicitly (the last
        vertex joins the first); it may extend beyond the image.
    shape : tuple of int
        ``(height, width)`` of the image in px.

    Returns
    -------
    ndarray of shape (height, width), float64
        Coverage in [0, 1].
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.float64)
    if x.ndim != 1 or x.shape != y.shape:
        raise ValueError(f"`x` and `y` must be 1-D arrays of one length, got shapes {x.shape} and {y.shape}")
    if x.size < 3:
        raise ValueError(f"a polygon needs at least 3 vertices, got {x.size}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("`x` and `y` must be finite")
    height, width = (int(n) for n in shape)
    if height < 1 or width < 1:
        raise ValueError(f"`shape` must be positive, got {shape}")
    # cell coordinates: pixel j spans [j, j + 1) there
    cell_x, cell_y = x + 0.5, y + 0.5
    offset = int(math.floor(min(cell_x.min(), 0.0))) - 1
    columns = int(math.ceil(max(cell_x.max(), width))) - offset + 3
    from ._coverage_kernel import accumulate, coverage_from_increments
    return coverage_from_increments(accumulate(cell_x - offset, cell_y, height, columns), -offset, width)
