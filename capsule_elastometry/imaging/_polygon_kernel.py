"""Numba kernel of `polygons.offset_polygon`'s loop cutting: an inward offset polygon without its loops.

In numpy each corner's crossing search was a dozen small array operations
(~0.1 ms a corner); a contact fit draws its band's inner edge ~50 times, each
with three corners, which made it a tenth of a 1-megapixel frame's extraction.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def without_loops(x, y, moved_x, moved_y, reach):
    """The offset polygon ``moved`` of the closed polygon ``(x, y)`` with its loops cut out.

    A loop shows as offset edges that run against their polygon edges. About
    each run of them, within ``reach`` px of arc of the polygon, the offset
    edges before it are crossed with those after it; the crossing on the last
    edge before the run that crosses, with the first edge after it crossing
    that one, replaces the vertices between. The vertices start in the middle
    of the longest stretch without such edges (no run wraps around). Returns
    the new vertices' x and y.
    """
    count = x.size
    against = np.empty(count, np.bool_)
    for i in range(count):
        k = (i + 1) % count
        against[i] = (x[k] - x[i]) * (moved_x[k] - moved_x[i]) + (y[k] - y[i]) * (moved_y[k] - moved_y[i]) < 0
    if not against.any():
        return moved_x.copy(), moved_y.copy()
    shift = _middle_of_longest_clear_stretch(against)
    order = (np.arange(count) + shift) % count
    px, py, mx, my, flags = x[order], y[order], moved_x[order], moved_y[order], against[order]
    arc = np.zeros(count)
    for i in range(1, count):
        arc[i] = arc[i - 1] + np.hypot(px[i] - px[i - 1], py[i] - py[i - 1])
    # cuts (first vertex dropped, first vertex kept after, crossing x, y), found from the last run back
    cuts = np.empty((0, 4))
    end = count
    stop = count
    while stop > 0:
        while stop > 0 and not flags[stop - 1]:
            stop -= 1
        start = stop
        while start > 0 and flags[start - 1]:
            start -= 1
        if stop == 0:
            break
        first = np.searchsorted(arc, arc[start] - reach)
        last = min(np.searchsorted(arc, arc[stop] + reach, side="right"), end - 1)
        found, before, after, cross_x, cross_y = _nearest_crossing(mx, my, first, start, stop, last)
        if found:
            cut = np.array([[before + 1.0, after + 1.0, cross_x, cross_y]])
            cuts = np.concatenate((cut, cuts))
            end = before + 1
        stop = start
    size = count - int(np.sum(cuts[:, 1] - cuts[:, 0])) + cuts.shape[0]
    out_x, out_y = np.empty(size), np.empty(size)
    position, vertex = 0, 0
    for c in range(cuts.shape[0]):
        for i in range(vertex, int(cuts[c, 0])):
            out_x[position], out_y[position] = mx[i], my[i]
            position += 1
        out_x[position], out_y[position] = cuts[c, 2], cuts[c, 3]
        position += 1
        vertex = int(cuts[c, 1])
    for i in range(vertex, count):
        out_x[position], out_y[position] = mx[i], my[i]
        position += 1
    return out_x, out_y


@njit(cache=True)
def _middle_of_longest_clear_stretch(flags):
    """Index in the middle of the longest circular run of False in ``flags`` (at least one True)."""
    count = flags.size
    best_start, best_length, start, length = 0, -1, 0, 0
    for i in range(2 * count):
        if not flags[i % count]:
            if length == 0:
                start = i
            length += 1
            if length > best_length:
                best_start, best_length = start, length
        else:
            length = 0
    return (best_start + best_length // 2) % count


@njit(cache=True)
def _nearest_crossing(x, y, first, start, stop, last):
    """Edges i (first <= i < start, from ``start`` back) of the polyline (x, y) against edges j (stop <= j < last):
    (found, i, j, crossing x, y) for the largest i that crosses any, and the smallest j that crosses it."""
    for i in range(start - 1, first - 1, -1):
        ax, ay = x[i], y[i]
        rx, ry = x[i + 1] - ax, y[i + 1] - ay
        for j in range(stop, last):
            sx, sy = x[j + 1] - x[j], y[j + 1] - y[j]
            denominator = rx * sy - ry * sx
            if denominator == 0.0:
                continue
            gx, gy = x[j] - ax, y[j] - ay
            along_a = (gx * sy - gy * sx) / denominator
            along_b = (gx * ry - gy * rx) / denominator
            if 0.0 <= along_a <= 1.0 and 0.0 <= along_b <= 1.0:
                return True, i, j, ax + along_a * rx, ay + along_a * ry
    return False, 0, 0, 0.0, 0.0
