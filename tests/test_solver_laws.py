"""Capsule shapes under every stretching law: converged, energetically consistent, Hookean at small loads.

The shape equations take the tensions from a law and the energy from its w; the envelope theorem
dG/dsigma = -pi r(l)^2 ties the two together at the solution (G is stationary in the shape), so it
fails if a law's tensions are not the derivatives of its energy or if the solver mixes laws up.
"""

import math

import pytest

from capsule_elastometry.shape import ShapeParameters, solve_asymmetric, solve_shape
from capsule_elastometry.shape.solver import SolverSettings

TIGHT = SolverSettings(rtol=1e-12, atol=1e-14)
#: (law, nu, psi): each law where it is defined
LAW_CASES = [("hooke", 0.5, 1.0), ("neo-hookean", 0.5, 1.0), ("mooney-rivlin", 0.5, 0.3), ("skalak", 0.4, 1.0)]
MODELS = {"membrane": 0.0, "shell": 1e-3}


def parameters(model, sigma, law, poisson, psi, **extra):
    return ShapeParameters(model, sigma, surface_tension=extra.pop("gamma", 0.1), young_modulus=1.0,
                           bending_modulus=MODELS[model], poisson=poisson, law=law, mooney_rivlin_psi=psi, **extra)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("law, poisson, psi", LAW_CASES, ids=[case[0] for case in LAW_CASES])
def test_every_law_obeys_the_envelope_theorem(model, law, poisson, psi):
    # central differences in sigma with step 1e-4: error ~1e-8 relative, so 1e-6 is a wide margin
    mid = solve_shape(parameters(model, 0.5, law, poisson, psi), TIGHT)
    assert mid.success, mid.message
    lower, upper = (solve_shape(parameters(model, 0.5 + d, law, poisson, psi), TIGHT).adsorption_energy
                    for d in (-1e-4, 1e-4))
    assert (upper - lower) / 2e-4 == pytest.approx(-math.pi * mid.contact_radius**2, rel=1e-6)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("law, poisson, psi", LAW_CASES, ids=[case[0] for case in LAW_CASES])
def test_every_law_solves_asymmetric_capsules(model, law, poisson, psi):
    # the solver places the contact line where the transversality condition (dG/dl = 0) holds;
    # recomputed from the returned profiles it must hold there (~1e-12 observed); a residual of
    # 1e-7 would be l off by ~1e-8 (G'' ~ 10)
    solution = solve_asymmetric(parameters(model, 1.0, law, poisson, psi, gamma=0.3, surface_tension_b=0.1))
    assert solution.success, solution.message
    assert abs(solution.transversality_residual) < 1e-7
    assert solution.contact_arclength < math.pi / 2  # gamma_A > gamma_B pushes the capsule into liquid B


@pytest.mark.parametrize("model", MODELS)
def test_laws_agree_with_hooke_to_first_order_and_differ_at_large_strain(model):
    # the laws' tensions differ from Hooke's by O(e^2), so their shapes differ by O(e) relative to the
    # deformation 1 - h: ten times the load (strain 0.003 -> 0.027) gives ~ten times the difference
    # (band 5-20), always below the largest strain; at sigma = 0.5 Y (strains ~0.4) more than 10%
    def relative_differences(sigma):
        hooke = solve_shape(parameters(model, sigma, "hooke", 0.5, 1.0))
        strain = max(1.0 - hooke.lambda_s_range[0], hooke.lambda_phi_range[1] - 1.0, hooke.lambda_s_range[1] - 1.0)
        others = [solve_shape(parameters(model, sigma, law, poisson, psi)) for law, poisson, psi in LAW_CASES[1:3]]
        assert all(other.success for other in others)
        return [abs(other.height - hooke.height) / (1.0 - hooke.height) for other in others], strain

    (small, small_strain), (larger, _), (large, _) = (relative_differences(s) for s in (2e-3, 2e-2, 0.5))
    for a, b, c in zip(small, larger, large):
        assert a < small_strain and 5 < b / a < 20 and c > 0.1


def test_the_law_is_recorded_and_a_warm_start_never_crosses_laws():
    neo = parameters("shell", 0.5, "neo-hookean", 0.5, 1.0)
    hooke = solve_shape(parameters("shell", 0.5, "hooke", 0.5, 1.0))
    continued = solve_shape(neo, start=hooke)  # must not continue Hooke's solution as if it were neo-Hookean
    fresh = solve_shape(neo)
    assert continued.height == pytest.approx(fresh.height, abs=1e-9)
    assert abs(continued.height - hooke.height) > 1e-3
    assert fresh.parameters.as_dict()["law"] == "neo-hookean"


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("law, poisson, psi", LAW_CASES, ids=[case[0] for case in LAW_CASES])
@pytest.mark.parametrize("stretch", [1.05, 1.3])
def test_inflated_sphere_is_the_exact_equibiaxial_state(model, law, poisson, psi, stretch):
    # no interface (sigma = 0) and the volume set to stretch^3 V0: the exact solution is a sphere of
    # radius stretch R0, stretched equibiaxially, with Laplace's p R0 = 2 tau(stretch) / stretch and
    # tau from w (the law object, evaluated outside the solver); the bending strains
    # lambda kappa - 1 vanish, so a shell carries no moments. The solver must meet it to 1e-8
    # (its shooting tolerance is 1e-11, its integration error ~1e-10).
    params = parameters(model, 0.0, law, poisson, psi, volume_ratio=stretch**3)
    solution = solve_shape(params, TIGHT)
    assert solution.success, solution.message
    from capsule_elastometry.shape.laws import LAWS

    tau = LAWS[law].isotropic_tension(stretch, 0.1, poisson, psi)
    assert solution.pressure == pytest.approx(2 * tau / stretch, rel=1e-8)
    assert solution.height == pytest.approx(stretch, rel=1e-8)
    assert solution.contact_radius == pytest.approx(stretch, rel=1e-8)
    for stretches in (solution.lambda_s_range, solution.lambda_phi_range):
        assert stretches == pytest.approx((stretch, stretch), rel=1e-8)
    assert solution.energy.stretching == pytest.approx(
        4 * math.pi * LAWS[law].energy_density(stretch, stretch, poisson, psi), rel=1e-8)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("poisson", [0.0, 0.3])
