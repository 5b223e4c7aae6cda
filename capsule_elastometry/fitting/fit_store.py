"""A crash-safe HDF5 store of fit results, one entry per image, appended as a batch runs.

Every `FitStore.append` copies the current file beside itself, adds the entry
to the copy and renames the copy over the original (`io.atomic.write_atomically`),
so an interrupted batch leaves either the old or the new complete file, never a
half-written one. A resumed batch skips the keys in `FitStore.completed`.

Layout::

    /                  attrs: format (= FORMAT), format_version, software, software_version,
                              created, modified (UTC, ISO 8601), command_line (latest run),
                              command_lines (JSON list of every distinct non-empty command line
                              that appended, in order), settings (JSON, latest run)
    /entries/000000    attrs: name, key, status, record (JSON, NaN written as null)
        <array datasets>      an array name "contour/x" is the dataset x in the subgroup
                              contour; an optional ``units`` attribute per dataset
    /entries/000001 ...       zero-padded append index; a replaced entry keeps its slot
    /summary           one row per slot: name, key, status (str) and the float columns of
                       `SUMMARY_QUANTITIES` (value and stderr) and residual_rms_px, NaN if
                       the record lacks them; e.g. ``f["summary/young_modulus"][:]``

The copy makes a batch of N images write O(N^2) bytes in all: with entries of
~150 kB that is seconds for hundreds of frames, and the price of a file that
a crash cannot corrupt.

Deleting the replaced entry's group does not shrink the file: HDF5 keeps the
freed space, so a store with many replacements can be compacted with h5repack.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil

import numpy as np

from capsule_elastometry import __version__
from capsule_elastometry.io.atomic import write_atomically
from capsule_elastometry.io.json_format import json_ready
from capsule_elastometry.io.provenance import provenance_attributes, utc_now

FORMAT = "capsule-elastometry fit store"
FORMAT_VERSION = 1
STATUSES = ("ok", "not_converged", "failed")

#: statuses whose entries a resumed batch does not try again
COMPLETED_STATUSES = ("ok", "not_converged")

#: record keys whose ``value`` and ``stderr`` become summary columns
SUMMARY_QUANTITIES = ("young_modulus", "reduced_bending", "bending_modulus", "surface_tension")

#: summary columns of text, then of floats
TEXT_COLUMNS = ("name", "key", "status")
FLOAT_COLUMNS = tuple(column for quantity in SUMMARY_QUANTITIES
                      for column in (quantity, f"{quantity}_stderr")) + ("residual_rms_px",)

#: numpy dtype kinds an entry array may have (bool, integers, floats, complex)
ARRAY_KINDS = "biufc"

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
    """Append-only (per key: replace-in-place) HDF5 store of one batch's fit results.

    Parameters
    ----------
    path : str or path-like
        The store file. It is not created here but by the first `append`.
    command_line : str, optional
        The command line of this run, recorded on each append.
    settings : dict, optional
        The settings of this run (JSON-serialisable), recorded on each append.

    Raises
    ------
    ValueError
        If ``path`` exists but is not a readable fit store.
    """

    def __init__(self, path, command_line: str = "", settings: dict | None = None):
        self.path = os.fspath(path)
        self.command_line = command_line
        self.settings = settings
        if os.path.exists(self.path):
            with _open_store(self.path):
                pass

    def completed(self) -> set[str]:
        """Keys a resumed batch should skip.

        Returns
        -------
        set of str
            Keys of the entries whose status is 'ok' or 'not_converged';
            'failed' entries are not included, so they are tried again.
        """
        if not os.path.exists(self.path):
            return set()
        with _open_store(self.path) as file:
            keys = _text_column(file, "key")
            statuses = _text_column(file, "status")
        return {key for key, status in zip(keys, statuses) if status in COMPLETED_STATUSES}

    def append(self, entry: dict) -> None:
        """Add one entry atomically; an existing entry with the same key is replaced in its slot.

        Parameters
        ----------
        entry : dict
            ``name`` and ``key`` (non-empty str), ``status`` (one of `STATUSES`),
            ``record`` (JSON-serialisable dict; NaN and infinities are stored as
            null), ``arrays`` (name -> numeric array, "/" in a name makes
            subgroups) and, optionally, ``units`` (array name -> unit str).

        Raises
        ------
        ValueError
            If the entry is malformed (nothing is written) or the file is no
            longer a fit store.
        """
        entry = _validated_entry(entry)
        write_atomically(self.path, lambda temporary: self._write_copy_with(temporary, entry))

    def __len__(self) -> int:
        """Number of entries in the file (0 before the first append)."""
        if not os.path.exists(self.path):
            return 0
        with _open_store(self.path) as file:
            return len(file["entries"])

    def _write_copy_with(self, temporary: str, entry: dict) -> None:
        import h5py

        exists = os.path.exists(self.path)
        if exists:
            shutil.copyfile(self.path, temporary)
        with h5py.File(temporary, "a" if exists else "w") as file:
            if exists:
                _check_store(file, self.path)
            else:
                _write_new_header(file)
            self._update_header(file)
            index = _slot_of(file, entry["key"])
            _write_entry(file["entries"], index, entry)
            _write_summary_row(file["summary"], index, entry)

    def _update_header(self, file) -> None:
        file.attrs["software_version"] = __version__
        file.attrs["modified"] = utc_now()
        file.attrs["command_line"] = self.command_line
        command_lines = json.loads(file.attrs["command_lines"])
        if self.command_line and self.command_line not in command_lines:
            command_lines.append(self.command_line)
        file.attrs["command_lines"] = json.dumps(command_lines)
        file.attrs["settings"] = json.dumps(_json_ready(self.settings), allow_nan=False)


def read_fit_store(path) -> dict:
    """Read a whole fit store.

    Parameters
    ----------
    path : str or path-like
        A file written by `FitStore`.

    Returns
    -------
    dict
        ``attrs``: the root attributes; ``entries``: entry dicts in slot
        (first-append) order, each with name, key, status, record (parsed
        JSON), arrays (flat "/"-joined name -> ndarray) and units (array name
        -> unit, only for arrays that have one); ``summary``: column name ->
        1-D ndarray (str columns as object arrays of str).

    Raises
    ------
    ValueError
        If ``path`` is not a readable fit store.
    """
    with _open_store(os.fspath(path)) as file:
        attrs = {name: _plain_attr(value) for name, value in file.attrs.items()}
        entries = [_read_entry(file["entries"][slot]) for slot in sorted(file["entries"])]
        summary = {column: _read_column(dataset) for column, dataset in file["summary"].items()}
    return {"attrs": attrs, "entries": entries, "summary": summary}


def _open_store(path: str):
    """Open ``path`` read-only as a checked fit store (a context manager)."""
    import h5py

    try:
        file = h5py.File(path, "r")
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
    version = int(file.attrs.get("format_version", 0))
    if version > FORMAT_VERSION:
        raise ValueError(f"{path} is fit store format version {version}; this software reads up to "
                         f"{FORMAT_VERSION} (upgrade capsule-elastometry)")


def _write_new_header(file) -> None:
    file.attrs["format"] = FORMAT
    file.attrs["format_version"] = FORMAT_VERSION
    file.attrs.update(provenance_attributes(None))
    file.attrs["command_lines"] = "[]"
    file.create_group("entries")
    file.create_group("summary")


def _slot_of(file, key: str) -> int:
    """Index of the entry with ``key``, or the next free index."""
    keys = _text_column(file, "key")
    return keys.index(key) if key in keys else len(keys)


def _write_entry(entries, index: int, entry: dict) -> None:
    slot = f"{index:06d}"
    if slot in entries:
        del entries[slot]
    group = entries.create_group(slot)
    for name in ("name", "key", "status"):
        group.attrs[name] = entry[name]
    group.attrs["record"] = entry["record_json"]
    for name, array in entry["arrays"].items():
        dataset = group.create_dataset(name, data=array)
        if name in entry["units"]:
            dataset.attrs["units"] = entry["units"][name]


def _write_summary_row(summary, index: int, entry: dict) -> None:
    import h5py

    row = {name: entry[name] for name in TEXT_COLUMNS} | _summary_values(entry["record"])
    for column, value in row.items():
        if column not in summary:
            dtype = h5py.string_dtype() if column in TEXT_COLUMNS else np.float64
            summary.create_dataset(column, shape=(0,), maxshape=(None,), dtype=dtype, chunks=True)
        dataset = summary[column]
        if index >= dataset.shape[0]:
            dataset.resize((index + 1,))
        dataset[index] = value


def _summary_values(record: dict) -> dict:
    """The float summary columns of one record (NaN where the record has no number)."""
    values = {}
    for quantity in SUMMARY_QUANTITIES:
        fields = record.get(quantity)
        fields = fields if isinstance(fields, dict) else {}
        values[quantity] = _number_or_nan(fields.get("value"))
        values[f"{quantity}_stderr"] = _number_or_nan(fields.get("stderr"))
    values["residual_rms_px"] = _number_or_nan(record.get("residual_rms_px"))
    return values


def _number_or_nan(value) -> float:
    is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
    return float(value) if is_number else math.nan


def _text_column(file, column: str) -> list[str]:
    summary = file["summary"]
    return list(summary[column].asstr()[()]) if column in summary else []


def _read_entry(group) -> dict:
    import h5py

    arrays, units = {}, {}

    def collect(name, item):
        if isinstance(item, h5py.Dataset):
            arrays[name] = np.asarray(item[()])
            if "units" in item.attrs:
                units[name] = item.attrs["units"]

    group.visititems(collect)
    return {"name": group.attrs["name"], "key": group.attrs["key"], "status": group.attrs["status"],
            "record": json.loads(group.attrs["record"]), "arrays": arrays, "units": units}


def _read_column(dataset) -> np.ndarray:
    return dataset.asstr()[()] if dataset.dtype.kind == "O" else dataset[()]


def _plain_attr(value):
    """An HDF5 attribute as a Python value (numpy scalars to Python)."""
    return value.item() if isinstance(value, np.generic) else value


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
        if array.dtype.kind not in ARRAY_KINDS:
            raise ValueError(f"array {name!r} must be numeric, got dtype {array.dtype}")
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
