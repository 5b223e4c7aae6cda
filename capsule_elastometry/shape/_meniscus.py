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

Like a shooting branch, a meniscus is integrated adaptively once and then replayed
on its frozen mesh (stretched onto the new interval when r_c moves), so that the
finite-difference Jacobian and the line search see a smooth function.

Dimensionless: lengths in R0; ``inverse_length_squared`` is (R0 / L_c)^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._equations import MENISCUS
from ._integrator import OK, integrate_adaptive, integrate_on_mesh
from ._segments import stretch_mesh
from ._state import HYDROSTATIC, MENISCUS_ANGLE, MENISCUS_EXCESS_AREA, MENISCUS_HEIGHT, MENISCUS_POTENTIAL, N_STATE

#: the inward integration starts this many capillary lengths beyond the contact line
FAR_FIELD = 16.0
#: length of the parameter array of the compiled right-hand side
N_PAR = HYDROSTATIC + 1
#: the mesh of a flat meniscus (a = 0) is that of this small-slope depth (any such is alike)
FLAT_MESH_AMPLITUDE = 1e-6
MAX_STEPS = 50000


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


def end_values(states: np.ndarray) -> MeniscusEnds:
    """The `MeniscusEnds` of end states of shape (..., N_STATE)."""
    return MeniscusEnds(-states[..., MENISCUS_HEIGHT], states[..., MENISCUS_ANGLE], states[..., MENISCUS_EXCESS_AREA],
                        states[..., MENISCUS_POTENTIAL])


def _parameters(inverse_length_squared: float) -> np.ndarray:
    par = np.zeros(N_PAR)
    par[HYDROSTATIC] = inverse_length_squared
    return par


def _start(contact_radius: float, amplitude: float, inverse_length_squared: float) -> tuple:
    """(t interval, state) of the small-slope far field at r = r_c + FAR_FIELD L_c, to the contact line."""
    from scipy.special import k0e, k1e  # here: importing scipy.special costs ~0.2 s, and only gravity needs it

    length = inverse_length_squared**-0.5
    x_contact = contact_radius / length
    decay = math.exp(-FAR_FIELD) / k0e(x_contact)
    state = np.zeros(N_STATE)
    state[MENISCUS_HEIGHT] = -amplitude * k0e(x_contact + FAR_FIELD) * decay
    state[MENISCUS_ANGLE] = math.atan(amplitude * k1e(x_contact + FAR_FIELD) * decay / length)
    return (-(contact_radius + FAR_FIELD * length), -contact_radius), state


def integrate(contact_radius: float, amplitude: float, inverse_length_squared: float, rtol: float):
    """Adaptive integration of one meniscus to the contact line.

    The absolute tolerance is rtol times the start's height: an absolute error
    there would grow inwards with the solution, by ~e^FAR_FIELD.

    Returns
    -------
    end : ndarray of shape (N_STATE,) or None
        State at the contact line (`end_values`); None if the meniscus turns vertical.
    mesh : ndarray or None
        The accepted mesh in t = -r, for `replay`.
    """
    probe = amplitude if amplitude != 0.0 else FLAT_MESH_AMPLITUDE
    (start, end), state = _start(contact_radius, probe, inverse_length_squared)
    mesh, states, status = integrate_adaptive(MENISCUS, _parameters(inverse_length_squared), state, start, end, rtol,
                                              rtol * abs(state[MENISCUS_HEIGHT]), MAX_STEPS)
    if status != OK or not np.all(np.isfinite(states[-1])):
        return None, None
    return (states[-1] if amplitude != 0.0 else np.zeros(N_STATE)), mesh


def replay(contact_radius, amplitude, inverse_length_squared: float, mesh: np.ndarray) -> np.ndarray:
    """End states of menisci on a frozen mesh (stretched to each one's interval), one per pair.

    Parameters
    ----------
    contact_radius, amplitude : array_like of shape (B,)

    Returns
    -------
    ndarray of shape (B, N_STATE)
        NaN for a meniscus that turns vertical.
    """
    par = _parameters(inverse_length_squared)
    radii, amplitudes = np.broadcast_arrays(np.atleast_1d(contact_radius), np.atleast_1d(amplitude))
    ends = np.empty((radii.size, N_STATE))
    for row, (radius, value) in enumerate(zip(radii, amplitudes)):
        (start, end), state = _start(radius, value, inverse_length_squared)
        ends[row] = integrate_on_mesh(MENISCUS, par, state, stretch_mesh(mesh, start, end))[-1]
    return ends


def meniscus_ends(contact_radius, amplitude, inverse_length_squared: float, rtol: float = 1e-10) -> MeniscusEnds | None:
    """The meniscus at the contact line for each (contact radius, amplitude) pair, each integrated adaptively.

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
    ends = np.empty(radii.shape + (N_STATE,))
    for index in np.ndindex(radii.shape):
        ends[index], mesh = integrate(float(radii[index]), float(amplitudes[index]), inverse_length_squared, rtol)
        if mesh is None:
            return None
    return end_values(ends)


def meniscus_profile(contact_radius: float, amplitude: float, inverse_length_squared: float,
                     rtol: float = 1e-10, subdivisions: int = 4):
    """The meniscus z(r) from the contact line out to r_c + FAR_FIELD L_c.

    Returns
    -------
    r, z : ndarray
        Increasing r, on the adaptive integration mesh with each step cut into
        ``subdivisions`` (dimensionless); None, None if the meniscus turns vertical.
    """
    _, mesh = integrate(contact_radius, amplitude, inverse_length_squared, rtol)
    if mesh is None:
        return None, None
    (start, end), state = _start(contact_radius, amplitude, inverse_length_squared)
    nodes = np.arange(mesh.size)
    fine = np.interp(np.linspace(0, mesh.size - 1, (mesh.size - 1) * subdivisions + 1), nodes, mesh)
    states = integrate_on_mesh(MENISCUS, _parameters(inverse_length_squared), state, stretch_mesh(fine, start, end))
    return -fine[::-1], states[::-1, MENISCUS_HEIGHT].copy()
