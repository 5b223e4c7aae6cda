"""numpy's huge-page advice switched off while an image is extracted.

On Linux numpy marks every array of 4 MB or more with ``madvise(MADV_HUGEPAGE)``.
Where the kernel's ``transparent_hugepage/defrag`` setting is ``madvise`` (a common
default), a page fault in such an array with no huge page free makes the kernel
compact memory there and then, before the array can be written. A 12-megapixel
frame goes through dozens of such arrays; runs in which the kernel compacted took
2.5-3.7 s instead of 1.4-1.8 s (`benchmarks/extraction_speed.py`). Without the
advice the arrays are backed by ordinary pages at once.

numpy's switch (the one the environment variable ``NUMPY_MADVISE_HUGEPAGE`` sets
at start-up) is process-wide, so it is set only for the extraction and restored
after; where this numpy has no such switch, nothing changes.
"""

from __future__ import annotations

import contextlib

try:
    from numpy._core.multiarray import _set_madvise_hugepage
except ImportError:  # numpy < 2 kept it in numpy.core
    try:
        from numpy.core.multiarray import _set_madvise_hugepage
    except ImportError:
        _set_madvise_hugepage = None


@contextlib.contextmanager
def without_huge_page_advice():
    """Within the block, numpy allocates large arrays without asking the kernel for huge pages."""
    if _set_madvise_hugepage is None:
        yield
        return
    previous = _set_madvise_hugepage(False)
    try:
        yield
    finally:
        _set_madvise_hugepage(previous)
