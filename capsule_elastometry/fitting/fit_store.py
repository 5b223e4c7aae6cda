"""A crash-safe HDF5 store of fit results, one entry per image, appended in place as a batch runs.

A `FitStore` opens its file once (at the first `append`, or at `open`), writes
the header attributes, switches HDF5 to SWMR mode (single writer, multiple
readers) and from then on appends every entry in place: the datasets grow, the
entry is written and flushed, so an append costs the same at the 10,000th entry
as at the first. `close` (or the end of a ``with`` block) ends the run; a
resumed batch skips the keys in `FitStore.completed`.

Crash safety. The rows are a log, committed one by one: an append writes the
row's values and texts, flushes them, and only then counts the row in
``rows/count``, so a writer killed at any moment (kill -9 included) leaves every
committed entry intact and a torn last row that no reader sees. HDF5 marks a
file open in SWMR mode as such; a plain ``h5py.File(path, "r")`` refuses a file
so marked (by a live writer, or by one that crashed) while a reader with
``swmr=True`` reads it, as `read_fit_store` does. The next `FitStore` to append
to a file left marked by a crash copies its committed entries (the latest of
each key) into a fresh file, written beside it and renamed over it, and goes on
there: one O(N) copy per crash. A key's summary slot is written after its row
is committed: the copy rebuilds the summary, and a writer opening a cleanly
closed store rewrites any slot an interruption (Ctrl-C) left torn. This protects
against the process dying; after a power cut or an operating-system crash the
file is only as safe as the filesystem's ordering of writes (nothing is
fsync'ed per entry).

Reading while a batch runs: `read_fit_store` at any time, or in h5py::

    with h5py.File("run.h5", "r", swmr=True) as f:
        young = f["summary/young_modulus"][:]

Only readers with ``swmr=True`` can open the file while it is written (h5py
says "file is already open for write" to the others), and a reader that stays
open sees new rows after ``dataset.refresh()``. Start the writer first: HDF5
readers lock the file, and while one holds it open no writer can open a closed
store or recover a crashed one (BlockingIOError), as a second writer cannot
open a store being written (told from a crashed one by an advisory lock, where
``fcntl`` exists). The file needs HDF5 >= 1.10 to be read.

Layout (format_version 2)::

    /                      attrs: format (= FORMAT), format_version, software, software_version,
                           created, modified (UTC, ISO 8601; a fixed-length string, which the
                           SWMR writer can update on close), command_line (latest run),
                           command_lines (JSON list of every distinct non-empty command line
                           that appended, in order), settings (JSON, latest run)
    /rows/count            int64: rows [0, count) are committed; any later one is a torn append
    /rows/<field>/utf8     uint8: the UTF-8 texts of one field of every row, one after another,
                           for the fields name, key, status, record (JSON, NaN written as null)
                           and arrays (JSON index of the row's arrays, below)
    /rows/<field>/bounds   int64 (rows, 2): start and stop of each row's text in utf8
    /arrays/<heap>         1-D: the values (C order) of every row's arrays of one dtype kind, in
                           the heaps bool, int64, uint64, float64 and complex128; an array is read
                           back in its own dtype (it casts safely to its heap's)
    /summary/<column>      one slot per key, in first-append order, overwritten in place when the
                           key is appended again: row (the key's latest row), status, and the
                           float columns of `SUMMARY_QUANTITIES` (value, stderr, systematic and
                           total_stderr: ``young_modulus``, ``young_modulus_stderr``,
                           ``young_modulus_systematic``, ``young_modulus_total_stderr``, ...) and
                           residual_rms_px, NaN where the record lacks them (a store written
                           before the systematic columns existed gets them, NaN for its slots,
                           when next appended to)

The arrays index of a row maps each array name ("contour/x") to its place:
``{"dataset": "arrays/float64", "start": ..., "shape": [...], "dtype": "<f8",
"units": "px"}`` (units only if given). Row ``i``'s contour/x, in h5py::

    def text(field):
        start, stop = f[f"rows/{field}/bounds"][i]
        return f[f"rows/{field}/utf8"][start:stop].tobytes().decode()
    place = json.loads(text("arrays"))["contour/x"]
    size = math.prod(place["shape"])
    x = f[place["dataset"]][place["start"]:place["start"] + size].reshape(place["shape"])

A key appended again gets a new row, which readers take in place of the old one
(whose bytes stay in the file, unread; a recovery copy drops them).

Why this layout. No variable-length strings: SWMR does not cover HDF5's global
heap, and a reader of a vlen string dataset being written fails now and then
("actual len exceeds EOA"); texts are bytes with bounds instead, and the summary
identifies a key's entry by its row rather than by name and key strings. Values
in heaps by dtype kind rather than a dataset per array name: a SWMR writer
cannot create datasets, so every dataset exists before SWMR starts, and an array
name first seen late (an image fitted after failed ones, the joint fit's
covariance) needs no leaving and re-entering SWMR mode, which any reader holding
the file open would block.

Format 1 (a group /entries/NNNNNN per entry, attributes name, key, status and
record, and the whole file copied on every append, O(N^2) over a batch) is still
read; the first append converts the file to format 2 (once, atomically).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os

import numpy as np

from capsule_elastometry import __version__
from capsule_elastometry.io.atomic import write_atomically
from capsule_elastometry.io.json_format import json_ready

from . import _store_layout as layout
from ._store_layout import (FLOAT_COLUMNS, FORMAT, FORMAT_VERSION, STATUSES,  # noqa: F401 (the format's public names)
                            SUMMARY_QUANTITIES, TEXT_COLUMNS)

#: statuses whose entries a resumed batch does not try again
COMPLETED_STATUSES = ("ok", "not_converged")

#: numpy dtype kinds an entry array may have (bool, integers, floats, complex)
ARRAY_KINDS = "".join(layout.HEAP_DTYPES)

_CHUNK_BYTES = 1 << 20


def file_hash(path) -> str:
    """SHA-256 hex digest of a file's bytes.

    Parameters
    ----------
    path : str or path-like
        The file to hash; it is read in chunks of 1 MiB.

    Returns
    -------
    str
        The 64-character lowercase hex digest.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for chunk in iter(lambda: file.read(_CHUNK_BYTES), b""):
            digest.update(chunk)
    return digest.hexdigest()


