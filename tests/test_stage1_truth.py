"""Stage 1 tested against the truth across the parameter space (issue 11, part 5).

Shapes solved at known moduli (Y_2D = 1) at the corners and the middle of the grid
of benchmarks/fit_grid.py (`stage1_trials.POINTS`), their geometry given to
`estimate_moduli` with gamma given, every stage-1 value compared with the truth:

* against the error table of docs/fit_statistics.md, section 10 (read from the file,
  so the test enforces what the documentation prints). Those ranges were measured
  by benchmarks/stage1_grid.py with this code, at these points and 120 more; the
  independent checks beside them are the truth itself (the solver's input moduli),
  the eq.-eb identity between Y_2D, E_B and H, an independent minimisation of the
  discretised energy for the truth geometry, and the paper's closed forms
  re-derived here for cap theory;
* the cap-theory table of `estimates`' docstring, row by row, to its printed digits;
* the curvature prefactor's documented range (`theory.MEASURED_CURVATURE_PREFACTOR`),
  which bounds Y_2D and E_B from the rim curvature and a given thickness (eq. EBkappa).
"""

import functools
import math
import re
from pathlib import Path

import numpy as np
import pytest

from stage1_trials import (POINTS, POISSON, QUANTITIES, ROWS, exact_geometry, image_geometry, image_regime, regime,
                           stage1_errors)
from stage1_trials import solve as _solve

from capsule_elastometry.fitting import estimates
from capsule_elastometry.fitting.solver_table import solver_table
from capsule_elastometry.shape import theory
from capsule_elastometry.studies.calibration import measure_curvature_prefactor
from capsule_elastometry.studies.cap_theory_accuracy import cap_theory_errors

DOCS = Path(__file__).resolve().parents[1] / "docs" / "fit_statistics.md"
#: the columns of the documented table, in its order (E_B|H is not printed: it equals Y|H)
COLUMNS = QUANTITIES[:-1]
#: points of `POINTS` that the image test extracts (~1 s each): mostly gamma/Y <= 1 with a rim radius of
#: 5-50 px, where stage 1 from an image is useful, and one of each of a gamma-dominated membrane and a 1 px rim
IMAGE_POINTS = (("membrane", 0.3, 0.1, 0.0), ("membrane", 0.3, 1.0, 0.0), ("membrane", 1.0, 3.0, 0.0),
                ("shell", 0.3, 0.1, 1e-3), ("shell", 0.3, 1.0, 1e-3), ("shell", 1.0, 0.3, 3e-3),
                ("shell", 1.0, 0.0, 1e-2), ("shell", 1.0, 0.0, 1e-4))


solve = functools.lru_cache(maxsize=None)(_solve)


def _ids(points):
    return [f"{m}-s{s:g}-g{g:g}-b{b:g}" for m, s, g, b in points]


@pytest.fixture(scope="module")
def table():
    return solver_table(POISSON)


def documented_ranges(which):
    """{row: {quantity: (low, high)}} of table ``which`` (0: exact geometry, 1: images) of section 10."""
    text = DOCS.read_text(encoding="utf-8").split("## 10.", 1)[1].split("\n## ", 1)[0]
    tables = re.findall(r"^\| regime \|.*?(?=\n\n|\Z)", text, flags=re.S | re.M)
    ranges = {}
    for line in tables[which].splitlines()[2:]:
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        ranges[cells[0]] = {name: tuple(float(v) / 100 for v in cell.split(" to ")) for name, cell
                            in zip(COLUMNS, cells[2:]) if cell != "-"}
    return ranges


def assert_within(errors, ranges, label):
    """Every finite error within its documented range, widened by the margin below; and every one documented.

    Margin: 2% of the range's largest magnitude plus 0.1 percentage point. The ranges
    are the benchmark's extremes over these points rounded outward, so the margin only
    has to cover the solver's last digits, which differ between machines and which the
    ill-conditioned rows (gamma/Y > 1: h within 1e-2 of the sphere's) amplify ~1e3 fold.
    """
    for name in COLUMNS:
        if not math.isfinite(errors[name]):
            continue
        assert name in ranges, f"{label}: stage 1 gives {name} ({errors[name]:+.2%}) but the table documents none"
        low, high = ranges[name]
        margin = 0.02 * max(abs(low), abs(high)) + 1e-3
        assert low - margin <= errors[name] <= high + margin, \
            f"{label}: {name} error {errors[name]:+.2%} outside the documented {low:+.1%} .. {high:+.1%}"


# ------------------------------------------------------------------------ the error table


