"""The extractor's stages in one picture (`capsule-fit --debug-plot`): what it saw, and where it stopped.

Four panels on the image (or region) the extractor read: the interface line it
found; the background it fitted to the liquids; the capsule region; and the
first-pass and final outlines with the contact points (and, where the line curves
into a meniscus, the traced meniscus and where it meets the outline). Below them, the edge
profile estimated from the image (`edge_profile`): the mean profile across the
outline, the model fitted to it (its hypothesis and PSF named) and where it puts
the edge. A stage the extraction did not reach is left blank with a note, so a
failed extraction shows the last stage that worked.
"""

from __future__ import annotations

import textwrap

import numpy as np

from capsule_elastometry.io.atomic import write_figure

#: title of the edge profile's panel
EDGE_PROFILE = "edge profile"
#: labels of the traced meniscus and of its contact points with the outline
TRACED_MENISCUS, MENISCUS_CONTACTS = "traced meniscus", "meniscus meets the outline"


def plot_stages(stages, result, path) -> None:
    """Write a PNG of the extraction's stages (`stages_figure`).

    Parameters
    ----------
    stages : dict
        As filled by `extract_contour` (``stages=``).
    result : ContourResult
        The extraction's outcome; its message titles the figure.
    path : str or path-like
        Output PNG, written atomically.
    """
    write_figure(stages_figure(stages, result), path, dpi=100)


def stages_figure(stages, result):
    """The figure of `plot_stages`: four image panels, then the edge profile's, titled by ``result.message``.

    Returns
    -------
    matplotlib.figure.Figure
        Its axes in order: interface line, background, capsule region, outline, edge profile.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure = plt.figure(figsize=(11, 11))
    grid = figure.add_gridspec(3, 2, height_ratios=(1.0, 1.0, 0.7))
    image = np.asarray(stages["image"], dtype=float)
    panels = ((_interface, "interface line"), (_background, "background of the liquids"),
              (_region, "capsule region"), (_outline, "outline and contact points"))
    for cell, (draw, title) in zip(((0, 0), (0, 1), (1, 0), (1, 1)), panels):
        axis = figure.add_subplot(grid[cell])
        axis.imshow(image, cmap="gray", interpolation="nearest")
        reached = draw(axis, image, stages)
        axis.set_title(title if reached else f"{title}: not reached", fontsize=9)
        axis.set_xlim(-0.5, image.shape[1] - 0.5)
        axis.set_ylim(image.shape[0] - 0.5, -0.5)
        axis.set_xticks([])
        axis.set_yticks([])
    _edge_profile(figure.add_subplot(grid[2, :]), stages.get("edge_model"))
    figure.suptitle(textwrap.fill(str(result.message), 140), fontsize=9)
    figure.tight_layout()
    return figure


def _edge_profile(axis, model):
    """The mean profile across the outline, the fitted model and its edge; a note if not estimated."""
    estimate = None if model is None else model.profile
    if estimate is None:
        axis.set_title(f"{EDGE_PROFILE}: not reached", fontsize=9)
        axis.set_axis_off()
        return
    axis.plot(estimate.offsets, estimate.measured, "k.", ms=2.5,
              label="measured: mean across the outline, away from the interface line")
    fine = np.linspace(estimate.offsets[0], estimate.offsets[-1], 4 * estimate.offsets.size)
    axis.plot(fine, estimate.image(fine), "r-", lw=1.0,
              label=f"fitted: {estimate.psf} PSF of {estimate.psf_size:.2g} px")
    axis.axvline(estimate.step, color="m", ls="--", lw=0.8, label=f"edge (the outline): {estimate.step:+.2f} px")
    axis.set_xlabel("offset along the outward normal from the first-pass outline, px")
    axis.set_ylabel("image / background")
    axis.legend(loc="lower right", fontsize=7)
    axis.set_title(f"{EDGE_PROFILE}: {estimate.hypothesis}", fontsize=9)


def _interface(axis, image, stages):
    line = stages.get("line")
    if line is None:
        return False
    columns = np.array([0.0, image.shape[1] - 1.0])
    axis.plot(columns, line.y_at(columns), "c-", lw=0.8)
    axis.text(2, 2, f"{line.kind} line, tilt {np.degrees(line.tilt):+.2f} deg", color="c", fontsize=8, va="top")
    return True


def _background(axis, image, stages):
    normalized = stages.get("normalized")
    if normalized is None:
        return False
    axis.imshow(normalized, cmap="gray", interpolation="nearest", vmin=0.0, vmax=1.2)
    axis.text(2, 2, "image / fitted background", color="y", fontsize=8, va="top")
    return True


def _region(axis, image, stages):
    mask = stages.get("mask")
    if mask is None:
        return False
    axis.contour(mask.astype(float), levels=[0.5], colors="y", linewidths=0.8)
    return True


def _outline(axis, image, stages):
    if "first_pass" not in stages:
        return False
    x, y = stages["first_pass"]
    axis.plot(x, y, "y-", lw=0.6, label="first pass")
    if "outline" in stages:
        x, y = stages["outline"]
        axis.plot(np.append(x, x[0]), np.append(y, y[0]), "r-", lw=0.8, label="outline")
        line = stages["line"]
        near = np.abs(line.offset(x, y)) < 1.0
        axis.plot(x[near], y[near], "m.", ms=3, label="at the interface")
    if "meniscus" in stages:
        (x, y), (contact_x, contact_y) = stages["meniscus"]
        axis.plot(x, y, "c.", ms=2, label=TRACED_MENISCUS)
        axis.plot(contact_x, contact_y, "cx", ms=7, label=MENISCUS_CONTACTS)
    axis.legend(loc="lower right", fontsize=7)
    return True
