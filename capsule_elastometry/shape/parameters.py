"""Physical parameters of a capsule at a liquid-liquid interface and their scales.

The solver works in natural units: lengths in units of the rest radius R0 and
tensions in units of a tension scale T, which is the 2D Young's modulus Y_2D for
elastic capsules and the capsule-liquid tension gamma for a liquid droplet
(docs/model.md section 10). This module validates user input and converts between
the two descriptions.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import asdict, dataclass

from .laws import LAWS
from .models import MODELS


#: the dimensionless groups of a capsule, one table for the solve and the fit records:
#: key -> (printed label, field of `DimensionlessParameters`). T is the tension scale:
#: Y_2D for elastic capsules (always in a fit), gamma for a liquid droplet.
DIMENSIONLESS_GROUPS = {
    "reduced_sigma": ("sigma/T", "sigma"),
    "reduced_surface_tension": ("gamma/T", "gamma"),
    "reduced_bending": ("E_B/(T R0^2)", "reduced_bending"),
}

#: the parameters of gravity, in `ShapeParameters` and in its dictionary only when gravity is on
GRAVITY_PARAMETERS = ("gravity", "density_lower", "density_upper", "density_inside")

#: names of one release ago -> their names now (accepted with a DeprecationWarning)
DEPRECATED_NAMES = {"gamma": "surface_tension", "young": "young_modulus", "bending": "bending_modulus",
                    "gamma_b": "surface_tension_b"}


@dataclass(frozen=True, init=False)
class ShapeParameters:
    """Physical parameters of one forward problem (any consistent units, SI by convention).

    Parameters
    ----------
    model : {'liquid', 'membrane', 'shell'}
        Laplace-Young droplet, Hookean membrane (no bending rigidity, kinked rim)
        or Hookean shell (with bending rigidity, smooth rim).
    sigma : float
        Tension of the liquid-liquid interface (the interface load), N/m.
        Positive stretches the capsule into a lens; negative (contractile)
        gives dumbbells.
    surface_tension : float
        Capsule-liquid surface tension gamma, N/m: with the lower liquid A, and
        with both liquids unless ``surface_tension_b`` is given.
    young_modulus : float
        2D Young's modulus Y_2D, N/m (0 for a liquid).
    bending_modulus : float
        Bending modulus E_B, N m (0 for a liquid or a membrane).
    poisson : float
        2D Poisson ratio nu, in (-1, 1).
    radius : float
        Rest radius R0 of the spherical rest shape, m.
    surface_tension_b : float or None
        Capsule-liquid surface tension gamma_B with the upper liquid B, N/m;
        None means the symmetric case gamma_B = gamma_A = ``surface_tension``.
    law : {'hooke', 'neo-hookean', 'mooney-rivlin', 'skalak'}
        Stretching law of the membrane or shell (`laws.LAWS`); ``young_modulus``
        is its small-strain 2D Young's modulus. The liquid has none ('hooke').
    mooney_rivlin_psi : float
        Fraction psi of the neo-Hookean term of the Mooney-Rivlin law, in [0, 1].
    volume_ratio : float
        Enclosed volume over the rest volume 4 pi R0^3 / 3, > 0 (1: the capsule
        keeps its volume; above 1 it is inflated, as by an osmotic pressure).
    gravity : float
        Gravitational acceleration g, m/s^2 (0: no gravity; then the densities
        must be left at 0). With gravity the physical ``radius`` matters
        (docs/gravity.md).
    density_lower, density_upper, density_inside : float
        Densities rho_A of the lower liquid, rho_B of the upper liquid and rho_C
        of the capsule's content, kg/m^3 (the thin shell's own mass is neglected).
        rho_A >= rho_B (a heavier upper liquid would not stay on top).

    The names of one release ago (``gamma``, ``young``, ``bending``,
    ``gamma_b``) are still accepted, and still readable as attributes, with a
    DeprecationWarning.
    """

    model: str
    sigma: float
    surface_tension: float
    young_modulus: float
    bending_modulus: float
    poisson: float
    radius: float
    surface_tension_b: float | None
    law: str
    mooney_rivlin_psi: float
    volume_ratio: float
    gravity: float
    density_lower: float
    density_upper: float
    density_inside: float

    def __init__(self, model, sigma, surface_tension=0.0, young_modulus=0.0, bending_modulus=0.0, poisson=0.5,
                 radius=1.0, surface_tension_b=None, law="hooke", mooney_rivlin_psi=1.0, volume_ratio=1.0,
                 gravity=0.0, density_lower=0.0, density_upper=0.0, density_inside=0.0, **deprecated):
        values = dict(surface_tension=surface_tension, young_modulus=young_modulus,
                      bending_modulus=bending_modulus, surface_tension_b=surface_tension_b, law=law,
                      mooney_rivlin_psi=mooney_rivlin_psi, volume_ratio=volume_ratio, gravity=gravity,
                      density_lower=density_lower, density_upper=density_upper, density_inside=density_inside)
        for old, value in deprecated.items():
            if old not in DEPRECATED_NAMES:
                raise TypeError(f"ShapeParameters() got an unexpected keyword argument {old!r}")
            _warn_deprecated(old)
            values[DEPRECATED_NAMES[old]] = value
        for name, value in dict(model=model, sigma=sigma, poisson=poisson, radius=radius, **values).items():
            object.__setattr__(self, name, value)
        _validate(self)

    @property
    def surface_tension_lower(self) -> float:
        """gamma_A, the capsule tension with the lower liquid A."""
        return self.surface_tension

    @property
    def surface_tension_upper(self) -> float:
        """gamma_B, the capsule tension with the upper liquid B (gamma_A when symmetric)."""
        return self.surface_tension if self.surface_tension_b is None else self.surface_tension_b

    @property
    def symmetric(self) -> bool:
        """True when the problem is mirror-symmetric: gamma_A = gamma_B and no density contrast under gravity."""
        return self.surface_tension_upper == self.surface_tension and not self.dimensionless().gravity

    @property
    def has_gravity(self) -> bool:
        """True when gravity is on (g > 0), even if no density differs (then it has no effect)."""
        return self.gravity != 0

    @property
    def bond_number_capillary(self) -> float:
        """(R0 / L_c)^2 = (rho_A - rho_B) g R0^2 / sigma, L_c the capillary length of the interface."""
        return (self.density_lower - self.density_upper) * self.gravity * self.radius**2 / self.sigma

    @property
    def bond_number_elastic(self) -> float | None:
        """(R0 / L_g)^2 = Delta rho g R0^2 / Y_2D, Delta rho = max(|rho_A - rho_C|, |rho_B - rho_C|); None for a liquid."""
        if not MODELS[self.model].elastic:
            return None
        return self.density_contrast * self.gravity * self.radius**2 / self.young_modulus

    @property
    def density_contrast(self) -> float:
        """max(|rho_A - rho_C|, |rho_B - rho_C|), the larger density difference across the capsule's wall."""
        return max(abs(self.density_lower - self.density_inside), abs(self.density_upper - self.density_inside))

    @property
    def tension_scale(self) -> float:
        """Tension unit T of the dimensionless problem: Y_2D, or gamma for a liquid."""
        return self.young_modulus if MODELS[self.model].elastic else self.surface_tension

    def dimensionless(self) -> "DimensionlessParameters":
        """The same problem in units of R0 and the tension scale."""
        scale = self.tension_scale
        weight = self.gravity * self.radius**2 / scale  # g R0^2 / T: a density times it is a pressure gradient
        return DimensionlessParameters(
            model=self.model,
            sigma=self.sigma / scale,
            gamma=self.surface_tension / scale,
            reduced_bending=self.bending_modulus / (scale * self.radius**2),
            poisson=self.poisson,
            gamma_b=None if self.surface_tension_b is None else self.surface_tension_b / scale,
            law=self.law,
            mooney_rivlin_psi=self.mooney_rivlin_psi,
            volume_ratio=self.volume_ratio,
            hydrostatic_lower=(self.density_lower - self.density_inside) * weight if self.has_gravity else 0.0,
            hydrostatic_upper=(self.density_upper - self.density_inside) * weight if self.has_gravity else 0.0,
        )

    def as_dict(self) -> dict:
        """Plain dictionary of the parameters (JSON and HDF5 metadata); surface_tension_b resolved.

        Gravity and the densities are included only when gravity is on.
        """
        values = dict(asdict(self), surface_tension_b=self.surface_tension_upper)
        if not self.has_gravity:
            for name in GRAVITY_PARAMETERS:
                del values[name]
        return values

    @property
    def gamma(self) -> float:
        """Deprecated name of `surface_tension`."""
        _warn_deprecated("gamma")
        return self.surface_tension

    @property
    def young(self) -> float:
        """Deprecated name of `young_modulus`."""
        _warn_deprecated("young")
        return self.young_modulus

    @property
    def bending(self) -> float:
        """Deprecated name of `bending_modulus`."""
        _warn_deprecated("bending")
        return self.bending_modulus

    @property
    def gamma_b(self) -> float | None:
        """Deprecated name of `surface_tension_b`."""
        _warn_deprecated("gamma_b")
        return self.surface_tension_b


