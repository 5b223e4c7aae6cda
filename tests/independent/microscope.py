"""Independent image model: a side view of a capsule at an oil-water interface through a microscope.

Standalone (numpy, scipy, cv2 only). It shares no code with the project's renderer or
extractor and was written from the optics of a bright-field microscope, so that the
extractor can be tested on images it was not designed together with.

Image formation
---------------
The object is a transmission map (fraction of the full-scale grey level)

    scene(x, y) = T(d) * (B(u) + W(d) * B(u) * l(u)),

where ``d`` is the exact signed distance (px, > 0 inside) from the capsule's outline
polygon, ``u`` the signed distance from the interface line (px, > 0 towards the upper
liquid), ``T`` the capsule's edge profile, ``B`` the two liquids' levels (a step at
u = 0), ``l`` the interface line's relative contrast (a Gaussian across the line) and
``W`` its visibility (1 outside the capsule, ``interface_line['inside']`` inside).

The image is the scene convolved with the point-spread function and integrated over
each pixel's square (pixel centres at integer coordinates, x right, y down):

* Near the outline (where ``T`` or ``W`` varies, plus the PSF's reach) the scene is
  represented on cells ``supersample`` (h = 1/s px) times finer than the pixels. Each
  cell carries the exact mean of the scene over it and its first moment (1D tables
  across the outline, a box of width h, and across the interface, the cell's
  projection on the line's normal), so a step inside a cell is placed exactly, not
  rounded to the cell. The image is then the sum over cells of
  K(x - y_k) c_k - grad K(x - y_k) . m_k (the mean and the first-order term of each
  cell's integral; the second term applied as the divergence of the moments, by
  central differences, before one convolution), with K the PSF convolved with the
  pixel square (and with the cell box, which makes fully covered cells exact),
  evaluated only at pixel centres. The
  first-moment term is skipped without a PSF (K is then the pixel box and the plain
  cell means are exact). The residual is third order in h: ~2e-4 of the contrast for
  a Gaussian PSF of sd 0.6 px at h = 1/4, less for wider PSFs. This is done in tiles,
  so a megapixel image costs only its edge band; the Gaussian kernel is separable and
  applied as two small matrix products per tile, the disk and Airy kernels by cv2's
  DFT-based filter2D.
* Everywhere else the scene depends on ``u`` alone (a constant ``T``; for a curved
  interface, a meniscus, ``u`` is the signed distance from the curve, see `_Curve`),
  and the image is computed in one dimension: the profile convolved with the
  PSF's line-spread function and with the projection of the pixel square onto the
  line's normal (a trapezoid, box(|cos a|) * box(|sin a|)), on a 1/64 px grid. This is
  the exact pixel integral up to that grid.

The exact signed distance comes from a k-d tree of the outline's vertices (chords <=
0.25 px) and the two edges at the nearest vertex, at every cell within 1.5 px of the
outline and at every pixel centre of the band; further in, a cell's distance is its
pixel's plus the exact gradient times the offset (first-order Taylor; the profiles
there are smooth).

Slowly varying factors are applied after the blur, where they commute with it to a
good approximation: the illumination (linear gradient, radial vignetting), a bright
lensing spot inside the capsule, and clutter that is not part of the truth, drawn as
already-blurred absorbers: dust specks and polygons (a needle, a capillary, a second
capsule). The camera then adds photon shot noise,
read noise, a fixed-pattern gain, quantises to 8 or 16 bit, optionally as RGB and
through a JPEG round trip.

Where the outline is
--------------------
The truth outline is the solver's meridian (Hermite-interpolated with its tangent
angle psi, then a polygon with chords <= 0.25 px), mirrored about the axis. Every edge
profile is placed relative to it, with ``d`` the exact distance to that polygon:

* ``'dark'``, ``'rim'``, ``'band'``: the outline is where the transmission steps from
  the background (1, or 1 + halo) to the capsule's edge level, before the blur.
* ``'gaussian_band'``: the outline is the centre of the dark Gaussian band (the
  membrane's mid-surface) when ``offset`` = 0; the band's centre is at d = offset.
  With ``interior`` = 1 this profile has no step at all.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from scipy import special
from scipy.spatial import cKDTree

__all__ = ["EDGE_DEFAULTS", "PSF_KINDS", "airy_first_zero_px", "densify_meridian", "microscope_image",
           "outline_polygon", "polygon_area", "psf_kernel", "render", "signed_distance"]

#: point-spread functions: kind -> meaning of its size (px)
PSF_KINDS = {"none": "ignored", "gaussian": "standard deviation", "disk": "radius of the defocus disk",
             "airy": "radius of the first dark ring"}

#: edge profiles and their parameters (lengths in px, levels as transmissions)
EDGE_DEFAULTS = {
    "dark": dict(level=0.25),
    "rim": dict(level=0.15, interior=0.85, width=4.0),
    "band": dict(level=0.2, interior=0.85, width=6.0),
    "gaussian_band": dict(depth=0.7, width=2.0, offset=0.0, interior=1.0),
}
#: extras any edge profile may carry (0 amplitude: absent)
EDGE_EXTRAS = dict(halo=0.0, halo_width=3.0, ring_depth=0.0, ring_position=20.0, ring_width=2.0,
                   spot=0.0, spot_radius=10.0, spot_offset=(0.0, 0.0))
LINE_DEFAULTS = dict(kind="dark", contrast=0.15, width=1.0, inside=0.0)
CAMERA_DEFAULTS = dict(bits=8, full_well=None, read_noise=0.0, prnu=0.0, rgb=False,
                       channel_gains=(1.0, 0.95, 0.88), jpeg_quality=None, pattern_seed=0)
ILLUMINATION_DEFAULTS = dict(gradient=0.0, gradient_angle_deg=0.0, vignetting=0.0)
DUST_DEFAULTS = dict(count=0, touching=0, max_size=8.0, contrast=0.6)

_FINE = 1.0 / 64.0  # px, grid of the 1D look-up tables
_FINE_SAMPLES = 8  # midpoints per fine cell: discontinuities are placed to 1/512 px
_MAX_CHORD = 0.25  # px, chords of the truth polygon
_TAYLOR_LIMIT = 1.5  # px: sub-pixel distances are exact within this band, first-order Taylor outside
_TILES = (32, 64)  # px: tile sides for PSF margins up to 8 px and beyond


# --------------------------------------------------------------------------- options

def _options(given, defaults, name):
    """``defaults`` updated by the dict ``given`` (None: defaults), unknown keys rejected."""
    given = dict(given or {})
    unknown = set(given) - set(defaults)
    if unknown:
        raise ValueError(f"unknown {name} option(s): {', '.join(sorted(unknown))}")
    return {**defaults, **given}


def _edge_options(edge):
    """The edge profile's parameters with defaults; ``edge`` is a kind or a dict with 'kind'."""
    edge = {"kind": edge} if isinstance(edge, str) else dict(edge or {"kind": "dark"})
    kind = edge.pop("kind", "dark")
    if kind not in EDGE_DEFAULTS:
        raise ValueError(f"edge kind must be one of {', '.join(EDGE_DEFAULTS)}, got {kind!r}")
    return dict(_options(edge, {**EDGE_DEFAULTS[kind], **EDGE_EXTRAS}, f"edge {kind!r}"), kind=kind)


def _psf_options(psf):
    """(kind, size) from a tuple, a kind alone ('none') or None."""
    if psf is None or psf == "none":
        return "none", 0.0
    kind, size = psf
    if kind not in PSF_KINDS:
        raise ValueError(f"psf kind must be one of {', '.join(PSF_KINDS)}, got {kind!r}")
    if kind != "none" and not size > 0:
        raise ValueError(f"psf size must be positive, got {size!r}")
    return kind, float(size)


