"""Stage 1 of `capsule-fit`: closed-form estimates of the moduli from the extracted geometry.

Inputs are the geometry of an extracted contour (R0, the cap height, the rim
curvature and whether it is resolved) and the interface tension sigma; gamma and
the shell thickness H are optional. Three estimates, each labelled with its method:

* **solver table** (the default value of Y_2D): the solver's own h(sigma/Y, gamma/Y,
  E_B/(Y R0^2)) (`capsule_elastometry.fitting.solver_table`) inverted for Y_2D along
  the line gamma/sigma = const by root finding; with a resolved rim, E_B/(Y R0^2)
  is found jointly from the tabulated kappa_s R0 (alternating 1-D roots).
* **cap theory** (eq. cap-theory, `theory.cap_theory_young_modulus`), reported
  beside it. Its error against the solver (membranes, nu = 1/2,
  `cap_theory_accuracy.cap_theory_errors`, `benchmarks/cap_theory_error.py`):
  relative error of Y_2D from the solver's exact height (membrane; shell E_B/(Y R0^2)
  = 1e-3 within a few points of it), and of cap theory's height at the true moduli:

  ========  ===========  ======  ===========  ============
  gamma/Y   sigma/gamma  h/R0    error in Y   error in h
  ========  ===========  ======  ===========  ============
  10        0.2          0.951   +1058%
  10        0.5          0.876   +267%        -0.2%
  10        0.8          0.798   +104%
  1         0.2          0.958   +1321%
  1         0.5          0.893   +354%        -1.6%
  1         1            0.783   +97%
  1         1.5          0.673   +43%         -2.9%
  0.1       1            0.919   +617%
  0.1       5            0.663   +71%         -12%
  0.1       10           0.467   +34%
  0.1       20           0.216   +28%         -42%
  ========  ===========  ======  ===========  ============

  At gamma >= Y_2D cap theory's *height* is good (the paper's claim), but the
  inversion for Y_2D is ill-conditioned there: Y_2D t(h) = sigma / (2 cos theta) - gamma
  is a small difference, so a 1-3% height error becomes a factor 2-14 in Y_2D. Cap
  theory is reported, never used, when the table reaches.
* **rim curvature** (eq. EBkappa1): E_B = C_E Y^(-1/3) sigma^(4/3) kappa_s^(-2) with the
  solver's prefactor C_E = 1.786 and, for comparison, the paper's 40.9; with a known
  thickness H, eq. EBkappa gives E_B and Y_2D from the curvature alone.

Unknown gamma: one height fixes only the rim tension tau_s = sigma / (2 cos theta_eff)
= Y_2D t(h) + gamma (cap theory). We report that combination (`rim_tension`), the
upper bound of Y_2D at gamma = 0 (solver table and cap theory) and the upper bound
gamma <= tau_s, each marked ``bound='upper'``.

Units: tensions (sigma, gamma, Y_2D) in the unit of ``sigma`` (N/m by convention).
Lengths in px, or in m when ``pixel_size`` (m/px) is given; E_B in N m then, and
without a pixel size as the dimensionless E_B / (Y_2D R0^2). The reduced height used
is the mean of the heights above and below the interface over R0 (symmetric case;
the sum does not depend on where the interface line was placed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from capsule_elastometry.shape import theory

__all__ = ["Quantity", "Estimate", "estimate_moduli", "young_from_height"]

_HEIGHT_MISMATCH = 0.02
_MAX_ITERATIONS = 30


#: unit of the reduced bending modulus E_B / (Y_2D R0^2)
REDUCED_BENDING_UNIT = "E_B/(Y_2D R0^2)"


@dataclass(frozen=True)
class Quantity:
    """One estimated value: ``value`` in ``unit``, the ``method`` that gave it, ``bound`` None/'upper'."""

    value: float
    unit: str
    method: str
    bound: str | None = None

    def record(self) -> dict:
        value = self.value if self.value is not None and math.isfinite(self.value) else None
        return {"value": value, "stderr": None, "unit": self.unit, "fitted": False, "method": self.method,
                "bound": self.bound}


@dataclass(frozen=True)
class Estimate:
    """Closed-form estimates of the moduli of one capsule (stage 1).

    Attributes
    ----------
    success : bool
        False when no estimate of Y_2D could be made (then ``message`` says why).
    message : str
    warnings : tuple of str
    young_modulus, reduced_bending, surface_tension : Quantity or None
        The best stage-1 values (solver table where it reaches, else cap
        theory); ``reduced_bending`` is E_B / (Y_2D R0^2).
    bending_modulus : Quantity or None
        E_B in N m: only with a pixel size (without one, see ``reduced_bending``).
    young_modulus_cap_theory : Quantity or None
        Cap theory's Y_2D, reported beside the table's.
    reduced_bending_paper, bending_modulus_paper : Quantity or None
        E_B with the paper's prefactor 40.9, for comparison (reduced; N m with a pixel size).
    rim_tension : Quantity or None
        tau_s = sigma / (2 cos theta_eff), what one height determines.
    thickness : Quantity or None
        H from eq. eb when E_B and Y_2D are known (given or derived).
    rest_radius, height, contact_radius : float
        In ``length_unit``; ``height`` is the mean cap height.
    edge_curvature : float
        1 / ``length_unit`` (NaN if not measured).
    edge_resolved : bool
    reduced_height, effective_contact_angle : float
        h / R0 and theta_eff (rad).
    length_unit : str
        'px' or 'm'.
    """

    success: bool
    message: str
    warnings: tuple = ()
    young_modulus: Quantity | None = None
    reduced_bending: Quantity | None = None
    bending_modulus: Quantity | None = None
    surface_tension: Quantity | None = None
    young_modulus_cap_theory: Quantity | None = None
    reduced_bending_paper: Quantity | None = None
    bending_modulus_paper: Quantity | None = None
    rim_tension: Quantity | None = None
    thickness: Quantity | None = None
    rest_radius: float = math.nan
    height: float = math.nan
    contact_radius: float = math.nan
    edge_curvature: float = math.nan
    edge_resolved: bool = False
    reduced_height: float = math.nan
    effective_contact_angle: float = math.nan
    length_unit: str = "px"
    extra: dict = field(default_factory=dict, compare=False, repr=False)

    def __bool__(self) -> bool:
        return self.success

    def record(self) -> dict:
        """Plain record for JSON (the `capsule-fit --stage estimate` keys)."""
        quantities = ("young_modulus", "reduced_bending", "bending_modulus", "surface_tension",
                      "young_modulus_cap_theory", "reduced_bending_paper", "bending_modulus_paper", "rim_tension",
                      "thickness")
        record = {key: (getattr(self, key).record() if getattr(self, key) is not None else None)
                  for key in quantities}
        for key in ("rest_radius", "height", "contact_radius", "edge_curvature", "reduced_height",
                    "effective_contact_angle"):
            value = float(getattr(self, key))
            record[key] = value if math.isfinite(value) else None
        record.update(edge_resolved=bool(self.edge_resolved), units=self.length_unit, stage="estimate",
                      success=self.success, message=self.message, warnings=list(self.warnings))
        return record


# ----------------------------------------------------------------------------- input


def _number(value, name, allow_zero=False):
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be a real number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"`{name}` must be finite, got {value!r}")
    if number < 0 or (number == 0 and not allow_zero):
        raise ValueError(f"`{name}` must be {'non-negative' if allow_zero else 'positive'}, got {value!r}")
    return number


@dataclass(frozen=True)
class _Geometry:
    rest_radius: float
    height: float
    contact_radius: float
    edge_curvature: float
    edge_resolved: bool
    warnings: tuple


def _geometry(geometry) -> _Geometry:
    profile = getattr(geometry, "profile", geometry)
    if hasattr(geometry, "success") and not geometry.success:
        raise ValueError(f"`geometry` is a failed extraction: {geometry.message}")
    if profile is None:
        raise ValueError("`geometry` has no profile")
    get = (profile.get if isinstance(profile, dict) else lambda key, default=math.nan: getattr(profile, key, default))
    radius = get("rest_radius")
    upper, lower = get("height_upper"), get("height_lower", math.nan)
    radius = _number(radius, "geometry.rest_radius")
    upper = _number(upper, "geometry.height_upper")
    notes = []
    lower = math.nan if lower is None else float(lower)
    if math.isfinite(lower) and lower > 0:
        if abs(upper - lower) > _HEIGHT_MISMATCH * radius:
            notes.append(f"heights above and below the interface differ by {abs(upper - lower) / radius:.1%} of "
                         "R0: the capsule may not be symmetric (gamma_A != gamma_B); using their mean")
        height = 0.5 * (upper + lower)
    else:
        height = upper
    kappa = get("edge_curvature")
    kappa = math.nan if kappa is None else float(kappa)
    contact = get("contact_radius")
    return _Geometry(radius, height, math.nan if contact is None else float(contact), kappa,
                     bool(get("edge_resolved", False)) and math.isfinite(kappa) and kappa > 0, tuple(notes))


# -------------------------------------------------------------------------- inversion


def _invert_height(table, reduced_height, ratio, bending):
    """s = sigma / Y with table h(s, ratio s, b) = reduced_height; None outside the table."""
    from .solver_table import largest_load

    # the largest s on the ray g = ratio s inside s <= s_max(g) and g <= g_max
    top = brentq(lambda s: s - float(largest_load(ratio * s)), 1e-9, 1e6) if ratio < 0.8 else np.inf
    top = min(top, table.gammas[-1] / ratio if ratio > 0 else np.inf)
    loads = np.linspace(0.0, top, 161)[1:]
    excess = table.reduced_height(loads, ratio * loads, bending) - reduced_height
    crossing = np.nonzero((excess[:-1] >= 0) & (excess[1:] < 0))[0]
    if excess[0] < 0 and reduced_height < 1:
        return brentq(lambda s: table.reduced_height(s, ratio * s, bending) - reduced_height, 1e-9, loads[0])
    if not len(crossing):
        return None
    i = crossing[0]
    return brentq(lambda s: table.reduced_height(s, ratio * s, bending) - reduced_height, loads[i], loads[i + 1])


def _invert_curvature(table, load, gamma, reduced_curvature):
    """b = E_B / (Y R0^2) with table kappa_s R0 (s, g, b) = reduced_curvature, clipped to the table."""
    low, high = 1e-6, float(table.bendings[-1])

    def excess(log_b):
        return math.log(table.reduced_curvature(load, gamma, math.exp(log_b))) - math.log(reduced_curvature)

    a, b = excess(math.log(low)), excess(math.log(high))
    if a * b > 0:
        return low if abs(a) < abs(b) else high
    return math.exp(brentq(excess, math.log(low), math.log(high), xtol=1e-10))


def _table_moduli(table, geometry, sigma, gamma):
    """(s, b, converged): the table's Y (as s = sigma / Y) and E_B/(Y R0^2) for this geometry."""
    h = geometry.height / geometry.rest_radius
    ratio = gamma / sigma
    if not geometry.edge_resolved:
        return _invert_height(table, h, ratio, 0.0), None, True
    kappa = geometry.edge_curvature * geometry.rest_radius
    s = _invert_height(table, h, ratio, 0.0)
    if s is None:
        return None, None, False
    bending = min(theory.MEASURED_CURVATURE_PREFACTOR * s ** (4 / 3) / kappa**2, float(table.bendings[-1]))
    for _ in range(_MAX_ITERATIONS):
        new_s = _invert_height(table, h, ratio, bending)
        if new_s is None:
            return None, None, False
        new_bending = _invert_curvature(table, new_s, ratio * new_s, kappa)
        done = abs(new_s / s - 1) < 1e-9 and abs(new_bending / bending - 1) < 1e-9
        s, bending = new_s, new_bending
        if done:
            return s, bending, True
    return s, bending, False


