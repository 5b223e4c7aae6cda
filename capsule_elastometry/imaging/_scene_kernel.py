"""Numba kernels of `scene.capsule_scene`: the composition in one pass over the pixels.

In numpy each product, difference and sum made a temporary of the image's size
(eight passes for a rim); the loops compute the same expressions, in the same
order, per pixel.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def silhouette(transmission, outer, dark):
    """``transmission (1 - outer) + dark outer`` per pixel (2-D arrays of one shape)."""
    rows, columns = transmission.shape
    scene = np.empty((rows, columns))
    for i in range(rows):
        for j in range(columns):
            scene[i, j] = transmission[i, j] * (1 - outer[i, j]) + dark[i, j] * outer[i, j]
    return scene


@njit(cache=True)
def rim(transmission, outer, dark, inner, interior):
    """``transmission (1 - outer) + dark (outer - inner) + interior inner`` per pixel, ``inner`` clipped to ``outer``."""
    rows, columns = transmission.shape
    scene = np.empty((rows, columns))
    for i in range(rows):
        for j in range(columns):
            o, n = outer[i, j], inner[i, j]
            n = n if n < o or np.isnan(n) else o  # np.minimum's choice, NaN and signed zeros alike
            scene[i, j] = transmission[i, j] * (1 - o) + dark[i, j] * (o - n) + interior[i, j] * n
    return scene
