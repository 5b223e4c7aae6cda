"""The provenance header of every HDF5 file the package writes.

Each file says what wrote it and from what: the software and its version, the
time of creation (UTC, ISO 8601), the command line and, where the inputs can
be hashed, the SHA-256 of their canonical text, so that two files made from
the same inputs can be recognised as such.
"""

from __future__ import annotations

import hashlib
from datetime import datetime, timezone

from capsule_elastometry import __version__

SOFTWARE = "capsule-elastometry"


def utc_now() -> str:
    """The current time in UTC, ISO 8601, to the second."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def provenance_attributes(command_line: str | None, hashed_inputs: str | None = None) -> dict:
    """Root attributes naming the software, its version, the creation time and the command line.

    Parameters
    ----------
    command_line : str or None
        As the user typed it (recorded as "" when None).
    hashed_inputs : str, optional
        Canonical text of the inputs (for example sorted JSON); its SHA-256
        is recorded as ``input_hash``.

    Returns
    -------
    dict
        software, software_version, created, command_line and, with
        ``hashed_inputs``, input_hash.
    """
    attributes = {"software": SOFTWARE, "software_version": __version__, "created": utc_now(),
                  "command_line": command_line or ""}
    if hashed_inputs is not None:
        attributes["input_hash"] = hashlib.sha256(hashed_inputs.encode()).hexdigest()
    return attributes
