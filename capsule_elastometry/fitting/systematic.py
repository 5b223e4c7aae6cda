"""The extractor's systematic outline error, propagated into the fitted values (issue 10, part 4).

The extractor places the outline with a bias that depends on how the capsule's
edge images (edge profile, point-spread function, blur, noise): on the
independent microscope model it is a fraction of a px for dark silhouettes
and ~0.4 px outward for rim-mode edges. That bias is not noise, so the standard
errors do not contain it. It is described here by displacement modes along
the outline normal (outward positive), each with a calibrated amplitude:

* ``uniform``: every point moves by the same distance;
* ``contact``: the points within `CONTACT_REACH` px of the interface line (the
  neighbourhood of the contact line, where the outline meets the interface at
  an angle and the extractor rounds the corner) move together, on top of that.

The amplitudes (px) are per appearance of the edge that the extractor reports
('dark', 'rim'): the RMS over the calibration images of each mode's amplitude
in their measured extraction error (`systematic_calibration`, written by
``python benchmarks/extraction_systematic.py --calibrate --write``). An image
of another appearance gets the largest amplitude of each mode; an outline read
from a contour file did not pass through the extractor and gets none.

A fit propagates each mode through its Jacobian: the points moving out by
``a beta`` change the residuals by ``+a beta``, which the fit absorbs by
``d theta = -J^+ (a beta)``. The modes are treated as independent errors with
these amplitudes as their standard deviations, so the systematic covariance of
the fit coordinates is ``sum_m d theta_m d theta_m^T``; it maps to the reported
values, and to derived ones, exactly as the statistical covariance does.
"""

from __future__ import annotations

import math

import numpy as np

from . import systematic_calibration

__all__ = ["MODES", "CONTACT_REACH", "mode_patterns", "mode_amplitudes", "systematic_covariance"]

#: the displacement modes, in the column order of `mode_patterns`
MODES = ("uniform", "contact")
#: px: points closer than this to the interface line belong to the contact mode (the distance
#: benchmarks/extraction_accuracy.py reports its near-interface bias over)
CONTACT_REACH = 30.0


def mode_patterns(points_x, points_y, centre, tilt):
    """Unit displacement of every point under each mode (px outward per px of amplitude).

    Parameters
    ----------
    points_x, points_y : ndarray of shape (N,)
        Outline points, px (x right, y down).
    centre : tuple of float
        Image point (x, y) where the axis meets the interface line, px.
    tilt : float
        Interface tilt, atan(dy/dx) on screen, rad.

    Returns
    -------
    ndarray of shape (N, len(MODES))
        Column ``uniform`` all ones; column ``contact`` one within `CONTACT_REACH`
        px of the interface line, else zero.
    """
    from_line = np.abs((np.asarray(points_y) - centre[1]) * math.cos(tilt)
                       - (np.asarray(points_x) - centre[0]) * math.sin(tilt))
    return np.column_stack([np.ones(from_line.size), (from_line < CONTACT_REACH).astype(float)])


def mode_amplitudes(appearance, source="image"):
    """Calibrated amplitude (px) of each mode for an outline of this appearance and source.

    Parameters
    ----------
    appearance : str or None
        The extractor's ``ContourResult.appearance`` ('dark', 'rim').
    source : str
        ``ContourResult.source``: 'image', or 'contour file' (no extractor, no amplitudes).

    Returns
    -------
    ndarray of shape (len(MODES),)
    """
    table = systematic_calibration.MODE_AMPLITUDES
    if source != "image":
        return np.zeros(len(MODES))
    if appearance in table:
        return np.array([table[appearance][mode] for mode in MODES], dtype=float)
    return np.array([max(row[mode] for row in table.values()) for mode in MODES], dtype=float)


def systematic_covariance(jacobian, displacements, derivative):
    """Covariance of the reported values under independent displacement modes.

    Parameters
    ----------
    jacobian : ndarray of shape (N, P)
        d residual / d fit coordinate at the optimum (px per unit).
    displacements : ndarray of shape (N, M)
        Each mode's outward displacement of every point at its calibrated amplitude, px.
    derivative : ndarray of shape (P, P)
        d reported value / d fit coordinate.

    Returns
    -------
    ndarray of shape (P, P)
        ``G (sum_m d theta_m d theta_m^T) G^T`` with ``d theta_m = -J^+ displacement_m``.
    """
    shifts = derivative @ np.linalg.lstsq(jacobian, -displacements, rcond=None)[0]
    return shifts @ shifts.T
