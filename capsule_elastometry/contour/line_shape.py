"""The interface line's centre where the blur is not known: its profile fitted with each PSF's shape and size.

The line's profile is the liquids' step with a band on it. Fitted with a
Gaussian blur of the wrong size, the step's blur trades off against the centre
(~0.6 px per px: `interface.fit_line_profile`); with the blur free the step
tells it, but only as well as the model's shapes match the line's. A uniform
band under a Gaussian blur, fitted to a Gaussian line of sd 1 px on a 10 %
step, put the centre 0.05-0.08 px high under Gaussian and Airy PSFs, and
0.2-0.3 px for a line of sd 2 px. Here the band is uniform or Gaussian, the
PSF any of `edge_profile`'s three with its size free, the band darkening
each liquid in the same proportion, and the fit with the least residual gives
the centre (`_line_profile_kernel`). The proportion must be shared: with each
side's depth free, the step could sit anywhere within a band narrower than the
blur (three minima of one residual, 0.5 px apart, on a 1 px band).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._line_profile_kernel import GAUSSIAN, UNIFORM

#: the band's width bounds (px): a uniform band's full width, a Gaussian's sd
WIDTHS = {UNIFORM: (0.3, 15.0), GAUSSIAN: (0.15, 6.0)}
#: how far (px) the centre may move from its start
CENTRE_REACH = 3.0
#: a fit whose parameters (centre px, log width, log size, darkness) end this near a bound is no fit of the line
BOUND_MARGIN = 1e-3


@dataclass(frozen=True)
class LineShape:
    """The best of `fit_line_shape`'s fits.

    Attributes
    ----------
    centre : float
        px along the downward normal from the profile's origin.
    band : {'uniform', 'gaussian'}
    width : float
        The uniform band's width or the Gaussian's sd, px.
    psf : str
        A key of `edge_profile.PSF_SIZES`.
    psf_size : float
        px.
    rms : float
        RMS residual of the profile.
    """

    centre: float
    band: str
    width: float
    psf: str
    psf_size: float
    rms: float


def fit_line_shape(offsets, profile, centres, width, blur, darkness):
    """Fit the line's profile with each band shape and PSF (sizes free) from each start and keep the best.

    Parameters
    ----------
    offsets, profile : ndarray of shape (M,)
        The profile across the line (`interface.line_profile`), offsets px along the downward normal.
    centres : sequence of float
        Starts of the centre (px). The fits have local minima a few tenths of a px apart (a band's shape
        trades off against the PSF's): each band shape and PSF is fitted from each.
    width : float
        Start of the band's width (px; a uniform band's, as `interface.fit_line_profile` gives it).
    blur : float
        Start of the blur, as a Gaussian sd (px).
    darkness : tuple of float
        (start, lower bound, upper bound) of the fraction of the light the band absorbs (negative: a bright band).

    Returns
    -------
    LineShape or None
        None if no fit converged.
    """
    from .edge_profile import PSF_CODES, PSF_FROM_SD

    fits = [_fit(offsets, profile, band, psf, (centre, width, blur * PSF_FROM_SD[psf]), darkness)
            for band in (UNIFORM, GAUSSIAN) for psf in PSF_CODES for centre in centres]
    fits = [fit for fit in fits if fit is not None]
    return min(fits, key=lambda fit: fit.rms) if fits else None


def _fit(offsets, profile, band, psf, starts, darkness):
    """One band shape and PSF fitted from the starts (centre, width, PSF size; px) and ``darkness`` (start,
    bounds); a `LineShape`, or None if the fit did not converge."""
    from ._least_squares import bounded_least_squares
    from .edge_profile import PSF_SIZES

    centre, width, size = starts
    start_width = width if band == UNIFORM else width / math.sqrt(12.0)
    low = np.array([centre - CENTRE_REACH, math.log(WIDTHS[band][0]), math.log(PSF_SIZES[psf][0]), darkness[1]])
    high = np.array([centre + CENTRE_REACH, math.log(WIDTHS[band][1]), math.log(PSF_SIZES[psf][1]), darkness[2]])
    start = np.clip([centre, math.log(max(start_width, 1e-3)), math.log(size), darkness[0]], low + 1e-9,
                    high - 1e-9)
    fit = bounded_least_squares(lambda p: _residual(p, offsets, profile, band, psf), start, None, low, high)
    if not fit.success or np.any(np.minimum(fit.x - low, high - fit.x) < BOUND_MARGIN):
        # ended on a bound: not the line's shape (a noisy profile of a tight frame ended at an Airy ring of
        # 5.9 px and a band absorbing 0.999 of the light, the centre 0.53 px off)
        return None
    rms = math.sqrt(2.0 * fit.cost / offsets.size)
    return LineShape(float(fit.x[0]), "uniform" if band == UNIFORM else "gaussian", math.exp(fit.x[1]), psf,
                     math.exp(fit.x[2]), rms)


def _residual(p, offsets, profile, band, psf):
    """The profile's residual at (centre, log width, log PSF size, darkness), the liquids' levels by linear least
    squares."""
    columns = _columns(p, offsets, band, psf)
    sides = (columns[:2] - p[3] * columns[2:]).T
    levels = np.linalg.lstsq(sides, profile, rcond=None)[0]
    return sides @ levels - profile


def _columns(p, offsets, band, psf):
    """`_line_profile_kernel.line_columns` at (centre, log width, log PSF size, ...) ``p``, read at ``offsets``."""
    from ._line_profile_kernel import line_columns
    from .edge_profile import GRID, PSF_CODES, _airy_line_spread, _pixel

    return line_columns(band, math.exp(p[1]), PSF_CODES[psf], math.exp(p[2]), np.asarray(offsets, float) - p[0],
                        GRID, _pixel(), *_airy_line_spread())
