"""Subpixel outline: mid-level crossings along normals, corrected by a forward model.

Every outline point is found on a line along the local outward normal, at the
crossing of the local mid level between the inside and outside gray levels of
that line's own profile (robust to uneven lighting: the image is also
divided by its background first). Two effects bias such crossings and are
removed by a forward model of the image rather than by ad-hoc rules:

- blur pulls the crossing of a curved edge towards its centre of curvature
  (by kappa s^2 / 2 for a Gaussian of sd s: 0.2 px on a 7 px rim at s = 1.5);
- the dark interface line darkens the outside level near the contact points.

Where the edge is within the profile is not assumed: it is where the profile
estimated from the image steps (`edge_profile`: the mean profile along the
outline fitted as a step into a rim, a band or a silhouette, or a band without
a step, under a Gaussian, disk or Airy PSF). The forward model stays a
Gaussian-blurred dark or rimmed capsule, drawn at the offset from the outline
at which, in one dimension, its crossings (and its contact fit) match the
estimated profile's; a band without a step is matched at the profiles' minima.

The model image is the current outline rendered with exact pixel coverage,
the fitted interface line (hidden behind the capsule; straight, or along a
traced meniscus: `meniscus.MeniscusLine`), the fitted levels, rim and blur, on
the fitted background. Measuring it exactly as the image was
measured gives each point's bias. Each round moves the outline by the
mismatch between the crossings measured on the image and on the model,
smoothed along the outline so that the correction does not amplify noise,
until the two agree (a few rounds).

Pixel convention: x right, y down, pixel centres at integers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from ._crossings_kernel import crossings_on_normals, nearest_crossings
from ._grid_interpolation import interpolate_on_grid
from ._least_squares import bounded_least_squares
from .edge_profile import estimate_band, estimate_profile
from .spline_sampling import sample_on_normals, spline_coefficients

#: Gaussian smoothing applied to the image (and to the model) before sampling, px
PRESMOOTH = 1.0
#: spacing of outline points, px
SPACING = 0.5
#: profile sampling step along the normals, px
STEP = 0.2
#: a profile whose inside and outside levels differ by less (normalised units) has no crossing
WEAK_STEP = 0.03
#: how far (px) inside and outside the outline the edge model's profiles reach
PROFILE_REACH = (25.0, 10.0)
#: the least depth (px) inside that a small capsule's profiles are cut to (`extract._profiled_points`)
MIN_PROFILE_DEPTH = 10.0
#: rounds of forward-model correction
ROUNDS = 4
#: sd of the smoothing along the outline of the image-model mismatch, in points
RESIDUAL_SMOOTHING = 2.0
#: points within line.width / 2 + BLIND_REACH * total blur of the line, normals within BLIND_ANGLE (rad)
#: of it, take their correction from their neighbours
BLIND_REACH = 1.0
BLIND_ANGLE = 0.6
#: fraction of the mismatch applied per round
DAMPING = 1.0
#: running-median window along the outline (px) that crossings are checked against: over twice the
#: run (~14 px) that a speck of up to 8 px touching the outline pulls, with its blur, so that the
#: median stays on the capsule there; the outline's own curvature barely moves a median this short
OUTLIER_WINDOW = 32.0
#: a crossing departing from the median by more than this many robust sd of the departures is dust
OUTLIER_NOISE_UNITS = 5.0
#: ... and by more than this (px): the departures of a clean outline are ~0.02 px without noise
OUTLIER_FLOOR = 0.15
#: rejected runs are widened by this (px) on each side: a speck's blurred flanks pull by less than the
#: threshold but still bias the outline
OUTLIER_MARGIN = 3.0
#: arc (px) on each side of a gap through which `bridge_gaps` fits its cubic: long enough to fix the
#: curvature (a speck's gap is ~15 px), short enough that the outline's curvature is constant over it
BRIDGE_REACH = 10.0


@dataclass(frozen=True)
class EdgeModel:
    """How the capsule's edge looks in the background-normalised image.

    Attributes
    ----------
    kind : {'dark', 'rim'}
    blur : float
        Gaussian point-spread sd, px (without the pixel's own area).
    dark_level : float
        Normalised level of the silhouette or rim, above the interface.
    interior_level : float
        Normalised level inside the rim above the interface (rim only; else equal to dark_level).
    rim_width : float
        px (rim only; else inf).
    dark_level_lower, interior_level_lower : float
        The same below the interface (levels are relative to each liquid's
        background, so they differ when the capsule's own brightness does not
        follow the liquid behind it). Default: as above.
    inside : float
        Where (px from the sampling points, < 0) `crossings` read the inside
        level (see `level_offsets`); NaN: by the kind.
    offset, contact_offset : float
        How far outside the outline this model's edge must be drawn (px) for its
        crossings (`refine`) and the pixel fit (`fit_contacts`, which draws this
        model or the estimated profile itself: `_contact_offset`) to match the
        image: the edge is where the profile estimated from the image
        (`edge_profile`) steps, which a Gaussian-blurred dark or rimmed model
        places at its own edge only for such a profile. Default 0.
    gain : float
        How far this model's crossings move per px its edge moves (< 1 where a
        level is read on a slope of the profile): `refine` divides its steps by it.
    profile : EdgeProfile or None
        That estimate.
    locate : {'crossing', 'minimum'}
        What `refine` matches between the image and the model: mid-level crossings,
        or (a dark band without a step) the profiles' minima.
    profile_interior : float
        The interior level (the dark level of a silhouette) fitted over both sides of the interface, as
        ``profile`` was: `fit_contacts` draws that profile on each side scaled by the side's interior level
        over this one. NaN: the levels are that fit's.
    """

    kind: str
    blur: float
    dark_level: float
    interior_level: float
    rim_width: float
    dark_level_lower: float = math.nan
    interior_level_lower: float = math.nan
    inside: float = math.nan
    offset: float = 0.0
    contact_offset: float = 0.0
    gain: float = 1.0
    profile: object = None
    locate: str = "crossing"
    profile_interior: float = math.nan

    def levels(self, lower: bool) -> tuple:
        """(dark, interior) levels on one side of the interface."""
        if lower and math.isfinite(self.dark_level_lower):
            return self.dark_level_lower, self.interior_level_lower
        return self.dark_level, self.interior_level

    @property
    def total_blur(self) -> float:
        """sd of the edge spread seen in sampled profiles (blur, pixel area, presmoothing), px."""
        return math.sqrt(self.blur**2 + 1.0 / 12.0 + PRESMOOTH**2)


def mask_outline(mask):
    """Boundary of a mask as a closed curve, counter-clockwise on screen, px."""
    import cv2

    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    contour = max(contours, key=len)[:, 0, :].astype(float)
    x, y = contour[:, 0], contour[:, 1]
    return orient(x, y)


def orient(x, y):
    """Reverse a closed curve if needed so that it runs counter-clockwise on screen."""
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    return (x, y) if area < 0 else (x[::-1].copy(), y[::-1].copy())


def resample(x, y, spacing=SPACING, smoothing=0.0):
    """Closed curve smoothed (Gaussian of ``smoothing`` px along the arc) and evenly resampled.

    Returns ``x, y, normal_x, normal_y`` (outward unit normals for a
    counter-clockwise-on-screen curve), each of shape (M,).
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    step = np.hypot(np.diff(x, append=x[0]), np.diff(y, append=y[0]))
    arc = np.concatenate([[0.0], np.cumsum(step)])
    length = arc[-1]
    count = max(int(round(length / spacing)), 8)
    even = np.linspace(0.0, length, count, endpoint=False)
    xe = np.interp(even, arc, np.append(x, x[0]))
    ye = np.interp(even, arc, np.append(y, y[0]))
    if smoothing > 0:
        xe = smooth_periodic(xe, smoothing / (length / count))
        ye = smooth_periodic(ye, smoothing / (length / count))
    tangent_x, tangent_y = np.roll(xe, -1) - np.roll(xe, 1), np.roll(ye, -1) - np.roll(ye, 1)
    norm = np.maximum(np.hypot(tangent_x, tangent_y), 1e-300)
    # counter-clockwise on screen (y down): the outward normal is (-t_y, t_x)
    return xe, ye, -tangent_y / norm, tangent_x / norm


def smooth_periodic(values, sd):
    """A periodic sequence convolved with a Gaussian of ``sd`` samples, truncated at 4 sd and normalised.

    Parameters
    ----------
    values : ndarray of shape (M,)
        One period (the samples of a closed curve).
    sd : float
        Standard deviation in samples, > 0.

    Returns
    -------
    ndarray of shape (M,)
        As scipy.ndimage.gaussian_filter1d(values, sd, mode='wrap'), to rounding.
    """
    radius = int(4.0 * sd + 0.5)
    offsets = np.arange(-radius, radius + 1)
    kernel = np.exp(-0.5 * (offsets / sd) ** 2)
    return np.convolve(_periodic(values, radius), kernel / kernel.sum(), mode="valid")