def _warn_deprecated(old: str) -> None:
    warnings.warn(f"ShapeParameters.{old} is deprecated and will be removed in the next release; "
                  f"use {DEPRECATED_NAMES[old]}", DeprecationWarning, stacklevel=3)


@dataclass(frozen=True)
class DimensionlessParameters:
    """Parameters in units of R0 and the tension scale (Y_2D, or gamma for a liquid).

    Attributes
    ----------
    model : str
    sigma : float
        sigma / T.
    gamma : float
        gamma_A / T (exactly 1 for a liquid).
    reduced_bending : float
        E_B / (T R0^2) (the inverse Foppl-von Karman number for elastic models).
    poisson : float
    gamma_b : float or None
        gamma_B / T; None when symmetric.
    law : str
        Name of the stretching law.
    mooney_rivlin_psi : float
    volume_ratio : float
        V / V0.
    hydrostatic_lower, hydrostatic_upper : float
        (rho_A - rho_C) g R0^2 / T and (rho_B - rho_C) g R0^2 / T: the gradients
        dp/dz of the pressure across the wall below and above the contact line,
        in units of T / R0^2 (0 without gravity).
    """

    model: str
    sigma: float
    gamma: float
    reduced_bending: float
    poisson: float
    gamma_b: float | None = None
    law: str = "hooke"
    mooney_rivlin_psi: float = 1.0
    volume_ratio: float = 1.0
    hydrostatic_lower: float = 0.0
    hydrostatic_upper: float = 0.0

    @property
    def gravity(self) -> bool:
        """True when a density differs across the wall under gravity (the problem has hydrostatic terms)."""
        return self.hydrostatic_lower != 0.0 or self.hydrostatic_upper != 0.0

    @property
    def capillary_gradient(self) -> float:
        """(rho_A - rho_B) g R0^2 / T, the hydrostatic gradient across the liquid-liquid interface."""
        return self.hydrostatic_lower - self.hydrostatic_upper

    def law_constants(self) -> tuple:
        """(law code, psi) as the compiled equations read them from ``par``."""
        law = LAWS[self.law]
        return float(law.code), float(law.psi(self.mooney_rivlin_psi))

    @property
    def upper_gamma(self) -> float:
        """gamma_B / T (gamma when symmetric)."""
        return self.gamma if self.gamma_b is None else self.gamma_b

    def replace(self, **changes) -> "DimensionlessParameters":
        """Copy with some fields changed (`dataclasses.replace`: no deep copy of the fields, all plain values)."""
        return dataclasses.replace(self, **changes)