@pytest.mark.parametrize("point", POINTS, ids=_ids(POINTS))
def test_exact_geometry_errors_are_documented(point, table):
    solution = solve(point)
    assert solution.success, solution.message
    errors = stage1_errors(exact_geometry(solution), point, table)
    row = regime(point, errors)
    print(point, row, {name: f"{errors[name]:+.2%}" for name in COLUMNS if math.isfinite(errors[name])})
    assert_within(errors, documented_ranges(0)[row], f"{point} [{row}]")
    if math.isfinite(errors["thickness"]):
        # eq. eb, H = sqrt(12 (1 - nu^2) E_B / Y_2D), an identity of the three reported values (1e-9: rounding)
        implied = math.sqrt((1 + errors["bending"]) / (1 + errors["young_table" if "table" in errors["method"]
                                                                 else "young_cap"])) - 1
        assert errors["thickness"] == pytest.approx(implied, rel=1e-9, abs=1e-12)
    if math.isfinite(errors["young_given_thickness"]):
        # with the true H, Y_2D = 12 (1 - nu^2) E_B / H^2 makes both errors equal (1e-9: rounding)
        assert errors["bending_given_thickness"] == pytest.approx(errors["young_given_thickness"], rel=1e-9)


def test_every_row_of_the_table_is_reached():
    # the points spread over all regimes the table documents, so none of its rows goes untested
    rows = set()
    for point in POINTS:
        solution = solve(point)
        rows.add(regime(point, stage1_errors(exact_geometry(solution), point, solver_table(POISSON))))
    assert rows == set(ROWS) == set(documented_ranges(0))


#: shells beyond the table's E_B/(Y R0^2) = 1e-2 that the table reaches in sigma (at sigma/Y = 1.8 it does not:
#: Y_2D is cap theory's there and E_B comes from eq. EBkappa1, unclipped)
BEYOND_TABLE = [p for p in POINTS if p[0] == "shell" and p[3] > 1e-2 and p[1] < 1.8]


@pytest.mark.parametrize("point", BEYOND_TABLE, ids=_ids(BEYOND_TABLE))
def test_bending_beyond_the_table_is_a_lower_bound(point, table):
    # estimates warns "E_B is a lower bound there" when E_B/(Y R0^2) reaches the table's edge 1e-2
    solution = solve(point)
    estimate = estimates.estimate_moduli(exact_geometry(solution), point[1], gamma=point[2], table=table)
    assert "solver table" in estimate.young_modulus.method
    assert any("lower bound" in warning for warning in estimate.warnings)
    assert estimate.reduced_bending.value * estimate.young_modulus.value < point[3]


@pytest.mark.parametrize("point", IMAGE_POINTS, ids=_ids(IMAGE_POINTS))
def test_image_geometry_errors_are_documented(point, table):
    solution = solve(point)
    contour = image_geometry(solution, seed=POINTS.index(point))
    assert contour.success, contour.message
    errors = stage1_errors(contour, point, table)
    row = image_regime(point, errors, solution)
    print(point, row, {name: f"{errors[name]:+.2%}" for name in COLUMNS if math.isfinite(errors[name])})
    assert_within(errors, documented_ranges(1)[row], f"image of {point} [{row}]")


@pytest.mark.slow
def test_truth_geometry_agrees_with_independent_energy_minimisation(table):
    # the truth geometry comes from the shooting solver; an independent minimisation of the discretised
    # energy (tests/independent/discrete_energy.py) gives the same height and rim curvature within 1e-6
    # (its error estimate is ~1e-8), and stage 1 on it the same values within 1e-4 (the inversion's
    # sensitivity at this point is below 100)
    from independent.discrete_energy import minimise_symmetric_shell

    point = ("shell", 0.3, 0.1, 1e-3)
    solution = solve(point)
    independent = minimise_symmetric_shell(*point[1:], poisson=POISSON)
    assert independent["height"] == pytest.approx(solution.height, rel=1e-6)
    assert independent["edge_curvature"] == pytest.approx(solution.edge_curvature, rel=1e-6)
    geometry = exact_geometry(solution) | {"height_upper": independent["height"], "height_lower": math.nan,
                                           "edge_curvature": independent["edge_curvature"]}
    ours, theirs = stage1_errors(exact_geometry(solution), point, table), stage1_errors(geometry, point, table)
    for name in ("young_table", "bending", "young_given_thickness"):
        assert theirs[name] == pytest.approx(ours[name], abs=1e-4)


# ------------------------------------------------------------------ the cap-theory table


def _cap_theory_rows():
    """Rows of the table in `estimates`' docstring: (gamma/Y, sigma/gamma, h/R0, error in Y, error in h) as text."""
    number, signed = r"(\d+(?:\.\d+)?)", r"([+-]\d+(?:\.\d+)?)%"
    rows = re.findall(rf"^\s+{number}\s+{number}\s+(\d\.\d+)\s+{signed}\s+{signed}", estimates.__doc__, flags=re.M)
    assert len(rows) == 11, "the cap-theory table of the estimates docstring was not found whole"
    return rows


def _digits(text):
    return len(text.split(".")[1]) if "." in text else 0


def _paper_cap_theory_young(h, sigma, gamma, poisson=POISSON):
    """Y_2D of paper eq. cap-theory from eqs. cap-volume-constraint, wetting-angle, spherical-strains and
    constitutive-laws, written here from the paper and independently of `theory`."""
    radius = (2 / h**2 + h) / 3
    theta = math.acos(1 - h / radius)
    stretch_s, stretch_phi = 2 * theta * radius / math.pi, radius * math.sin(theta)
    elastic = (stretch_s - 1 + poisson * (stretch_phi - 1)) / ((1 - poisson**2) * stretch_phi)
    return (sigma / (2 * math.cos(theta)) - gamma) / elastic


