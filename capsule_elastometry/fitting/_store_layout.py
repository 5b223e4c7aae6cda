"""The file layout of the fit store: writing and reading format 2, reading format 1.

`fit_store` documents the layout and holds the public API; this module is the
HDF5 side of it: `StoreWriter` appends rows to a file held open in SWMR mode,
`iter_entries` and `key_states` read either format, `open_for_reading`,
`left_open` and `exclusive_lock` tell a crashed writer's file from a live one.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import weakref

import numpy as np

from capsule_elastometry.io.provenance import provenance_attributes, utc_now

try:
    import fcntl
except ImportError:  # Windows: no advisory locks, so a live writer's file is not told from a crashed one's
    fcntl = None

FORMAT = "capsule-elastometry fit store"
FORMAT_VERSION = 2
STATUSES = ("ok", "not_converged", "failed")

#: record keys whose ``value``, ``stderr``, ``systematic`` and ``total_stderr`` become summary columns
SUMMARY_QUANTITIES = ("young_modulus", "reduced_bending", "bending_modulus", "surface_tension")
#: the fields of a quantity in the summary: column suffix -> record field
SUMMARY_FIELDS = {"": "value", "_stderr": "stderr", "_systematic": "systematic", "_total_stderr": "total_stderr"}

#: summary columns of text, then of floats
TEXT_COLUMNS = ("name", "key", "status")
FLOAT_COLUMNS = tuple(quantity + suffix for quantity in SUMMARY_QUANTITIES
                      for suffix in SUMMARY_FIELDS) + ("residual_rms_px",)

#: the values heap (dataset under /arrays) of each numpy dtype kind; every array casts safely to its heap
HEAP_DTYPES = {"b": "bool", "i": "int64", "u": "uint64", "f": "float64", "c": "complex128"}

#: the text fields of a row, each UTF-8 bytes in /rows/<field>/utf8 at /rows/<field>/bounds
TEXT_FIELDS = ("name", "key", "status", "record", "arrays")

#: the lowest format that allows SWMR (HDF5 >= 1.10 reads the file)
LIBVER = ("v110", "latest")

_ROWS_PER_CHUNK = 64
_TEXT_CHUNK_BYTES = 1 << 12
_HEAP_CHUNK_BYTES = 1 << 15
_TIME_LENGTH = len(utc_now())

#: real path -> the StoreWriter holding it open in this process (HDF5 would share the file with a second one)
_WRITERS = weakref.WeakValueDictionary()


class StoreWriter:
    """A format-2 store file held open for appending, in SWMR mode.

    Parameters
    ----------
    path : str
        The file; created (with the format and provenance attributes) if ``create``.
    attributes : callable
        Called with the file's root attributes; returns the attributes to set
        before SWMR mode starts (``modified`` is set here).
    create : bool
        Create the file (truncating it) rather than open an existing one.
    """

    def __init__(self, path: str, attributes, create: bool):
        import h5py

        self._real_path = os.path.realpath(path)
        if self._real_path in _WRITERS:
            raise BlockingIOError(errno.EAGAIN, f"{path} is open for writing by another FitStore of this process; "
                                                "close that one first")
        try:
            self.file = h5py.File(path, "w" if create else "a", libver=LIBVER)
        except BlockingIOError:  # HDF5's own lock: a reader holds the file
            raise _busy(path) from None
        try:
            if create:
                _create_layout(self.file)
            _add_summary_columns(self.file["summary"])
            self.file.attrs.update(attributes(self.file.attrs))
            self.file.attrs.create("modified", utc_now(), dtype=h5py.string_dtype("utf-8", _TIME_LENGTH))
            self._datasets = _datasets(self.file)
            self._summary = dict(self.file["summary"].items())
            log = _Log(self.file)
            self._count = log.count
            self._slots = {key: slot for slot, key in enumerate(_repaired_summary(log, self._summary))}
            self.file.swmr_mode = True
            self._lock = _locked(path, "LOCK_SH")
        except BaseException:
            self.file.close()
            raise
        _WRITERS[self._real_path] = self

    def append(self, entry: dict) -> None:
        """Write one validated entry (`fit_store._validated_entry`) as the next row and commit it.

        The row's values and texts are flushed before ``rows/count`` counts the
        row, so a reader never sees it half written; its summary slot follows.
        """
        row = self._count
        index = self._append_arrays(entry["arrays"], entry["units"])
        texts = {"name": entry["name"], "key": entry["key"], "status": entry["status"],
                 "record": entry["record_json"], "arrays": json.dumps(index)}
        for field, text in texts.items():
            encoded = np.frombuffer(text.encode(), np.uint8)
            start = _extend(self._datasets[f"rows/{field}/utf8"], encoded)
            _set_row(self._datasets[f"rows/{field}/bounds"], row, (start, start + encoded.size))
        self.file.flush()
        self._datasets["rows/count"][()] = row + 1
        self._count = row + 1
        slot = self._slots.setdefault(entry["key"], len(self._slots))
        _write_summary_row(self._summary, slot, row, entry["status"], entry["record"])
        self.file.flush()

    def close(self) -> None:
        """Set ``modified``, close the file (clearing its open-for-writing mark) and drop the lock."""
        try:
            self.file.attrs.modify("modified", utc_now())
            self.file.close()
        finally:
            _unlock(self._lock)
            _WRITERS.pop(self._real_path, None)

    def _append_arrays(self, arrays: dict, units: dict) -> dict:
        """Append the arrays to their heaps; their index (name -> where, dtype, shape, units)."""
        index = {}
        for heap_dtype in HEAP_DTYPES.values():
            members = {name: array for name, array in arrays.items() if HEAP_DTYPES[array.dtype.kind] == heap_dtype}
            if not members:
                continue
            dataset = f"arrays/{heap_dtype}"
            values = [np.ravel(array).astype(heap_dtype, copy=False) for array in members.values()]
            start = _extend(self._datasets[dataset], np.concatenate(values))
            for (name, array), flat in zip(members.items(), values):
                index[name] = {"dataset": dataset, "start": start, "shape": list(array.shape),
                               "dtype": array.dtype.str, **({"units": units[name]} if name in units else {})}
                start += flat.size
        return {name: index[name] for name in arrays}


def _create_layout(file) -> None:
    import h5py

    file.attrs.update({"format": FORMAT, "format_version": FORMAT_VERSION, **provenance_attributes(None),
                       "command_lines": "[]"})
    rows = file.create_group("rows")
    rows.create_dataset("count", data=np.int64(0))
    for field in TEXT_FIELDS:
        _growing(rows, f"{field}/utf8", np.uint8, (_TEXT_CHUNK_BYTES,))
        _growing(rows, f"{field}/bounds", np.int64, (_ROWS_PER_CHUNK, 2))
    for heap_dtype in HEAP_DTYPES.values():
        _growing(file, f"arrays/{heap_dtype}", heap_dtype, (_HEAP_CHUNK_BYTES // np.dtype(heap_dtype).itemsize,))
    summary = file.create_group("summary")
    _growing(summary, "row", np.int64, (_ROWS_PER_CHUNK,), fillvalue=-1)
    _growing(summary, "status", h5py.string_dtype("ascii", max(map(len, STATUSES))), (_ROWS_PER_CHUNK,))
    _add_summary_columns(summary)


def _add_summary_columns(summary) -> None:
    """Create the float summary columns the group lacks (a store written before the systematic error was
    reported has no ``*_systematic`` columns: its slots read NaN there, as for a record without them)."""
    slots = summary["row"].shape[0]
    for column in FLOAT_COLUMNS:
        if column not in summary:
            _growing(summary, column, np.float64, (_ROWS_PER_CHUNK,), fillvalue=math.nan).resize((slots,))


def _datasets(file) -> dict:
    """Every dataset of the file by path (looked up once: h5py's lookup by name costs more than the write)."""
    import h5py

    found = {}

    def collect(name, item):
        if isinstance(item, h5py.Dataset):
            found[name] = item

    file.visititems(collect)
    return found


def _growing(group, name: str, dtype, chunks: tuple, fillvalue=None):
    """An empty dataset that grows along its first axis."""
    shape = (0,) + chunks[1:]
    return group.create_dataset(name, shape=shape, maxshape=(None,) + chunks[1:], dtype=dtype, chunks=chunks,
                                fillvalue=fillvalue)


def _extend(dataset, values: np.ndarray) -> int:
    """Append ``values`` to a 1-D dataset; where they start."""
    start = dataset.id.shape[0]
    if values.size:
        _write_rows(dataset, start, values)
    return start


def _set_row(dataset, row: int, value) -> None:
    """Write row ``row`` of a dataset growing along its first axis, growing it to hold the row if needed."""
    _write_rows(dataset, row, np.reshape(value, (1,) + dataset.id.shape[1:]))


def _write_rows(dataset, start: int, values: np.ndarray) -> None:
    """Write ``values`` (rows along the first axis) from row ``start``, growing the dataset to hold them.

    Through h5py's low-level interface: its high-level indexing costs ~70 us a
    call, and an append makes ~35 of them.
    """
    from h5py import h5s

    values = np.ascontiguousarray(values, dtype=dataset.dtype)
    identifier = dataset.id
    shape = identifier.shape
    if shape[0] < start + values.shape[0]:
        shape = (start + values.shape[0],) + shape[1:]
        identifier.set_extent(shape)
    selected = identifier.get_space()
    selected.select_hyperslab((start,) + (0,) * (len(shape) - 1), values.shape)
    identifier.write(h5s.create_simple(values.shape), selected, values)


def _write_summary_row(summary: dict, slot: int, row: int, status: str, record: dict) -> None:
    """One key's summary slot; the ``row`` column last, so a torn slot shows as not pointing at its row."""
    for column, value in summary_values(record).items():
        _set_row(summary[column], slot, value)
    _set_row(summary["status"], slot, status.encode())
    _set_row(summary["row"], slot, row)


def _repaired_summary(log, summary: dict) -> dict:
    """The latest row of each key (`_Log.latest`), after rewriting the summary slots an interruption left torn."""
    latest = log.latest()
    rows = summary["row"][:]
    for slot, row in enumerate(latest.values()):
        if slot >= rows.size or rows[slot] != row:
            status, record = log.texts("status", [row])[0], json.loads(log.texts("record", [row])[0])
            _write_summary_row(summary, slot, row, status, record)
    return latest


def summary_values(record: dict) -> dict:
    """The float summary columns of one record (NaN where the record has no number)."""
    values = {}
    for quantity in SUMMARY_QUANTITIES:
        fields = record.get(quantity)
        fields = fields if isinstance(fields, dict) else {}
        for suffix, name in SUMMARY_FIELDS.items():
            values[quantity + suffix] = _number_or_nan(fields.get(name))
    values["residual_rms_px"] = _number_or_nan(record.get("residual_rms_px"))
    return values


def summary_columns(entries: list) -> dict:
    """The summary table of entries: `TEXT_COLUMNS` as object arrays of str, `FLOAT_COLUMNS` as floats."""
    rows = [{name: entry[name] for name in TEXT_COLUMNS} | summary_values(entry["record"]) for entry in entries]
    return {column: np.array([row[column] for row in rows], dtype=object if column in TEXT_COLUMNS else float)
            for column in TEXT_COLUMNS + FLOAT_COLUMNS}


def _number_or_nan(value) -> float:
    is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
    return float(value) if is_number else math.nan


# ------------------------------------------------------------------------------ reading


def open_for_reading(path: str, locking: bool | None = None):
    """Open ``path`` read-only (SWMR, so a file being written or left by a crashed writer opens too) as a checked store.

    ``locking`` is h5py's: None for HDF5's default, False to ignore file locks
    (for a caller that holds the file's lock itself).

    Raises
    ------
    ValueError
        If ``path`` is not a readable fit store of a version this software reads.
    """
    import h5py

    try:
        file = h5py.File(path, "r", swmr=True, locking=locking)
    except OSError as error:
        raise ValueError(f"{path} is not a capsule-elastometry fit store (not a readable HDF5 file)") from error
    try:
        _check_store(file, path)
    except BaseException:
        file.close()
        raise
    return file


def _check_store(file, path: str) -> None:
    if file.attrs.get("format") != FORMAT:
        raise ValueError(f"{path} is not a capsule-elastometry fit store (no format attribute {FORMAT!r})")
    version = format_version(file)
    if version > FORMAT_VERSION:
        raise ValueError(f"{path} is fit store format version {version}; this software reads up to "
                         f"{FORMAT_VERSION} (upgrade capsule-elastometry)")


def format_version(file) -> int:
    """The store's format version (1: a group per entry; 2: the row log)."""
    return int(file.attrs.get("format_version", 0))


def left_open(path: str) -> bool:
    """True if a writer holds ``path`` open in SWMR mode or left it so by crashing (HDF5 then refuses a plain open)."""
    import h5py

    try:
        h5py.File(path, "r").close()
    except OSError:
        return True
    return False


def plain_attributes(file) -> dict:
    """The root attributes as Python values (numpy scalars to Python, fixed-length strings to str)."""
    return {name: _plain(value) for name, value in file.attrs.items()}


def _plain(value):
    if isinstance(value, bytes):
        return value.decode()
    return value.item() if isinstance(value, np.generic) else value


def key_states(file) -> dict:
    """Key -> status of its latest entry, in first-append order."""
    if format_version(file) == 1:
        return {entry["key"]: entry["status"] for entry in _v1_entries(file, None, arrays=False)}
    log = _Log(file)
    latest = log.latest()
    return dict(zip(latest, log.texts("status", list(latest.values()))))


def iter_entries(file, keys=None, arrays: bool = True):
    """The latest entry of each key (of ``keys`` only, if given), in first-append order, one at a time.

    Each is a dict of name, key, status, record (parsed JSON) and, with
    ``arrays``, arrays (name -> ndarray) and units (name -> str, for the
    arrays that have one).
    """
    wanted = None if keys is None else set(keys)
    if format_version(file) == 1:
        yield from _v1_entries(file, wanted, arrays)
        return
    log = _Log(file)
    rows = [row for key, row in log.latest().items() if wanted is None or key in wanted]
    columns = zip(*(log.texts(field, rows) for field in TEXT_COLUMNS))
    for row, texts in zip(rows, columns):
        entry = dict(zip(TEXT_COLUMNS, texts))
        entry["record"] = json.loads(log.texts("record", [row])[0])
        if arrays:
            entry["arrays"], entry["units"] = _read_arrays(file, json.loads(log.texts("arrays", [row])[0]))
        yield entry


class _Log:
    """The committed rows of a format-2 file: ``count`` of them, and where each row's texts lie."""

    def __init__(self, file):
        self.file = file
        self.count = int(file["rows/count"][()])
        self.bounds = {field: file[f"rows/{field}/bounds"][:self.count] for field in TEXT_FIELDS}

    def latest(self) -> dict:
        """Key -> its latest row, in order of each key's first row."""
        latest = {}
        for row, key in enumerate(self.texts("key", list(range(self.count)))):
            latest[key] = row
        return latest

    def texts(self, field: str, rows: list) -> list[str]:
        """The text of ``field`` in each of ``rows``, read in one go from the span they cover."""
        if not rows:
            return []
        bounds = self.bounds[field][rows]
        low, high = int(bounds[:, 0].min()), int(bounds[:, 1].max())
        data = self.file[f"rows/{field}/utf8"][low:high].tobytes()
        return [data[start - low:stop - low].decode() for start, stop in bounds]


def _read_arrays(file, index: dict) -> tuple[dict, dict]:
    arrays, units = {}, {}
    for name, place in index.items():
        size = math.prod(place["shape"])
        values = file[place["dataset"]][place["start"]:place["start"] + size]
        arrays[name] = values.astype(place["dtype"], copy=False).reshape(place["shape"])
        if "units" in place:
            units[name] = place["units"]
    return arrays, units


def _v1_entries(file, wanted, arrays: bool):
    """Format 1: the group /entries/NNNNNN of each key, in slot order."""
    for slot in sorted(file["entries"]):
        group = file["entries"][slot]
        if wanted is None or group.attrs["key"] in wanted:
            yield _v1_entry(group, arrays)


def _v1_entry(group, arrays: bool) -> dict:
    import h5py

    entry = {name: group.attrs[name] for name in ("name", "key", "status")}
    entry["record"] = json.loads(group.attrs["record"])
    if arrays:
        entry["arrays"], entry["units"] = {}, {}

        def collect(name, item):
            if isinstance(item, h5py.Dataset):
                entry["arrays"][name] = np.asarray(item[()])
                if "units" in item.attrs:
                    entry["units"][name] = item.attrs["units"]

        group.visititems(collect)
    return entry


# ------------------------------------------------------------------------------ locks


@contextlib.contextmanager
def exclusive_lock(path: str):
    """Hold ``path`` locked against every other process that opens it (a writer, or any HDF5 reader).

    Raises
    ------
    BlockingIOError
        If another process holds it open.
    """
    lock = _locked(path, "LOCK_EX")
    try:
        yield
    finally:
        _unlock(lock)


def _locked(path: str, kind: str):
    """``path`` opened and holding an advisory lock (``kind`` of `fcntl`), None without `fcntl`.

    A file object, so that a store dropped without `StoreWriter.close` still
    releases its lock when collected.
    """
    if fcntl is None:
        return None
    handle = open(path, "rb")  # held until _unlock
    try:
        fcntl.flock(handle.fileno(), getattr(fcntl, kind) | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        raise _busy(path) from None
    return handle


def _busy(path: str) -> BlockingIOError:
    return BlockingIOError(errno.EAGAIN, f"{path} is open in another process (a writer, or a reader); close it first")


def _unlock(handle) -> None:
    if handle is not None:
        handle.close()
