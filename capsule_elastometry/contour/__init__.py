"""Capsule contours from side-view images: subpixel outline, interface line, axis, profile r(z), geometry.

PIXEL CONVENTION: x right, y down, pixel centres at integer coordinates
(pixel ``image[i, j]`` covers ``|x - j| <= 1/2, |y - i| <= 1/2``).

Public names: `extract_contour` (image -> `ContourResult`), `read_contour_file`
(CSV -> `ContourResult`), `ContourResult`, `ImageError`.
"""

__all__ = ["extract_contour", "read_contour_file", "ContourResult", "ImageError"]


def __getattr__(name):
    if name == "extract_contour":
        from .extract import extract_contour
        return extract_contour
    if name == "read_contour_file":
        from .contour_file import read_contour_file
        return read_contour_file
    if name == "ContourResult":
        from .result import ContourResult
        return ContourResult
    if name == "ImageError":
        from .loading import ImageError
        return ImageError
    raise AttributeError(f"module 'capsule_elastometry.contour' has no attribute {name!r}")
