"""Sanity checks of the independent discrete-energy minimiser.

The minimiser lives in ``tests/independent/discrete_energy.py`` and shares no
code with ``capsule_elastometry``; these tests check it on its own (exact
limits, derivatives, optimality, mesh convergence) so that it can serve as a
reference for the shooting solver.
"""

import numpy as np
import pytest
from scipy.optimize import brentq, minimize

from independent import discrete_energy as de


def _lens_height(s):
    """Liquid-lens height for s = sigma / gamma (eqn:wetting-height)."""
    return ((1.0 - s / 2.0) / (1.0 + s / 4.0)) ** (1.0 / 3.0)


def _cap_theory_height(sigma, gamma, nu=0.5):
    """Elastic cap-theory height (eqn:cap-theory, eqn:spherical-strains)."""
    def mismatch(h):
        cos_t = 2.0 * (1.0 - h ** 3) / (2.0 + h ** 3)
        theta, radius = np.arccos(cos_t), h / (1.0 - cos_t)
        lam_s, lam_phi = 2.0 * theta * radius / np.pi, radius * np.sin(theta)
        tau_s = (lam_s - 1.0 + nu * (lam_phi - 1.0)) / ((1 - nu ** 2) * lam_phi)
        return 2.0 * (tau_s + gamma) * cos_t - sigma
    return brentq(mismatch, 0.05, 1.0 - 1e-9)


def _small_problem(sigma=0.5, gamma=0.1, bending=1e-2, n=24):
    layer = de.default_layer_width(sigma, gamma, bending)
    return de.ShellProblem(sigma, gamma, bending, 0.5, de.rest_mesh(n, layer))


def test_gradients_match_finite_differences():
    # Central differences with step 1e-6 have truncation error ~1e-12 and
    # rounding error ~1e-10 relative to the largest component; 1e-6 leaves
    # ample room while any wrong term (O(1) relative) fails.
    prob = _small_problem()
    rng = np.random.default_rng(1)
    x = prob.rest_state() + 0.05 * rng.standard_normal(prob.n_unknowns)
    eye, step = np.eye(x.size), 1e-6
    for func, grad in [(de.free_energy, de.energy_gradient),
                       (de.volume, de.volume_gradient)]:
        fd = np.array([(func(prob, x + step * e) - func(prob, x - step * e))
                       / (2 * step) for e in eye])
        exact = grad(prob, x)
        assert np.max(np.abs(fd - exact)) < 1e-6 * np.max(np.abs(exact))


def test_complex_step_hessian_matches_finite_differences():
    # Same finite-difference error budget as above, applied to the gradient.
    prob = _small_problem()
    rng = np.random.default_rng(2)
    x = prob.rest_state() + 0.05 * rng.standard_normal(prob.n_unknowns)
    hess = de.lagrangian_hessian(prob, x, 0.3, block=7)
    step = 1e-6
    fd = np.array([(de.lagrangian_gradient(prob, x + step * e, 0.3)
                    - de.lagrangian_gradient(prob, x - step * e, 0.3))
                   / (2 * step) for e in np.eye(x.size)])
    assert np.max(np.abs(hess - fd)) < 1e-6 * np.max(np.abs(hess))


def test_richardson_on_known_sequence():
    # q(N) = 1 + 3/N^2 + 5/N^4: extrapolation from N = 20, 40 removes the
    # N^-2 term exactly, leaving -20/40^4; tolerance 1e-12 is rounding.
    q = [1.0 + 3.0 / n ** 2 + 5.0 / n ** 4 for n in (10, 20, 40)]
    value, error, order = de.richardson(q)
    assert abs(value - (1.0 - 20.0 / 40 ** 4)) < 1e-12
    assert abs(value - 1.0) < error
    assert abs(order - 2.0) < 0.05


