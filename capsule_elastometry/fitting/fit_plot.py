"""Fit-quality figure: the fitted model outline against the extracted outline, with residuals.

PIXEL CONVENTION: x right (column), y down (row), as in
`capsule_elastometry.contour.loading`. The figure has a large panel with the
image (if any), both outlines and magnified residual whiskers, one true-scale
zoom panel per rim (contact) point, and the residuals against the outline index
with their RMS.
"""

from __future__ import annotations

import math

import numpy as np

from capsule_elastometry.io.atomic import write_atomically

#: largest |residual| is drawn as this fraction of the capsule size
WHISKER_FRACTION = 0.05
#: about this many whiskers are drawn around the outline
WHISKER_COUNT = 60
#: smallest zoom window half-size, px
MIN_ZOOM_HALF_SIZE = 12.0
#: zoom window half-size as a fraction of the rest radius
ZOOM_FRACTION = 0.1
#: at most this many zoom panels (one per rim point)
MAX_RIM_POINTS = 2


def plot_fit(path, outline_x, outline_y, model_x, model_y, residuals, *, image=None, rim_points=(),
             interface=None, title="", rest_radius_px=None) -> None:
    """Write a PNG showing how well a fitted model outline matches the extracted outline.

    Parameters
    ----------
    path : str or path-like
        Output PNG, written atomically (an existing file is untouched if anything fails).
    outline_x, outline_y : array_like of shape (N,)
        Extracted subpixel outline points, px, closed (the last point joins the first).
    model_x, model_y : array_like of shape (M,)
        Fitted model outline, px, closed polyline.
    residuals : array_like of shape (N,)
        Signed orthogonal distance of each outline point from the model, px, positive outside.
    image : str, path-like, ndarray or None, optional
        The image (a file or a 2-D gray array, see `load_image`); None for contour-file
        input: the outlines are drawn alone, equal aspect, y axis pointing down.
    rim_points : sequence of (x, y), optional
        Contact points (rims) in px, at most two; each gets a true-scale zoom panel.
    interface : tuple of 3 float or None, optional
        ``(axis_x, interface_y, tilt_rad)``: the interface line through
        ``(axis_x, interface_y)`` with slope ``tan(tilt)`` (drawn cyan) and the
        symmetry axis perpendicular to it through that point (dashed yellow).
    title : str, optional
        Figure title.
    rest_radius_px : float or None, optional
        Rest radius, px; the zoom half-size is ``max(12, 0.1 * rest_radius_px)``.
        None uses half the outline's x extent instead.

    Raises
    ------
    ValueError
        Empty, non-finite or mismatched arrays, more than two rim points, a
        malformed ``interface`` or a non-positive ``rest_radius_px``; an unusable
        image (`ImageError`). Everything is checked before any file is written.

    Notes
    -----
    Whiskers start at every k-th outline point and run along the outward normal
    by ``residual * factor`` (outward for a positive residual); the factor makes
    the largest |residual| about 5% of the capsule size and is stated in the legend.
    """
    outline = _points(outline_x, outline_y, "outline")
    model = _points(model_x, model_y, "model")
    residuals = _residuals(residuals, len(outline))
    rims = _rim_points(rim_points)
    interface = _interface(interface)
    half_size = _zoom_half_size(outline, rest_radius_px)
    gray = _gray(image)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure = plt.figure(figsize=(12, 8))
    try:
        main_axis, zoom_axes, residual_axis = _layout(figure)
        _draw_main(main_axis, gray, outline, model, residuals, interface)
        _draw_zooms(zoom_axes, gray, outline, model, rims, interface, half_size)
        _draw_residuals(residual_axis, residuals)
        if title:
            figure.suptitle(title)
        figure.tight_layout()
        write_atomically(path, lambda temporary: figure.savefig(temporary, format="png", dpi=110))
    finally:
        plt.close(figure)


