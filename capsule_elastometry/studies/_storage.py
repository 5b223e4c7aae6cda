"""Study results as HDF5 files and figures, both written atomically.

Every study works in dimensionless units: lengths in R0, tensions in Y_2D,
bending modulus in Y_2D R0^2 (the liquid lens: tensions in gamma). The
``units`` attribute of each dataset names them that way.

Layout of a study file::

    /                  attrs: software, software_version, created (UTC), command_line,
                              study, description, config (JSON), input_hash (SHA-256 of
                              study and config), n_failures, skipped (JSON list of
                              {label, reason}: rows not computed)
    /<dataset>         the study's arrays (see each study's docstring); attrs units, description
    /<group>           groups may carry attrs (e.g. model, gamma of one sweep)
    /failures/label, model, sigma, surface_tension, young_modulus, bending_modulus, message
                       one entry per failed point (empty arrays when none failed)
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from capsule_elastometry.io.atomic import write_atomically, write_figure
from capsule_elastometry.io.json_format import json_ready
from capsule_elastometry.io.provenance import provenance_attributes

#: unit names of the dimensionless studies
LENGTH = "R0"
CURVATURE = "1/R0"
TENSION = "Y_2D"
BENDING = "Y_2D R0^2"
ENERGY = "Y_2D R0^2"
ANGLE = "rad"
NUMBER = "1"
TEXT = "text"
#: tensions of failure records: the tension scale of the point's model
SCALE_TENSION = "T (Y_2D; gamma for the liquid model)"


@dataclass(frozen=True)
class Dataset:
    """One array of a study file with its unit and meaning."""

    values: object
    units: str
    description: str = ""


def write_study_hdf5(path, study: str, description: str, config, datasets: dict, failures=(), skipped=(),
                     group_attributes: dict | None = None, command_line: str | None = None) -> None:
    """Write a study's data to a new HDF5 file atomically.

    Parameters
    ----------
    path : str or path-like
    study, description : str
        Name and one-line description of the study (root attributes).
    config : dataclass
        The study's configuration, recorded as JSON.
    datasets : dict of str -> Dataset
        Dataset path ("group/name") -> values with units.
    failures : sequence of PointFailure
    skipped : sequence of (label, reason)
        Rows of the study that were not computed.
    group_attributes : dict of str -> dict, optional
        Group path -> attributes to set on it.
    command_line : str, optional
    """
    import h5py

    config_text = json.dumps(json_ready(config), sort_keys=True)
    all_datasets = {**datasets, **_failure_datasets(failures)}

    def write(temporary):
        with h5py.File(temporary, "w") as file:
            file.attrs.update(provenance_attributes(command_line, f"{study}\n{config_text}"))
            file.attrs.update({
                "study": study, "description": description, "config": config_text, "n_failures": len(failures),
                "skipped": json.dumps([{"label": label, "reason": reason} for label, reason in skipped]),
            })
            for name, dataset in all_datasets.items():
                _write_dataset(file, name, dataset)
            for name, attributes in (group_attributes or {}).items():
                file.require_group(name).attrs.update(attributes)

    write_atomically(path, write)


def read_study_hdf5(path) -> dict:
    """Read a study file back: {'attrs': root attributes, 'data': {path: array}, 'units': {path: unit}}."""
    import h5py

    data, units = {}, {}

    def visit(name, item):
        if isinstance(item, h5py.Dataset):
            value = item[()]
            data[name] = item.asstr()[()] if h5py.check_string_dtype(item.dtype) else value
            units[name] = _text(item.attrs["units"])

    with h5py.File(path, "r") as file:
        attributes = {key: _text(value) if isinstance(value, (bytes, str)) else value
                      for key, value in file.attrs.items()}
        file.visititems(visit)
    return {"attrs": attributes, "data": data, "units": units}


def save_figure(figure, path) -> None:
    """Write a matplotlib figure as PNG atomically and close it."""
    write_figure(figure, path, dpi=150)


def pyplot():
    """matplotlib.pyplot on the Agg backend (imported on first use)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _failure_datasets(failures) -> dict:
    def strings(values):
        return np.array(list(values), dtype=object)

    def numbers(name):
        return np.array([getattr(failure.parameters, name) for failure in failures], dtype=float)

    return {
        "failures/label": Dataset(strings(f.label for f in failures), TEXT, "sweep or row of the point"),
        "failures/model": Dataset(strings(f.parameters.model for f in failures), TEXT, "model"),
        "failures/sigma": Dataset(numbers("sigma"), SCALE_TENSION, "interface load"),
        "failures/surface_tension": Dataset(numbers("surface_tension"), SCALE_TENSION,
                                            "capsule-liquid surface tension"),
        "failures/young_modulus": Dataset(numbers("young_modulus"), SCALE_TENSION, "2D Young's modulus"),
        "failures/bending_modulus": Dataset(numbers("bending_modulus"), "T R0^2", "bending modulus"),
        "failures/message": Dataset(strings(f.message for f in failures), TEXT, "why the point failed"),
    }


def _write_dataset(file, name: str, dataset: Dataset) -> None:
    import h5py

    values = np.asarray(dataset.values)
    if values.dtype == object or values.dtype.kind in "US":
        values = np.array([str(value) for value in values.ravel()], dtype=h5py.string_dtype()).reshape(values.shape)
    else:
        values = values.astype(float) if values.dtype.kind == "f" else values
    created = file.create_dataset(name, data=values)
    created.attrs["units"] = dataset.units
    if dataset.description:
        created.attrs["description"] = dataset.description


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


#: unit of each contour field in the dimensionless studies
CONTOUR_UNITS = {
    "s0": LENGTH, "r": LENGTH, "z": LENGTH, "psi": ANGLE, "tau_s": TENSION, "tau_phi": TENSION,
    "m_s": "Y_2D R0", "q": TENSION, "lambda_s": NUMBER, "lambda_phi": NUMBER, "kappa_s": CURVATURE,
}


def contour_datasets(prefix: str, contour, fields) -> dict:
    """Datasets ``prefix/<field>`` of a contour (none if it is None, as after a failure).

    Parameters
    ----------
    prefix : str
        Group path, e.g. ``"membrane/profile_03"``.
    contour : Contour or None
        Anything with the fields as array attributes.
    fields : sequence of str
        Contour fields to store (names of `CONTOUR_UNITS`).
    """
    if contour is None:
        return {}
    return {f"{prefix}/{name}": Dataset(getattr(contour, name), CONTOUR_UNITS[name],
                                        f"contour {name}, lower apex (s0 = 0) to upper apex (s0 = pi R0)")
            for name in fields}
