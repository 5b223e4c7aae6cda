"""Study 4, Fig. adsorption: adsorption-energy enhancement against the bending modulus.

The enhancement (dE_soft - dE_hard) / dE_hard = dE_soft / dE_hard - 1 of a
shell over a hard sphere of the same size (dE_hard = -sigma pi R0^2, dE_soft of
eq. Esoft), against E_B/(Y R0^2) from 1e-4 (thin, hollow) to 10 (H ~ R0,
filled-particle-like), for several sigma/Y at gamma/Y = 0.1 as in the paper.
The membrane (E_B = 0), the thin-shell limit, is drawn as a dashed line per
sigma. One continuation sweep in sigma per E_B. (The paper's insets of example
shapes are not drawn.)

Units: sigma in Y_2D, E_B in Y_2D R0^2, energies in Y_2D R0^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from capsule_elastometry.shape.parameters import ShapeParameters
from ._storage import BENDING, ENERGY, NUMBER, TENSION, Dataset, pyplot, save_figure, write_study_hdf5
from ._sweeps import SweepTask, count_points, point_failures, run_sweeps

NAME = "adsorption-energy"
DESCRIPTION = "adsorption-energy enhancement (dE_soft - dE_hard)/dE_hard vs E_B at gamma/Y = 0.1 (Fig. adsorption)"


@dataclass(frozen=True)
class AdsorptionEnergyConfig:
    """Grid of the study: sigma/Y (increasing), E_B/(Y R0^2), gamma/Y; ``membrane`` adds E_B = 0."""

    sigmas: tuple = (0.1, 0.25, 0.5, 1.0)
    bendings: tuple = tuple(float(value) for value in np.geomspace(1e-4, 10.0, 11))
    gamma: float = 0.1
    poisson: float = 0.5
    law: str = "hooke"
    mooney_rivlin_psi: float = 1.0
    membrane: bool = True
    settings: object = None

    @classmethod
    def reduced(cls) -> "AdsorptionEnergyConfig":
        """A small grid for tests."""
        return cls(sigmas=(0.25, 1.0), bendings=(1e-3, 1e-1, 10.0))


#: the study's config type, for generic code
Config = AdsorptionEnergyConfig


@dataclass(frozen=True)
class AdsorptionEnergyResult:
    """Adsorption energies on the grid, arrays of shape (n_bendings, n_sigmas), NaN where a point failed.

    Attributes
    ----------
    config : AdsorptionEnergyConfig
    soft, hard : ndarray
        dE_soft and dE_hard = -sigma pi R0^2.
    membrane_soft : ndarray of shape (n_sigmas,)
        dE_soft of the membrane (E_B = 0); empty if not computed.
    failures : tuple of PointFailure
    """

    config: AdsorptionEnergyConfig
    soft: np.ndarray
    hard: np.ndarray
    membrane_soft: np.ndarray
    failures: tuple = ()
    skipped: tuple = ()

    @property
    def enhancement(self) -> np.ndarray:
        """(dE_soft - dE_hard) / dE_hard, shape (n_bendings, n_sigmas)."""
        return (self.soft - self.hard) / self.hard

    @property
    def membrane_enhancement(self) -> np.ndarray:
        """The same for the membrane, shape (n_sigmas,) (empty if not computed)."""
        if self.membrane_soft.size == 0:
            return self.membrane_soft
        return (self.membrane_soft - self.hard[0]) / self.hard[0]


def sweep_tasks(config: AdsorptionEnergyConfig) -> list[SweepTask]:
    """One sweep in sigma per E_B, then the membrane."""
    sigmas = tuple(float(s) for s in config.sigmas)
    tasks = [SweepTask(f"shell, E_B = {bending:g}", _base("shell", bending, config), sigmas, config.settings)
             for bending in config.bendings]
    if config.membrane:
        tasks.append(SweepTask("membrane, E_B = 0", _base("membrane", 0.0, config), sigmas, config.settings))
    return tasks


def _base(model, bending, config) -> ShapeParameters:
    return ShapeParameters(model, 0.0, surface_tension=config.gamma, young_modulus=1.0,
                           bending_modulus=float(bending), poisson=config.poisson, law=config.law,
                           mooney_rivlin_psi=config.mooney_rivlin_psi)


def total_points(config: AdsorptionEnergyConfig) -> int:
    """Number of points (for a progress bar)."""
    return count_points(sweep_tasks(config))


def compute(config: AdsorptionEnergyConfig | None = None, *, reduced: bool = False, executor=None,
            progress=None) -> AdsorptionEnergyResult:
    """Solve the grid (parameters as in `shape_evolution.compute`)."""
    config = config or (AdsorptionEnergyConfig.reduced() if reduced else AdsorptionEnergyConfig())
    tasks = sweep_tasks(config)
    soft, failures = [], []
    for task, solutions in zip(tasks, run_sweeps(tasks, executor, progress)):
        soft.append([s.adsorption_energy if s.success else np.nan for s in solutions])
        failures += point_failures(task.label, solutions)
    soft = np.array(soft, dtype=float).reshape(len(tasks), len(config.sigmas))
    hard = np.broadcast_to(-np.asarray(config.sigmas, float) * np.pi, (len(config.bendings), len(config.sigmas)))
    membrane = soft[-1] if config.membrane else np.empty(0)
    return AdsorptionEnergyResult(config, soft[:len(config.bendings)], np.array(hard), membrane, tuple(failures))


# ----------------------------------------------------------------------------- output

def datasets(result: AdsorptionEnergyResult) -> tuple[dict, dict]:
    """(datasets, attributes): ``sigma`` (n_s,), ``bending`` (n_b,), ``soft_adsorption_energy``,
    ``hard_adsorption_energy``, ``enhancement`` (n_b, n_s), ``membrane/{soft_adsorption_energy,
    enhancement}`` (n_s,)."""
    config = result.config
    data = {
        "sigma": Dataset(np.asarray(config.sigmas, float), TENSION, "interface load sigma/Y (columns)"),
        "bending": Dataset(np.asarray(config.bendings, float), BENDING, "bending modulus E_B/(Y R0^2) (rows)"),
        "soft_adsorption_energy": Dataset(result.soft, ENERGY, "dE_soft, eq. Esoft"),
        "hard_adsorption_energy": Dataset(result.hard, ENERGY, "dE_hard = -sigma pi R0^2"),
        "enhancement": Dataset(result.enhancement, NUMBER, "(dE_soft - dE_hard) / dE_hard"),
    }
    if result.membrane_soft.size:
        data["membrane/soft_adsorption_energy"] = Dataset(result.membrane_soft, ENERGY, "dE_soft of the membrane")
        data["membrane/enhancement"] = Dataset(result.membrane_enhancement, NUMBER, "membrane (E_B = 0)")
    return data, {"/": {"gamma_over_young": config.gamma}}


def write_hdf5(result: AdsorptionEnergyResult, path, command_line: str | None = None) -> None:
    """Write the study file (layout: `datasets`) atomically."""
    data, attributes = datasets(result)
    write_study_hdf5(path, NAME, DESCRIPTION, result.config, data, result.failures, result.skipped,
                     attributes, command_line)


def plot(result: AdsorptionEnergyResult, path) -> None:
    """Enhancement against E_B (log axis), one curve per sigma; write a PNG atomically."""
    plt = pyplot()
    config = result.config
    figure, axis = plt.subplots(figsize=(7.5, 5.2))
    colours = plt.cm.plasma(np.linspace(0.0, 0.85, len(config.sigmas)))
    for column, (sigma, colour) in enumerate(zip(config.sigmas, colours)):
        axis.plot(config.bendings, result.enhancement[:, column], "o-", color=colour, label=f"sigma/Y = {sigma:g}")
        if result.membrane_soft.size:
            axis.axhline(result.membrane_enhancement[column], color=colour, linestyle="--", linewidth=0.9)
    if result.membrane_soft.size:
        axis.plot([], [], "k--", linewidth=0.9, label="membrane (E_B = 0)")
    axis.set_xscale("log")
    axis.set_xlabel("bending modulus E_B / (Y_2D R0^2)")
    axis.set_ylabel("(dE_soft - dE_hard) / dE_hard")
    axis.set_ylim(bottom=0)
    axis.grid(alpha=0.3)
    axis.legend(fontsize=9, loc="upper right", bbox_to_anchor=(1.0, 0.92))
    title = f"Adsorption-energy enhancement of shells, gamma/Y = {config.gamma:g}"
    if result.failures:
        title += f"\n{len(result.failures)} point(s) did not converge (not drawn)"
    axis.set_title(title)
    figure.tight_layout()
    save_figure(figure, path)
