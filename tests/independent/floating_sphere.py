"""Independent check: a rigid sphere floating at a liquid-liquid interface under gravity.

Standalone (numpy/scipy only); it shares no code with ``capsule_elastometry``.
The classical problem (e.g. Vella, Annu. Rev. Fluid Mech. 47, 2015): a sphere of
radius R and density rho_C between a lower liquid A and an upper liquid B of
interface tension sigma, z up, z = 0 the far-field interface.

- Geometry: the sphere's centre at z0; the contact line at the polar angle
  alpha from its lowest point, r_c = R sin(alpha), z_c = z0 - R cos(alpha).
- Young's law at the contact line: the angle between the sphere and the
  meniscus, measured through liquid A, is theta_A with
  cos(theta_A) = (gamma_B - gamma_A) / sigma (gamma_A, gamma_B the sphere's
  tensions with A and B); the meniscus leaves the sphere at the slope angle
  theta = alpha + theta_A - pi.
- Meniscus: z(r), r >= r_c, obeys sigma * (mean curvature) = (rho_A - rho_B) g z,
  exactly: dz/dr = tan(phi), d(r sin(phi))/dr = r z / L_c^2. It is solved as a
  boundary-value problem by collocation (scipy's solve_bvp) on
  [r_c, r_c + OUTER * L_c], with phi(r_c) = theta and, at the outer end, the
  Robin condition z' = -z K1 / (L_c K0) of the decaying small-slope solution.
- Vertical force balance on the sphere: the pressures of the liquids
  (p = -rho_A g z below the contact line, -rho_B g z above it) integrated over
  its surface, its weight rho_C g V and the meniscus' pull 2 pi r_c sigma sin(theta)
  add up to zero. The pressure integral is done by quadrature over the sphere,
  not from a closed form.

`float_sphere` finds alpha by a root search of that balance, bracketed by
stepping away from the weightless sphere's contact line (the first root met is
the equilibrium continued from it).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import quad, solve_bvp
from scipy.optimize import brentq
from scipy.special import k0, k1

#: the meniscus is solved out to this many capillary lengths beyond the contact line
OUTER = 14.0


def meniscus_depth(contact_radius: float, angle: float, capillary_length: float) -> float:
    """Depth h_m = -z(r_c) of the decaying meniscus that leaves r_c at the slope angle ``angle``."""
    length = capillary_length
    outer = contact_radius + OUTER * length
    r = np.linspace(contact_radius, outer, 400)
    # small-slope guess: z = -A K0(r / L), tan(phi) = A K1(r / L) / L
    amplitude = math.tan(angle) * length / k1(contact_radius / length)
    guess = np.vstack([-amplitude * k0(r / length), np.arctan(amplitude * k1(r / length) / length)])

    def equations(radius, y):
        z, phi = y
        return np.vstack([np.tan(phi), (z / length**2 - np.sin(phi) / radius) / np.cos(phi)])

    def boundary(start, end):
        ratio = k1(outer / length) / (length * k0(outer / length))
        return np.array([start[1] - angle, math.tan(end[1]) + ratio * end[0]])

    solution = solve_bvp(equations, boundary, r, guess, tol=1e-10, max_nodes=200000)
    if not solution.success:
        raise RuntimeError(f"meniscus BVP: {solution.message}")
    return float(-solution.sol(contact_radius)[0])


def vertical_force(alpha: float, radius: float, sigma: float, theta_a: float, densities, gravity: float):
    """Net upward force on the sphere with its contact line at ``alpha``, and that state.

    Returns
    -------
    force : float
        Pressure force + weight + meniscus pull (zero in equilibrium).
    state : dict
        contact_radius, contact_height (z_c), meniscus_angle, meniscus_depth,
        centre (z0), top (z of the highest point).
    """
    rho_a, rho_b, rho_c = densities
    length = math.sqrt(sigma / ((rho_a - rho_b) * gravity))
    angle = alpha + theta_a - math.pi
    contact_radius = radius * math.sin(alpha)
    depth = meniscus_depth(contact_radius, angle, length)
    centre = -depth + radius * math.cos(alpha)

    def pressure_force(beta, rho):
        # outward normal (sin b, -cos b): the upward force of pressure p on dA is -p n_z dA = p cos b dA
        z = centre - radius * math.cos(beta)
        return -rho * gravity * z * math.cos(beta) * 2.0 * math.pi * radius**2 * math.sin(beta)

    lift = (quad(pressure_force, 0.0, alpha, args=(rho_a,), epsabs=1e-14, epsrel=1e-13)[0]
            + quad(pressure_force, alpha, math.pi, args=(rho_b,), epsabs=1e-14, epsrel=1e-13)[0])
    weight = rho_c * gravity * 4.0 * math.pi * radius**3 / 3.0
    force = lift - weight + 2.0 * math.pi * contact_radius * sigma * math.sin(angle)
    state = dict(contact_radius=contact_radius, contact_height=-depth, meniscus_angle=angle, meniscus_depth=depth,
                 centre=centre, top=centre + radius)
    return force, state


def float_sphere(radius: float, sigma: float, gamma_a: float, gamma_b: float, densities, gravity: float,
                 step: float = 0.05) -> dict:
    """Equilibrium of the floating sphere: the `vertical_force` state at its root in alpha.

    The root is bracketed by steps of ``step`` (rad) from the contact line of the
    weightless sphere, alpha0 = pi - theta_A, in the direction the net force
    pushes the sphere (up the sphere if it is heavy).
    """
    theta_a = math.acos((gamma_b - gamma_a) / sigma)
    alpha0 = math.pi - theta_a

    def balance(alpha):
        return vertical_force(alpha, radius, sigma, theta_a, densities, gravity)[0]

    low, force = alpha0, balance(alpha0)
    direction = 1.0 if force < 0 else -1.0  # a heavy sphere sinks: the contact line moves up its surface
    high = low + direction * step
    while balance(high) * force > 0:
        low, high = high, high + direction * step
    alpha = brentq(balance, min(low, high), max(low, high), xtol=1e-13, rtol=1e-13)
    state = vertical_force(alpha, radius, sigma, theta_a, densities, gravity)[1]
    return dict(state, alpha=alpha, theta_a=theta_a)
