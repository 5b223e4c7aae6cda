"""Study 1, Fig. num-solA: shape evolutions of a membrane and a shell (E_B = 1e-3).

Upper (symmetric) row: sigma/Y from -1 (contractile, dumbbells) to 1 (extensile,
discus shapes) at gamma_A = gamma_B = gamma, gamma/Y = 0.1 by default (the
elastic regime, as in the paper's other figures). Each model is two
continuation sweeps out from the sphere, sigma >= 0 upwards and sigma < 0
downwards, so a contractile point that fails does not spoil the extensile ones.

Lower (asymmetric) row: gamma_A/gamma_B from 1 to 10 at sigma/Y = 1 with
gamma_B = gamma (so gamma_A - gamma_B <= 0.9 < sigma: the capsule adsorbs).
`solve_asymmetric_row` solves it with the asymmetric solver (contact line at
the free-energy minimum).

Units: lengths in R0, tensions in Y_2D, E_B in Y_2D R0^2.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_asymmetric
from ._storage import (LENGTH, NUMBER, TENSION, Dataset, contour_datasets, pyplot, save_figure,
                       write_study_hdf5)
from ._sweeps import SweepTask, count_points, point_failures, run_sweeps

NAME = "shape-evolution"
DESCRIPTION = "shape evolutions of a membrane and a shell, sigma/Y from -1 to 1 (Fig. num-solA)"
MODELS = ("membrane", "shell")
CONTOUR_FIELDS = ("s0", "r", "z", "psi", "kappa_s", "tau_s", "tau_phi")


@dataclass(frozen=True)
class ShapeEvolutionConfig:
    """Grid of the study (dimensionless: R0 = Y_2D = 1).

    Attributes
    ----------
    sigmas : tuple of float
        sigma/Y of the symmetric row, increasing.
    gamma : float
        gamma/Y (symmetric row; gamma_B of the asymmetric row).
    bending : float
        E_B/(Y R0^2) of the shell.
    poisson : float
    law, mooney_rivlin_psi : str, float
        Stretching law of the elastic capsules (`shape.laws.LAWS`).
    gamma_ratios : tuple of float
        gamma_A/gamma_B of the asymmetric row, increasing from 1.
    asymmetric_sigma : float
        sigma/Y of the asymmetric row.
    settings : SolverSettings or None
    """

    sigmas: tuple = (-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0)
    gamma: float = 0.1
    bending: float = 1e-3
    poisson: float = 0.5
    law: str = "hooke"
    mooney_rivlin_psi: float = 1.0
    gamma_ratios: tuple = (1.0, 2.0, 4.0, 6.0, 8.0, 10.0)
    asymmetric_sigma: float = 1.0
    settings: object = None

    @classmethod
    def reduced(cls) -> "ShapeEvolutionConfig":
        """A small grid for tests."""
        return cls(sigmas=(-0.5, 0.0, 0.5, 1.0), gamma_ratios=(1.0, 10.0))


#: the study's config type, for generic code
Config = ShapeEvolutionConfig


@dataclass(frozen=True)
class AsymmetricRowTask:
    """The asymmetric row of one model: gamma_A/gamma_B = ``ratios`` at fixed sigma."""

    label: str
    parameters: ShapeParameters
    ratios: tuple
    settings: object = None


@dataclass(frozen=True)
class ShapeEvolutionResult:
    """Solved shapes of the study.

    Attributes
    ----------
    config : ShapeEvolutionConfig
    solutions : dict of str -> tuple of ShapeSolution
        Model -> one solution per ``config.sigmas`` (failed ones included).
    asymmetric : dict of str -> tuple of ShapeSolution
        Model -> one solution per ``config.gamma_ratios``; empty while skipped.
    failures : tuple of PointFailure
    skipped : tuple of (label, reason)
        Rows not computed (the asymmetric row until its solver exists).
    """

    config: ShapeEvolutionConfig
    solutions: dict
    asymmetric: dict = field(default_factory=dict)
    failures: tuple = ()
    skipped: tuple = ()


def sweep_tasks(config: ShapeEvolutionConfig) -> list[SweepTask]:
    """Per model: sigma >= 0 upwards from the sphere, then sigma < 0 downwards."""
    sigmas = np.asarray(config.sigmas, dtype=float)
    tasks = []
    for model in MODELS:
        base = _base(model, config)
        tasks.append(SweepTask(f"{model}, sigma >= 0", base, tuple(np.sort(sigmas[sigmas >= 0])), config.settings))
        tasks.append(SweepTask(f"{model}, sigma < 0", base, tuple(np.sort(sigmas[sigmas < 0])[::-1]),
                               config.settings))
    return [task for task in tasks if task.sigmas]


def asymmetric_tasks(config: ShapeEvolutionConfig) -> list[AsymmetricRowTask]:
    """The asymmetric row, one task per model."""
    return [AsymmetricRowTask(f"{model}, asymmetric", dataclasses.replace(_base(model, config),
                                                                         sigma=config.asymmetric_sigma),
                              tuple(config.gamma_ratios), config.settings) for model in MODELS]


def total_points(config: ShapeEvolutionConfig) -> int:
    """Number of points (for a progress bar), the asymmetric row included."""
    return count_points(sweep_tasks(config)) + len(MODELS) * len(config.gamma_ratios)


def solve_asymmetric_row(task: AsymmetricRowTask, progress=None) -> list:
    """Solve gamma_A/gamma_B = task.ratios at fixed sigma (gamma_B = task.parameters.surface_tension).

    Returns one ShapeSolution per ratio (warm start stripped, failures kept),
    with ``surface_tension`` = gamma_A and ``surface_tension_b`` = gamma_B in its parameters. Each
    ratio is solved by the asymmetric solver's own continuation from gamma_A = gamma_B.
    """
    gamma_b = task.parameters.surface_tension
    solutions = []
    for ratio in task.ratios:
        parameters = dataclasses.replace(task.parameters, surface_tension=ratio * gamma_b, surface_tension_b=gamma_b)
        solution = solve_asymmetric(parameters, task.settings)
        solutions.append(dataclasses.replace(solution, warm_start=None, two_branch_start=None))
        if progress is not None:
            progress(1)
    return solutions


def compute(config: ShapeEvolutionConfig | None = None, *, reduced: bool = False, executor=None,
            progress=None) -> ShapeEvolutionResult:
    """Solve the study's shapes.

    Parameters
    ----------
    config : ShapeEvolutionConfig, optional
        Default: the full grid, or ``ShapeEvolutionConfig.reduced()`` if ``reduced``.
    reduced : bool
    executor : concurrent.futures.Executor, optional
        Runs the independent sweeps; None runs them serially.
    progress : callable, optional
        progress(n): n more points finished.
    """
    config = config or (ShapeEvolutionConfig.reduced() if reduced else ShapeEvolutionConfig())
    tasks = sweep_tasks(config)
    by_sigma = {model: {} for model in MODELS}
    failures = []
    for task, solutions in zip(tasks, run_sweeps(tasks, executor, progress)):
        by_sigma[task.parameters.model].update({s.parameters.sigma: s for s in solutions})
        failures += point_failures(task.label, solutions)
    solutions = {model: tuple(by_sigma[model][float(sigma)] for sigma in config.sigmas) for model in MODELS}
    asymmetric, skipped, asymmetric_failures = _asymmetric_row(config, executor, progress)
    return ShapeEvolutionResult(config, solutions, asymmetric, tuple(failures + asymmetric_failures), skipped)


def _asymmetric_row(config, executor, progress):
    tasks = asymmetric_tasks(config)
    rows = run_sweeps(tasks, executor, progress, worker=solve_asymmetric_row)
    failures = [failure for task, row in zip(tasks, rows) for failure in point_failures(task.label, row)]
    return {task.parameters.model: tuple(row) for task, row in zip(tasks, rows)}, (), failures


def _base(model: str, config: ShapeEvolutionConfig) -> ShapeParameters:
    bending = config.bending if model == "shell" else 0.0
    return ShapeParameters(model, 0.0, surface_tension=config.gamma, young_modulus=1.0, bending_modulus=bending,
                           poisson=config.poisson, law=config.law,
                           mooney_rivlin_psi=config.mooney_rivlin_psi)


# ----------------------------------------------------------------------------- output

def datasets(result: ShapeEvolutionResult) -> tuple[dict, dict]:
    """(datasets, group attributes) of the study file.

    Layout: ``sigma`` (n,); ``<model>/{height, contact_radius, min_tension, converged}`` (n,);
    ``<model>/profile_<i>/{s0, r, z, psi, kappa_s, tau_s, tau_phi}`` for each
    converged point i (attrs sigma, model); the same under ``asymmetric/`` with
    ``gamma_ratio`` once that row exists.
    """
    config = result.config
    data = {"sigma": Dataset(np.asarray(config.sigmas, float), TENSION, "interface load sigma/Y (symmetric row)")}
    attributes = {}
    for prefix, solutions, axis in _rows(result):
        data.update(_scalar_datasets(prefix, solutions))
        for index, solution in enumerate(solutions):
            group = f"{prefix}/profile_{index:02d}"
            data.update(contour_datasets(group, solution.contour, CONTOUR_FIELDS))
            if solution.contour is not None:
                attributes[group] = {"model": solution.parameters.model, axis[0]: axis[1][index]}
    if result.asymmetric:
        data["gamma_ratio"] = Dataset(np.asarray(config.gamma_ratios, float), NUMBER, "gamma_A / gamma_B")
    return data, attributes


def _rows(result):
    config = result.config
    for model in MODELS:
        yield model, result.solutions[model], ("sigma", np.asarray(config.sigmas, float))
        if model in result.asymmetric:
            yield f"asymmetric/{model}", result.asymmetric[model], ("gamma_ratio", np.asarray(config.gamma_ratios))


def _scalar_datasets(prefix, solutions):
    def values(name):
        return np.array([getattr(s, name) for s in solutions], dtype=float)

    return {
        f"{prefix}/height": Dataset(values("height"), LENGTH, "height of the upper apex above the interface"),
        f"{prefix}/contact_radius": Dataset(values("contact_radius"), LENGTH, "contact radius r(l)"),
        f"{prefix}/min_tension": Dataset(values("min_tension"), TENSION, "min(tau_s, tau_phi) along the contour"),
        f"{prefix}/converged": Dataset(np.array([s.success for s in solutions]), NUMBER, "point converged"),
    }


def write_hdf5(result: ShapeEvolutionResult, path, command_line: str | None = None) -> None:
    """Write the study file (layout: `datasets`) atomically."""
    data, attributes = datasets(result)
    write_study_hdf5(path, NAME, DESCRIPTION, result.config, data, result.failures, result.skipped,
                     attributes, command_line)


def plot(result: ShapeEvolutionResult, path) -> None:
    """Draw the shapes side by side, one strip per model and row, and write a PNG atomically."""
    plt = pyplot()
    config = result.config
    lower = 1.0 if result.asymmetric else 0.35
    figure, axes = plt.subplots(4, 1, figsize=(14, 5.5 + 4 * lower), height_ratios=(1, 1, lower, lower))
    for row, model in enumerate(MODELS):
        labels = [f"{sigma:+.2g}" for sigma in config.sigmas]
        _draw_strip(axes[row], result.solutions[model], labels, _load_colours(plt, config.sigmas),
                    f"{model}{', E_B = %g' % config.bending if model == 'shell' else ''}: "
                    f"symmetric, gamma/Y = {config.gamma:g}, sigma/Y =")
        asymmetric = result.asymmetric.get(model)
        title = f"{model}: asymmetric, sigma/Y = {config.asymmetric_sigma:g}, gamma_A/gamma_B ="
        if asymmetric:
            colours = plt.cm.viridis(np.linspace(0.0, 0.9, len(asymmetric)))
            _draw_strip(axes[2 + row], asymmetric, [f"{r:g}" for r in config.gamma_ratios], colours, title)
        else:
            _draw_note(axes[2 + row], title.rsplit(",", 1)[0], dict(result.skipped).get(f"{model}, asymmetric", ""))
    figure.suptitle("Shape evolutions (Fig. num-solA), lengths in R0"
                    + (f"; {len(result.failures)} point(s) did not converge (crossed boxes)" if result.failures else ""))
    figure.tight_layout()
    save_figure(figure, path)


def _load_colours(plt, sigmas):
    """Blue for contractile, red for extensile loads, darker with |sigma|; dark grey for sigma = 0."""
    largest = max(abs(float(sigma)) for sigma in sigmas) or 1.0
    return [(0.25, 0.25, 0.25, 1.0) if sigma == 0
            else plt.cm.coolwarm(0.5 + 0.5 * np.sign(sigma) * (0.4 + 0.6 * abs(sigma) / largest)) for sigma in sigmas]


def _draw_strip(axis, solutions, labels, colours, title) -> None:
    """Shapes side by side (both halves, interface stub), each labelled underneath."""
    spacing = 2.0 + max((2 * s.contact_radius for s in solutions if s.success), default=2.0) * 0.6
    for index, (solution, colour, label) in enumerate(zip(solutions, colours, labels)):
        centre = index * spacing
        axis.plot([centre - 0.45 * spacing, centre + 0.45 * spacing], [0, 0], color="0.6", linewidth=0.8)
        if solution.success:
            contour = solution.contour
            axis.plot(centre + contour.r, contour.z, color=colour, linewidth=1.6)
            axis.plot(centre - contour.r, contour.z, color=colour, linewidth=1.6)
        else:
            axis.plot([centre], [0], "x", color="k", markersize=14)
        axis.text(centre, -1.55, label, ha="center", va="top", fontsize=10)
    axis.set_xlim(-0.55 * spacing, (len(solutions) - 0.45) * spacing)
    axis.set_ylim(-1.95, 1.6)
    axis.set_aspect("equal")
    axis.axis("off")
    axis.set_title(title, fontsize=11, loc="left")


def _draw_note(axis, title, reason) -> None:
    axis.axis("off")
    axis.set_title(title, fontsize=11, loc="left")
    axis.text(0.5, 0.5, f"not computed: {reason}", ha="center", va="center", transform=axis.transAxes,
              fontsize=11, color="0.35", style="italic")
