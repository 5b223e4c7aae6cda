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
    """The inward offset ``moved`` of polygon ``(x, y)`` by ``depth`` px with its loops cut out.

    A loop shows as offset edges that run against their polygon edges. About
    each run of them, within 4 ``depth`` + 2 px of arc, the offset edges before
    it are crossed with those after it; the crossing nearest the run on both
    sides replaces the vertices between.
    """
    against = (_next(x) - x) * (_next(moved_x) - moved_x) + (_next(y) - y) * (_next(moved_y) - moved_y) < 0
    if not against.any():
        return moved_x, moved_y
    # start the arrays in the middle of the longest stretch without such edges, so that no run wraps around
    start, stop = max(_runs(np.concatenate([~against, ~against])), key=lambda run: run[1] - run[0])
    shift = ((start + stop) // 2) % x.size
    x, y, moved_x, moved_y, against = (np.roll(values, -shift) for values in (x, y, moved_x, moved_y, against))
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    reach = 4.0 * depth + 2.0
    pieces, end = [], x.size  # vertices [end, ...) are already placed in `pieces`, last run first
    for start, stop in reversed(_runs(against)):
        first = int(np.searchsorted(arc, arc[start] - reach))
        last = min(int(np.searchsorted(arc, arc[stop] + reach, side="right")), end - 1)
        crossing = _nearest_crossing(moved_x[first:start + 1], moved_y[first:start + 1],
                                     moved_x[stop:last + 1], moved_y[stop:last + 1])
        if crossing is None:
            continue
        before, after, cross_x, cross_y = crossing
        after += stop
        pieces.append((np.concatenate([[cross_x], moved_x[after + 1:end]]),
                       np.concatenate([[cross_y], moved_y[after + 1:end]])))
        end = first + before + 1
    pieces.append((moved_x[:end], moved_y[:end]))
    return np.concatenate([px for px, _ in pieces[::-1]]), np.concatenate([py for _, py in pieces[::-1]])


def _runs(flags):
    """(start, stop) of each run of True in a boolean array (not wrapped around)."""
    steps = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(steps == 1), np.flatnonzero(steps == -1)))


def _nearest_crossing(ax, ay, bx, by):
    """Where polyline a crosses polyline b: (edge of a, edge of b, x, y) of the crossing on a's last edge that
    crosses, b's first edge crossing that one; None if they do not cross."""
    a, a_step = np.column_stack([ax[:-1], ay[:-1]]), np.column_stack([np.diff(ax), np.diff(ay)])
    b, b_step = np.column_stack([bx[:-1], by[:-1]]), np.column_stack([np.diff(bx), np.diff(by)])
    denominator = a_step[:, None, 0] * b_step[None, :, 1] - a_step[:, None, 1] * b_step[None, :, 0]
    gap = b[None, :, :] - a[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        along_a = (gap[..., 0] * b_step[None, :, 1] - gap[..., 1] * b_step[None, :, 0]) / denominator
        along_b = (gap[..., 0] * a_step[:, None, 1] - gap[..., 1] * a_step[:, None, 0]) / denominator
    hit = (denominator != 0) & (along_a >= 0) & (along_a <= 1) & (along_b >= 0) & (along_b <= 1)
    if not hit.any():
        return None
    i = int(np.flatnonzero(hit.any(axis=1))[-1])
    j = int(np.flatnonzero(hit[i])[0])
    point = a[i] + along_a[i, j] * a_step[i]
    return i, j, float(point[0]), float(point[1])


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
