"""Shape equations of an axisymmetric capsule (paper eqs. shape-equations,
thin-shape-equations, laplace-young-se), the series start at the apex, and
the equation of the meniscus around it under gravity (paper eq. zAB).

Dimensionless units: lengths in R0, tensions in the tension scale T (Y_2D for
elastic models, gamma for the liquid), so the rest shape is the unit sphere with
rest arc length s0 in [0, pi] measured from the lower apex and r0 = sin(s0).
The liquid has no rest shape: its s0 is the arc length itself.

The state vector has N_STATE entries for every model (unused ones stay 0):
r, z, psi, tau_s, m_s, q, and the running integrals of the enclosed volume,
the stretching energy, the bending energy, the deformed area and the first
moment of the volume.

``par`` is the float array (p0, gamma, E_B, nu, law code, Mooney-Rivlin psi,
hydrostatic gradient): the pressure across the wall is p0 + par[HYDROSTATIC] z,
z from the branch's apex (docs/gravity.md).
"""

import math

import numpy as np
from numba import njit

from ._state import (
    AREA, BENDING, EB, GAMMA, HYDROSTATIC, LAW, MENISCUS_ANGLE, MENISCUS_EXCESS_AREA, MENISCUS_HEIGHT,
    MENISCUS_POTENTIAL, MOMENT, N_CLOSURE, N_STATE, NU, P0, PSI, PSI_MR, R, SHEAR, STRETCHING, TAU, VOLUME,
    VOLUME_MOMENT, Z,
)
from ._constitutive import (
    bending_energy_density, energy_density, hoop_moment, hoop_tension, isotropic_tension, meridional_bending_strain,
    meridional_stretch,
)
from .models import MODELS

#: model codes, the only thing the compiled kernels know of `models` (numba freezes them as constants)
LIQUID, MEMBRANE, SHELL = (MODELS[name].code for name in ("liquid", "membrane", "shell"))
#: code of the meniscus equation (not a capsule model), integrated by the same kernels
MENISCUS = -1


@njit(cache=True, error_model="numpy", inline="always")
def closure(model, s0, y, par):
    """Close the state with the constitutive law.

    Returns
    -------
    tuple of float
        (lambda_s, lambda_phi, tau_phi, kappa_s, kappa_phi, m_phi, K_s, K_phi);
        NaNs where the state is unphysical (r <= 0, lambda_s <= 0, or a
        membrane with tau_s <= 0, for which the equations are singular).
    """
    nan = math.nan
    r, psi, tau = y[R], y[PSI], y[TAU]
    p0, gamma, bending, poisson = par[P0] + par[HYDROSTATIC] * y[Z], par[GAMMA], par[EB], par[NU]
    if not r > 0.0:
        return nan, nan, nan, nan, nan, nan, nan, nan
    kappa_phi = math.sin(psi) / r
    if model == LIQUID:
        return 1.0, 1.0, gamma, p0 / gamma - kappa_phi, kappa_phi, 0.0, 0.0, 0.0
    lambda_phi = r / math.sin(s0)
    law, psi_mr = par[LAW], par[PSI_MR]
    lambda_s = meridional_stretch(law, tau, lambda_phi, gamma, poisson, psi_mr)
    if not lambda_s > 0.0:
        return nan, nan, nan, nan, nan, nan, nan, nan
    tau_phi = hoop_tension(law, lambda_s, lambda_phi, gamma, poisson, psi_mr)
    if model == MEMBRANE:
        if not tau > 0.0:
            return nan, nan, nan, nan, nan, nan, nan, nan
        kappa_s = (p0 - kappa_phi * tau_phi) / tau
        return lambda_s, lambda_phi, tau_phi, kappa_s, kappa_phi, 0.0, 0.0, 0.0
    hoop_strain = lambda_phi * kappa_phi - 1.0
    meridional_strain = meridional_bending_strain(y[MOMENT], hoop_strain, lambda_phi, bending, poisson)
    kappa_s = (meridional_strain + 1.0) / lambda_s
    m_phi = hoop_moment(meridional_strain, hoop_strain, lambda_s, bending, poisson)
    return lambda_s, lambda_phi, tau_phi, kappa_s, kappa_phi, m_phi, meridional_strain, hoop_strain