# ---------------------------------------------------------------------------- estimate


def young_from_height(geometry, sigma, gamma, bending=0.0, poisson=0.5, table=None) -> float:
    """Y_2D from the cap height alone at a given E_B / (Y_2D R0^2), by the solver table (NaN outside it).

    The quick inversion behind the shape fit's scan of starting gammas; `estimate_moduli`
    gives the full stage-1 record.

    Parameters
    ----------
    geometry : ContourResult, Profile or mapping
    sigma, gamma : float
        Tensions, one unit; Y_2D comes out in it.
    bending : float
        E_B / (Y_2D R0^2), clipped to the table's range.
    poisson : float
    table : SolverTable, optional

    Returns
    -------
    float
    """
    if table is None:
        from .solver_table import solver_table
        table = solver_table(poisson)
    shape = _geometry(geometry)
    reduced = shape.height / shape.rest_radius
    if not 0 < reduced < 1:
        return math.nan
    load = _invert_height(table, reduced, gamma / sigma, min(max(bending, 0.0), float(table.bendings[-1])))
    return math.nan if load is None else sigma / load


def estimate_moduli(geometry, sigma, gamma=None, thickness=None, poisson=0.5, pixel_size=None, table=None):
    """Closed-form estimates of Y_2D, E_B and gamma from an extracted geometry (stage 1).

    Parameters
    ----------
    geometry : ContourResult, Profile or mapping
        With rest_radius, height_upper (height_lower optional), contact_radius,
        edge_curvature, edge_resolved, in px.
    sigma : float
        Interface tension, N/m (any tension unit), > 0.
    gamma : float, optional
        Capsule-liquid tension in the unit of ``sigma``, >= 0; None: unknown
        (upper bounds are reported, see the module docstring).
    thickness : float, optional
        Shell thickness H in the length unit (m with ``pixel_size``, else px), > 0;
        needs a resolved rim.
    poisson : float
        2D Poisson ratio, in [4/pi - 1, 1).
    pixel_size : float, optional
        m per px.
    table : SolverTable, optional
        Defaults to `solver_table(poisson)` (built once, cached).

    Returns
    -------
    Estimate
        ``success`` False with a message when the height admits no lens (h >= R0).

    Raises
    ------
    ValueError
        Bad input, naming the argument.
    """
    sigma = _number(sigma, "sigma")
    gamma = None if gamma is None else _number(gamma, "gamma", allow_zero=True)
    thickness = None if thickness is None else _number(thickness, "thickness")
    poisson = float(poisson)
    if not (math.isfinite(poisson) and theory.MONOTONE_POISSON <= poisson < 1):
        raise ValueError(f"`poisson` must lie in [4/pi - 1, 1), got {poisson!r}")
    scale = 1.0 if pixel_size is None else _number(pixel_size, "pixel_size")
    shape = _geometry(geometry)
    if thickness is not None and not shape.edge_resolved:
        raise ValueError("`thickness` needs a resolved rim curvature, but the rim is not resolved "
                         "(membrane-like corner): E_B and Y_2D cannot come from the curvature")
    h = shape.height / shape.rest_radius
    common = dict(rest_radius=shape.rest_radius * scale, height=shape.height * scale,
                  contact_radius=shape.contact_radius * scale, edge_curvature=shape.edge_curvature / scale,
                  edge_resolved=shape.edge_resolved, reduced_height=h,
                  length_unit="px" if pixel_size is None else "m")
    if not 0 < h < 1:
        return Estimate(False, f"reduced height h/R0 = {h:.4g} is not below 1: no lens to invert "
                               "(sigma > 0 flattens the capsule)", shape.warnings, **common)
    if table is None:
        from .solver_table import solver_table
        table = solver_table(poisson)
    elif abs(table.poisson - poisson) > 1e-12:
        raise ValueError(f"`table` was built for poisson = {table.poisson}, not {poisson}")
    return _estimate(shape, h, sigma, gamma, thickness, poisson, scale, pixel_size is not None, table, common)


