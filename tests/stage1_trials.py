"""Stage 1 against the truth, shared by tests/test_stage1_truth.py and benchmarks/stage1_grid.py.

A point is a shape solved at known moduli (Y_2D = 1, units of R0 and Y_2D, gamma
given to stage 1). Its geometry is either the solver's own (`exact_geometry`: the
height, the depth below the interface and the rim curvature of the solution) or what
the extractor finds on an image of it drawn by the independent microscope model
(`image_geometry`). `stage1_errors` runs `estimate_moduli` on it and returns the
relative error of every stage-1 value against the truth; `regime` names the row of
the error table in docs/fit_statistics.md (section 10) the point belongs to.
"""

import math

import numpy as np

from independent.microscope import microscope_image

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.fitting.estimates import estimate_moduli
from capsule_elastometry.shape import ShapeParameters, solve_shape

POISSON = 0.5
#: the solver table's largest E_B / (Y_2D R0^2) (`solver_table.BENDINGS`); beyond it E_B is clipped
TABLE_BENDING = 1e-2
#: gamma / Y_2D above which the height is nearly the sphere's and Y_2D ill-determined by it
LARGE_GAMMA = 1.0
#: corners and middle of the grid of benchmarks/fit_grid.py, (model, sigma/Y, gamma/Y, E_B/(Y R0^2)):
#: sigma/Y 0.05 and 2, gamma/Y 0 and 10, E_B/(Y R0^2) 1e-4, the table's edge 1e-2 and 0.1 (at sigma/Y = 1.8:
#: the continuation stalls at 1.82 there)
POINTS = (("membrane", 0.05, 0.0, 0.0), ("membrane", 2.0, 0.0, 0.0), ("membrane", 0.05, 10.0, 0.0),
          ("membrane", 2.0, 10.0, 0.0), ("membrane", 0.3, 0.1, 0.0), ("membrane", 0.3, 1.0, 0.0),
          ("membrane", 1.0, 3.0, 0.0),
          ("shell", 0.05, 0.0, 1e-4), ("shell", 1.0, 0.0, 1e-4), ("shell", 2.0, 0.0, 1e-4),
          ("shell", 0.05, 0.0, 1e-2), ("shell", 1.0, 0.0, 1e-2), ("shell", 0.05, 10.0, 1e-4),
          ("shell", 2.0, 10.0, 1e-4), ("shell", 0.05, 10.0, 1e-2), ("shell", 2.0, 10.0, 1e-2),
          ("shell", 0.3, 0.1, 1e-3), ("shell", 0.3, 1.0, 1e-3), ("shell", 1.0, 0.3, 3e-3),
          ("shell", 0.05, 0.0, 0.1), ("shell", 1.8, 0.0, 0.1), ("shell", 0.3, 1.0, 0.1))
#: the relative errors `stage1_errors` returns, in the order of the table's columns
QUANTITIES = ("young_table", "young_cap", "bending", "bending_paper", "thickness", "young_given_thickness",
              "bending_given_thickness")
#: the rows of the table, in its order: `regime` names one of them
ROWS = tuple(f"{model}, {load}" for model in ("membrane", "shell, E_B/(Y R0^2) <= 1e-2")
             for load in ("gamma = 0", "0 < gamma/Y <= 1", "1 < gamma/Y <= 10"))
ROWS += ("shell, 1e-2 < E_B/(Y R0^2) <= 0.1", "solver table does not reach (Y_2D from cap theory)")
#: R0 of the images, px
IMAGE_RADIUS_PX = 150.0
#: true rim radii 1 / kappa_s (px) between which the extractor measures the rim curvature within ~15%
RESOLVED_RIM_PX = (5.0, 50.0)
#: the rows of the table from images: gamma = 0 joins gamma/Y <= 1, shells split by the true rim radius
IMAGE_ROWS = ("membrane, gamma/Y <= 1", "membrane, 1 < gamma/Y <= 10",
              "shell, E_B/(Y R0^2) <= 1e-2, gamma/Y <= 1, rim radius 5-50 px",
              "shell, E_B/(Y R0^2) <= 1e-2, gamma/Y <= 1, rim radius < 5 or > 50 px",
              "shell, E_B/(Y R0^2) <= 1e-2, 1 < gamma/Y <= 10") + ROWS[-2:]


def solve(point):
    """The solved shape of ``point`` = (model, sigma/Y, gamma/Y, E_B/(Y R0^2)), Y_2D = 1."""
    model, sigma, gamma, bending = point
    return solve_shape(ShapeParameters(model, sigma, surface_tension=gamma, young_modulus=1.0,
                                       bending_modulus=bending, poisson=POISSON))