def _require_finite(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"`{name}` must be a finite number, got {value!r}")


def _validate(p: ShapeParameters) -> None:
    if p.model not in MODELS:
        raise ValueError(f"`model` must be one of {', '.join(MODELS)}, got {p.model!r}")
    for name in ("sigma", "surface_tension", "young_modulus", "bending_modulus", "poisson", "radius"):
        _require_finite(name, getattr(p, name))
    if p.surface_tension_b is not None:
        _require_finite("surface_tension_b", p.surface_tension_b)
    for name in ("surface_tension", "young_modulus", "bending_modulus", "surface_tension_b"):
        value = getattr(p, name)
        if value is not None and value < 0:
            raise ValueError(f"`{name}` must be non-negative, got {value!r}")
    if p.radius <= 0:
        raise ValueError(f"`radius` must be positive, got {p.radius!r}")
    _require_finite("volume_ratio", p.volume_ratio)
    if p.volume_ratio <= 0:
        raise ValueError(f"`volume_ratio` must be positive, got {p.volume_ratio!r}")
    if not -1.0 < p.poisson < 1.0:
        raise ValueError(f"`poisson` must lie in (-1, 1), got {p.poisson!r}")
    _validate_model_moduli(p)
    _validate_law(p)
    _validate_gravity(p)


