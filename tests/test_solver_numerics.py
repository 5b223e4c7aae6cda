"""Numerical checks of the shooting solver: independent methods, tolerances,
determinism, the apex series start and the cost of a solve."""

import math

import numpy as np
import pytest

from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import SolverSettings, solve_shape
from independent.discrete_energy import minimise_symmetric_shell

SHELL = dict(model="shell", young_modulus=1.0, surface_tension=0.1, bending_modulus=1e-3)
MEMBRANE = dict(model="membrane", young_modulus=1.0, surface_tension=0.1)


def test_vendored_dop853_tableau_is_scipys_to_the_bit():
    # the compiled integrator's coefficients are written out in _dop853; an error in one digit
    # would lower the order without failing a tolerance-level test, so compare every double exactly
    from scipy.integrate._ivp import dop853_coefficients as reference

    from capsule_elastometry.shape import _dop853 as vendored

    stages = reference.N_STAGES
    assert vendored.N_STAGES == stages
    assert np.array_equal(vendored.A, reference.A[:stages, :stages])
    assert np.array_equal(vendored.C, reference.C[:stages])
    for name in ("B", "E3", "E5"):
        assert np.array_equal(getattr(vendored, name), getattr(reference, name)), name


def solve(sigma, settings=None, **kwargs):
    solution = solve_shape(ShapeParameters(sigma=sigma, **kwargs), settings)
    assert solution.success, solution.message
    return solution


def observables(sol):
    values = [sol.height, sol.contact_radius, sol.pressure, sol.adsorption_energy]
    return np.array(values + ([sol.edge_curvature] if sol.edge_curvature is not None else [sol.contact_angle]))


@pytest.mark.parametrize("kwargs", [MEMBRANE, dict(SHELL, bending_modulus=1e-2),
                                    dict(model="liquid", surface_tension=1.0)],
                         ids=["membrane", "shell", "liquid"])