def true_thickness(bending):
    """H / R0 of eq. eb at E_B / (Y_2D R0^2) = ``bending``: sqrt(12 (1 - nu^2) b)."""
    return math.sqrt(12.0 * (1.0 - POISSON**2) * bending)


def exact_geometry(solution):
    """The geometry stage 1 reads, from the solution itself (R0 = 1; the rim resolved for a shell)."""
    kappa = solution.edge_curvature
    return {"rest_radius": 1.0, "height_upper": solution.height, "height_lower": solution.height_lower,
            "contact_radius": solution.contact_radius, "edge_curvature": math.nan if kappa is None else kappa,
            "edge_resolved": kappa is not None}


def image_geometry(solution, rest_radius_px=IMAGE_RADIUS_PX, seed=0):
    """The extraction from a microscope-model image of ``solution`` (dark edge, PSF sd 1 px, read noise 2 DN)."""
    contour = solution.contour
    size = (int(2 * contour.r.max() * rest_radius_px + 120), int(np.ptp(contour.z) * rest_radius_px + 120))
    image, _ = microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=rest_radius_px,
                                size=size, seed=seed, camera={"bits": 8, "read_noise": 2.0})
    return extract_contour(image)


def _relative(quantity, truth, scale=1.0):
    if quantity is None or not truth or not math.isfinite(quantity.value):
        return math.nan
    return quantity.value * scale / truth - 1.0


def stage1_errors(geometry, point, table):
    """Relative error of each stage-1 value of `QUANTITIES` at ``point`` (NaN where stage 1 gives none).

    ``young_table`` is the solver table's Y_2D (NaN where it does not reach),
    ``young_cap`` cap theory's, ``bending`` the best E_B / (Y_2D R0^2) and
    ``bending_paper`` that with the paper's prefactor 40.9 (both as E_B at stage 1's
    Y_2D against the true E_B), ``thickness`` the H of eq. eb; the last two are
    Y_2D and E_B from the rim curvature and the true thickness (eq. EBkappa). The
    estimate's method of Y_2D is under ``"method"``.
    """
    model, sigma, gamma, bending = point
    estimate = estimate_moduli(geometry, sigma, gamma=gamma, poisson=POISSON, table=table)
    if not estimate.success:
        return dict.fromkeys(QUANTITIES, math.nan) | {"method": estimate.message}
    young = estimate.young_modulus.value
    errors = {"method": estimate.young_modulus.method,
              "young_table": _relative(estimate.young_modulus, 1.0) if "solver table" in
              estimate.young_modulus.method else math.nan,
              "young_cap": _relative(estimate.young_modulus_cap_theory, 1.0),
              "bending": _relative(estimate.reduced_bending, bending, young),
              "bending_paper": _relative(estimate.reduced_bending_paper, bending, young),
              "thickness": _relative(estimate.thickness, true_thickness(bending) * estimate.rest_radius),
              "young_given_thickness": math.nan, "bending_given_thickness": math.nan}
    if model == "shell" and estimate.edge_resolved:
        given = estimate_moduli(geometry, sigma, gamma=gamma, thickness=true_thickness(bending) * estimate.rest_radius,
                                poisson=POISSON, table=table)
        errors["young_given_thickness"] = given.young_modulus.value - 1.0
        errors["bending_given_thickness"] = _relative(given.reduced_bending, bending, given.young_modulus.value)
    return errors


def regime(point, errors):
    """The row of the stage-1 error table that ``point``, with its ``errors``, falls in."""
    model, sigma, gamma, bending = point
    if not math.isfinite(errors["young_table"]):
        return ROWS[-1]
    load = "gamma = 0" if gamma == 0 else ("0 < gamma/Y <= 1" if gamma <= LARGE_GAMMA else "1 < gamma/Y <= 10")
    if model == "membrane":
        return f"membrane, {load}"
    if bending > TABLE_BENDING:
        return ROWS[-2]
    return f"shell, E_B/(Y R0^2) <= 1e-2, {load}"


def image_regime(point, errors, solution):
    """The row of the table from images (`IMAGE_ROWS`) that ``point`` falls in; ``solution`` gives its rim."""
    model, sigma, gamma, bending = point
    row = regime(point, errors)
    if row in ROWS[-2:] or gamma > LARGE_GAMMA:
        return row
    if model == "membrane":
        return IMAGE_ROWS[0]
    rim = IMAGE_RADIUS_PX / solution.edge_curvature
    return IMAGE_ROWS[2] if RESOLVED_RIM_PX[0] <= rim <= RESOLVED_RIM_PX[1] else IMAGE_ROWS[3]
