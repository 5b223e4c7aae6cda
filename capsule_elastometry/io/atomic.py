"""Atomic file writes: a reader never sees a half-written file.

Every file the package writes (JSON, HDF5, PNG, CSV) goes through
`write_atomically`: the content is written to a temporary file beside the
target, flushed to disk and renamed over it, so a crash or a failed write
leaves the old file (or none), never a broken one.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from typing import Callable

def write_atomically(path, write_function: Callable[[str], None]) -> None:
    """Create ``path`` by writing a temporary file beside it and renaming it.

    Parameters
    ----------
    path : str or path-like
        The file to create or replace.
    write_function : callable
        Called with the temporary path (a str, in the same directory as
        ``path``, already existing and empty); it writes the whole content there.

    If ``write_function`` raises, the temporary file is removed, an existing
    ``path`` is left untouched and the exception propagates. The new file gets
    the permissions of the file it replaces, or the usual ones for a new file.
    """
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    handle, temporary = tempfile.mkstemp(dir=directory, prefix=f".{os.path.basename(path)}.", suffix=".tmp")
    os.close(handle)
    try:
        write_function(temporary)
        _flush_to_disk(temporary)
        os.chmod(temporary, _new_file_mode(path))
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.remove(temporary)
        raise


def write_figure(figure, path, dpi: int = 150, format: str = "png") -> None:
    """Save a matplotlib figure atomically (`write_atomically`), then close it, also if saving fails.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
    path : str or path-like
    dpi : int
    format : str
        A format matplotlib's savefig knows ('png', 'pdf', 'svg').
    """
    import matplotlib.pyplot as plt

    try:
        write_atomically(path, lambda temporary: figure.savefig(temporary, format=format, dpi=dpi))
    finally:
        plt.close(figure)


def write_text_atomically(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""

    def write(temporary):
        with open(temporary, "w", encoding="utf-8") as file:
            file.write(text)

    write_atomically(path, write)


def _flush_to_disk(path: str) -> None:
    # the rename is only atomic across a crash if the data reached the disk first
    with open(path, "rb") as file:
        os.fsync(file.fileno())


def _new_file_mode(path: str) -> int:
    with contextlib.suppress(FileNotFoundError):
        return os.stat(path).st_mode & 0o7777
    umask = os.umask(0)  # the umask can only be read by setting it
    os.umask(umask)
    return 0o666 & ~umask
