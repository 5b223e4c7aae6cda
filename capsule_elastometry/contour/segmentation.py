"""Pixel-level segmentation: the capsule is the dark object that crosses the interface line.

Works on the background-normalised image with the interface line divided
out, so that the line does not join the capsule to the image borders. Holes
are filled (a bright interior inside a dark rim belongs to the capsule).
Objects that do not reach both sides of the line (specks, debris) are
ignored; small objects crossing it are too.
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


@dataclass(frozen=True)
class Segmentation:
    """Outcome of `segment_capsule`.

    Attributes
    ----------
    success : bool
    message : str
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
    dark_level = float(np.partition(smooth.ravel(), DARKEST_PIXELS)[DARKEST_PIXELS]) if smooth.size > \
        2 * DARKEST_PIXELS else float(np.min(smooth))
    if dark_level > 1.0 - max(8.0 * noise, 0.08):
        return Segmentation(False, "no capsule: nothing in the image is clearly darker than the background")
    threshold = 0.5 * (1.0 + dark_level)
    binary = (smooth < threshold).astype(np.uint8)
    binary = cv2.morphologyEx(binary, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    filled = _fill_holes(binary)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(filled, connectivity=8)
    crossing = [label for label in range(1, count)
                if stats[label, cv2.CC_STAT_AREA] >= MIN_AREA and _crosses(labels == label, line, stats[label])]
    if not crossing:
        return Segmentation(False, "no capsule crossing the interface line (is the line right? see --interface-y)",
                            dark_level=dark_level,
                            threshold=threshold, ignored=count - 1)
    areas = np.array([stats[label, cv2.CC_STAT_AREA] for label in crossing])
    order = np.argsort(areas)[::-1]
    if len(crossing) > 1 and areas[order[1]] > SECOND_CANDIDATE_FRACTION * areas[order[0]]:
        return Segmentation(False, f"several candidate capsules cross the interface line ({len(crossing)} objects)",
                            dark_level=dark_level, threshold=threshold)
    label = crossing[order[0]]
    left, top, width, height = (int(stats[label, k]) for k in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP,
                                                                  cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
    rows, columns = normalized.shape
    if left <= 0 or top <= 0 or left + width >= columns or top + height >= rows:
        return Segmentation(False, "the capsule is cut by the image border (it must lie wholly inside the image)",
                            dark_level=dark_level,
                            threshold=threshold)
    region = labels == label
    opened = _without_specks(region)
    return Segmentation(True, "segmented", opened, dark_level, threshold, count - 2, region & ~opened)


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


def _crosses(mask, line, stats):
    """True if the object has pixels at least 2 px above and 2 px below the line."""
    import cv2

    left, top, width, height = (int(stats[k]) for k in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP,
                                                        cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
    rows, columns = np.nonzero(mask[top:top + height, left:left + width])
    offsets = line.offset(columns + left, rows + top)
    return bool(offsets.min() < -2.0 and offsets.max() > 2.0)
