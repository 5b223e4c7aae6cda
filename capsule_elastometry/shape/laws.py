"""Constitutive laws of the shell: the stretching laws as objects, and the bending law.

Dimensionless: lengths in units of R0, tensions in units of Y_2D, bending moments
in units of Y_2D R0, so the rest curvatures are 1. Tensions are Cauchy tensions
(per deformed length); the capsule-liquid tension gamma adds isotropically to
both.

A stretching law is a `StretchingLaw`: its energy density per rest area w, the
two tensions tau_s = gamma + (1/lambda_phi) dw/dlambda_s and
tau_phi = gamma + (1/lambda_s) dw/dlambda_phi, their isotropic value, and the
inversion for lambda_s at given tau_s and lambda_phi, which the shape equations
need. Every law takes the small-strain Y_2D (and nu where it has one), so all
agree to first order in the strain:

- ``hooke`` (paper eq. constitutive-laws): w = [e_s^2 + 2 nu e_s e_phi + e_phi^2] / (2 (1 - nu^2)),
  e = lambda - 1; any nu in (-1, 1);
- ``neo-hookean``: w = (G/2) (ls^2 + lp^2 + ls^-2 lp^-2 - 3), G = Y_2D / 3, nu = 1/2 only;
- ``mooney-rivlin``: w = (G/2) [psi (ls^2 + lp^2 + ls^-2 lp^-2 - 3) + (1 - psi) (ls^-2 + lp^-2 + ls^2 lp^2 - 3)],
  G = Y_2D / 3, 0 <= psi <= 1 (psi = 1 is neo-Hookean), nu = 1/2 only;
- ``skalak``: w = (G/4) [I1^2 + 2 I1 - 2 I2 + C I2^2], I1 = ls^2 + lp^2 - 2, I2 = ls^2 lp^2 - 1,
  C = nu / (1 - nu), G = Y_2D (1 + C) / (2 (1 + 2C)), 0 < nu < 1.

The compiled kernels (and the bending law, the same for every stretching law)
live in `_constitutive`; a new law is an entry of `LAWS` and its kernels there.
This module loads no compiled code until a law is evaluated, so the command
line can list the laws at once.
"""

from dataclasses import dataclass

#: kernel families of `_constitutive` (neo-Hookean is Mooney-Rivlin at psi = 1)
HOOKE_KERNELS, MOONEY_RIVLIN_KERNELS, SKALAK_KERNELS = range(3)


@dataclass(frozen=True)
class StretchingLaw:
    """A 2D stretching law, in units of Y_2D (the small-strain 2D Young's modulus).

    Attributes
    ----------
    name : str
        As the command line spells it.
    code : int
        Selects the law's kernels in `_constitutive`.
    poisson_range : (float, float)
        The open interval of Poisson ratios the law admits (None: only `fixed_poisson`).
    fixed_poisson : float or None
        The one Poisson ratio of an incompressible law (1/2).
    fixed_psi : float or None
        The Mooney-Rivlin fraction the law fixes (1 for neo-Hookean); None where
        it is a parameter (Mooney-Rivlin) or has no meaning.
    uses_psi : bool
        Whether the Mooney-Rivlin fraction psi enters w.

    The methods take stretches (scalars or arrays, broadcast), gamma and the
    constants nu and psi, and return tensions in units of Y_2D (energies in
    units of Y_2D R0^2 per rest area R0^2).
    """

    name: str
    code: int
    poisson_range: tuple | None = (-1.0, 1.0)
    fixed_poisson: float | None = None
    fixed_psi: float | None = None
    uses_psi: bool = False

    def check(self, poisson: float, psi: float) -> None:
        """Raise ValueError naming what the law does not admit."""
        if self.fixed_poisson is not None and poisson != self.fixed_poisson:
            raise ValueError(f"law {self.name!r} admits only `poisson` = {self.fixed_poisson:g} "
                             f"(incompressible), got {poisson!r}")
        if self.poisson_range is not None and not self.poisson_range[0] < poisson < self.poisson_range[1]:
            low, high = self.poisson_range
            raise ValueError(f"law {self.name!r} needs `poisson` in ({low:g}, {high:g}), got {poisson!r}")
        if self.uses_psi and self.fixed_psi is None and not 0.0 <= psi <= 1.0:
            raise ValueError(f"`mooney_rivlin_psi` must lie in [0, 1], got {psi!r}")

    def psi(self, psi: float) -> float:
        """The Mooney-Rivlin fraction the kernels get (the fixed one where the law fixes it)."""
        return self.fixed_psi if self.fixed_psi is not None else psi

    def energy_density(self, lambda_s, lambda_phi, poisson=0.5, psi=1.0):
        """w(lambda_s, lambda_phi) per rest area."""
        return _broadcast(_kernels().energy_density, self.code, lambda_s, lambda_phi, poisson, self.psi(psi))

    def meridional_tension(self, lambda_s, lambda_phi, gamma=0.0, poisson=0.5, psi=1.0):
        """tau_s = gamma + (1/lambda_phi) dw/dlambda_s."""
        return _broadcast(_kernels().meridional_tension, self.code, lambda_s, lambda_phi, gamma, poisson,
                          self.psi(psi))

    def hoop_tension(self, lambda_s, lambda_phi, gamma=0.0, poisson=0.5, psi=1.0):
        """tau_phi = gamma + (1/lambda_s) dw/dlambda_phi."""
        return _broadcast(_kernels().hoop_tension, self.code, lambda_s, lambda_phi, gamma, poisson, self.psi(psi))

    def isotropic_tension(self, stretch, gamma=0.0, poisson=0.5, psi=1.0):
        """The tension at lambda_s = lambda_phi = stretch."""
        return _broadcast(_kernels().isotropic_tension, self.code, stretch, gamma, poisson, self.psi(psi))

    def meridional_stretch(self, tau_s, lambda_phi, gamma=0.0, poisson=0.5, psi=1.0):
        """lambda_s at meridional tension tau_s and hoop stretch lambda_phi (NaN where the law has none)."""
        return _broadcast(_kernels().meridional_stretch, self.code, tau_s, lambda_phi, gamma, poisson, self.psi(psi))


def _kernels():
    from . import _constitutive

    return _constitutive


def _broadcast(kernel, code, *arguments):
    """A compiled scalar kernel over broadcast arrays (a float for scalar input)."""
    import numpy as np

    values = np.vectorize(lambda *scalars: kernel(code, *scalars), otypes=[float])(*arguments)
    return float(values) if np.ndim(values) == 0 else values


HOOKE = StretchingLaw("hooke", HOOKE_KERNELS)
NEO_HOOKEAN = StretchingLaw("neo-hookean", MOONEY_RIVLIN_KERNELS, poisson_range=None, fixed_poisson=0.5,
                            fixed_psi=1.0, uses_psi=True)
MOONEY_RIVLIN = StretchingLaw("mooney-rivlin", MOONEY_RIVLIN_KERNELS, poisson_range=None, fixed_poisson=0.5,
                              uses_psi=True)
SKALAK = StretchingLaw("skalak", SKALAK_KERNELS, poisson_range=(0.0, 1.0))

#: law name -> law, in the order the command line lists them
LAWS = {law.name: law for law in (HOOKE, NEO_HOOKEAN, MOONEY_RIVLIN, SKALAK)}