class FitStore:
    """Append-only HDF5 store of one batch's fit results; an entry appended again replaces its key's entry.

    The file is opened for writing at the first `append` (or at `open`) and
    held open, in SWMR mode, until `close`; use the store as a context manager
    so that it is closed however the run ends. Closing is not needed for the
    entries' safety (each is committed as it is appended) but sets
    ``modified`` and lets plain (non-SWMR) readers open the file.

    Parameters
    ----------
    path : str or path-like
        The store file. It is not created here but when the store opens.
    command_line : str, optional
        The command line of this run, recorded when the store opens.
    settings : dict, optional
        The settings of this run (JSON-serialisable), recorded when the store opens.

    Raises
    ------
    ValueError
        If ``path`` exists but is not a readable fit store.
    """

    def __init__(self, path, command_line: str = "", settings: dict | None = None):
        self.path = os.fspath(path)
        self.command_line = command_line
        self.settings = settings
        self._writer = None
        if os.path.exists(self.path):
            layout.open_for_reading(self.path).close()

    def open(self) -> FitStore:
        """Open the file for appending, if not open yet, and record this run in its header.

        A missing file is created; a format-1 store, or one left marked open by
        a writer that crashed, is first rewritten in format 2 (atomically).

        Returns
        -------
        FitStore
            This store.

        Raises
        ------
        ValueError
            If the file is not a fit store (any more).
        BlockingIOError
            If another process holds the file open (a writer, or a reader).
        OSError
            If the file cannot be written.
        """
        if self._writer is None:
            if os.path.exists(self.path) and _needs_rewrite(self.path):
                _rewrite(self.path)
            self._writer = layout.StoreWriter(self.path, self._run_attributes, create=not os.path.exists(self.path))
        return self

    def close(self) -> None:
        """Close the file if it is open (setting ``modified``); the store can be opened again."""
        writer, self._writer = self._writer, None
        if writer is not None:
            writer.close()

    def __enter__(self) -> FitStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def completed(self) -> set[str]:
        """Keys a resumed batch should skip.

        Returns
        -------
        set of str
            Keys whose latest entry has status 'ok' or 'not_converged';
            'failed' entries are not included, so they are tried again.
        """
        with self._reading() as file:
            states = {} if file is None else layout.key_states(file)
        return {key for key, status in states.items() if status in COMPLETED_STATUSES}

    def entries(self, keys=None, arrays: bool = True) -> list[dict]:
        """The stored entries of some keys, read through the writer's handle if the store is open.

        Parameters
        ----------
        keys : iterable of str, optional
            The keys wanted (those the store lacks are left out); None: all.
        arrays : bool
            False leaves out each entry's arrays and units (a resume needs only
            the records, and reads far less).

        Returns
        -------
        list of dict
            The latest entry of each key in first-append order, as in `read_fit_store`.
        """
        with self._reading() as file:
            return [] if file is None else list(layout.iter_entries(file, keys, arrays))

    def append(self, entry: dict) -> None:
        """Add one entry and commit it (opening the store first if needed).

        Parameters
        ----------
        entry : dict
            ``name`` and ``key`` (non-empty str), ``status`` (one of `STATUSES`),
            ``record`` (JSON-serialisable dict; NaN and infinities are stored as
            null), ``arrays`` (name -> numeric array; a name is "/"-separated
            parts, none empty, and no name lies under another) and, optionally,
            ``units`` (array name -> unit str). An entry with the key of an
            earlier one replaces it for every reader.

        Raises
        ------
        ValueError
            If the entry is malformed (nothing is written) or the file is no
            longer a fit store.
        """
        entry = _validated_entry(entry)
        self.open()
        self._writer.append(entry)

    def __len__(self) -> int:
        """Number of keys in the store (0 before the first append)."""
        with self._reading() as file:
            return 0 if file is None else len(layout.key_states(file))

    @contextlib.contextmanager
    def _reading(self):
        """The open file to read: the writer's if open (HDF5 must not open it twice), else a reader's, or None."""
        if self._writer is not None:
            yield self._writer.file
        elif os.path.exists(self.path):
            with layout.open_for_reading(self.path) as file:
                yield file
        else:
            yield None

    def _run_attributes(self, current) -> dict:
        """This run's header attributes, given the file's current ones."""
        command_lines = json.loads(current["command_lines"])
        if self.command_line and self.command_line not in command_lines:
            command_lines.append(self.command_line)
        return {"software_version": __version__, "command_line": self.command_line,
                "command_lines": json.dumps(command_lines),
                "settings": json.dumps(_json_ready(self.settings), allow_nan=False)}


