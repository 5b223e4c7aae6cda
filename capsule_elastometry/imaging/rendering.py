"""Synthetic side-view images of a capsule sitting in a liquid-liquid interface.

PIXEL CONVENTION: **x right, y down, pixel centres at integer coordinates**;
pixel ``image[i, j]`` is the square ``|x - j| <= 1/2, |y - i| <= 1/2`` (see
`capsule_elastometry.imaging.coverage`). All lengths here are in px.

The image is formed the way a bright-field microscope forms it, in this order:

1. the scene's transmission at a resolution ``oversampling`` times finer than
   the camera's: upper and lower liquid (gray levels may differ), the dark
   interface line (a band of ``line_width`` centred on the interface, hidden
   behind the capsule; straight, or the meniscus of a capsule under gravity), dust specks, and the capsule, either a dark silhouette
   or a dark rim of ``rim_width`` around a bright interior; every edge is
   anti-aliased by the exact area of each fine cell it covers;
2. a smooth illumination field multiplies the scene (linear gradient plus
   vignetting);
3. Gaussian blur (the optics' point spread function, ``blur`` px sd);
4. averaging of the fine cells into camera pixels (pixel area integration);
5. Gaussian noise (sd ``noise`` times the background-capsule contrast) and
   quantisation to 8 or 16 bits.

The true outline (the capsule's outer edge, the outer edge of the dark rim)
comes back with the image, in px, for measuring extraction errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .coverage import polygon_coverage
from .polygons import offset_polygon
from .scene import capsule_scene, gaussian_blur

#: appearances: 'dark' silhouette, or bright interior inside a dark 'rim'
APPEARANCES = ("dark", "rim")
#: outline vertex spacing used for rendering, px (chord error <= spacing^2 kappa / 8)
OUTLINE_SPACING = 0.2


@dataclass(frozen=True)
class ImageGeometry:
    """Where the capsule sits in the image; lengths in px.

    Attributes
    ----------
    rest_radius : float
        R0 in px (the capsule's contour is scaled by rest_radius / its input radius).
    width, height : int
        Image size in px.
    axis_x, interface_y : float or None
        Point where the symmetry axis meets the interface (px, may be
        fractional). Default: image centre plus (0.27, 0.41) px, so that nothing
        sits on the pixel grid by accident.
    tilt : float
        Angle of the interface line in radians: positive turns it clockwise on
        screen (the line descends to the right, y down). The capsule turns with it.
    """

    rest_radius: float = 150.0
    width: int = 640
    height: int = 400
    axis_x: float | None = None
    interface_y: float | None = None
    tilt: float = 0.0

    def __post_init__(self):
        _require(self.rest_radius > 0 and math.isfinite(self.rest_radius), "rest_radius", self.rest_radius,
                 "a positive number of px")
        for name in ("width", "height"):
            value = getattr(self, name)
            _require(int(value) == value and value >= 8, name, value, "an integer >= 8")
        _require(math.isfinite(self.tilt) and abs(self.tilt) < 0.5, "tilt", self.tilt, "finite, |tilt| < 0.5 rad")

    @property
    def centre(self) -> tuple:
        """(axis_x, interface_y) with defaults applied, px."""
        x = (self.width - 1) / 2 + 0.27 if self.axis_x is None else float(self.axis_x)
        y = (self.height - 1) / 2 + 0.41 if self.interface_y is None else float(self.interface_y)
        return x, y


@dataclass(frozen=True)
class Appearance:
    """How the scene looks and how it is imaged. Gray levels are fractions of full scale.

    Attributes
    ----------
    kind : {'dark', 'rim'}
        Dark silhouette, or bright interior (``interior_level``) inside a dark
        rim of ``rim_width`` px at ``capsule_level``.
    background_upper, background_lower : float
        Levels of the upper and lower liquid.
    capsule_level : float
        Level of the silhouette (or of the rim).
    interior_level : float
        Level inside the rim ('rim' only).
    rim_width : float
        px, 'rim' only.
    line_width : float
        Width of the dark interface line, px (0: no line).
    line_darkness : float
        Fraction of the background the line absorbs, in [0, 1).
    blur : float
        Gaussian point spread sd, px.
    noise : float
        Noise sd as a fraction of the contrast ``background_upper - capsule_level``.
    illumination : float
        Relative illumination change across the image width (linear gradient, oblique).
    vignetting : float
        Relative illumination loss at the image corners (quadratic in radius).
    specks : int
        Number of dark dust specks (radius 1 to 4 px), kept away from the
        capsule and off the interface line.
    bit_depth : {8, 16}
    seed : int or None
        Seed of the noise and speck placement.
    oversampling : int
        Fine-grid factor of the scene before blur and pixel integration.
    """

    kind: str = "dark"
    background_upper: float = 0.80
    background_lower: float = 0.74
    capsule_level: float = 0.20
    interior_level: float = 0.70
    rim_width: float = 4.0
    line_width: float = 2.0
    line_darkness: float = 0.5
    blur: float = 1.5
    noise: float = 0.02
    illumination: float = 0.0
    vignetting: float = 0.0
    specks: int = 0
    bit_depth: int = 8
    seed: int | None = 0
    oversampling: int = 4

    def __post_init__(self):
        _require(self.kind in APPEARANCES, "kind", self.kind, f"one of {', '.join(APPEARANCES)}")
        for name in ("background_upper", "background_lower", "capsule_level", "interior_level"):
            value = getattr(self, name)
            _require(0.0 <= value <= 1.0, name, value, "in [0, 1]")
        for name in ("rim_width", "line_width", "blur", "noise", "illumination", "vignetting"):
            value = getattr(self, name)
            _require(math.isfinite(value) and value >= 0.0, name, value, "finite and >= 0")
        _require(0.0 <= self.line_darkness < 1.0, "line_darkness", self.line_darkness, "in [0, 1)")
        _require(self.kind == "dark" or self.rim_width > 0, "rim_width", self.rim_width, "> 0 for kind 'rim'")
        _require(self.bit_depth in (8, 16), "bit_depth", self.bit_depth, "8 or 16")
        _require(int(self.specks) == self.specks and self.specks >= 0, "specks", self.specks, "an integer >= 0")
        _require(int(self.oversampling) == self.oversampling and 1 <= self.oversampling <= 16, "oversampling",
                 self.oversampling, "an integer in [1, 16]")


@dataclass(frozen=True)
class RenderedImage:
    """A synthetic image with its ground truth; lengths in px (pixel convention above).

    Attributes
    ----------
    image : ndarray of shape (height, width), uint8 or uint16
    outline_x, outline_y : ndarray of shape (N,)
        The true outline (outer edge of the capsule), a closed polygon
        (last vertex joins the first), counter-clockwise on screen, vertices
        every ~`OUTLINE_SPACING` px.
    axis_x, interface_y : float
        Where the symmetry axis meets the interface line.
    tilt : float
        Interface angle, rad (positive: clockwise on screen).
    rest_radius : float
        R0 in px.
    height_upper, height_lower, contact_radius : float
        True geometry in px (from the solved shape; heights from the far-field interface).
    geometry, appearance : ImageGeometry, Appearance
    success, message : bool, str
    extra : dict
        With a meniscus, ``meniscus_r`` and ``meniscus_z``: the interface drawn, px,
        outwards from the contact line (z up from the far-field line).
    """

    image: np.ndarray
    outline_x: np.ndarray
    outline_y: np.ndarray
    axis_x: float
    interface_y: float
    tilt: float
    rest_radius: float
    height_upper: float
    height_lower: float
    contact_radius: float
    geometry: ImageGeometry
    appearance: Appearance
    success: bool = True
    message: str = "rendered"
    extra: dict = field(default_factory=dict, compare=False)


def render_shape(solution, geometry: ImageGeometry | None = None,
                 appearance: Appearance | None = None) -> RenderedImage:
    """Render a solved shape (a converged `ShapeSolution`) as a side-view image.

    Parameters
    ----------
    solution : ShapeSolution
        Its contour (r, z in the units of its input radius, z = 0 at the
        interface) is scaled to ``geometry.rest_radius`` px; under gravity its
        meniscus is the interface line drawn.
    geometry : ImageGeometry, optional
    appearance : Appearance, optional
        Defaults: ``ImageGeometry()``, ``Appearance()``.

    Returns
    -------
    RenderedImage
    """
    if not getattr(solution, "success", False) or solution.contour is None:
        raise ValueError("`solution` must be a converged ShapeSolution")
    radius = float(solution.parameters.radius)
    contour = solution.contour
    meniscus = getattr(solution, "meniscus", None)
    curve = None if meniscus is None else (meniscus.r / radius, meniscus.z / radius)
    return render_profile(contour.s0 / radius, contour.r / radius, contour.z / radius, geometry, appearance, curve)


def render_profile(s, r, z, geometry: ImageGeometry | None = None,
                   appearance: Appearance | None = None, meniscus=None) -> RenderedImage:
    """Render an axisymmetric profile given in units of R0.

    Parameters
    ----------
    s : ndarray of shape (N,)
        Curve parameter, non-decreasing (arc length or rest arc length); a
        repeated value marks a kink (the contact line of kinked models).
    r, z : ndarray of shape (N,)
        Half profile, r >= 0, from the lower apex (r = 0) to the upper apex,
        z = 0 at the interface, z up, in units of R0.
    geometry, appearance : see `ImageGeometry`, `Appearance`
    meniscus : tuple of ndarray (r, z), optional
        The interface outside the capsule, outwards from the contact line, units
        of R0, z = 0 the far-field interface (the line through the geometry's
        centre). It is drawn on both sides, level across the capsule and at 0
        beyond its last point. Default: the straight line z = 0.

    Returns
    -------
    RenderedImage
    """
    geometry = ImageGeometry() if geometry is None else geometry
    appearance = Appearance() if appearance is None else appearance
    s, r, z = (np.asarray(a, dtype=float) for a in (s, r, z))
    if not (s.ndim == 1 and s.shape == r.shape == z.shape and s.size >= 4):
        raise ValueError("`s`, `r` and `z` must be 1-D arrays of one length >= 4")
    if np.any(np.diff(s) < 0) or np.any(r < -1e-12):
        raise ValueError("`s` must be non-decreasing and `r` >= 0")
    r_dense, z_dense = densify_profile(s, r, z, OUTLINE_SPACING / geometry.rest_radius)
    outline_x, outline_y = profile_to_image(r_dense, z_dense, geometry)
    curve = None if meniscus is None else _interface_curve(*meniscus, geometry)
    image = _form_image(outline_x, outline_y, geometry, appearance, curve)
    axis_x, interface_y = geometry.centre
    if meniscus is not None:
        contact = float(meniscus[0][0])
    else:
        contact = float(np.interp(0.0, z_dense, r_dense)) if np.all(np.diff(z_dense) >= 0) else float(r.max())
    extra = {} if meniscus is None else {"meniscus_r": np.asarray(meniscus[0], float) * geometry.rest_radius,
                                         "meniscus_z": np.asarray(meniscus[1], float) * geometry.rest_radius}
    return RenderedImage(image=image, outline_x=outline_x, outline_y=outline_y, axis_x=axis_x,
                         interface_y=interface_y, tilt=geometry.tilt, rest_radius=geometry.rest_radius,
                         height_upper=float(z.max()) * geometry.rest_radius,
                         height_lower=float(-z.min()) * geometry.rest_radius,
                         contact_radius=contact * geometry.rest_radius, geometry=geometry, appearance=appearance,
                         extra=extra)


def densify_profile(s, r, z, spacing):
    """Resample a half profile by cubic splines to at most ``spacing`` between points.

    Pieces between repeated values of ``s`` (kinks) are splined separately, so
    kinks stay sharp. Returns ``(r, z)`` from lower to upper apex, same units.
    """
    from scipy.interpolate import CubicSpline

    breaks = np.flatnonzero(np.diff(s) <= 0) + 1
    pieces_r, pieces_z = [], []
    for index in np.split(np.arange(s.size), breaks):
        if index.size < 2:
            continue
        ss = s[index]
        length = float(np.sum(np.hypot(np.diff(r[index]), np.diff(z[index]))))
        count = max(int(math.ceil(length / spacing)) + 1, 2)
        fine = np.linspace(ss[0], ss[-1], 4 * count)
        spline_r, spline_z = CubicSpline(ss, r[index]), CubicSpline(ss, z[index])
        # even spacing in arc length, not in the parameter
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(spline_r(fine)), np.diff(spline_z(fine))))])
        even = np.interp(np.linspace(0.0, arc[-1], count), arc, fine)
        pieces_r.append(spline_r(even))
        pieces_z.append(spline_z(even))
    r_dense, z_dense = np.concatenate(pieces_r), np.concatenate(pieces_z)
    return np.maximum(r_dense, 0.0), z_dense


def profile_to_image(r, z, geometry: ImageGeometry):
    """Closed outline in image px from a half profile in units of R0.

    The right half (image x grows with r) runs from the lower apex up, the
    left half (mirror image) back down; the result is counter-clockwise on
    screen. Consecutive duplicate vertices are dropped.
    """
    u = np.concatenate([r, -r[::-1]])
    v = np.concatenate([z, z[::-1]])
    scale = geometry.rest_radius
    x0, y0 = geometry.centre
    cos_t, sin_t = math.cos(geometry.tilt), math.sin(geometry.tilt)
    # along the interface: (cos, sin); up (normal): (sin, -cos) in x-right, y-down coordinates
    x = x0 + scale * (u * cos_t + v * sin_t)
    y = y0 + scale * (u * sin_t - v * cos_t)
    keep = np.concatenate([[True], np.hypot(np.diff(x), np.diff(y)) > 1e-9])
    x, y = x[keep], y[keep]
    if math.hypot(x[-1] - x[0], y[-1] - y[0]) <= 1e-9:
        x, y = x[:-1], y[:-1]
    return x, y






def _interface_curve(r, z, geometry):
    """The meniscus on both sides as the interface's (along, height) vertices, px, out to the image's reach."""
    r, z = np.asarray(r, float), np.asarray(z, float)
    if not (r.ndim == 1 and r.shape == z.shape and r.size >= 2 and r[0] > 0 and np.all(np.diff(r) > 0)):
        raise ValueError("`meniscus` must be two 1-D arrays (r, z) of one length >= 2, r > 0 increasing")
    reach = max(2.0 * (geometry.width + geometry.height), r[-1] * geometry.rest_radius + 1.0)
    along = np.concatenate([[-reach], -r[::-1], r, [reach]]) * np.concatenate([[1.0], np.full(2 * r.size,
                                                                                          geometry.rest_radius), [1.0]])
    height = np.concatenate([[0.0], z[::-1], z, [0.0]]) * geometry.rest_radius
    return along, height


def _form_image(outline_x, outline_y, geometry: ImageGeometry, appearance: Appearance, curve=None) -> np.ndarray:
    """Steps 1-5 of the module docstring."""
    factor = int(appearance.oversampling)
    fine_shape = (geometry.height * factor, geometry.width * factor)

    def fine(x, y):
        # px -> fine-grid coordinates (fine cell centres at integers as well)
        return (np.asarray(x) + 0.5) * factor - 0.5, (np.asarray(y) + 0.5) * factor - 0.5

    rng = np.random.default_rng(appearance.seed)
    scene = _liquids_and_line(geometry, appearance, fine, fine_shape, curve)
    scene = _add_specks(scene, outline_x, outline_y, geometry, appearance, rng, fine, fine_shape)
    scene = _add_capsule(scene, outline_x, outline_y, appearance, fine, fine_shape)
    scene *= _illumination(geometry, appearance, fine_shape, factor)
    blurred = gaussian_blur(scene, appearance.blur * factor)
    pixels = blurred.reshape(geometry.height, factor, geometry.width, factor).mean(axis=(1, 3))
    contrast = appearance.background_upper - appearance.capsule_level
    pixels = pixels + rng.normal(0.0, appearance.noise * abs(contrast), pixels.shape)
    full_scale = 255 if appearance.bit_depth == 8 else 65535
    dtype = np.uint8 if appearance.bit_depth == 8 else np.uint16
    return np.clip(np.rint(pixels * full_scale), 0, full_scale).astype(dtype)


def _interface_band(geometry, offset_low, offset_high, fine, fine_shape):
    """Coverage of the strip between offsets (px, along the downward normal) from the interface line."""
    x0, y0 = geometry.centre
    cos_t, sin_t = math.cos(geometry.tilt), math.sin(geometry.tilt)
    reach = 2.0 * (geometry.width + geometry.height)
    along = np.array([-reach, reach, reach, -reach])
    across = np.array([offset_low, offset_low, offset_high, offset_high])
    # downward normal of the line: (-sin, cos)
    x = x0 + along * cos_t - across * sin_t
    y = y0 + along * sin_t + across * cos_t
    return polygon_coverage(*fine(x, y), fine_shape)


def _curved_band(geometry, curve, offset_low, offset_high, fine, fine_shape):
    """Coverage of the strip between offsets (px, along the local downward normal) from a curved interface.

    ``curve`` is (along, height) px from `_interface_curve`; an offset of None is
    the far side below (the lower liquid's region).
    """
    along, height = curve
    tangent_x, tangent_y = np.gradient(along), np.gradient(height)
    norm = np.hypot(tangent_x, tangent_y)
    # downward normal in (along, across-down) coordinates: across = -height
    normal_along, normal_down = tangent_y / norm, tangent_x / norm

    def edge(offset):
        return along + offset * normal_along, -height + offset * normal_down

    far = 4.0 * (geometry.width + geometry.height)
    upper_along, upper_across = edge(offset_low)
    if offset_high is None:
        lower_along, lower_across = along[[0, -1]], np.array([far, far])
    else:
        lower_along, lower_across = edge(offset_high)
    u = np.concatenate([upper_along, lower_along[::-1]])
    v = np.concatenate([upper_across, lower_across[::-1]])
    x0, y0 = geometry.centre
    cos_t, sin_t = math.cos(geometry.tilt), math.sin(geometry.tilt)
    return polygon_coverage(*fine(x0 + u * cos_t - v * sin_t, y0 + u * sin_t + v * cos_t), fine_shape)


def _strip(geometry, curve, offset_low, offset_high, fine, fine_shape):
    """Coverage of the strip between two offsets from the interface (``offset_high`` None: all below it)."""
    if curve is None:
        far = 4.0 * (geometry.width + geometry.height)
        return _interface_band(geometry, offset_low, far if offset_high is None else offset_high, fine, fine_shape)
    return _curved_band(geometry, curve, offset_low, offset_high, fine, fine_shape)


def _liquids_and_line(geometry, appearance, fine, fine_shape, curve=None):
    lower = _strip(geometry, curve, 0.0, None, fine, fine_shape)
    scene = appearance.background_upper + (appearance.background_lower - appearance.background_upper) * lower
    if appearance.line_width > 0 and appearance.line_darkness > 0:
        half = appearance.line_width / 2
        scene *= 1.0 - appearance.line_darkness * _strip(geometry, curve, -half, half, fine, fine_shape)
    return scene.astype(np.float32)


def _add_specks(scene, outline_x, outline_y, geometry, appearance, rng, fine, fine_shape):
    """Dark disks away from the capsule (>= 10 px) and from the interface line (>= 6 px)."""
    placed, attempts = 0, 0
    x0, y0 = geometry.centre
    cos_t, sin_t = math.cos(geometry.tilt), math.sin(geometry.tilt)
    while placed < appearance.specks and attempts < 1000 * (appearance.specks + 1):
        attempts += 1
        radius = rng.uniform(1.0, 4.0)
        x = rng.uniform(radius + 3, geometry.width - radius - 4)
        y = rng.uniform(radius + 3, geometry.height - radius - 4)
        off_line = abs(-(x - x0) * sin_t + (y - y0) * cos_t)
        if off_line < radius + appearance.line_width + 6:
            continue
        if np.min(np.hypot(outline_x - x, outline_y - y)) < radius + 10 or _inside(outline_x, outline_y, x, y):
            continue
        angle = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
        fx, fy = fine(x + radius * np.cos(angle), y + radius * np.sin(angle))
        # rasterise in a window around the speck only
        left, top = int(fx.min()) - 2, int(fy.min()) - 2
        window = (int(fy.max()) + 3 - top, int(fx.max()) + 3 - left)
        coverage = polygon_coverage(fx - left, fy - top, window).astype(np.float32)
        patch = scene[top:top + window[0], left:left + window[1]]
        patch[...] = patch * (1 - coverage) + appearance.capsule_level * coverage
        placed += 1
    return scene


def _inside(outline_x, outline_y, x, y) -> bool:
    from matplotlib.path import Path
    return bool(Path(np.column_stack([outline_x, outline_y])).contains_point((x, y)))


def _add_capsule(scene, outline_x, outline_y, appearance, fine, fine_shape):
    outer = polygon_coverage(*fine(outline_x, outline_y), fine_shape).astype(np.float32)
    if appearance.kind == "dark":
        return capsule_scene(scene, outer, appearance.capsule_level)
    inner_x, inner_y = offset_polygon(outline_x, outline_y, -appearance.rim_width)
    inner = polygon_coverage(*fine(inner_x, inner_y), fine_shape).astype(np.float32)
    return capsule_scene(scene, outer, appearance.capsule_level, inner, appearance.interior_level)




def _illumination(geometry, appearance, fine_shape, factor):
    if appearance.illumination == 0 and appearance.vignetting == 0:
        return np.float32(1.0)
    rows, columns = fine_shape
    y = ((np.arange(rows) + 0.5) / factor - 0.5)[:, None]
    x = ((np.arange(columns) + 0.5) / factor - 0.5)[None, :]
    xc, yc = (geometry.width - 1) / 2, (geometry.height - 1) / 2
    gradient = appearance.illumination * ((x - xc) * 0.8 + (y - yc) * 0.6) / geometry.width
    radius2 = ((x - xc) ** 2 + (y - yc) ** 2) / (xc**2 + yc**2)
    return ((1.0 + gradient) * (1.0 - appearance.vignetting * radius2)).astype(np.float32)




def _require(condition, name, value, what):
    if not condition:
        raise ValueError(f"`{name}` must be {what}, got {value!r}")


def write_image(path, image) -> None:
    """Write an 8- or 16-bit gray image atomically; format from the suffix (.png, .tif/.tiff)."""
    import os
    import cv2
    from capsule_elastometry.io.atomic import write_atomically

    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in (".png", ".tif", ".tiff"):
        raise ValueError(f"`path` must end in .png, .tif or .tiff, got {os.fspath(path)!r}")
    ok, encoded = cv2.imencode(suffix, image)
    if not ok:
        raise OSError(f"cannot encode the image as {suffix}")

    def write(temporary):
        with open(temporary, "wb") as file:
            file.write(encoded.tobytes())

    write_atomically(path, write)