# rhs and closure are inlined where they are called (numba's IR inlining; LLVM left them calls, each passing
# the arrays as exploded structs): the same arithmetic, an integration step ~19 % faster
@njit(cache=True, error_model="numpy", inline="always")
def rhs(model, s0, y, par, dyds):
    """Write d(state)/ds0 into ``dyds`` (all NaN for an unphysical state); the meniscus: see `meniscus_rhs`."""
    if model == MENISCUS:
        meniscus_rhs(s0, y, par, dyds)
        return
    lambda_s, lambda_phi, tau_phi, kappa_s, kappa_phi, m_phi, k_s, k_phi = closure(model, s0, y, par)
    r, psi, tau, m_s, q = y[R], y[PSI], y[TAU], y[MOMENT], y[SHEAR]
    cos_psi = math.cos(psi)
    sin_psi = math.sin(psi)
    dyds[R] = lambda_s * cos_psi
    dyds[Z] = lambda_s * sin_psi
    dyds[PSI] = lambda_s * kappa_s
    dyds[VOLUME] = math.pi * r * r * lambda_s * sin_psi
    dyds[AREA] = 2.0 * math.pi * r * lambda_s
    dyds[VOLUME_MOMENT] = dyds[VOLUME] * y[Z]
    dyds[TAU] = 0.0
    dyds[MOMENT] = 0.0
    dyds[SHEAR] = 0.0
    dyds[STRETCHING] = 0.0
    dyds[BENDING] = 0.0
    if model == LIQUID:
        return
    rest_area = 2.0 * math.pi * math.sin(s0)
    dyds[TAU] = lambda_s * ((tau_phi - tau) / r * cos_psi + kappa_s * q)
    dyds[STRETCHING] = energy_density(par[LAW], lambda_s, lambda_phi, par[NU], par[PSI_MR]) * rest_area
    if model == SHELL:
        dyds[MOMENT] = lambda_s * ((m_phi - m_s) / r * cos_psi - q)
        dyds[SHEAR] = lambda_s * (-kappa_s * tau - kappa_phi * tau_phi - q / r * cos_psi + par[P0]
                                  + par[HYDROSTATIC] * y[Z])
        dyds[BENDING] = bending_energy_density(k_s, k_phi, par[EB], par[NU]) * rest_area