def _estimate(shape, h, sigma, gamma, thickness, poisson, scale, metric, table, common):
    notes = list(shape.warnings)
    tension_unit = "N/m"
    radius = shape.rest_radius * scale
    theta = float(theory.cap_contact_angle(h))
    rim = Quantity(sigma / (2 * math.cos(theta)), tension_unit, "sigma / (2 cos theta_eff), one height")
    known_gamma = 0.0 if gamma is None else gamma
    bound = None if gamma is not None else "upper"
    label = "" if gamma is not None else ", gamma = 0 (upper bound: gamma unknown)"

    try:
        cap = Quantity(float(theory.cap_theory_young_modulus(h, sigma, known_gamma, poisson)), tension_unit,
                       "cap theory" + label, bound)
    except ValueError as error:
        cap = None
        notes.append(f"cap theory: {error}")

    load, bending_reduced, converged = _table_moduli(table, shape, sigma, known_gamma)
    table_young = None
    if load is None:
        notes.append("solver table: the height lies outside the table's range "
                     f"(gamma/sigma = {known_gamma / sigma:.3g}); Y_2D from cap theory")
    else:
        method = "solver table" + (" (height and rim curvature)" if bending_reduced is not None else
                                   " (height, membrane)") + label
        table_young = Quantity(sigma / load, tension_unit, method, bound)
        if not converged:
            notes.append("solver table: the joint height/curvature inversion did not converge")
        if bending_reduced is not None and bending_reduced >= table.bendings[-1]:
            notes.append("E_B/(Y_2D R0^2) reaches the table's edge 1e-2: E_B is a lower bound there")
    young = table_young or cap

    surface = (Quantity(gamma, tension_unit, "given") if gamma is not None
               else Quantity(rim.value, tension_unit, "rim tension (upper bound at Y_2D -> 0)", "upper"))
    (reduced, bending), (reduced_paper, paper), thick = _bending(shape, sigma, young, bending_reduced, thickness,
                                                                 poisson, scale, metric, notes)
    if thickness is not None:
        young = Quantity(thick[1], tension_unit, "rim curvature and thickness (eq. EBkappa)")
        thick = Quantity(thickness, "m" if metric else "px", "given")
    elif thick is not None:
        thick = Quantity(thick, "m" if metric else "px", "eq. eb from E_B and Y_2D", reduced.bound)
    if young is None:
        return Estimate(False, "no estimate of Y_2D: " + "; ".join(notes), tuple(notes), rim_tension=rim,
                        effective_contact_angle=theta, **common)
    return Estimate(True, "closed-form estimates", tuple(notes), young_modulus=young, reduced_bending=reduced,
                    bending_modulus=bending, surface_tension=surface, young_modulus_cap_theory=cap,
                    reduced_bending_paper=reduced_paper, bending_modulus_paper=paper,
                    rim_tension=rim, thickness=thick, effective_contact_angle=theta,
                    extra={"radius_m": radius if metric else None}, **common)