def _validate_model_moduli(p: ShapeParameters) -> None:
    model = MODELS[p.model]
    if not model.elastic:
        if p.young_modulus != 0 or p.bending_modulus != 0:
            raise ValueError(f"model {p.model!r} has no elastic moduli: leave `young_modulus` and "
                             "`bending_modulus` at 0")
        if p.surface_tension <= 0 or p.surface_tension_upper <= 0:
            raise ValueError(f"model {p.model!r} needs a positive `surface_tension` (it is the only tension)")
        return
    if p.young_modulus <= 0:
        raise ValueError(f"model {p.model!r} needs a positive `young_modulus` (2D Young's modulus)")
    if not model.bends and p.bending_modulus != 0:
        raise ValueError(f"model {p.model!r} has no bending rigidity: use model 'shell' for `bending_modulus` > 0")
    if model.bends and p.bending_modulus <= 0:
        raise ValueError(f"model {p.model!r} needs a positive `bending_modulus`; use model 'membrane' for E_B = 0")


def _validate_law(p: ShapeParameters) -> None:
    if p.law not in LAWS:
        raise ValueError(f"`law` must be one of {', '.join(LAWS)}, got {p.law!r}")
    _require_finite("mooney_rivlin_psi", p.mooney_rivlin_psi)
    if not MODELS[p.model].elastic and p.law != "hooke":
        raise ValueError(f"model {p.model!r} has no stretching law: leave `law` at 'hooke'")
    LAWS[p.law].check(p.poisson, p.mooney_rivlin_psi)


def _validate_gravity(p: ShapeParameters) -> None:
    for name in GRAVITY_PARAMETERS:
        _require_finite(name, getattr(p, name))
        if getattr(p, name) < 0:
            raise ValueError(f"`{name}` must be non-negative, got {getattr(p, name)!r}")
    if not p.has_gravity:
        if any(getattr(p, name) != 0 for name in GRAVITY_PARAMETERS[1:]):
            raise ValueError("densities act only under gravity: give `gravity` > 0 (or leave the densities at 0)")
        return
    if p.sigma <= 0:
        raise ValueError(f"gravity needs a positive `sigma` (a meniscus under tension), got {p.sigma!r}")
    if p.density_lower < p.density_upper:
        raise ValueError(f"the lower liquid must not be lighter than the upper one: `density_lower` "
                         f"{p.density_lower!r} < `density_upper` {p.density_upper!r} (the interface would overturn)")
