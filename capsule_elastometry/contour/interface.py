"""The interface line: a thin dark line across the image, y = intercept + slope x (px).

Found from the columns that show a thin dark line (a minimum darker than the
rows a few px above and below it), robustly against the capsule's columns by
a vote over slopes and intercepts followed by trimmed least squares.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from .spline_sampling import sample_spline, spline_coefficients

#: half-distance of the line detector's side samples, px
DETECTOR_REACH = 4
#: slopes tried by the vote (|tilt| up to ~11 degrees)
MAX_SLOPE = 0.2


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
        Number of image columns searched for the line.
    residual : float
        RMS of the per-column line positions about the fit, px.
    width, darkness : float
        Width (px) and absorbed fraction of a sharp dark band that, blurred
        like the capsule's edges, reproduces the line's profile (NaN until
        `fit_line_profile`).
    kind : {'dark', 'bright', 'step'}
        Whether the line is darker or brighter than the liquids around it, or
        only the step between them.
    psf : tuple or None
        (kind, size px) of the PSF measured on the line's own profile
        (`line_shape.fit_line_shape`, where `fit_line_profile` centres it with
        the blur free), else None.
    """

    intercept: float
    slope: float
    columns: int
    residual: float
    width: float = math.nan
    darkness: float = math.nan
    kind: str = "dark"
    psf: tuple | None = None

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

    def below(self, shape, origin=(0, 0)):
        """Which pixels of an array of ``shape`` (its pixel [0, 0] at image point ``origin``) lie below the line.

        The same as ``offset(x, y) > 0`` on the pixel grid, one comparison per pixel.
        """
        return pixels_below(self, shape, origin)

    def slope_at(self, x):
        """dy/dx of the line at x: its slope (a line along a meniscus, `meniscus.MeniscusLine`, has one per x)."""
        return self.slope

    def band(self, origin, shape):
        """Area fraction of each pixel of an array of ``shape`` (its pixel [0, 0] at image point ``origin``) inside
        the line's sharp band of ``width`` px."""
        from capsule_elastometry.imaging.coverage import polygon_coverage

        rows, columns = shape
        norm = math.hypot(1.0, self.slope)
        half = self.width / 2 * norm
        x = np.array([-2.0, columns + 2.0, columns + 2.0, -2.0])
        centre = self.y_at(x + origin[0]) - origin[1]
        y = centre + np.array([-half, -half, half, half])
        return polygon_coverage(x, y, shape)

    def contact_frame(self, side):
        """The line whose frame the contact fit of one side (+1 right, -1 left) works in: this one."""
        return self


def pixels_below(line, shape, origin=(0, 0)):
    """Which pixels of an array of ``shape`` (its pixel [0, 0] at image point ``origin``) lie below ``line``.

    Any line that is a graph y = ``line.y_at(x)``: one comparison per pixel.
    """
    rows = np.arange(shape[0])[:, None] + origin[1]
    return rows > line.y_at(np.arange(shape[1]) + origin[0])[None, :]


def find_interface_line(image, excluded_columns=None, near=None, slopes=None, grouped=None):
    """Fit the interface line; None if no line crosses enough of the image.

    Two stages, both on the image smoothed by 1 px and averaged over blocks of
    columns, which lowers the noise before anything is detected (a line of a
    few percent contrast is found under noise of ~10 grey levels):

    - coarse: for each trial slope, blocks of `COARSE_BLOCK` columns are
      averaged along that slope, and each block's strongest thin dark (or
      bright) line is taken, in units of the block's own noise; the lines on
      which the most evidence lines up are the candidates (a plain step is
      looked for only if no line is found);
    - fine: blocks of `BLOCK` columns, averaged along each candidate, locate
      the line near it to a fraction of a px; the candidate with the most
      evidence over the widest span wins (`_evidence`), and a vote and trimmed
      least squares (`_robust_line`) give the line; if it is not straight and
      long enough to be the interface (`_straight_and_long`), the next
      `CANDIDATES` are tried, up to `CANDIDATE_ROUNDS` times; so they are
      for a line seen on few blocks and loosely (`_convincing`), the line
      on most blocks winning. Where no line is found, the coarse search is
      repeated with more points per block and narrower blocks
      (`_coarse_searches`).

    Parameters
    ----------
    image : ndarray of shape (height, width)
        Gray levels (any units; bright background).
    excluded_columns : ndarray of bool, shape (width,), optional
        Columns not to use (those of the capsule, once known).
    near : InterfaceLine, optional
        A line found before (or given): the coarse search is skipped and the
        line located near it.
    slopes : sequence of float, optional
        The trial slopes of the coarse search (default `COARSE_SLOPES`).
    grouped : ndarray, optional
        `grouped_image` of ``image``, if already made (a second search of the same image).

    Returns
    -------
    InterfaceLine or None
        With ``kind`` 'dark', 'bright' or 'step': how the line differs from the liquids.
    """
    rows, columns = image.shape
    if rows < 2 * (DETECTOR_REACH + FINE_WINDOW) + 3 or columns < COARSE_BLOCK:
        return None
    usable = np.ones(columns, bool) if excluded_columns is None else ~np.asarray(excluded_columns, bool)
    smooth = grouped_image(image) if grouped is None else grouped
    grouped = _usable_groups(usable, smooth.shape[1])
    threshold = FINE_THRESHOLD if near is None else NEAR_THRESHOLD
    for coarse in _coarse_searches(columns, near):
        line = _searched(image, (smooth, grouped), usable, near, slopes, threshold, coarse)
        if line is not None:
            return line
    return None


