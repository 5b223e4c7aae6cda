"""The interface line where it curves near the capsule: a meniscus under gravity.

A millimetre capsule sinks into the interface (or lifts it) and the line bends into a
meniscus near it. The straight line of `interface` is then the far field, found from
the image's outer columns (the image must show the interface flat well away from
the capsule). This module traces the line's centre from each side of the image
inwards, in blocks of `BLOCK` columns: each block's profile across the line (sampled
along the normal of the line traced so far) is fitted with the band model of
`interface.fit_line_profile`, the model the straight line is located with. The trace
stops where the profile's window would reach the capsule. Where the outline meets
the traced line (extended over that last gap, `_contact_point`) are the contact points.

`MeniscusLine` is the traced line as the extractor's edge model draws it, in
place of the straight line: its band and the liquids' step follow the curve.

Coordinates of a `MeniscusTrace` are those of the contour's profile: r from the
symmetry axis, z up from the far-field line, px. The line is traced as the kind the
straight line was found as (its ``kind``): a dark band, a bright band, or the plain
step between the liquids' grey levels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from . import interface
from .profile import from_interface_frame, to_interface_frame

#: columns per traced block (the profile is the median over them)
BLOCK = 4
#: half length (px) of each block's profile across the line; the trace stops before it would reach the capsule
REACH = 8.0
#: blocks in a row the band fit may miss (a speck, noise) before the side's trace stops
MAX_MISSES = 3
#: a line whose traced points near the capsule lie this many px (and `DEPARTURE_NOISE` times the trace's
#: scatter) from the straight line is curved: a meniscus
DEPARTURE_PX, DEPARTURE_NOISE = 1.0, 6.0
#: points nearest the capsule that tell the departure, and those the quadratic through the contact gap uses
NEAR_POINTS, CONTACT_POINTS = 5, 12
#: least contrast (relative) of a block's band (its darkness or brightness) or step for the line to count as found
MIN_CONTRAST = 0.02


@dataclass(frozen=True)
class MeniscusTrace:
    """The interface line traced near the capsule, in the contour's frame (px).

    Attributes
    ----------
    r, z : ndarray of shape (N,)
        Points of the line's centre: r from the symmetry axis (>= the contact radius),
        z up from the far-field line (z = 0 there, negative where the meniscus descends).
    side : ndarray of int, shape (N,)
        +1 right of the axis, -1 left.
    contact_r, contact_z : ndarray of shape (2,)
        Where the outline meets the line, (left, right).
    """

    r: np.ndarray
    z: np.ndarray
    side: np.ndarray
    contact_r: np.ndarray
    contact_z: np.ndarray

    @property
    def contact_radius(self) -> float:
        """Mean r of the two contact points, px."""
        return float(np.mean(self.contact_r))

    @property
    def depth(self) -> float:
        """Meniscus depth h_m = -z at the contact points (mean), px: > 0 below the far-field line."""
        return float(-np.mean(self.contact_z))

    def image_points(self, axis_u, line):
        """The traced points and the contact points in image px.

        Parameters
        ----------
        axis_u : float
            The symmetry axis along the line (the contour's ``profile.axis_u``), px.
        line : InterfaceLine
            The contour's straight line (its ``interface``), the frame's z = 0.

        Returns
        -------
        tuple ((x, y), (contact_x, contact_y)) of ndarray, shapes (N,) and (2,)
        """
        points = from_interface_frame(axis_u + self.side * self.r, self.z, line)
        contacts = from_interface_frame(axis_u + np.array([-1.0, 1.0]) * self.contact_r, self.contact_z, line)
        return points, contacts


def trace_line(relative, line, capsule, blur):
    """Centre of the interface line per block of columns, traced inwards from both image borders.

    Parameters
    ----------
    relative : ndarray of shape (height, width)
        Image divided by the upper liquid's background.
    line : InterfaceLine
        The far-field line with its band fitted: a dark one, a bright one, or a step.
    capsule : ndarray of bool, shape (height, width)
        The capsule's region.
    blur : float
        Point-spread sd of the image, px.

    Returns
    -------
    tuple of ndarray (x, y, side) of shape (N,), or None
        Image points (px) of the line's centre, ordered outwards from the capsule on
        each side, and the side (-1 left of the capsule, +1 right). None, without
        tracing, when the line lies on the straight line next to the capsule on both
        sides (`_straight_next_to`): the cost of the trace falls on meniscus images only.
    """
    import cv2

    margin = int(math.ceil(3.0 * blur)) + 2
    near = cv2.dilate(capsule.astype(np.uint8), np.ones((2 * margin + 1,) * 2, np.uint8)).astype(bool)
    fit = _BlockFit(relative, blur)
    # `meniscus_trace` asks both sides to depart, so one straight side settles it
    if any(_straight_next_to(fit, line, near, side) for side in (-1, 1)):
        return None
    found = [_trace_side(fit, line, near, side) for side in (-1, 1)]
    x = np.concatenate([f[0] for f in found])
    y = np.concatenate([f[1] for f in found])
    return x, y, np.concatenate([np.full(f[0].size, side) for f, side in zip(found, (-1, 1))])


class _BlockFit:
    """The line's centre in one block of columns: the band model of the line's kind fitted across a local
    straight line."""

    def __init__(self, relative, blur):
        self.relative = relative
        # the profile is sampled unsmoothed: blur plus the pixel's own area
        self.blur = math.sqrt(blur**2 + 1.0 / 12.0)

    def __call__(self, line, start):
        """y (px) of the line's centre at the block's middle column, or None where the band is not found."""
        columns = np.arange(start, start + BLOCK)
        offsets, profile = interface.line_profile(self.relative, line, columns, reach=REACH)
        fitted = interface.fit_line_profile(line, offsets, profile, self.blur, exact_jacobian=True)
        shift = (fitted.intercept - line.intercept) / math.hypot(1.0, line.slope)
        # a failed fit returns the line it was given: the far field's band, whose width is finite
        if fitted is line or abs(shift) > 2.5 or _contrast(fitted, profile) < MIN_CONTRAST:
            return None
        return float(fitted.y_at(columns.mean()))


def _contrast(fitted, profile):
    """How clearly a block shows the line: a band's darkness (bright: its brightness), a step's relative height."""
    if fitted.kind == interface.STEP:
        ends = profile.size // 4  # a quarter at each end: the two liquids, 4 px from the step
        return abs(float(np.mean(profile[-ends:]) / np.mean(profile[:ends])) - 1.0)
    return fitted.darkness if fitted.kind == "dark" else -fitted.darkness


def _block_starts(width, side):
    """First columns of the blocks of one side, from the image border inwards."""
    starts = np.arange(2, width - BLOCK - 2, BLOCK)
    return starts if side < 0 else starts[::-1]


def _straight_next_to(fit, line, near, side):
    """Whether the block nearest the capsule on one side finds the line on the straight line.

    A meniscus departs from the straight line most next to the capsule, and
    `meniscus_trace` takes it for one only where the mean departure of the
    `NEAR_POINTS` traced points nearest the capsule exceeds `DEPARTURE_PX`: a
    nearest block within half of that (a band's centre is fitted to ~0.1 px)
    leaves no meniscus to find, and the trace is not run (one band fit, ~10 ms,
    instead of a trace across the image).
    """
    starts = []
    for start in _block_starts(near.shape[1], side):
        if _reaches(near, np.arange(start, start + BLOCK), line.y_at(start + 0.5 * (BLOCK - 1)), line.slope):
            break
        starts.append(start)
    for start in starts[-1:]:
        y = fit(line, start)
        if y is None or abs(y - line.y_at(start + 0.5 * (BLOCK - 1))) > 0.5 * DEPARTURE_PX:
            return False
    return True


def _trace_side(fit, line, near, side):
    """Block centres (x, y) of one side, from the border towards the capsule, returned outwards from it."""
    points_x, points_y, misses = [], [], 0
    slope = line.slope
    for start in _block_starts(near.shape[1], side):
        centre_x = start + 0.5 * (BLOCK - 1)
        predicted = line.y_at(centre_x) if not points_y else points_y[-1] + slope * (centre_x - points_x[-1])
        if _reaches(near, np.arange(start, start + BLOCK), predicted, slope):
            break
        y = fit(replace(line, intercept=predicted - slope * centre_x, slope=slope), start)
        if y is None:
            misses += 1
            if misses > MAX_MISSES:
                break
            continue
        misses = 0
        points_x.append(centre_x)
        points_y.append(y)
        if len(points_x) >= 3:
            slope = float(np.polyfit(points_x[-3:], points_y[-3:], 1)[0])
    return np.array(points_x[::-1]), np.array(points_y[::-1])


def _reaches(near, columns, y, slope):
    """Whether the profile window of a block at line height ``y`` touches the region ``near`` the capsule."""
    half = REACH * math.hypot(1.0, slope) + 2
    top, bottom = int(max(math.floor(y - half), 0)), int(min(math.ceil(y + half) + 1, near.shape[0]))
    return bool(near[top:bottom, columns[0]:columns[-1] + 1].any())


def meniscus_trace(x, y, side, line, folded):
    """The traced line in the contour's frame with its contact points; None where the line is straight.

    Parameters
    ----------
    x, y, side : ndarray of shape (N,)
        From `trace_line`.
    line : InterfaceLine
        The far-field line with its band fitted (the frame's z = 0), which the departure is measured from.
    folded : Profile or FoldedPoints
        The capsule's folded outline (its axis and halves).

    Returns
    -------
    MeniscusTrace or None
        None when the line near the capsule stays within `DEPARTURE_PX` (and
        `DEPARTURE_NOISE` times the trace's scatter) of the far-field line, or when
        a side has too few points for the contact point.
    """
    u, z = to_interface_frame(x, y, line)
    r = np.abs(u - folded.axis_u)
    sides = [(side == s) for s in (-1, 1)]
    if any(np.sum(chosen) < CONTACT_POINTS for chosen in sides):
        return None
    scatter = _scatter(z, side)
    departure = min(abs(float(np.mean(z[chosen][:NEAR_POINTS]))) for chosen in sides)
    if departure < max(DEPARTURE_PX, DEPARTURE_NOISE * scatter):
        return None
    contacts = [_contact_point(r[chosen], z[chosen], folded, s) for chosen, s in zip(sides, (-1, 1))]
    if any(contact is None for contact in contacts):
        return None
    return MeniscusTrace(r, z, side.astype(int), np.array([c[0] for c in contacts]),
                         np.array([c[1] for c in contacts]))


def _scatter(z, side):
    """Robust sd (px) of the trace about a smooth line: second differences of neighbouring points."""
    pieces = [np.diff(z[side == s], 2) for s in (-1, 1)]
    second = np.concatenate(pieces)
    # a second difference of independent points has sd sqrt(6) times theirs
    return 1.4826 * float(np.median(np.abs(second))) / math.sqrt(6.0) if second.size else 0.0


def _contact_point(r, z, folded, side):
    """(r, z) where the outline's half meets the traced line extended inwards; None if they do not meet.

    The extension is a quadratic in ln r through the `CONTACT_POINTS` traced points
    nearest the capsule: the meniscus steepens towards the contact line as K0(r/L_c),
    whose expansion leads with ln r. Over the ~15 px gap left next to the capsule,
    a quadratic in r misses a Bond-number-1 meniscus by ~0.8 px, this by ~0.05 px.
    """
    coefficients = _extension(r, z)
    chosen = (folded.side == side) & (folded.r > 0.5 * float(np.min(r)))
    half_r, half_z = folded.r[chosen], folded.z[chosen]
    gap = half_z - np.polyval(coefficients, np.log(half_r))
    change = np.flatnonzero(np.signbit(gap[:-1]) != np.signbit(gap[1:]))
    if not change.size:
        return None
    k = change[np.argmax(half_r[change])]
    fraction = gap[k] / (gap[k] - gap[k + 1])
    contact_r = half_r[k] + fraction * (half_r[k + 1] - half_r[k])
    return float(contact_r), float(np.polyval(coefficients, math.log(contact_r)))


def _extension(r, z):
    """Coefficients of the quadratic in ln r through a side's `CONTACT_POINTS` traced points nearest the capsule."""
    return np.polyfit(np.log(r[:CONTACT_POINTS]), z[:CONTACT_POINTS], 2)


#: node spacing (px of r) of a `MeniscusLine` along the extension over the contact gap
NODE_SPACING = 0.5


@dataclass(frozen=True)
class MeniscusLine:
    """The interface line along a traced meniscus, as the extractor's edge model draws it.

    The line's centre is the graph y = f(x) through the nodes (image px, linear between
    them): on each side, the extension of `_contact_point` from the contact point over the
    `CONTACT_POINTS` traced points nearest the capsule, then the traced points beyond; behind
    the capsule the chord between the contact points (there the lower liquid's side of it is
    below the chord, as in the microscope model). Its band is the far-field line's. It
    answers what the edge model asks of an `InterfaceLine`: `offset`, `below`, `band`,
    `slope_at`, `contact_frame`.

    Attributes
    ----------
    x, y : ndarray of shape (K,)
        Nodes, x increasing, px.
    far_field : InterfaceLine
        The straight far-field line (the band's ``width`` and ``darkness``).
    contact_x, contact_y : ndarray of shape (2,)
        The contact points (left, right), image px.
    """

    x: np.ndarray
    y: np.ndarray
    far_field: object
    contact_x: np.ndarray
    contact_y: np.ndarray

    @classmethod
    def of(cls, trace, far_field, axis_u):
        """The line of a `MeniscusTrace` whose profile frame is that of ``far_field`` with the axis at ``axis_u``."""
        u, z = [], []
        for index, side in enumerate((-1, 1)):
            chosen = trace.side == side
            r, height = trace.r[chosen], trace.z[chosen]
            gap = np.arange(trace.contact_r[index], r[CONTACT_POINTS - 1], NODE_SPACING)
            r_nodes = np.concatenate([gap, r[CONTACT_POINTS - 1:]])
            z_nodes = np.concatenate([np.polyval(_extension(r, height), np.log(gap)), height[CONTACT_POINTS - 1:]])
            u.append(axis_u + side * r_nodes)
            z.append(z_nodes)
        x, y = from_interface_frame(np.concatenate([u[0][::-1], u[1]]), np.concatenate([z[0][::-1], z[1]]), far_field)
        contact = from_interface_frame(axis_u + np.array([-1.0, 1.0]) * trace.contact_r, trace.contact_z, far_field)
        return cls(x, y, far_field, *contact)

    @property
    def width(self) -> float:
        """The band's width, px (the far-field line's)."""
        return self.far_field.width

    @property
    def darkness(self) -> float:
        """The band's absorbed fraction (the far-field line's)."""
        return self.far_field.darkness

    def y_at(self, x):
        """y (px) of the line's centre at x."""
        return np.interp(x, self.x, self.y)

    def slope_at(self, x):
        """dy/dx of the line at x, of the segment between the nodes around it."""
        return np.interp(x, 0.5 * (self.x[1:] + self.x[:-1]), np.diff(self.y) / np.diff(self.x))

    def offset(self, x, y):
        """Signed distance of points from the line along its local downward normal, px (> 0: below)."""
        x = np.asarray(x, float)
        return (np.asarray(y, float) - self.y_at(x)) / np.hypot(1.0, self.slope_at(x))

    def below(self, shape, origin=(0, 0)):
        """Which pixels of an array of ``shape`` (its pixel [0, 0] at image point ``origin``) lie below the line."""
        return interface.pixels_below(self, shape, origin)

    def band(self, origin, shape):
        """Area fraction of each pixel of an array of ``shape`` (pixel [0, 0] at image point ``origin``) inside the
        band of ``width`` px about the line: the polygon of the nodes moved half the width along their normals."""
        from capsule_elastometry.imaging.coverage import polygon_coverage

        half = 0.5 * self.width
        left, right = origin[0] - half - 2.0, origin[0] + shape[1] + half + 2.0
        first = max(int(np.searchsorted(self.x, left)) - 1, 0)
        last = min(int(np.searchsorted(self.x, right)) + 1, self.x.size)
        x, y = self.x[first:last], self.y[first:last]
        tangent_x, tangent_y = np.gradient(x), np.gradient(y)
        norm = np.hypot(tangent_x, tangent_y)
        # the downward normal (y down) of a curve running to +x
        normal_x, normal_y = -tangent_y / norm, tangent_x / norm
        polygon_x = np.concatenate([x - half * normal_x, (x + half * normal_x)[::-1]]) - origin[0]
        polygon_y = np.concatenate([y - half * normal_y, (y + half * normal_y)[::-1]]) - origin[1]
        return polygon_coverage(polygon_x, polygon_y, shape)

    def contact_frame(self, side):
        """The straight line through the contact point of one side (+1 right, -1 left) along the meniscus' tangent
        there (its side's first extension segment): the frame of that side's contact fit."""
        index = 1 if side > 0 else 0
        x, y = self.contact_x[index], self.contact_y[index]
        step = side * NODE_SPACING
        slope = float((self.y_at(x + step) - y) / step)
        return replace(self.far_field, intercept=float(y - slope * x), slope=slope)