def _periodic(values, reach):
    """One period of a periodic sequence with ``reach`` samples of its neighbours on each side."""
    return np.take(values, np.arange(-reach, values.size + reach), mode="wrap")


def spline_window(image, x, y, margin):
    """Cubic spline coefficients of the part of ``image`` within ``margin`` px of the points, and its origin."""
    top, bottom, left, right = _window(x, y, image.shape, margin)
    return spline_coefficients(image[top:bottom, left:right]), (left, top)


def sample_profiles(coefficients, x, y, normal_x, normal_y, offsets, origin=(0, 0)):
    """Image values along the normals: array of shape (M, len(offsets)).

    ``coefficients`` are the cubic spline coefficients of the image (`spline_coefficients`);
    ``origin`` is the (x, y) of its pixel [0, 0].
    """
    return sample_on_normals(coefficients, *(np.ascontiguousarray(v, dtype=float) for v in (x, y, normal_x, normal_y)),
                             np.ascontiguousarray(offsets, dtype=float), float(origin[0]), float(origin[1]))


def crossings(profiles, offsets, inside, outside, search=None):
    """Offset of the crossing of each profile's local mid level nearest to 0 (NaN if none).

    Parameters
    ----------
    profiles : ndarray of shape (M, K)
        Values along the outward normals at ``offsets`` (shape (K,), px).
    inside, outside : float
        Offsets (px, inside < 0 < outside) where the inside and outside levels
        are read (mean over +-0.5 px).
    search : tuple of float, optional
        Offset range searched for the crossing; default (inside, outside).
    """
    low, high = search if search is not None else (inside, outside)
    inner = np.abs(offsets - inside) <= 0.5 + 1e-9
    outer = np.abs(offsets - outside) <= 0.5 + 1e-9
    level_in = profiles[:, inner].mean(axis=1)
    level_out = profiles[:, outer].mean(axis=1)
    middle = 0.5 * (level_in + level_out)
    direction = np.sign(level_out - level_in)
    found = nearest_crossings(np.ascontiguousarray(profiles, dtype=float), np.ascontiguousarray(offsets, dtype=float),
                              middle, direction, float(low), float(high))
    weak = np.abs(level_out - level_in) < WEAK_STEP
    return np.where(np.isfinite(found) & ~weak, found, np.nan)


def minima(profiles, offsets):
    """Offset of each profile's lowest point (parabola through it and its neighbours; NaN at an end).

    Parameters
    ----------
    profiles : ndarray of shape (M, K)
        Values along the outward normals at ``offsets`` (shape (K,), evenly spaced, px).

    Returns
    -------
    ndarray of shape (M,)
    """
    lowest = np.argmin(profiles, axis=1)
    inner = (lowest > 0) & (lowest < offsets.size - 1)
    at = np.clip(lowest, 1, offsets.size - 2)
    rows = np.arange(len(profiles))
    before, here, after = profiles[rows, at - 1], profiles[rows, at], profiles[rows, at + 1]
    curvature = before - 2.0 * here + after
    with np.errstate(invalid="ignore", divide="ignore"):
        shift = np.where(curvature > 0, 0.5 * (before - after) / curvature, np.nan)
    return np.where(inner, offsets[at] + shift * (offsets[1] - offsets[0]), np.nan)


def _locate(coefficients, x, y, normal_x, normal_y, offsets, origin, inside, outside, model):
    """Where each profile along the normals is, as ``model.locate`` says: its crossing (`crossings`) or its
    minimum (`minima`); the arguments as `sample_profiles`'s and `crossings`'s."""
    if model.locate == "minimum":
        return minima(sample_profiles(coefficients, x, y, normal_x, normal_y, offsets, origin), offsets)
    inner, outer = (np.flatnonzero(np.abs(offsets - level) <= 0.5 + 1e-9) for level in (inside, outside))
    return crossings_on_normals(coefficients, *(np.ascontiguousarray(v, dtype=float) for v in (x, y, normal_x, normal_y)),
                                np.ascontiguousarray(offsets, dtype=float), float(origin[0]), float(origin[1]),
                                inner, outer, float(inside), float(outside), WEAK_STEP)


def fill_gaps(values):
    """Replace NaNs of a periodic sequence by linear interpolation between valid neighbours."""
    values = np.asarray(values, float).copy()
    bad = ~np.isfinite(values)
    if bad.all() or not bad.any():
        return values
    index = np.arange(values.size)
    good = index[~bad]
    values[bad] = np.interp(index[bad], good, values[good], period=values.size)
    return values


def reject_outliers(values, spacing, exempt=None):
    """Crossings of a periodic sequence that depart from their neighbours' running median, set to NaN.

    A dust speck touching the outline pulls the crossings over a short run of
    points (`refine` would follow it); the capsule's outline is smooth on that
    scale, except at the contact points (pass them as ``exempt``). Points departing from
    the running median (`OUTLIER_WINDOW` px) by more than `OUTLIER_NOISE_UNITS`
    robust sd and `OUTLIER_FLOOR` px are rejected, with `OUTLIER_MARGIN` px of
    their neighbours; `fill_gaps` then interpolates them like missing points.

    Parameters
    ----------
    values : ndarray of shape (M,)
        Crossing offsets along the normals of a closed curve, px (NaN: none).
    spacing : float
        Arc length between points, px.
    exempt : ndarray of bool, shape (M,), optional
        Points never rejected (e.g. at the contact points, whose corner is real).

    Returns
    -------
    ndarray of shape (M,)
    """
    from numpy.lib.stride_tricks import sliding_window_view

    filled = fill_gaps(values)
    half = int(round(OUTLIER_WINDOW / (2.0 * spacing)))
    if not np.all(np.isfinite(filled)) or filled.size < 4 * half:
        return values
    departure = filled - np.median(sliding_window_view(_periodic(filled, half), 2 * half + 1), axis=1)
    spread = 1.4826 * float(np.median(np.abs(departure - np.median(departure))))
    bad = np.abs(departure) > max(OUTLIER_NOISE_UNITS * spread, OUTLIER_FLOOR)
    if exempt is not None:
        bad &= ~exempt
    margin = int(round(OUTLIER_MARGIN / spacing))
    grown = np.convolve(_periodic(bad, margin).astype(float), np.ones(2 * margin + 1), mode="valid") > 0
    return np.where(grown, np.nan, values)


def bridge_gaps(x, y, spacing):
    """A closed curve's NaN points replaced by cubics through the valid points around each gap.

    Unlike `fill_gaps` on offsets along normals, this does not copy a bump of the
    curve the offsets were measured from (the mask's outline around a speck).

    Parameters
    ----------
    x, y : ndarray of shape (M,)
        Points of a closed curve, NaN where missing.
    spacing : float
        Arc length between points, px.

    Returns
    -------
    x, y : ndarray of shape (M,)
    """
    x, y = np.asarray(x, float).copy(), np.asarray(y, float).copy()
    bad = ~np.isfinite(x) | ~np.isfinite(y)
    if bad.all() or not bad.any():
        return x, y
    count, reach = x.size, max(int(round(BRIDGE_REACH / spacing)), 2)
    # positions counted from a valid point, so that no gap wraps around the end
    order = np.roll(np.arange(count), -int(np.flatnonzero(~bad)[0]))
    gaps = np.flatnonzero(bad[order])
    for run in np.split(gaps, np.flatnonzero(np.diff(gaps) > 1) + 1):
        around = np.concatenate([np.arange(run[0] - reach, run[0]), np.arange(run[-1] + 1, run[-1] + 1 + reach)])
        around = around[~bad[order[around % count]]]
        for values in (x, y):
            fit = np.polyfit(around - run[0], values[order[around % count]], 3)
            values[order[run]] = np.polyval(fit, run - run[0])
    return x, y