#: a narrower coarse block, tried last in images narrower than `NARROW_IMAGE` px
NARROW_COARSE_BLOCK, NARROW_IMAGE = 32, 256


def _coarse_searches(columns, near):
    """(points per coarse block, its width in px) of each coarse search `find_interface_line` tries in turn.

    Each block's strongest response; then (a line seen beside a small capsule: `_block_peaks`) its two;
    then, in an image narrower than `NARROW_IMAGE`, both again in blocks of `NARROW_COARSE_BLOCK`: a
    membrane of R0 = 40 px in a frame 178 px wide left 44 px of line on each side, under a 64 px block's
    capsule edges, and no line was found. Near a given line there is no coarse search.
    """
    if near is not None:
        return ((1, COARSE_BLOCK),)
    widths = (COARSE_BLOCK,) if columns >= NARROW_IMAGE else (COARSE_BLOCK, NARROW_COARSE_BLOCK)
    return tuple((peaks, width) for width in widths for peaks in (1, BLOCK_PEAKS))


def _searched(image, narrowed, usable, near, slopes, threshold, coarse):
    """`find_interface_line`'s two stages with ``coarse`` = (points per coarse block, its width in px); None if
    no line is found."""
    searched = int(np.sum(usable))
    smooth, grouped = narrowed
    columns = usable.size
    for kinds in (KINDS, (STEP,)):  # a plain step only where no line is seen
        candidates = iter(_coarse_candidates(image, narrowed, usable, kinds,
                                             COARSE_SLOPES if slopes is None else slopes, coarse)
                          if near is None else [(near.slope, near.intercept)])
        located = _locate(smooth, grouped, candidates, kinds, threshold)
        if located:
            break
    else:
        return None
    # the best candidate is the interface, or (the bright responses of a halo along a capsule's flat top
    # and bottom, at several slopes, can take all the first candidates) the best of the next ones; not for
    # a step, which every edge of a dark object makes (a pendant drop's would pass for the interface)
    best = None
    for attempt in range(CANDIDATE_ROUNDS if kinds == KINDS else 1):
        located = located if attempt == 0 else _locate(smooth, grouped, candidates, kinds, threshold)
        if not located:
            break
        x, y, strength, kind = max(located, key=lambda found: _evidence(found, columns))
        line = _straight_and_long((x, y, strength), smooth, grouped, kind, threshold, columns)
        if kind == STEP and line is not None and not _convincing(line):
            # every edge of a dark object is a step: where the points on a line are few and loose, they are
            # its (a pendant drop's round bottom and one point near the border made a level line of 4 blocks,
            # 0.57 px RMS)
            line = None
        if line is not None and (best is None or _support(line) > _support(best[0])):
            best = line, kind
        if best is not None and _convincing(best[0]):
            break
    if best is None:
        return None
    line, kind = best
    return InterfaceLine(line.intercept, line.slope, searched, line.residual, kind=kind)


#: a line found on at least `CONVINCING_BLOCKS` fine blocks, or on `TIGHT_BLOCKS` within `CONVINCING_RESIDUAL` px
#: RMS, is taken without looking at the next candidates
CONVINCING_BLOCKS, TIGHT_BLOCKS, CONVINCING_RESIDUAL = 8, 4, 0.3


def _convincing(line):
    """Whether a line from `_straight_and_long` is the interface without a look at the next candidates.

    A small capsule in a tight frame leaves a few blocks of the line on each side, and the first
    candidates, tangents to a dark band along its caps, can find those of one side only, lined up by
    chance with the cap's (Gaussian bands at R0 = 60 px: 3 blocks within 0.17 px of a line 11.6 degrees
    from level, and 5 blocks 0.76 px off one 1.9 degrees from it; the outline's halves 26 and 5.3 px
    apart); a level candidate further down finds both sides. A line seen on many blocks, or tightly on
    several, is taken at once.
    """
    return line.columns >= CONVINCING_BLOCKS or (line.columns >= TIGHT_BLOCKS
                                                 and line.residual <= CONVINCING_RESIDUAL)


def _support(line):
    """The order of lines from `_straight_and_long` where none convinces: more blocks, then a tighter fit."""
    return line.columns, -line.residual


def _locate(smooth, usable, candidates, kinds, threshold):
    """The fine detections (`_relocated`) of the next `CANDIDATES` of the iterator ``candidates`` that have any."""
    located = (_relocated(smooth, usable, candidate, kinds, threshold)
               for candidate in itertools.islice(candidates, CANDIDATES))
    return [found for found in located if found is not None]


