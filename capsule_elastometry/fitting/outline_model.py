"""The solver's outline placed in an image, and its orthogonal distances to extracted points.

`ImageModel` holds one image's extracted outline and maps a solved shape (half
profile r(z) in units of R0) into the image, with x right, y down,

    x = axis_x + R0px (u cos t + z sin t),   y = interface_y + R0px (u sin t - z cos t),

u = +-r for the two halves and t the interface tilt, densely resampled (a fixed
number of points per piece along the rest arc length, so that the polyline moves
smoothly with the parameters). Residuals are the signed orthogonal distances (px,
positive outside the model) from every extracted point to that polyline. The
derivatives with respect to the geometric parameters are analytic
(-n . dm/dp with n the model normal at the nearest point).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ._spline_kernel import evaluate_spline, knot_slopes

__all__ = ["ImageModel", "signed_distances"]

#: model points per px of rest arc length (R0px pi per half profile)
POINTS_PER_PX = 4.0
#: solves kept per image (keyed by the dimensionless moduli) before the cache is emptied
CACHE_SIZE = 32
#: an image's first solve continues from the solution at the nearest node of a logarithmic grid of its
#: moduli, this many nodes a decade (within 7.5% of each, one or two continuation steps away), instead of
#: walking ~5 legs from the sphere; the nodes' solutions, solved from the sphere, are kept per process, so
#: a fit's result does not depend on which images its process fitted before
ANCHOR_NODES_PER_DECADE = 8
#: anchor solutions kept per process
ANCHOR_CACHE_SIZE = 16
_anchors = {}


def _resample(solution, counts):
    """Half profile (r, z) in units of R0, ``counts[i]`` points on piece i (pieces split at kinks).

    A piece starts at the kink where the one before ends, and the kink is one vertex of the
    profile (the later piece's first point is left out). As two, ~1e-12 R0 apart under gravity,
    they left an edge of ~1e-10 px whose normal is arbitrary: a point next to it was projected on
    the wrong segment, its distance off by ~1e-3 px. That flipped between solves, and a modulus
    step of 1e-5 turned it into Jacobian entries ~100 times the others at the contact points
    (docs/gravity.md section 14).
    """
    contour = solution.contour
    radius = float(solution.parameters.radius)
    s, r, z = contour.s0 / radius, contour.r / radius, contour.z / radius
    breaks = np.flatnonzero(np.diff(s) <= 0) + 1
    pieces = [index for index in np.split(np.arange(s.size), breaks) if index.size >= 2]
    if len(pieces) != len(counts):
        return None, None
    # r and z as the two columns of one not-a-knot spline per piece (scipy's CubicSpline, to rounding)
    resampled = [_spline(s[index], np.column_stack([r[index], z[index]]), np.linspace(s[index[0]], s[index[-1]], count))
                 for index, count in zip(pieces, counts)]
    r, z = np.concatenate([resampled[0]] + [piece[1:] for piece in resampled[1:]]).T
    return np.maximum(r, 0.0), z


def _spline(knots, values, at):
    return evaluate_spline(knots, values, knot_slopes(knots, values), at)


def _piece_counts(solution, rest_radius_px):
    """Points per kink-free piece of the half profile: POINTS_PER_PX per px of rest arc length."""
    s0 = solution.contour.s0 / float(solution.parameters.radius)
    breaks = np.flatnonzero(np.diff(s0) <= 0) + 1
    pieces = [piece for piece in np.split(s0, breaks) if piece.size >= 2]
    return [max(math.ceil(POINTS_PER_PX * rest_radius_px * (piece[-1] - piece[0])), 8) for piece in pieces]


def _outline(r, z, centre, scale, tilt):
    """Closed outline (x, y) in px, counter-clockwise on screen."""
    u = np.concatenate([r, -r[::-1]])
    v = np.concatenate([z, z[::-1]])
    cos_t, sin_t = math.cos(tilt), math.sin(tilt)
    du, dv = u * cos_t + v * sin_t, u * sin_t - v * cos_t
    # no zero-length edges: not between neighbours (the upper apex, where the halves meet) nor the
    # closing one (the lower apex): a point whose nearest vertex is an apex would get its distance
    # from a degenerate edge, with no normal, and jump between it and the real one
    keep = np.concatenate([[True], np.hypot(np.diff(du), np.diff(dv)) > 1e-12])
    du, dv = du[keep], dv[keep]
    if math.hypot(du[-1] - du[0], dv[-1] - dv[0]) <= 1e-12:
        du, dv = du[:-1], dv[:-1]
    return centre[0] + scale * du, centre[1] + scale * dv


def signed_distances(points_x, points_y, model_x, model_y):
    """Signed distances (px) of points to a closed polyline, the unit normals and the foot points.

    The nearest vertex is found on a grid of cells (`_nearest_vertex`); the point is then projected on the
    two segments that meet there and the nearer projection kept. The sign is
    positive on the outer side of a counter-clockwise (on screen) outline.

    Returns
    -------
    signed, normal_x, normal_y, foot_x, foot_y : ndarray of shape (N,)
    """
    from ._nearest_vertex import nearest_vertices

    count = model_x.size
    nearest = nearest_vertices(model_x, model_y, points_x, points_y)
    best = None
    for first in (nearest - 1, nearest):
        a, b = first % count, (first + 1) % count
        ax, ay = model_x[a], model_y[a]
        tx, ty = model_x[b] - ax, model_y[b] - ay
        length2 = np.maximum(tx * tx + ty * ty, 1e-300)
        t = np.clip(((points_x - ax) * tx + (points_y - ay) * ty) / length2, 0.0, 1.0)
        foot_x, foot_y = ax + t * tx, ay + t * ty
        length = np.sqrt(length2)
        # counter-clockwise on screen with y down: the outward normal is (ty, -tx) / |t|
        nx, ny = ty / length, -tx / length
        signed = (points_x - foot_x) * nx + (points_y - foot_y) * ny
        gap = np.hypot(points_x - foot_x, points_y - foot_y)
        candidate = (gap, signed, nx, ny, foot_x, foot_y)
        if best is None:
            best = candidate
        else:
            better = gap < best[0]
            best = tuple(np.where(better, c, o) for c, o in zip(candidate, best))
    return best[1:]


def anchor_solution(parameters, settings):
    """The converged solution at the grid node nearest to ``parameters`` (`ANCHOR_NODES_PER_DECADE`), or None.

    Only for symmetric solves without gravity (the others continue from their own kind of start).
    The node moves sigma, gamma and E_B (the positive ones) to the grid; its
    solution is solved from the sphere once per process and kept.
    """
    from capsule_elastometry.shape.solver import solve_shape

    if not parameters.symmetric or parameters.has_gravity:
        return None
    node = dataclasses.replace(parameters, **{name: _grid_node(getattr(parameters, name))
                                              for name in ("sigma", "surface_tension", "bending_modulus")})
    key = (node, settings)
    if key not in _anchors:
        if len(_anchors) >= ANCHOR_CACHE_SIZE:
            _anchors.clear()
        solution = solve_shape(node, settings)
        _anchors[key] = solution if solution.success else None
    return _anchors[key]


def _grid_node(value):
    """The node of the logarithmic grid nearest to a positive ``value`` (others are kept)."""
    if not value > 0:
        return value
    return float(10.0 ** (round(math.log10(value) * ANCHOR_NODES_PER_DECADE) / ANCHOR_NODES_PER_DECADE))


class ImageModel:
    """One image's extracted outline and the solves of its model shape (warm-started, cached).

    Parameters
    ----------
    contour_result : ContourResult
        The extraction: outline points (px) and interface tilt.
    model : {'shell', 'membrane'}
    poisson : float
    settings : SolverSettings or None
    material : dict, optional
        The stretching law: ``law`` and ``mooney_rivlin_psi`` as `ShapeParameters` takes them.
    """

    def __init__(self, contour_result, model, poisson, settings, material=None):
        self.points_x = np.asarray(contour_result.outline_x, dtype=float)
        self.points_y = np.asarray(contour_result.outline_y, dtype=float)
        self.tilt = float(contour_result.interface_tilt)
        self.rest_radius_px = float(contour_result.profile.rest_radius)
        self.model, self.poisson, self.settings = model, poisson, settings
        self.material = dict(material or {})
        self.counts = None
        self.mesh = None  # the integration mesh every solve of this image is replayed on
        self.last = None  # last converged solve: the warm start for the next
        self.cache = {}
        self.meniscus_x = self.meniscus_y = None
        self.contact_height = 0.0  # px above the far-field line: where the extractor's contact modes lie

    @property
    def size(self) -> int:
        return self.points_x.size

    @property
    def meniscus_size(self) -> int:
        """Traced meniscus points taken as data (0 unless `use_meniscus`)."""
        return 0 if self.meniscus_x is None else self.meniscus_x.size

    @property
    def rows(self) -> int:
        """Residuals of this image: the outline's points, then the meniscus'."""
        return self.size + self.meniscus_size

    def use_meniscus(self, contour_result):
        """Take the contour's traced meniscus (if any) as data too, its points in image px (fits under gravity).

        The outline's points stay data, those at the contact points too. The
        extractor's contact modes (`systematic.mode_patterns`) lie about the
        contact points' height, `contact_height`.
        """
        trace = getattr(contour_result, "meniscus", None)
        if trace is None:
            return
        (self.meniscus_x, self.meniscus_y), _ = trace.image_points(contour_result.profile.axis_u,
                                                                   contour_result.interface)
        self.contact_height = -trace.depth

    def solve(self, load, gamma, bending, gravity=None):
        """Converged dimensionless solution (Y_2D = R0 = 1) at sigma/Y = ``load``, or None.

        ``gravity``: the `ShapeParameters` gravity fields in these units
        (`fitting.gravity.Gravity.solver_fields`), or None.
        """
        from capsule_elastometry.shape.parameters import ShapeParameters
        from capsule_elastometry.shape.solver import solve_shape

        key = (load, gamma, bending) if gravity is None else (load, gamma, bending, *sorted(gravity.items()))
        if key in self.cache:
            return self.cache[key]
        parameters = ShapeParameters(model=self.model, sigma=load, surface_tension=gamma, young_modulus=1.0,
                                     bending_modulus=bending if self.model == "shell" else 0.0,
                                     poisson=self.poisson, radius=1.0, **self.material, **(gravity or {}))
        start = self.last if self.last is not None else anchor_solution(parameters, self.settings)
        solution = solve_shape(parameters, self.settings, start=start)
        if not solution.success and start is not None:
            # a warm start far from the target (another candidate start) can fail where the sphere does not
            solution = solve_shape(parameters, self.settings)
        if not solution.success or solution.contour is None:
            solution = None
        else:
            self.last = solution
            solution = self._on_fixed_mesh(solution)
            if self.counts is None:
                self.counts = _piece_counts(solution, self.rest_radius_px)
        if len(self.cache) >= CACHE_SIZE:
            self.cache.clear()
        self.cache[key] = solution
        return solution

    def _on_fixed_mesh(self, solution):
        """The solution's contour on this image's fixed mesh, so that it moves smoothly with the moduli.

        The mesh is the first solve's (subdivided); a solve with another segment
        count starts a new mesh, and the cache is emptied so no two meshes mix.
        A solve under gravity (the two-branch path, no shooting state to replay)
        is kept as solved: its outline moves smoothly with the parameters down to
        relative steps of 1e-7 as it is. It is kept without its two-branch state:
        only the last solve's (``last``) is continued from, and a thin shell's
        (an inverse Jacobian of ~1500^2) would fill the cache with ~0.5 GB.
        """
        from capsule_elastometry.shape.solver import output_mesh, resolve_on_mesh

        if solution.warm_start is None:
            return dataclasses.replace(solution, two_branch_start=None)
        replayed = None if self.mesh is None else resolve_on_mesh(solution, self.mesh)
        if replayed is None:
            self.mesh = output_mesh(solution)
            self.cache.clear()
            replayed = resolve_on_mesh(solution, self.mesh)
        return replayed if replayed is not None else solution

    def outline(self, solution, centre, scale):
        """Model outline (x, y) in px for a solution placed at ``centre`` with R0 = ``scale`` px, or None."""
        r, z = _resample(solution, self.counts)
        if r is None:
            return None
        return _outline(r, z, centre, scale, self.tilt)

    def distances(self, solution, centre, scale):
        """`signed_distances` of the extracted points to the placed model, or None (kinks changed)."""
        placed = self.outline(solution, centre, scale)
        if placed is None or scale <= 0:
            return None
        return signed_distances(self.points_x, self.points_y, *placed)

    def meniscus_heights(self, solution, centre, scale):
        """Heights (px) of the traced meniscus points above the placed model meniscus, up to a constant.

        The points are read in the placed frame (along the interface from the axis,
        up from the far field), the model meniscus z(r) at their |along| / R0px.
        The constant is a free offset of the traced line, profiled out (the mean is
        taken off the heights and off each derivative): the line's centre need not
        sit where the edge model puts the liquids' boundary (a JPEG round trip moved
        it by 0.1 px, which a shared level turned into a 4 % error of E_B). So the
        meniscus measures the shape of the interface, not its far-field level.

        Returns
        -------
        tuple of ndarray or None
            (residuals, d/d axis_x, d/d interface_y, d/d R0px at a fixed shape), or
            None when the solution has no meniscus.
        """
        meniscus = getattr(solution, "meniscus", None)
        if meniscus is None or meniscus.r.size < 2:
            return None
        cos_t, sin_t = math.cos(self.tilt), math.sin(self.tilt)
        dx, dy = self.meniscus_x - centre[0], self.meniscus_y - centre[1]
        along, height = dx * cos_t + dy * sin_t, dx * sin_t - dy * cos_t
        reach = np.abs(along) / scale
        z = np.interp(reach, meniscus.r, meniscus.z)
        radial = np.interp(reach, meniscus.r, np.gradient(meniscus.z, meniscus.r))  # dz/dr
        slope = radial * np.sign(along)  # dz/d(along)
        parts = (height - scale * z, -sin_t + slope * cos_t, cos_t + slope * sin_t, -(z - radial * reach))
        return tuple(part - np.mean(part) for part in parts)

    def geometric_columns(self, distances, centre, scale):
        """Derivatives of the signed distances by axis_x, interface_y and R0px (the model moves by dm: -n . dm)."""
        _, nx, ny, foot_x, foot_y = distances
        return [-nx, -ny, -(nx * (foot_x - centre[0]) + ny * (foot_y - centre[1])) / scale]
