"""From an outline in image px to the axisymmetric profile r(z) and its geometry.

Coordinates: u along the interface line (to the right), z up from it
(z = 0 on the line), both px. The symmetry axis is the u at which the left
and right halves, mirrored, agree best; the halves are folded onto
r = |u - u_axis| >= 0 and their disagreement is the asymmetry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: below this edge radius (px) the rim is not resolved by the optics
UNRESOLVED_EDGE_RADIUS = 2.0
#: asymmetry (RMS difference of the half radii) flagged above max(this px, ASYMMETRY_FRACTION * R0)
ASYMMETRY_PX = 0.3
ASYMMETRY_FRACTION = 0.002
#: ... and an extraction failure above max(this px, ASYMMETRY_FAILURE_FRACTION * R0): ten times the noise's
#: share (under 0.3 px RMS under heavy noise or JPEG), beyond what a slightly tilted capsule gives; a wrong
#: interface line, folding the outline about a wrong axis, gives tens of px
ASYMMETRY_FAILURE_PX = 3.0
ASYMMETRY_FAILURE_FRACTION = 0.03


@dataclass(frozen=True)
class Profile:
    """The folded profile and the geometry of the capsule, px.

    Attributes
    ----------
    r, z : ndarray of shape (N,)
        Folded points of both halves (r >= 0 from the axis, z up from the
        interface), each half from its lower to its upper apex.
    side : ndarray of int, shape (N,)
        +1 for points of the right half, -1 for the left.
    axis_u : float
        Axis position along the interface line, px from the line's point at x = 0.
    rest_radius : float
        R0 of the sphere of equal volume (volume of revolution, mean of both halves).
    volume : float
        px^3.
    height_upper, height_lower : float
        Apex heights above and below the interface (both > 0 for a capsule across it).
    contact_radius : float
        r of the contact points (mean of both halves): at z = 0, or where the outline meets a
        meniscus (`fold_outline`'s ``contact_r``).
    edge_curvature, edge_radius : float
        Meridional curvature (1/px) of the rim at the contact line from a fit
        of the shell's boundary layer (mean of both halves; a circle fit, a lower
        bound, where the contact point is a corner), and its inverse.
    edge_resolved : bool
        False if the edge radius is below `UNRESOLVED_EDGE_RADIUS` px.
    asymmetry : float
        RMS difference between the right and left half radii, px (NaN for a single half).
    contact_height : float
        z of the contact points (mean of both halves): 0, or a meniscus' (< 0 below the line).
    """

    r: np.ndarray
    z: np.ndarray
    side: np.ndarray
    axis_u: float
    rest_radius: float
    volume: float
    height_upper: float
    height_lower: float
    contact_radius: float
    edge_curvature: float
    edge_radius: float
    edge_resolved: bool
    asymmetry: float
    contact_height: float = 0.0


def asymmetry_failure(rest_radius):
    """Asymmetry (px RMS) above which an outline is an extraction failure, for a capsule of R0 ``rest_radius`` px."""
    return max(ASYMMETRY_FAILURE_PX, ASYMMETRY_FAILURE_FRACTION * rest_radius)


def to_interface_frame(x, y, line):
    """(u, z) of image points: u along the line from its point at x = 0, z up (px)."""
    tilt = line.tilt
    cos_t, sin_t = math.cos(tilt), math.sin(tilt)
    dx, dy = np.asarray(x, float), np.asarray(y, float) - line.intercept
    return dx * cos_t + dy * sin_t, dx * sin_t - dy * cos_t


def from_interface_frame(u, z, line):
    """Image (x, y) of points given in the interface frame (inverse of `to_interface_frame`)."""
    tilt = line.tilt
    cos_t, sin_t = math.cos(tilt), math.sin(tilt)
    u, z = np.asarray(u, float), np.asarray(z, float)
    return u * cos_t + z * sin_t, line.intercept + u * sin_t - z * cos_t


@dataclass(frozen=True)
class FoldedPoints:
    """A closed outline's points folded about its symmetry axis, without the geometry: as in `Profile`."""

    r: np.ndarray
    z: np.ndarray
    side: np.ndarray
    axis_u: float


def fold_points(u, z):
    """`FoldedPoints` of a closed outline given in the interface frame (px): `fold_outline` without the geometry."""
    halves, axis = _folded_halves(u, z)
    return FoldedPoints(np.concatenate([r for r, _ in halves]), np.concatenate([z for _, z in halves]),
                        _sides(halves), axis)


