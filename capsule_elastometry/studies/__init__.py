"""The paper's parameter studies, regenerated: data (HDF5) and figures (PNG).

Each study is a module with the same small interface:

- ``NAME``, ``DESCRIPTION``; a frozen config dataclass ``Config`` (full grid by default,
  ``Config.reduced()`` a small grid for tests);
- ``compute(config=None, *, reduced=False, executor=None, progress=None)`` ->
  a frozen result dataclass (arrays, ``failures`` as `PointFailure` records,
  ``skipped`` rows with their reason); the sweeps run on ``executor`` (any
  `concurrent.futures.Executor`; None: serially) and give the same numbers either way;
- ``total_points(config)`` (progress-bar length), ``datasets(result)`` (what the
  HDF5 file holds), ``write_hdf5(result, path)``, ``plot(result, path)``.

==========================  ===================================================
name                        study
==========================  ===================================================
shape-evolution             shapes for sigma/Y = -1..1, membrane and shell, and the asymmetric
                            row gamma_A/gamma_B = 1 ... 10 at sigma/Y = 1 (Fig. num-solA)
contact-angle-height        theta and h vs sigma/gamma, three regimes (Fig. wetting_exponent A, B)
edge-curvature              kappa_s vs E_B^(-1/2) sigma^(2/3), fitted C_E (Fig. wetting_exponent C)
adsorption-energy           (dE_soft - dE_hard)/dE_hard vs E_B (Fig. adsorption)
stretch-profiles            lambda_s, lambda_phi along the contour (Fig. lambdas)
==========================  ===================================================

`run_study` computes one study and writes ``NAME.png`` and ``NAME.h5`` into a
folder; the command line is ``capsule-study`` (cli/study.py).
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass

from ._sweeps import PointFailure, SweepTask, run_sweeps, solve_task, study_executor

__all__ = ["STUDIES", "PointFailure", "StudyOutput", "SweepTask", "default_config", "load_study", "run_study", "run_sweeps",
           "solve_task", "study_executor"]

#: study name -> module (imported on first use)
STUDIES = {
    "shape-evolution": "shape_evolution",
    "contact-angle-height": "contact_angle_height",
    "edge-curvature": "edge_curvature",
    "adsorption-energy": "adsorption_energy",
    "stretch-profiles": "stretch_profiles",
}


@dataclass(frozen=True)
class StudyOutput:
    """What `run_study` produced: the result object and the two files written."""

    name: str
    result: object
    plot_path: str
    hdf5_path: str


def load_study(name: str):
    """The module of study ``name`` (a key of `STUDIES`)."""
    if name not in STUDIES:
        raise ValueError(f"`name` must be one of {', '.join(STUDIES)}, got {name!r}")
    return importlib.import_module(f".{STUDIES[name]}", __name__)


def run_study(name: str, output_directory, *, reduced: bool = False, executor=None, progress=None,
              command_line: str | None = None, config=None) -> StudyOutput:
    """Compute study ``name`` and write ``NAME.png`` and ``NAME.h5`` (atomically) into ``output_directory``.

    Parameters
    ----------
    name : str
        A key of `STUDIES`.
    output_directory : str or path-like
        Existing directory.
    reduced : bool
        The small test grid instead of the full one (ignored if ``config`` is given).
    executor : concurrent.futures.Executor, optional
        Runs the independent sweeps; None: serially.
    progress : callable, optional
        progress(n): n more points finished.
    command_line : str, optional
        Recorded in the HDF5 file.
    config : optional
        The study's config object (overrides ``reduced``).
    """
    study = load_study(name)
    result = study.compute(config, reduced=reduced, executor=executor, progress=progress)
    plot_path = os.path.join(os.fspath(output_directory), f"{name}.png")
    hdf5_path = os.path.join(os.fspath(output_directory), f"{name}.h5")
    study.write_hdf5(result, hdf5_path, command_line)
    study.plot(result, plot_path)
    return StudyOutput(name, result, plot_path, hdf5_path)


def default_config(name: str, reduced: bool = False):
    """The config `run_study` uses for ``name``: the full grid, or the reduced one."""
    config_type = load_study(name).Config
    return config_type.reduced() if reduced else config_type()
