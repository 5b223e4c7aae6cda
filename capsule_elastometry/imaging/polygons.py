"""Geometry of closed polygons in image px: orientation, offset curves, signed distances.

Pixel convention as in `coverage` (x right, y down, pixel centres at integers).
"""

from __future__ import annotations

import numpy as np


def signed_area(x, y) -> float:
    """Shoelace area (positive for counter-clockwise in x-right, y-up axes)."""
    return 0.5 * float(np.sum(x * _next(y) - _next(x) * y))


def _next(values):
    """Each vertex's successor around the closed polygon (``np.roll(values, -1)``, without its overhead)."""
    return np.concatenate([values[1:], values[:1]])


def _previous(values):
    """Each vertex's predecessor around the closed polygon (``np.roll(values, 1)``)."""
    return np.concatenate([values[-1:], values[:-1]])


def offset_polygon(x, y, distance):
    """Move every vertex of a closed polygon along its outward normal by ``distance`` px (< 0: inward).

    Normals are those of the chord between the two neighbouring vertices, so a
    kink gets the bisecting direction. Moved inward past a corner (a membrane's
    kink, or a bend sharper than ``-distance``), the two sides' offsets cross
    and run on into a loop beyond each other; the loop is cut at that crossing
    (`_without_loops`), so the curve is the inner parallel curve, every vertex
    ``-distance`` from the polygon: a rim drawn inside is the union of the walls'
    bands, as a wall seen in projection is dark wherever it lies within the rim's
    width. (Left in, the loop drew a bright wedge into the dark corner of a
    membrane's rim wider than ~8 px, which the extractor followed ~12 px in.)
    Outward moves are not cut (rims are drawn inward).
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    tx, ty = _next(x) - _previous(x), _next(y) - _previous(y)
    norm = np.maximum(np.hypot(tx, ty), 1e-300)
    # counter-clockwise on screen has a negative shoelace area in (x, y down); outward is then (-ty, tx)
    orientation = np.sign(signed_area(x, y))
    nx, ny = orientation * ty / norm, -orientation * tx / norm
    moved_x, moved_y = x + distance * nx, y + distance * ny
    if distance >= 0:
        return moved_x, moved_y
    return _without_loops(x, y, moved_x, moved_y, -distance)


def _without_loops(x, y, moved_x, moved_y, depth):
    """The inward offset ``moved`` of polygon ``(x, y)`` by ``depth`` px with its loops cut out
    (`_polygon_kernel.without_loops`, within 4 ``depth`` + 2 px of arc about each loop's reversed edges)."""
    from ._polygon_kernel import without_loops

    return without_loops(x, y, moved_x, moved_y, 4.0 * depth + 2.0)


def signed_distance(x, y, outline_x, outline_y) -> np.ndarray:
    """Signed distance of points from a closed polygon, px: positive outside.

    Parameters
    ----------
    x, y : ndarray of shape (M,)
        Points, px.
    outline_x, outline_y : ndarray of shape (N,)
        Closed polygon (densely sampled: the nearest point is searched on the
        segments next to the nearest few vertices).
    """
    from scipy.spatial import cKDTree

    x, y = np.asarray(x, float), np.asarray(y, float)
    vertices = np.column_stack([outline_x, outline_y])
    count = len(vertices)
    _, nearest = cKDTree(vertices).query(np.column_stack([x, y]), k=min(4, count))
    nearest = np.atleast_2d(nearest.T).T
    best = np.full(x.shape, np.inf)
    sign = np.ones(x.shape)
    orientation = np.sign(signed_area(outline_x, outline_y))
    for column in range(nearest.shape[1]):
        for start in (nearest[:, column] - 1, nearest[:, column]):
            a = vertices[start % count]
            b = vertices[(start + 1) % count]
            edge = b - a
            length2 = np.maximum(np.sum(edge**2, axis=1), 1e-300)
            t = np.clip(((x - a[:, 0]) * edge[:, 0] + (y - a[:, 1]) * edge[:, 1]) / length2, 0.0, 1.0)
            dx, dy = x - (a[:, 0] + t * edge[:, 0]), y - (a[:, 1] + t * edge[:, 1])
            distance = np.hypot(dx, dy)
            cross = edge[:, 0] * dy - edge[:, 1] * dx
            closer = distance < best
            best = np.where(closer, distance, best)
            # counter-clockwise on screen (y down) means negative signed area; outside is then cross > 0
            sign = np.where(closer, np.where(cross * -orientation >= 0, 1.0, -1.0), sign)
    return sign * best
