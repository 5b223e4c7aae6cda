"""Study 2, Fig. wetting_exponent A, B: contact angle and height against sigma/gamma.

Numerical lenses in three regimes of gamma/Y: fluid (10), crossover (1) and
elastic (0.1); membranes (filled dots) in all three, shells with E_B = 1e-3
(open squares) in the crossover and elastic regimes, as in the paper, and the
liquid model itself (the Laplace-Young lens, small dots). Lines: the liquid-lens
formula (eqs. wetting-angle, wetting-height) and cap theory (eq. cap-theory)
for each regime. Shells have no sharp contact angle: their angle is the
effective one from the height, cos(theta_eff) = 2 (1 - h^3) / (2 + h^3).

One continuation sweep in sigma per (model, regime). Units: sigma and gamma in
Y_2D (liquid model: in gamma), heights in R0, angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from capsule_elastometry.shape import theory
from capsule_elastometry.shape.parameters import ShapeParameters
from ._storage import ANGLE, LENGTH, NUMBER, TENSION, Dataset, pyplot, save_figure, write_study_hdf5
from ._sweeps import SweepTask, count_points, point_failures, run_sweeps

NAME = "contact-angle-height"
DESCRIPTION = "contact angle and height vs sigma/gamma in the fluid, crossover and elastic regimes (Fig. wetting_exponent A, B)"
#: gamma/Y of the liquid model's series (no Young's modulus: the fluid limit)
LIQUID = float("inf")
REGIME_NAMES = {10.0: "fluid", 1.0: "crossover", 0.1: "elastic", LIQUID: "liquid"}
REGIME_COLOURS = {10.0: "0.45", 1.0: "tab:purple", 0.1: "tab:red", LIQUID: "goldenrod"}


@dataclass(frozen=True)
class Series:
    """One sweep of the study: a model at one gamma/Y over sigma/gamma.

    Attributes
    ----------
    model : {'liquid', 'membrane', 'shell'}
    gamma : float
        gamma/Y (`LIQUID` for the liquid model, which is solved with gamma = 1).
    ratios : tuple of float
        sigma/gamma, increasing.
    """

    model: str
    gamma: float
    ratios: tuple


def _ratios(largest: float, count: int) -> tuple:
    return tuple(float(value) for value in np.geomspace(0.01, largest, count))


@dataclass(frozen=True)
class ContactAngleHeightConfig:
    """Grid of the study.

    Attributes
    ----------
    series : tuple of Series
        Each sweep; sigma/gamma reaches 1.95 in the fluid regime (complete
        wetting of the liquid lens at 2) and sigma/Y = 1 in the elastic one.
        The crossover shell stops at sigma/gamma = 2.5: beyond sigma/Y ~ 2.8
        its continuation stalls (observed: a point at 4 fails), while the
        membrane goes on to 4.
    bending : float
        E_B/(Y R0^2) of the shells.
    poisson : float
    law, mooney_rivlin_psi : str, float
        Stretching law of the elastic capsules (`shape.laws.LAWS`).
    settings : SolverSettings or None
    """

    series: tuple = (
        Series("liquid", LIQUID, _ratios(1.95, 16)),
        Series("membrane", 10.0, _ratios(1.95, 16)), Series("membrane", 1.0, _ratios(4.0, 16)),
        Series("membrane", 0.1, _ratios(10.0, 16)),
        Series("shell", 1.0, _ratios(2.5, 16)), Series("shell", 0.1, _ratios(10.0, 16)),
    )
    bending: float = 1e-3
    poisson: float = 0.5
    law: str = "hooke"
    mooney_rivlin_psi: float = 1.0
    settings: object = None

    @classmethod
    def reduced(cls) -> "ContactAngleHeightConfig":
        """A small grid for tests: one sweep per model, three points each."""
        return cls(series=(Series("liquid", LIQUID, (0.1, 1.0, 1.9)), Series("membrane", 1.0, (0.1, 1.0, 3.0)),
                           Series("shell", 0.1, (0.1, 1.0, 8.0))))


#: the study's config type, for generic code
Config = ContactAngleHeightConfig


@dataclass(frozen=True)
class SeriesResult:
    """Numbers of one series (arrays of shape (n,), NaN where a point failed).

    Attributes
    ----------
    series : Series
    contact_angle : ndarray
        theta = psi^-(l) in rad (liquid, membrane); theta_eff for shells.
    effective_contact_angle : ndarray
        theta_eff from the height, rad.
    height : ndarray
        h/R0.
    converged : ndarray of bool
    """

    series: Series
    contact_angle: np.ndarray
    effective_contact_angle: np.ndarray
    height: np.ndarray
    converged: np.ndarray


@dataclass(frozen=True)
class ContactAngleHeightResult:
    """The study's numbers: one `SeriesResult` per series, and the failed points."""

    config: ContactAngleHeightConfig
    series: tuple
    failures: tuple = ()
    skipped: tuple = ()


