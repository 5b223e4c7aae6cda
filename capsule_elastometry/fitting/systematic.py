"""The extractor's systematic outline error, propagated into the fitted values (issue 10, part 4).

The extractor places the outline with a bias that depends on how the capsule's
edge images (edge profile, point-spread function, blur, noise): on the
independent microscope model it is ~0.01 px along most of the outline and a
few hundredths of a px at the corner where it meets the interface line. That
bias is not noise, so the standard errors do not contain it. It is described here by displacement modes along
the outline normal (outward positive), each with a calibrated amplitude:

* ``uniform``: every point moves by the same distance;
* ``contact``: the points within `CONTACT_REACH` px of the interface line (the
  neighbourhood of the contact line, where the outline meets the interface at
  an angle and the extractor rounds the corner) move together, on top of that;
* ``corner``: the same within `CORNER_REACH` px, where that rounding concentrates
  (and 2/3 of a shell's information on its moduli);
* ``upper_cap``, ``lower_cap``: the points of each cap farther from the line than
  `CAP_FRACTION` of its height (around the apex, where the outline runs along
  the image rows and the extractor's edge position sets the cap's height) move
  together.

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

__all__ = ["MODES", "CONTACT_REACH", "CORNER_REACH", "CAP_FRACTION", "mode_patterns", "mode_amplitudes",
           "systematic_covariance"]

#: the displacement modes, in the column order of `mode_patterns`
MODES = ("uniform", "contact", "corner", "upper_cap", "lower_cap")
#: px: points closer than this to the interface line belong to the contact mode (the distance
#: benchmarks/extraction_accuracy.py reports its near-interface bias over)
CONTACT_REACH = 30.0
#: px: points closer than this to the interface line belong to the corner mode
CORNER_REACH = 10.0
#: the cap modes hold the points farther from the line than this fraction of their cap's height
CAP_FRACTION = 0.5


def mode_patterns(points_x, points_y, centre, tilt, contact_height=0.0):
    """Unit displacement of every point under each mode (px outward per px of amplitude).

    Parameters
    ----------
    points_x, points_y : ndarray of shape (N,)
        Outline points, px (x right, y down).
    centre : tuple of float
        Image point (x, y) where the axis meets the interface line, px.
    tilt : float
        Interface tilt, atan(dy/dx) on screen, rad.
    contact_height : float
        Height (px) of the contact points above the interface line through ``centre``: 0, or that of
        a meniscus' contact points (`MeniscusTrace.contact_z`), about which the ``contact`` and
        ``corner`` modes then lie.

    Returns
    -------
    ndarray of shape (N, len(MODES))
        Column ``uniform`` all ones; column ``contact`` one within `CONTACT_REACH`
        px of the interface line, else zero (``corner`` the same within
        `CORNER_REACH`); columns ``upper_cap`` and
        ``lower_cap`` one beyond `CAP_FRACTION` of that cap's height, else zero.
    """
    above = (np.asarray(points_x) - centre[0]) * math.sin(tilt) - (np.asarray(points_y) - centre[1]) * math.cos(tilt)
    upper = above > CAP_FRACTION * max(float(above.max()), 0.0)
    lower = above < CAP_FRACTION * min(float(above.min()), 0.0)
    from_contact = np.abs(above - contact_height)
    return np.column_stack([np.ones(above.size), from_contact < CONTACT_REACH, from_contact < CORNER_REACH, upper,
                            lower]).astype(float)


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
