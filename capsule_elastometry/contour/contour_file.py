"""Contours from CSV files instead of images.

Two layouts, told apart by the header line:

- ``x,y``: a closed outline in image px (x right, y down, pixel centres at
  integers). The interface line is read from comment lines
  ``# interface_y_at_x0 = <px>`` (y of the line at x = 0) and
  ``# interface_tilt = <rad>``; without them it is taken through the two
  widest points of the outline, with a warning.
- ``r,z``: a profile with z = 0 at the interface and z up (any length unit,
  reported as px). Negative r is the left half; r >= 0 only is one half, mirrored.
  The result's outline is the profile in image axes (x = r, y = -z).

Lines starting with ``#`` are comments.
"""

from __future__ import annotations

import math
import os

import numpy as np

from . import profile as profile_module
from .interface import InterfaceLine
from .loading import ImageError
from .result import ContourResult


def read_contour_file(path) -> ContourResult:
    """Read a contour CSV file and compute the profile and geometry.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    ContourResult
        ``source`` 'contour file'; ``success`` False if the outline is unusable.

    Raises
    ------
    ImageError
        Missing or unreadable file, no ``x,y`` or ``r,z`` header, non-numeric rows.
    """
    header, comments, data = _read(path)
    if header == ("x", "y"):
        return _from_outline(data[:, 0], data[:, 1], comments)
    return _from_profile(data[:, 0], data[:, 1])


def _read(path):
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ImageError(f"no such file: {path!r}")
    try:
        with open(path, encoding="utf-8") as file:
            lines = file.read().splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise ImageError(f"cannot read {path!r}: {error}") from None
    comments = {}
    rows = []
    header = None
    for number, line in enumerate(lines, 1):
        text = line.strip()
        if not text:
            continue
        if text.startswith("#"):
            key, _, value = text[1:].partition("=")
            comments[key.strip()] = value.strip()
            continue
        fields = [field.strip().lower() for field in text.split(",")]
        if header is None:
            if tuple(fields[:2]) not in (("x", "y"), ("r", "z")):
                raise ImageError(f"{path!r}: the first row must be the header 'x,y' or 'r,z', got {text!r}")
            header = tuple(fields[:2])
            continue
        try:
            rows.append([float(fields[0]), float(fields[1])])
        except (ValueError, IndexError):
            raise ImageError(f"{path!r} line {number}: expected two numbers, got {text!r}") from None
    if header is None or len(rows) < 8:
        raise ImageError(f"{path!r}: needs a header 'x,y' or 'r,z' and at least 8 points")
    data = np.array(rows)
    if not np.all(np.isfinite(data)):
        raise ImageError(f"{path!r} holds non-finite values")
    return header, comments, data


def _from_outline(x, y, comments):
    from .edges import orient

    x, y = orient(x, y)
    warnings = []
    try:
        intercept = float(comments["interface_y_at_x0"])
        slope = math.tan(float(comments.get("interface_tilt", 0.0)))
    except (KeyError, ValueError):
        left, right = int(np.argmin(x)), int(np.argmax(x))
        slope = (y[right] - y[left]) / (x[right] - x[left])
        intercept = y[left] - slope * x[left]
        warnings.append("interface line not given in the file: taken through the two widest points")
    line = InterfaceLine(intercept, slope, 0, math.nan)
    u, z = profile_module.to_interface_frame(x, y, line)
    if not (np.min(z) < 0 < np.max(z)):
        return ContourResult(False, "the outline does not cross the interface line", source="contour file")
    folded = profile_module.fold_outline(u, z)
    axis_x, interface_y = profile_module.from_interface_frame(folded.axis_u, 0.0, line)
    warnings += _geometry_warnings(folded)
    return ContourResult(True, "contour read", tuple(warnings), "contour file", x, y, folded, float(axis_x),
                         float(interface_y), line.tilt, line)


def _from_profile(r, z):
    from .edges import orient

    if not (np.min(z) < 0 < np.max(z)):
        return ContourResult(False, "the profile does not cross z = 0", source="contour file")
    if np.any(r < 0) and np.any(r > 0):
        # both halves: a closed outline in the (u = r, z) plane, counter-clockwise with z up
        u, zz = r, z
        if 0.5 * np.sum(u * np.roll(zz, -1) - np.roll(u, -1) * zz) < 0:
            u, zz = u[::-1], zz[::-1]
        folded = profile_module.fold_outline(u, zz)
    else:
        folded = profile_module.half_profile_geometry(np.abs(r), z)
        # the mirrored half closes the outline (its apex points appear twice, which the fit tolerates)
        u, zz = np.concatenate([np.abs(r), -np.abs(r[::-1])]), np.concatenate([z, z[::-1]])
    # the outline in image axes (x = u, y down = -z), so that a profile file can be fitted like an image
    x, y = orient(u, -zz)
    return ContourResult(True, "contour read", tuple(_geometry_warnings(folded)), "contour file", x, y,
                         profile=folded, axis_x=float(folded.axis_u), interface_y=0.0, interface_tilt=0.0,
                         interface=InterfaceLine(0.0, 0.0, 0, math.nan))


def _geometry_warnings(folded):
    warnings = []
    if not folded.edge_resolved:
        warnings.append(f"rim radius {folded.edge_radius:.2g} px is below {profile_module.UNRESOLVED_EDGE_RADIUS:g}"
                        " px: not resolved (the curvature is a lower bound, E_B an upper bound)")
    limit = max(profile_module.ASYMMETRY_PX, profile_module.ASYMMETRY_FRACTION * folded.rest_radius)
    if math.isfinite(folded.asymmetry) and folded.asymmetry > limit:
        warnings.append(f"left and right halves differ by {folded.asymmetry:.2g} px RMS: the capsule looks "
                        "tilted or not axisymmetric")
    return warnings