def series_label(series: Series) -> str:
    """E.g. ``"membrane, gamma/Y = 0.1 (elastic)"``."""
    if series.model == "liquid":
        return "liquid lens (Laplace-Young)"
    return f"{series.model}, gamma/Y = {series.gamma:g} ({REGIME_NAMES.get(series.gamma, 'other')})"


def sweep_tasks(config: ContactAngleHeightConfig) -> list[SweepTask]:
    """One sweep per series, sigma = (sigma/gamma) gamma."""
    tasks = []
    for series in config.series:
        if series.model == "liquid":
            base = ShapeParameters("liquid", 0.0, surface_tension=1.0, poisson=config.poisson)
            gamma = 1.0
        else:
            bending = config.bending if series.model == "shell" else 0.0
            base = ShapeParameters(series.model, 0.0, surface_tension=series.gamma, young_modulus=1.0,
                                   bending_modulus=bending, poisson=config.poisson, law=config.law,
                                   mooney_rivlin_psi=config.mooney_rivlin_psi)
            gamma = series.gamma
        tasks.append(SweepTask(series_label(series), base, tuple(r * gamma for r in series.ratios), config.settings))
    return tasks


def total_points(config: ContactAngleHeightConfig) -> int:
    """Number of points (for a progress bar)."""
    return count_points(sweep_tasks(config))


def compute(config: ContactAngleHeightConfig | None = None, *, reduced: bool = False, executor=None,
            progress=None) -> ContactAngleHeightResult:
    """Solve every series (parameters as in `shape_evolution.compute`)."""
    config = config or (ContactAngleHeightConfig.reduced() if reduced else ContactAngleHeightConfig())
    tasks = sweep_tasks(config)
    results, failures = [], []
    for series, task, solutions in zip(config.series, tasks, run_sweeps(tasks, executor, progress)):
        results.append(_series_result(series, solutions))
        failures += point_failures(task.label, solutions)
    return ContactAngleHeightResult(config, tuple(results), tuple(failures))


def _series_result(series: Series, solutions) -> SeriesResult:
    def values(name):
        return np.array([getattr(s, name) if s.success else np.nan for s in solutions], dtype=float)

    effective = values("effective_contact_angle")
    angle = effective if series.model == "shell" else values("contact_angle")
    return SeriesResult(series, angle, effective, values("height"), np.array([s.success for s in solutions]))


def lens_theory(ratios) -> tuple[np.ndarray, np.ndarray]:
    """(contact angle, height) of the liquid lens at sigma/gamma = ``ratios`` (< 2)."""
    ratios = np.asarray(ratios, dtype=float)
    return (np.asarray(theory.liquid_lens_contact_angle(ratios)), np.asarray(theory.liquid_lens_height(ratios)))


def cap_theory(ratios, gamma: float, poisson: float) -> tuple[np.ndarray, np.ndarray]:
    """(contact angle, height) of cap theory at sigma/gamma = ``ratios``; NaN beyond its lens limit."""
    heights = np.full(np.shape(ratios), np.nan)
    for index, ratio in enumerate(np.asarray(ratios, dtype=float)):
        try:
            heights[index] = theory.cap_theory_height(ratio * gamma, gamma, poisson)
        except ValueError:  # no lens beyond the h -> 0 limit: leave NaN
            pass
    angles = np.full_like(heights, np.nan)
    valid = np.isfinite(heights)
    angles[valid] = theory.cap_contact_angle(heights[valid])
    return angles, heights


# ----------------------------------------------------------------------------- output