def _points(x, y, name):
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim != 1 or y.ndim != 1:
        raise ValueError(f"the {name} coordinates must be 1-D arrays, got shapes {x.shape} and {y.shape}")
    if len(x) != len(y):
        raise ValueError(f"the {name} x and y must have the same length, got {len(x)} and {len(y)}")
    if len(x) < 2:
        raise ValueError(f"the {name} needs at least 2 points, got {len(x)}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError(f"the {name} coordinates must all be finite")
    return np.column_stack((x, y))


def _residuals(residuals, count):
    residuals = np.asarray(residuals, dtype=np.float64)
    if residuals.shape != (count,):
        raise ValueError(f"`residuals` must have shape ({count},) like the outline, got {residuals.shape}")
    if not np.all(np.isfinite(residuals)):
        raise ValueError("`residuals` must all be finite")
    return residuals


def _rim_points(rim_points):
    rims = np.asarray(rim_points, dtype=np.float64)
    if rims.size == 0:
        return np.empty((0, 2))
    if rims.ndim != 2 or rims.shape[1] != 2:
        raise ValueError(f"`rim_points` must be a sequence of (x, y) pairs, got shape {rims.shape}")
    if len(rims) > MAX_RIM_POINTS:
        raise ValueError(f"at most {MAX_RIM_POINTS} rim points get a zoom panel, got {len(rims)}")
    if not np.all(np.isfinite(rims)):
        raise ValueError("`rim_points` must all be finite")
    return rims


def _interface(interface):
    if interface is None:
        return None
    try:
        axis_x, interface_y, tilt = (float(value) for value in interface)
    except (TypeError, ValueError):
        raise ValueError(f"`interface` must be (axis_x, interface_y, tilt_rad), got {interface!r}") from None
    if not all(math.isfinite(value) for value in (axis_x, interface_y, tilt)):
        raise ValueError(f"`interface` must be finite, got {interface!r}")
    return axis_x, interface_y, tilt


def _zoom_half_size(outline, rest_radius_px):
    if rest_radius_px is None:
        radius = 0.5 * float(np.ptp(outline[:, 0]))
    else:
        radius = float(rest_radius_px)
        if not (math.isfinite(radius) and radius > 0.0):
            raise ValueError(f"`rest_radius_px` must be positive and finite, got {rest_radius_px!r}")
    return max(MIN_ZOOM_HALF_SIZE, ZOOM_FRACTION * radius)


def _gray(image):
    if image is None:
        return None
    from capsule_elastometry.contour.loading import load_image

    gray, _ = load_image(image)
    return gray


def _layout(figure):
    grid = figure.add_gridspec(3, 3, height_ratios=(1.0, 1.0, 0.8))
    main_axis = figure.add_subplot(grid[0:2, 0:2])
    zoom_axes = [figure.add_subplot(grid[row, 2]) for row in range(MAX_RIM_POINTS)]
    residual_axis = figure.add_subplot(grid[2, :])
    return main_axis, zoom_axes, residual_axis


def _closed(points):
    return np.vstack((points, points[:1]))


def _draw_outlines(axis, gray, outline, model, marker_size):
    if gray is not None:
        axis.imshow(gray, cmap="gray", interpolation="nearest")
    closed_outline = _closed(outline)
    closed_model = _closed(model)
    axis.plot(closed_outline[:, 0], closed_outline[:, 1], "r.-", lw=0.5, ms=marker_size, label="extracted outline")
    axis.plot(closed_model[:, 0], closed_model[:, 1], "b-", lw=1.0, label="model outline")


def _draw_main(axis, gray, outline, model, residuals, interface):
    _draw_outlines(axis, gray, outline, model, marker_size=1.0)
    _draw_whiskers(axis, outline, residuals)
    limits = _main_limits(gray, outline, model)
    if interface is not None:
        _draw_interface(axis, interface, limits, with_axis=True)
    _set_limits(axis, limits)
    axis.legend(loc="lower right", fontsize=8)


def _draw_whiskers(axis, outline, residuals):
    size = float(max(np.ptp(outline[:, 0]), np.ptp(outline[:, 1])))
    largest = float(np.max(np.abs(residuals)))
    if largest == 0.0 or size == 0.0:
        return
    factor = float(f"{WHISKER_FRACTION * size / largest:.2g}")
    step = max(1, len(outline) // WHISKER_COUNT)
    chosen = slice(None, None, step)
    starts = outline[chosen]
    ends = starts + (factor * residuals[chosen])[:, None] * _outward_normals(outline)[chosen]
    gaps = np.full(len(starts), np.nan)
    x = np.column_stack((starts[:, 0], ends[:, 0], gaps)).ravel()
    y = np.column_stack((starts[:, 1], ends[:, 1], gaps)).ravel()
    axis.plot(x, y, "-", color="orange", lw=1.0, label=f"residuals x {factor:g}")


def _outward_normals(points):
    """Unit normals of a closed polyline, pointing away from its centroid on average.

    Parameters
    ----------
    points : ndarray of shape (N, 2)
        The closed polyline (x, y), px.

    Returns
    -------
    ndarray of shape (N, 2)
        Unit normals from central differences; zero where the tangent vanishes.
    """
    tangents = np.roll(points, -1, axis=0) - np.roll(points, 1, axis=0)
    normals = np.column_stack((tangents[:, 1], -tangents[:, 0]))
    lengths = np.hypot(normals[:, 0], normals[:, 1])[:, None]
    normals = np.divide(normals, lengths, out=np.zeros_like(normals), where=lengths > 0.0)
    if np.sum(normals * (points - points.mean(axis=0))) < 0.0:
        normals = -normals
    return normals


def _main_limits(gray, outline, model):
    if gray is not None:
        rows, columns = gray.shape
        return (-0.5, columns - 0.5), (-0.5, rows - 0.5)
    both = np.vstack((outline, model))
    low, high = both.min(axis=0), both.max(axis=0)
    margin = 0.1 * float(np.max(high - low)) + 1.0
    return (low[0] - margin, high[0] + margin), (low[1] - margin, high[1] + margin)


def _set_limits(axis, limits):
    (x_low, x_high), (y_low, y_high) = limits
    axis.set_xlim(x_low, x_high)
    axis.set_ylim(y_high, y_low)
    axis.set_aspect("equal")


def _draw_interface(axis, interface, limits, with_axis):
    axis_x, interface_y, tilt = interface
    (x_low, x_high), (y_low, y_high) = limits
    reach = math.hypot(x_high - x_low, y_high - y_low) + abs(axis_x - x_low) + abs(interface_y - y_low)
    ends = np.array([-reach, reach])
    axis.plot(axis_x + ends * math.cos(tilt), interface_y + ends * math.sin(tilt), "c-", lw=0.6,
              label="interface line")
    if with_axis:
        # the axis is perpendicular to the interface line: direction up is (sin, -cos)
        axis.plot(axis_x + ends * math.sin(tilt), interface_y - ends * math.cos(tilt), "y--", lw=0.6,
                  label="symmetry axis")


def _draw_zooms(zoom_axes, gray, outline, model, rims, interface, half_size):
    for index, axis in enumerate(zoom_axes):
        if index >= len(rims):
            axis.set_axis_off()
            continue
        x, y = rims[index]
        limits = (x - half_size, x + half_size), (y - half_size, y + half_size)
        _draw_outlines(axis, gray, outline, model, marker_size=3.0)
        if interface is not None:
            _draw_interface(axis, interface, limits, with_axis=False)
        axis.plot([x], [y], "g+", ms=10, mew=1.5, label="rim point")
        _set_limits(axis, limits)
        axis.set_title(f"rim {index + 1} at ({x:.1f}, {y:.1f}) px, true scale", fontsize=9)
        axis.tick_params(labelsize=7)


def _draw_residuals(axis, residuals):
    rms = float(np.sqrt(np.mean(residuals ** 2)))
    index = np.arange(len(residuals))
    axis.axhspan(-rms, rms, color="tab:blue", alpha=0.15, label=f"+/- RMS = {rms:.3g} px")
    axis.axhline(0.0, color="k", lw=0.6)
    axis.plot(index, residuals, "r.-", lw=0.5, ms=2.0, label="residual")
    axis.set_xlim(-0.5, len(residuals) - 0.5)
    axis.set_xlabel("outline point index")
    axis.set_ylabel("residual (px, + outside)")
    axis.set_title(f"RMS {rms:.3g} px, max |residual| {np.max(np.abs(residuals)):.3g} px", fontsize=9)
    axis.legend(loc="upper right", fontsize=8)
