"""Figures of solved shapes.

Matplotlib is imported inside the functions (Agg backend, no display needed)
so that importing the package and command-line help stay fast.
"""

from __future__ import annotations

import os
from typing import Iterable

from capsule_elastometry.io.atomic import write_figure

from .records import unit_name
from capsule_elastometry.shape.solution import ShapeSolution

#: formats `plot_profiles` writes, chosen by the file suffix
FORMATS = ("png", "pdf", "svg")
#: half-width of the rim zoom in units of the edge radius 1/kappa_s(l), within the bounds below (units of R0)
RIM_ZOOM_EDGE_RADII = 4.0
RIM_ZOOM_BOUNDS = (0.02, 0.3)
#: a meniscus is drawn out to this many rest radii beyond the widest contact line
MENISCUS_REACH = 1.5


def plot_profiles(solutions: Iterable[ShapeSolution], path, format: str | None = None) -> None:
    """Draw the r-z cross-sections of solved shapes and write the figure atomically.

    Both halves (r and -r) of each converged contour are drawn in one colour,
    labelled by sigma, with the interface line z = 0, at equal aspect. Under
    gravity the meniscus is drawn too (dotted, out to MENISCUS_REACH rest radii
    beyond the contact line) and z = 0 is the far-field interface. Shells get a
    second panel zooming on the rim (the contact line at r = r(l), z = z(l)).
    Failed solutions are listed in the title instead of drawn.

    Parameters
    ----------
    solutions : iterable of ShapeSolution
        Of one model (a single solution or a sweep).
    path : str or path-like
        Output file.
    format : {'png', 'pdf', 'svg'}, optional
        Default: from the suffix of ``path``.
    """
    solutions = list(solutions)
    format = format or os.path.splitext(os.fspath(path))[1].lstrip(".").lower()
    if format not in FORMATS:
        raise ValueError(f"`format` must be one of {', '.join(FORMATS)}, got {format!r}")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    converged = [s for s in solutions if s.success]
    shells = [s for s in converged if s.parameters.model == "shell"]
    figure, axes = plt.subplots(1, 2 if shells else 1, figsize=(11 if shells else 6.5, 5), squeeze=False)
    colours = plt.cm.viridis([i / max(len(converged) - 1, 1) for i in range(len(converged))])
    _draw_profiles(axes[0, 0], converged, colours)
    if shells:
        _draw_rim(axes[0, 1], converged, colours)
    figure.suptitle(_title(solutions))
    figure.tight_layout()
    write_figure(figure, path, dpi=150, format=format)


def _draw_profiles(axis, solutions, colours) -> None:
    length = unit_name((1, 0))
    for solution, colour in zip(solutions, colours):
        contour = solution.contour
        axis.plot(contour.r, contour.z, color=colour, label=f"sigma = {solution.parameters.sigma:.4g}")
        axis.plot(-contour.r, contour.z, color=colour)
        _draw_meniscus(axis, solution, colour)
    gravity = any(solution.meniscus is not None for solution in solutions)
    label = "far-field interface z = 0" if gravity else "interface z = 0"
    axis.axhline(0.0, color="0.4", linestyle="--", linewidth=0.8, label=label)
    axis.axvline(0.0, color="0.8", linewidth=0.5)
    axis.set_aspect("equal", adjustable="datalim")
    axis.set_xlabel(f"r [{length}]")
    axis.set_ylabel(f"z [{length}]")
    if solutions:
        axis.legend(fontsize="small", loc="best")
    else:
        axis.text(0.5, 0.5, "no converged solution", transform=axis.transAxes, ha="center", va="center")


def _draw_meniscus(axis, solution, colour) -> None:
    """Both halves of a solution's meniscus near the capsule (nothing without gravity)."""
    if solution.meniscus is None:
        return
    r, z = solution.meniscus.r, solution.meniscus.z
    near = r <= solution.contact_radius + MENISCUS_REACH * solution.parameters.radius
    for sign in (1.0, -1.0):
        axis.plot(sign * r[near], z[near], color=colour, linestyle=":", linewidth=1.0)


def _contact_height(solution) -> float:
    """z of the contact line: 0, or -h_m under gravity."""
    return 0.0 if solution.meniscus_depth is None else -solution.meniscus_depth


def _draw_rim(axis, solutions, colours) -> None:
    """Zoom on the contact line, wide enough for several edge radii of the sharpest rim."""
    length = unit_name((1, 0))
    radius = solutions[0].parameters.radius
    edge_radii = [1.0 / s.edge_curvature for s in solutions if s.edge_curvature and s.edge_curvature > 0]
    low, high = RIM_ZOOM_BOUNDS
    half_width = min(max(RIM_ZOOM_EDGE_RADII * min(edge_radii, default=high * radius), low * radius), high * radius)
    for solution, colour in zip(solutions, colours):
        axis.plot(solution.contour.r, solution.contour.z, color=colour)
        axis.plot([solution.contact_radius], [_contact_height(solution)], "o", color=colour, markersize=3)
        _draw_meniscus(axis, solution, colour)
    contact_radii = [s.contact_radius for s in solutions]
    axis.axhline(0.0, color="0.4", linestyle="--", linewidth=0.8)
    left, right = min(contact_radii) - half_width, max(contact_radii) + half_width
    half_height = max(half_width, 0.5 * (right - left))  # a sweep's rims side by side, in a square window
    heights = [_contact_height(s) for s in solutions]
    centre = 0.5 * (min(heights) + max(heights))
    half_height = max(half_height, 0.5 * (max(heights) - min(heights)) + half_width)
    axis.set_xlim(left, right)
    axis.set_ylim(centre - half_height, centre + half_height)
    axis.set_aspect("equal", adjustable="box")
    axis.set_xlabel(f"r [{length}]")
    axis.set_ylabel(f"z [{length}]")
    axis.set_title("rim (contact line)", fontsize="medium")


def _title(solutions) -> str:
    if not solutions:
        return "no solutions"
    model = solutions[0].parameters.model
    failed = [f"{s.parameters.sigma:.4g}" for s in solutions if not s.success]
    title = f"capsule profiles, model {model}"
    if failed:
        title += f"\nnot converged (not drawn): sigma = {', '.join(failed)}"
    return title
