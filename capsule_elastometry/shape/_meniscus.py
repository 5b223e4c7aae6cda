"""The meniscus: the liquid-liquid interface around a capsule under gravity (paper eq. zAB).

Outside the contact line, r >= r_c, the interface z(r) obeys the axisymmetric
Young-Laplace equation with the hydrostatic pressure jump, exactly (no small-slope
approximation): d(r sin phi)/dr = r z / L_c^2, dz/dr = tan phi, z -> 0 far away
(`_equations.meniscus_rhs`). Far from the capsule the slope is small and the
decaying solution is z = -A K0(r / L_c). The family of menisci is therefore one
parameter, its far-field amplitude A; it is written here as the depth it would
have in small-slope theory, a = A K0(r_c / L_c), which is close to the true depth
and well scaled for any L_c. A meniscus is integrated inwards, where the decaying
solution grows (a stable direction), from r_c + FAR_FIELD * L_c, where the
small-slope start is exact to O(e^(-2 FAR_FIELD)).

Dimensionless: lengths in R0; ``inverse_length_squared`` is (R0 / L_c)^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import k0e, k1e

from ._equations import MENISCUS
from ._integrator import OK, integrate_adaptive, integrate_on_mesh
from ._state import HYDROSTATIC, MENISCUS_ANGLE, MENISCUS_EXCESS_AREA, MENISCUS_HEIGHT, MENISCUS_POTENTIAL, N_STATE

#: the inward integration starts this many capillary lengths beyond the contact line
FAR_FIELD = 16.0
#: length of the parameter array of the compiled right-hand side
N_PAR = HYDROSTATIC + 1


@dataclass(frozen=True)
class MeniscusEnds:
    """The meniscus at the contact line, for a batch of contact radii and amplitudes.

    Attributes
    ----------
    depth : ndarray
        h_m = -z(r_c), positive when the contact line lies below the far-field interface.
    angle : ndarray
        theta = the slope angle at r_c, positive when the meniscus descends towards the capsule.
    excess_area : ndarray
        Integral of 2 pi r (sec phi - 1) dr over r > r_c (the area beyond the flat annulus).
    potential : ndarray
        Integral of pi r z^2 dr over r > r_c (times (rho_A - rho_B) g: the potential
        energy of the liquid the meniscus displaced).
    """

    depth: np.ndarray
    angle: np.ndarray
    excess_area: np.ndarray
    potential: np.ndarray


def _parameters(inverse_length_squared: float) -> np.ndarray:
    par = np.zeros(N_PAR)
    par[HYDROSTATIC] = inverse_length_squared
    return par


def _start(contact_radius: float, amplitude: float, length: float) -> tuple:
    """(t_start, state) of the small-slope far field at r = r_c + FAR_FIELD L_c."""
    x_contact = contact_radius / length
    x_far = x_contact + FAR_FIELD
    decay = math.exp(-FAR_FIELD) / k0e(x_contact)
    state = np.zeros(N_STATE)
    state[MENISCUS_HEIGHT] = -amplitude * k0e(x_far) * decay
    state[MENISCUS_ANGLE] = math.atan(amplitude * k1e(x_far) * decay / length)
    return -(contact_radius + FAR_FIELD * length), state


def _tolerances(state, rtol: float) -> tuple:
    """(rtol, atol) resolving the start's tiny height to rtol: an absolute error there
    would grow inwards with the solution, by ~e^FAR_FIELD."""
    return rtol, rtol * abs(state[MENISCUS_HEIGHT])


def meniscus_ends(contact_radius, amplitude, inverse_length_squared: float, rtol: float = 1e-10,
                  max_steps: int = 50000) -> MeniscusEnds | None:
    """The meniscus at the contact line for each (contact radius, amplitude) pair.

    Parameters
    ----------
    contact_radius, amplitude : array_like of the same shape
        r_c and the small-slope depth a = A K0(r_c / L_c) of the far-field amplitude A.
    inverse_length_squared : float
        (R0 / L_c)^2 > 0.
    rtol : float
        Relative tolerance of the integration.

    Returns
    -------
    MeniscusEnds or None
        None when a meniscus turns vertical on its way in (it is then no graph z(r):
        no meniscus of that amplitude reaches the contact line).
    """
    radii, amplitudes = np.broadcast_arrays(np.asarray(contact_radius, float), np.asarray(amplitude, float))
    shape = radii.shape
    radii, amplitudes = radii.ravel(), amplitudes.ravel()
    ends = np.zeros((radii.size, N_STATE))
    moving = np.flatnonzero(amplitudes != 0.0)  # a = 0 is the flat interface
    if moving.size:
        pairs, inverse = np.unique(np.column_stack([radii[moving], amplitudes[moving]]), axis=0,
                                   return_inverse=True)
        solved = _integrate_batch(pairs, inverse_length_squared, rtol, max_steps)
        if solved is None:
            return None
        ends[moving] = solved[inverse.ravel()]
    return MeniscusEnds(*(-ends[:, MENISCUS_HEIGHT].reshape(shape),
                          ends[:, MENISCUS_ANGLE].reshape(shape),
                          ends[:, MENISCUS_EXCESS_AREA].reshape(shape),
                          ends[:, MENISCUS_POTENTIAL].reshape(shape)))


def _integrate_batch(pairs, inverse_length_squared, rtol, max_steps):
    length = inverse_length_squared**-0.5
    par = _parameters(inverse_length_squared)
    ends = np.empty((len(pairs), N_STATE))
    for row, (radius, amplitude) in enumerate(pairs):
        start, state = _start(radius, amplitude, length)
        rtol_row, atol = _tolerances(state, rtol)
        _, states, status = integrate_adaptive(MENISCUS, par, state, start, -radius, rtol_row, atol, max_steps)
        if status != OK or not np.all(np.isfinite(states[-1])):
            return None
        ends[row] = states[-1]
    return ends


def meniscus_profile(contact_radius: float, amplitude: float, inverse_length_squared: float,
                     rtol: float = 1e-10, subdivisions: int = 4):
    """The meniscus z(r) from the contact line out to r_c + FAR_FIELD L_c.

    Returns
    -------
    r, z : ndarray
        Increasing r, on the adaptive integration mesh with each step cut into
        ``subdivisions`` (dimensionless); None, None if the meniscus turns vertical.
    """
    length = inverse_length_squared**-0.5
    start, state = _start(contact_radius, amplitude, length)
    if amplitude == 0.0:
        r = np.linspace(contact_radius, -start, 2)
        return r, np.zeros(2)
    par = _parameters(inverse_length_squared)
    rtol_used, atol = _tolerances(state, rtol)
    mesh, _, status = integrate_adaptive(MENISCUS, par, state, start, -contact_radius, rtol_used, atol, 50000)
    if status != OK:
        return None, None
    nodes = np.arange(mesh.size)
    fine = np.interp(np.linspace(0, mesh.size - 1, (mesh.size - 1) * subdivisions + 1), nodes, mesh)
    states = integrate_on_mesh(MENISCUS, par, state, fine)
    return -fine[::-1], states[::-1, MENISCUS_HEIGHT].copy()