def test_cap_theory_table_rows_to_their_printed_digits():
    rows = _cap_theory_rows()
    regimes = {}
    for gamma, ratio, *_ in rows:
        regimes.setdefault(float(gamma), []).append(float(ratio))
    measured = cap_theory_errors(regimes)
    for (gamma, ratio, height, young_error, height_error), (_, _, h, error) in zip(rows, measured):
        sigma = float(ratio) * float(gamma)
        label = f"gamma/Y {gamma}, sigma/gamma {ratio}"
        assert round(h, _digits(height)) == float(height), label
        assert round(100 * error, _digits(young_error)) == float(young_error), label
        cap_height = float(theory.cap_theory_height(sigma, float(gamma)))
        assert round(100 * (cap_height / h - 1), _digits(height_error)) == float(height_error), label
        # the closed forms, re-derived from the paper: Y_2D to rounding, and its height inverts to Y_2D = 1
        assert _paper_cap_theory_young(h, sigma, float(gamma)) == pytest.approx(1 + error, rel=1e-12), label
        assert _paper_cap_theory_young(cap_height, sigma, float(gamma)) == pytest.approx(1.0, rel=1e-9), label
        # the elastic tension adds to gamma's, so cap theory's height lies between the liquid lens of
        # gamma alone (paper eq. wetting-height, its Y_2D -> 0 limit; no lens at sigma >= 2 gamma) and the sphere
        lens = float(theory.liquid_lens_height(float(ratio))) if float(ratio) < 2 else 0.0
        assert lens < cap_height < 1, label


def test_cap_theory_for_a_shell_is_as_documented():
    # estimates' docstring: a shell at E_B/(Y R0^2) = 1e-3 errs alike, its printed range and the largest
    # relative difference of 1 + error from the membrane's row
    text = " ".join(estimates.__doc__.split())
    low, high, spread = (float(v) for v in re.search(
        r"shell at E_B/\(Y R0\^2\) = 1e-3 gives ([+-]\d+)% to ([+-]\d+)%, its 1 \+ error within (\d+)%", text).groups())
    membrane = cap_theory_errors()
    shell = cap_theory_errors(model="shell", bending=1e-3)
    shell_errors = np.array([row[3] for row in shell])
    ratios = (1 + shell_errors) / (1 + np.array([row[3] for row in membrane]))
    assert (round(100 * shell_errors.min()), round(100 * shell_errors.max())) == (low, high)
    assert math.ceil(100 * np.max(np.abs(ratios - 1))) == spread


# ---------------------------------------------------------------- the curvature prefactor


@pytest.fixture(scope="module")
def prefactor_grid():
    return measure_curvature_prefactor(poisson=POISSON)


def test_local_curvature_prefactor_range_is_as_documented(prefactor_grid):
    # theory.MEASURED_CURVATURE_PREFACTOR's comment: "The local value E_B kappa_s^2 / sigma^(4/3) runs from
    # 1.1 to 2.7 over that grid (1.26 at the smallest loads)", to its printed digits
    local = prefactor_grid.local_prefactors
    assert (round(local.min(), 1), round(local.max(), 1)) == (1.1, 2.7)
    assert round(prefactor_grid.small_load_prefactor, 2) == 1.26


@pytest.mark.parametrize("point", [p for p in POINTS if p[0] == "shell" and p[2] == 0 and p[1] <= 1 and p[3] <= 1e-2],
                         ids=_ids([p for p in POINTS if p[0] == "shell" and p[2] == 0 and p[1] <= 1
                                   and p[3] <= 1e-2]))
def test_thickness_path_error_follows_from_the_prefactor(point, table):
    # eq. EBkappa with C_E where the truth has the local L = E_B kappa_s^2 / sigma^(4/3) (Y_2D = 1):
    # Y_2D and E_B come out (C_E / L)^(3/4) times the truth, so on the prefactor's grid (gamma = 0,
    # sigma/Y <= 1, E_B/(Y R0^2) in 1e-4 .. 1e-2; L in [1.1, 2.7] by the test above) between
    # (C_E / 2.7)^(3/4) - 1 = -27% and (C_E / 1.1)^(3/4) - 1 = +44%, as section 10 states
    _, sigma, _, bending = point
    solution = solve(point)
    local = bending * solution.edge_curvature**2 / sigma ** (4 / 3)
    error = stage1_errors(exact_geometry(solution), point, table)["young_given_thickness"]
    assert error == pytest.approx((theory.MEASURED_CURVATURE_PREFACTOR / local) ** 0.75 - 1, rel=1e-9)
    bounds = [(theory.MEASURED_CURVATURE_PREFACTOR / value) ** 0.75 - 1 for value in (2.7, 1.1)]
    assert bounds[0] <= error <= bounds[1]