def _straight_and_long(found, smooth, usable, kind, threshold, width):
    """The line through fine detections (x, y, strength) ``found`` if it can be the interface of an image
    ``width`` px wide, else None.

    The interface is straight and crosses the image, whatever the capsule
    hides of it: its points lie within `MAX_RESIDUAL` of a line and span
    `MIN_SPAN` of the width (the capsule's own edges, lined up by chance, are
    curved and short).
    """
    line = _robust_line(*found)
    if line is not None and not _spans(line, *found[:2], width):
        found = _with_last_block(found, smooth, usable, line, kind, threshold)
        line = _robust_line(*found)
    if line is not None and line.residual > MAX_RESIDUAL:
        # the trimming may have kept points that shared the vote's window, such as the blocks that hold a
        # contact point (they see the line 2.5 px off next to a halo)
        line = _robust_line(*found, centred=True)
    if line is not None and line.residual > MAX_RESIDUAL:
        line = _far_field_line(*found, width)
    if line is None or line.residual > MAX_RESIDUAL or not _spans(line, *found[:2], width):
        return None
    return line


def _spans(line, x, y, width):
    """Whether the detections (x, y) on the line span `MIN_SPAN` of the image's ``width`` (px)."""
    on_line = np.abs(y - line.y_at(x)) <= max(4.0 * line.residual, 1.0)
    return np.ptp(x[on_line]) + BLOCK >= MIN_SPAN * width


def _with_last_block(found, smooth, usable, line, kind, threshold):
    """Detections (x, y, strength) ``found``, with that of the columns after the last whole block if it is seen.

    The blocks start at column 0, so the columns after the last whole block
    are searched only here, for a line whose detections do not span the image:
    a capsule a few px from the right border leaves the line there, and on its
    left too little of the width, to span it.
    """
    per_block = BLOCK // GROUP
    start = usable.size - per_block
    if usable.size % per_block == 0 or start < 0:
        return found
    origin = start * GROUP
    x, y, strength = _located(smooth[:, start:], usable[start:], line.slope, line.y_at(origin), (kind,), BLOCK,
                              threshold)[kind]
    return tuple(np.concatenate([old, new]) for old, new in zip(found, (x + origin, y, strength)))


#: columns averaged into one group before the line is searched (blocks are made of groups), and the
#: rows the groups are padded with for shearing (slope 0.2 over half a coarse block, 6.4 rows)
GROUP, PAD = 4, 8
#: columns per block of the coarse search (averaged along each trial slope)
COARSE_BLOCK = 64
#: trial slopes of the coarse search: along a block they are at most 0.6 px apart
COARSE_SLOPES = np.linspace(-MAX_SLOPE, MAX_SLOPE, 21)
#: block response (noise units) that counts in the coarse search, and the most one block adds
COARSE_THRESHOLD, COARSE_CLIP = 5.0, 12.0
#: coarse candidates located by the fine stage at a time (the one seen in most fine blocks wins), and the
#: most rounds of them when the winner is not the interface
CANDIDATES, CANDIDATE_ROUNDS = 6, 3
#: columns per block of the fine stage
BLOCK = 16
#: rows searched either side of the coarse line by the fine stage, and the rows beyond the line's
#: band on which the fine stage measures the noise
FINE_WINDOW, NOISE_ROWS = 8, 64
#: fine block response (noise units) that counts as a detection, and the fewest detections of a line
FINE_THRESHOLD, MIN_DETECTIONS = 4.0, 3
#: the same near a given line: 17 rows searched, not the image (noise alone peaks at ~2.3 there,
#: and a chance set of such detections is neither straight nor long: `MAX_RESIDUAL`, `MIN_SPAN`)
NEAR_THRESHOLD = 3.0
#: least fraction of the image's width from the first to the last detection of a line, and the
#: largest RMS distance (px) of its detections from it
MIN_SPAN, MAX_RESIDUAL = 0.5, 1.0
#: how a line differs from the liquids around it; a step alone is looked for only if no line is found
KINDS = ("dark", "bright")
STEP = "step"
#: least noise unit of a block response, as a fraction of the image's range
NOISE_FLOOR = 1e-3


#: images above this many pixels are searched for candidate lines binned (by 2, 3, ...) to below it;
#: the candidates are then located at full resolution (`FINE_WINDOW` covers the binning's rounding)
BINNED_SEARCH_ABOVE = 3_000_000


