"""The result of a contour extraction and its plain record (JSON keys of `capsule-fit --stage contour`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: record keys of lengths (scaled by the pixel size), of inverse lengths, and of angles
LENGTH_KEYS = ("rest_radius", "height_upper", "height_lower", "contact_radius", "edge_radius", "axis_x",
               "interface_y", "asymmetry", "blur", "contact_rounding")
INVERSE_LENGTH_KEYS = ("edge_curvature",)


@dataclass(frozen=True)
class ContourResult:
    """Outline, folded profile and geometry of a capsule from an image or a contour file.

    Lengths are in px with the pixel convention x right, y down, pixel centres
    at integers, in the coordinates of the full image (a region of interest is
    added back). Non-convergence or an unusable image is ``success`` False with
    a message (and NaN / None fields), not an exception.

    Attributes
    ----------
    success : bool
    message : str
    warnings : tuple of str
    source : str
        'image' or 'contour file'.
    outline_x, outline_y : ndarray of shape (N,) or None
        Closed subpixel outline (counter-clockwise on screen), px.
    profile : Profile or None
        Folded r(z) and the geometry (see `capsule_elastometry.contour.profile.Profile`).
    axis_x, interface_y : float
        Image point where the symmetry axis meets the interface line, px.
    interface_tilt : float
        atan of the line's slope dy/dx, rad (positive: clockwise on screen).
    interface : InterfaceLine or None
    appearance : str or None
        'dark' silhouette or 'rim'.
    blur : float
        Fitted Gaussian point-spread sd, px.
    missing_points : int
        Outline points with no edge crossing in the image (filled from neighbours).
    meniscus : MeniscusTrace or None
        Where the interface line curves near the capsule (a meniscus under
        gravity): the traced line and the contact points where the outline meets
        it, in the profile's frame (`capsule_elastometry.contour.meniscus`); None
        for a straight line.
    contact_rounding : float
        Apex radius (px) of the hyperbola that rounds the contact curves' corner at the line
        (`edges.fit_contacts`): 0, a kink, unless the extraction was told the outline's rounding
        (as `capsule-fit` does for a shell, from a first fit: `fitting.contact_rounding`).
    """

    success: bool
    message: str
    warnings: tuple = ()
    source: str = "image"
    outline_x: np.ndarray | None = None
    outline_y: np.ndarray | None = None
    profile: object = None
    axis_x: float = math.nan
    interface_y: float = math.nan
    interface_tilt: float = math.nan
    interface: object = None
    appearance: str | None = None
    blur: float = math.nan
    missing_points: int = 0
    meniscus: object = None
    contact_rounding: float = 0.0
    extra: dict = field(default_factory=dict, compare=False, repr=False)

    def __bool__(self) -> bool:
        return self.success

    def record(self, pixel_size: float | None = None) -> dict:
        """Plain record for JSON: geometry in px, or in m when ``pixel_size`` (m/px) is given.

        Keys: rest_radius, height_upper, height_lower, contact_radius,
        edge_curvature (1/px or 1/m), edge_radius, edge_resolved,
        interface_tilt (rad), axis_x, interface_y, asymmetry, units ('px' or
        'm'), warnings, plus success, message, source, appearance, blur,
        pixel_size, missing_points, contact_rounding (px or m); with a meniscus also meniscus_depth and
        meniscus_contact_radius (from the traced line's contact points).
        """
        if pixel_size is not None and not (math.isfinite(pixel_size) and pixel_size > 0):
            raise ValueError(f"`pixel_size` must be a positive number of m, got {pixel_size!r}")
        scale = 1.0 if pixel_size is None else float(pixel_size)
        p = self.profile
        values = {
            "rest_radius": getattr(p, "rest_radius", math.nan),
            "height_upper": getattr(p, "height_upper", math.nan),
            "height_lower": getattr(p, "height_lower", math.nan),
            "contact_radius": getattr(p, "contact_radius", math.nan),
            "edge_curvature": getattr(p, "edge_curvature", math.nan),
            "edge_radius": getattr(p, "edge_radius", math.nan),
            "axis_x": self.axis_x, "interface_y": self.interface_y,
            "asymmetry": getattr(p, "asymmetry", math.nan), "blur": self.blur,
            "contact_rounding": self.contact_rounding,
        }
        record = {"success": self.success, "message": self.message, "source": self.source,
                  "appearance": self.appearance}
        for key, value in values.items():
            value = float(value)
            if key in LENGTH_KEYS:
                value *= scale
            elif key in INVERSE_LENGTH_KEYS:
                value /= scale
            record[key] = value if math.isfinite(value) else None
        record["edge_resolved"] = getattr(p, "edge_resolved", None)
        record["interface_tilt"] = self.interface_tilt if math.isfinite(self.interface_tilt) else None
        record["missing_points"] = self.missing_points
        record["units"] = "px" if pixel_size is None else "m"
        record["pixel_size"] = pixel_size
        record["warnings"] = list(self.warnings)
        if self.meniscus is not None:
            record["meniscus_depth"] = self.meniscus.depth * scale
            record["meniscus_contact_radius"] = self.meniscus.contact_radius * scale
        return record
