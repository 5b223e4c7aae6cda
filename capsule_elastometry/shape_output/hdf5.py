"""Solved shapes in an HDF5 file that explains itself.

Layout (every dataset has a ``units`` attribute; unit names assume SI input,
see `export`)::

    /                         attrs: software, software_version, created (UTC, ISO 8601),
                                     command_line, n_solutions, solver_settings (JSON),
                                     input_hash (SHA-256 of the parameters and settings)
    /solution_000             attrs: model, sigma, surface_tension, young_modulus,
                                     bending_modulus, poisson, radius, surface_tension_b,
                                     law, mooney_rivlin_psi,
                                     parameter_units (JSON), tension_scale, converged,
                                     message, warnings (array of str)
        height, contact_radius, contact_angle, ..., min_tension     scalars (0-d datasets)
        lambda_s_range, lambda_phi_range                           (min, max), shape (2,)
        energy/{stretching, bending, surface}
        dimensionless/{reduced_sigma, reduced_surface_tension, reduced_bending}
        solver/{residual_norm, iterations, continuation_steps, n_segments}
        contour/{s0, r, z, psi, tau_s, tau_phi, m_s, q, lambda_s, lambda_phi, kappa_s}
                                  shape (N,), lower apex to upper apex
    /solution_001 ...

Under gravity a solution group also has the attributes gravity, density_lower,
density_upper, density_inside, the scalars meniscus_depth, meniscus_angle,
bond_number_capillary, bond_number_elastic, body_force, gravitational_energy,
and the meniscus profile meniscus/{r, z} (m), outwards from the contact line.

A quantity the model does not have (contact_angle of a shell, edge_curvature
of a kinked model) has no dataset. A failed solution has NaN scalars and no
contour group; its ``converged`` attribute is False and ``message`` says why.
"""

from __future__ import annotations

import json
from dataclasses import asdict, is_dataclass
from typing import Iterable

import numpy as np

from .records import (GRAVITY_SCALARS, SCALARS, TEXT_PARAMETERS, contour_units, parameter_units, scalar_quantities,
                      tension_scale_name, unit_name)
from capsule_elastometry.io.atomic import write_atomically
from capsule_elastometry.io.provenance import provenance_attributes
from capsule_elastometry.shape.solution import ShapeSolution

GROUP_PREFIX = "solution_"
#: groups of arrays along a profile (read as arrays, not as scalars)
PROFILES = ("contour/", "meniscus/")


def write_solutions_hdf5(path, solutions: Iterable[ShapeSolution], command_line: str | None = None,
                         settings=None) -> None:
    """Write solutions to a new HDF5 file, one group per solution, atomically.

    Parameters
    ----------
    path : str or path-like
        File to create (an existing file is replaced only once the new one is complete).
    solutions : iterable of ShapeSolution
        Stored in order as ``solution_000``, ``solution_001``, ...
    command_line : str, optional
        Recorded as the root attribute ``command_line``.
    settings : SolverSettings, optional
        Recorded as the root attribute ``solver_settings`` (JSON; null if not given).
    """
    import h5py

    solutions = list(solutions)
    settings_text = json.dumps(asdict(settings) if is_dataclass(settings) else settings, sort_keys=True)
    inputs = json.dumps({"parameters": [s.parameters.as_dict() for s in solutions], "settings": settings_text},
                        sort_keys=True)

    def write(temporary):
        with h5py.File(temporary, "w") as file:
            file.attrs.update(provenance_attributes(command_line, inputs))
            file.attrs["n_solutions"] = len(solutions)
            file.attrs["solver_settings"] = settings_text
            for index, solution in enumerate(solutions):
                _write_solution(file.create_group(f"{GROUP_PREFIX}{index:03d}"), solution)

    write_atomically(path, write)


def read_solutions_hdf5(path) -> list[dict]:
    """Read a file from `write_solutions_hdf5` back, one dict per solution in order.

    Each dict has the keys model, parameters, converged, message, warnings, the
    scalars (absent ones None, energy/dimensionless/solver as dicts, the stretch
    ranges as (min, max) tuples), contour (field -> ndarray, or None after a
    failure), under gravity meniscus (r, z -> ndarray, or None), and units
    (dataset name -> unit, with the same nesting).
    """
    import h5py

    with h5py.File(path, "r") as file:
        names = sorted((name for name in file if name.startswith(GROUP_PREFIX)),
                       key=lambda name: int(name[len(GROUP_PREFIX):]))
        return [_read_solution(file[name]) for name in names]


def _write_solution(group, solution: ShapeSolution) -> None:
    import h5py

    parameters = solution.parameters
    for name, value in parameters.as_dict().items():
        group.attrs[name] = value if name in TEXT_PARAMETERS else float(value)
    group.attrs["parameter_units"] = json.dumps(parameter_units(parameters.has_gravity))
    group.attrs["tension_scale"] = tension_scale_name(parameters.model)
    group.attrs["converged"] = bool(solution.success)
    group.attrs["message"] = str(solution.message)
    group.attrs["warnings"] = np.array(list(solution.warnings), dtype=h5py.string_dtype())
    for name, (value, unit) in scalar_quantities(solution).items():
        if value is not None:
            group.create_dataset(name, data=np.asarray(value)).attrs["units"] = unit
    if solution.contour is not None:
        units = contour_units()
        for name, values in solution.contour.as_dict().items():
            group.create_dataset(f"contour/{name}", data=np.asarray(values, dtype=float)).attrs["units"] = units[name]
    if solution.meniscus is not None:
        for name in ("r", "z"):
            data = np.asarray(getattr(solution.meniscus, name), dtype=float)
            group.create_dataset(f"meniscus/{name}", data=data).attrs["units"] = unit_name((1, 0))


def _read_solution(group) -> dict:
    parameters = {name: _text(group.attrs[name]) for name in TEXT_PARAMETERS if name in group.attrs}
    parameters.update({name: float(group.attrs[name]) for name in parameter_units(gravity=True)
                       if name in group.attrs})
    record = {
        "model": parameters["model"],
        "parameters": parameters,
        "converged": bool(group.attrs["converged"]),
        "message": str(group.attrs["message"]),
        "warnings": [_text(warning) for warning in group.attrs["warnings"]],
    }
    scalars = SCALARS + GRAVITY_SCALARS if "gravity" in group.attrs else SCALARS
    record.update({name.split("/")[0]: None for name, _, _ in scalars if "/" not in name})
    units = {}
    for name, dataset in _datasets(group):
        if name.startswith(PROFILES):
            continue
        _set(record, name, _value(dataset[()]))
        _set(units, name, _text(dataset.attrs["units"]))
    for profile in ("contour", "meniscus") if "gravity" in group.attrs else ("contour",):
        record[profile] = None
        if profile in group:
            record[profile] = {name: group[profile][name][()] for name in group[profile]}
            units[profile] = {name: _text(group[profile][name].attrs["units"]) for name in group[profile]}
    record["units"] = units
    return record


def _datasets(group, prefix=""):
    """(relative name, dataset) of every dataset below ``group``."""
    import h5py

    for name, item in group.items():
        if isinstance(item, h5py.Dataset):
            yield prefix + name, item
        else:
            yield from _datasets(item, prefix + name + "/")


def _set(nested: dict, name: str, value) -> None:
    *groups, leaf = name.split("/")
    for part in groups:
        nested = nested.setdefault(part, {})
    nested[leaf] = value


def _value(data):
    array = np.asarray(data)
    if array.ndim == 1:
        return tuple(float(v) for v in array)
    if np.issubdtype(array.dtype, np.integer):
        return int(array)
    return float(array)


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)
