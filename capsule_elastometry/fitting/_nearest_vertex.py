"""The nearest vertex of a polyline to each of many points, exact, compiled (a uniform grid of cells).

The fit asks it for every extracted outline point at every evaluation (~4,000
points against ~7,500 model vertices); a k-d tree is built anew each time and
costs three times as much, and importing scipy.spatial costs more still.
"""

import math

import numpy as np
from numba import njit


def nearest_vertices(vertex_x, vertex_y, point_x, point_y):
    """Index of each point's nearest vertex (on a tie, the lowest index).

    Parameters
    ----------
    vertex_x, vertex_y : ndarray of shape (M,)
    point_x, point_y : ndarray of shape (N,)

    Returns
    -------
    ndarray of int, shape (N,)
    """
    vertex_x, vertex_y = np.ascontiguousarray(vertex_x, float), np.ascontiguousarray(vertex_y, float)
    # about one vertex per cell, so the grid costs no more than the vertices (a flat box: cells along it)
    width, height = float(np.ptp(vertex_x)), float(np.ptp(vertex_y))
    cell = max(math.sqrt(width * height / vertex_x.size), (width + height) / vertex_x.size, 1e-9)
    return _nearest(vertex_x, vertex_y, np.ascontiguousarray(point_x, float), np.ascontiguousarray(point_y, float),
                    cell)


@njit(cache=True)
def _cell_members(vertex_x, vertex_y, left, top, cell, rows, columns):
    """Vertices sorted by cell: (starts, members), the vertices of cell c being members[starts[c]:starts[c + 1]]."""
    count = vertex_x.size
    cell_of = np.empty(count, np.int64)
    starts = np.zeros(rows * columns + 1, np.int64)
    for k in range(count):
        row = min(int((vertex_y[k] - top) / cell), rows - 1)
        cell_of[k] = row * columns + min(int((vertex_x[k] - left) / cell), columns - 1)
        starts[cell_of[k] + 1] += 1
    for c in range(rows * columns):
        starts[c + 1] += starts[c]
    filled = starts[:-1].copy()
    members = np.empty(count, np.int64)
    for k in range(count):
        members[filled[cell_of[k]]] = k
        filled[cell_of[k]] += 1
    return starts, members


@njit(cache=True)
def _nearest(vertex_x, vertex_y, point_x, point_y, cell):
    """`nearest_vertices` on a grid of ``cell`` px: rings of cells around each point's own until none can be nearer."""
    left, top = vertex_x.min(), vertex_y.min()
    columns = int((vertex_x.max() - left) / cell) + 1
    rows = int((vertex_y.max() - top) / cell) + 1
    starts, members = _cell_members(vertex_x, vertex_y, left, top, cell, rows, columns)
    nearest = np.empty(point_x.size, np.int64)
    for n in range(point_x.size):
        x, y = point_x[n], point_y[n]
        home_x = min(max(int(math.floor((x - left) / cell)), 0), columns - 1)
        home_y = min(max(int(math.floor((y - top) / cell)), 0), rows - 1)
        best, best_d2, ring = -1, np.inf, 0
        while True:
            for gy in range(max(home_y - ring, 0), min(home_y + ring, rows - 1) + 1):
                # the ring's cells: a whole row at its top and bottom, its two ends in between
                step = 1 if ring == 0 or abs(gy - home_y) == ring else 2 * ring
                for gx in range(home_x - ring, home_x + ring + 1, step):
                    if 0 <= gx < columns:
                        c = gy * columns + gx
                        for m in range(starts[c], starts[c + 1]):
                            k = members[m]
                            d2 = (vertex_x[k] - x) ** 2 + (vertex_y[k] - y) ** 2
                            if d2 < best_d2 or (d2 == best_d2 and k < best):
                                best, best_d2 = k, d2
            # a vertex not seen yet lies outside the square of cells searched, at least `reach` away
            reach = min(x - (left + (home_x - ring) * cell), left + (home_x + ring + 1) * cell - x,
                        y - (top + (home_y - ring) * cell), top + (home_y + ring + 1) * cell - y)
            everything = (home_x - ring <= 0 and home_y - ring <= 0 and home_x + ring >= columns - 1
                          and home_y + ring >= rows - 1)
            if best >= 0 and (everything or (reach > 0 and best_d2 <= reach * reach)):
                break
            ring += 1
        nearest[n] = best
    return nearest
