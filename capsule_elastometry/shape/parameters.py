"""Physical parameters of a capsule at a liquid-liquid interface and their scales.

The solver works in natural units: lengths in units of the rest radius R0 and
tensions in units of a tension scale T, which is the 2D Young's modulus Y_2D for
elastic capsules and the capsule-liquid tension gamma for a liquid droplet
(DESIGN.md section 5). This module validates user input and converts between
the two descriptions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, asdict

from .models import MODELS


@dataclass(frozen=True)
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
    gamma : float
        Capsule-liquid surface tension, N/m: with the lower liquid A, and with
        both liquids unless ``gamma_b`` is given.
    young : float
        2D Young's modulus Y_2D, N/m (0 for a liquid).
    bending : float
        Bending modulus E_B, N m (0 for a liquid or a membrane).
    poisson : float
        2D Poisson ratio nu, in (-1, 1).
    radius : float
        Rest radius R0 of the spherical rest shape, m.
    gamma_b : float or None
        Capsule-liquid surface tension with the upper liquid B, N/m; None means
        the symmetric case gamma_B = gamma_A = ``gamma``.
    """

    model: str
    sigma: float
    gamma: float = 0.0
    young: float = 0.0
    bending: float = 0.0
    poisson: float = 0.5
    radius: float = 1.0
    gamma_b: float | None = None

    @property
    def gamma_a(self) -> float:
        """Capsule tension with the lower liquid A."""
        return self.gamma

    @property
    def upper_gamma(self) -> float:
        """Capsule tension with the upper liquid B (gamma when symmetric)."""
        return self.gamma if self.gamma_b is None else self.gamma_b

    @property
    def symmetric(self) -> bool:
        """True when both liquids wet the capsule alike (gamma_A = gamma_B)."""
        return self.upper_gamma == self.gamma

    def __post_init__(self):
        _validate(self)

    @property
    def tension_scale(self) -> float:
        """Tension unit T of the dimensionless problem: Y_2D, or gamma for a liquid."""
        return self.young if MODELS[self.model].elastic else self.gamma

    def dimensionless(self) -> "DimensionlessParameters":
        """The same problem in units of R0 and the tension scale."""
        scale = self.tension_scale
        return DimensionlessParameters(
            model=self.model,
            sigma=self.sigma / scale,
            gamma=self.gamma / scale,
            bending=self.bending / (scale * self.radius**2),
            poisson=self.poisson,
            gamma_b=None if self.gamma_b is None else self.gamma_b / scale,
        )

    def as_dict(self) -> dict:
        """Plain dictionary of the parameters (for JSON and HDF5 metadata); gamma_b resolved."""
        return dict(asdict(self), gamma_b=self.upper_gamma)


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
    bending : float
        E_B / (T R0^2) (the inverse Foppl-von Karman number for elastic models).
    poisson : float
    """

    model: str
    sigma: float
    gamma: float
    bending: float
    poisson: float
    gamma_b: float | None = None

    @property
    def upper_gamma(self) -> float:
        """gamma_B / T (gamma when symmetric)."""
        return self.gamma if self.gamma_b is None else self.gamma_b

    def replace(self, **changes) -> "DimensionlessParameters":
        """Copy with some fields changed."""
        values = asdict(self)
        values.update(changes)
        return DimensionlessParameters(**values)


def _require_finite(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"`{name}` must be a finite number, got {value!r}")


def _validate(p: ShapeParameters) -> None:
    if p.model not in MODELS:
        raise ValueError(f"`model` must be one of {', '.join(MODELS)}, got {p.model!r}")
    for name in ("sigma", "gamma", "young", "bending", "poisson", "radius"):
        _require_finite(name, getattr(p, name))
    if p.gamma_b is not None:
        _require_finite("gamma_b", p.gamma_b)
    for name in ("gamma", "young", "bending", "gamma_b"):
        value = getattr(p, name)
        if value is not None and value < 0:
            raise ValueError(f"`{name}` must be non-negative, got {value!r}")
    if p.radius <= 0:
        raise ValueError(f"`radius` must be positive, got {p.radius!r}")
    if not -1.0 < p.poisson < 1.0:
        raise ValueError(f"`poisson` must lie in (-1, 1), got {p.poisson!r}")
    _validate_model_moduli(p)


def _validate_model_moduli(p: ShapeParameters) -> None:
    model = MODELS[p.model]
    if not model.elastic:
        if p.young != 0 or p.bending != 0:
            raise ValueError(f"model {p.model!r} has no elastic moduli: leave `young` and `bending` at 0")
        if p.gamma <= 0 or p.upper_gamma <= 0:
            raise ValueError(f"model {p.model!r} needs a positive `gamma` (it is the only tension)")
        return
    if p.young <= 0:
        raise ValueError(f"model {p.model!r} needs a positive `young` (2D Young's modulus)")
    if not model.bends and p.bending != 0:
        raise ValueError(f"model {p.model!r} has no bending rigidity: use model 'shell' for `bending` > 0")
    if model.bends and p.bending <= 0:
        raise ValueError(f"model {p.model!r} needs a positive `bending`; use model 'membrane' for E_B = 0")
