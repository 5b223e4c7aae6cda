"""A shell's contact points extracted again with the contact curves rounded as the fitted shape is.

At the contact line a membrane's outline has a kink, and the extractor's contact fits draw one
(`contour.edges.fit_contacts`). A shell's outline is smooth there, on the scale of its bending
length, ~ sqrt(E_B / gamma): 4 px for E_B / (Y_2D R0^2) = 1e-3 and gamma / Y_2D = 0.1 at R0 = 40 px.
The blur hides that corner, so the image alone cannot tell the rounding from it; a kink drawn on
such a corner puts the contact point outside the outline (on the independent microscope model at
R0 = 40 px, the contact radius 0.3-0.75 % out, and the fitted E_B 6-8 % low). The fitted shell
knows its rounding: `refit_rounded` takes it from a first fit, extracts the contour again with the
contact curves rounded so, and fits that.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

#: px: a shape whose kinked contact curve puts the contact point less than this from its rounded curve's is not
#: extracted again (a large capsule: the module's shell 0.008 px at R0 = 150 px, 0.22 px at 40 px); a sixth of
#: the 0.1 % target at the least R0 the extractor takes (40 px: contact radius ~ 60 px)
SMALLEST_OFFSET = 0.01
#: spacing (px) at which the fitted shape's outline is resampled for `shape_rounding`
RESAMPLING = 0.25
#: px: the largest rounding the contact curves are extracted again with, their reach (`contour.edges.CONTACT_REACH`,
#: 12 px). Rounded over more, the corner is a parabola within the reach, whose slopes' jump the curve's other terms
#: take up: a thick shell's 48 px at R0 = 40 px (E_B / (Y_2D R0^2) = 0.1) sent a contact fit's cubics off to huge
#: polygons, and the extraction took 580 s
MAX_ROUNDING = 12.0


def shape_rounding(solution, rest_radius_px):
    """The contact curves' corner that a solved shape's outline has, drawn at a rest radius of ``rest_radius_px``.

    Parameters
    ----------
    solution : ShapeSolution
        A solved shape (lengths in units of R0), its contour through the contact line.
    rest_radius_px : float
        R0 in the image, px.

    Returns
    -------
    contour.edges.Corner
        `contour.edges.outline_rounding` of the outline resampled every `RESAMPLING` px (a cubic Hermite
        curve through the solver's nodes and their tangent angles), in the frame of the contact line: the
        rounding and the contact point's offset from a kink's (px).
    """
    from scipy.interpolate import CubicHermiteSpline

    from capsule_elastometry.contour.edges import CONTACT_REACH, outline_rounding

    c = solution.contour
    s, unique = np.unique(c.s0, return_index=True)
    # the arc within three reaches of the contact point holds all of the outline within a reach of the line
    reach = 3.0 * CONTACT_REACH / rest_radius_px
    start, end = max(s[0], solution.contact_arclength - reach), min(s[-1], solution.contact_arclength + reach)
    fine = np.linspace(start, end, int(math.ceil((end - start) * rest_radius_px / RESAMPLING)) + 1)
    r = CubicHermiteSpline(s, c.r[unique], np.cos(c.psi[unique]))(fine)
    z = CubicHermiteSpline(s, c.z[unique], np.sin(c.psi[unique]))(fine)
    z_contact = float(np.interp(solution.contact_arclength, s, c.z[unique]))
    return outline_rounding(r * rest_radius_px, (z - z_contact) * rest_radius_px)


def drawn_rounding(solution, rest_radius_px):
    """The rounding (px) with which the contact curves draw a solved shell (`shape_rounding`); 0 where a kink puts
    its contact point within `SMALLEST_OFFSET` px of the rounded curve's."""
    corner = shape_rounding(solution, rest_radius_px)
    return corner.rounding if abs(corner.offset) >= SMALLEST_OFFSET else 0.0


def fitted_rounding(fit):
    """`drawn_rounding` of a converged single-image shell fit's shape; 0 for membranes and other fits."""
    if not fit.success or fit.model != "shell" or len(fit.solutions) != 1:
        return 0.0
    return drawn_rounding(fit.solutions[0], fit.value("rest_radius"))


def refit_rounded(contour, fit, extract, refit):
    """The contour extracted again with the contact curves rounded as ``fit``'s shape is, and its fit.

    Parameters
    ----------
    contour : ContourResult
        The extraction ``fit`` was fitted to (kinked contact curves).
    fit : ShapeFit
        Its fit.
    extract : callable
        ``extract(rounding)``: the same image's `ContourResult` with ``contact_rounding=rounding``.
    refit : callable
        ``refit(contour)``: the same fit of another contour.

    Returns
    -------
    contour, fit : ContourResult, ShapeFit
        The rounded extraction and its fit; ``contour`` and ``fit`` themselves where `fitted_rounding` is 0
        (a membrane; a shell whose corner a kink draws as well), the contour came from a file, the rounding
        exceeds `MAX_ROUNDING`, or the rounded extraction failed, fitted fewer contact points (a rounding
        near the contact fits' 12 px reach sends their cubics astray) or its fit failed (but for a membrane's,
        a shell's kink or a file, with a warning on the contour that says so).
    """
    rounding = fitted_rounding(fit)
    if rounding == 0.0 or contour.source != "image":
        return contour, fit
    if rounding > MAX_ROUNDING:
        return _kinked(contour, f"the fitted shell's corner is rounded over {rounding:.2g} px, more than the contact "
                                f"fits' reach ({MAX_ROUNDING:g} px)"), fit
    rounded = extract(rounding)
    reason = rounded.message
    if rounded.success and _contact_fits(rounded) < _contact_fits(contour):
        reason = "fewer contact points fitted"
    elif rounded.success:
        refitted = refit(rounded)
        if refitted.success:
            return rounded, refitted
        reason = refitted.message
    return _kinked(contour, f"the contact points could not be refitted with the fitted shell's rounding "
                            f"({rounding:.2g} px: {reason})"), fit


def _kinked(contour, why):
    """``contour`` with a warning that its contact points stay drawn as a kink, and ``why``."""
    warning = f"{why}; its contact points are drawn as a kink, which puts them up to ~0.5 px out on a small capsule"
    return replace(contour, warnings=tuple(contour.warnings) + (warning,))


def _contact_fits(contour):
    """How many contact points an extraction fitted (`contour.edges.fit_contacts`; 2 where it does not say)."""
    return contour.extra.get("contact_fits", 2)