def _bending(shape, sigma, young, bending_reduced, thickness, poisson, scale, metric, notes):
    """E_B, E_B with the paper's prefactor (each a `_both_units` pair) and the thickness info."""
    nothing = (None, None)
    if not (math.isfinite(shape.edge_curvature) and shape.edge_curvature > 0):
        notes.append("no rim curvature measured: no E_B")
        return nothing, nothing, None
    kappa = shape.edge_curvature / scale
    radius = shape.rest_radius * scale
    if thickness is not None:
        bending, young_h = theory.moduli_from_curvature_and_thickness(kappa, thickness, sigma, poisson)
        bending = float(bending)
        young_h = float(young_h)
        paper_b, _ = theory.moduli_from_curvature_and_thickness(kappa, thickness, sigma, poisson,
                                                               prefactor=theory.PAPER_CURVATURE_PREFACTOR)
        reduce = 1.0 / (young_h * radius**2)
        return (_both_units(bending, reduce, metric, "rim curvature and thickness (eq. EBkappa)"),
                _both_units(float(paper_b), reduce, metric, "eq. EBkappa, paper prefactor 40.9"), (bending, young_h))
    if young is None:
        return nothing, nothing, None
    y = young.value
    reduce = 1.0 / (y * radius**2)
    upper = None if shape.edge_resolved else "upper"
    suffix = "" if shape.edge_resolved else " (upper bound: rim not resolved)"
    if not shape.edge_resolved:
        notes.append("rim curvature not resolved (edge radius below ~2 px): E_B is an upper bound")
    measured = float(theory.bending_from_curvature(kappa, y, sigma))
    paper_value = float(theory.bending_from_curvature(kappa, y, sigma, prefactor=theory.PAPER_CURVATURE_PREFACTOR))
    paper = _both_units(paper_value, reduce, metric, "eq. EBkappa1, paper prefactor 40.9" + suffix, upper)
    if bending_reduced is not None:
        value = bending_reduced * y * radius**2
        best = _both_units(value, reduce, metric, "solver table (rim curvature)")
    else:
        value = measured
        best = _both_units(measured, reduce, metric, "eq. EBkappa1, solver prefactor 1.786" + suffix, upper)
    return best, paper, float(theory.thickness_from_moduli(value, y, poisson))


def _both_units(value, reduce, metric, method, bound=None):
    """E_B as (reduced_bending, bending_modulus): E_B/(Y_2D R0^2) always, N m only with a pixel size.

    ``value`` is E_B in the length unit (N m with a pixel size, else N/m px^2),
    ``reduce`` = 1 / (Y_2D R0^2) in the same unit.
    """
    return (Quantity(value * reduce, REDUCED_BENDING_UNIT, method, bound),
            Quantity(value, "N m", method, bound) if metric else None)