def datasets(result: ContactAngleHeightResult) -> tuple[dict, dict]:
    """(datasets, group attributes) of the study file.

    Layout: ``series_<i>/{sigma_over_gamma, contact_angle, effective_contact_angle,
    height, converged, cap_theory_contact_angle, cap_theory_height}`` (attrs model,
    gamma_over_young, label); ``liquid_lens/{sigma_over_gamma, contact_angle, height}``.
    """
    data, attributes = {}, {}
    poisson = result.config.poisson
    for index, series_result in enumerate(result.series):
        series, group = series_result.series, f"series_{index}"
        ratios = np.asarray(series.ratios, dtype=float)
        data[f"{group}/sigma_over_gamma"] = Dataset(ratios, NUMBER, "interface load over surface tension")
        data[f"{group}/contact_angle"] = Dataset(series_result.contact_angle, ANGLE,
                                                 "contact angle psi^-(l); theta_eff for shells")
        data[f"{group}/effective_contact_angle"] = Dataset(series_result.effective_contact_angle, ANGLE,
                                                           "theta_eff from the height")
        data[f"{group}/height"] = Dataset(series_result.height, LENGTH, "height h of the upper apex")
        data[f"{group}/converged"] = Dataset(series_result.converged, NUMBER, "point converged")
        if series.model != "liquid":
            angle, height = cap_theory(ratios, series.gamma, poisson)
            data[f"{group}/cap_theory_contact_angle"] = Dataset(angle, ANGLE, "cap theory, eq. cap-theory")
            data[f"{group}/cap_theory_height"] = Dataset(height, LENGTH, "cap theory, eq. cap-theory")
        attributes[group] = {"model": series.model, "gamma_over_young": series.gamma, "label": series_label(series),
                             "gamma_units": TENSION}
    ratios = _lens_line()
    angle, height = lens_theory(ratios)
    data["liquid_lens/sigma_over_gamma"] = Dataset(ratios, NUMBER, "sigma/gamma")
    data["liquid_lens/contact_angle"] = Dataset(angle, ANGLE, "liquid lens, eq. wetting-angle")
    data["liquid_lens/height"] = Dataset(height, LENGTH, "liquid lens, eq. wetting-height")
    return data, attributes


def _lens_line() -> np.ndarray:
    return np.concatenate([np.geomspace(0.005, 1.9, 120), np.linspace(1.9, 1.99999, 40)[1:]])


def write_hdf5(result: ContactAngleHeightResult, path, command_line: str | None = None) -> None:
    """Write the study file (layout: `datasets`) atomically."""
    data, attributes = datasets(result)
    write_study_hdf5(path, NAME, DESCRIPTION, result.config, data, result.failures, result.skipped,
                     attributes, command_line)


def plot(result: ContactAngleHeightResult, path) -> None:
    """Panels (A) contact angle and (B) height against sigma/gamma (log axis); write a PNG atomically."""
    plt = pyplot()
    figure, axes = plt.subplots(1, 2, figsize=(13, 5.2))
    ratios = _lens_line()
    for axis, column in zip(axes, (0, 1)):
        axis.plot(ratios, lens_theory(ratios)[column], color=REGIME_COLOURS[LIQUID], linewidth=2.2,
                  label="liquid lens, eqs. wetting-angle/-height")
    largest = max(max(s.series.ratios) for s in result.series)
    for gamma in sorted({s.series.gamma for s in result.series if s.series.model != "liquid"}, reverse=True):
        line = np.geomspace(0.005, largest * 1.2, 200)
        theory_values = cap_theory(line, gamma, result.config.poisson)
        for axis, column in zip(axes, (0, 1)):
            axis.plot(line, theory_values[column], color=REGIME_COLOURS.get(gamma, "k"), linewidth=1.2,
                      label=f"cap theory, gamma/Y = {gamma:g}")
    for series_result in result.series:
        for axis, values in zip(axes, (series_result.contact_angle, series_result.height)):
            _draw_points(axis, series_result.series, values)
    _finish(axes, result)
    save_figure(figure, path)


def _draw_points(axis, series: Series, values) -> None:
    colour = REGIME_COLOURS.get(series.gamma, "k")
    style = {"liquid": dict(marker=".", markersize=7, color="saddlebrown", linestyle="none"),
             "membrane": dict(marker="o", markersize=5, color=colour, linestyle="none"),
             "shell": dict(marker="s", markersize=7, markerfacecolor="none", markeredgecolor=colour,
                           linestyle="none", markeredgewidth=1.3)}[series.model]
    axis.plot(series.ratios, values, label=series_label(series), **style)


def _finish(axes, result) -> None:
    axes[0].set_ylabel("contact angle theta [rad] (shells: theta_eff)")
    axes[1].set_ylabel("height h / R0")
    for axis, letter in zip(axes, "AB"):
        axis.set_xscale("log")
        axis.set_xlabel("sigma / gamma")
        axis.set_title(f"({letter})", loc="left")
        axis.grid(alpha=0.3)
    axes[0].set_ylim(bottom=0)
    axes[1].set_ylim(0, 1.05)
    handles, labels = axes[0].get_legend_handles_labels()
    axes[1].legend(handles, labels, fontsize=8, loc="lower left")
    title = f"Contact angle and height of symmetric lenses (shells: E_B/(Y R0^2) = {result.config.bending:g})"
    if result.failures:
        title += f"\n{len(result.failures)} point(s) did not converge (not drawn)"
    axes[0].figure.suptitle(title)
    axes[0].figure.tight_layout()
