"""Frames of a video file, read one at a time, so that a batch over a long video stays small in memory.

Each fit task names its video and frame index and reads just that frame, in
the worker that fits it. A process keeps its last video open: a frame a few
past the last one read is reached by reading on (a seek costs ~40 ms a frame of
a 1-megapixel MJPEG video, as much as extracting a tenth of its outline), any
other frame by seeking. The time stamp of a frame is its index over the file's
frame rate.
"""

from __future__ import annotations

import os

from .loading import ImageError

#: frames a reader skips by decoding rather than by seeking
READ_ON_REACH = 8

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
    reader = _reader(path)
    if not 0 <= index < reader.count:
        raise ImageError(f"{os.fspath(path)!r} has frames 0 to {reader.count - 1}, not frame {index}")
    ok, frame = reader.read(index)
    if not ok:
        close_videos()  # its position is unknown now
        raise ImageError(f"cannot decode frame {index} of {os.fspath(path)!r}")
    return frame, (index / reader.rate if reader.rate > 0 else None)


class _Reader:
    """An open video, the index of its next frame, and the process and file state it was opened for."""

    def __init__(self, path, identity):
        import cv2

        self.identity = identity
        self.capture = _open(path)
        self.count = int(self.capture.get(cv2.CAP_PROP_FRAME_COUNT))
        self.rate = self.capture.get(cv2.CAP_PROP_FPS)
        self.next = 0

    def read(self, index):
        """(ok, frame) of frame ``index``: read on if it lies just ahead, else seek."""
        import cv2

        if not self.next <= index <= self.next + READ_ON_REACH:
            self.capture.set(cv2.CAP_PROP_POS_FRAMES, index)
            self.next = index
        while self.next < index:
            if not self.capture.grab():
                return False, None
            self.next += 1
        ok, frame = self.capture.read()
        self.next = index + 1
        return ok, frame


#: the open reader of this process, by path (at most one)
_READERS: dict = {}

#: readers a forked child inherited: kept, never released, since releasing one
#: waits for decoder threads that the fork did not copy
_INHERITED: list = []


def close_videos():
    """Release the video readers this process opened (call it before forking workers).

    Readers a forked child inherited are kept unreleased in `_INHERITED`.
    """
    for reader in _READERS.values():
        if reader.identity[0] == os.getpid():
            reader.capture.release()
        else:
            _INHERITED.append(reader)
    _READERS.clear()


def _reader(path) -> _Reader:
    """This process's reader of ``path``, opened anew for another file, a changed file or a forked child."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ImageError(f"no such file: {path!r}")
    status = os.stat(path)
    identity = (os.getpid(), status.st_ino, status.st_size, status.st_mtime_ns)
    reader = _READERS.get(path)
    if reader is None or reader.identity != identity:
        close_videos()
        reader = _READERS[path] = _Reader(path, identity)
    return reader



def _open(path):
    import cv2

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ImageError(f"no such file: {path!r}")
    capture = cv2.VideoCapture(path)
    if not capture.isOpened():
        raise ImageError(f"{path!r} is not a video OpenCV can read")
    return capture
