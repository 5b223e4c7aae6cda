"""The extractor's stages in one picture (`capsule-fit --debug-plot`): what it saw, and where it stopped.

Four panels on the image (or region) the extractor read: the interface line it
found; the background it fitted to the liquids; the capsule region; and the
first-pass and final outlines with the contact points. A stage the extraction
did not reach is left blank with a note, so a failed extraction shows the last
stage that worked.
"""

from __future__ import annotations

import textwrap

import numpy as np

from capsule_elastometry.io.atomic import write_figure


def plot_stages(stages, result, path) -> None:
    """Write a PNG of the extraction's stages.

    Parameters
    ----------
    stages : dict
        As filled by `extract_contour` (``stages=``).
    result : ContourResult
        The extraction's outcome; its message titles the figure.
    path : str or path-like
        Output PNG, written atomically.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, 2, figsize=(11, 8))
    image = np.asarray(stages["image"], dtype=float)
    panels = ((_interface, "interface line"), (_background, "background of the liquids"),
              (_region, "capsule region"), (_outline, "outline and contact points"))
    for axis, (draw, title) in zip(axes.ravel(), panels):
        axis.imshow(image, cmap="gray", interpolation="nearest")
        reached = draw(axis, image, stages)
        axis.set_title(title if reached else f"{title}: not reached", fontsize=9)
        axis.set_xlim(-0.5, image.shape[1] - 0.5)
        axis.set_ylim(image.shape[0] - 0.5, -0.5)
        axis.set_xticks([])
        axis.set_yticks([])
    figure.suptitle(textwrap.fill(str(result.message), 140), fontsize=9)
    figure.tight_layout()
    write_figure(figure, path, dpi=100)


def _interface(axis, image, stages):
    line = stages.get("line")
    if line is None:
        return False
    columns = np.array([0.0, image.shape[1] - 1.0])
    axis.plot(columns, line.y_at(columns), "c-", lw=0.8)
    axis.text(2, 2, f"{line.kind} line, tilt {np.degrees(line.tilt):+.2f} deg", color="c", fontsize=8, va="top")
    return True


def _background(axis, image, stages):
    field = stages.get("background")
    if field is None:
        return False
    axis.imshow(image / field, cmap="gray", interpolation="nearest", vmin=0.0, vmax=1.2)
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
    axis.legend(loc="lower right", fontsize=7)
    return True
