"""Study 3, Fig. wetting_exponent C: edge curvature kappa_s against E_B^(-1/2) sigma^(2/3) at gamma = 0.

Shells at gamma = 0 on the (E_B, sigma) grid of
`capsule_elastometry.studies.calibration` (its DEFAULT_SIGMAS and DEFAULT_BENDINGS),
one continuation sweep in sigma per E_B, and the least-squares line through
the origin kappa_s = c E_B^(-1/2) sigma^(2/3); C_E = c^2 is printed next to the
paper's 40.9 (`theory.PAPER_CURVATURE_PREFACTOR`).

Why not call `calibration.measure_curvature_prefactor` directly: it solves its
grid serially in one process and raises on the first failed point, while a study
runs its sweeps on an executor and records failures. The study solves exactly the
same sweeps (one per E_B, the same sigma order and settings), fits the same line
over the converged points and returns the fit as calibration's own
`CurvaturePrefactorFit`; tests/test_studies.py checks that the two agree to the
last digit on the reduced grid.

Units: kappa_s in 1/R0, sigma in Y_2D, E_B in Y_2D R0^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from capsule_elastometry.shape import theory
from .calibration import DEFAULT_BENDINGS, DEFAULT_SIGMAS, CurvaturePrefactorFit
from capsule_elastometry.shape.parameters import ShapeParameters
from ._storage import BENDING, CURVATURE, NUMBER, TENSION, Dataset, pyplot, save_figure, write_study_hdf5
from ._sweeps import SweepTask, count_points, point_failures, run_sweeps

NAME = "edge-curvature"
DESCRIPTION = "edge curvature kappa_s vs E_B^(-1/2) sigma^(2/3) at gamma = 0, fitted prefactor (Fig. wetting_exponent C)"


@dataclass(frozen=True)
class EdgeCurvatureConfig:
    """Grid of the study: sigma/Y (increasing, one sweep per E_B) and E_B/(Y R0^2)."""

    sigmas: tuple = DEFAULT_SIGMAS
    bendings: tuple = DEFAULT_BENDINGS
    poisson: float = 0.5
    law: str = "hooke"
    mooney_rivlin_psi: float = 1.0
    settings: object = None

    @classmethod
    def reduced(cls) -> "EdgeCurvatureConfig":
        """A small grid for tests."""
        return cls(sigmas=(0.1, 0.4), bendings=(1e-3, 1e-2))


#: the study's config type, for generic code
Config = EdgeCurvatureConfig


@dataclass(frozen=True)
class EdgeCurvatureResult:
    """Edge curvatures and the fitted law.

    Attributes
    ----------
    config : EdgeCurvatureConfig
    curvatures : ndarray of shape (n_bendings, n_sigmas)
        kappa_s R0 (NaN where a point failed).
    fit : CurvaturePrefactorFit
        Fit over the converged points (prefactor NaN if none converged).
    failures : tuple of PointFailure
    """

    config: EdgeCurvatureConfig
    curvatures: np.ndarray
    fit: CurvaturePrefactorFit
    failures: tuple = ()
    skipped: tuple = ()

    @property
    def scaling_variable(self) -> np.ndarray:
        """E_B^(-1/2) sigma^(2/3) on the grid, shape (n_bendings, n_sigmas)."""
        return _scaling(self.fit.bendings, self.fit.sigmas)


def sweep_tasks(config: EdgeCurvatureConfig) -> list[SweepTask]:
    """One sweep in sigma per E_B, as in `calibration.measure_curvature_prefactor`."""
    return [SweepTask(f"shell, gamma = 0, E_B = {bending:g}",
                      ShapeParameters("shell", 0.0, surface_tension=0.0, young_modulus=1.0,
                                      bending_modulus=float(bending), poisson=config.poisson, law=config.law,
                                      mooney_rivlin_psi=config.mooney_rivlin_psi),
                      tuple(float(s) for s in config.sigmas), config.settings) for bending in config.bendings]


def total_points(config: EdgeCurvatureConfig) -> int:
    """Number of points (for a progress bar)."""
    return count_points(sweep_tasks(config))


def compute(config: EdgeCurvatureConfig | None = None, *, reduced: bool = False, executor=None,
            progress=None) -> EdgeCurvatureResult:
    """Solve the grid and fit the curvature law (parameters as in `shape_evolution.compute`)."""
    config = config or (EdgeCurvatureConfig.reduced() if reduced else EdgeCurvatureConfig())
    tasks = sweep_tasks(config)
    rows, failures = [], []
    for task, solutions in zip(tasks, run_sweeps(tasks, executor, progress)):
        rows.append([s.edge_curvature if s.success else np.nan for s in solutions])
        failures += point_failures(task.label, solutions)
    curvatures = np.array(rows, dtype=float).reshape(len(config.bendings), len(config.sigmas))
    return EdgeCurvatureResult(config, curvatures, fit_prefactor(config.sigmas, config.bendings, curvatures),
                               tuple(failures))


def fit_prefactor(sigmas, bendings, curvatures) -> CurvaturePrefactorFit:
    """Line through the origin of kappa_s against E_B^(-1/2) sigma^(2/3), over the finite curvatures.

    The same least-squares fit as `calibration.measure_curvature_prefactor`.
    """
    sigmas, bendings = np.asarray(sigmas, dtype=float), np.asarray(bendings, dtype=float)
    scaling = _scaling(bendings, sigmas)
    valid = np.isfinite(curvatures)
    denominator = np.sum(scaling[valid] ** 2)
    slope = float(np.sum(curvatures[valid] * scaling[valid]) / denominator) if valid.any() else np.nan
    local = bendings[:, None] * curvatures**2 / sigmas[None, :] ** (4.0 / 3.0)
    return CurvaturePrefactorFit(prefactor=slope**2, slope=slope, local_prefactors=local, sigmas=sigmas,
                                 bendings=bendings, curvatures=curvatures)


def _scaling(bendings, sigmas) -> np.ndarray:
    return np.asarray(bendings)[:, None] ** -0.5 * np.asarray(sigmas)[None, :] ** (2.0 / 3.0)


def prefactor_text(result: EdgeCurvatureResult) -> str:
    """One line: the fitted C_E next to the paper's."""
    fit = result.fit
    return (f"C_E = c^2 = {fit.prefactor:.4g} (fit through the origin, c = {fit.slope:.4g}); "
            f"paper: {theory.PAPER_CURVATURE_PREFACTOR}")


