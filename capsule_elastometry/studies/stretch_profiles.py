"""Study 5, Fig. lambdas: stretch profiles lambda_s and lambda_phi along the contour.

Membrane (E_B = 0) and shell (E_B = 1e-3) in the elastic (gamma/Y = 0.1) and
crossover (gamma/Y = 1) regimes for several tensile sigma/Y, symmetric case.
Profiles run along the rest arc length s0 from the lower apex (0) to the upper
apex (pi R0); the contact line is at s0 = pi R0 / 2. One continuation sweep in
sigma per (model, gamma).

Units: s0 in R0, stretches dimensionless, sigma and gamma in Y_2D.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from capsule_elastometry.shape.parameters import ShapeParameters
from ._storage import NUMBER, TENSION, Dataset, contour_datasets, pyplot, save_figure, write_study_hdf5
from ._sweeps import SweepTask, count_points, point_failures, run_sweeps

NAME = "stretch-profiles"
DESCRIPTION = "stretch profiles lambda_s, lambda_phi along the contour (Fig. lambdas)"
MODELS = ("membrane", "shell")
CONTOUR_FIELDS = ("s0", "lambda_s", "lambda_phi")
#: colour maps of the regimes, as in the paper: red elastic, purple crossover
REGIME_MAPS = {0.1: "Reds", 1.0: "Purples"}


@dataclass(frozen=True)
class StretchProfilesConfig:
    """Grid of the study: tensile sigma/Y (increasing), gamma/Y regimes, shell E_B/(Y R0^2)."""

    sigmas: tuple = (0.25, 0.5, 0.75, 1.0)
    gammas: tuple = (0.1, 1.0)
    bending: float = 1e-3
    poisson: float = 0.5
    law: str = "hooke"
    mooney_rivlin_psi: float = 1.0
    settings: object = None

    @classmethod
    def reduced(cls) -> "StretchProfilesConfig":
        """A small grid for tests."""
        return cls(sigmas=(0.5, 1.0))


#: the study's config type, for generic code
Config = StretchProfilesConfig


@dataclass(frozen=True)
class StretchProfile:
    """One converged (or failed) point: arrays of shape (N,), empty after a failure."""

    model: str
    gamma: float
    sigma: float
    converged: bool
    s0: np.ndarray
    lambda_s: np.ndarray
    lambda_phi: np.ndarray


@dataclass(frozen=True)
class StretchProfilesResult:
    """All profiles, in the order model, gamma, sigma; and the failed points."""

    config: StretchProfilesConfig
    profiles: tuple
    failures: tuple = ()
    skipped: tuple = ()

    def select(self, model: str, gamma: float) -> list[StretchProfile]:
        """The profiles of one model and regime, in sigma order."""
        return [p for p in self.profiles if p.model == model and p.gamma == gamma]


def sweep_tasks(config: StretchProfilesConfig) -> list[SweepTask]:
    """One sweep in sigma per (model, gamma)."""
    return [SweepTask(f"{model}, gamma/Y = {gamma:g}",
                      ShapeParameters(model, 0.0, surface_tension=float(gamma), young_modulus=1.0,
                                      bending_modulus=config.bending if model == "shell" else 0.0,
                                      poisson=config.poisson, law=config.law,
                                      mooney_rivlin_psi=config.mooney_rivlin_psi),
                      tuple(float(s) for s in config.sigmas), config.settings)
            for model in MODELS for gamma in config.gammas]


def total_points(config: StretchProfilesConfig) -> int:
    """Number of points (for a progress bar)."""
    return count_points(sweep_tasks(config))


def compute(config: StretchProfilesConfig | None = None, *, reduced: bool = False, executor=None,
            progress=None) -> StretchProfilesResult:
    """Solve the profiles (parameters as in `shape_evolution.compute`)."""
    config = config or (StretchProfilesConfig.reduced() if reduced else StretchProfilesConfig())
    tasks = sweep_tasks(config)
    profiles, failures = [], []
    for task, solutions in zip(tasks, run_sweeps(tasks, executor, progress)):
        profiles += [_profile(solution) for solution in solutions]
        failures += point_failures(task.label, solutions)
    return StretchProfilesResult(config, tuple(profiles), tuple(failures))


def _profile(solution) -> StretchProfile:
    parameters, contour = solution.parameters, solution.contour
    arrays = [np.empty(0)] * 3 if contour is None else [getattr(contour, name) for name in CONTOUR_FIELDS]
    return StretchProfile(parameters.model, parameters.surface_tension, parameters.sigma, bool(solution.success),
                          *arrays)


# ----------------------------------------------------------------------------- output

def datasets(result: StretchProfilesResult) -> tuple[dict, dict]:
    """(datasets, attributes): ``profile_<i>/{s0, lambda_s, lambda_phi}`` per converged point
    (attrs model, gamma, sigma, bending); ``sigma``, ``gamma`` (the grid), and
    ``summary/{model, gamma, sigma, converged, lambda_s_max, lambda_phi_max}`` (one per point)."""
    config = result.config
    data = {"sigma": Dataset(np.asarray(config.sigmas, float), TENSION, "interface loads sigma/Y"),
            "gamma": Dataset(np.asarray(config.gammas, float), TENSION, "surface tensions gamma/Y")}
    attributes = {}
    for index, profile in enumerate(result.profiles):
        group = f"profile_{index:02d}"
        if profile.converged:
            data.update(contour_datasets(group, profile, CONTOUR_FIELDS))
            attributes[group] = {"model": profile.model, "gamma": profile.gamma, "sigma": profile.sigma,
                                 "bending": config.bending if profile.model == "shell" else 0.0,
                                 "parameter_units": "Y_2D (gamma, sigma), Y_2D R0^2 (bending)"}
    data.update(_summary(result.profiles))
    return data, attributes


def _summary(profiles) -> dict:
    def largest(name):
        return np.array([getattr(p, name).max() if p.converged else np.nan for p in profiles])

    return {
        "summary/model": Dataset(np.array([p.model for p in profiles], dtype=object), "text", "model"),
        "summary/gamma": Dataset(np.array([p.gamma for p in profiles]), TENSION, "gamma/Y"),
        "summary/sigma": Dataset(np.array([p.sigma for p in profiles]), TENSION, "sigma/Y"),
        "summary/converged": Dataset(np.array([p.converged for p in profiles]), NUMBER, "point converged"),
        "summary/lambda_s_max": Dataset(largest("lambda_s"), NUMBER, "largest meridional stretch"),
        "summary/lambda_phi_max": Dataset(largest("lambda_phi"), NUMBER, "largest hoop stretch"),
    }


def write_hdf5(result: StretchProfilesResult, path, command_line: str | None = None) -> None:
    """Write the study file (layout: `datasets`) atomically."""
    data, attributes = datasets(result)
    write_study_hdf5(path, NAME, DESCRIPTION, result.config, data, result.failures, result.skipped,
                     attributes, command_line)


def plot(result: StretchProfilesResult, path) -> None:
    """Panels A-D: lambda_s and lambda_phi (columns) of membrane and shell (rows); write a PNG atomically."""
    plt = pyplot()
    config = result.config
    figure, axes = plt.subplots(2, 2, figsize=(14, 8.5), sharex=True)
    for row, model in enumerate(MODELS):
        for gamma in config.gammas:
            profiles = result.select(model, gamma)
            shades = plt.get_cmap(REGIME_MAPS.get(gamma, "Greys"))(np.linspace(0.45, 1.0, len(profiles)))
            for profile, shade in zip(profiles, shades):
                if profile.converged:
                    for column, name in enumerate(("lambda_s", "lambda_phi")):
                        axes[row, column].plot(profile.s0, getattr(profile, name), color=shade, linewidth=1.4,
                                               label=f"gamma/Y = {gamma:g}, sigma/Y = {profile.sigma:g}")
        bending = f"E_B = {config.bending:g}" if model == "shell" else "E_B = 0"
        for column, (name, letter) in enumerate((("lambda_s", "AC"), ("lambda_phi", "BD"))):
            axis = axes[row, column]
            axis.axvline(np.pi / 2, color="0.6", linestyle=":", linewidth=1)
            axis.axhline(1.0, color="0.8", linewidth=0.8)
            axis.set_title(f"({letter[row]}) {model} ({bending}): {name}", loc="left")
            axis.set_ylabel(name)
            axis.grid(alpha=0.3)
    for axis in axes[1]:
        axis.set_xlabel("rest arc length s0 / R0 (lower apex 0, contact line pi/2, upper apex pi)")
        axis.set_xlim(0, np.pi)
    handles, labels = axes[0, 1].get_legend_handles_labels()
    figure.legend(handles, labels, fontsize=9, loc="center right")
    title = "Stretch profiles, symmetric case"
    if result.failures:
        title += f"; {len(result.failures)} point(s) did not converge (not drawn)"
    figure.suptitle(title)
    figure.tight_layout(rect=(0, 0, 0.8, 1))
    save_figure(figure, path)