def estimate_edge_model(normalized, x, y, normal_x, normal_y, upper, lower, depth=None, band_psf=None):
    """Fit the edge's blur, levels and (if any) rim from median profiles across the outline.

    Parameters
    ----------
    normalized : ndarray of shape (height, width)
        Background-normalised image (not presmoothed).
    x, y, normal_x, normal_y : ndarray of shape (M,)
        Points near the edge and outward normals.
    upper, lower : ndarray of bool, shape (M,)
        Points above and below the interface, away from it.
    depth : float, optional
        How far inside (px) the profiles reach (default ``PROFILE_REACH[0]``).
    band_psf : tuple, optional
        (kind, size px) of a PSF measured elsewhere: the edge is then a dark band without a step
        (`edge_profile.estimate_band`), whose width the profiles alone do not tell from the blur.

    Returns
    -------
    EdgeModel
        Kind, blur and rim width from all points; levels per side.
    """
    depth = PROFILE_REACH[0] if depth is None else depth
    offsets = np.arange(-depth, PROFILE_REACH[1] + STEP / 2, STEP)
    coefficients, origin = spline_window(normalized, x, y, 30.0)
    profiles = sample_profiles(coefficients, x, y, normal_x, normal_y, offsets, origin)
    both = upper | lower
    typical = _typical(profiles[both])
    if band_psf is None:
        estimate = estimate_profile(offsets, typical, start_sd=_fit_dark(offsets, typical)[0].blur)
    else:
        estimate = estimate_band(offsets, typical, *band_psf)
    if estimate.hypothesis == "band":
        overall = _band_model(estimate)
    else:
        # the model's blur is the PSF's (the interface line's fit and the outline's curvature need it); the
        # levels and the rim compromise, and `_offsets` says where its edge must be drawn
        overall = _fit_edge(offsets, typical, None, math.sqrt(estimate.blur**2 + 1.0 / 12.0))
        overall = replace(overall, inside=_darkest(overall, estimate))
        offset, contact_offset, gain = _offsets(overall, estimate)
        overall = replace(overall, offset=offset, contact_offset=contact_offset, gain=gain, profile=estimate,
                          profile_interior=overall.interior_level)
    if not (np.sum(upper) > 20 and np.sum(lower) > 20):
        return overall
    (dark_up, interior_up), (dark_low, interior_low) = (
        _fit_levels(offsets, _typical(profiles[chosen]), overall) for chosen in (upper, lower))
    return replace(overall, dark_level=dark_up, interior_level=interior_up, dark_level_lower=dark_low,
                   interior_level_lower=interior_low)


def _band_model(estimate):
    """The edge model of a dark band without a step: the estimated band centred on the outline, located at minima.

    `refine` and `fit_contacts` draw the estimated band itself (`ContactScene`), centred on the outline,
    and `refine` matches the profiles' minima (a symmetric band's minimum is its centre), not their
    crossings. Its levels and reaches are those of a uniform band of the Gaussian's variance (width
    sqrt(12) sd) and area. That band drawn (its outer edge half its width outside the outline) had a flat
    bottom, whose minimum followed the pixel grid: where the outline runs along it, at the apexes, the
    outline within 12 px of the axis came out 0.03-0.1 px off, in or out by where the apex lies on the grid
    (R0 = 100 px, Gaussian PSF 1 px; now within 0.015 px), each height up to 0.15% off.
    """
    background, interior, depth = estimate.levels
    sd = estimate.parameters["band_width"]
    width = math.sqrt(12.0) * sd
    # the band's mean transmission: half the step within it, and the Gaussian's area spread over its width
    dark = 0.5 * (background + interior) - depth * math.sqrt(2.0 * math.pi) * sd / width
    reach = width + 3.0 * math.sqrt(estimate.blur**2 + 1.0 / 12.0 + PRESMOOTH**2) + 1.0
    model = EdgeModel("rim", estimate.blur, dark / background, interior / background, width,
                      inside=estimate.step - reach, profile=estimate, locate="minimum")
    return replace(model, contact_offset=_contact_offset(model, estimate))


def _offsets(model, estimate):
    """(offset, contact_offset, gain) of ``model`` against the estimated profile: see `EdgeModel`.

    Both in one dimension, on the estimated profile: the first is where the
    model's edge must be for `crossings` (presmoothed, levels read at
    `level_offsets`) to cross where they cross the estimated profile, the
    second where its least-squares fit over the pixels `fit_contacts` reads
    puts it; each minus the estimated step.
    """
    from scipy.optimize import minimize_scalar

    inside, outside = level_offsets(model)
    offsets = np.arange(inside - 1.0, outside + 1.0 + STEP / 2, STEP)
    target = crossings(_presmoothed(estimate, offsets)[None, :], offsets, inside, outside)[0]

    def crossing(edge):
        profile = _model_profile(model, offsets, edge, model.total_blur)
        return crossings(profile[None, :], offsets, inside, outside)[0]

    gain = (crossing(estimate.step + 0.05) - crossing(estimate.step - 0.05)) / 0.1
    edge = estimate.step
    for _ in range(20 if np.isfinite(target) and gain > 0.1 else 0):
        move = (target - crossing(edge)) / gain
        if not np.isfinite(move):
            edge = math.nan
            break
        edge += move
        if abs(move) < 1e-5:
            break
    if not (np.isfinite(edge) and gain > 0.1):
        edge, gain = estimate.step, 1.0  # no crossing to match: the model's edge left at the step
    return float(edge - estimate.step), _contact_offset(model, estimate), float(gain)


def _contact_offset(model, estimate):
    """How far (px) outside the outline `fit_contacts` must draw its edge to match the estimated profile.

    It draws that profile itself (`ContactScene`) or, where that is None, ``model``, under a Gaussian blur
    of ``model.blur``: in one dimension, that drawing's least-squares fit over the pixels `fit_contacts`
    reads, minus the estimated step (0 for the profile itself under a Gaussian PSF).
    """
    from scipy.optimize import minimize_scalar

    inside, outside = contact_reach(model)
    pixels = np.arange(-inside, outside + STEP / 2, STEP)
    observed = estimate.image(pixels + estimate.step)
    if draws_estimate(estimate, model.blur):
        drawn = replace(estimate, psf="gaussian", psf_size=max(model.blur, MINIMUM_BLUR))

        def profile(shift):
            return drawn.image(pixels + estimate.step - shift)
    else:
        spread = math.sqrt(model.blur**2 + 1.0 / 12.0)

        def profile(shift):
            return _model_profile(model, pixels, shift, spread)
    fit = minimize_scalar(lambda shift: np.sum((profile(shift) - observed) ** 2), bounds=(-5.0, 5.0),
                          method="bounded", options={"xatol": 1e-5})
    return float(fit.x)


def _presmoothed(estimate, offsets):
    """The estimated profile presmoothed like the image (`PRESMOOTH`), at ``offsets``."""
    from .edge_profile import GRID

    reach = int(math.ceil(4.0 * PRESMOOTH / GRID))
    kernel = np.exp(-0.5 * (np.arange(-reach, reach + 1) * GRID / PRESMOOTH) ** 2)
    fine = np.arange(offsets[0] / GRID - reach - 1, offsets[-1] / GRID + reach + 2) * GRID
    smoothed = np.convolve(estimate.image(fine), kernel / kernel.sum(), mode="valid")
    return np.interp(offsets, fine[reach:-reach], smoothed)


def _model_profile(model, offsets, edge, spread):
    """``model``'s profile across a straight edge at ``edge`` (px), blurred by a Gaussian of sd ``spread``."""
    from scipy.special import ndtr

    width = model.rim_width if model.kind == "rim" else 1e6
    return (1.0 - (1.0 - model.dark_level) * ndtr(-(offsets - edge) / spread)
            + (model.interior_level - model.dark_level) * ndtr(-(offsets - edge + width) / spread))


def _typical(profiles):
    """Typical profile: the mean after trimming a tenth at each end per offset.

    Not the median: the rim's dark level is poorly separated from its width and
    the blur, and the outline's mean position inherits the level's error (about
    2.7 px per unit level), so the estimate must be as efficient as possible;
    the trimming still drops specks and stray profiles.
    """
    return _trimmed_mean(profiles, 0.1)


def _trimmed_mean(values, fraction):
    """Mean along axis 0 without the lowest and highest ``fraction`` of the values.

    The arithmetic of scipy's ``trim_mean`` (the same partition, the same mean), so
    that results do not change, without importing scipy.stats, which alone costs
    ~0.5 s of start-up in every command that extracts a contour.
    """
    count = values.shape[0]
    low = int(fraction * count)
    high = count - low
    ordered = np.partition(values, (low, high - 1), axis=0)
    return np.mean(ordered[low:high], axis=0)


def _fit_edge(offsets, profile, kind, spread=None):
    """Dark or rim model of one median profile; ``kind`` None chooses the better one.

    ``spread``: the sd (px) of the blur with the pixel, held; None: fitted.
    """
    dark = _fit_dark(offsets, profile, spread)
    if kind == "dark":
        return dark[0]
    rim = _fit_rim(offsets, profile, dark, spread)
    if kind == "rim":
        return rim[0] if rim is not None else dark[0]
    # a rim narrower than the blur is a silhouette's step shifted, not a rim (JPEG's ringing makes one)
    resolved = rim is not None and rim[0].rim_width >= rim[0].blur
    return rim[0] if resolved and rim[1] < 0.3 * dark[1] else dark[0]


