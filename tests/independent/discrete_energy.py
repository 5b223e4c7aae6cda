"""Independent check: direct minimisation of a discretised shell energy.

This module is deliberately standalone (numpy/scipy only) and shares no code
with ``capsule_elastometry``.  It solves the symmetric adsorption problem of
an axisymmetric elastic shell (rest shape: unit sphere, small-strain 2D Young
modulus 1) at a liquid-liquid interface by minimising the free energy

    G = int w dA0 - sigma * pi * r(pi/2)**2,      V = 4 pi / 3 fixed,

with the energy density

    w = w_s(lambda_s, lambda_phi)
        + E_B/2 (K_s^2 + 2 nu K_s K_phi + K_phi^2) + gamma lambda_s lambda_phi,

where the stretching energy w_s is one of the laws of ``STRETCHING_LAWS``
(Hooke, neo-Hookean, Mooney-Rivlin, Skalak), written here from their
definitions with their own derivatives.

Discretisation
--------------
Only the lower half, rest arc length ``s0`` in ``[0, pi/2]``, is meshed; the
upper half is its mirror image.  Nodes ``s0_i = S(i/N)`` come from a smooth,
``N``-independent map ``S`` that clusters them logarithmically towards the
equator (bending boundary layer).  Unknowns are the tangent angles ``psi_i``
at the interior nodes (``psi_0 = 0`` at the apex, ``psi_N = pi/2`` at the
equator) and one meridional stretch ``lambda_j`` per segment.  Segment ``j``
is a straight chord of length ``lambda_j h_j`` at the mean angle of its end
nodes; the positions ``r_i, z_i`` follow by summation.  Energy densities are
evaluated at segment midpoints (midpoint rule, second order), the volume is
the exact volume of the resulting polygon of revolution (frusta).

Minimisation
------------
The Karush-Kuhn-Tucker equations ``grad G = p grad V``, ``V = V0`` are solved
by Newton's method with an analytic gradient and a Hessian obtained by
complex-step differentiation of that gradient (exact to rounding).  The
Lagrange multiplier ``p`` is the pressure ``p0``.  The load ``sigma`` is
ramped up from zero on the coarsest mesh (continuation); finer meshes start
from the interpolated coarse solution.  Each minimum is checked to be a
minimum (reduced Hessian positive definite).  Three nested meshes give
Richardson-extrapolated values with error estimates.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.interpolate import CubicSpline

HALF_PI = 0.5 * np.pi
VOLUME = 4.0 * np.pi / 3.0
_COMPLEX_STEP = 1e-30


# --------------------------------------------------------------------------
# stretching laws: (w, dw/dls, dw/dlp) as functions of (ls, lp, nu, psi)
# --------------------------------------------------------------------------

def _hooke(ls, lp, nu, psi):
    es, ep = ls - 1.0, lp - 1.0
    k = 1.0 / (1.0 - nu ** 2)
    return 0.5 * k * (es * es + 2 * nu * es * ep + ep * ep), k * (es + nu * ep), k * (ep + nu * es)


def _mooney_rivlin(ls, lp, nu, psi):
    # G = Y/3: psi (I1-type terms) + (1 - psi) (the inverse-stretch terms); psi = 1 is neo-Hookean
    g = 1.0 / 3.0
    a = ls * ls + lp * lp + 1.0 / (ls * ls * lp * lp) - 3.0
    b = 1.0 / (ls * ls) + 1.0 / (lp * lp) + ls * ls * lp * lp - 3.0
    da_ds, da_dp = 2 * ls - 2 / (ls ** 3 * lp * lp), 2 * lp - 2 / (lp ** 3 * ls * ls)
    db_ds, db_dp = -2 / ls ** 3 + 2 * ls * lp * lp, -2 / lp ** 3 + 2 * lp * ls * ls
    return (0.5 * g * (psi * a + (1 - psi) * b), 0.5 * g * (psi * da_ds + (1 - psi) * db_ds),
            0.5 * g * (psi * da_dp + (1 - psi) * db_dp))


def _skalak(ls, lp, nu, psi):
    c = nu / (1.0 - nu)
    g = (1.0 + c) / (2.0 * (1.0 + 2.0 * c))
    i1, i2 = ls * ls + lp * lp - 2.0, ls * ls * lp * lp - 1.0
    w = 0.25 * g * (i1 * i1 + 2 * i1 - 2 * i2 + c * i2 * i2)
    # dw/dI1 = G/4 (2 I1 + 2), dw/dI2 = G/4 (-2 + 2 C I2); dI1/dls = 2 ls, dI2/dls = 2 ls lp^2
    w1, w2 = 0.25 * g * (2 * i1 + 2), 0.25 * g * (-2 + 2 * c * i2)
    return w, w1 * 2 * ls + w2 * 2 * ls * lp * lp, w1 * 2 * lp + w2 * 2 * lp * ls * ls


STRETCHING_LAWS = {"hooke": _hooke, "neo-hookean": _mooney_rivlin, "mooney-rivlin": _mooney_rivlin,
                   "skalak": _skalak}


# --------------------------------------------------------------------------
# mesh
# --------------------------------------------------------------------------

def _layer_map(u, layer_width, fraction):
    """Computational coordinate of a point at distance ``u`` from the equator.

    Parameters
    ----------
    u : ndarray
        Rest arc-length distance from the equator, in ``[0, pi/2]``.
    layer_width : float
        Length scale below which the node spacing stops shrinking.
    fraction : float
        Fraction of the nodes distributed logarithmically.

    Returns
    -------
    ndarray
        Coordinate in ``[0, 1]``, 0 at the equator, increasing with ``u``.
    """
    log_part = np.log1p(u / layer_width) / np.log1p(HALF_PI / layer_width)
    return (1.0 - fraction) * u / HALF_PI + fraction * log_part


def rest_mesh(n_segments, layer_width, fraction=0.6):
    """Rest arc-length nodes on the lower half, clustered at the equator.

    The node map does not depend on ``n_segments``, so meshes with
    ``N`` and ``2N`` segments are nested and mesh errors scale as ``N**-2``.

    Parameters
    ----------
    n_segments : int
        Number of segments ``N``.
    layer_width : float
        Smallest resolved length scale (node spacing near the equator is
        about ``layer_width * log(pi / (2 layer_width)) / (fraction N)``).
    fraction : float, optional
        Fraction of the nodes in the logarithmic cluster.

    Returns
    -------
    ndarray
        ``N + 1`` increasing nodes from 0 (apex) to ``pi/2`` (equator).
    """
    xi = 1.0 - np.arange(n_segments + 1) / n_segments
    lo, hi = np.zeros_like(xi), np.full_like(xi, HALF_PI)
    for _ in range(110):  # bisection to machine precision
        mid = 0.5 * (lo + hi)
        above = _layer_map(mid, layer_width, fraction) > xi
        hi = np.where(above, mid, hi)
        lo = np.where(above, lo, mid)
    u = 0.5 * (lo + hi)
    u[0], u[-1] = HALF_PI, 0.0
    return HALF_PI - u


def default_layer_width(sigma, gamma, bending):
    """Guess of the smallest length scale of the solution near the equator.

    Uses the smaller of ``sqrt(E_B / (sigma + gamma))`` (tension-dominated
    bending layer) and ``sqrt(E_B) / (6.4 sigma**(2/3))`` (inverse edge
    curvature from the prefactor of the paper's eq. EBkappa1), divided by 3.
    This is deliberately on the small side (the computed edge radius is
    closer to ``sqrt(E_B) sigma**(-2/3)``): the logarithmic clustering of
    :func:`rest_mesh` resolves every scale above the layer width equally
    well, so too small a value only costs a few nodes.

    Parameters
    ----------
    sigma, gamma, bending : float
        Interface load, surface tension and bending modulus.

    Returns
    -------
    float
        Layer width passed to :func:`rest_mesh`.
    """
    scale = np.sqrt(bending / max(sigma + gamma, 1e-3))
    if sigma > 0:
        scale = min(scale, np.sqrt(bending) / (6.4 * sigma ** (2.0 / 3.0)))
    return float(min(scale / 3.0, 0.1))


# --------------------------------------------------------------------------
# discrete problem
# --------------------------------------------------------------------------

@dataclass
class ShellProblem:
    """Discretised symmetric half-shell.

    Parameters
    ----------
    sigma : float
        Interface tension (load at the equator).
    gamma : float
        Capsule-liquid surface tension (both sides).
    bending : float
        Bending modulus ``E_B`` (> 0).
    poisson : float
        Poisson ratio ``nu``.
    nodes : ndarray
        Rest arc-length nodes from :func:`rest_mesh`.
    target_volume : float, optional
        Enclosed volume imposed on the whole capsule (default ``4 pi / 3``).
    law : str, optional
        Key of ``STRETCHING_LAWS``.
    psi : float, optional
        Mooney-Rivlin fraction (1 for neo-Hookean).
    """

    sigma: float
    gamma: float
    bending: float
    poisson: float
    nodes: np.ndarray
    target_volume: float = VOLUME
    law: str = "hooke"
    psi: float = 1.0

    def stretching(self, g):
        """(w_s, dw_s/dlambda_s, dw_s/dlambda_phi) at the segment midpoints."""
        psi = 1.0 if self.law == "neo-hookean" else self.psi
        return STRETCHING_LAWS[self.law](g["lam"], g["rm"] / self.r0_mid, self.poisson, psi)

    def __post_init__(self):
        self.h = np.diff(self.nodes)
        self.s0_mid = 0.5 * (self.nodes[1:] + self.nodes[:-1])
        self.r0_mid = np.sin(self.s0_mid)
        # rest area of the segment, counted twice for both halves
        self.area = 2.0 * 2.0 * np.pi * self.r0_mid * self.h

    @property
    def n_segments(self):
        """int: number of segments ``N`` of the half contour."""
        return self.h.size

    @property
    def n_unknowns(self):
        """int: ``N - 1`` interior angles plus ``N`` stretches."""
        return 2 * self.n_segments - 1

    def split(self, x):
        """Full node angles and segment stretches from the unknowns.

        Parameters
        ----------
        x : ndarray, shape (..., n_unknowns)
            Unknowns ``[psi_1 .. psi_{N-1}, lambda_0 .. lambda_{N-1}]``.

        Returns
        -------
        psi : ndarray, shape (..., N + 1)
        lam : ndarray, shape (..., N)
        """
        n = self.n_segments
        shape = x.shape[:-1] + (1,)
        psi = np.concatenate(
            [np.zeros(shape), x[..., :n - 1], np.full(shape, HALF_PI)], axis=-1)
        return psi, x[..., n - 1:]

    def rest_state(self):
        """Unknowns of the undeformed sphere."""
        return np.concatenate([self.nodes[1:-1], np.ones(self.n_segments)])


def geometry(prob, x):
    """Contour, strains and curvatures of a discrete state.

    Parameters
    ----------
    prob : ShellProblem
    x : ndarray, shape (..., n_unknowns)

    Returns
    -------
    dict
        Node arrays ``psi, r`` and segment arrays ``lam, pm, dpsi, dr, dz,
        rm, e_s, e_phi, K_s, K_phi``.
    """
    psi, lam = prob.split(x)
    pm = 0.5 * (psi[..., 1:] + psi[..., :-1])
    dpsi = psi[..., 1:] - psi[..., :-1]
    length = lam * prob.h
    dr, dz = length * np.cos(pm), length * np.sin(pm)
    zero = np.zeros(dr.shape[:-1] + (1,))
    r = np.concatenate([zero, np.cumsum(dr, axis=-1)], axis=-1)
    rm = 0.5 * (r[..., 1:] + r[..., :-1])
    return dict(
        psi=psi, lam=lam, pm=pm, dpsi=dpsi, dr=dr, dz=dz, r=r, rm=rm,
        e_s=lam - 1.0, e_phi=rm / prob.r0_mid - 1.0,
        K_s=dpsi / prob.h - 1.0, K_phi=np.sin(pm) / prob.r0_mid - 1.0)


def energy_density(prob, g):
    """Energy density ``w`` at the segment midpoints."""
    nu = prob.poisson
    bend = g["K_s"] ** 2 + 2 * nu * g["K_s"] * g["K_phi"] + g["K_phi"] ** 2
    surface = g["lam"] * g["rm"] / prob.r0_mid
    return prob.stretching(g)[0] + 0.5 * prob.bending * bend + prob.gamma * surface


def free_energy(prob, x):
    """Total free energy ``G`` of the whole capsule (without ``-p0 V``)."""
    g = geometry(prob, x)
    elastic = np.sum(prob.area * energy_density(prob, g), axis=-1)
    return elastic - prob.sigma * np.pi * g["r"][..., -1] ** 2


def volume(prob, x):
    """Enclosed volume of the whole capsule (exact for the polygon)."""
    g = geometry(prob, x)
    r1, r2 = g["r"][..., :-1], g["r"][..., 1:]
    frusta = np.pi * g["dz"] * (r1 * r1 + r1 * r2 + r2 * r2) / 3.0
    return 2.0 * np.sum(frusta, axis=-1)


# --------------------------------------------------------------------------
# analytic gradients (reverse accumulation by hand)
# --------------------------------------------------------------------------

def _pull_back(prob, g, d_lam, d_pm, d_dpsi, d_r, d_dz):
    """Chain partial derivatives through ``r = cumsum(dr)`` to the unknowns.

    Parameters
    ----------
    prob : ShellProblem
    g : dict
        Output of :func:`geometry`.
    d_lam, d_pm, d_dpsi, d_dz : ndarray
        Partial derivatives with respect to the segment quantities, taken
        with the node radii held fixed.
    d_r : ndarray
        Partial derivatives with respect to the node radii ``r_0 .. r_N``.

    Returns
    -------
    ndarray
        Gradient with respect to the unknowns.
    """
    d_dr = np.flip(np.cumsum(np.flip(d_r[..., 1:], -1), -1), -1)
    lam_h = g["lam"] * prob.h
    cos_pm, sin_pm = np.cos(g["pm"]), np.sin(g["pm"])
    d_lam = d_lam + prob.h * (d_dr * cos_pm + d_dz * sin_pm)
    d_pm = d_pm + lam_h * (d_dz * cos_pm - d_dr * sin_pm)
    d_psi = np.zeros(g["psi"].shape, dtype=np.result_type(d_pm, d_dpsi))
    d_psi[..., :-1] += 0.5 * d_pm - d_dpsi
    d_psi[..., 1:] += 0.5 * d_pm + d_dpsi
    return np.concatenate([d_psi[..., 1:-1], d_lam], axis=-1)


def _rm_to_nodes(d_rm):
    """Derivatives w.r.t. node radii from those w.r.t. midpoint radii."""
    zero = np.zeros(d_rm.shape[:-1] + (1,), dtype=d_rm.dtype)
    return 0.5 * (np.concatenate([zero, d_rm], -1)
                  + np.concatenate([d_rm, zero], -1))


def energy_gradient(prob, x):
    """Analytic gradient of :func:`free_energy` with respect to ``x``."""
    g = geometry(prob, x)
    nu, a, r0 = prob.poisson, prob.area, prob.r0_mid
    _, tau_s, tau_phi = prob.stretching(g)  # nominal tensions dw/dlambda
    m_s = prob.bending * (g["K_s"] + nu * g["K_phi"])
    m_phi = prob.bending * (g["K_phi"] + nu * g["K_s"])
    d_lam = a * (tau_s + prob.gamma * g["rm"] / r0)
    d_pm = a * m_phi * np.cos(g["pm"]) / r0
    d_dpsi = a * m_s / prob.h
    d_r = _rm_to_nodes(a * (tau_phi + prob.gamma * g["lam"]) / r0)
    d_r[..., -1] -= 2.0 * np.pi * prob.sigma * g["r"][..., -1]
    return _pull_back(prob, g, d_lam, d_pm, d_dpsi, d_r, np.zeros_like(d_lam))


def volume_gradient(prob, x):
    """Analytic gradient of :func:`volume` with respect to ``x``."""
    g = geometry(prob, x)
    r1, r2, dz = g["r"][..., :-1], g["r"][..., 1:], g["dz"]
    d_dz = 2.0 * np.pi * (r1 * r1 + r1 * r2 + r2 * r2) / 3.0
    zero = np.zeros(dz.shape[:-1] + (1,), dtype=dz.dtype)
    d_left = 2.0 * np.pi * dz * (2 * r1 + r2) / 3.0
    d_right = 2.0 * np.pi * dz * (r1 + 2 * r2) / 3.0
    d_r = np.concatenate([d_left, zero], -1) + np.concatenate([zero, d_right], -1)
    return _pull_back(prob, g, np.zeros_like(dz), np.zeros_like(dz),
                      np.zeros_like(dz), d_r, d_dz)


def lagrangian_gradient(prob, x, pressure):
    """Gradient of ``G - p (V - V0)`` with respect to ``x``."""
    return energy_gradient(prob, x) - pressure * volume_gradient(prob, x)


def lagrangian_hessian(prob, x, pressure, block=256):
    """Hessian of the Lagrangian by complex-step differentiation.

    Parameters
    ----------
    prob : ShellProblem
    x : ndarray
        Unknowns.
    pressure : float
        Lagrange multiplier ``p``.
    block : int, optional
        Number of Hessian columns evaluated per vectorised call.

    Returns
    -------
    ndarray, shape (n, n)
        Symmetrised Hessian.
    """
    n = x.size
    hess = np.empty((n, n))
    for start in range(0, n, block):
        cols = np.arange(start, min(start + block, n))
        xc = np.repeat(x[None, :].astype(complex), cols.size, axis=0)
        xc[np.arange(cols.size), cols] += 1j * _COMPLEX_STEP
        hess[:, cols] = lagrangian_gradient(prob, xc, pressure).imag.T \
            / _COMPLEX_STEP
    return 0.5 * (hess + hess.T)


# --------------------------------------------------------------------------
# Newton solver for the KKT system
# --------------------------------------------------------------------------

def _kkt_residual(prob, x, pressure):
    """Stationarity and volume residuals."""
    return np.append(lagrangian_gradient(prob, x, pressure),
                     volume(prob, x) - prob.target_volume)


def _newton_step(prob, x, pressure):
    """Full Newton step ``(dx, dp)`` of the KKT system."""
    n = x.size
    kkt = np.zeros((n + 1, n + 1))
    kkt[:n, :n] = lagrangian_hessian(prob, x, pressure)
    grad_v = volume_gradient(prob, x)
    kkt[:n, n] = -grad_v
    kkt[n, :n] = grad_v
    step = scipy.linalg.solve(kkt, -_kkt_residual(prob, x, pressure))
    return step[:n], step[n]


def solve_kkt(prob, x, pressure, tol=1e-11, max_iter=60, max_change=0.1):
    """Newton iteration with step limitation and backtracking.

    Parameters
    ----------
    prob : ShellProblem
    x : ndarray
        Initial unknowns.
    pressure : float
        Initial Lagrange multiplier.
    tol : float, optional
        Convergence when a full step changes no unknown by more than ``tol``.
    max_iter : int, optional
        Maximum number of Newton steps.
    max_change : float, optional
        Largest allowed change of any unknown in one step.

    Returns
    -------
    x : ndarray
    pressure : float
    converged : bool
    iterations : int
    """
    merit = np.linalg.norm(_kkt_residual(prob, x, pressure))
    for it in range(1, max_iter + 1):
        dx, dp = _newton_step(prob, x, pressure)
        size = np.max(np.abs(dx))
        alpha = min(1.0, max_change / size) if size > 0 else 1.0
        while alpha > 1e-4:
            x_new, p_new = x + alpha * dx, pressure + alpha * dp
            merit_new = np.linalg.norm(_kkt_residual(prob, x_new, p_new))
            if merit_new < merit or alpha * size < 1e3 * tol:
                break
            alpha *= 0.5
        x, pressure, merit = x_new, p_new, merit_new
        if alpha == 1.0 and size < tol:
            return x, pressure, True, it
    return x, pressure, False, max_iter


def is_local_minimum(prob, x, pressure):
    """Whether the Hessian is positive definite on the volume tangent space.

    Parameters
    ----------
    prob : ShellProblem
    x : ndarray
    pressure : float

    Returns
    -------
    bool
    """
    hess = lagrangian_hessian(prob, x, pressure)
    normal = volume_gradient(prob, x)
    normal /= np.linalg.norm(normal)
    proj = np.eye(x.size) - np.outer(normal, normal)
    reduced = proj @ hess @ proj
    reduced += np.trace(hess) / x.size * np.outer(normal, normal)
    try:
        np.linalg.cholesky(reduced)
    except np.linalg.LinAlgError:
        return False
    return True


def project_to_volume(prob, x, tol=1e-14):
    """Move ``x`` along the volume gradient onto the target volume.

    Parameters
    ----------
    prob : ShellProblem
    x : ndarray
    tol : float, optional

    Returns
    -------
    ndarray
    """
    direction = volume_gradient(prob, x)
    t = 0.0
    for _ in range(50):
        y = x + t * direction
        excess = volume(prob, y) - prob.target_volume
        if abs(excess) < tol:
            break
        t -= excess / np.dot(volume_gradient(prob, y), direction)
    return x + t * direction


# --------------------------------------------------------------------------
# observables on one mesh
# --------------------------------------------------------------------------

def edge_curvature(prob, x):
    """Meridional curvature ``kappa_s`` at the equator.

    ``kappa_s = (dpsi/ds0) / lambda_s`` is second-order accurate at the
    segment midpoints; the value at the equator node is the quadratic
    through the last three midpoints, evaluated at ``s0 = pi/2``.

    Parameters
    ----------
    prob : ShellProblem
    x : ndarray

    Returns
    -------
    float
    """
    g = geometry(prob, x)
    kappa = g["dpsi"] / (prob.h * g["lam"])
    s = prob.s0_mid[-3:] - HALF_PI
    coef = np.polyfit(s, kappa[-3:], 2)
    return float(coef[-1])


def observables(prob, x, pressure):
    """Shape characteristics of a solution on one mesh.

    Parameters
    ----------
    prob : ShellProblem
    x : ndarray
    pressure : float

    Returns
    -------
    dict
        ``height, contact_radius, edge_curvature, pressure, energy``.
    """
    g = geometry(prob, x)
    return dict(height=float(np.sum(g["dz"])),
                contact_radius=float(g["r"][-1]),
                edge_curvature=edge_curvature(prob, x),
                pressure=float(pressure),
                energy=float(free_energy(prob, x)))


# --------------------------------------------------------------------------
# continuation, refinement and extrapolation
# --------------------------------------------------------------------------

def interpolate_state(coarse, x, fine):
    """Transfer a solution to another mesh built with the same node map.

    Parameters
    ----------
    coarse, fine : ShellProblem
    x : ndarray
        Unknowns on ``coarse``.

    Returns
    -------
    ndarray
        Unknowns on ``fine``.
    """
    psi, lam = coarse.split(x)
    t_c = np.linspace(0.0, 1.0, coarse.n_segments + 1)
    t_f = np.linspace(0.0, 1.0, fine.n_segments + 1)
    mid_c, mid_f = 0.5 * (t_c[1:] + t_c[:-1]), 0.5 * (t_f[1:] + t_f[:-1])
    psi_f = CubicSpline(t_c, psi)(t_f)
    lam_f = CubicSpline(mid_c, lam)(mid_f)
    return np.concatenate([psi_f[1:-1], lam_f])


def solve_with_continuation(prob, n_steps):
    """Solve from the rest sphere, ramping ``sigma`` in ``n_steps`` steps.

    Parameters
    ----------
    prob : ShellProblem
    n_steps : int

    Returns
    -------
    x : ndarray
    pressure : float
    converged : bool
    """
    x, pressure = prob.rest_state(), 2.0 * prob.gamma
    converged = True
    for sigma in np.linspace(0.0, prob.sigma, n_steps + 1)[1:]:
        step = ShellProblem(sigma, prob.gamma, prob.bending, prob.poisson,
                            prob.nodes, prob.target_volume, prob.law, prob.psi)
        x, pressure, ok, _ = solve_kkt(step, x, pressure)
        converged &= ok
    return x, pressure, converged


def richardson(values, ratio=2.0, order=2.0):
    """Richardson extrapolation of a sequence on meshes refined by ``ratio``.

    Parameters
    ----------
    values : sequence of float
        Results on successively finer meshes (at least two).
    ratio : float, optional
        Refinement ratio between consecutive meshes.
    order : float, optional
        Assumed convergence order.

    Returns
    -------
    value : float
        Extrapolation from the two finest meshes.
    error : float
        Error estimate: the change of the extrapolated value when the
        coarsest mesh pair is used instead, or (two meshes only) the size of
        the extrapolation correction.
    observed_order : float
        ``log_ratio(|q1 - q2| / |q2 - q3|)`` from the last three values,
        ``nan`` with fewer.
    """
    q = np.asarray(values, dtype=float)
    factor = ratio ** order - 1.0
    extrap = q[1:] + (q[1:] - q[:-1]) / factor
    if q.size < 3:
        return extrap[-1], abs(extrap[-1] - q[-1]), np.nan
    d1, d2 = q[-2] - q[-3], q[-1] - q[-2]
    observed = np.log(abs(d1 / d2)) / np.log(ratio) if d2 != 0 else np.inf
    return extrap[-1], abs(extrap[-1] - extrap[-2]), observed


QUANTITIES = ("height", "contact_radius", "edge_curvature", "pressure", "energy")


def minimise_symmetric_shell(sigma, gamma, bending, poisson=0.5, n_nodes=801,
                             levels=3, layer_width=None, n_steps=None, law="hooke", psi=1.0):
    """Minimise the discretised free energy of a symmetric adsorbed shell.

    Parameters
    ----------
    sigma : float
        Liquid-liquid interface tension (units of ``Y_2D``).
    gamma : float
        Capsule-liquid surface tension, equal on both sides.
    bending : float
        Bending modulus ``E_B`` in units of ``Y_2D R0**2``; must be > 0.
    poisson : float, optional
        Poisson ratio.
    n_nodes : int, optional
        Nodes on the finest half-contour mesh; the ``levels - 1`` coarser
        meshes have half, quarter, ... as many segments.
    levels : int, optional
        Number of nested meshes (>= 2) used for extrapolation.
    layer_width : float, optional
        Mesh clustering scale; default :func:`default_layer_width`.
    n_steps : int, optional
        Continuation steps in ``sigma`` on the coarsest mesh; default grows
        with ``sigma / (gamma + 1)``.
    law, psi : str, float, optional
        Stretching law (``STRETCHING_LAWS``) and Mooney-Rivlin fraction.

    Returns
    -------
    dict
        The keys of ``QUANTITIES`` hold Richardson-extrapolated values
        (``energy`` and ``pressure`` refer to the whole capsule);
        ``error_estimate`` and ``observed_order`` map each quantity to its
        mesh error estimate and apparent convergence order; ``meshes`` lists
        the segment counts, ``per_mesh`` the raw values, ``converged`` is
        True when Newton converged on every mesh and every solution is a
        constrained local minimum; ``seconds`` is the wall time; ``states``
        holds ``(ShellProblem, x, pressure)`` of each mesh.
    """
    if bending <= 0:
        raise ValueError("only shells (bending > 0) are implemented")
    t_start = time.perf_counter()
    if layer_width is None:
        layer_width = default_layer_width(sigma, gamma, bending)
    if n_steps is None:
        n_steps = int(np.ceil(4 * abs(sigma) / (gamma + 1.0))) + 1
    unit = 2 ** (levels - 1)
    n_fine = max(unit, int(round((n_nodes - 1) / unit)) * unit)
    meshes = [n_fine // 2 ** k for k in range(levels - 1, -1, -1)]

    states, per_mesh, converged = [], {q: [] for q in QUANTITIES}, True
    for n in meshes:
        prob = ShellProblem(sigma, gamma, bending, poisson,
                            rest_mesh(n, layer_width), law=law, psi=psi)
        if not states:
            x, pressure, ok = solve_with_continuation(prob, n_steps)
        else:
            prev, x_prev, pressure = states[-1]
            x = interpolate_state(prev, x_prev, prob)
            x, pressure, ok, _ = solve_kkt(prob, x, pressure)
        converged &= ok and is_local_minimum(prob, x, pressure)
        states.append((prob, x, pressure))
        for key, val in observables(prob, x, pressure).items():
            per_mesh[key].append(val)

    result = dict(meshes=meshes, per_mesh=per_mesh, error_estimate={},
                  observed_order={}, converged=bool(converged),
                  layer_width=layer_width, states=states)
    for key in QUANTITIES:
        val, err, order = richardson(per_mesh[key])
        result[key] = val
        result["error_estimate"][key] = err
        result["observed_order"][key] = order
    result["seconds"] = time.perf_counter() - t_start
    return result


def _report(label, res):
    """Print one result table."""
    print(f"\n{label}: meshes {res['meshes']}, converged={res['converged']}, "
          f"{res['seconds']:.1f} s")
    for key in QUANTITIES:
        raw = ", ".join(f"{v:.10g}" for v in res["per_mesh"][key])
        print(f"  {key:15s} {res[key]:.10g} +- {res['error_estimate'][key]:.2g}"
              f"  (order {res['observed_order'][key]:.2f}; raw {raw})")


if __name__ == "__main__":  # pragma: no cover - manual report
    for args in [(0.5, 0.0, 1e-3), (1.0, 0.1, 1e-3)]:
        _report(f"sigma={args[0]}, gamma={args[1]}, E_B={args[2]}, nu=0.5",
                minimise_symmetric_shell(*args, poisson=0.5))