def fold_outline(u, z, contact_r=None, contact_z=None):
    """Profile and geometry of a closed outline given in the interface frame (px).

    Parameters
    ----------
    u, z : ndarray of shape (N,)
        Closed outline, counter-clockwise on screen (up the right side).
    contact_r, contact_z : ndarray of shape (2,), optional
        The contact points (left, right), px in the same frame, where the outline meets a
        meniscus (`meniscus.MeniscusTrace`); default: where the outline crosses z = 0.
    """
    halves, axis = _folded_halves(u, z)
    # the halves are (right, left)
    contacts = None if contact_r is None else [(contact_r[1], contact_z[1]), (contact_r[0], contact_z[0])]
    return _geometry(halves, axis, _asymmetry(halves), contacts)


def _folded_halves(u, z):
    """The halves [(r, z) right, (r, z) left] of a closed outline, each from its lower to its upper apex, and the
    axis."""
    u, z = np.asarray(u, float), np.asarray(z, float)
    axis = _symmetry_axis(u, z)
    right, left = _halves(u, z, axis)
    return [(u[right] - axis, z[right]), (axis - u[left][::-1], z[left][::-1])], axis


def _sides(halves):
    """+1 for the points of the first half (the right one), -1 for the others."""
    return np.concatenate([np.full(halves[0][0].size, 1)] + [np.full(h[0].size, -1) for h in halves[1:]])


def half_profile_geometry(r, z):
    """Profile and geometry of one half profile r(z) >= 0 (lower to upper apex), px or any unit."""
    r, z = np.asarray(r, float), np.asarray(z, float)
    if z[0] > z[-1]:
        r, z = r[::-1], z[::-1]
    return _geometry([(r, z)], 0.0, math.nan)


def _symmetry_axis(u, z):
    axis = 0.5 * (np.min(u) + np.max(u))
    for _ in range(6):
        right, left = _halves(u, z, axis)
        grid, radius_right, radius_left = _on_common_grid((u[right] - axis, z[right]),
                                                          (axis - u[left][::-1], z[left][::-1]))
        shift = 0.5 * float(np.mean(radius_right - radius_left))
        axis += shift
        if abs(shift) < 1e-6:
            break
    return axis


def _halves(u, z, axis):
    """Index arrays of the right half (lower to upper apex) and the left half (upper to lower)."""
    count = u.size
    on_right = u >= axis
    # the right half starts where the outline crosses the axis at the lower apex (the lowest crossing onto the
    # right). Not at the right's lowest point: on a flat apex noise puts that a few px off the axis, and the
    # right-hand points before it were lost (a lower apex 0.17 px low at R0 = 150 px, extrapolated from r >= 6 px)
    entering = np.flatnonzero(on_right & ~np.roll(on_right, 1))
    start = int(entering[np.argmin(z[entering])]) if entering.size else 0
    order = (np.arange(count) + start) % count
    on_right = on_right[order]
    # the right half is the first run of right-side points, the left half the run after it
    change = np.flatnonzero(np.diff(on_right.astype(int)) != 0)
    end_right = change[0] + 1 if change.size else count
    right = order[:end_right]
    rest = order[end_right:]
    left = rest[u[rest] < axis]
    return right, left


def _on_common_grid(first, second, trim=0.1):
    """Both half radii on a z grid leaving out the apex caps (``trim`` of the height at each end)."""
    z_low = max(np.min(first[1]), np.min(second[1]))
    z_high = min(np.max(first[1]), np.max(second[1]))
    span = z_high - z_low
    grid = np.linspace(z_low + trim * span, z_high - trim * span, 200)
    return grid, _radius_at(first, grid), _radius_at(second, grid)


def _radius_at(half, grid):
    r, z = half
    order = np.argsort(z, kind="stable")
    return np.interp(grid, z[order], r[order])


def _asymmetry(halves):
    _, right, left = _on_common_grid(*halves)
    return float(np.sqrt(np.mean((right - left) ** 2)))


def _geometry(halves, axis, asymmetry, contacts=None):
    apexes = [(_apex(r, z, upper=True), _apex(r, z, upper=False)) for r, z in halves]
    height_upper = float(np.mean([top for top, _ in apexes]))
    height_lower = float(-np.mean([bottom for _, bottom in apexes]))
    volume = float(np.mean([_volume(r, z, bottom, top) for (r, z), (top, bottom) in zip(halves, apexes)]))
    rest_radius = (3.0 * volume / (4.0 * math.pi)) ** (1.0 / 3.0)
    contact, height, curvatures = _contact(halves, contacts, rest_radius)
    curvature = float(np.mean(curvatures))
    radius = 1.0 / curvature if curvature > 0 else math.inf
    r_all = np.concatenate([r for r, _ in halves])
    z_all = np.concatenate([z for _, z in halves])
    return Profile(r_all, z_all, _sides(halves), axis, rest_radius, volume, height_upper, height_lower, contact,
                   curvature, radius, bool(radius >= UNRESOLVED_EDGE_RADIUS), asymmetry, height)