def _fit_levels(offsets, profile, model):
    """(dark, interior) levels of one side's median profile, blur and rim width fixed to ``model``'s."""
    spread = math.sqrt(model.blur**2 + 1.0 / 12.0)

    def terms(p):
        centre, level, interior = p
        return _profile_terms(offsets, centre, spread, level, interior, model.rim_width if model.kind == "rim"
                              else math.inf)

    start = [0.0, model.dark_level, model.interior_level]
    fit = bounded_least_squares(lambda p: terms(p)[0] - profile, start, lambda p: terms(p)[1][:, [0, 2, 3]],
                                [-5, -0.5, -0.5], [5, 0.98, 1.5])
    _, level, interior = fit.x
    return float(level), float(interior if model.kind == "rim" else level)


def _profile_terms(offsets, centre, spread, level, interior, width):
    """`_model_profile`'s rim profile at ``offsets`` and its partial derivatives, for the fits' Jacobians.

    Returns the values (shape (K,)) and their derivatives (shape (K, 5)) with
    respect to centre, spread, level, interior and width; ``width`` inf is a
    silhouette (no interior step).
    """
    from scipy.special import ndtr

    outer = (centre - offsets) / spread
    inner = outer - min(width, 1e6) / spread
    gauss_outer = np.exp(-0.5 * outer**2) / math.sqrt(2.0 * math.pi)
    gauss_inner = np.exp(-0.5 * inner**2) / math.sqrt(2.0 * math.pi)
    below_outer, below_inner = ndtr(outer), ndtr(inner)
    contrast, interior_step = 1.0 - level, interior - level
    values = 1.0 - contrast * below_outer + interior_step * below_inner
    partials = np.column_stack([(interior_step * gauss_inner - contrast * gauss_outer) / spread,
                                (contrast * gauss_outer * outer - interior_step * gauss_inner * inner) / spread,
                                below_outer - below_inner, below_inner, -interior_step * gauss_inner / spread])
    return values, partials


def _free(values, spread):
    """Parameters (centre, spread, ...) without the spread when it is held (``spread`` not None)."""
    return np.asarray(values, float) if spread is None else np.delete(np.asarray(values, float), 1)


def _free_columns(jacobian, spread):
    """A Jacobian's columns for `_free`'s parameters (the spread's, column 1, gone when it is held)."""
    return jacobian if spread is None else np.delete(jacobian, 1, axis=1)


def _whole(p, spread):
    """The full parameter vector from `_free`'s."""
    return p if spread is None else np.insert(p, 1, spread)


def _fit_dark(offsets, profile, spread=None):
    def terms(p):
        centre, width, level = _whole(p, spread)
        values, partials = _profile_terms(offsets, centre, width, level, level, math.inf)
        return values, _free_columns(partials[:, :3], spread)

    fit = bounded_least_squares(lambda p: terms(p)[0] - profile, _free([0.0, 1.5, float(np.min(profile))], spread),
                                lambda p: terms(p)[1], _free([-5, 0.3, -0.5], spread), _free([5, 20, 0.98], spread))
    centre, width, level = _whole(fit.x, spread)
    blur = math.sqrt(max(width**2 - 1.0 / 12.0, 0.05))
    return EdgeModel("dark", blur, float(level), float(level), math.inf), float(np.sum(fit.fun**2))


#: depth (px inside the edge) beyond which the mean profile's samples give a rim's interior level to start from
RIM_INTERIOR_DEPTH = 15.0


def _fit_rim(offsets, profile, dark, spread=None):
    def terms(p):
        values, partials = _profile_terms(offsets, *_whole(p, spread))
        return values, _free_columns(partials, spread)

    deep = offsets < -RIM_INTERIOR_DEPTH
    if not deep.any():
        # a cap too shallow to read the profile that deep (a thick shell at R0 = 40 px): no interior level to start
        # from (its median was NaN, with numpy's warning, and the fit refused the start)
        return None
    minimum = int(np.argmin(profile))
    low, high = [-5, 0.3, -0.5, -0.5, 0.3], [5, 20, 0.98, 1.5, 20]
    start = [0.0, dark[0].blur, float(profile[minimum]), float(np.median(profile[deep])),
             max(-2.0 * offsets[minimum], 1.0)]
    start = _free(np.clip(start, low, high), spread)
    try:
        fit = bounded_least_squares(lambda p: terms(p)[0] - profile, start, lambda p: terms(p)[1],
                                    _free(low, spread), _free(high, spread))
    except ValueError:
        return None
    centre, width, level, interior, rim = _whole(fit.x, spread)
    if interior - level < 0.1 or rim >= 19.0:
        return None
    blur = math.sqrt(max(width**2 - 1.0 / 12.0, 0.05))
    return EdgeModel("rim", blur, float(level), float(interior), float(rim)), float(np.sum(fit.fun**2))


def level_offsets(model):
    """Offsets (inside, outside) at which the crossing estimator reads its two levels, px.

    Inside: ``model.inside`` if set, else 3 blurs in (a silhouette) or half the rim's width.
    """
    reach = 3.0 * model.total_blur + 0.5
    inside = -reach if model.kind == "dark" else -max(model.rim_width / 2.0, 0.5)
    inside = model.inside if math.isfinite(model.inside) else inside
    return round(inside / STEP) * STEP, round(reach / STEP) * STEP


def _darkest(model, estimate):
    """Offset (px, < 0) of the darkest point of the presmoothed estimated profile, at most 3 blurs inside.

    There the profile is flat, so that the crossings' inside level does not depend on where exactly it is read.
    """
    reach = 3.0 * model.total_blur + 0.5
    offsets = np.arange(-round(reach / STEP) * STEP, -0.5 + STEP / 2, STEP)
    return float(offsets[int(np.argmin(_presmoothed(estimate, offsets)))])


def refine(normalized, background, line, model, x, y, normal_x, normal_y, line_removed=None):
    """Subpixel outline: crossings on the image corrected by the forward model.

    Parameters
    ----------
    normalized, background : ndarray of shape (height, width)
        Image divided by its background, and the background.
    line : InterfaceLine
        With ``width`` and ``darkness`` fitted (NaN: no line drawn in the model).
    model : EdgeModel
    x, y, normal_x, normal_y : ndarray of shape (M,)
        Sampling lines: points near the edge, outward unit normals.
    line_removed : ndarray of shape (height, width), optional
        ``normalized`` with the line's profile divided out: where a sampling
        line runs along the interface line, the start comes from it.

    Returns
    -------
    outline_x, outline_y : ndarray of shape (M,)
    missing : int
        Points without a crossing in the image (filled in from neighbours).
    correction : float
        RMS of the forward-model correction applied, px.
    """
    import cv2

    inside, outside = level_offsets(model)
    offsets = np.arange(inside - 1.0, outside + 1.0 + STEP / 2, STEP)
    window = _window(x, y, normalized.shape, outside + 4.0 * model.blur + 12.0)
    top, bottom, left, right = window
    origin = (left, top)
    observed = cv2.GaussianBlur(np.asarray(normalized[top:bottom, left:right], dtype=np.float64), (0, 0), PRESMOOTH)
    measured = _locate(spline_coefficients(observed), x, y, normal_x, normal_y, offsets, origin, inside, outside,
                       model)
    missing = int(np.sum(~np.isfinite(measured)))
    measured = reject_outliers(measured, SPACING, np.abs(line.offset(x, y)) < CONTACT_REACH)
    # along the line the crossings see the line more than the outline: their mismatch is not used,
    # the outline there follows its neighbours' correction
    blind = _along_line(x, y, normal_x, normal_y, line, model)
    if line_removed is not None and np.any(blind):
        cleaned = cv2.GaussianBlur(np.asarray(line_removed[top:bottom, left:right], dtype=np.float64), (0, 0),
                                   PRESMOOTH)
        start = _locate(spline_coefficients(cleaned), x, y, normal_x, normal_y, offsets, origin, inside, outside,
                        model)
        measured_start = np.where(blind, start, measured)
    else:
        measured_start = measured
    # start smooth and stay smooth: the crossings cannot see outline detail finer than the blur, so
    # detail is never copied from them, only the smoothed mismatch between image and model is added
    position = smooth_periodic(fill_gaps(measured_start), RESIDUAL_SMOOTHING)
    start = position.copy()
    local_background = background[top:bottom, left:right]
    scene = model_scene(local_background.shape, line, model, origin)
    for _ in range(ROUNDS):
        outline_x, outline_y = x + position * normal_x, y + position * normal_y
        synthetic = render_model(outline_x - left, outline_y - top, local_background, model, scene)
        synthetic = cv2.GaussianBlur(synthetic, (0, 0), PRESMOOTH)
        found = _locate(spline_coefficients(synthetic), x, y, normal_x, normal_y, offsets, origin, inside, outside,
                        model)
        mismatch = np.where(blind, np.nan, measured - found)
        position = position + DAMPING / model.gain * smooth_periodic(fill_gaps(mismatch), RESIDUAL_SMOOTHING)
    correction = float(np.sqrt(np.mean((position - start) ** 2)))
    # the model's edge sits model.offset outside the outline
    position = position - model.offset
    return x + position * normal_x, y + position * normal_y, missing, correction