@njit(cache=True, error_model="numpy")
def apex_state(model, stretch0, curvature0, par, eps):
    """State at s0 = eps from the series solution about the (singular) apex.

    The apex is isotropic: lambda_s = lambda_phi = stretch0, tau_s = tau_phi = tau0,
    kappa_s = kappa_phi = kappa0. To first order in s0, r = lambda0 s0,
    psi = lambda0 kappa0 s0, z = lambda0^2 kappa0 s0^2 / 2, q = q1 s0 with
    q1 = lambda0 (p0/2 - tau0 kappa0) (from the q equation, or the z force balance),
    tau_s and m_s constant; the neglected terms are O(eps^2) relative.

    Parameters
    ----------
    stretch0 : float
        Apex stretch lambda0 (ignored for the liquid).
    curvature0 : float
        Apex curvature kappa0 (shell only; the membrane has kappa0 = p0 / (2 tau0)
        and the liquid kappa0 = p0 / (2 gamma)).
    par : ndarray
        (p0, gamma, E_B, nu).
    eps : float
        Start offset from the apex, in units of R0.
    """
    p0, gamma, bending, poisson = par[P0], par[GAMMA], par[EB], par[NU]
    y = np.zeros(N_STATE)
    area0 = math.pi * eps * eps
    if model == LIQUID:
        kappa0 = p0 / (2.0 * gamma)
        y[R] = eps
        y[PSI] = kappa0 * eps
        y[Z] = 0.5 * kappa0 * eps * eps
        y[TAU] = gamma
        y[VOLUME] = 0.25 * math.pi * kappa0 * eps**4
        y[VOLUME_MOMENT] = math.pi * kappa0**2 * eps**6 / 12.0
        y[AREA] = area0
        return y
    tau0 = isotropic_tension(par[LAW], stretch0, gamma, poisson, par[PSI_MR])
    kappa0 = curvature0 if model == SHELL else p0 / (2.0 * tau0)
    y[R] = stretch0 * math.sin(eps)
    y[PSI] = stretch0 * kappa0 * eps
    y[Z] = 0.5 * stretch0 * stretch0 * kappa0 * eps * eps
    y[TAU] = tau0
    y[VOLUME] = 0.25 * math.pi * stretch0**4 * kappa0 * eps**4
    y[VOLUME_MOMENT] = math.pi * stretch0**6 * kappa0**2 * eps**6 / 12.0
    y[STRETCHING] = energy_density(par[LAW], stretch0, stretch0, poisson, par[PSI_MR]) * area0
    y[AREA] = stretch0 * stretch0 * area0
    if model == SHELL:
        strain0 = stretch0 * kappa0 - 1.0
        y[MOMENT] = bending * (1.0 + poisson) * strain0 / stretch0
        y[SHEAR] = stretch0 * (0.5 * p0 - tau0 * kappa0) * eps
        y[BENDING] = bending_energy_density(strain0, strain0, bending, poisson) * area0
    return y


@njit(cache=True, error_model="numpy")
def meniscus_rhs(t, y, par, dyds):
    """The axisymmetric meniscus z(r) outside the capsule, integrated inwards in t = -r.

    Young-Laplace for the liquid-liquid interface of tension sigma with the
    hydrostatic pressure jump (rho_A - rho_B) g z: d(r sin phi)/dr = r z / L_c^2,
    dz/dr = tan phi (paper eq. zAB, exact). par[HYDROSTATIC] is 1/L_c^2 (units of
    R0^-2). Also integrated: the excess area 2 pi r (sec phi - 1) and pi r z^2 (the
    potential energy of the displaced liquid per (rho_A - rho_B) g). NaN where the
    meniscus turns vertical (cos phi <= 0): it is then no graph z(r).
    """
    for i in range(dyds.size):
        dyds[i] = 0.0
    r, z, phi = -t, y[MENISCUS_HEIGHT], y[MENISCUS_ANGLE]
    cos_phi = math.cos(phi)
    if not (cos_phi > 0.0 and r > 0.0):
        for i in range(dyds.size):
            dyds[i] = math.nan
        return
    sin_phi = math.sin(phi)
    dyds[MENISCUS_HEIGHT] = -sin_phi / cos_phi
    dyds[MENISCUS_ANGLE] = -(par[HYDROSTATIC] * z - sin_phi / r) / cos_phi
    half = math.sin(0.5 * phi)
    dyds[MENISCUS_EXCESS_AREA] = 4.0 * math.pi * r * half * half / cos_phi
    dyds[MENISCUS_POTENTIAL] = math.pi * r * z * z


@njit(cache=True, error_model="numpy")
def profile_closure(model, s0, states, par):
    """Closure quantities at every point of a profile.

    Parameters
    ----------
    s0 : ndarray of shape (N,)
    states : ndarray of shape (N, N_STATE)

    Returns
    -------
    ndarray of shape (N, N_CLOSURE), columns as in `closure`.
    """
    out = np.empty((s0.size, N_CLOSURE))
    for i in range(s0.size):
        values = closure(model, s0[i], states[i], par)
        for j in range(N_CLOSURE):
            out[i, j] = values[j]
    return out
