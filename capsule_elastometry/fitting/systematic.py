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
* ``kink``: the same within `KINK_REACH` px, the contact fits' curve spliced into
  the outline across the line's band: its two branches meet in a kink, which lies
  outside a shell's rounded corner where the corner's radius is a few px (at R0 =
  40 px, 0.2-0.35 px out at the line and 0.07 px in 2-4 px from it);
* ``upper_cap``, ``lower_cap``: the points of each cap farther from the line than
  `CAP_FRACTION` of its height (around the apex, where the outline runs along
  the image rows and the extractor's edge position sets the cap's height) move
  together.

On a small capsule the reaches shrink with it (`mode_reaches`): the contact
mode holds at most the half of the shallower cap next to the line, the corner
mode half of that, the kink mode half of that again, so that no mode holds all
of another's points (a shell of R0 = 40 px lies wholly within 30 px of the line,
and its contact mode was the uniform one).

The amplitudes (px) are per appearance of the edge that the extractor reports
('dark', 'rim') and per rest radius, measured at each of
`systematic_calibration.CALIBRATION_RADII` on images of the independent
microscope model and their noise-free twins: the RMS over the images of each
mode's amplitude in the twin's extraction error plus the mean shift noise adds
to it (the noise itself is in the standard errors; the kink mode keeps it), as
``python benchmarks/extraction_systematic.py --calibrate --write`` writes them
into `systematic_calibration`. Between those radii they are interpolated in
log R0, beyond them held. An image of another appearance gets the largest
amplitude of each mode; an outline read from a contour file did not pass
through the extractor and gets none.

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

__all__ = ["MODES", "CONTACT_REACH", "CORNER_REACH", "KINK_REACH", "CAP_FRACTION", "mode_reaches", "mode_patterns",
           "mode_amplitudes", "systematic_covariance"]

#: the displacement modes, in the column order of `mode_patterns`
MODES = ("uniform", "contact", "corner", "kink", "upper_cap", "lower_cap")
#: px: points closer than this to the interface line belong to the contact mode (the distance
#: benchmarks/extraction_accuracy.py reports its near-interface bias over)
CONTACT_REACH = 30.0
#: px: points closer than this to the interface line belong to the corner mode
CORNER_REACH = 10.0
#: px: points closer than this to the interface line belong to the kink mode: within the band where the contact
#: fits' curve replaces the outline (`contour.edges.replaced_band`: half the line's width and two blurs, ~3-4 px)
KINK_REACH = 3.0
#: the cap modes hold the points farther from the line than this fraction of their cap's height
CAP_FRACTION = 0.5


def mode_reaches(cap_height):
    """(contact, corner, kink) reaches (px) of the modes on a capsule whose shallower cap is ``cap_height`` px deep.

    `CONTACT_REACH`, `CORNER_REACH` and `KINK_REACH`, each at most half the one before, and the contact reach at
    most `CAP_FRACTION` of the cap: that cap's half next to the line is then the contact mode's, the other its
    cap mode's.
    """
    contact = min(CONTACT_REACH, CAP_FRACTION * cap_height)
    corner = min(CORNER_REACH, 0.5 * contact)
    return contact, corner, min(KINK_REACH, 0.5 * corner)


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
        a meniscus' contact points (`MeniscusTrace.contact_z`), about which the ``contact``, ``corner``
        and ``kink`` modes then lie.

    Returns
    -------
    ndarray of shape (N, len(MODES))
        Column ``uniform`` all ones; column ``contact`` one within its reach
        (`mode_reaches`: `CONTACT_REACH` px on all but small capsules) of the
        interface line, else zero (``corner`` and ``kink`` the same within
        theirs); columns ``upper_cap`` and ``lower_cap`` one beyond
        `CAP_FRACTION` of that cap's height, else zero.
    """
    above = (np.asarray(points_x) - centre[0]) * math.sin(tilt) - (np.asarray(points_y) - centre[1]) * math.cos(tilt)
    top, bottom = max(float(above.max()), 0.0), min(float(above.min()), 0.0)
    upper, lower = above > CAP_FRACTION * top, above < CAP_FRACTION * bottom
    from_contact = np.abs(above - contact_height)
    near = [from_contact < reach for reach in mode_reaches(min(top, -bottom))]
    return np.column_stack([np.ones(above.size), *near, upper, lower]).astype(float)


def mode_amplitudes(appearance, rest_radius, source="image"):
    """Calibrated amplitude (px) of each mode for an outline of this appearance, size and source.

    Parameters
    ----------
    appearance : str or None
        The extractor's ``ContourResult.appearance`` ('dark', 'rim').
    rest_radius : float
        The capsule's rest radius R0 in the image, px (``ContourResult.profile.rest_radius``).
    source : str
        ``ContourResult.source``: 'image', or 'contour file' (no extractor, no amplitudes).

    Returns
    -------
    ndarray of shape (len(MODES),)
        Each mode's amplitude at ``rest_radius``: linear in log R0 between the calibration radii
        (`systematic_calibration.CALIBRATION_RADII`), those of the nearest one beyond them.
    """
    table = systematic_calibration.MODE_AMPLITUDES
    if source != "image":
        return np.zeros(len(MODES))
    rows = [table[appearance]] if appearance in table else list(table.values())
    radii = np.log(systematic_calibration.CALIBRATION_RADII)
    at = math.log(max(float(rest_radius), 1.0))
    return np.array([max(np.interp(at, radii, row[mode]) for row in rows) for mode in MODES], dtype=float)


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