# --------------------------------------------------------------------------- geometry

def _hermite(p0, p1, t0, t1, n):
    """``n`` points (without the end) of the cubic Hermite curve from p0 to p1, unit tangents scaled by the chord."""
    s = np.arange(n)[:, None] / n
    chord = np.hypot(*(p1 - p0))
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * p0 + h10 * chord * t0 + h01 * p1 + h11 * chord * t1


def densify_meridian(r, z, psi=None, max_chord=0.01):
    """The meridian (r, z) with chords <= ``max_chord``: cubic Hermite with tangents (cos psi, sin psi), else linear.

    Parameters
    ----------
    r, z : array_like
        Meridian from the lower to the upper pole (units of R0); repeated points are kept
        apart as kinks.
    psi : array_like, optional
        Tangent angle, dr/ds = cos psi, dz/ds = sin psi (the solver's convention).
    max_chord : float
        Longest chord of the result, same units.

    Returns
    -------
    (ndarray, ndarray)
    """
    p = np.column_stack([r, z]).astype(float)
    t = None if psi is None else np.column_stack([np.cos(psi), np.sin(psi)])
    parts = []
    for i in range(len(p) - 1):
        n = int(math.ceil(np.hypot(*(p[i + 1] - p[i])) / max_chord))
        if n == 0:
            continue  # a repeated point (the contact line): the kink is kept by the tangents on each side
        if t is None:
            parts.append(p[i] + (p[i + 1] - p[i]) * (np.arange(n)[:, None] / n))
        else:
            parts.append(_hermite(p[i], p[i + 1], t[i], t[i + 1], n))
    parts.append(p[-1:])
    dense = np.concatenate(parts)
    return dense[:, 0], dense[:, 1]


def _frame(centre, tilt_deg):
    """Centre and the unit vectors (along the interface to the right, towards the upper liquid) in px."""
    a = math.radians(tilt_deg)
    return np.asarray(centre, float), np.array([math.cos(a), math.sin(a)]), np.array([math.sin(a), -math.cos(a)])


def outline_polygon(r, z, rest_radius_px, centre, tilt_deg=0.0):
    """Closed outline polygon in px of the meridian (r, z) (units of R0) mirrored about the axis.

    The right half runs from the lower to the upper pole, the left half back down
    (counter-clockwise on screen). The interface (z = 0) passes through ``centre``
    with slope dy/dx = tan(tilt); the axis is perpendicular to it.

    Returns
    -------
    ndarray of shape (N, 2)
        Vertices (x, y), px, the closing edge implied, no repeated points.
    """
    c, along, up = _frame(centre, tilt_deg)
    r, z = np.asarray(r, float), np.asarray(z, float)
    right = c + rest_radius_px * (r[:, None] * along + z[:, None] * up)
    left = c + rest_radius_px * (-r[::-1, None] * along + z[::-1, None] * up)
    polygon = np.concatenate([right, left[1:-1]])
    keep = np.hypot(*np.diff(np.vstack([polygon, polygon[:1]]), axis=0).T) > 1e-9
    return polygon[keep]


def _subdivide(polygon, max_chord):
    """The closed polygon with every edge cut into pieces <= ``max_chord`` (same shape)."""
    nxt = np.roll(polygon, -1, axis=0)
    counts = np.maximum(1, np.ceil(np.hypot(*(nxt - polygon).T) / max_chord).astype(int))
    k = np.repeat(np.arange(len(polygon)), counts)
    s = (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)) / np.repeat(counts, counts)
    return polygon[k] + s[:, None] * (nxt[k] - polygon[k])


def signed_distance(polygon, points):
    """Exact signed distance (px, > 0 inside) of ``points`` (M, 2) from the closed ``polygon`` (N, 2), and its gradient.

    Edges longer than 0.25 px are subdivided first (the nearest-vertex search needs dense vertices).
    """
    return _Outline(_subdivide(np.asarray(polygon, float), _MAX_CHORD)).signed_distance(points)


def polygon_area(polygon):
    """Unsigned area of a closed polygon (shoelace), px^2."""
    x, y = polygon.T
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