# ----------------------------------------------------------------------------- output

def datasets(result: EdgeCurvatureResult) -> tuple[dict, dict]:
    """(datasets, attributes): ``sigma`` (n_s,), ``bending`` (n_b,), ``edge_curvature``,
    ``scaling_variable``, ``local_prefactor`` (n_b, n_s), ``fit/{prefactor, slope,
    paper_prefactor}`` (scalars)."""
    fit = result.fit
    data = {
        "sigma": Dataset(fit.sigmas, TENSION, "interface load sigma/Y (columns)"),
        "bending": Dataset(fit.bendings, BENDING, "bending modulus E_B/(Y R0^2) (rows)"),
        "edge_curvature": Dataset(result.curvatures, CURVATURE, "kappa_s(l) R0; NaN where a point failed"),
        "scaling_variable": Dataset(result.scaling_variable, "Y_2D^(-5/6) R0^(-1)",
                                    "E_B^(-1/2) sigma^(2/3) in units Y = R0 = 1"),
        "local_prefactor": Dataset(fit.local_prefactors, NUMBER, "E_B kappa_s^2 / sigma^(4/3)"),
        "fit/prefactor": Dataset(fit.prefactor, NUMBER, "C_E = c^2 of eq. EBkappa1 (fit through the origin)"),
        "fit/slope": Dataset(fit.slope, NUMBER, "c in kappa_s = c E_B^(-1/2) sigma^(2/3)"),
        "fit/paper_prefactor": Dataset(theory.PAPER_CURVATURE_PREFACTOR, NUMBER, "the paper's C_E"),
    }
    return data, {}


def write_hdf5(result: EdgeCurvatureResult, path, command_line: str | None = None) -> None:
    """Write the study file (layout: `datasets`) atomically."""
    data, attributes = datasets(result)
    write_study_hdf5(path, NAME, DESCRIPTION, result.config, data, result.failures, result.skipped,
                     attributes, command_line)


def plot(result: EdgeCurvatureResult, path) -> None:
    """kappa_s against the scaling variable, linear (as the paper) and log-log; write a PNG atomically."""
    plt = pyplot()
    figure, axes = plt.subplots(1, 2, figsize=(13, 5.2))
    fit, scaling = result.fit, result.scaling_variable
    colours = plt.cm.viridis(np.linspace(0.0, 0.9, len(fit.bendings)))
    line = np.linspace(0.0, np.nanmax(scaling) * 1.05, 100)
    for axis in axes:
        for row, (bending, colour) in enumerate(zip(fit.bendings, colours)):
            axis.plot(scaling[row], result.curvatures[row], "o", color=colour, label=f"E_B/(Y R0^2) = {bending:g}")
        axis.plot(line, fit.slope * line, color="k", linewidth=1.2, label=f"fit: C_E = {fit.prefactor:.3g}")
        axis.plot(line, np.sqrt(theory.PAPER_CURVATURE_PREFACTOR) * line, color="0.5", linestyle="--",
                  linewidth=1.2, label=f"paper: C_E = {theory.PAPER_CURVATURE_PREFACTOR}")
        axis.set_xlabel("E_B^(-1/2) sigma^(2/3)   (units Y_2D = R0 = 1)")
        axis.set_ylabel("edge curvature kappa_s R0")
        axis.grid(alpha=0.3)
    axes[0].set_xlim(0, line[-1])
    axes[0].set_ylim(0, np.nanmax(result.curvatures) * 1.15)
    axes[0].set_title("(C) linear axes", loc="left")
    axes[1].set_xscale("log")
    axes[1].set_yscale("log")
    axes[1].set_xlim(np.nanmin(scaling) / 1.3, np.nanmax(scaling) * 1.3)
    axes[1].set_title("log-log (slope 1 = the scaling law)", loc="left")
    axes[0].legend(fontsize=8, loc="upper left")
    title = f"Edge curvature of shells at gamma = 0: {prefactor_text(result)}"
    if result.failures:
        title += f"\n{len(result.failures)} point(s) did not converge (not drawn, not fitted)"
    figure.suptitle(title)
    figure.tight_layout()
    save_figure(figure, path)