def test_unloaded_capsule_is_the_unit_sphere():
    # sigma = 0: the exact minimum is the rest sphere with isotropic tension
    # gamma, p0 = 2 gamma, G = 4 pi gamma.  Raw mesh errors at N=200 are
    # <= 1e-4 (curvature), the extrapolated ones ~1e-8; 1e-6 (1e-5 for the
    # curvature, a second derivative extrapolated to the boundary) would be
    # violated by any O(h) inconsistency or by the wrong branch.
    gamma = 0.1
    res = de.minimise_symmetric_shell(0.0, gamma, 1e-3, n_nodes=201)
    assert res["converged"]
    assert abs(res["height"] - 1.0) < 1e-6
    assert abs(res["contact_radius"] - 1.0) < 1e-6
    assert abs(res["edge_curvature"] - 1.0) < 1e-5
    assert abs(res["pressure"] - 2.0 * gamma) < 1e-6
    assert abs(res["energy"] - 4.0 * np.pi * gamma) < 1e-6


def test_droplet_limit_approaches_liquid_lens():
    # gamma = 10 >> Y = 1, E_B = 1e-3, sigma = 1 (s = 0.1): h_lens = 0.97499.
    # Expected corrections: (i) stretching, from cap theory
    # |h_cap - h_lens| ~ 2e-5 (order (Y/gamma) (1 - h_lens) or smaller);
    # (ii) rounding of the kink by bending over xi = sqrt(E_B/gamma) = 0.01
    # with kink half-angle alpha = s/2 = 0.05 raises the rim by about
    # alpha * xi = 5e-4 (measured 5.04e-4; it scales as gamma^-3/2, checked
    # by hand at gamma = 30, 100).  Tolerance 1e-3 = twice the expected
    # correction; the sphere (h = 1) would miss by 2.5e-2.
    sigma, gamma, bending = 1.0, 10.0, 1e-3
    res = de.minimise_symmetric_shell(sigma, gamma, bending, n_nodes=201)
    assert res["converged"]
    h_lens = _lens_height(sigma / gamma)
    expected = (sigma / (2 * gamma)) * np.sqrt(bending / gamma) \
        + abs(_cap_theory_height(sigma, gamma) - h_lens)
    assert abs(res["height"] - h_lens) < 2.0 * expected
    assert res["error_estimate"]["height"] < 0.1 * expected


def test_minimum_beats_perturbed_shapes_at_same_volume():
    # Smooth and rim-localised perturbations, projected back onto V = 4pi/3,
    # must raise G for both signs (a saddle or a non-stationary point fails
    # for one sign), and quadratically: doubling eps multiplies dG by 4
    # (tolerance 3.3..4.7 allows the O(eps^3) term at eps = 1e-4).
    res = de.minimise_symmetric_shell(0.5, 0.1, 1e-3, n_nodes=101, levels=2)
    prob, x, _ = res["states"][-1]
    n = prob.n_segments
    t_nodes = np.linspace(0.0, 1.0, n + 1)[1:-1]
    t_mid = (np.arange(n) + 0.5) / n
    rng = np.random.default_rng(3)
    directions = []
    for _ in range(6):
        k = rng.integers(1, 8, size=3)
        d_psi = sum(rng.normal() * np.sin(np.pi * kk * t_nodes) for kk in k)
        d_lam = sum(rng.normal() * np.cos(np.pi * kk * t_mid) for kk in k)
        directions.append(np.concatenate([d_psi, d_lam]))
    rim = np.zeros(x.size)
    rim[n - 6:n - 1] = [0.2, 0.5, 1.0, 0.5, 0.2]  # angles next to the rim
    directions.append(rim)
    g0 = de.free_energy(prob, x)
    for d in directions:
        d /= np.max(np.abs(d))
        for sign in (1.0, -1.0):
            rise = [de.free_energy(prob, de.project_to_volume(
                prob, x + sign * eps * d)) - g0 for eps in (1e-4, 2e-4)]
            assert rise[0] > 0 and rise[1] > 0
            assert 3.3 < rise[1] / rise[0] < 4.7


