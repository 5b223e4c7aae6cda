"""Frames of a video file, read one at a time, so that a batch over a long video stays small in memory.

Each fit task names its video and frame index and reads just that frame
(OpenCV's `VideoCapture`, seeking to the frame), in the worker that fits it.
The time stamp of a frame is its index over the file's frame rate.
"""

from __future__ import annotations

import os

from .loading import ImageError

#: file suffixes read as videos
VIDEO_SUFFIXES = (".avi", ".mp4", ".mov", ".mkv", ".m4v", ".mpg", ".mpeg", ".wmv")


def is_video(path) -> bool:
    """Whether ``path`` names a video file by its suffix."""
    return os.path.splitext(os.fspath(path))[1].lower() in VIDEO_SUFFIXES


def frame_count(path) -> int:
    """Number of frames of a video file.

    Raises
    ------
    ImageError
        If the file is missing or OpenCV cannot read it as a video.
    """
    import cv2

    capture = _open(path)
    try:
        return int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    finally:
        capture.release()


def read_frame(path, index: int):
    """One frame of a video and its time stamp.

    Parameters
    ----------
    path : str or path-like
    index : int
        Frame index, from 0.

    Returns
    -------
    frame : ndarray
        The frame as OpenCV decodes it (gray, or BGR), for `load_image`.
    time_s : float or None
        ``index / frame rate`` in s, None if the file states no frame rate.

    Raises
    ------
    ImageError
        If the file cannot be read or has no frame ``index``.
    """
    import cv2

    capture = _open(path)
    try:
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        if not 0 <= index < count:
            raise ImageError(f"{os.fspath(path)!r} has frames 0 to {count - 1}, not frame {index}")
        capture.set(cv2.CAP_PROP_POS_FRAMES, index)
        ok, frame = capture.read()
        rate = capture.get(cv2.CAP_PROP_FPS)
    finally:
        capture.release()
    if not ok:
        raise ImageError(f"cannot decode frame {index} of {os.fspath(path)!r}")
    return frame, (index / rate if rate > 0 else None)


def _open(path):
    import cv2

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ImageError(f"no such file: {path!r}")
    capture = cv2.VideoCapture(path)
    if not capture.isOpened():
        raise ImageError(f"{path!r} is not a video OpenCV can read")
    return capture