def _contact(halves, contacts, rest_radius):
    """(contact radius, contact height, edge curvature per half) at z = 0 (``contacts`` None) or at the halves' given
    contact points [(r, z) per half]."""
    if contacts is None:
        contact = float(np.mean([_contact_radius(r, z) for r, z in halves]))
        return contact, 0.0, [_edge_curvature(r, z, contact, rest_radius) for r, z in halves]
    curvatures = [_edge_curvature(r, z - height, radius, rest_radius) for (r, z), (radius, height) in
                  zip(halves, contacts)]
    return float(np.mean([r for r, _ in contacts])), float(np.mean([z for _, z in contacts])), curvatures


def _apex(r, z, upper):
    """z of the apex from z = a + b r^2 + c r^4 fitted to the cap's points within `APEX_WINDOW` of the axis.

    The cap is even in r about the axis. The window of 0.3 of the half's largest radius
    puts ~6 times more points in the fit than the 0.05 it was: on the independent
    microscope model's images the apex heights' scatter about the truth (the interface
    line's own error taken out) went from 0.053 % to 0.027 % RMS at R0 = 60 px, and from
    0.012 % to 0.006 % at R0 = 150 px. On solver outlines (shells, membranes, liquid
    lenses, asymmetric; sigma up to 5 Y_2D) the quartic's own error is below 4e-5 of the height.
    """
    chosen = (z > 0) if upper else (z < 0)
    if np.sum(chosen) < 3:
        return float(np.max(z) if upper else np.min(z))
    rr, zz = r[chosen], z[chosen]
    near = rr <= max(np.sort(rr)[min(5, rr.size - 1)], APEX_WINDOW * np.max(r))
    if np.sum(near) < 3:
        return float(zz[np.argmin(rr)])
    powers = 2 if np.sum(near) >= 6 else 1
    design = np.column_stack([rr[near] ** (2 * k) for k in range(powers + 1)])
    coefficients = np.linalg.lstsq(design, zz[near], rcond=None)[0]
    return float(coefficients[0])


#: the apex fits' reach from the axis, as a fraction of the half profile's largest radius
APEX_WINDOW = 0.3


def _volume(r, z, bottom, top):
    """Volume of revolution of the half profile closed to the axis at its apexes (frusta)."""
    rr = np.concatenate([[0.0], r, [0.0]])
    zz = np.concatenate([[bottom], z, [top]])
    return float(np.sum(math.pi / 3.0 * (rr[:-1] ** 2 + rr[:-1] * rr[1:] + rr[1:] ** 2) * np.diff(zz)))


def _contact_radius(r, z):
    """r where the half profile crosses z = 0 (the crossing of largest r)."""
    sign_change = np.flatnonzero(np.signbit(z[:-1]) != np.signbit(z[1:]))
    if sign_change.size == 0:
        return float(r[np.argmin(np.abs(z))])
    values = []
    for k in sign_change:
        fraction = z[k] / (z[k] - z[k + 1]) if z[k] != z[k + 1] else 0.0
        values.append(r[k] + fraction * (r[k + 1] - r[k]))
    return float(max(values))


def _edge_curvature(r, z, contact, rest_radius):
    """Meridional curvature of the half profile at its contact point, 1/px.

    A bending shell's curvature peaks at the contact line and relaxes to the
    far field over the boundary-layer length sqrt(E_B / tension) (a few px at
    R0 = 150 px): a circle over any window that holds enough points averages
    the peak away (~25% low). The profile within `EDGE_REACH` px of arc of the
    contact point is fitted instead by the boundary layer of linear shell
    theory, the curvature of each branch relaxing exponentially,
    ``kappa(s) = kappa_far + (kappa_s - kappa_far) exp(-|s| / length)``, with
    one tangent and one ``kappa_s`` shared by both branches. A corner (the
    branches' tangents differing by more than `KINK_ANGLE` in a fit that lets
    them) has no curvature to measure: a circle fit then gives a lower bound.
    """
    reach = min(EDGE_REACH, 0.3 * rest_radius)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(r), np.diff(z)))])
    nearest = int(np.argmin(np.hypot(r - contact, z)))
    near = np.abs(arc - arc[nearest]) <= reach
    if np.sum(near) < 12:
        return _circle_curvature(r, z, contact, rest_radius)
    sigma, rr, zz = arc[near] - arc[nearest], r[near], z[near]
    kinked = _fit_boundary_layer(sigma, rr, zz, contact, reach, shared=False)
    if kinked is None or abs(kinked[2] - kinked[3]) > KINK_ANGLE:
        return _circle_curvature(r, z, contact, rest_radius)
    smooth = _fit_boundary_layer(sigma, rr, zz, contact, reach, shared=True)
    return float(smooth[3]) if smooth is not None else _circle_curvature(r, z, contact, rest_radius)