def test_compiled_and_scipy_integrators_agree(kwargs):
    # Dormand-Prince 5(4) (numba) and scipy's DOP853 on the plain-Python right-hand
    # side share no integration code; both run at rtol 1e-12, so their answers
    # agree to the shooting's sensitivity times ~1e-12: 1e-8 leaves a wide margin.
    # The scipy solve starts from the compiled solution (its Python right-hand side
    # is ~100x slower, too slow for a continuation from the sphere in a test);
    # Newton must still re-converge on the scipy integration.
    sigma = 0.5 * kwargs["surface_tension"] if kwargs["model"] == "liquid" else 0.5
    compiled = solve(sigma, SolverSettings(rtol=1e-12, atol=1e-14), **kwargs)
    reference = solve_shape(ShapeParameters(sigma=sigma, **kwargs),
                            SolverSettings(rtol=1e-12, atol=1e-14, integrator="scipy"), start=compiled)
    assert reference.success, reference.message
    assert np.allclose(observables(compiled), observables(reference), rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("case", [dict(sigma=0.5, gamma=0.0), dict(sigma=1.0, gamma=0.1)], ids=str)
def test_agrees_with_direct_energy_minimisation(case):
    # A discretised energy functional (eq. Gvar) minimised by a separate Newton
    # code with Richardson extrapolation over three meshes; it shares no code with
    # the shooting solver. Its own error estimate (201 nodes) bounds the difference.
    discrete = minimise_symmetric_shell(case["sigma"], case["gamma"], 1e-3, n_nodes=201)
    assert discrete["converged"]
    sol = solve(case["sigma"], SolverSettings(rtol=1e-12, atol=1e-14), model="shell", young_modulus=1.0,
                surface_tension=case["gamma"], bending_modulus=1e-3)
    error = discrete["error_estimate"]
    checks = {"height": sol.height, "contact_radius": sol.contact_radius,
              "edge_curvature": sol.edge_curvature, "pressure": sol.pressure,
              "energy": sol.adsorption_energy + 4 * math.pi * case["gamma"]}
    for name, value in checks.items():
        assert abs(value - discrete[name]) < 3 * error[name] + 1e-9, (name, value, discrete[name], error[name])


@pytest.mark.parametrize("kwargs", [SHELL, MEMBRANE], ids=["shell", "membrane"])
def test_tighter_tolerances_change_observables_by_less_than_1e_7(kwargs):
    default = solve(0.7, **kwargs)
    tight = solve(0.7, SolverSettings(rtol=1e-13, atol=1e-15), **kwargs)
    assert np.max(np.abs(observables(default) - observables(tight))) < 1e-7


def test_identical_inputs_give_bit_identical_outputs():
    first, second = (solve(0.6, **SHELL) for _ in range(2))
    for name, values in first.contour.as_dict().items():
        assert np.array_equal(values, getattr(second.contour, name)), name
    assert first.height == second.height and first.edge_curvature == second.edge_curvature
    assert first.adsorption_energy == second.adsorption_energy


@pytest.mark.parametrize("kwargs", [SHELL, MEMBRANE], ids=["shell", "membrane"])
def test_apex_series_start_does_not_depend_on_offset(kwargs):
    # The first-order series leaves O(eps^2) terms out, and shooting absorbs most
    # of them into the apex values: observed changes <= 1e-11 for eps from 1e-3 to
    # 1e-7 at rtol 1e-12. The bound 1e-10 is ten times that.
    tight = dict(rtol=1e-12, atol=1e-14)
    reference = observables(solve(0.5, SolverSettings(apex_offset=1e-6, **tight), **kwargs))
    for eps in (1e-3, 1e-4, 1e-5, 1e-7):
        shifted = observables(solve(0.5, SolverSettings(apex_offset=eps, **tight), **kwargs))
        assert np.max(np.abs(shifted - reference)) < 1e-10, eps


@pytest.mark.parametrize("kwargs, max_iterations", [(SHELL, 15), (MEMBRANE, 15)], ids=["shell", "membrane"])
def test_converges_in_one_step_from_the_sphere(kwargs, max_iterations):
    # cost: the default example needs no intermediate continuation steps and at
    # most max_iterations quasi-Newton iterations (observed 11 and 12)
    sol = solve(0.5, **kwargs)
    assert sol.continuation_steps == 1
    assert sol.iterations <= max_iterations


def test_warm_start_converges_in_a_few_iterations():
    previous = solve(0.5, **SHELL)
    sol = solve_shape(ShapeParameters(sigma=0.52, **SHELL), start=previous)
    # reusing the previous Jacobian: observed 5-11 quasi-Newton iterations along
    # a sweep in steps of 0.02 (no fresh Jacobian needed)
    assert sol.success and sol.continuation_steps == 1 and sol.iterations <= 12
    fresh = solve(0.52, **SHELL)
    assert sol.height == pytest.approx(fresh.height, abs=1e-10)


def test_contractile_load_gives_a_dumbbell():
    # sigma < 0: the interface pulls the equator in; the capsule elongates (h > R0)
    for kwargs in (MEMBRANE, SHELL):
        sol = solve(-0.5, **kwargs)
        assert sol.height > 1.0 and sol.contact_radius < 1.0
        assert sol.adsorption_ratio > 0  # both energies positive: adsorbing costs energy


def test_non_convergence_is_reported_not_raised():
    # a liquid with sigma > 2 gamma wets completely: no lens exists
    sol = solve_shape(ShapeParameters(model="liquid", sigma=2.5, surface_tension=1.0))
    assert not sol.success
    assert "continuation stalled" in sol.message
    assert math.isnan(sol.height) and sol.contour is None


def test_replay_on_a_fixed_mesh_is_accurate_and_smooth_in_the_parameters():
    # The fitter replays every solve on one fixed (subdivided) mesh. The replayed contour
    # must match the adaptive one to the integration tolerance (rtol 1e-10: 1e-8 with
    # margin), and, unlike the adaptive contour, move smoothly with the parameters:
    # forward differences with steps 1e-5 and 1e-3 agree to 1e-3 relative (the
    # truncation error of the larger step), where the adaptive mesh's node jumps
    # made them differ by O(1) for this membrane (gamma/Y = 10).
    import math

    from capsule_elastometry.shape.solver import output_mesh, resolve_on_mesh

    base = solve_shape(ShapeParameters(model="membrane", sigma=5.0, surface_tension=10.0, young_modulus=1.0))
    mesh = output_mesh(base)
    replayed = resolve_on_mesh(base, mesh)
    s_fine = replayed.contour.s0
    assert np.allclose(np.interp(base.contour.s0, s_fine, replayed.contour.r), base.contour.r, atol=1e-6)
    assert abs(replayed.height - base.height) < 1e-8
    assert abs(replayed.contact_radius - base.contact_radius) < 1e-8

    def height_change(step):
        moved = solve_shape(ShapeParameters(model="membrane", sigma=5.0 * math.exp(step),
                                            surface_tension=10.0 * math.exp(step), young_modulus=1.0), start=base)
        on_mesh = resolve_on_mesh(moved, mesh)
        return (on_mesh.contour.z - replayed.contour.z) / step

    small, large = height_change(1e-5), height_change(1e-3)
    assert np.max(np.abs(small - large)) < 1e-3 * np.max(np.abs(large))


@pytest.mark.parametrize("sparse", [False, True])
def test_factored_inverse_with_broyden_updates_is_the_updated_dense_inverse(monkeypatch, sparse):
    """Also once its corrections reach half the unknowns and it turns into the dense matrix itself."""
    from capsule_elastometry.shape import _factored
    from capsule_elastometry.shape._shooting import _broyden_inverse_update

    if sparse:
        monkeypatch.setattr(_factored, "SPARSE_SIZE", 1)
    rng = np.random.default_rng(3)
    n = 30
    jacobian = rng.standard_normal((n, n)) * (rng.random((n, n)) < 0.2) + 4.0 * np.eye(n)
    factored, dense = _factored.factored_inverse(jacobian), np.linalg.inv(jacobian)
    vector = rng.standard_normal(n)
    for update in range(20):  # past 15 corrections (half the unknowns) the factored inverse turns dense
        dx, df = rng.standard_normal(n), rng.standard_normal(n)
        factored, dense = _broyden_inverse_update(factored, dx, df), _broyden_inverse_update(dense, dx, df)
        assert isinstance(factored, np.ndarray) == (update >= 14)
        assert factored.shape == (n, n)
        assert np.allclose(factored @ vector, dense @ vector, rtol=0, atol=1e-11 * np.max(np.abs(dense @ vector)))
        assert np.allclose(vector @ factored, vector @ dense, rtol=0, atol=1e-11 * np.max(np.abs(vector @ dense)))
    assert _factored.factored_inverse(np.zeros((n, n))) is None