class _Outline:
    """Exact signed distance to a closed polygon (> 0 inside) and its gradient.

    The nearest vertex comes from a k-d tree; the nearest point lies on one of its two
    edges (vertices are dense, <= 0.25 px apart). The sign comes from the edge's outward
    normal, or at a vertex from the angle-bisecting pseudo-normal, which is exact in 2D.
    """

    def __init__(self, polygon):
        self.a = np.asarray(polygon, float)
        self.edge = np.roll(self.a, -1, axis=0) - self.a
        self.length2 = np.maximum(np.einsum("ij,ij->i", self.edge, self.edge), 1e-300)
        x, y = self.a.T
        orientation = np.sign(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
        normal = orientation * np.column_stack([self.edge[:, 1], -self.edge[:, 0]]) / np.sqrt(self.length2)[:, None]
        self.edge_normal = normal
        vertex = normal + np.roll(normal, 1, axis=0)
        self.vertex_normal = vertex / np.maximum(np.hypot(*vertex.T), 1e-300)[:, None]
        self.tree = cKDTree(self.a)

    def signed_distance(self, points):
        """(d, gradient of d) at ``points`` (M, 2), px."""
        points = np.asarray(points, float).reshape(-1, 2)
        n = len(self.a)
        _, k = self.tree.query(points, workers=-1)
        best = None
        for j in ((k - 1) % n, k):
            t = np.clip(np.einsum("ij,ij->i", points - self.a[j], self.edge[j]) / self.length2[j], 0.0, 1.0)
            q = self.a[j] + t[:, None] * self.edge[j]
            dist = np.hypot(*(points - q).T)
            if best is None:
                best = [dist, q, t, j]
            else:
                closer = dist < best[0]
                for slot, value in enumerate((dist, q, t, j)):
                    best[slot] = np.where(closer[:, None] if np.ndim(value) == 2 else closer, value, best[slot])
        dist, q, t, j = best
        normal = np.where((t <= 0)[:, None], self.vertex_normal[j],
                          np.where((t >= 1)[:, None], self.vertex_normal[(j + 1) % n], self.edge_normal[j]))
        offset = points - q
        sign = np.where(np.einsum("ij,ij->i", offset, normal) > 0, -1.0, 1.0)
        gradient = np.where((dist > 1e-12)[:, None], sign[:, None] * offset / np.maximum(dist, 1e-300)[:, None],
                            -normal)
        return sign * dist, gradient


# --------------------------------------------------------------------------- 1D profiles

def _edge_profile(edge):
    """(T(d), inner extent, outer extent): the transmission across the outline and where it is not constant, px."""
    kind = edge["kind"]

    def base(d):
        inside = d > 0
        if kind == "dark":
            value = np.where(inside, edge["level"], 1.0)
        elif kind == "rim":
            value = np.where(inside, edge["interior"] - (edge["interior"] - edge["level"])
                             * np.exp(-np.maximum(d, 0) / edge["width"]), 1.0)
        elif kind == "band":
            value = np.where(inside, np.where(d < edge["width"], edge["level"], edge["interior"]), 1.0)
        else:
            value = np.where(inside, edge["interior"], 1.0) - edge["depth"] * np.exp(
                -0.5 * ((d - edge["offset"]) / edge["width"]) ** 2)
        return value

    def profile(d):
        value = base(d)
        if edge["halo"]:
            value = value + np.where(d < 0, edge["halo"] * np.exp(np.minimum(d, 0) / edge["halo_width"]), 0.0)
        if edge["ring_depth"]:
            ring = edge["ring_depth"] * np.exp(-0.5 * ((d - edge["ring_position"]) / edge["ring_width"]) ** 2)
            value = value * np.where(d > 0, 1.0 - ring, 1.0)
        return value

    inner = {"dark": 0.0, "rim": 10 * edge.get("width", 0), "band": edge.get("width", 0)}.get(kind)
    outer = 0.0
    if kind == "gaussian_band":
        inner, outer = edge["offset"] + 6 * edge["width"], 6 * edge["width"] - edge["offset"]
    if edge["halo"]:
        outer = max(outer, 10 * edge["halo_width"])
    if edge["ring_depth"]:
        inner = max(inner, edge["ring_position"] + 6 * edge["ring_width"])
    return profile, max(inner, 0.0), max(outer, 0.0)


def _line_profile(line):
    """l(u): relative contrast of the interface line (negative: dark), and its half extent, px."""
    sign = {"dark": -1.0, "bright": 1.0, "none": 0.0}[line["kind"]]
    amplitude, width = sign * line["contrast"], line["width"]
    return (lambda u: amplitude * np.exp(-0.5 * (u / width) ** 2)), (6 * width if sign else 0.0)


def _fine_grid(lo, hi):
    """Nodes of the fine 1D grid covering [lo, hi] with 0 on a node."""
    return np.arange(math.floor(lo / _FINE) - 1, math.ceil(hi / _FINE) + 2) * _FINE


def _cell_means(f, grid):
    """Mean of f over each fine cell [grid_k, grid_k+1] (8 midpoints: steps placed to 1/512 px)."""
    offsets = (np.arange(_FINE_SAMPLES) + 0.5) / _FINE_SAMPLES * _FINE
    return f(grid[:-1, None] + offsets).mean(axis=1)


def _box_pass(grid, c0, c1, width):
    """Mean and first moment over [x - width/2, x + width/2] at the grid nodes from the cumulative integrals
    c0 = int f, c1 = int y f (piecewise linear between nodes)."""
    if width == 0:
        raise ValueError("zero width")
    hi0, lo0 = np.interp(grid + width / 2, grid, c0), np.interp(grid - width / 2, grid, c0)
    hi1, lo1 = np.interp(grid + width / 2, grid, c1), np.interp(grid - width / 2, grid, c1)
    return (hi0 - lo0) / width, (hi1 - lo1 - grid * (hi0 - lo0)) / width


def _cumulative(grid, values):
    """Trapezoid-rule running integral of node values."""
    return np.concatenate([[0.0], np.cumsum((values[1:] + values[:-1]) / 2 * np.diff(grid))])


def _box_filtered(f, lo, hi, widths):
    """Mean and first moment of f over a cell's projection, the convolution of boxes of the given widths (px).

    Returns ``(grid, mean, moment)`` on the fine grid over [lo, hi] for np.interp, with
    moment(x) = integral of u f(x + u) k(u) du for the unit-sum kernel k of the boxes. The
    first box acts on the cell integrals of f (8 midpoints per 1/64 px cell), the next on
    the node values; a box of width w turns (mean, moment) into (box(mean),
    box(moment) + moment of box(mean)).
    """
    widths = [w for w in widths if w > 1e-9]
    reach = sum(widths) / 2 + 2 * _FINE
    grid = _fine_grid(lo - reach, hi + reach)
    points = grid[:-1, None] + (np.arange(_FINE_SAMPLES) + 0.5) / _FINE_SAMPLES * _FINE
    values = f(points)
    mean = np.concatenate([[0.0], np.cumsum(values.mean(axis=1)) * _FINE])
    first = np.concatenate([[0.0], np.cumsum((values * points).mean(axis=1)) * _FINE])
    if not widths:  # a point sample (a cell of no extent in this direction)
        return grid, np.asarray(f(grid), float), np.zeros(grid.size)
    mean, moment = _box_pass(grid, mean, first, widths[0])
    for width in widths[1:]:
        mean_of_moment, _ = _box_pass(grid, _cumulative(grid, moment), _cumulative(grid, moment * grid), width)
        mean, extra = _box_pass(grid, _cumulative(grid, mean), _cumulative(grid, mean * grid), width)
        moment = mean_of_moment + extra
    inner = (grid >= lo) & (grid <= hi)
    return grid[inner], mean[inner], moment[inner]


def _box_kernel(width):
    """A box of ``width`` px on the fine grid, unit sum (end cells weighted by their overlap)."""
    half = width / 2 / _FINE
    if half < 0.5:
        return np.ones(1)
    n = int(math.ceil(half - 0.5))
    k = np.arange(-n, n + 1)
    weights = np.clip(np.minimum(k + 0.5, half) - np.maximum(k - 0.5, -half), 0, None)
    return weights / weights.sum()


# --------------------------------------------------------------------------- point-spread functions

def airy_first_zero_px(wavelength, numerical_aperture, pixel_size, magnification=1.0):
    """Radius of the Airy pattern's first dark ring in px: 0.61 lambda / NA in the object plane.

    (= 1.22 lambda N with the working f-number N = 1 / (2 NA).) ``pixel_size`` is the
    camera's pixel pitch, in the units of ``wavelength``; ``magnification`` the objective's.
    """
    return 0.61 * wavelength / numerical_aperture * magnification / pixel_size


_AIRY_RINGS = 5  # the Airy pattern is truncated at its 5th dark ring (~5 % of the energy lies beyond) and renormalised


def _psf_radius(kind, size):
    """Support radius of the PSF, px."""
    if kind == "gaussian":
        return 5.0 * size
    if kind == "disk":
        return size
    if kind == "airy":
        return size * special.jn_zeros(1, _AIRY_RINGS)[-1] / special.jn_zeros(1, 1)[0]
    return 0.0


def _psf_value(kind, size, rho):
    """Unnormalised PSF at radius ``rho`` px (disk: the sharp disk; see `psf_kernel` for its sampling)."""
    if kind == "gaussian":
        return np.exp(-0.5 * (rho / size) ** 2)
    if kind == "disk":
        return (rho <= size).astype(float)
    radius = _psf_radius(kind, size)
    table = np.linspace(0.0, radius, 8192)  # radial table, linearly interpolated (error < 1e-8 of the peak)
    x = special.jn_zeros(1, 1)[0] * table / size
    safe = np.where(x == 0, 1.0, x)
    value = np.where(x == 0, 1.0, (2 * special.j1(safe) / safe) ** 2)
    return np.interp(rho, table, value, right=0.0)


def psf_kernel(psf, spacing):
    """The PSF sampled on a square grid of ``spacing`` px centred on it, unit sum.

    Gaussian: sampled, truncated at 5 sd. Disk (defocus, geometric optics): each sample
    weighted by the fraction of its cell inside the disk (linear in the radial
    distance). Airy, [2 J1(x)/x]^2 with x = 3.8317 rho / size so that the first dark
    ring is at rho = size: sampled, truncated at its 5th dark ring.

    Parameters
    ----------
    psf : tuple (kind, size) or None
        See `PSF_KINDS`.
    spacing : float
        Grid spacing, px.

    Returns
    -------
    ndarray of shape (2 n + 1, 2 n + 1)
    """
    kind, size = _psf_options(psf)
    n = 0 if kind == "none" else int(math.ceil(_psf_radius(kind, size) / spacing + 0.5))
    axis = np.arange(-n, n + 1) * spacing
    rho = np.hypot(*np.meshgrid(axis, axis))
    if kind == "none":
        kernel = (rho == 0).astype(float)
    elif kind == "disk":
        kernel = np.clip((size - rho) / spacing + 0.5, 0.0, 1.0)
    else:
        kernel = _psf_value(kind, size, rho)
    return kernel / kernel.sum()


def _gaussian_ramp(x, sigma):
    """Second antiderivative of the unit Gaussian of sd ``sigma`` (the ramp max(x, 0) for sigma = 0)."""
    if sigma == 0:
        return np.maximum(x, 0.0)
    return x * special.ndtr(x / sigma) + sigma * np.exp(-0.5 * (x / sigma) ** 2) / math.sqrt(2 * math.pi)


def _kernel_offsets(n, h):
    """Offsets (px) of the 2 n + 1 kernel taps: output at a sub-pixel + h/2 (a pixel centre) from sub-pixel centres."""
    return (n - np.arange(2 * n + 1) + 0.5) * h


def _pixel_kernel(kind, size, supersample):
    """Kernel from sub-pixel cells to pixel centres: PSF * pixel box * cell box, sampled at the cell offsets.

    Returns ``(separable, kernel)``: a 1D kernel (Gaussian or none, from the closed form
    of a Gaussian convolved with two boxes) or a 2D one (disk, Airy: the PSF on a grid
    of h/8 box-filtered numerically). Unit sum.
    """
    h = 1.0 / supersample
    reach = _psf_radius(kind, size) + (1 + h) / 2
    n = int(math.ceil(reach / h)) + 1
    x = _kernel_offsets(n, h)
    if kind in ("none", "gaussian"):
        sigma = size if kind == "gaussian" else 0.0
        a, b = (1 + h) / 2, (1 - h) / 2
        g = _gaussian_ramp
        taps = g(x + a, sigma) - g(x + b, sigma) - g(x - b, sigma) + g(x - a, sigma)
        return True, taps / taps.sum()
    fine = h / 8
    kernel = psf_kernel((kind, size), fine)
    # half-size: the taps reach 8 n + 4 <= reach / fine + 20 fine cells, the two windows eat 4 s + 3 on each side
    pad = int(math.ceil(reach / fine)) + 4 * supersample + 32 - kernel.shape[0] // 2
    kernel = np.pad(kernel, pad)
    positions = np.arange(kernel.shape[0]) - kernel.shape[0] // 2  # in fine units
    for window in (8 * supersample, 8):  # the pixel box, then the cell box
        kernel, positions = _moving_sum(kernel, window, 0), _moving_position(positions, window)
        kernel = _moving_sum(kernel, window, 1)
    wanted = (np.rint(x / fine) - positions[0]).astype(int)
    taps = kernel[np.ix_(wanted, wanted)]
    return False, taps / taps.sum()


def _moving_sum(array, window, axis):
    """Sums of ``window`` consecutive entries along ``axis``."""
    c = np.cumsum(np.moveaxis(array, axis, 0), axis=0)
    c = np.concatenate([np.zeros((1,) + c.shape[1:]), c])
    return np.moveaxis(c[window:] - c[:-window], 0, axis)


def _moving_position(positions, window):
    """Centres of the windows of `_moving_sum` (fine units)."""
    return (positions[:-window + 1] + positions[window - 1:]) / 2


def _line_spread(kind, size):
    """The PSF's line-spread function (its projection on a line) on the fine grid, unit sum."""
    radius = _psf_radius(kind, size)
    u = _fine_grid(-radius, radius)
    if kind == "none":
        return (u == 0).astype(float)
    if kind == "gaussian":
        lsf = np.exp(-0.5 * (u / size) ** 2)
    elif kind == "disk":
        lsf = np.sqrt(np.clip(size**2 - u**2, 0, None))
    else:
        v = np.arange(0, int(radius / _FINE) + 2) * _FINE
        weights = np.full(v.size, 2.0)
        weights[0] = 1.0
        lsf = (_psf_value(kind, size, np.hypot(u[:, None], v[None, :])) * weights).sum(axis=1)
    return lsf / lsf.sum()


def _strided_matrix(taps, s, n_in, first, n_out):
    """Matrix A (n_out, n_in) with (A v)[i] = sum_j taps[j] v[k_i + j - n], k_i = s (first + i) + s/2 - 1: the
    correlation with the taps read at the centres of pixels first .. first + n_out - 1 of the array."""
    n = taps.size // 2
    centre = s * (first + np.arange(n_out)) + s // 2 - 1
    index = np.arange(n_in)[None, :] - centre[:, None] + n
    valid = (index >= 0) & (index < taps.size)
    return np.where(valid, taps[np.clip(index, 0, taps.size - 1)], 0.0)


def _pixel_values(cells, kernel, s, rows, cols):
    """The pixel kernel applied to the cells of an array, read at the centres of the local pixel ranges rows, cols.

    Separable kernels as two matrix products (only the pixel centres are computed); 2D kernels by cv2.filter2D
    (a DFT for large kernels) on the cell grid, then decimated.
    """
    separable, taps = kernel
    if separable:
        left = _strided_matrix(taps, s, cells.shape[0], rows.start, rows.stop - rows.start)
        right = _strided_matrix(taps, s, cells.shape[1], cols.start, cols.stop - cols.start)
        # cv2.gemm, not numpy's matmul: OpenBLAS threads on these small products were 100x slower on a busy machine
        return cv2.gemm(cv2.gemm(left, cells, 1.0, None, 0.0), right, 1.0, None, 0.0, flags=cv2.GEMM_2_T)
    out = cv2.filter2D(cells.astype(np.float32), cv2.CV_32F, taps.astype(np.float32), borderType=cv2.BORDER_REPLICATE)
    return out[s // 2 - 1::s, s // 2 - 1::s][rows, cols].astype(np.float64)


# --------------------------------------------------------------------------- rendering

class _Scene:
    """The 1D look-up tables of the scene and the geometry of one rendering."""

    def __init__(self, polygon, interface_point, tilt_deg, edge, liquids, line, psf, supersample, curve=None):
        self.outline = None if polygon is None else _Outline(_subdivide(np.asarray(polygon, float), _MAX_CHORD))
        self.point, self.along, self.up = _frame(interface_point, tilt_deg)
        self.curve = None if curve is None else _Curve(*curve)
        self.tilt = math.radians(tilt_deg)
        self.edge, self.line, self.supersample = edge, line, supersample
        self.psf_kind, self.psf_size = psf
        self.psf_radius = _psf_radius(*psf)
        self.moments = self.psf_kind != "none"  # the first-moment correction needs a kernel smooth on the cell scale
        lower, upper = liquids
        self.liquid = lambda u: np.where(u > 0, upper, lower)
        self.profile, self.inner, self.outer = _edge_profile(edge)
        self.line_profile, self.line_extent = _line_profile(line)
        self._tables = {}
        self.asymptotes = (float(self.profile(np.array(-1e9))), float(self.profile(np.array(1e9))))

    def tables(self, s):
        """Tables for cells of side 1/s px (cached): T(d) and W(d) with the cells as boxes of width h across the
        outline, B(u) and B(u) l(u) with the cells projected on the interface's normal (boxes h |sin a|, h |cos a|)."""
        if s not in self._tables:
            h = 1.0 / s
            inside, extent = self.line["inside"], self.line_extent + 1
            cell = (h * abs(math.cos(self.tilt)), h * abs(math.sin(self.tilt)))
            self._tables[s] = dict(
                t=_box_filtered(self.profile, -self.outer - 1, self.inner + 1, (h,)),
                w=_box_filtered(lambda d: np.where(d > 0, inside, 1.0), -1, 1, (h,)),
                b=_box_filtered(self.liquid, -extent, extent, cell),
                bl=_box_filtered(lambda u: self.liquid(u) * self.line_profile(u), -extent, extent, cell))
        return self._tables[s]

    def translated(self, offset):
        """A copy with the outline and the interface moved by (offset, offset) px."""
        copy = _Scene.__new__(_Scene)
        copy.__dict__.update(self.__dict__)
        copy.point = self.point + offset
        copy.outline = _Outline(self.outline.a + offset)
        return copy

    def u_of(self, x, y):
        """Signed distance from the interface (the straight line, or the curve), px (> 0 towards the upper liquid)."""
        v = (x - self.point[0]) * self.up[0] + (y - self.point[1]) * self.up[1]
        if self.curve is None:
            return v
        return self.curve.signed_distance((x - self.point[0]) * self.along[0] + (y - self.point[1]) * self.along[1], v)

    def far_tables(self):
        """(grid, F_B, F_BL): B and B l convolved with the line-spread function and the pixel's projection."""
        extent = self.line_extent + self.psf_radius + 3
        grid = _fine_grid(-extent, extent)
        pixel = np.convolve(_box_kernel(abs(math.cos(self.tilt))), _box_kernel(abs(math.sin(self.tilt))))
        kernel = np.convolve(_line_spread(self.psf_kind, self.psf_size), pixel)
        pad = kernel.size // 2
        padded = np.arange(-pad, grid.size + pad) * _FINE + grid[0]
        results = [grid]
        for f in (self.liquid, lambda u: self.liquid(u) * self.line_profile(u)):
            values = _cell_means(f, np.append(padded, padded[-1] + _FINE) - _FINE / 2)
            results.append(np.convolve(values, kernel[::-1], mode="valid"))
        return results


class _Curve:
    """A curved interface, the graph v = f(w) in the interface's frame (px; w along it, v towards the upper liquid).

    The signed distance of a point (w, v) from the graph is found from its foot point,
    by Newton's projection on the tangent (four steps: the curvature radius is hundreds
    of px and the distances that matter a few, so the foot point is exact to far below
    1e-6 px). The 1D tables across the line are then read at this distance: they are
    exact for a straight line and off by O(d^2 kappa) ~ 1e-3 px at the line's few px
    for a curvature radius of 1000 px. The pixel's projection on the line's normal is
    taken at the image's tilt, not at the local slope (a symmetric kernel either way,
    so the line's centre is not moved).
    """

    def __init__(self, w, v):
        self.w, self.v = np.asarray(w, float), np.asarray(v, float)
        if self.w.ndim != 1 or self.w.shape != self.v.shape or np.any(np.diff(self.w) <= 0):
            raise ValueError("the interface curve must be 1-D (w, v) arrays with w increasing")
        self.slope = np.gradient(self.v, self.w)

    def signed_distance(self, w, v):
        """(v - f) times the distance's sign, px, at points (w, v) (any broadcastable shapes)."""
        w, v = np.broadcast_arrays(np.asarray(w, float), np.asarray(v, float))
        foot = w.copy()
        for _ in range(4):
            height, slope = np.interp(foot, self.w, self.v), np.interp(foot, self.w, self.slope)
            foot = foot + ((w - foot) + slope * (v - height)) / (1.0 + slope**2)
        height = np.interp(foot, self.w, self.v)
        return np.sign(v - height) * np.hypot(w - foot, v - height)


def _coarse_distance(outline, shape):
    """Approximate signed distance (px, > 0 inside, error <~ 1 px + 2 %) on the canvas, from cv2."""
    if outline is None:
        return np.full(shape, -1e6, np.float32)
    mask = np.zeros(shape, np.uint8)
    cv2.fillPoly(mask, [np.round(outline.a * 16).astype(np.int32)], 1, lineType=cv2.LINE_8, shift=4)
    inside = cv2.distanceTransform(mask, cv2.DIST_L2, 5)
    outside = cv2.distanceTransform(1 - mask, cv2.DIST_L2, 5)
    return np.where(mask > 0, inside - 0.5, 0.5 - outside).astype(np.float32)


def _far_field(scene, coarse, shape):
    """The image where the scene depends on u alone: T_far (F_B(u) + W_far F_BL(u)), exact pixel integrals."""
    grid, f_b, f_bl = scene.far_tables()
    u = scene.u_of(np.arange(shape[1], dtype=float)[None, :], np.arange(shape[0], dtype=float)[:, None])
    inside = coarse > 0
    background = np.where(u > 0, f_b[-1], f_b[0])
    near = np.abs(u) < grid[-1]
    line = np.zeros(shape)
    background[near], line[near] = np.interp(u[near], grid, f_b), np.interp(u[near], grid, f_bl)
    t_far = np.where(inside, scene.asymptotes[1], scene.asymptotes[0])
    return t_far * (background + np.where(inside, scene.line["inside"], 1.0) * line)


class _Band:
    """Exact signed distance (and gradient) at the canvas pixels where the edge profile is not constant.

    Within `_TAYLOR_LIMIT` of the outline the distance is also computed exactly at every
    sub-pixel (`sub_distance`, `sub_gradient`, indexed by `near_index`), which keeps kinks
    and sharp bends.
    """

    def __init__(self, scene, coarse):
        slack = 2.0 + 0.03 * max(scene.inner, scene.outer)
        self.mask = (coarse > -scene.outer - slack) & (coarse < scene.inner + slack)
        self.distance = np.where(coarse > 0, 1e6, -1e6).astype(np.float64)
        self.gradient = np.zeros(coarse.shape + (2,))
        self.near_index = np.full(coarse.shape, -1, np.int32)
        rows, cols = np.nonzero(self.mask)
        d, g = scene.outline.signed_distance(np.column_stack([cols, rows]))
        self.distance[rows, cols], self.gradient[rows, cols] = d, g
        near = np.abs(d) < _TAYLOR_LIMIT
        self.near_index[rows[near], cols[near]] = np.arange(near.sum())
        self.sub_distance, self.sub_gradient = self._sub_distances(scene, rows[near], cols[near])

    @staticmethod
    def _sub_distances(scene, rows, cols):
        """Exact signed distance and gradient at the s x s sub-pixels of the pixels, shapes (n, s, s), (n, s, s, 2)."""
        s = scene.supersample
        delta = (np.arange(s) + 0.5) / s - 0.5
        sub_y, sub_x = np.meshgrid(delta, delta, indexing="ij")
        px = (cols[:, None, None] + sub_x[None]).ravel()
        py = (rows[:, None, None] + sub_y[None]).ravel()
        d, g = scene.outline.signed_distance(np.column_stack([px, py]))
        return d.reshape(-1, s, s), g.reshape(-1, s, s, 2)


def _tiles(band_mask, margin, tile):
    """(row, col) origins of the tiles that the PSF's reach from the band touches."""
    reach = cv2.dilate(band_mask.astype(np.uint8), np.ones((2 * margin + 1,) * 2, np.uint8))
    h, w = reach.shape
    ny, nx = -(-h // tile), -(-w // tile)
    padded = np.zeros((ny * tile, nx * tile), np.uint8)
    padded[:h, :w] = reach
    hit = padded.reshape(ny, tile, nx, tile).any(axis=(1, 3))
    return [(i * tile, j * tile) for i, j in zip(*np.nonzero(hit))]


def _tile_distance(s, band, rows, cols):
    """Signed distance and its gradient at the s x s cells of the pixel block rows x cols (exact near the outline,
    Taylor beyond), shapes (ny s, nx s) and (ny s, nx s, 2)."""
    delta = (np.arange(s) + 0.5) / s - 0.5
    d_pix = band.distance[np.ix_(rows, cols)]
    g_pix = band.gradient[np.ix_(rows, cols)]
    d = (d_pix[:, None, :, None] + g_pix[:, None, :, None, 0] * delta[None, None, None, :]
         + g_pix[:, None, :, None, 1] * delta[None, :, None, None])
    g = np.broadcast_to(g_pix[:, None, :, None, :], d.shape + (2,)).copy()
    index = band.near_index[np.ix_(rows, cols)]
    i, j = np.nonzero(index >= 0)
    if i.size:
        d[i, :, j, :] = band.sub_distance[index[i, j]]
        g[i, :, j, :] = band.sub_gradient[index[i, j]]
    shape = (rows.size * s, cols.size * s)
    return d.reshape(shape), g.reshape(shape + (2,))


def _lookup(table, x, outside):
    """(mean, moment) of a `_box_filtered` table at x; the mean is ``outside`` (left, right) beyond the table."""
    grid, mean, moment = table
    return np.interp(x, grid, mean, left=outside[0], right=outside[1]), np.interp(x, grid, moment, left=0, right=0)


def _cell_scene(scene, tables, d, g, u):
    """Cell means c of the scene and their first moments m (px, shape + (2,))."""
    t, t1 = _lookup(tables["t"], d, scene.asymptotes)
    b_grid, b_mean, _ = tables["b"]
    lower, upper = b_mean[0], b_mean[-1]
    if u.min() > b_grid[-1] or u.max() < b_grid[0]:  # away from the interface: B constant
        b = upper if u.min() > 0 else lower
        return t * b, g * (t1 * b)[..., None]
    w, w1 = _lookup(tables["w"], d, (1.0, scene.line["inside"]))
    b, b1 = _lookup(tables["b"], u, (lower, upper))
    bl, bl1 = _lookup(tables["bl"], u, (0.0, 0.0))
    background = b + w * bl
    along_d = t1 * background + t * w1 * bl
    along_u = t * (b1 + w * bl1)
    return t * background, g * along_d[..., None] + scene.up * along_u[..., None]


class _Tiler:
    """Renders the tiles of the edge band."""

    def __init__(self, scene, band, canvas_shape):
        self.scene, self.band, self.canvas_shape = scene, band, canvas_shape
        self.margin = int(math.ceil(scene.psf_radius)) + 2  # >= the pixel kernel's reach + one cell
        self.tile = _TILES[0] if self.margin <= 8 else _TILES[1]
        self.kernels = {}

    def kernel(self, s):
        """The pixel kernel for s x s cells per pixel (cached)."""
        if s not in self.kernels:
            self.kernels[s] = _pixel_kernel(self.scene.psf_kind, self.scene.psf_size, s)
        return self.kernels[s]

    def block(self, origin):
        """(rows, cols) of the tile at ``origin`` with its margin, and the tile's local slices."""
        r0, c0 = origin
        r1, c1 = min(r0 + self.tile, self.canvas_shape[0]), min(c0 + self.tile, self.canvas_shape[1])
        rows = np.arange(max(r0 - self.margin, 0), min(r1 + self.margin, self.canvas_shape[0]))
        cols = np.arange(max(c0 - self.margin, 0), min(c1 + self.margin, self.canvas_shape[1]))
        return rows, cols, slice(r0 - rows[0], r1 - rows[0]), slice(c0 - cols[0], c1 - cols[0])

    def render(self, origin):
        """One tile's pixels: the cells' scene with its first-moment correction, convolved with the pixel kernel
        and read at the pixel centres."""
        rows, cols, tile_rows, tile_cols = self.block(origin)
        s = self.scene.supersample
        d, g = _tile_distance(s, self.band, rows, cols)
        sub = (np.arange(s) + 0.5) / s - 0.5
        y = (rows[:, None] + sub[None, :]).ravel()
        x = (cols[:, None] + sub[None, :]).ravel()
        c, m = _cell_scene(self.scene, self.scene.tables(s), d, g, self.scene.u_of(x[None, :], y[:, None]))
        if self.scene.moments:
            c = c - np.gradient(m[..., 0], 1.0 / s, axis=1) - np.gradient(m[..., 1], 1.0 / s, axis=0)
        return _pixel_values(c, self.kernel(s), s, tile_rows, tile_cols)


def _optical_image(scene, shape):
    """The noiseless, unilluminated image (transmission after blur and pixel integration) on ``shape``."""
    if scene.outline is None:
        return _far_field(scene, np.full(shape, -1e6, np.float32), shape)
    pad = int(math.ceil(scene.psf_radius)) + 3  # > the tiles' margin: the canvas edge never reaches the image
    canvas = (shape[0] + 2 * pad, shape[1] + 2 * pad)
    shifted = scene.translated(pad)
    coarse = _coarse_distance(shifted.outline, canvas)
    image = _far_field(shifted, coarse, canvas)
    band = _Band(shifted, coarse)
    tiler = _Tiler(shifted, band, canvas)
    for r0, c0 in _tiles(band.mask, tiler.margin, tiler.tile):
        values = tiler.render((r0, c0))
        image[r0:r0 + values.shape[0], c0:c0 + values.shape[1]] = values
    return image[pad:pad + shape[0], pad:pad + shape[1]]


# --------------------------------------------------------------------------- slowly varying factors

def _illumination(shape, options):
    """Multiplicative illumination: 1 + g (t - 1/2) along the gradient's direction, times 1 - v (rho/rho_corner)^2."""
    h, w = shape
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    a = math.radians(options["gradient_angle_deg"])
    along = (x - (w - 1) / 2) * math.cos(a) + (y - (h - 1) / 2) * math.sin(a)
    span = abs((w - 1) * math.cos(a)) + abs((h - 1) * math.sin(a))
    factor = 1.0 + options["gradient"] * along / max(span, 1.0)
    rho2 = ((x - (w - 1) / 2) ** 2 + (y - (h - 1) / 2) ** 2) / max(((w - 1) / 2) ** 2 + ((h - 1) / 2) ** 2, 1.0)
    return factor * (1.0 - options["vignetting"] * rho2)


def _spot(shape, centre, edge):
    """The bright lensing spot inside the capsule: 1 + a exp(-rho^2 / (2 s^2)), a smooth factor after the blur."""
    y, x = np.mgrid[0:shape[0], 0:shape[1]].astype(np.float32)
    cx, cy = centre[0] + edge["spot_offset"][0], centre[1] + edge["spot_offset"][1]
    return 1.0 + edge["spot"] * np.exp(-0.5 * ((x - cx) ** 2 + (y - cy) ** 2) / edge["spot_radius"] ** 2)


def _dust_specks(options, outline, shape, rng):
    """Random elliptical specks: list of dict(centre, axes, angle, contrast, touching)."""
    specks = []
    for k in range(options["count"]):
        a = rng.uniform(0.75, options["max_size"] / 2)
        b = a * rng.uniform(0.5, 1.0)
        angle = rng.uniform(0, math.pi)
        touching = k < options["touching"] and outline is not None
        if touching:
            i = rng.integers(len(outline.a))
            normal = outline.vertex_normal[i]  # outward
            phi = math.atan2(normal[1], normal[0]) - angle
            reach = 1.0 / math.hypot(math.cos(phi) / a, math.sin(phi) / b)
            centre = outline.a[i] + normal * reach
        else:
            centre = rng.uniform([0, 0], [shape[1] - 1, shape[0] - 1])
        specks.append(dict(centre=tuple(map(float, centre)), axes=(a, b), angle=angle,
                           contrast=options["contrast"] * rng.uniform(0.5, 1.0), touching=bool(touching)))
    return specks


def _absorber_factor(absorbers, shape, softness):
    """Transmission of clutter objects: 1 - c * (the polygon, its edge an erfc of sd ``softness`` px).

    Each absorber is ``dict(polygon=(N, 2) vertices (x, y) px, contrast=c)``; the exact signed
    distance to the polygon (`signed_distance`) is evaluated on its bounding box only.
    """
    factor = np.ones(shape, np.float32)
    for absorber in absorbers:
        polygon = np.asarray(absorber["polygon"], float)
        reach = 4 * softness + 1
        (x0, y0), (x1, y1) = polygon.min(axis=0) - reach, polygon.max(axis=0) + reach
        r0, r1 = max(int(math.floor(y0)), 0), min(int(math.ceil(y1)) + 1, shape[0])
        c0, c1 = max(int(math.floor(x0)), 0), min(int(math.ceil(x1)) + 1, shape[1])
        if r0 >= r1 or c0 >= c1:
            continue
        y, x = np.mgrid[r0:r1, c0:c1].astype(float)
        inside, _ = signed_distance(polygon, np.column_stack([x.ravel(), y.ravel()]))
        cover = 0.5 * special.erfc(-inside.reshape(x.shape) / (math.sqrt(2) * softness))
        factor[r0:r1, c0:c1] *= (1.0 - absorber["contrast"] * cover).astype(np.float32)
    return factor


def _dust_factor(specks, shape, softness):
    """Transmission of the specks: 1 - c * (a soft ellipse, edge sd ``softness`` px)."""
    factor = np.ones(shape, np.float32)
    for speck in specks:
        (cx, cy), (a, b) = speck["centre"], speck["axes"]
        reach = int(math.ceil(a + 4 * softness + 1))
        r0, r1 = max(int(cy) - reach, 0), min(int(cy) + reach + 1, shape[0])
        c0, c1 = max(int(cx) - reach, 0), min(int(cx) + reach + 1, shape[1])
        if r0 >= r1 or c0 >= c1:
            continue
        y, x = np.mgrid[r0:r1, c0:c1].astype(float)
        ca, sa = math.cos(speck["angle"]), math.sin(speck["angle"])
        xr, yr = (x - cx) * ca + (y - cy) * sa, -(x - cx) * sa + (y - cy) * ca
        outside = (np.hypot(xr / a, yr / b) - 1.0) * math.sqrt(a * b)
        cover = 0.5 * special.erfc(outside / (math.sqrt(2) * softness))
        factor[r0:r1, c0:c1] *= (1.0 - speck["contrast"] * cover).astype(np.float32)
    return factor


# --------------------------------------------------------------------------- camera

def _camera(signal, options, rng):
    """Grey levels from the transmission map: gain, fixed pattern, shot and read noise, quantisation, JPEG."""
    bits = options["bits"]
    if bits is None:
        return signal.astype(np.float64)
    if bits not in (8, 16):
        raise ValueError(f"camera bits must be 8, 16 or None, got {bits!r}")
    full_scale = 2.0**bits - 1
    gains = options["channel_gains"] if options["rgb"] else (1.0,)
    pattern_rng = np.random.default_rng([options["pattern_seed"], 7])
    channels = []
    for gain in gains:
        mean = signal.astype(np.float64) * full_scale * gain
        if options["prnu"]:
            mean = mean * (1.0 + options["prnu"] * pattern_rng.standard_normal(mean.shape))
        channels.append(_noisy(np.clip(mean, 0, None), options, full_scale, rng))
    dtype = np.uint8 if bits == 8 else np.uint16
    image = np.stack(channels, axis=-1) if options["rgb"] else channels[0]
    image = np.clip(np.rint(image), 0, full_scale).astype(dtype)
    return _jpeg(image, options["jpeg_quality"]) if options["jpeg_quality"] is not None else image


def _noisy(mean, options, full_scale, rng):
    """Shot noise (Poisson in electrons, full_well electrons at full scale) and Gaussian read noise (DN)."""
    value = mean
    if options["full_well"]:
        electrons_per_level = options["full_well"] / full_scale
        value = rng.poisson(mean * electrons_per_level) / electrons_per_level
    if options["read_noise"]:
        value = value + options["read_noise"] * rng.standard_normal(mean.shape)
    return value


def _jpeg(image, quality):
    """JPEG round trip through cv2 at ``quality`` (RGB is encoded as cv2's BGR and converted back)."""
    if image.dtype != np.uint8:
        raise ValueError("JPEG needs 8-bit images")
    bgr = image[..., ::-1] if image.ndim == 3 else image
    ok, data = cv2.imencode(".jpg", np.ascontiguousarray(bgr), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError("cv2.imencode failed")
    decoded = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    return decoded[..., ::-1].copy() if image.ndim == 3 else decoded


# --------------------------------------------------------------------------- public API

def render(polygon, *, size, interface_point=None, interface_tilt_deg=0.0, psf=("gaussian", 1.0), edge="dark",
           liquids=(0.78, 0.70), interface_line=None, illumination=None, camera=None, dust=None, absorbers=None,
           supersample=4, seed=0, interface_curve=None):
    """Image of an arbitrary closed outline (px) across an interface; see `microscope_image`.

    Parameters
    ----------
    polygon : array_like of shape (N, 2) or None
        Outline vertices (x, y), px, closing edge implied; None: no capsule.
    size : tuple of int
        (width, height), px.
    interface_point : tuple of float, optional
        A point (x, y) of the interface line, px; default the image centre.
    interface_tilt_deg, psf, edge, liquids, interface_line, illumination, camera, dust, absorbers, supersample, seed
        As in `microscope_image`.
    interface_curve : tuple of ndarray (w, v), optional
        A curved interface: heights v (px, towards the upper liquid) over w (px, increasing,
        along the line from ``interface_point``) in the frame of the straight line, which
        it continues beyond its ends at their heights. Default: the straight line.

    Returns
    -------
    (ndarray, dict)
        The image and ``{'dust': specks}``.
    """
    if supersample not in (2, 4, 8, 16, 32):
        raise ValueError(f"supersample must be 2, 4, 8, 16 or 32 (even, dividing 32), got {supersample!r}")
    width, height = size
    shape = (int(height), int(width))
    interface_point = ((width - 1) / 2, (height - 1) / 2) if interface_point is None else interface_point
    edge_options = _edge_options(edge)
    line = _options(interface_line, LINE_DEFAULTS, "interface_line")
    psf = _psf_options(psf)
    scene = _Scene(polygon, interface_point, interface_tilt_deg, edge_options, liquids, line, psf, int(supersample),
                   interface_curve)
    image = _optical_image(scene, shape)
    image = image * _illumination(shape, _options(illumination, ILLUMINATION_DEFAULTS, "illumination"))
    if edge_options["spot"] and scene.outline is not None:
        image = image * _spot(shape, scene.outline.a.mean(axis=0), edge_options)
    rng = np.random.default_rng(seed)
    specks = _dust_specks(_options(dust, DUST_DEFAULTS, "dust"), scene.outline, shape, rng)
    softness = max(0.5, {"gaussian": psf[1], "disk": psf[1] / 2, "airy": psf[1] / 2.4}.get(psf[0], 0.5))
    if absorbers:
        image = image * _absorber_factor(absorbers, shape, softness)
    if specks:
        image = image * _dust_factor(specks, shape, softness)
    return _camera(image, _options(camera, CAMERA_DEFAULTS, "camera"), rng), {"dust": specks}


def _auto_centre(r, z, rest_radius_px, size, tilt_deg):
    """The interface point that centres the capsule's bounding box in the image."""
    polygon = outline_polygon(r, z, rest_radius_px, (0.0, 0.0), tilt_deg)
    low, high = polygon.min(axis=0), polygon.max(axis=0)
    return ((size[0] - 1) / 2 - (low[0] + high[0]) / 2, (size[1] - 1) / 2 - (low[1] + high[1]) / 2)


def microscope_image(outline_r, outline_z, *, outline_psi=None, rest_radius_px, centre=None, interface_tilt_deg=0.0,
                     size=(1024, 768), psf=("gaussian", 1.0), edge="dark", liquids=(0.78, 0.70),
                     interface_line=None, illumination=None, camera=None, dust=None, absorbers=None, supersample=4,
                     seed=0, interface_profile=None):
    """Bright-field side view of an axisymmetric capsule at a liquid-liquid interface, and its truth.

    Parameters
    ----------
    outline_r, outline_z : array_like
        Meridian from the lower to the upper pole, units of R0 (the solver's
        ``contour.r``, ``contour.z``; z = 0 is the interface plane).
    outline_psi : array_like, optional
        Tangent angle of the meridian (``contour.psi``): the outline between the
        points is then cubic Hermite, else straight.
    rest_radius_px : float
        R0, px.
    centre : tuple of float, optional
        Image point (x, y) where the axis meets the interface, px; default: the
        capsule's bounding box centred in the image.
    interface_tilt_deg : float
        Angle of the interface line, atan(dy/dx) on screen (y down; positive: clockwise).
        The capsule turns with it (its axis stays perpendicular to the interface).
    size : tuple of int
        (width, height), px.
    psf : tuple (kind, size) or None
        ('gaussian', sd), ('disk', radius) for defocus, ('airy', radius of the first dark
        ring; see `airy_first_zero_px`), or None / 'none'. Lengths in px.
    edge : str or dict
        Edge profile, a kind or ``dict(kind=..., **parameters)`` (see `EDGE_DEFAULTS`,
        transmissions and px): 'dark' (``level`` throughout), 'rim' (``level`` at the
        edge relaxing to ``interior`` as exp(-d/width)), 'band' (``level`` for
        0 < d < width, then ``interior``), 'gaussian_band' (``interior`` minus a
        Gaussian of ``depth``, sd ``width``, centred at d = ``offset``). Extras of every
        kind: ``halo`` (amplitude of a bright halo 1 + halo exp(d/halo_width) outside),
        ``ring_depth``/``ring_position``/``ring_width`` (a dark Gaussian ring inside at
        d = ring_position), ``spot``/``spot_radius``/``spot_offset`` (a bright Gaussian
        lensing spot, amplitude relative, sd px, at the mean of the outline's vertices
        + offset px; applied after the blur as a smooth factor).
    liquids : tuple of float
        Grey levels (fraction of full scale) of the lower and the upper liquid.
    interface_line : dict, optional
        ``kind`` 'dark', 'bright' or 'none' (the step alone), ``contrast`` (relative),
        ``width`` (Gaussian sd, px), ``inside`` (its visibility across the capsule, 0-1).
    illumination : dict, optional
        ``gradient`` (fractional change across the image), ``gradient_angle_deg``
        (its direction on screen), ``vignetting`` (fraction lost at the corners,
        falling as the squared distance from the centre).
    camera : dict, optional
        ``bits`` 8, 16 or None (float transmission, no camera), ``full_well`` (electrons
        at full scale, enables Poisson shot noise), ``read_noise`` (Gaussian sd, DN),
        ``prnu`` (sd of the fixed-pattern per-pixel gain, relative), ``pattern_seed``
        (the fixed pattern's seed), ``rgb`` with ``channel_gains`` (R, G, B order),
        ``jpeg_quality`` (round trip through cv2's JPEG, 8 bit only).
    dust : dict, optional
        ``count`` specks of up to ``max_size`` px across, of which the first ``touching``
        touch the outline from outside, absorbing up to ``contrast``.
    absorbers : list of dict, optional
        Clutter objects, not part of the truth: ``polygon`` (N, 2) vertices (x, y) px and
        ``contrast`` (the fraction absorbed inside), e.g. a needle, a capillary or a second
        capsule; drawn after the blur with edges as soft as the dust's.
    supersample : int
        Sub-pixels per pixel side in the edge band.
    seed : int
        Seed of the noise and of the dust.
    interface_profile : tuple of array_like (r, z), optional
        A meniscus: the interface's heights z(r) outwards from the contact line (units of R0,
        z = 0 the far-field interface, r increasing from the contact radius; the solver's
        ``solution.meniscus`` divided by R0). The interface is then this curve on both sides,
        level at z(r_c) across the capsule and at z = 0 beyond the last point, and the
        outline's z = 0 is the far-field interface. Default: the straight line z = 0.

    Returns
    -------
    image : ndarray
        (height, width) or (height, width, 3); uint8, uint16 or float64.
    truth : dict
        ``outline`` (N, 2) polygon (x, y) in px, the outline the image was made from;
        ``centre`` (x, y) where the axis meets the interface; ``interface_y`` the line's
        y at the axis (= centre y) and ``interface_slope`` dy/dx (of the far field);
        ``contact_points`` ((x, y) left, (x, y) right); ``rest_radius``, ``height_upper``,
        ``height_lower``, ``contact_radius`` in px; ``dust`` the specks; with an
        ``interface_profile``, that profile in px as ``interface_r``, ``interface_z``.
    """
    r, z = densify_meridian(outline_r, outline_z, outline_psi, _MAX_CHORD / rest_radius_px)
    if centre is None:
        centre = _auto_centre(r, z, rest_radius_px, size, interface_tilt_deg)
    polygon = outline_polygon(r, z, rest_radius_px, centre, interface_tilt_deg)
    profile = None if interface_profile is None else [np.asarray(a, float) * rest_radius_px for a in interface_profile]
    curve = None if profile is None else (np.concatenate([-profile[0][::-1], profile[0]]),
                                          np.concatenate([profile[1][::-1], profile[1]]))
    image, extra = render(polygon, size=size, interface_point=centre, interface_tilt_deg=interface_tilt_deg, psf=psf,
                          edge=edge, liquids=liquids, interface_line=interface_line, illumination=illumination,
                          camera=camera, dust=dust, absorbers=absorbers, supersample=supersample, seed=seed,
                          interface_curve=curve)
    return image, _truth(r, z, rest_radius_px, centre, interface_tilt_deg, polygon, extra, profile)


def _truth(r, z, rest_radius_px, centre, tilt_deg, polygon, extra, profile=None):
    """The truth dictionary of `microscope_image` (``profile``: the meniscus (r, z) in px, or None)."""
    c, along, up = _frame(centre, tilt_deg)
    contact, level = (_contact_radius(r, z) * rest_radius_px, 0.0) if profile is None else (profile[0][0],
                                                                                            profile[1][0])
    points = tuple(tuple(map(float, c + sign * contact * along + level * up)) for sign in (-1, 1))
    truth = dict(outline=polygon, centre=tuple(map(float, c)), interface_y=float(c[1]),
                 interface_slope=math.tan(math.radians(tilt_deg)), contact_points=points,
                 rest_radius=float(rest_radius_px), height_upper=float(z.max() * rest_radius_px),
                 height_lower=float(-z.min() * rest_radius_px), contact_radius=float(contact), dust=extra["dust"])
    if profile is not None:
        truth.update(interface_r=profile[0], interface_z=profile[1])
    return truth


def _contact_radius(r, z):
    """r where the meridian meets z = 0 (the solver's contour has a point there; else linear interpolation)."""
    exact = np.nonzero(z == 0)[0]
    if exact.size:
        return float(r[exact[0]])
    i = np.nonzero(np.diff(np.sign(z)) != 0)[0][0]
    return float(r[i] + (r[i + 1] - r[i]) * (0 - z[i]) / (z[i + 1] - z[i]))
