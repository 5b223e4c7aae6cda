"""The interface line: a thin dark line across the image, y = intercept + slope x (px).

Found from the columns that show a thin dark line (a minimum darker than the
rows a few px above and below it), robustly against the capsule's columns by
a vote over slopes and intercepts followed by trimmed least squares.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .spline_sampling import sample_spline, spline_coefficients

#: half-distance of the line detector's side samples, px
DETECTOR_REACH = 4
#: slopes tried by the vote (|tilt| up to ~11 degrees)
MAX_SLOPE = 0.2
#: fewest columns showing the line, as a fraction of the columns searched
MIN_COLUMN_FRACTION = 0.1


@dataclass(frozen=True)
class InterfaceLine:
    """Straight interface line in image px (x right, y down, pixel centres at integers).

    Attributes
    ----------
    intercept : float
        y of the line at x = 0, px.
    slope : float
        dy/dx; the tilt is atan(slope), positive clockwise on screen.
    columns : int
        Number of image columns the line was fitted to.
    residual : float
        RMS of the per-column line positions about the fit, px.
    width, darkness : float
        Width (px) and absorbed fraction of a sharp dark band that, blurred
        like the capsule's edges, reproduces the line's profile (NaN until
        `fit_line_profile`).
    """

    intercept: float
    slope: float
    columns: int
    residual: float
    width: float = math.nan
    darkness: float = math.nan

    @property
    def tilt(self) -> float:
        """Angle of the line, rad (positive: descends to the right on screen)."""
        return math.atan(self.slope)

    def y_at(self, x):
        """y of the line at x (px)."""
        return self.intercept + self.slope * np.asarray(x, dtype=float)

    def offset(self, x, y):
        """Signed distance of points from the line along its downward normal, px (> 0: below)."""
        return (np.asarray(y, float) - self.y_at(x)) / math.hypot(1.0, self.slope)


def find_interface_line(image, excluded_columns=None):
    """Fit the interface line; None if no line crosses enough of the image.

    Parameters
    ----------
    image : ndarray of shape (height, width)
        Gray levels (any units; bright background).
    excluded_columns : ndarray of bool, shape (width,), optional
        Columns not to use (those of the capsule, once known).

    Returns
    -------
    InterfaceLine or None
    """
    import cv2

    smooth = cv2.GaussianBlur(image.astype(np.float32), (0, 0), 1.0)
    rows, columns = smooth.shape
    if rows < 2 * DETECTOR_REACH + 3:
        return None
    centre = smooth[DETECTOR_REACH:-DETECTOR_REACH]
    response = np.minimum(smooth[:-2 * DETECTOR_REACH], smooth[2 * DETECTOR_REACH:]) - centre
    best = np.argmax(response, axis=0)
    strength = response[best, np.arange(columns)]
    sample = response[::2, ::2]  # a quarter of the pixels is plenty for a robust noise level
    noise = 1.4826 * np.median(np.abs(sample - np.median(sample)))
    usable = strength > max(8.0 * noise, 1e-9 * float(np.ptp(image)))
    if excluded_columns is not None:
        usable &= ~np.asarray(excluded_columns, bool)
    y = best + DETECTOR_REACH + _parabola_peak(response, best)
    x = np.arange(columns, dtype=float)
    searched = columns if excluded_columns is None else int(np.sum(~np.asarray(excluded_columns, bool)))
    if np.sum(usable) < max(10, MIN_COLUMN_FRACTION * searched):
        return None
    return _robust_line(x[usable], y[usable], strength[usable])


def _parabola_peak(response, best):
    """Sub-row offset of the response maximum from a parabola through three rows."""
    rows = response.shape[0]
    index = np.clip(best, 1, rows - 2)
    columns = np.arange(response.shape[1])
    left, middle, right = response[index - 1, columns], response[index, columns], response[index + 1, columns]
    curvature = left - 2 * middle + right
    shift = np.where(curvature < 0, 0.5 * (left - right) / np.where(curvature < 0, curvature, -1.0), 0.0)
    return np.clip(shift, -0.5, 0.5) + (index - best)


def _robust_line(x, y, weight):
    """Vote for (slope, intercept), then least squares trimmed to the inliers."""
    best = (0, 0.0, 0.0)
    for slope in np.linspace(-MAX_SLOPE, MAX_SLOPE, 161):
        intercepts = y - slope * x
        histogram, edges = np.histogram(intercepts, bins=np.arange(intercepts.min() - 1, intercepts.max() + 2, 1.0))
        votes = histogram[:-1] + histogram[1:]
        peak = int(np.argmax(votes))
        if votes[peak] > best[0]:
            best = (int(votes[peak]), slope, edges[peak + 1])
    _, slope, intercept = best
    inliers = np.abs(y - (intercept + slope * x)) < 2.0
    for _ in range(5):
        if np.sum(inliers) < 5:
            return None
        slope, intercept = np.polyfit(x[inliers], y[inliers], 1)
        residual = y - (intercept + slope * x)
        spread = max(1.4826 * np.median(np.abs(residual[inliers])), 0.05)
        inliers = np.abs(residual) < max(4.0 * spread, 0.5)
    residual = y[inliers] - (intercept + slope * x[inliers])
    return InterfaceLine(float(intercept), float(slope), int(np.sum(inliers)), float(np.sqrt(np.mean(residual**2))))


#: rows of image kept above and below the samples of `line_profile`
BAND_MARGIN = 12


def line_profile(normalized, line, columns, reach=10.0, step=0.25):
    """Median profile of a normalised image across the line, sampled along its normal.

    Parameters
    ----------
    normalized : ndarray of shape (height, width)
        Image divided by its background (1 far from anything dark).
    line : InterfaceLine
    columns : ndarray of int
        Columns to average over (outside the capsule).
    reach, step : float
        Offsets from -reach to +reach px in steps of ``step`` (downward normal positive).

    Returns
    -------
    offsets, profile : ndarray of shape (M,)
    """
    offsets = np.arange(-reach, reach + step / 2, step)
    norm = math.hypot(1.0, line.slope)
    normal_x, normal_y = -line.slope / norm, 1.0 / norm
    x = columns[:, None] + offsets[None, :] * normal_x
    y = line.y_at(columns)[:, None] + offsets[None, :] * normal_y
    # interpolate within the band of rows the samples need, not the whole image; the band's
    # mirrored ends reach the samples attenuated by |sqrt(3) - 2|^BAND_MARGIN ~ 1e-7
    top = int(max(np.floor(y.min()) - BAND_MARGIN, 0))
    bottom = int(min(np.ceil(y.max()) + BAND_MARGIN + 1, normalized.shape[0]))
    if bottom - top < 2:
        return offsets, np.ones_like(offsets)
    band = spline_coefficients(normalized[top:bottom])
    samples = sample_spline(band, y.ravel() - top, x.ravel()).reshape(x.shape)
    return offsets, np.median(samples, axis=0)


def fit_line_profile(line, offsets, profile, blur):
    """Centre, width and darkness of a sharp dark band on a sharp liquid step, blurred by ``blur`` px.

    The model of ``profile`` (sampled along the downward normal, the upper
    liquid's level scaled to about 1) is: level ``a`` above the centre and
    ``a * ratio`` below it, times ``1 - darkness`` within ``width / 2`` of the
    centre, convolved with a Gaussian of sd ``blur``. Returns a new
    `InterfaceLine` with ``width``, ``darkness`` and the intercept moved to the
    band's centre (unchanged if the fit fails).
    """
    from scipy.optimize import least_squares
    from scipy.special import ndtr

    def model(p):
        centre, width, darkness, level, ratio = p
        edges = centre + np.array([-width / 2, 0.0, width / 2])
        values = level * np.array([1.0, 1.0 - darkness, ratio * (1.0 - darkness), ratio])
        cumulative = ndtr((offsets[:, None] - edges[None, :]) / blur)
        return values[0] + cumulative @ np.diff(values)

    depth = float(np.max(profile) - np.min(profile))
    start = [float(offsets[np.argmin(profile)]), 2.0, min(max(depth, 0.05), 0.9), float(profile[0]),
             float(profile[-1] / profile[0])]
    start[0] = float(np.clip(start[0], -2.9, 2.9))
    fit = least_squares(lambda p: model(p) - profile, start,
                        bounds=([-3.0, 0.05, 0.0, 0.1, 0.2], [3.0, 20.0, 0.999, 10.0, 5.0]))
    if not fit.success:
        return line
    centre, width, darkness, _, _ = fit.x
    norm = math.hypot(1.0, line.slope)
    return InterfaceLine(line.intercept + centre * norm, line.slope, line.columns, line.residual,
                         float(width), float(darkness))
