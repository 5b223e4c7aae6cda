"""The image formation shared by the renderer and the extractor's image model.

One composition of a capsule over the liquids and one point-spread blur, so
that the synthetic images of `rendering` and the local image models that
`contour.edges` fits to the pixels are formed by the same arithmetic.
"""

from __future__ import annotations

import math

import numpy as np


def capsule_scene(transmission, outer, dark, inner=None, interior=None):
    """Transmission of the scene with the capsule drawn over it.

    Parameters
    ----------
    transmission : ndarray
        The scene without the capsule (liquids, interface line), per pixel.
    outer : ndarray
        Area fraction of each pixel inside the capsule's outline.
    dark : float or ndarray
        Transmission of the capsule's dark part (the whole capsule, or its rim).
    inner, interior : ndarray and float or ndarray, optional
        Rim appearance: area fraction inside the rim's inner edge, and the
        transmission of the bright interior there. Without them the capsule is
        a dark silhouette.

    Returns
    -------
    ndarray
        ``transmission (1 - outer) + dark outer`` for a silhouette;
        ``transmission (1 - outer) + dark (outer - inner) + interior inner`` for a rim
        (``inner`` clipped to ``outer``).
    """
    arrays = [np.asarray(part) for part in (transmission, outer, dark, inner, interior) if part is not None]
    if any(part.dtype != np.float64 for part in arrays) or np.ndim(transmission) != 2:
        # the renderer's supersampled scenes are float32: composed by numpy, in float32
        if inner is None:
            return transmission * (1 - outer) + dark * outer
        inner = np.minimum(inner, outer)
        return transmission * (1 - outer) + dark * (outer - inner) + interior * inner
    from ._scene_kernel import rim, silhouette

    shape = np.shape(transmission)
    if inner is None:
        return silhouette(transmission, outer, _per_pixel(dark, shape))
    return rim(transmission, outer, _per_pixel(dark, shape), inner, _per_pixel(interior, shape))


def _per_pixel(level, shape):
    """A level (a number or an array of ``shape``) as an array of ``shape`` (a broadcast view, not a copy)."""
    return np.broadcast_to(np.asarray(level, dtype=float), shape)


def gaussian_blur(image, sd):
    """Gaussian point-spread blur of standard deviation ``sd`` px (none for sd <= 0).

    The kernel spans +-4 sd; the border is continued by replication, as a
    camera sees the scene go on beyond its frame.
    """
    if sd <= 0:
        return image
    import cv2

    size = 2 * int(math.ceil(4.0 * sd)) + 1
    return cv2.GaussianBlur(image, (size, size), sigmaX=sd, sigmaY=sd, borderType=cv2.BORDER_REPLICATE)