def test_inflated_hookean_sphere_with_any_poisson_ratio(model, poisson):
    # closed form written here, not taken from the law object: Hooke's equibiaxial tension is
    # tau = Y_2D (lambda - 1) / ((1 - nu) lambda) + gamma, so p R0 = 2 tau / lambda; 1e-8 as above
    stretch, gamma = 1.2, 0.1
    solution = solve_shape(parameters(model, 0.0, "hooke", poisson, 1.0, volume_ratio=stretch**3, gamma=gamma),
                           TIGHT)
    assert solution.success, solution.message
    tau = (stretch - 1.0) / ((1.0 - poisson) * stretch) + gamma
    assert solution.pressure == pytest.approx(2 * tau / stretch, rel=1e-8)
    assert solution.height == pytest.approx(stretch, rel=1e-8)


@pytest.mark.parametrize("law, poisson, psi, sigma, gamma", [
    ("neo-hookean", 0.5, 1.0, 0.5, 0.0), ("neo-hookean", 0.5, 1.0, 0.3, 0.1),
    ("mooney-rivlin", 0.5, 0.3, 0.5, 0.0), ("mooney-rivlin", 0.5, 0.3, 1.0, 0.1),
    ("skalak", 0.4, 1.0, 0.5, 0.0), ("skalak", 0.4, 1.0, 1.0, 0.1), ("hooke", 0.3, 1.0, 0.5, 0.1)],
    ids=lambda value: str(value))
def test_every_law_matches_an_independent_energy_minimisation(law, poisson, psi, sigma, gamma):
    # tests/independent minimises a discretised energy with its own w, written from the laws'
    # definitions (shares no code with the solver); Richardson extrapolation over three meshes
    # (201 nodes the finest) leaves it a few 1e-7 off the continuum, within its error estimate: the
    # solver must agree to 1e-6 (in units of R0 and Y_2D; relative for the edge curvature, ~30 / R0)
    # and within three of those estimates
    from independent.discrete_energy import minimise_symmetric_shell

    discrete = minimise_symmetric_shell(sigma, gamma, 1e-3, poisson=poisson, n_nodes=201, law=law, psi=psi)
    assert discrete["converged"]
    solution = solve_shape(ShapeParameters("shell", sigma, surface_tension=gamma, young_modulus=1.0,
                                           bending_modulus=1e-3, poisson=poisson, law=law, mooney_rivlin_psi=psi),
                           TIGHT)
    assert solution.success, solution.message
    checks = {"height": solution.height, "contact_radius": solution.contact_radius,
              "edge_curvature": solution.edge_curvature, "pressure": solution.pressure,
              "energy": solution.adsorption_energy + 4 * math.pi * gamma}
    for name, value in checks.items():
        difference = abs(value - discrete[name])
        assert difference < 1e-6 * max(1.0, abs(value)), (name, value, discrete[name])
        assert difference < 3 * discrete["error_estimate"][name] + 1e-9, (name, difference, discrete["error_estimate"])


def test_the_law_and_its_parameters_are_recorded_in_json_and_hdf5(tmp_path):
    import json

    from click.testing import CliRunner

    from capsule_elastometry.cli.solve import main
    from capsule_elastometry.shape_output.hdf5 import read_solutions_hdf5

    json_path, hdf5_path = tmp_path / "out.json", tmp_path / "out.h5"
    result = CliRunner().invoke(main, ["--model", "shell", "--sigma", "0.5", "--gamma", "0.1", "--young", "1",
                                       "--bending", "1e-3", "--law", "mooney-rivlin", "--mooney-rivlin-psi", "0.3",
                                       "--json", str(json_path), "--hdf5", str(hdf5_path), "-q"])
    assert result.exit_code == 0, result.output
    record = json.loads(json_path.read_text())["parameters"]
    stored = read_solutions_hdf5(hdf5_path)[0]["parameters"]
    for parameters in (record, stored):
        assert parameters["law"] == "mooney-rivlin" and parameters["mooney_rivlin_psi"] == 0.3


@pytest.mark.parametrize("arguments, message", [
    (["--model", "shell", "--law", "neo-hookean", "--poisson", "0.4"], "admits only --poisson = 0.5"),
    (["--model", "shell", "--law", "skalak", "--poisson", "-0.1"], "needs --poisson in (0, 1)"),
    (["--model", "shell", "--law", "mooney-rivlin", "--mooney-rivlin-psi", "-1"], "--mooney-rivlin-psi must lie"),
    (["--model", "liquid", "--law", "skalak"], "has no stretching law"),
])
def test_a_law_the_parameters_do_not_admit_is_a_one_line_error(arguments, message):
    from click.testing import CliRunner

    from capsule_elastometry.cli.solve import main

    young = [] if "liquid" in arguments else ["--young", "1", "--bending", "1e-3"]
    result = CliRunner().invoke(main, [*arguments, "--sigma", "0.5", "--gamma", "0.1", *young])
    assert result.exit_code == 2 and len(result.stderr.strip().splitlines()) == 1
    assert message in result.stderr, result.stderr