def _along_line(x, y, normal_x, normal_y, line, model):
    """Points whose sampling line runs inside the blurred interface line (within BLIND_ANGLE of it)."""
    if not _draws_band(line):
        return np.zeros(x.shape, bool)
    slope = line.slope_at(x)
    along = np.abs(normal_x + normal_y * slope) / np.hypot(1.0, slope)
    reach = line.width / 2 + BLIND_REACH * model.total_blur
    return (np.abs(line.offset(x, y)) < reach) & (along > math.cos(BLIND_ANGLE))


def _draws_band(line):
    """Whether the edge model draws the line's band: fitted (a finite ``width``) and darker or brighter than the
    liquids (a bright band's ``darkness`` is negative, a plain step's 0).

    A bright band along a meniscus left undrawn put the contact fits' model 0.022-0.026 (normalised RMS) off the
    pixels, twice the noise, and pulled the contact points 0.2-0.4 px in (docs/gravity.md section 14).
    """
    return bool(np.isfinite(line.width) and line.darkness != 0)


def _line_transmission(line, origin, shape):
    """The interface line's transmission on an array of ``shape`` (pixel [0, 0] at image point ``origin``): 1 less
    the ``darkness`` of its band where `_draws_band`, else 1 (above 1 on a bright band)."""
    transmission = np.ones(shape)
    if _draws_band(line):
        transmission -= line.darkness * line.band(origin, shape)
    return transmission


def _window(x, y, shape, margin):
    rows, columns = shape
    top = max(int(math.floor(np.min(y) - margin)), 0)
    bottom = min(int(math.ceil(np.max(y) + margin)) + 1, rows)
    left = max(int(math.floor(np.min(x) - margin)), 0)
    right = min(int(math.ceil(np.max(x) + margin)) + 1, columns)
    return top, bottom, left, right


def model_scene(shape, line, model, origin):
    """The model's scene in a window without the capsule: (transmission, dark level, interior level) per pixel,
    and the `ContactScene` that draws a dark band without a step (else None).

    The transmission holds the interface line (if drawn), the levels each
    liquid's side of it; none of them depends on the outline, so `refine`'s
    rounds share them. ``origin`` is the full-image (x, y) of the window's pixel [0, 0].
    """
    transmission = _line_transmission(line, origin, shape)
    below = line.below(shape, origin)
    (dark_up, interior_up), (dark_low, interior_low) = model.levels(False), model.levels(True)
    dark = np.where(below, dark_low, dark_up)
    interior = None if model.kind == "dark" else np.where(below, interior_low, interior_up)
    band = ContactScene.of(model.profile, model.blur) if model.locate == "minimum" else None
    return transmission, dark, interior, band


def render_model(outline_x, outline_y, background, model, scene):
    """Model of the normalised image in a window: outline (window px), `model_scene`'s ``scene``, levels, blur.

    Returns the model image divided by ``background`` (shape of ``background``).
    """
    from capsule_elastometry.imaging.coverage import polygon_coverage
    from capsule_elastometry.imaging.polygons import offset_polygon
    from capsule_elastometry.imaging.scene import capsule_scene, gaussian_blur

    shape = background.shape
    transmission, dark, interior, band = scene
    outer = polygon_coverage(outline_x, outline_y, shape)
    if band is not None:
        distance = _distances_near(outline_x, outline_y, shape, BAND_REACH * model.profile.parameters["band_width"])
        transmission = band.draw(transmission, outer, interior / model.interior_level, distance)
    elif model.kind == "dark":
        transmission = capsule_scene(transmission, outer, dark)
    else:
        inner = polygon_coverage(*offset_polygon(outline_x, outline_y, -model.rim_width), shape)
        transmission = capsule_scene(transmission, outer, dark, inner, interior)
    return gaussian_blur(background * transmission, model.blur) / background


#: how far (in the band's sd) from the outline `render_model` draws a dark band without a step: beyond, its
#: Gaussian is below 1e-5
BAND_REACH = 5.0


def _distances_near(outline_x, outline_y, shape, reach):
    """Signed distance (px, > 0 outside) from a closed outline (window px, counter-clockwise on screen, points
    `SPACING` apart) of the pixel centres within ``reach`` px of it (and a few beyond); inf elsewhere."""
    import cv2
    from scipy.spatial import cKDTree

    near = np.zeros(shape, np.uint8)
    # cv2 draws at integer vertices (8 fractional bits given): the band is drawn a px wider to hold every such pixel
    vertices = np.round(np.column_stack([outline_x, outline_y]) * 256).astype(np.int32)
    cv2.polylines(near, [vertices], True, 1, thickness=2 * int(math.ceil(reach)) + 3, shift=8)
    rows, columns = np.nonzero(near)
    pixels = np.column_stack([columns, rows]).astype(float)
    _, nearest = cKDTree(np.column_stack([outline_x, outline_y])).query(pixels)
    # the nearest point is on one of the two segments at the nearest vertex (as in `_ContactProblem.relinearize`)
    closed_x, closed_y = np.append(outline_x, outline_x[0]), np.append(outline_y, outline_y[0])
    starts = ((nearest - 1) % outline_x.size, nearest)
    (x_before, y_before, before), (x_after, y_after, after) = (_on_segment(closed_x, closed_y, start, pixels)
                                                               for start in starts)
    first = before <= after
    start = np.where(first, *starts)
    foot_x, foot_y = np.where(first, x_before, x_after), np.where(first, y_before, y_after)
    # counter-clockwise on screen (y down), a pixel is outside where it lies to the left of the segment's direction
    cross = ((closed_x[start + 1] - closed_x[start]) * (rows - foot_y)
             - (closed_y[start + 1] - closed_y[start]) * (columns - foot_x))
    distance = np.full(shape, np.inf)
    distance[rows, columns] = np.where(cross >= 0, 1.0, -1.0) * np.minimum(before, after)
    return distance


# ---- contact points: a local model of the image ------------------------------------------------
#
# At the contact points the outline runs into the dark interface line, where crossings along normals
# see the line more than the outline (a membrane's corner comes out rounded, a rim's edge pushed out).
# There the outline is fitted instead: near each contact point the image is modelled as the capsule
# (each branch, above and below the line, a cubic u(z) meeting the other on the line, where the
# membrane's kink sits, at z = 0), the line behind it, the fitted levels and blur; the curve's
# parameters are fitted to the pixels, and the fitted curve replaces the outline within the line's band.
# The capsule's edge is drawn there as the profile estimated from the image (`ContactScene`).

#: half-height (px, across the interface line) of the image region fitted around each contact point
CONTACT_REACH = 12.0
#: the fitted curve is drawn this many px beyond the fitted region, so that its closure stays outside; a uniform band
#: drawn as an offset polygon (`_ContactProblem._band_scene`) gets its width more, or the inner edge's corners at the
#: closure reach into the fitted pixels (on the microscope model's 6 px bands, membranes' fits 0.014 normalised RMS
#: without noise, 0.003 with, and their contact points 0.2 px out)
CONTACT_OVERHANG = 6.0
#: spacing and reach (px, each side of the step) of `ContactScene`'s tables; beyond the reach a pixel takes
#: the table's last value
SCENE_GRID = 1.0 / 32.0
SCENE_REACH = 64.0
#: the smallest Gaussian sd (px) drawn in one dimension (`_contact_offset`; the line spread needs one > 0)
MINIMUM_BLUR = 1e-3


#: the smallest halo `fit_contacts` draws itself, as its amplitude times its width (px, relative to the background).
#: The edge model's stand-in put the contact curve 0.13-0.17 px out for halos of 0.6-1.8 px; in proportion, one
#: below 0.1 px moves it by <= ~0.02 px, while the profile estimate finds halos of 0.03-0.06 px (1 px wide, 3-5%)
#: on silhouettes that have none (JPEG ringing, the renderer's blur), which would triple the contact fits' cost
HALO_AREA = 0.1


