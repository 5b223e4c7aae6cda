"""Image -> subpixel outline -> folded profile and geometry: the extraction pipeline.

Steps (each in its own module): load (`loading`); interface line from the
columns showing it (`interface`); background per liquid (`background`); the
capsule as the dark object crossing the line (`segmentation`); subpixel
outline along normals with forward-model bias correction (`edges`); axis,
fold and geometry (`profile`). Where the line curves into a meniscus next to
the capsule (`meniscus`), the edge model draws it along the traced curve, and
the contact points are where the outline meets it. The outline must cross the
line twice and its halves must agree (a wrong interface line folds it about a
wrong axis); a failure or a warning names its stage: interface line, capsule
region, outline or contact points.

Pixel convention: x right, y down, pixel centres at integer coordinates.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from . import background as background_module
from . import edges, interface, meniscus as meniscus_module, profile as profile_module, segmentation
from ._huge_pages import without_huge_page_advice
from .loading import load_image
from .result import ContourResult

#: fraction of outline points without an edge crossing above which a warning is given
MISSING_WARNING = 0.01
#: first-pass points within this many px of a speck cut off the mask are bridged from their neighbours:
#: the opened mask still bulges by ~1 px over about the speck's width around it
SPECK_REACH = 6.0
#: px from the interface line within which what the opening cut off is the contact points' corner, not dust
#: (it shaves a sliver ~1.5 px high off the corner's tip)
CORNER_SHAVING = 2.5
#: the outline must pass from more than this many px below the interface line to more than this above it
#: (and back) once: wiggles within the line's band at a contact point are not crossings
CROSSING_BAND = 2.0
#: a line found departing from a given tilt's slope by more than this is turned to it (0.6 degrees: a tilt
#: read off the screen is good to about that, a wrong line is degrees off)
SLOPE_HINT = 0.01


def extract_contour(source, roi=None, interface_y=None, interface_tilt=None, invert=False,
                    stages=None, contact_rounding=0.0) -> ContourResult:
    """Extract the capsule's outline and profile from a side-view image.

    Parameters
    ----------
    source : str, path-like or ndarray
        Image file or array (see `load_image`): bright background, an interface
        (a thin dark or bright line, or the step between the liquids), a dark
        capsule or a dark-rimmed one across it.
    roi : tuple of 4 int, optional
        ``(x, y, width, height)`` region of interest, px.
    interface_y : float, optional
        A hint: y (px, of the whole image) of the interface line at the middle
        column of the image (or of the region); the line is then looked for
        within `interface.FINE_WINDOW` px of it instead of over the whole image.
    interface_tilt : float, optional
        A hint: the line's tilt, rad (positive clockwise on screen), kept (a
        line found more than `SLOPE_HINT` off in slope is turned to it);
        default 0 when ``interface_y`` is given, else searched.
    invert : bool
        A bright capsule on a dark background: the image is inverted first.
    stages : dict, optional
        Filled with what each stage found, for `contour.debug_plot.plot_stages`:
        ``image`` (the region, as extracted), ``origin`` (its top-left pixel in
        the whole image), then as far as the extraction got: ``line``
        (InterfaceLine), ``normalized`` (the image divided by the liquids' fitted field), ``mask``
        (the capsule region), ``first_pass`` ((x, y) in region px),
        ``edge_model`` (`edges.EdgeModel`, its ``profile`` the estimated edge
        profile), ``drawn_line`` (the line the edge model drew: ``line``, or
        a `meniscus.MeniscusLine` with its band fitted across it), ``outline``
        ((x, y) in region px) and, where a meniscus is traced, ``meniscus``
        (`MeniscusTrace.image_points`: the traced points and the contact
        points, region px).
    contact_rounding : float
        Apex radius (px) with which the contact curves round the corner at the line
        (`edges.fit_contacts`): 0 draws a kink, a membrane's or a liquid's corner; a shell
        is smooth there on the scale of its bending length, which the image alone cannot
        tell from the blur (`fitting.contact_rounding` takes it from a fitted shape).

    Returns
    -------
    ContourResult
        ``success`` False with a message naming the stage that failed
        (interface line, capsule region, outline, contact points) and what
        to try; a warning names the stage that is unsure.

    Raises
    ------
    ImageError
        Missing, unreadable, empty or constant image, not an image.
    ValueError
        Malformed ``roi``.
    """
    with without_huge_page_advice():
        image, offset = load_image(source, roi)
        if invert:
            image = float(np.max(image)) + float(np.min(image)) - image
        stages = {} if stages is None else stages
        stages.update(image=image, origin=offset)
        tilt = None if interface_tilt is None else math.tan(interface_tilt)
        result = _extract(image, _hint(image.shape, offset, interface_y, interface_tilt), tilt, stages,
                          contact_rounding)
    return _shift(result, offset) if result.success and offset != (0.0, 0.0) else result


#: what to try when a stage fails, by stage
ADVICE = {
    "interface line": "give --interface-y Y (px, the line's y at the image's middle column) and --interface-tilt "
                      "DEG, or a --roi that holds a stretch of the interface on both sides of the capsule",
    # the interface line sets the axis and the fold: a wrong line is the usual cause of both failures
    "outline": "check the interface line with --debug-plot and give --interface-y and --interface-tilt if it is "
               "wrong; a capsule that is not axisymmetric cannot be measured",
    "contact points": "check the interface line with --debug-plot and give --interface-y and --interface-tilt if it "
                      "is wrong",
}


def _failure(stage, problem, **fields):
    """A failed result, its message ``stage: problem`` followed by the stage's `ADVICE` if it has any."""
    advice = f"; {ADVICE[stage]}" if stage in ADVICE else ""
    return ContourResult(False, f"{stage}: {problem}{advice}", **fields)


def _hint(shape, offset, interface_y, interface_tilt):
    """The hinted interface as keyword arguments of `find_interface_line` (region px): {} without hints."""
    if interface_y is None and interface_tilt is None:
        return {}
    slope = math.tan(interface_tilt or 0.0)
    if interface_y is None:
        return {"slopes": (slope,)}
    middle = 0.5 * (shape[1] - 1)
    y = interface_y - offset[1]
    return {"near": interface.InterfaceLine(y - slope * middle, slope, 0, math.nan)}


def _extract(image, hint, slope, stages, contact_rounding):
    grouped = interface.grouped_image(image)
    line = _keeping_slope(interface.find_interface_line(image, **hint, grouped=grouped), slope, image.shape[1])
    if line is None:
        return _no_line(image)
    stages.update(line=line)
    # one image-sized scratch array serves each short-lived divided image in turn: a 12 MP frame's fresh
    # arrays cost page faults (`_huge_pages`)
    scratch = np.empty(image.shape)
    seg, columns = _segmented(image, background_module.fit_background(image, line), line, stages, scratch)
    if not seg.success:
        return _failure("capsule region", seg.message, interface=line, interface_tilt=line.tilt)
    line, liquids, surroundings = _refit_without_capsule(image, grouped, line, seg.mask, slope)
    background, normalized = liquids.divide(image, line)
    divided_along = line
    np.copyto(scratch, normalized)
    x, y, nx, ny = _first_pass(_divide_line(scratch, line, columns), seg, line)
    stages.update(line=line, normalized=normalized, mask=seg.mask, first_pass=(x, y))
    upper, lower, depth = _profiled_points(line, x, y, nx, ny)
    model = edges.estimate_edge_model(normalized, x, y, nx, ny, upper, lower, depth)
    stages.update(edge_model=model)
    relative = liquids.divided(image, out=scratch)
    line = _line_model(relative, line, seg.mask, model)
    if model.locate == "minimum" and line.psf is not None:
        model, line = _band_under_line_psf(normalized, (x, y, nx, ny), (upper, lower, depth), relative, line, seg.mask)
        stages.update(edge_model=model)
    traced = _traced(relative, line, seg.mask, model)
    drawn = _drawn_line(line, traced, x, y)
    if drawn is not line:
        drawn = _with_meniscus_band(relative, drawn, seg.mask, model)
    liquids.redivide(image, background, normalized, divided_along, drawn)
    np.copyto(scratch, normalized)  # ``relative`` is done with
    outline_x, outline_y, missing, correction = edges.refine(normalized, background, drawn, model, x, y, nx, ny,
                                                             _divide_line(scratch, line, columns))
    if drawn is not line:
        # the contact points where the refined outline meets the meniscus, for the contact fits' frames
        refined = _drawn_line(drawn.far_field, traced, outline_x, outline_y)
        liquids.redivide(image, background, normalized, drawn, refined)
        drawn = refined
    outline_x, outline_y, fits = edges.fit_contacts(normalized, background, drawn, model, outline_x, outline_y,
                                                    contact_rounding)
    stages.update(line=line, drawn_line=drawn, outline=(outline_x, outline_y))
    result = _package(outline_x, outline_y, line, model, missing, seg, correction, fits, traced, contact_rounding)
    if result.meniscus is not None:
        stages.update(meniscus=result.meniscus.image_points(result.profile.axis_u, line))
    return result


def _band_under_line_psf(normalized, points, profiled, relative, line, mask):
    """The edge model of a dark band without a step estimated under the PSF its interface ``line`` measured
    (`InterfaceLine.psf`), and the line's band fitted under that blur (its centre kept: the fit with the PSF free
    placed it).

    The band's own profile does not tell its width from the blur: a 2 px Gaussian band under a Gaussian PSF
    of 1.5 px was estimated as 2.34 px under 0.88 px, and the contact radius came out 0.6-0.8 % small at
    R0 = 40 px (the corner's pixels see the split). The liquids' step across the line is sharp, so the line's
    profile tells the PSF.
    """
    from dataclasses import replace

    model = edges.estimate_edge_model(normalized, *points, *profiled, band_psf=line.psf)
    fitted = _line_model(relative, line, mask, model, free_blur=False)
    return model, replace(fitted, intercept=line.intercept, psf=line.psf)


def _traced(relative, line, mask, model):
    """`meniscus.trace_line`'s points from ``line``, its band (or step) fitted (`_line_model`); None where nothing is
    traced (a dark line whose band could not be fitted)."""
    if line.kind == "dark" and not math.isfinite(line.width):
        return None
    return meniscus_module.trace_line(relative, line, mask, model.blur)


def _drawn_line(line, traced, outline_x, outline_y):
    """The line the edge model draws: the far-field ``line``, or a `meniscus.MeniscusLine` where one is traced.

    Parameters
    ----------
    line : InterfaceLine
        The far-field line.
    traced : tuple or None
        `_traced`'s points.
    outline_x, outline_y : ndarray of shape (M,)
        An outline (px): its axis, and the contact points where it meets the traced line.

    Returns
    -------
    InterfaceLine or MeniscusLine
    """
    trace, folded = _traced_meniscus(traced, line, outline_x, outline_y)
    return line if trace is None else meniscus_module.MeniscusLine.of(trace, line, folded.axis_u)


def _traced_meniscus(traced, line, outline_x, outline_y):
    """(`MeniscusTrace`, the outline's `profile.FoldedPoints`) of the traced points and an outline (px); (None, None)
    without a meniscus."""
    if traced is None:
        return None, None
    folded = profile_module.fold_points(*profile_module.to_interface_frame(outline_x, outline_y, line))
    trace = meniscus_module.meniscus_trace(*traced, line, folded)
    return (None, None) if trace is None else (trace, folded)


def _keeping_slope(line, slope, width):
    """The line found, turned to a given slope it departs from by over `SLOPE_HINT`, about its point at the
    middle of the image's ``width`` (px; where a hinted y is given).

    The line search refines a hinted line's slope freely and can wander off to
    something straighter and darker (a scratch across the capsule): a tilt the
    user gave is kept.
    """
    if line is None or slope is None or abs(line.slope - slope) <= SLOPE_HINT:
        return line
    from dataclasses import replace

    middle = 0.5 * (width - 1)
    return replace(line, slope=slope, intercept=line.y_at(middle) - slope * middle)


def _no_line(image):
    """The failure when no interface line is found, saying so when a dark object meets the border."""
    problem = "no interface line (a thin line or the step between the liquids) crosses the image"
    touching = segmentation.border_object(image)
    if touching == "arm":
        return ContourResult(False, f"interface line: {problem}, and a dark object hangs from its border (a pendant "
                                    "drop?); only a capsule across a liquid-liquid interface can be measured")
    if touching == "cut":
        return ContourResult(False, f"interface line: {problem}, and a dark object is cut by its border; the capsule "
                                    "must lie wholly inside the image, with a stretch of the interface on both sides")
    return _failure("interface line", problem)


def _noise(normalized, line):
    """Robust noise sd of a normalised image away from the line, from differences of neighbouring pixels.

    Not from the levels themselves: before the capsule is known, a bright rim
    capsule's interior (~0.85 over a quarter of the image) would count as noise.
    """
    # every 4th row: plenty for a robust noise level
    sampled = normalized[::4]
    rows, columns = np.indices(sampled.shape, sparse=True)
    far = np.abs(line.offset(columns, 4 * rows)) > 10
    # a difference of two pixels has sd sqrt(2) noise
    difference = np.diff(sampled, axis=1)[far[:, 1:] & far[:, :-1]]
    if not difference.size:
        return 0.0
    return 1.4826 * float(np.median(np.abs(difference - np.median(difference)))) / math.sqrt(2.0)


def _segmented(image, liquids, line, stages, scratch):
    """The capsule's `segmentation.Segmentation`, and the columns the line's profile comes from (None: all).

    The image is divided by the liquids' `background.Background` first, into ``scratch`` (float64, the
    image's shape; overwritten, not kept). With the
    line's profile the median over all columns, a capsule that spans over half
    the width but not far across the line (R0 = 40 px in a 200 px wide image)
    makes it the capsule's own profile, dividing which splits the capsule at the
    line: if no capsule crosses the line, the profile is taken again from the
    columns clear of it (`_clear_columns`). Failing, ``stages`` gains the image
    divided by its background, for the debug plot.
    """
    normalized = liquids.divided(image, line, out=scratch)
    noise = _noise(normalized, line)
    seg = segmentation.segment_capsule(_divide_line(normalized, line), line, noise)
    if seg.message == segmentation.MESSAGES["not crossing"]:
        normalized = liquids.divided(image, line, out=scratch)  # the first one has the line divided out
        columns = _clear_columns(normalized, line)
        retried = segmentation.segment_capsule(_divide_line(normalized, line, columns), line, noise)
        if retried.success:
            return retried, columns
    if not seg.success:
        stages.update(normalized=liquids.divided(image, line))
    return seg, None


#: a column whose median level across the line's band is below this is a dark object's: the line, a few
#: px wide, darkens under half of the band's 20 px, a dark capsule's silhouette all of it
CLEAR_LEVEL = 0.5


def _clear_columns(normalized, line):
    """The columns (ndarray of int) whose median across the line's band is above `CLEAR_LEVEL`, or all if none."""
    columns = np.arange(normalized.shape[1])
    _, samples = interface.line_samples(normalized, line, columns)
    clear = columns[np.median(samples, axis=1) > CLEAR_LEVEL]
    return clear if clear.size else columns


def _divide_line(normalized, line, over=None):
    """Divide out the line's median profile over the columns ``over`` (default all) so that it does not join the
    capsule to the borders: in place, ``normalized`` returned."""
    columns = np.arange(normalized.shape[1])
    offsets, profile = interface.line_profile(normalized, line, columns if over is None else over)
    profile = profile / max(float(np.median(np.concatenate([profile[:8], profile[-8:]]))), 1e-12)
    top, bottom = _rows_within(line, offsets[-1], normalized.shape)
    distance = line.offset(columns[None, :], np.arange(top, bottom)[:, None])
    near = np.abs(distance) < offsets[-1]
    band = normalized[top:bottom]
    band[near] /= np.maximum(np.interp(distance[near], offsets, profile), 0.05)
    return normalized


def _rows_within(line, reach, shape):
    """[top, bottom) of the image rows holding every pixel within ``reach`` px of the line."""
    rows, columns = shape
    ends = line.y_at(np.array([0.0, columns - 1.0]))
    half = reach * math.hypot(1.0, line.slope)
    return (int(np.clip(math.floor(ends.min() - half), 0, rows)),
            int(np.clip(math.ceil(ends.max() + half) + 1, 0, rows)))


def _refit_without_capsule(image, grouped, line, mask, slope):
    import cv2

    surroundings = cv2.dilate(mask.astype(np.uint8), np.ones((25, 25), np.uint8)).astype(bool)
    refit = _keeping_slope(interface.find_interface_line(image, excluded_columns=surroundings.any(axis=0),
                                                         near=line, grouped=grouped), slope, image.shape[1])
    line = refit if refit is not None else line
    return line, background_module.fit_background(image, line, surroundings), surroundings


def _first_pass(normalized, seg, line):
    """Outline points near the edge from the mask, moved to the segmentation level's crossing."""
    import cv2

    x, y = edges.mask_outline(seg.mask)
    x, y, nx, ny = edges.resample(x, y, spacing=1.0, smoothing=2.0)
    offsets = np.arange(-12.0, 12.0 + edges.STEP / 2, edges.STEP)
    # presmoothed only around the outline: cv2's Gaussian reaches 4 sd on float images, so the window
    # sampled (16 px around the points) gets the values a blur of the whole image would give it
    top, bottom, left, right = edges._window(x, y, normalized.shape, 16.0 + math.ceil(4 * edges.PRESMOOTH))
    blurred = cv2.GaussianBlur(normalized[top:bottom, left:right], (0, 0), edges.PRESMOOTH)
    coefficients, (window_left, window_top) = edges.spline_window(blurred, x - left, y - top, 16.0)
    profiles = edges.sample_profiles(coefficients, x, y, nx, ny, offsets, (window_left + left, window_top + top))
    # a fixed level here: local levels need the edge model, which needs these points
    found = _fixed_level_crossing(profiles, offsets, seg.threshold)
    # next to a speck cut off the mask, the crossings follow the speck and the mask's outline still bulges
    # a little: those points are bridged from their neighbours' positions
    dust = _near_specks(seg.specks, line, x, y)
    position = edges.fill_gaps(np.where(dust, np.nan, found))
    x, y = edges.bridge_gaps(np.where(dust, np.nan, x + position * nx), y + position * ny, 1.0)
    return edges.resample(x, y, spacing=edges.SPACING, smoothing=1.0)


#: the points whose profiles estimate the edge model lie this far (px) from the interface line, and so do
#: their profiles' deepest samples (on the same side): the line, a few px wide and blurred, stays out of them
LINE_CLEARANCE, SAMPLES_CLEARANCE = 15.0, 5.0
#: fewest such points (50 px of outline): below, the profiles are taken less deep (by `PROFILE_SHRINK` at a time,
#: to `edges.MIN_PROFILE_DEPTH`), and at the least depth those near the line whose profiles cross it are used too
MIN_PROFILED = 100
PROFILE_SHRINK = 0.8


def _profiled_points(line, x, y, normal_x, normal_y):
    """Which points' profiles estimate the edge model, and how deep: (upper, lower, depth), the masks above and
    below the line and the depth (px) inside the outline the profiles reach.

    Not those whose profile crosses the line: near a contact point the inward
    normal runs towards the line, and the deep samples that read the interior
    read the line (seen through the capsule) and the other liquid instead; a
    rim's interior level moves the step by ~2.7 px per unit level (at R0 =
    60 px, 0.025 px outward). The profiles reach `edges.PROFILE_REACH` deep
    where `MIN_PROFILED` points allow; a small capsule's caps are not that
    high (R0 = 40 px: 26 px, no point's profile clear of the line at 25 px,
    261 at 15 px), and every point's, crossing the line and reaching the other
    cap's rim, put a 4 px exponential rim at 5 px and its interior 0.15 too
    dark, and the outline 0.14 px out.
    """
    offset = line.offset(x, y)
    upper, lower = offset < -LINE_CLEARANCE, offset > LINE_CLEARANCE
    depth = edges.PROFILE_REACH[0]
    while True:
        deepest = line.offset(x - depth * normal_x, y - depth * normal_y)
        clear = (np.sign(deepest) == np.sign(offset)) & (np.abs(deepest) > SAMPLES_CLEARANCE)
        if np.sum((upper | lower) & clear) >= MIN_PROFILED:
            return upper & clear, lower & clear, depth
        if depth * PROFILE_SHRINK < edges.MIN_PROFILE_DEPTH:
            return upper, lower, depth
        depth *= PROFILE_SHRINK


def _near_specks(specks, line, x, y):
    """Points within `SPECK_REACH` px of a pixel that the segmentation cut off as a speck.

    A piece cut off that reaches within `CORNER_SHAVING` px of the interface line is the contact points' corner,
    all of it: the line found so far lies up to ~1 px off its centre, towards the darker liquid, and a corner's
    tip cut off 4 px high (a shell's, with a 6 px dark band) reached past the band on the other side; its points
    bridged as dust, a cubic across the corner put the first pass 5.5 px inside, beyond `edges.refine`'s reach.
    """
    import cv2

    # only specks within reach of the points matter: the distances are taken in their window
    top, bottom, left, right = edges._window(x, y, specks.shape, SPECK_REACH + 4.0)
    specks = specks[top:bottom, left:right]
    rows, columns = np.nonzero(specks)
    within = np.abs(line.offset(columns + left, rows + top)) <= CORNER_SHAVING
    if within.any():
        # each piece with a pixel within the band filled with 2 (a flood fill visits that piece's pixels alone)
        pieces = specks.astype(np.uint8)
        for row, column in zip(rows[within], columns[within]):
            if pieces[row, column] == 1:
                cv2.floodFill(pieces, None, (int(column), int(row)), 2, flags=8)
        specks = pieces == 1
    if not specks.any():
        return np.zeros(x.shape, bool)
    distance = cv2.distanceTransform((~specks).astype(np.uint8), cv2.DIST_L2, 5)
    rows = np.clip(np.rint(y).astype(int) - top, 0, specks.shape[0] - 1)
    columns = np.clip(np.rint(x).astype(int) - left, 0, specks.shape[1] - 1)
    return distance[rows, columns] < SPECK_REACH


def _fixed_level_crossing(profiles, offsets, level):
    difference = profiles - level
    first, second = difference[:, :-1], difference[:, 1:]
    up = (first < 0) & (second >= 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        position = offsets[:-1][None, :] + first / (first - second) * np.diff(offsets)[None, :]
    position = np.where(up, position, np.inf)
    best = np.argmin(np.abs(position), axis=1)
    found = position[np.arange(len(best)), best]
    return np.where(np.isfinite(found), found, np.nan)


def _line_model(relative, line, mask, model, free_blur=None):
    """The line the edges are modelled with, the contour's frame and the meniscus trace's far field: its band (or
    step) fitted on ``relative`` (image / upper liquid's background) outside the capsule (the forward model of the
    edges draws a dark or bright band). Its centre is fitted with the blur free where ``free_blur`` (default: where
    the edge ``model`` is a dark band without a step, which does not tell the blur).

    A bright line as found lay ~1.3 px off its centre, which put the apex heights 1.7 % off and the contact
    radius 0.33 % (shell, R0 = 150 px, `benchmarks/extraction_accuracy.py`'s bright-line variant); centred by
    the band fit they are within 0.03 %. A bright line and a plain step are located by the line search's detector to
    ~1 px (its response peaks off a bright band's centre on a liquid step); the
    band model's fit centres them as it does a dark line. A faint line, or a line
    on liquids far apart, is found as the step: the step alone put it 0.66-0.89 px
    off (a 5 % line; liquids 40 % apart, `benchmarks/extraction_accuracy.py`), so
    where a band fits there (`_has_band`) the line is that band. It was drawn as the step
    while the liquids' background stepped at the pixels' centres (drawn as the band, the
    40 % step's contact radius came out 0.23 % off, 0.01 % as the step); with the row the
    line crosses mixed in proportion (`background`), drawing the step without its band put
    the contact points 0.55 px out (contact radius +0.25 % under shot noise; the contact
    fits' RMS 0.021, as the band 0.008), and as the band it is within 0.03 %.
    """
    # a dark band without a step does not tell the blur (`edges._band_model`), unless measured on the line
    free_blur = model.locate == "minimum" if free_blur is None else free_blur
    fitted = _followed_band_fit(relative, line, mask, model, centre_at_free_blur=free_blur)
    if fitted is None:
        return line
    if line.kind != interface.STEP:
        return fitted
    for kind in ("dark", "bright"):
        banded = _followed_band_fit(relative, replace(line, kind=kind), mask, model, centre_at_free_blur=free_blur)
        if banded is not None and _has_band(banded):
            return banded
    return fitted


#: times `_followed_band_fit` samples the profile again about a fit that ended at its reach
FOLLOW_STEPS = 3


def _followed_band_fit(relative, line, mask, model, **options):
    """`_band_fit` across ``line`` itself, sampled again about the fitted centre while it ends at the fit's reach.

    The line search can place a line on liquids far apart or of low contrast 4-5 px off its centre (on
    noiseless images of the independent microscope model: a 5 % line 3.3 px, a line on liquids 40 % apart
    4.4 px); the fit moves the centre at most `interface.CENTRE_REACH`, and stopped there 0.3 and 1.4 px short.
    A fit that still ends at its reach after `FOLLOW_STEPS` follows finds no band: the first fit is returned.
    """
    first = fitted = _band_fit(relative, line, line, mask, model, **options)
    for _ in range(FOLLOW_STEPS):
        if _within_reach(line, fitted):
            return fitted
        line, fitted = fitted, _band_fit(relative, fitted, fitted, mask, model, **options)
    return fitted if _within_reach(line, fitted) else first


def _within_reach(line, fitted):
    """Whether a band fit about ``line`` (None: failed) ended inside the reach it starts from."""
    if fitted is None:
        return True
    return abs(fitted.intercept - line.intercept) / math.hypot(1.0, line.slope) < interface.START_REACH


#: the least darkness (or brightness) of a band fitted on a line found as a step for the band to count: a plain
#: step's band fits came out 0.2-0.4 % dark, a 5 % line's 3.6-4.5 %
MIN_BAND_DARKNESS = 0.02
#: the widths (px) a band fitted on a step may have to count: not a spike, nor at the fit's bound of 20 px
BAND_WIDTHS = (0.5, 19.0)


def _has_band(line):
    """Whether a band fitted on a line found as a step is a band: dark (or bright) enough and of a line's width."""
    return bool(abs(line.darkness) >= MIN_BAND_DARKNESS and BAND_WIDTHS[0] <= line.width <= BAND_WIDTHS[1])


def _band_fit(relative, across, line, mask, model, **options):
    """`interface.fit_line_profile` of ``line`` on the profile of ``relative`` across the line ``across`` (an
    `InterfaceLine` or a `meniscus.MeniscusLine`), in the columns 20 px clear of the capsule and 10 of the
    borders; None where fewer than 10 are."""
    import cv2

    surroundings = cv2.dilate(mask.astype(np.uint8), np.ones((41, 41), np.uint8)).astype(bool)
    columns = np.flatnonzero(~surroundings.any(axis=0))
    columns = columns[(columns > 10) & (columns < mask.shape[1] - 11)]
    if columns.size < 10:
        return None
    offsets, profile = interface.line_profile(relative, across, columns)
    # the profile is sampled unsmoothed: blur plus the pixel's own area
    return interface.fit_line_profile(line, offsets, profile, math.sqrt(model.blur**2 + 1.0 / 12.0), **options)


def _with_meniscus_band(relative, drawn, mask, model):
    """A `meniscus.MeniscusLine` with its band fitted across it, as `_line_model` fits it across the straight line.

    Along the straight line the meniscus' tails smear the profile: its band came out 3.3-3.7 px wide and
    0.09-0.11 dark on the images of tests/meniscus_cases.py, against 3.2 px and 0.115 on the same images
    with a flat interface.
    """
    from dataclasses import replace

    fitted = _band_fit(relative, drawn, drawn.far_field, mask, model)
    if fitted is None:
        return drawn
    return replace(drawn, far_field=replace(drawn.far_field, width=fitted.width, darkness=fitted.darkness))


def _package(outline_x, outline_y, line, model, missing, seg, correction, fits, traced=None, rounding=0.0):
    u, z = profile_module.to_interface_frame(outline_x, outline_y, line)
    found = {"interface": line, "interface_tilt": line.tilt}
    crossings = _line_crossings(z)
    if crossings != 2:
        return _failure("contact points", f"the outline crosses the interface line {crossings} times, not twice",
                        **found)
    meniscus = _traced_meniscus(traced, line, outline_x, outline_y)[0]
    contacts = () if meniscus is None else (meniscus.contact_r, meniscus.contact_z)
    folded = profile_module.fold_outline(u, z, *contacts)
    limit = profile_module.asymmetry_failure(folded.rest_radius)
    if folded.asymmetry > limit:
        return _failure("outline", f"its left and right halves differ by {folded.asymmetry:.2g} px RMS, far beyond "
                                   f"noise (limit {limit:.2g} px)", **found)
    axis_x, interface_y = profile_module.from_interface_frame(folded.axis_u, 0.0, line)
    warnings = _warnings(folded, missing, outline_x.size, model, fits)
    return ContourResult(True, "contour extracted", tuple(warnings), "image", outline_x, outline_y, folded,
                         float(axis_x), float(interface_y), line.tilt, line, model.kind, model.blur, missing,
                         meniscus, float(rounding), extra={"edge_model": model, "correction_rms": correction,
                                          "ignored_objects": seg.ignored, "contact_fits": len(fits)})


def _line_crossings(z):
    """How often a closed outline (heights z above the line, px) passes from below -band to above +band or back."""
    side = np.sign(np.where(np.abs(z) > CROSSING_BAND, z, 0.0))
    side = side[side != 0]
    return int(np.count_nonzero(side != np.roll(side, 1))) if side.size else 0


def _warnings(folded, missing, count, model, fits):
    warnings = []
    for side, name in ((1, "right"), (-1, "left")):
        if all(fit.side != side for fit in fits):
            warnings.append(f"contact points: the {name} one could not be fitted; the outline there comes from "
                            "crossings along normals, which the interface line biases")
    if not folded.edge_resolved:
        warnings.append(f"contact points: rim radius {folded.edge_radius:.2g} px is below "
                        f"{profile_module.UNRESOLVED_EDGE_RADIUS:g} px: not resolved (the curvature is a lower bound, "
                        "E_B an upper bound)")
    limit = max(profile_module.ASYMMETRY_PX, profile_module.ASYMMETRY_FRACTION * folded.rest_radius)
    if folded.asymmetry > limit:
        warnings.append(f"outline: left and right halves differ by {folded.asymmetry:.2g} px RMS: the capsule looks "
                        "tilted or not axisymmetric, or the interface line is off (see --debug-plot)")
    if missing > MISSING_WARNING * count:
        warnings.append(f"outline: {missing} of {count} points had no edge crossing (filled from neighbours)")
    if model.kind == "rim" and model.rim_width < 2 * model.blur:
        warnings.append(f"outline: rim width {model.rim_width:.2g} px is below twice the blur ({model.blur:.2g} px)")
    return warnings


def _shift(result, offset):
    """Move a result from region-of-interest px to full-image px."""
    from dataclasses import replace

    dx, dy = offset
    line = result.interface
    moved = replace(line, intercept=line.intercept + dy - line.slope * dx)
    return replace(result, outline_x=result.outline_x + dx, outline_y=result.outline_y + dy,
                   axis_x=result.axis_x + dx, interface_y=result.interface_y + dy, interface=moved)