def _coarse_candidates(image, narrowed, usable, kinds, slopes, coarse=(1, COARSE_BLOCK)):
    """`_coarse_lines` of the image (``narrowed``: its groups and usable groups), or of it binned when it is large
    (an iterator).

    The candidates are in image px: a binned pixel i covers image pixels factor i ... factor i + factor - 1, so
    a line y' = b + s x' there is y = factor b + (factor - 1)(1 - s) / 2 + s x.
    """
    import cv2

    factor = math.ceil(math.sqrt(image.size / BINNED_SEARCH_ABOVE))
    if factor == 1:
        return _coarse_lines(*narrowed, kinds, slopes, coarse)
    rows, columns = (size // factor for size in image.shape)
    binned = cv2.resize(image[:rows * factor, :columns * factor].astype(np.float32), (columns, rows),
                        interpolation=cv2.INTER_AREA)
    binned_usable = usable[:columns * factor].reshape(columns, factor).all(axis=1)
    groups = grouped_image(binned)
    candidates = _coarse_lines(groups, _usable_groups(binned_usable, groups.shape[1]), kinds, slopes, coarse)
    return ((slope, factor * intercept + 0.5 * (factor - 1) * (1.0 - slope)) for slope, intercept in candidates)


def grouped_image(image):
    """The image smoothed by 1 px (sd), averaged over groups of `GROUP` columns and edge-padded by `PAD` rows.

    The line search works on these groups: a block of 64 columns is 16 of
    them, so shearing it along a slope moves 16 columns, not 64. Within a group
    a line of slope <= 0.2 moves <= 0.8 px, less than the smoothing.
    """
    import cv2

    smooth = cv2.GaussianBlur(image.astype(np.float32), (0, 0), 1.0)
    count = smooth.shape[1] // GROUP
    # each value taken to float64 as it is summed: the means of the blur converted to float64 first
    groups = smooth[:, :count * GROUP].reshape(smooth.shape[0], count, GROUP).mean(axis=2, dtype=np.float64)
    return np.pad(groups, ((PAD, PAD), (0, 0)), mode="edge")


def _usable_groups(usable, count):
    """Which of the first ``count`` groups of `GROUP` columns hold only usable columns."""
    return usable[:count * GROUP].reshape(count, GROUP).all(axis=1)


def _sheared_profiles(groups, usable, slope, width, rows=None, flush_right=False):
    """Row profiles, shape (rows, blocks), of blocks of ``width`` usable columns averaged along ``slope``.

    ``groups`` are `grouped_image`'s, ``usable`` `_usable_groups`'. The blocks start at column 0;
    ``flush_right`` adds one that ends at the last group, so that the columns after the last whole
    block are read too (it overlaps the one before). Within a block, the group
    at x is read shifted by round(slope (x - block centre)) rows, so a line of
    that slope lies on one row of its block's profile. ``rows`` (top, bottom)
    limits the profiles to those image rows (default: all). Returns the block
    centres (px, in image columns) and the profiles.
    """
    top, bottom = (0, groups.shape[0] - 2 * PAD) if rows is None else rows
    per_block = width // GROUP
    count = groups.shape[1] // per_block
    starts = np.flatnonzero(usable[:count * per_block].reshape(count, per_block).all(axis=1)) * per_block
    last = groups.shape[1] - per_block
    if flush_right and last > 0 and last % per_block and usable[last:].all():
        starts = np.append(starts, last)
    shifts = PAD + top + np.round(slope * GROUP * (np.arange(per_block) - 0.5 * (per_block - 1))).astype(np.int64)
    profiles = _block_sums(groups, starts, shifts, bottom - top) / per_block
    return starts * GROUP + 0.5 * (width - 1), profiles


@njit(cache=True)
def _block_sums(groups, starts, shifts, rows):
    """Sum over j of groups[shifts[j] + r, starts[b] + j], shape (rows, blocks): one block's sheared rows."""
    out = np.zeros((rows, starts.size))
    for r in range(rows):
        for b in range(starts.size):
            total = 0.0
            for j in range(shifts.size):
                total += groups[shifts[j] + r, starts[b] + j]
            out[r, b] = total
    return out


def _response(profiles, kind):
    """Thin-line response of row profiles (rows - 2 reach, blocks), in units of each block's robust noise.

    A dark line is a minimum below the rows `DETECTOR_REACH` px above and below
    it, a bright one a maximum above them (both blind to steps), a step the
    difference between those rows. The unit is the robust sd of the
    response over the block's rows (the line and the capsule hold few of them):
    on images of noise alone the largest response of a block is ~3 of these.
    """
    k = DETECTOR_REACH
    centre, up, down = profiles[k:-k], profiles[:-2 * k], profiles[2 * k:]
    if kind == "dark":
        response = np.minimum(up, down) - centre
    elif kind == "bright":
        response = centre - np.maximum(up, down)
    else:  # a step between the liquids: its centre is where the two sides differ most
        response = np.abs(down - up)
    median, deviation = _column_medians(response)
    centred = response - median
    noise = 1.4826 * deviation
    # noise-free images: a floor of NOISE_FLOOR of the image's range (1/4 grey level of 255)
    floor = NOISE_FLOOR * max(float(np.ptp(profiles)), 1e-12)
    return centred / np.maximum(noise, floor)


@njit(cache=True)
def _column_medians(values):
    """Each column's median and median absolute deviation from it (np.median's values, in one pass)."""
    rows, columns = values.shape
    median, deviation = np.empty(columns), np.empty(columns)
    column = np.empty(rows)
    for c in range(columns):
        column[:] = values[:, c]
        median[c] = np.median(column)
        column[:] = np.abs(values[:, c] - median[c])
        deviation[c] = np.median(column)
    return median, deviation


def _coarse_lines(smooth, usable, kinds, slopes, coarse=(1, COARSE_BLOCK)):
    """Distinct (slope, intercept) on which clipped block evidence lines up, best first (a generator).

    ``coarse`` is (responses taken per block, the blocks' width in px). For each trial slope and kind,
    every block's strongest response above
    `COARSE_THRESHOLD` is a point; points line up with one of them if their
    intercepts differ by at most 2 px plus half the slope spacing times their
    distance (the trial slope may be that far from the true one). Each
    candidate's points, fitted by weighted least squares, give its line.
    """
    spacing = float(COARSE_SLOPES[1] - COARSE_SLOPES[0])
    middle = 0.5 * (smooth.shape[1] * GROUP - 1)
    peaks, block = coarse
    found = []  # (score, slope, x, y, weights) of every anchor's inliers; their lines are fitted only when ranked
    for slope in slopes:
        centres, profiles = _sheared_profiles(smooth, usable, slope, block, flush_right=True)
        if centres.size < 2:
            return
        for kind in kinds:
            block_x, rows, strength = _block_peaks(centres, _response(profiles, kind), peaks)
            chosen = strength > COARSE_THRESHOLD
            x, y = block_x[chosen], rows[chosen] + DETECTOR_REACH + 0.0
            weights = np.minimum(strength[chosen], COARSE_CLIP)
            tolerance = 2.0 + 0.5 * spacing * np.abs(x[None, :] - x[:, None])
            intercepts = y - slope * x
            inliers = np.abs(intercepts[None, :] - intercepts[:, None]) <= tolerance  # row: an anchor
            scores = inliers @ weights
            found.extend((float(scores[a]), slope, x[inliers[a]], y[inliers[a]], weights[inliers[a]])
                         for a in range(x.size) if scores[a] >= 2 * COARSE_THRESHOLD)  # at least two blocks
    distinct = []
    for _, trial_slope, x, y, weights in sorted(found, key=lambda item: -item[0]):
        slope, intercept = _line_through(x, y, weights, trial_slope)
        if all(abs(intercept + slope * middle - (b + s * middle)) > 3.0 or abs(slope - s) > spacing
               for s, b in distinct):
            distinct.append((slope, intercept))
            yield slope, intercept


#: strongest responses per coarse block taken as points (at least 2 `DETECTOR_REACH` + 1 rows apart) when the
#: strongest alone find no line
BLOCK_PEAKS = 2


def _block_peaks(centres, response, peaks):
    """(block centre, row, strength) of each block's ``peaks`` strongest responses, rows apart.

    More than the strongest where that finds no line: where a small capsule leaves the
    line less than a coarse block on a side, that block's strongest response can be the
    capsule's dark edge (70% deep against the line's 15% in the microscope model's
    Gaussian band at R0 = 40 px), and the line, seen in one block only, was no candidate.
    """
    columns = np.arange(centres.size)
    rows = np.argmax(response, axis=0)
    if peaks == 1:  # every image's search: no copy, nothing suppressed
        return centres, rows, response[rows, columns]
    response, all_rows = response.copy(), np.arange(response.shape[0])[:, None]
    found = [(centres, rows, response[rows, columns])]
    for _ in range(peaks - 1):
        response[np.abs(all_rows - rows[None, :]) <= 2 * DETECTOR_REACH] = -np.inf
        rows = np.argmax(response, axis=0)
        found.append((centres, rows, response[rows, columns]))
    return tuple(np.concatenate(parts) for parts in zip(*found))


def _evidence(found, width):
    """How well fine detections (x, y, strength, kind) make an interface: clipped strength times span.

    The interface crosses the image, the capsule between its visible parts; a
    chance alignment of the capsule's own features (the flat bottom of its rim)
    spans at most the capsule's width.
    """
    x, _, strength, _ = found
    return float(np.sum(np.minimum(strength, COARSE_CLIP))) * float(np.ptp(x) + BLOCK) / width


def _line_through(x, y, weights, slope):
    """(slope, intercept) of weighted least squares through the points (the given slope for one point)."""
    if np.ptp(x) > 0:
        slope, intercept = np.polyfit(x, y, 1, w=np.sqrt(weights))
        return float(slope), float(intercept)
    return float(slope), float(np.mean(y - slope * x))


def _relocated(smooth, usable, candidate, kinds, threshold):
    """Fine detections near a coarse candidate, then once more near the line they fit.

    A candidate may be the interface on one side of the capsule tilted onto the
    capsule's edge on the other; the line through its fine detections is then
    the interface alone, and the second search finds it on both sides.
    """
    found = _fine_detections(smooth, usable, *candidate, kinds, threshold)
    line = None if found is None else _robust_line(*found[:3])
    if line is None:
        return found
    return _fine_detections(smooth, usable, line.slope, line.intercept, kinds, threshold) or found


def _fine_detections(smooth, usable, slope, intercept, kinds, threshold):
    """Sub-px points (x, y), strengths and kind of the line near the coarse line; None if too few.

    Each of ``kinds`` is located in blocks of `BLOCK` columns, then (a faint
    line) of `COARSE_BLOCK`; the kind seen in most blocks of the first width
    with `MIN_DETECTIONS` of them wins.
    """
    for width in (BLOCK, COARSE_BLOCK):
        found = _located(smooth, usable, slope, intercept, kinds, width, threshold)
        kind = max(kinds, key=lambda k: found[k][0].size)
        if found[kind][0].size >= MIN_DETECTIONS:
            return (*found[kind], kind)
    return None


def _located(smooth, usable, slope, intercept, kinds, width, threshold):
    """Each kind's (x, y, strength) in blocks of ``width`` columns within `FINE_WINDOW` rows of the coarse line.

    The blocks are averaged along the coarse slope over the band of rows the
    line crosses plus `NOISE_ROWS` above and below (where each block's noise
    unit is measured, as in the coarse search); the line is then searched only
    near the coarse line.
    """
    nothing = {kind: (np.zeros(0), np.zeros(0), np.zeros(0)) for kind in kinds}
    image_rows = smooth.shape[0] - 2 * PAD
    ends = intercept + slope * np.array([0.0, smooth.shape[1] * GROUP])
    top = int(max(np.floor(ends.min()) - NOISE_ROWS, 0))
    bottom = int(min(np.ceil(ends.max()) + NOISE_ROWS, image_rows))
    if bottom - top < 2 * (DETECTOR_REACH + FINE_WINDOW) + 3:
        return nothing
    centres, profiles = _sheared_profiles(smooth, usable, slope, width, (top, bottom))
    if centres.size == 0:
        return nothing
    expected = np.round(intercept + slope * centres).astype(int) - DETECTOR_REACH - top
    return {kind: _peaks_near(_response(profiles, kind), centres, expected, top, threshold) for kind in kinds}


def _peaks_near(response, centres, expected, top, threshold):
    """(x, y, strength) of each block's strongest response within `FINE_WINDOW` rows of row ``expected``."""
    window = expected[None, :] + np.arange(-FINE_WINDOW, FINE_WINDOW + 1)[:, None]
    valid = (window >= 0) & (window < response.shape[0])
    local = np.where(valid, response[np.clip(window, 0, response.shape[0] - 1), np.arange(centres.size)], -np.inf)
    best = np.argmax(local, axis=0)
    rows = np.clip(window[best, np.arange(centres.size)], 0, response.shape[0] - 1)
    strength = local[best, np.arange(centres.size)]
    inside = (best > 0) & (best < 2 * FINE_WINDOW) & (strength > threshold)
    y = top + rows + DETECTOR_REACH + _parabola_peak(response, rows)
    return centres[inside], y[inside], strength[inside]


def _parabola_peak(response, best):
    """Sub-row offset of the response maximum from a parabola through three rows."""
    rows = response.shape[0]
    index = np.clip(best, 1, rows - 2)
    columns = np.arange(response.shape[1])
    left, middle, right = response[index - 1, columns], response[index, columns], response[index + 1, columns]
    curvature = left - 2 * middle + right
    shift = np.where(curvature < 0, 0.5 * (left - right) / np.where(curvature < 0, curvature, -1.0), 0.0)
    return np.clip(shift, -0.5, 0.5) + (index - best)


def _far_field_line(x, y, weight, columns):
    """The line through the detections in the image's outer thirds, both of which must hold some; None if not.

    Where a meniscus curves the line near the capsule (in the middle of the image),
    the detections there are not on one straight line with the far field's; the
    outer thirds are the far field. Used only where all detections together fail
    `MAX_RESIDUAL`, so a line found straight is found as before.
    """
    left, right = x < columns / 3, x > 2 * columns / 3
    if np.sum(left) < MIN_DETECTIONS or np.sum(right) < MIN_DETECTIONS:
        return None
    outer = left | right
    return _robust_line(x[outer], y[outer], weight[outer])


def _robust_line(x, y, weight, centred=False):
    """Vote for (slope, intercept), then least squares trimmed to the inliers.

    The vote counts, for each of 161 slopes, the points in every 2 px window
    of intercepts (1 px bins from each slope's lowest intercept, pairs of
    neighbours); of the slopes with the most votes, those of the run nearest
    to level (`_level_run`) win: the first of them, or if ``centred`` the
    middle one, the trimming then starting from the median intercept of its
    window's points (points 2 px off the line can share the window and, at
    the first slope, lie on its line).
    """
    slopes = np.linspace(-MAX_SLOPE, MAX_SLOPE, 161)
    intercepts = y[None, :] - slopes[:, None] * x[None, :]
    lowest = intercepts.min(axis=1, keepdims=True)
    bins = np.floor(intercepts - lowest + 1.0).astype(int)
    histogram = np.zeros((slopes.size, int(bins.max()) + 2))
    np.add.at(histogram, (np.repeat(np.arange(slopes.size), x.size), bins.ravel()), 1.0)
    votes = histogram[:, :-1] + histogram[:, 1:]
    most = _level_run(np.flatnonzero(votes.max(axis=1) == votes.max()), slopes)
    best_slope = int(most[most.size // 2] if centred else most[0])
    peak = int(np.argmax(votes[best_slope]))
    slope, intercept = float(slopes[best_slope]), float(lowest[best_slope, 0] + peak)
    if centred:
        window = np.abs(y - (intercept + slope * x)) < 2.0
        intercept = float(np.median(intercepts[best_slope, window]))
    inliers = np.abs(y - (intercept + slope * x)) < 2.0
    for _ in range(5):
        if np.sum(inliers) < MIN_DETECTIONS:
            return None
        slope, intercept = np.polyfit(x[inliers], y[inliers], 1)
        residual = y - (intercept + slope * x)
        spread = max(1.4826 * np.median(np.abs(residual[inliers])), 0.05)
        inliers = np.abs(residual) < max(4.0 * spread, 0.5)
    residual = y[inliers] - (intercept + slope * x[inliers])
    return InterfaceLine(float(intercept), float(slope), int(np.sum(inliers)), float(np.sqrt(np.mean(residual**2))))


def _level_run(most, slopes):
    """Of the indices ``most`` (increasing) of the slopes with the most votes, the run of consecutive ones
    nearest to level.

    The interface's points vote together at a few neighbouring slopes. Where a capsule hides most of the
    line, 3 of its points can tie with 3 of the capsule's edge that line up by chance at another slope
    (a Gaussian band at R0 = 40 px: a chance line at 8 degrees through the capsule's caps had the first
    slope, and the outline's halves differed by 13 px). The interface is seen nearly level; a chance
    alignment is as likely at any slope.
    """
    runs = np.split(most, np.flatnonzero(np.diff(most) > 1) + 1)
    return min(runs, key=lambda run: float(np.min(np.abs(slopes[run]))))


#: rows of image kept above and below the samples of `line_profile`
BAND_MARGIN = 12


def line_profile(normalized, line, columns, reach=10.0, step=0.25):
    """Median profile of a normalised image across the line, sampled along its normal.

    Parameters
    ----------
    normalized : ndarray of shape (height, width)
        Image divided by its background (1 far from anything dark).
    line : InterfaceLine or MeniscusLine
    columns : ndarray of int
        Columns to average over (outside the capsule).
    reach, step : float
        Offsets from -reach to +reach px in steps of ``step`` (downward normal positive).

    Returns
    -------
    offsets, profile : ndarray of shape (M,)
    """
    offsets, samples = line_samples(normalized, line, columns, reach, step)
    return offsets, np.median(samples, axis=0)


def line_samples(normalized, line, columns, reach=10.0, step=0.25):
    """A normalised image sampled across the line along its normal, at each of ``columns``.

    Parameters as `line_profile`'s.

    Returns
    -------
    offsets : ndarray of shape (M,)
    samples : ndarray of shape (len(columns), M)
    """
    offsets = np.arange(-reach, reach + step / 2, step)
    # the normal per column: one for a straight line, the local one along a meniscus (`meniscus.MeniscusLine`)
    slope = line.slope_at(columns)
    norm = np.hypot(1.0, slope) if np.ndim(slope) else math.hypot(1.0, slope)
    normal_x, normal_y = np.reshape(-slope / norm, (-1, 1)), np.reshape(1.0 / norm, (-1, 1))
    x = columns[:, None] + offsets[None, :] * normal_x
    y = line.y_at(columns)[:, None] + offsets[None, :] * normal_y
    # interpolate within the band of rows the samples need, not the whole image; the band's
    # mirrored ends reach the samples attenuated by |sqrt(3) - 2|^BAND_MARGIN ~ 1e-7
    top = int(max(np.floor(y.min()) - BAND_MARGIN, 0))
    bottom = int(min(np.ceil(y.max()) + BAND_MARGIN + 1, normalized.shape[0]))
    if bottom - top < 2:
        return offsets, np.ones(x.shape)
    band = spline_coefficients(normalized[top:bottom])
    return offsets, sample_spline(band, y.ravel() - top, x.ravel()).reshape(x.shape)


def fit_line_profile(line, offsets, profile, blur, exact_jacobian=False, centre_at_free_blur=False):
    """Centre, width and darkness of a sharp band on a sharp liquid step, blurred by ``blur`` px.

    The model of ``profile`` (sampled along the downward normal, the upper
    liquid's level scaled to about 1) is: level ``a`` above the centre and
    ``a * ratio`` below it, times ``1 - darkness`` within ``width / 2`` of the
    centre, convolved with a Gaussian of sd ``blur``. ``line.kind`` sets the band:
    'dark' (darkness in [0, 1)), 'bright' (darkness negative: the band is brighter
    by -darkness), or 'step' (no band: the step alone, its centre fitted, width and
    darkness 0). Returns a new `InterfaceLine` with ``width``, ``darkness`` and the
    intercept moved to the band's centre (unchanged if the fit fails). ``exact_jacobian``
    gives the least squares the model's analytic Jacobian (the meniscus trace's many
    fits: a third faster, the same centres to 1e-6 px); the straight line's fits keep
    the finite differences their results were established with.

    ``centre_at_free_blur``: for a ``blur`` the image's edges do not tell
    (`edges._band_model`), the centre is taken from fits with the PSF free (the
    width and darkness stay those at ``blur``). The centre moves by ~0.6 px per px
    the blur is off (the liquids' step at the centre, blurred too much or too
    little, trades off against it), and the step is what tells the blur. This
    sharp band under a free Gaussian blur stands in for a line of another shape:
    a Gaussian line of sd 1 px under a Gaussian PSF of 1.5 px came out 0.05 px
    high, and 0.1 px high in Gaussian-band images of the independent microscope
    model at R0 = 40 px (the apex heights 0.36 % off). So the centre is
    `line_shape.fit_line_shape`'s, whose bands are uniform or Gaussian and whose
    PSFs are the edge profile's, started from this fit's centre and from the one
    at ``blur``: within 0.01 px on noiseless 1D profiles of uniform and Gaussian
    lines of 1-3 px under the three PSFs, started from a blur up to twice too small.
    """
    from ._least_squares import bounded_least_squares

    if line.kind == STEP:
        return _fit_step_profile(line, offsets, profile, blur)
    depth = float(np.max(profile) - np.min(profile))
    polarity = 1.0 if line.kind == "dark" else -1.0
    start = [float(offsets[np.argmin(polarity * profile)]), 2.0, polarity * min(max(depth, 0.05), 0.9),
             float(profile[0]), float(profile[-1] / profile[0])]
    start[0] = float(np.clip(start[0], -START_REACH, START_REACH))
    darkness = (0.0, 0.999) if line.kind == "dark" else (-MAX_BRIGHTNESS, 0.0)
    lower, upper = [-CENTRE_REACH, 0.05, darkness[0], 0.1, 0.2], [CENTRE_REACH, 20.0, darkness[1], 10.0, 5.0]
    fit = bounded_least_squares(lambda p: _band_model(p, offsets, blur) - profile, start,
                                (lambda p: _band_jacobian(p, offsets, blur)) if exact_jacobian else None, lower, upper)
    if not fit.success:
        return line
    centre, width, darkness, _, _ = fit.x
    fields = dict(width=float(width), darkness=float(darkness))
    if centre_at_free_blur:
        centre, fields["psf"] = _centre_at_free_blur(offsets, profile, fit.x, blur, (lower, upper))
    return _moved(line, centre, **fields)


def _centre_at_free_blur(offsets, profile, fitted, blur, bounds):
    """(centre px, PSF) of `line_shape.fit_line_shape`, started from the sharp band's fit with the blur free and
    from ``fitted`` (its fit at ``blur``, within ``bounds``), the PSF as (kind, size px); where that does not
    converge, the first start's centre and None."""
    from ._least_squares import bounded_least_squares
    from .line_shape import fit_line_shape

    (lower, upper), centre, width, darkness = bounds, *fitted[:3]
    free = bounded_least_squares(lambda p: _band_model(p[:5], offsets, p[5]) - profile, [*fitted, blur], None,
                                 lower + [0.3], upper + [5.0])
    starts = (free.x[0], centre) if free.success else (centre,)
    shape = fit_line_shape(offsets, profile, starts, width, free.x[5] if free.success else blur,
                           (darkness, lower[2], upper[2]))
    return (starts[0], None) if shape is None else (shape.centre, (shape.psf, shape.psf_size))


#: the most a bright band's level may exceed the liquids' (as -darkness)
MAX_BRIGHTNESS = 5.0
#: how far (px, along the normal) `fit_line_profile` may move the line's centre, and start it from the darkest
#: (or steepest) sample
CENTRE_REACH, START_REACH = 3.0, 2.9


def _fit_step_profile(line, offsets, profile, blur):
    """`fit_line_profile` of a plain step: the band model without a band, p = (centre, level, ratio)."""
    from ._least_squares import bounded_least_squares

    def expanded(p):
        return np.array([p[0], 0.0, 0.0, p[1], p[2]])

    start = [float(np.clip(offsets[np.argmax(np.abs(np.gradient(profile)))], -START_REACH, START_REACH)),
             float(profile[0]), float(profile[-1] / profile[0])]
    fit = bounded_least_squares(lambda p: _band_model(expanded(p), offsets, blur) - profile, start,
                                lambda p: _band_jacobian(expanded(p), offsets, blur)[:, [0, 3, 4]],
                                [-CENTRE_REACH, 0.1, 0.2], [CENTRE_REACH, 10.0, 5.0])
    if not fit.success:
        return line
    return _moved(line, fit.x[0], width=0.0, darkness=0.0)


def _moved(line, centre, **fields):
    """The line moved by ``centre`` px along its downward normal, with ``fields`` replaced."""
    return replace(line, intercept=line.intercept + centre * math.hypot(1.0, line.slope), **fields)


def _band_model(p, offsets, blur):
    """`fit_line_profile`'s model at p = (centre, width, darkness, level, ratio)."""
    from scipy.special import ndtr

    centre, width, darkness, level, ratio = p
    edges = centre + np.array([-width / 2, 0.0, width / 2])
    values = level * np.array([1.0, 1.0 - darkness, ratio * (1.0 - darkness), ratio])
    cumulative = ndtr((offsets[:, None] - edges[None, :]) / blur)
    return values[0] + cumulative @ np.diff(values)


def _band_jacobian(p, offsets, blur):
    """d `_band_model` / dp, shape (offsets.size, 5): the model is level + sum_k Phi((o - e_k) / blur) dv_k."""
    from scipy.special import ndtr

    centre, width, darkness, level, ratio = p
    scaled = (offsets[:, None] - (centre + np.array([-width / 2, 0.0, width / 2]))[None, :]) / blur
    density = np.exp(-0.5 * scaled**2) / (math.sqrt(2.0 * math.pi) * blur)  # -d Phi_k / d e_k
    cumulative = ndtr(scaled)
    steps = level * np.array([-darkness, (ratio - 1.0) * (1.0 - darkness), ratio * darkness])
    return np.column_stack([
        -(density @ steps),
        0.5 * (density[:, 0] * steps[0] - density[:, 2] * steps[2]),
        cumulative @ (level * np.array([-1.0, 1.0 - ratio, ratio])),
        1.0 + cumulative @ (steps / level),
        cumulative @ (level * np.array([0.0, 1.0 - darkness, darkness])),
    ])