def draws_estimate(estimate, blur):
    """Whether `fit_contacts` draws the estimated profile itself (`ContactScene`) under a blur of sd ``blur`` px.

    So it does for a step with a halo of more than `HALO_AREA` or with a rim that darkens over more than
    the blur (10% to 90% of its depth), and not for a silhouette or a rim that is a uniform band to the
    blur: the edge model draws those as they are, by offset polygons, as the project's renderer does; at a
    membrane's kink (a corner turning by ~100 degrees) the distance drawing's band is wider than an offset
    polygon's, and on the renderer's images it moved the contact points 1.5 px in. A dark band without a
    step is drawn as estimated too: the edge model's uniform band, as sharp as the blur the profile's fit
    left it (the band's width and the blur are one to it), fitted the pixels at a shell's corner to 0.1
    (normalised RMS, the noise 0.01) and put its points within 5 px of the line 0.25 px in.
    """
    parts = estimate.step_scene()
    if parts is None:
        return estimate.hypothesis == "band"
    if parts["halo"] * parts["halo_width"] > HALO_AREA:
        return True
    exponent = 1.0 / parts["shape"]
    darkening = parts["width"] * (math.log(10.0) ** exponent - math.log(10.0 / 9.0) ** exponent)
    return parts["rim"] > 0 and darkening > blur


@dataclass(frozen=True)
class ContactScene:
    """The estimated edge profile as `fit_contacts` draws it (see `EdgeProfile.step_scene`).

    The step is drawn by the exact pixel coverage of the curve; the halo outside it and the rim's darkening
    inside by their means over a pixel (a unit box along the normal), tabulated against the exact signed
    distance of the pixel's centre from the curve (px, > 0 outside). The edge model's uniform band (or
    silhouette) stood in for an exponential rim (or a halo) before, matched to the profile on a straight
    edge only: at a contact point, where the blur mixes the two branches, that moved the contact fit's
    curve 0.13-0.17 px out at the line (3 and 6 px exponential rims; rimmed membranes' contact radius
    0.12-0.29% out, halos' up to 0.14% in).

    Attributes
    ----------
    interior, halo, rim : float
        Levels relative to the background (`EdgeProfile.step_scene`); a dark band without a step is a
        negative halo and a rim, both its Gaussian about the curve.
    table_start : float
        Signed distance (px) of the tables' first entry; they step by `SCENE_GRID`.
    halo_mean, rim_mean : ndarray of shape (K,) or None
        Pixel means of the halo's and the rim's unit shapes there (None: no such part).
    """

    interior: float
    halo: float
    rim: float
    table_start: float
    halo_mean: object
    rim_mean: object

    @classmethod
    def of(cls, estimate, blur):
        """The scene of an `EdgeProfile` under a blur of sd ``blur`` px; None where `draws_estimate` says no."""
        if not draws_estimate(estimate, blur):
            return None
        parts = estimate.step_scene()
        cells = np.arange(-SCENE_REACH - 0.5, SCENE_REACH + 0.5, SCENE_GRID) + SCENE_GRID / 2
        count = int(round(1.0 / SCENE_GRID))
        distances = np.convolve(cells, np.full(count, 1.0 / count), mode="valid")

        def pixel_mean(values):
            return np.convolve(values, np.full(count, 1.0 / count), mode="valid")

        if parts is None:
            # a dark band without a step, centred on the curve: its Gaussian a dark 'halo' outside, a 'rim' inside
            background, interior, depth = estimate.levels
            band = np.exp(-0.5 * (cells / estimate.parameters["band_width"]) ** 2)
            return cls(interior / background, -depth / background, depth / background, float(distances[0]),
                       pixel_mean(band * (cells > 0)), pixel_mean(band * (cells < 0)))
        halo = pixel_mean(np.exp(-np.maximum(cells, 0.0) / parts["halo_width"]) * (cells > 0))
        rim = pixel_mean(np.exp(-(np.maximum(-cells, 0.0) / parts["width"]) ** parts["shape"]) * (cells < 0))
        return cls(parts["interior"], parts["halo"], parts["rim"], float(distances[0]),
                   halo if parts["halo"] > 0 else None, rim if parts["rim"] > 0 else None)

    def _lookup(self, distance, table):
        """A table's values at the pixels' ``distance`` (px), interpolated linearly on its uniform grid."""
        return interpolate_on_grid(np.ascontiguousarray(distance, dtype=float), self.table_start, SCENE_GRID, table)

    def draw(self, transmission, outer, scale, distance):
        """The scene's transmission per pixel.

        Parameters
        ----------
        transmission : ndarray
            The scene without the capsule (liquids, interface line).
        outer : ndarray
            Area fraction of each pixel inside the curve.
        scale : ndarray
            The capsule's interior level on each pixel's side of the interface over that of both sides
            (`EdgeModel.profile_interior`).
        distance : ndarray
            Signed distance of each pixel's centre from the curve, px (> 0 outside; inf beyond the curve
            drawn: no halo or rim there).
        """
        outside = 1.0 - outer
        if self.halo_mean is not None:
            outside = outside + self.halo * self._lookup(distance, self.halo_mean)
        inside = self.interior * outer
        if self.rim_mean is not None:
            inside = inside - self.rim * self._lookup(distance, self.rim_mean)
        return transmission * outside + scale * inside


@dataclass(frozen=True)
class ContactFit:
    """The outline near one contact point, in the interface frame (u along the line, z up; px).

    ``u = contact_u + A t + B t^2 + C t^3`` with ``t = z / CONTACT_REACH``; ``upper``
    and ``lower`` hold (A, B, C) of the two branches (px), their slopes' jump at the line
    rounded to a hyperbola of apex radius ``rounding`` px (`_curve_u`; 0: a kink). ``side`` is
    +1 for the right contact point.
    """

    side: int
    contact_u: float
    upper: tuple
    lower: tuple
    rms: float
    success: bool
    rounding: float = 0.0

    def _parameters(self):
        return np.array([self.contact_u, *self.upper, *self.lower])

    def u_at(self, z):
        """u of the fitted curve at heights ``z`` (px)."""
        return _curve_u(self._parameters(), z, self.rounding)

    def slope_at(self, z):
        """du/dz of the fitted curve at heights ``z`` (each branch's own at z = 0 where it is a kink)."""
        t = np.asarray(z, float) / CONTACT_REACH
        p = self._parameters()
        jump = 0.5 * (p[1] - p[4])
        rounded = t / np.hypot(t, self.rounding / CONTACT_REACH) if self.rounding > 0 else np.where(t >= 0, 1.0, -1.0)
        return (0.5 * (p[1] + p[4]) + jump * rounded + np.where(t >= 0, 2 * p[2] * t + 3 * p[3] * t**2,
                                                                2 * p[5] * t + 3 * p[6] * t**2)) / CONTACT_REACH


def fit_contacts(normalized, background, line, model, outline_x, outline_y, rounding=0.0):
    """Refit the outline next to both contact points from a local model of the image.

    Parameters
    ----------
    normalized, background : ndarray of shape (height, width)
        Image divided by its background, and the background.
    line : InterfaceLine or MeniscusLine
        With ``width`` and ``darkness`` fitted. Each contact point is fitted in the frame of
        ``line.contact_frame(side)`` (a straight line: itself; a meniscus: its tangent at the
        contact point), the line drawn as ``line`` draws it.
    model : EdgeModel
    outline_x, outline_y : ndarray of shape (M,)
        Closed outline (counter-clockwise on screen), px.
    rounding : float
        Apex radius (px) of the hyperbola that rounds each contact curve's corner at the line (`_curve_u`): a
        shell's outline is smooth there, on the scale of its bending length; 0 (a kink: a membrane's or a
        liquid's corner) unless the outline's model is known.

    Returns
    -------
    outline_x, outline_y : ndarray of shape (M',)
        The outline with its points within `replaced_band` of the line replaced by the fitted curves.
    fits : list of ContactFit
        One per contact point fitted (right first), in its side's frame.
    """
    from .profile import to_interface_frame

    frames = {side: line.contact_frame(side) for side in (1, -1)}
    axes = {side: _middle(to_interface_frame(outline_x, outline_y, frame)[0]) for side, frame in frames.items()}
    fits = []
    half = replaced_band(line, model)
    for side in (1, -1):
        u, z = to_interface_frame(outline_x, outline_y, frames[side])
        fit = _fit_contact(normalized, background, frames[side], line, model, u, z, axes[side], side, rounding)
        if fit is None or not fit.success:
            continue
        fits.append(fit)
        outline_x, outline_y = _splice(outline_x, outline_y, frames[side], fit, axes[side], half,
                                       model.contact_offset)
    return outline_x, outline_y, fits


def _middle(u):
    """Midpoint of the range of ``u``: where an outline's halves are told apart."""
    return 0.5 * (np.min(u) + np.max(u))