#: arc length (px) either side of the contact point fitted by the boundary layer
EDGE_REACH = 25.0
#: tangent jump (rad) above which the contact point is a corner
KINK_ANGLE = 0.35


#: arc-length step (px) of the boundary-layer model curve
CURVE_STEP = 0.1


def _interpolation(grid, at):
    """Right-hand indices and weights of linear interpolation on an increasing ``grid`` at ``at`` (clamped)."""
    right = np.clip(np.searchsorted(grid, at), 1, grid.size - 1)
    weight = np.clip((at - grid[right - 1]) / (grid[right] - grid[right - 1]), 0.0, 1.0)
    return right, weight


def _fit_boundary_layer(sigma, r, z, contact, reach, shared):
    """Least-squares boundary-layer parameters (see `_edge_curvature`), normal distances; None if it fails.

    The Jacobian is the forward difference of scipy's default ('2-point',
    step sqrt(eps) max(1, |p|)), its columns computed in one batch.
    """
    from scipy.optimize import least_squares

    from ._boundary_layer import normal_residuals

    s = np.arange(0.0, reach + 2.0 + CURVE_STEP, CURVE_STEP)
    right, weight = _interpolation(np.concatenate([-s[::-1], s[1:]]), sigma)
    # the shared form (one tangent, one peak) is the kinked one with equal up and low entries
    expand = [0, 1, 2, 2, 3, 3, 4, 5, 6] if shared else list(range(9))

    last = {}

    def residual(p):
        batch = np.atleast_2d(p)[:, expand]
        values = normal_residuals(np.ascontiguousarray(batch), s, CURVE_STEP, right, weight, r, z)
        if np.ndim(p) == 2:
            return values
        last.update(at=np.array(p), values=values[0])
        return values[0]

    def jacobian(p):
        # scipy asks for the Jacobian where it has just evaluated the residuals
        at_p = last["values"] if "at" in last and np.array_equal(last["at"], p) else residual(p)
        steps = np.sqrt(np.finfo(float).eps) * np.maximum(1.0, np.abs(p))
        steps = np.where(p + steps > upper_bounds, -steps, steps)
        shifted = p[None, :] + np.diag(steps)
        return ((residual(shifted) - at_p[None, :]) / steps[:, None]).T

    def tangent(chosen):
        slope = np.polyfit(z[chosen], r[chosen], 1)[0] if np.sum(chosen) >= 3 else 0.0
        return math.atan2(1.0, slope)

    up, low = (z > 2.0) & (z < 10.0), (z < -2.0) & (z > -10.0)
    angle_up, angle_low = tangent(up), tangent(low)
    start_peak, start_far, start_length = 0.05, 0.005, math.log(5.0)
    if shared:
        start = [contact, 0.0, 0.5 * (angle_up + angle_low), start_peak, start_far, start_far, start_length]
        scale = [1.0, 1.0, 0.1, 0.01, 0.01, 0.01, 0.5]
    else:
        start = [contact, 0.0, angle_up, angle_low, start_peak, start_peak, start_far, start_far, start_length]
        scale = [1.0, 1.0, 0.1, 0.1, 0.01, 0.01, 0.01, 0.01, 0.5]
    lower = [-np.inf] * (len(start) - 1) + [math.log(0.2)]
    upper_bounds = np.array([np.inf] * (len(start) - 1) + [math.log(reach)])
    try:
        fit = least_squares(residual, start, jac=jacobian, x_scale=scale, bounds=(lower, upper_bounds))
    except (ValueError, np.linalg.LinAlgError):
        return None
    return fit.x if fit.success else None


def _circle_curvature(r, z, contact, rest_radius):
    """Curvature of a circle fitted to the half profile around its contact point, 1/px."""
    distance = np.hypot(r - contact, z)
    window = 6.0
    curvature = math.nan
    for _ in range(3):
        near = distance <= window
        if np.sum(near) < 5:
            break
        radius = _fit_circle(r[near], z[near])
        if not np.isfinite(radius):
            break
        curvature = 1.0 / radius
        window = float(np.clip(0.7 * radius, 3.0, 0.2 * rest_radius))
    return curvature


def _fit_circle(x, y):
    """Radius of the geometric least-squares circle through points (algebraic start)."""
    from scipy.optimize import least_squares

    design = np.column_stack([x, y, np.ones_like(x)])
    b, c, d = np.linalg.lstsq(design, -(x**2 + y**2), rcond=None)[0]
    centre = np.array([-b / 2, -c / 2])
    radius2 = centre @ centre - d
    if not np.isfinite(radius2) or radius2 <= 0:
        return math.nan
    start = [centre[0], centre[1], math.sqrt(radius2)]
    fit = least_squares(lambda p: np.hypot(x - p[0], y - p[1]) - p[2], start)
    return float(abs(fit.x[2]))