def test_newton_minimum_agrees_with_slsqp():
    # A generic optimiser (scipy SLSQP, no Hessian) on a coarse mesh must
    # find the same constrained minimum; SLSQP stops at ftol = 1e-14, which
    # leaves the unknowns uncertain to ~1e-6 (observed 5e-8).
    prob = _small_problem()
    x_newton, _, ok = de.solve_with_continuation(prob, 3)
    assert ok
    res = minimize(
        lambda x: de.free_energy(prob, x), prob.rest_state(),
        jac=lambda x: de.energy_gradient(prob, x), method="SLSQP",
        constraints=[dict(type="eq",
                          fun=lambda x: de.volume(prob, x) - de.VOLUME,
                          jac=lambda x: de.volume_gradient(prob, x)[None])],
        options=dict(ftol=1e-14, maxiter=2000))
    assert res.success
    assert np.max(np.abs(res.x - x_newton)) < 1e-5
    assert abs(res.fun - de.free_energy(prob, x_newton)) < 1e-10


def test_pressure_is_energy_derivative_with_respect_to_volume():
    # p0 must equal dG_min/dV0: solve at V0 (1 +- 1e-4) on the same mesh.
    # The central difference has relative error ~1e-8 (plus Newton
    # tolerance 1e-11 / 1e-4 in the quotient); tolerance 1e-6.
    prob = _small_problem(n=48)
    x, p, ok = de.solve_with_continuation(prob, 3)
    assert ok
    energies = []
    for factor in (1 + 1e-4, 1 - 1e-4):
        shifted = de.ShellProblem(prob.sigma, prob.gamma, prob.bending,
                                  prob.poisson, prob.nodes,
                                  target_volume=de.VOLUME * factor)
        xv, _, okv, _ = de.solve_kkt(shifted, x, p)
        assert okv
        energies.append(de.free_energy(shifted, xv))
    slope = (energies[0] - energies[1]) / (2e-4 * de.VOLUME)
    assert abs(slope - p) < 1e-6 * max(1.0, abs(p))


def test_quadratic_convergence_and_layer_independence():
    # The scheme is second order: the observed order from three nested
    # meshes (N = 50, 100, 200) must be 2 within 0.1 (measured 1.94-2.00);
    # for the rim curvature, extrapolated to the boundary, within 0.2
    # (measured 1.97; a first-order rim estimate gives ~1).  Two
    # different node clusterings converge to the same continuum values: they
    # must agree within 3x the sum of the two error estimates (a mesh- or
    # clustering-dependent bias would violate that).
    args = (1.0, 0.1, 1e-3)
    res_a = de.minimise_symmetric_shell(*args, n_nodes=201)
    res_b = de.minimise_symmetric_shell(*args, n_nodes=201, layer_width=0.01)
    assert res_a["converged"] and res_b["converged"]
    for key in ("height", "contact_radius", "energy", "pressure"):
        assert abs(res_a["observed_order"][key] - 2.0) < 0.1
    assert abs(res_a["observed_order"]["edge_curvature"] - 2.0) < 0.2
    for key in de.QUANTITIES:
        tol = 3.0 * (res_a["error_estimate"][key] + res_b["error_estimate"][key])
        assert abs(res_a[key] - res_b[key]) < tol


def test_membrane_is_rejected():
    # The membrane limit (free kink) is not implemented: fail loudly.
    with pytest.raises(ValueError):
        de.minimise_symmetric_shell(0.5, 0.1, 0.0)


@pytest.mark.slow
@pytest.mark.parametrize("args", [(0.5, 0.0, 1e-3), (1.0, 0.1, 1e-3)])
def test_error_estimates_are_honest(args):
    # The extrapolated value from a coarse set (N up to 200) must lie within
    # 3x its own error estimate of the fine-set value (N up to 800), whose
    # error is ~20x smaller.  A systematically optimistic estimate fails.
    coarse = de.minimise_symmetric_shell(*args, n_nodes=201)
    fine = de.minimise_symmetric_shell(*args, n_nodes=801)
    assert coarse["converged"] and fine["converged"]
    for key in de.QUANTITIES:
        err = coarse["error_estimate"][key] + fine["error_estimate"][key]
        assert abs(coarse[key] - fine[key]) < 3.0 * err + 1e-12