def contact_reach(model):
    """How far (px) inside and outside the outline the pixels that `fit_contacts` fits reach: three blurs and 2 px.

    Not a rim's width more inside: the rim beyond the blur tells the position nothing and would pull it
    by the estimated profile's own error (when a 12 px exponential rim was drawn as a band, its mismatch
    pulled the contact points 0.5 px in). A band without a step (located at its
    minimum) is the position itself: all of it, and its width more, is read (with three blurs only, the
    corner's pixels of a Gaussian band pulled its contact points 0.2-2.7 px in).
    """
    reach = 3.0 * model.total_blur + 2.0
    return reach + (model.rim_width if model.locate == "minimum" else 0.0), reach


def replaced_band(line, model):
    """Half-height of the band about the line (px) within which the fitted contact curve replaces the outline."""
    width = line.width if np.isfinite(line.width) else 0.0
    return width / 2 + 2.0 * model.total_blur


def _fit_contact(normalized, background, frame, line, model, u, z, axis, side, rounding):
    """One side's `ContactFit` in the frame of the line ``frame`` (``u``, ``z``: the outline in it), ``line``
    drawn as the scene's line; None where too few points or pixels lie near the contact point."""
    reach = CONTACT_REACH
    blind = replaced_band(line, model)
    on_side = side * (u - axis) > 0
    start = []
    for upper in (True, False):
        chosen = on_side & ((z >= blind) if upper else (z <= -blind)) & (np.abs(z) <= reach + blind)
        if np.sum(chosen) < 8:
            return None
        start.append(np.polyfit(z[chosen] / reach, u[chosen], 3)[::-1])
    # the branches' lines meet at the kink; a rounded curve through the contact point lies outside them by half
    # their slopes' jump times the rounding (`_corner`), so its contact point starts that far out
    contact = 0.5 * (start[0][0] + start[1][0]) + 0.5 * (start[0][1] - start[1][1]) * rounding / reach
    p0 = np.concatenate([[contact], start[0][1:], start[1][1:]])
    problem = _ContactProblem(normalized, background, frame, line, model, side, p0, rounding)
    if problem.mask.sum() < 50:
        return None
    fit = _least_squares(problem, p0)
    # the pixels' distances from the curve were linear about its start: again about the curve fitted, unless the
    # fit left the corner (refitted from a curve gone far out, each model image covers a huge polygon)
    if not _left_the_corner(fit.x, p0, blind, reach) and problem.relinearize(fit.x):
        fit = _least_squares(problem, fit.x)
    p = fit.x
    rms = float(np.sqrt(np.mean(fit.fun**2)))
    success = bool(fit.success and not _left_the_corner(p, p0, blind, reach))
    return ContactFit(side, float(p[0]), tuple(map(float, p[1:4])), tuple(map(float, p[4:7])), rms, success,
                      float(rounding))


#: how far (in units of the contact fits' reach) its cubics' coefficients may move before the fit counts as gone astray
CURVE_DEPARTURE = 20.0


def _left_the_corner(p, start, blind, reach):
    """Whether a contact fit's curve ``p`` ended away from the corner it started at (``start``).

    Its contact point more than ``blind`` + 2 px from the start's, or its cubics' coefficients
    more than `CURVE_DEPARTURE` times ``reach`` from the start's (a fit gone astray along the
    cubics' valley: on a Gaussian band's membrane they reached ~10^4 px).
    """
    moved = np.abs(np.asarray(p, float) - start)
    return bool(moved[0] >= blind + 2.0 or np.max(moved[1:]) > CURVE_DEPARTURE * reach)


def _least_squares(problem, p0):
    """Levenberg-Marquardt of the contact fit from ``p0``."""
    from scipy.optimize import least_squares

    fit = least_squares(problem.residual, p0, jac=problem.jacobian, method="lm", xtol=1e-6, ftol=1e-9)
    if fit.status == 0:
        # out of evaluations, creeping along a valley of the cubics' coefficients (the right contact point of
        # a rim under a 6 px halo, 700 of them): restarted with fresh damping, it converges in ~15
        fit = least_squares(problem.residual, fit.x, jac=problem.jacobian, method="lm", xtol=1e-6, ftol=1e-9)
    return fit


class _ContactProblem:
    """Pixels near one contact point and the model image of them as a function of the curve's parameters.

    The curve is parametrised in the frame of the straight line ``frame``; the scene's line is ``line``'s
    (the same straight line, or a meniscus: `meniscus.MeniscusLine`).
    """

    STEP = 0.01

    def __init__(self, normalized, background, frame, line, model, side, p0, rounding=0.0):
        from .profile import from_interface_frame, to_interface_frame

        self.frame, self.model, self.side, self.rounding = frame, model, side, rounding
        self.scene = None if model.profile is None else ContactScene.of(model.profile, model.blur)
        band = model.rim_width if self.scene is None and model.kind == "rim" else 0.0
        reach = CONTACT_REACH + CONTACT_OVERHANG + band
        self.z_curve = np.linspace(-reach, reach, int(round(2 * reach / 0.25)) + 1)
        # the window holds the curve as far as the fitted pixels need it, not the band's overhang beyond
        windowed = np.abs(self.z_curve) <= CONTACT_REACH + CONTACT_OVERHANG
        x, y = from_interface_frame(_curve_u(p0, self.z_curve[windowed], rounding), self.z_curve[windowed], frame)
        margin = 4.0 * model.blur + (model.rim_width if model.kind == "rim" else 0.0) + 4.0
        self.top, bottom, self.left, right = _window(x, y, normalized.shape, margin)
        self.shape = (bottom - self.top, right - self.left)
        rows, columns = np.mgrid[self.top:bottom, self.left:right]
        pixel_u, pixel_z = to_interface_frame(columns, rows, frame)
        reach_inside, reach_outside = contact_reach(model)
        distance = side * (pixel_u - _curve_u(p0, np.clip(pixel_z, -reach, reach), rounding))
        self.mask = (np.abs(pixel_z) <= CONTACT_REACH) & (distance < reach_outside) & (distance > -reach_inside)
        self.observed = normalized[self.top:bottom, self.left:right][self.mask]
        self.background = background[self.top:bottom, self.left:right]
        self.below = line.offset(columns, rows) > 0
        self.active = self._seen(np.abs(pixel_z) <= reach)
        self.active_u, self.active_z = pixel_u[self.active], pixel_z[self.active]
        self.transmission = _line_transmission(line, (self.left, self.top), self.shape)
        (dark_up, interior_up), (dark_low, interior_low) = model.levels(False), model.levels(True)
        self.dark = np.where(self.below, dark_low, dark_up)
        self.interior = np.where(self.below, interior_low, interior_up)
        both = model.profile_interior if math.isfinite(model.profile_interior) else model.interior_level
        self.scale = self.interior / both
        self.linearized, self.last_image = None, (None, None)
        self.relinearize(p0)

    def image(self, p):
        from capsule_elastometry.imaging.coverage import polygon_coverage
        from capsule_elastometry.imaging.scene import gaussian_blur

        from .profile import from_interface_frame

        u = _curve_u(p, self.z_curve, self.rounding)
        closing = 6.0 * CONTACT_REACH
        u_all = np.concatenate([u, [u[-1] - self.side * closing, u[0] - self.side * closing]])
        z_all = np.concatenate([self.z_curve, [self.z_curve[-1], self.z_curve[0]]])
        x, y = from_interface_frame(u_all, z_all, self.frame)
        x, y = x - self.left, y - self.top
        outer = polygon_coverage(x, y, self.shape)
        if self.scene is None:
            scene = self._band_scene(outer, x, y)
        else:
            scene = self.scene.draw(self.transmission, outer, self.scale, self.signed_distance(p))
        return (gaussian_blur(self.background * scene, self.model.blur) / self.background)[self.mask]

    def _band_scene(self, outer, x, y):
        """The edge model's dark silhouette or uniform band (a dark band without a step: `_band_model`)."""
        from capsule_elastometry.imaging.coverage import polygon_coverage
        from capsule_elastometry.imaging.polygons import offset_polygon
        from capsule_elastometry.imaging.scene import capsule_scene

        if self.model.kind == "dark":
            return capsule_scene(self.transmission, outer, self.dark)
        x, y = orient(x, y)
        inner = polygon_coverage(*offset_polygon(x, y, -self.model.rim_width), self.shape)
        return capsule_scene(self.transmission, outer, self.dark, inner, self.interior)

    def _seen(self, drawn):
        """The window's pixels whose scene the fitted pixels see through the blur (its kernel's reach), of ``drawn``."""
        import cv2

        reach = int(math.ceil(4.0 * self.model.blur)) if self.model.blur > 0 else 0
        kernel = np.ones((2 * reach + 1, 2 * reach + 1), np.uint8)
        return cv2.dilate(self.mask.astype(np.uint8), kernel).astype(bool) & drawn

    def relinearize(self, p):
        """Take the pixels' distances from the curve of parameters ``p`` exactly (`signed_distance` is linear
        about them); whether the scene is drawn from distances (`ContactScene`) and so depends on them."""
        if self.scene is None:
            return False
        from scipy.spatial import cKDTree

        curve_u = _curve_u(p, self.z_curve, self.rounding)
        pixels = np.column_stack([self.active_u, self.active_z])
        _, nearest = cKDTree(np.column_stack([curve_u, self.z_curve])).query(pixels)
        # the nearest point is on one of the two segments at the nearest vertex
        (u_before, z_before, before), (u_after, z_after, after) = (
            _on_segment(curve_u, self.z_curve, start, pixels)
            for start in (np.maximum(nearest - 1, 0), np.minimum(nearest, self.z_curve.size - 2)))
        first = before <= after
        best_u, best_z, best = np.where(first, u_before, u_after), np.where(first, z_before, z_after), np.minimum(
            before, after)
        outside = np.where(self.side * (self.active_u - np.interp(self.active_z, self.z_curve, curve_u)) > 0, 1.0, -1.0)
        # moving the curve by du at the nearest point moves the distance by -du times the normal's u-component
        towards = -outside * (self.active_u - best_u) / np.maximum(best, 1e-9)
        self.linearized = (np.array(p, float), outside * best, towards[:, None] * _curve_basis(best_z, self.rounding))
        self.last_image = (None, None)  # drawn with the distances before
        return True

    def signed_distance(self, p):
        """Signed distance (px, > 0 outside) of the window's pixel centres from the curve of parameters ``p``.

        Exact at the parameters of the last `relinearize`, to first order in the curve's move from there (the
        nearest points held); inf where the fitted pixels do not see the scene (`_seen`).
        """
        start, distance, gradient = self.linearized
        full = np.full(self.shape, np.inf)
        full[self.active] = distance + gradient @ (np.asarray(p, float) - start)
        return full

    def residual(self, p):
        here = self.image(p)
        self.last_image = (np.array(p, float), here)
        return here - self.observed

    def jacobian(self, p):
        """Forward differences of `image`; its value at ``p`` is `residual`'s where it was just evaluated there
        (Levenberg-Marquardt asks for the Jacobian at the point it has accepted)."""
        at, here = self.last_image
        if not np.array_equal(at, p):
            here = self.image(p)
        columns = []
        for k in range(p.size):
            shifted = np.array(p, float)
            shifted[k] += self.STEP
            columns.append((self.image(shifted) - here) / self.STEP)
        return np.column_stack(columns)


