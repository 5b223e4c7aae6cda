"""Pixel-level segmentation: the capsule is the dark object that crosses the interface line.

Works on the background-normalised image with the interface line divided
out, so that the line does not join the capsule to the image borders. Holes
are filled (a bright interior inside a dark rim belongs to the capsule). Objects that do not reach both sides of the
line (specks, debris) are ignored; small objects crossing it are too. What
is not one free capsule wholly inside the image is refused with the reason
(`MESSAGES`): several capsules, one cut by the border, one held by a needle
or a capillary reaching in from the border.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: an object crossing the line counts as a second capsule above this fraction of the largest one's area
SECOND_CANDIDATE_FRACTION = 0.1
#: how many of the darkest pixels set the dark level
DARKEST_PIXELS = 100
#: smallest capsule area, px
MIN_AREA = 200
#: diameter (px) of the disc the capsule's mask is opened with: dust specks and debris up to 8 px
#: across that touch the capsule are cut off (they cannot hold the disc), while the outline, whose
#: curvature radius is far above the disc's except at the contact points, keeps its shape
SPECK_OPENING = 11
#: diameter (px) of the disc `border_object` closes its thresholded image with before holes are filled:
#: a rim 2 px wide, blurred and noisy, dips above the threshold in places
RIM_BRIDGE = 5
#: an opened mask keeping less than this fraction of the region was a rim that did not close (a ring)
OPENED_FRACTION = 0.5
#: a thin arm from the border (`_has_arm`): its width there below this fraction of the object's extent along
#: the border, and kept over this many widths into the image
ARM_WIDTH_FRACTION, ARM_LENGTH = 0.25, 3.0


#: why no capsule region was found, each with what to try
MESSAGES = {
    "nothing dark": "no capsule: nothing in the image is clearly darker than the background; for a bright capsule "
                    "on a dark background give --invert",
    "not crossing": "no capsule crossing the interface line; check the line (--debug-plot) and give --interface-y "
                    "and --interface-tilt if it is wrong, or --invert for a bright capsule on a dark background",
    "several": "several candidate capsules cross the interface line; select one with --roi",
    "cut": "the capsule is cut by the image border; it must lie wholly inside the image (and inside --roi)",
    "held": "a thin object reaches from the image border to the capsule (a needle or a capillary holding it?); "
            "only a free capsule at an interface can be measured",
    "open": "the capsule's dark edge does not close around it (a rim too faint or broken); select the capsule with "
            "--roi, or check the image's focus",
}


@dataclass(frozen=True)
class Segmentation:
    """Outcome of `segment_capsule`.

    Attributes
    ----------
    success : bool
    message : str
        One of `MESSAGES`: the problem and what to try.
    mask : ndarray of bool, shape (height, width), or None
        The capsule, holes filled.
    dark_level : float
        Typical normalised level of the darkest part of the capsule.
    threshold : float
        Normalised level used to segment.
    ignored : int
        Dark objects ignored (not crossing the line, or small).
    specks : ndarray of bool, shape (height, width), or None
        What the opening cut off the capsule's region (specks touching it).
    """

    success: bool
    message: str
    mask: np.ndarray | None = None
    dark_level: float = np.nan
    threshold: float = np.nan
    ignored: int = 0
    specks: np.ndarray | None = None


def segment_capsule(normalized, line, noise):
    """Segment the capsule in a normalised image (background 1, line divided out).

    Parameters
    ----------
    normalized : ndarray of shape (height, width)
    line : InterfaceLine
    noise : float
        Noise sd of ``normalized`` on the background.

    Returns
    -------
    Segmentation
    """
    import cv2

    smooth = cv2.GaussianBlur(normalized.astype(np.float32), (0, 0), 1.0)
    # the level of the darkest ~0.1% (a thin rim can be well under 1% of a large image)
    dark_level = _darkest(smooth) if smooth.size > 2 * DARKEST_PIXELS else float(np.min(smooth))
    if dark_level > 1.0 - max(8.0 * noise, 0.08):
        return Segmentation(False, MESSAGES["nothing dark"])
    threshold = 0.5 * (1.0 + dark_level)
    # holes filled before the opening: a thin rim, broken by it, would no longer hold its interior
    filled = _fill_holes((smooth < threshold).astype(np.uint8))
    filled = cv2.morphologyEx(filled, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(filled, connectivity=8)
    crossing = [label for label in range(1, count)
                if stats[label, cv2.CC_STAT_AREA] >= MIN_AREA and _crosses(labels, label, line, stats[label])]
    if not crossing:
        return Segmentation(False, MESSAGES["not crossing"],
                            dark_level=dark_level,
                            threshold=threshold, ignored=count - 1)
    areas = np.array([stats[label, cv2.CC_STAT_AREA] for label in crossing])
    order = np.argsort(areas)[::-1]
    if len(crossing) > 1 and areas[order[1]] > SECOND_CANDIDATE_FRACTION * areas[order[0]]:
        return Segmentation(False, MESSAGES["several"],
                            dark_level=dark_level, threshold=threshold)
    label = crossing[order[0]]
    left, top, width, height = (int(stats[label, k]) for k in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP,
                                                                  cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
    region = labels == label
    rows, columns = normalized.shape
    if left <= 0 or top <= 0 or left + width >= columns or top + height >= rows:
        return Segmentation(False, _border_problem(region), dark_level=dark_level, threshold=threshold)
    window = _around(top, left, height, width, SPECK_OPENING, region.shape)
    opened = np.zeros_like(region)
    opened[window] = _without_specks(region[window])
    if np.sum(opened[window]) < OPENED_FRACTION * stats[label, cv2.CC_STAT_AREA]:
        return Segmentation(False, MESSAGES["open"], dark_level=dark_level, threshold=threshold)
    specks = np.zeros_like(region)
    specks[window] = region[window] & ~opened[window]
    return Segmentation(True, "segmented", opened, dark_level, threshold, count - 2, specks)


def _around(top, left, height, width, margin, shape):
    """The slices of a box grown by ``margin`` px on each side, within an array of ``shape``.

    The opening of an object inside it, `margin` at least the disc's radius, equals that of the whole array there.
    """
    rows, columns = shape
    return (slice(max(top - margin, 0), min(top + height + margin, rows)),
            slice(max(left - margin, 0), min(left + width + margin, columns)))


def _darkest(smooth):
    """The `DARKEST_PIXELS`-th lowest value of ``smooth`` (``np.partition``'s, without partitioning all of it).

    A strided sample's low quantile bounds it from above: only the values at or below that bound are partitioned
    (the whole array if too few are).
    """
    values = smooth.ravel()
    stride = max(values.size // 100000, 1)
    sample = values[::stride]
    rank = min(int(4 * DARKEST_PIXELS * sample.size / values.size) + 1, sample.size - 1)
    candidates = values[values <= np.partition(sample, rank)[rank]]
    if candidates.size <= DARKEST_PIXELS:
        candidates = values
    return float(np.partition(candidates, DARKEST_PIXELS)[DARKEST_PIXELS])


def _border_problem(region):
    """Why an object touching the image border is not a capsule to measure: held by an arm, or cut."""
    return MESSAGES["held"] if _has_arm(region) else MESSAGES["cut"]


def _has_arm(region):
    """True if a thin arm of the mask (a needle, a capillary) runs in from one of the image's borders.

    An arm keeps about its width at the border (under `ARM_WIDTH_FRACTION` of the
    object's extent along that border) for `ARM_LENGTH` times that width into the
    image; an object cut by the border widens at once (a capsule's rim meets the
    border at an angle, not parallel to it).

    Parameters
    ----------
    region : ndarray of bool, shape (height, width)
        One connected object.
    """
    for side in (region, region[::-1], region.T, region.T[::-1]):  # top, bottom, left, right border first
        widths = side.sum(axis=1)
        at_border = int(widths[0])
        if at_border == 0 or at_border > ARM_WIDTH_FRACTION * np.count_nonzero(side.any(axis=0)):
            continue
        reach = min(int(ARM_LENGTH * at_border) + 2, widths.size)
        if np.all(widths[:reach] <= 1.5 * at_border + 2):
            return True
    return False


def border_object(image):
    """How the image's largest dark object meets the border: 'arm' (held by a thin arm), 'cut', or None.

    For images in which no interface was found (a pendant drop on its needle, a
    capsule cut by the border that hides most of the line): the object is what
    is darker than halfway from the median level (the background) to the darkest
    ~0.1%. None also for an object that does not touch the border, and for a band
    from the left border to the right one (a line, not an object).

    Parameters
    ----------
    image : ndarray of shape (height, width)

    Returns
    -------
    str or None
    """
    import cv2

    smooth = cv2.GaussianBlur(image.astype(np.float32), (0, 0), 1.0)
    if smooth.size <= 2 * DARKEST_PIXELS:
        return None
    dark = _darkest(smooth)
    binary = _fill_holes(_bridged(smooth < 0.5 * (float(np.median(smooth)) + dark)))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
    if count < 2:
        return None
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    left, top, width, height = (int(stats[largest, k]) for k in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP,
                                                                    cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
    rows, columns = image.shape
    touches = left == 0 or top == 0 or left + width == columns or top + height == rows
    if stats[largest, cv2.CC_STAT_AREA] < MIN_AREA or not touches or width == columns:
        return None
    return "arm" if _has_arm(labels == largest) else "cut"


def _bridged(binary):
    """The thresholded image closed with a disc of `RIM_BRIDGE` px: gaps in a thin dark rim bridged."""
    import cv2

    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (RIM_BRIDGE, RIM_BRIDGE))
    return cv2.morphologyEx(binary.astype(np.uint8), cv2.MORPH_CLOSE, disc)


def _without_specks(mask):
    """The mask opened with a disc of `SPECK_OPENING` px: specks touching the capsule cut off."""
    import cv2

    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (SPECK_OPENING, SPECK_OPENING))
    return cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, disc).astype(bool)


def _fill_holes(binary):
    import cv2

    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    filled = np.zeros_like(binary)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    return filled


def _crosses(labels, label, line, stats):
    """True if the object ``label`` of ``labels`` has pixels at least 2 px above and 2 px below the line."""
    import cv2

    left, top, width, height = (int(stats[k]) for k in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP,
                                                        cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
    rows, columns = np.nonzero(labels[top:top + height, left:left + width] == label)
    offsets = line.offset(columns + left, rows + top)
    return bool(offsets.min() < -2.0 and offsets.max() > 2.0)