def read_fit_store(path) -> dict:
    """Read a whole fit store, also while it is being written or after its writer crashed.

    Parameters
    ----------
    path : str or path-like
        A file written by `FitStore` (format 1 or 2).

    Returns
    -------
    dict
        ``attrs``: the root attributes; ``entries``: the latest entry of each
        key in first-append order, each with name, key, status, record (parsed
        JSON), arrays (flat "/"-joined name -> ndarray) and units (array name
        -> unit, only for arrays that have one); ``summary``: column name
        (`TEXT_COLUMNS`, `FLOAT_COLUMNS`) -> 1-D ndarray with one row per entry
        (str columns as object arrays of str).

    Raises
    ------
    ValueError
        If ``path`` is not a readable fit store.
    """
    with layout.open_for_reading(os.fspath(path)) as file:
        attrs = layout.plain_attributes(file)
        entries = list(layout.iter_entries(file))
    return {"attrs": attrs, "entries": entries, "summary": layout.summary_columns(entries)}


def _needs_rewrite(path: str) -> bool:
    """A format-1 store, or one a writer holds or left marked open."""
    with layout.open_for_reading(path) as file:
        old = layout.format_version(file) < FORMAT_VERSION
    return old or layout.left_open(path)


def _rewrite(path: str) -> None:
    """Replace the store at ``path`` by a fresh format-2 file of the latest entry of each key (atomically).

    Raises BlockingIOError if another process holds the file (a live writer is
    not a crashed one).
    """
    with layout.exclusive_lock(path), layout.open_for_reading(path, locking=False) as old:
        kept = {name: value for name, value in layout.plain_attributes(old).items()
                if name not in ("format", "format_version", "modified")}

        def write(temporary):
            writer = layout.StoreWriter(temporary, lambda current: kept, create=True)
            try:
                for entry in layout.iter_entries(old):
                    writer.append(_validated_entry(entry))
            finally:
                writer.close()

        write_atomically(path, write)


def _validated_entry(entry: dict) -> dict:
    """Checked copy of an entry with ``record_json`` added; raises ValueError if malformed."""
    if not isinstance(entry, dict):
        raise ValueError(f"a fit store entry must be a dict, not {type(entry).__name__}")
    for name in ("name", "key"):
        if not isinstance(entry.get(name), str) or not entry[name]:
            raise ValueError(f"fit store entry {name!r} must be a non-empty str, got {entry.get(name)!r}")
    if entry.get("status") not in STATUSES:
        raise ValueError(f"fit store entry status must be one of {STATUSES}, got {entry.get('status')!r}")
    record = _json_ready(entry.get("record", {}))
    if not isinstance(record, dict):
        raise ValueError(f"fit store entry record must be a dict, got {type(record).__name__}")
    arrays = _validated_arrays(entry.get("arrays", {}))
    units = dict(entry.get("units", {}))
    unknown = set(units) - set(arrays)
    if unknown:
        raise ValueError(f"units given for arrays the entry does not have: {sorted(unknown)}")
    return {"name": entry["name"], "key": entry["key"], "status": entry["status"], "record": record,
            "record_json": json.dumps(record, allow_nan=False), "arrays": arrays,
            "units": {name: str(unit) for name, unit in units.items()}}


def _validated_arrays(arrays: dict) -> dict:
    checked = {}
    for name, value in arrays.items():
        if not isinstance(name, str) or not all(name.split("/")):
            raise ValueError(f"array name {name!r} must be a str of non-empty '/'-separated parts")
        array = np.asarray(value)
        if array.dtype.kind not in ARRAY_KINDS or not np.can_cast(array.dtype, layout.HEAP_DTYPES[array.dtype.kind]):
            raise ValueError(f"array {name!r} must be numeric, of at most 64-bit numbers (128-bit complex), "
                             f"got dtype {array.dtype}")
        checked[name] = array
    for name in checked:
        parts = name.split("/")
        parents = {"/".join(parts[:end]) for end in range(1, len(parts))}
        if parents & set(checked):
            raise ValueError(f"array {name!r} lies under another array's name")
    return checked


def _json_ready(value):
    """`io.json_format.json_ready`, with a ValueError naming the fit store for a value that has no JSON form."""
    try:
        return json_ready(value)
    except TypeError as error:
        raise ValueError(f"cannot store it in a fit store record: {error}") from None