def _on_segment(curve_u, curve_z, start, points):
    """(u, z, distance) of the points of segments ``start`` -> ``start + 1`` of a curve nearest to ``points``."""
    u0, z0 = curve_u[start], curve_z[start]
    du, dz = curve_u[start + 1] - u0, curve_z[start + 1] - z0
    along = np.clip(((points[:, 0] - u0) * du + (points[:, 1] - z0) * dz) / np.maximum(du**2 + dz**2, 1e-300), 0, 1)
    u, z = u0 + along * du, z0 + along * dz
    return u, z, np.hypot(points[:, 0] - u, points[:, 1] - z)


def _curve_basis(z, rounding=0.0):
    """d u / d p of a contact curve (`_curve_u`) at heights ``z``: shape (len(z), 7)."""
    t = np.asarray(z, float) / CONTACT_REACH
    upper = t >= 0
    corner = _corner(t, rounding)
    linear = np.column_stack([0.5 * (t + corner), 0.5 * (t - corner)])
    squares = np.column_stack([t**2, t**3])
    return np.column_stack([np.ones(t.size), linear[:, :1], np.where(upper[:, None], squares, 0.0),
                            linear[:, 1:], np.where(upper[:, None], 0.0, squares)])


def _corner(t, rounding):
    """The slopes' jump's shape at ``t``: |t|, or the hyperbola ``sqrt(t^2 + rho^2) - rho`` of apex radius
    ``rounding`` px (rho = rounding / CONTACT_REACH), which meets |t| far from the line."""
    rho = rounding / CONTACT_REACH
    return np.hypot(t, rho) - rho if rounding > 0 else np.abs(t)


def _curve_u(p, z, rounding=0.0):
    """u (px) of the contact curve of parameters ``p`` (`ContactFit`) at heights ``z`` (px)."""
    t = np.asarray(z, float) / CONTACT_REACH
    corner = _corner(t, rounding)
    linear = 0.5 * (p[1] + p[4]) * t + 0.5 * (p[1] - p[4]) * corner
    return p[0] + linear + np.where(t >= 0, p[2] * t**2 + p[3] * t**3, p[5] * t**2 + p[6] * t**3)


class Corner(NamedTuple):
    """A contact curve's corner fitted to a known outline (`outline_rounding`), px."""

    rounding: float
    offset: float


#: roundings (px) that `outline_rounding` tries before it refines the best: 0 and 0.05-48 px (four reaches),
#: log-spaced
ROUNDING_GRID = np.concatenate([[0.0], np.geomspace(0.05, 4 * CONTACT_REACH, 61)])


def outline_rounding(u, z):
    """The apex radius (px) of the contact curve (`_curve_u`) nearest to an outline known near its contact point.

    For the contact fits' ``rounding`` from a model's outline (a fitted shell's). At a given rounding the
    curve is linear in its seven numbers, fitted to the outline's points within `CONTACT_REACH` of the line
    by least squares along u; the rounding is the one of least residual, over `ROUNDING_GRID` and then
    refined between the best one's neighbours. (A rounding far above the reach trades against the cubics:
    on a shell whose bending length is 60 px, 0 and 17 px fit alike, their contact points 0.002 px apart.)

    Parameters
    ----------
    u, z : ndarray of shape (M,)
        One side's branch of the outline through its contact point, in the interface frame (px, z = 0 on
        the line, u along it); at least 8 points within `CONTACT_REACH` of the line on each side of it.

    Returns
    -------
    Corner
        The rounding (px, 0 for a kink) and how far the rounded curve's contact point lies from the kinked
        curve's nearest to the outline (px, along u).
    """
    from scipy.optimize import minimize_scalar

    u, z = np.asarray(u, float), np.asarray(z, float)
    near = np.abs(z) <= CONTACT_REACH
    u, z = u[near], z[near]
    if min(np.sum(z > 0), np.sum(z < 0)) < 8:
        raise ValueError("too few outline points near the contact point to fit its rounding")

    def fitted(rounding):
        return np.linalg.lstsq(_curve_basis(z, rounding), u, rcond=None)[0]

    def cost(rounding):
        return float(np.sum((_curve_basis(z, rounding) @ fitted(rounding) - u) ** 2))

    costs = [cost(rounding) for rounding in ROUNDING_GRID]
    best = int(np.argmin(costs))
    low, high = ROUNDING_GRID[max(best - 1, 0)], ROUNDING_GRID[min(best + 1, ROUNDING_GRID.size - 1)]
    refined = minimize_scalar(cost, bounds=(low, high), method="bounded", options={"xatol": 1e-6})
    rounding = float(refined.x) if refined.fun <= costs[best] else float(ROUNDING_GRID[best])
    return Corner(rounding, float(fitted(rounding)[0] - fitted(0.0)[0]))


def _splice(outline_x, outline_y, line, fit, axis, half, offset):
    """Replace the outline's points on ``fit``'s side within ``half`` px of the line by the fitted curve.

    The fitted curve is the model's edge, ``offset`` px outside the outline: the outline is moved in by that.
    """
    from .profile import from_interface_frame, to_interface_frame

    u, z = to_interface_frame(outline_x, outline_y, line)
    inside = (np.abs(z) < half) & (fit.side * (u - axis) > 0)
    if not inside.any():
        return outline_x, outline_y
    count = inside.size
    # roll so that the run of replaced points does not wrap around the end of the arrays
    shift = int(np.flatnonzero(~inside)[0])
    order = np.roll(np.arange(count), -shift)
    run = order[inside[order]]
    first, last = int(np.flatnonzero(inside[order])[0]), int(np.flatnonzero(inside[order])[-1])
    z_new = np.linspace(-half, half, max(int(round(2 * half / 0.25)), 2) + 1)[1:-1]
    if z[run[0]] > z[run[-1]]:
        z_new = z_new[::-1]
    u_new = fit.u_at(z_new) - fit.side * offset * np.hypot(1.0, fit.slope_at(z_new))
    x_new, y_new = from_interface_frame(u_new, z_new, line)
    kept = order[:first], order[last + 1:]
    new_x = np.concatenate([outline_x[kept[0]], x_new, outline_x[kept[1]]])
    new_y = np.concatenate([outline_y[kept[0]], y_new, outline_y[kept[1]]])
    return new_x, new_y
