"""Overlay figure: detected outline, interface line, traced meniscus and symmetry axis drawn on the image."""

from __future__ import annotations

import math

import numpy as np

from capsule_elastometry.io.atomic import write_figure


def plot_overlay(result, image, path) -> None:
    """Write a PNG of the image with the outline (red), interface line (cyan) and axis (yellow).

    Where the line curves near the capsule, the traced meniscus is drawn too
    (magenta dots) with its contact points (magenta crosses).

    Parameters
    ----------
    result : ContourResult
        A successful extraction (for a contour file, the profile r(z) is drawn instead).
    image : str, path-like or ndarray
        The image the result came from (ignored for contour files).
    path : str or path-like
        Output PNG, written atomically.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(8, 6))
    if result.source == "image":
        _draw_image(axis, result, image)
    else:
        _draw_profile(axis, result)
    figure.tight_layout()
    write_figure(figure, path, dpi=120)


def _draw_image(axis, result, image):
    from .loading import load_image

    gray, _ = load_image(image)
    axis.imshow(gray, cmap="gray", interpolation="nearest")
    x = np.append(result.outline_x, result.outline_x[0])
    y = np.append(result.outline_y, result.outline_y[0])
    axis.plot(x, y, "r-", lw=0.8, label="outline")
    columns = np.array([0.0, gray.shape[1] - 1.0])
    axis.plot(columns, result.interface.y_at(columns), "c-", lw=0.6, label="interface line")
    if result.meniscus is not None:
        _draw_meniscus(axis, result)
    height = max(result.profile.height_upper, result.profile.height_lower) * 1.2
    tilt = result.interface_tilt
    # the axis is perpendicular to the interface line: direction up is (sin, -cos)
    ends = np.array([-height, height])
    axis.plot(result.axis_x + ends * math.sin(tilt), result.interface_y - ends * math.cos(tilt), "y--", lw=0.6,
              label="symmetry axis")
    axis.set_xlim(-0.5, gray.shape[1] - 0.5)
    axis.set_ylim(gray.shape[0] - 0.5, -0.5)
    axis.legend(loc="lower right", fontsize=8)
    axis.set_title(f"R0 = {result.profile.rest_radius:.2f} px, asymmetry {result.profile.asymmetry:.2g} px")


def _draw_meniscus(axis, result):
    (x, y), (contact_x, contact_y) = result.meniscus.image_points(result.profile.axis_u, result.interface)
    axis.plot(x, y, "m.", ms=1.5, label="traced meniscus")
    axis.plot(contact_x, contact_y, "mx", ms=6, label="contact points")


def _draw_profile(axis, result):
    profile = result.profile
    for side, colour in ((1, "r"), (-1, "b")):
        chosen = profile.side == side
        axis.plot(side * profile.r[chosen], profile.z[chosen], colour + "-", lw=0.8)
    axis.axhline(0.0, color="c", lw=0.6)
    axis.set_aspect("equal")
    axis.set_xlabel("r")
    axis.set_ylabel("z")
    axis.set_title(f"R0 = {profile.rest_radius:.4g}")
