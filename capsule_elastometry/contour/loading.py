"""Reading side-view images into gray-level arrays.

PIXEL CONVENTION: x right (column), y down (row), pixel centres at integer
coordinates (see `capsule_elastometry.imaging.coverage`). A region of interest keeps
that convention relative to its own top-left pixel; `load_image` returns the
offset so callers can report positions in the full image.
"""

from __future__ import annotations

import os

import numpy as np


class ImageError(ValueError):
    """The input cannot be used as an image (missing, unreadable, not an image, empty, constant)."""


def load_image(source, roi=None):
    """Load an image as a 2-D float64 gray-level array.

    Parameters
    ----------
    source : str, path-like or ndarray
        A PNG, TIFF, JPEG, BMP... file of 8 or 16 bits (or float), gray or
        colour (converted by the usual luminance weights), or an array of
        shape (height, width) or (height, width, 3 or 4) in BGR(A) order.
    roi : tuple of 4 int, optional
        ``(x, y, width, height)`` in px: the region to keep, its top-left
        pixel at column x, row y.

    Returns
    -------
    image : ndarray of shape (height, width), float64
        Gray levels in the file's own units (0-255 for 8 bits, 0-65535 for 16).
    offset : tuple of 2 float
        ``(x, y)`` of the region's top-left pixel in the full image, px.

    Raises
    ------
    ImageError
        Missing or unreadable file, not an image, empty or constant image.
    ValueError
        ``roi`` malformed or outside the image.
    """
    array = _read(source) if not isinstance(source, np.ndarray) else np.asarray(source)
    gray = _to_gray(array)
    gray, offset = _crop(gray, roi)
    if gray.size == 0:
        raise ImageError("the image is empty")
    if not np.all(np.isfinite(gray)):
        raise ImageError("the image holds non-finite values")
    if float(gray.max() - gray.min()) == 0.0:
        raise ImageError("the image is constant (no contrast)")
    return gray, offset


def _read(path):
    import cv2

    path = os.fspath(path)
    if not os.path.exists(path):
        raise ImageError(f"no such file: {path!r}")
    if os.path.isdir(path):
        raise ImageError(f"{path!r} is a directory, not an image")
    if not os.access(path, os.R_OK):
        raise ImageError(f"cannot read {path!r}: permission denied")
    if os.path.getsize(path) == 0:
        raise ImageError(f"{path!r} is empty")
    data = np.fromfile(path, dtype=np.uint8)
    array = cv2.imdecode(data, cv2.IMREAD_UNCHANGED | cv2.IMREAD_ANYDEPTH)
    if array is None:
        raise ImageError(f"{path!r} is not an image OpenCV can read")
    return array


def _to_gray(array):
    import cv2

    if array.ndim == 2:
        return array.astype(np.float64)
    if array.ndim == 3 and array.shape[2] in (1, 3, 4):
        if array.shape[2] == 1:
            return array[:, :, 0].astype(np.float64)
        code = cv2.COLOR_BGR2GRAY if array.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        source = array if array.dtype in (np.uint8, np.uint16, np.float32) else array.astype(np.float32)
        return cv2.cvtColor(source, code).astype(np.float64)
    raise ImageError(f"an image must have shape (height, width) or (height, width, 3 or 4), got {array.shape}")


def _crop(gray, roi):
    if roi is None:
        return gray, (0.0, 0.0)
    try:
        x, y, width, height = (int(value) for value in roi)
    except (TypeError, ValueError):
        raise ValueError(f"`roi` must be four integers (x, y, width, height), got {roi!r}") from None
    rows, columns = gray.shape
    if width < 1 or height < 1 or x < 0 or y < 0 or x + width > columns or y + height > rows:
        raise ValueError(f"`roi` {(x, y, width, height)} must lie inside the {columns} x {rows} image")
    return gray[y:y + height, x:x + width], (float(x), float(y))
