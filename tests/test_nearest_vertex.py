"""The fit's nearest-vertex search against scipy's k-d tree (another implementation, exact by construction)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from capsule_elastometry.fitting._nearest_vertex import nearest_vertices


def _outline(rng, count, scale):
    angle = np.sort(rng.uniform(0.0, 2.0 * np.pi, count))
    return scale * rng.uniform(0.5, 1.5) * np.cos(angle), scale * np.sin(angle)


@pytest.mark.parametrize("seed", range(40))
def test_the_nearest_vertex_is_the_k_d_trees(seed):
    # outlines of 3 to 3000 vertices over four decades of size, points near them, inside and far
    # outside; every 10th a flat outline (all y equal), every 10th + 1 all vertices at one point.
    # The distances must be equal (bitwise: both compute the same squared distance of the same pair)
    rng = np.random.default_rng(seed)
    count, scale = int(rng.integers(3, 3000)), 10 ** rng.uniform(-1, 3)
    vertex_x, vertex_y = _outline(rng, count, scale)
    if seed % 10 == 0:
        vertex_y = np.zeros(count)
    if seed % 10 == 1:
        vertex_x, vertex_y = np.full(count, 3.0), np.full(count, 4.0)
    point_x, point_y = rng.normal(0.0, 2.0 * scale, (2, int(rng.integers(1, 2000))))
    found = nearest_vertices(vertex_x, vertex_y, point_x, point_y)
    _, expected = cKDTree(np.column_stack([vertex_x, vertex_y])).query(np.column_stack([point_x, point_y]))
    distance = (vertex_x[found] - point_x) ** 2 + (vertex_y[found] - point_y) ** 2
    assert np.array_equal(distance, (vertex_x[expected] - point_x) ** 2 + (vertex_y[expected] - point_y) ** 2)


def test_a_tie_goes_to_the_lowest_index():
    # the point is equally far from vertices 1 and 3 of a square
    assert nearest_vertices(np.array([0.0, 1.0, 0.0, -1.0]), np.array([1.0, 0.0, -1.0, 0.0]),
                            np.array([0.0]), np.array([0.0]))[0] == 0
