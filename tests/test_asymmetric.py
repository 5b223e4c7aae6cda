"""Asymmetric interfaces (gamma_A != gamma_B): checks against exact results and limits."""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from capsule_elastometry.shape import _contact_line, theory
from capsule_elastometry.shape._asymmetric import AsymmetricShooting
from capsule_elastometry.shape._contact_line import solve_asymmetric_dimensionless
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape._shooting import SolverSettings, newton
from capsule_elastometry.shape.solver import solve_asymmetric, solve_shape, solve_sweep
from capsule_elastometry.cli.solve import main

TIGHT = SolverSettings(rtol=1e-12, atol=1e-14)
SHELL = dict(model="shell", young_modulus=1.0, bending_modulus=1e-3)
MEMBRANE = dict(model="membrane", young_modulus=1.0)


def observables(sol):
    values = [sol.height, sol.height_lower, sol.contact_radius, sol.pressure, sol.volume, sol.adsorption_energy]
    return np.array(values + [sol.edge_curvature if sol.edge_curvature is not None else sol.contact_angle])


@pytest.mark.parametrize("kwargs", [dict(SHELL, surface_tension=0.1), dict(MEMBRANE, surface_tension=0.1),
                                    dict(model="liquid", surface_tension=1.0)],
                         ids=["shell", "membrane", "liquid"])
def test_symmetric_limit_of_the_asymmetric_path(kwargs):
    # gamma_A = gamma_B through the two-branch code: both branches, l as an unknown
    # fixed by the transversality condition and the contact conditions must reproduce
    # the mirrored one-branch solution, with l = pi/2. Both run at rtol 1e-12 and are
    # converged to residuals of 1e-11, so they differ by integration and Newton errors
    # of ~1e-11 (observed 9e-12); 1e-9 leaves room for the conditioning.
    parameters = ShapeParameters(sigma=0.5, **kwargs)
    symmetric, asymmetric = solve_shape(parameters, TIGHT), solve_asymmetric(parameters, TIGHT)
    assert symmetric.success and asymmetric.success, asymmetric.message
    assert np.allclose(observables(asymmetric), observables(symmetric), rtol=0, atol=1e-9)
    if kwargs["model"] != "liquid":
        assert asymmetric.contact_arclength == pytest.approx(math.pi / 2, abs=1e-9)


def test_asymmetric_liquid_lens_matches_the_exact_two_caps():
    # two spherical caps closing the Neumann triangle (theory.asymmetric_liquid_lens,
    # derived independently of the shooting); integration error only (rtol 1e-12)
    sol = solve_shape(ShapeParameters(model="liquid", sigma=1.0, surface_tension=1.0, surface_tension_b=0.6), TIGHT)
    lens = theory.asymmetric_liquid_lens(1.0, 1.0, 0.6)
    assert sol.success, sol.message
    assert sol.height == pytest.approx(lens.height_upper, abs=1e-9)
    assert sol.height_lower == pytest.approx(lens.height_lower, abs=1e-9)
    assert sol.contact_radius == pytest.approx(lens.contact_radius, abs=1e-9)
    assert sol.contact_angle == pytest.approx(lens.angle_lower, abs=1e-9)
    assert sol.pressure == pytest.approx(lens.pressure, abs=1e-9)
    assert sol.volume == pytest.approx(4 * math.pi / 3, rel=1e-9)


def test_soft_membrane_tends_to_the_liquid_lens():
    # gamma/Y -> infinity: the membrane's tensions tend to gamma_A and gamma_B, and its
    # shape to the exact lens of two spherical caps (theory.asymmetric_liquid_lens,
    # independent of the shooting). The elastic correction is O(Y/gamma) (observed
    # 1.8e-4 in the heights at Y/gamma = 1e-3), so a tenfold softer membrane is ten
    # times closer, up to the O((Y/gamma)^2) remainder (the ratio observed 9.994).
    lens = theory.asymmetric_liquid_lens(1.0, 1.0, 0.6)
    exact = np.array([lens.height_upper, lens.height_lower, lens.contact_radius, lens.pressure])
    deviations = []
    for young in (1e-3, 1e-4):
        sol = solve_shape(ShapeParameters(model="membrane", sigma=1.0, surface_tension=1.0, surface_tension_b=0.6,
                                          young_modulus=young))
        assert sol.success, sol.message
        deviations.append(np.array([sol.height, sol.height_lower, sol.contact_radius, sol.pressure]) - exact)
    assert np.all(np.abs(deviations[0]) < 5e-4)
    assert np.allclose(deviations[0] / deviations[1], 10.0, rtol=1e-2)


@pytest.fixture(scope="module")
def shell_optimum():
    params = ShapeParameters(sigma=1.0, surface_tension=0.5, surface_tension_b=0.1, **SHELL).dimensionless()
    settings = SolverSettings()
    result = solve_asymmetric_dimensionless(params, settings, 9)
    assert result.success, result.message
    return params, settings, result


def free_energy_at(params, settings, result, arc):
    """G and the transversality residual solved with the contact line held at ``arc`` (l not an unknown)."""
    problem = result.problem.moved_to(arc, params, free_arc=False)
    outcome = newton(problem, result.outcome.x[:problem.n_unknowns])  # l is the solver's last unknown
    assert outcome.success, outcome.message
    ends = problem.evaluate(outcome.x, outcome.meshes)[1]
    return problem.free_energy(ends), problem.transversality_residual(ends)


def test_contact_line_minimises_the_free_energy(shell_optimum):
    # The solver places l where the transversality condition holds; that must be the
    # minimum of G(l), found here without it: G solved with l held at l and l +- h.
    # G'' ~ 10, so moving l by h = 1e-3 raises G by ~5e-6 (observed), far above the
    # ~1e-11 accuracy of G. The parabola through the three values has its vertex at l
    # to within its truncation error, (third derivative / G'') h^2 / 6 (observed 1.6e-7),
    # and the noise of G over G'' h, ~1e-9; 1e-6 bounds both.
    params, settings, result = shell_optimum
    arc = result.problem.arc_of(result.outcome.x)
    centre, _ = free_energy_at(params, settings, result, arc)
    h = 1e-3
    behind, ahead = (free_energy_at(params, settings, result, arc + delta)[0] for delta in (-h, h))
    assert behind - centre > 1e-8 and ahead - centre > 1e-8
    vertex = arc + 0.5 * h * (behind - ahead) / (ahead - 2 * centre + behind)
    assert vertex == pytest.approx(arc, abs=1e-6)


def test_transversality_residual_grows_away_from_the_optimum(shell_optimum):
    # The residual the solver drives to zero must tell the optimum apart: with l held
    # 1e-2 away it is ~G'' 1e-2 (observed 1.4e-2), against < 1e-9 (the Newton
    # tolerance, 1e-11 in units of the tension scale) at the solution.
    params, settings, result = shell_optimum
    assert abs(result.transversality_residual) < 1e-9
    _, away = free_energy_at(params, settings, result, result.problem.arc_of(result.outcome.x) + 1e-2)
    assert abs(away) > 1e-4


def test_swapping_the_liquids_mirrors_the_capsule():
    # gamma_A <-> gamma_B is the mirror z -> -z: l -> pi - l, same free energy
    a = solve_shape(ShapeParameters(sigma=1.0, surface_tension=0.4, surface_tension_b=0.1, **MEMBRANE))
    b = solve_shape(ShapeParameters(sigma=1.0, surface_tension=0.1, surface_tension_b=0.4, **MEMBRANE))
    assert a.success and b.success
    assert a.contact_arclength + b.contact_arclength == pytest.approx(math.pi, abs=1e-8)
    assert a.height == pytest.approx(b.height_lower, abs=1e-8)
    assert a.contact_radius == pytest.approx(b.contact_radius, abs=1e-8)
    assert a.adsorption_energy_from_lower == pytest.approx(b.adsorption_energy_from_upper, abs=1e-8)


def test_capsule_prefers_the_liquid_it_wets_better():
    # gamma_A > gamma_B: less area in liquid A, the contact line moves down (l < pi/2)
    sol = solve_shape(ShapeParameters(sigma=1.0, surface_tension=0.5, surface_tension_b=0.1, **MEMBRANE))
    assert sol.success and sol.contact_arclength < math.pi / 2 and sol.height > sol.height_lower
    assert sol.volume == pytest.approx(4 * math.pi / 3, rel=1e-9)
    assert sol.adsorption_energy == sol.adsorption_energy_from_upper  # the free capsule sits in B


@pytest.mark.parametrize("gamma_a, gamma_b, liquid", [(0.6, 0.1, "B (upper)"), (0.1, 0.6, "A (lower)")])
def test_non_adsorbing_capsule_is_rejected(gamma_a, gamma_b, liquid):
    sol = solve_shape(ShapeParameters(sigma=0.4, surface_tension=gamma_a, surface_tension_b=gamma_b, **MEMBRANE))
    assert not sol.success
    assert "does not adsorb" in sol.message and liquid in sol.message
    assert sol.contour is None and math.isnan(sol.height)


def test_cli_asymmetric_json_keys_and_rejection(tmp_path):
    runner = CliRunner()
    out = tmp_path / "a.json"
    result = runner.invoke(main, ["--model", "membrane", "--sigma", "1", "--gamma-a", "0.4", "--gamma-b", "0.1",
                                  "--young", "1", "--json", str(out), "-q"])
    assert result.exit_code == 0, result.output
    record = json.loads(out.read_text())
    assert record["converged"] and record["parameters"]["surface_tension_b"] == 0.1
    for key in ("contact_arclength", "transversality_residual", "height", "contact_radius", "adsorption_energy"):
        assert record[key] is not None
    assert abs(record["transversality_residual"]) < 1e-7
    rejected = runner.invoke(main, ["--model", "membrane", "--sigma", "0.2", "--gamma-a", "0.4", "--gamma-b", "0.1",
                                    "--young", "1"])
    assert rejected.exit_code == 1 and "does not adsorb" in rejected.output
    clash = runner.invoke(main, ["--model", "membrane", "--sigma", "1", "--gamma", "0.4", "--gamma-b", "0.1",
                                 "--young", "1"])
    assert clash.exit_code == 2 and "Traceback" not in clash.output


def test_sweep_of_an_asymmetric_capsule_solves_each_point_asymmetrically():
    base = ShapeParameters(sigma=0.0, surface_tension=0.4, surface_tension_b=0.1, **MEMBRANE)
    sweep = solve_sweep(base, [0.8, 1.0])
    single = solve_shape(ShapeParameters(sigma=1.0, surface_tension=0.4, surface_tension_b=0.1, **MEMBRANE))
    assert all(s.success for s in sweep)
    assert sweep[-1].contact_arclength == pytest.approx(single.contact_arclength, abs=1e-9)
    assert sweep[-1].contact_arclength < math.pi / 2


@pytest.mark.parametrize("gravity", [{}, dict(gravity=1.0, density_lower=0.1, density_upper=0.0, density_inside=0.14)],
                         ids=["weightless", "gravity"])
def test_continued_solve_is_the_solve_from_the_sphere(gravity, monkeypatch):
    # A fit's solves start from the last one: one shooting solve, no symmetric start and
    # no walk (made to fail here). The result must not depend on the start: both are
    # converged to residuals of 1e-11, so they agree to ~1e-11 (observed 1.1e-11 without
    # gravity, 2e-12 with it); 1e-10 allows for the conditioning. A start that cannot be
    # continued (another model) falls back to the walk.
    def parameters(young, model="shell"):
        return ShapeParameters(model=model, sigma=0.1, surface_tension=0.05, surface_tension_b=0.04,
                               young_modulus=young, bending_modulus=1e-2 if model == "shell" else 0.0, **gravity)
    cold, nearby, membrane = (solve_shape(parameters(1.0)), solve_shape(parameters(1.02)),
                              solve_shape(parameters(1.0, "membrane")))
    other = solve_shape(parameters(1.0), start=membrane)
    assert cold.success and other.success, other.message
    assert np.allclose(observables(other), observables(cold), rtol=0, atol=1e-10)
    monkeypatch.setattr(_contact_line, "solve_by_continuation", None)  # no walk from the sphere
    continued = solve_shape(parameters(1.0), start=nearby)
    assert continued.success, continued.message
    assert np.allclose(observables(continued), observables(cold), rtol=0, atol=1e-10)
    assert continued.contact_arclength == pytest.approx(cold.contact_arclength, abs=1e-10)


def test_the_jacobians_thinned_mesh_keeps_every_other_point_and_each_segments_ends():
    # the two-branch Jacobian replays on this mesh: a segment losing an end point would be integrated over
    # another interval
    from capsule_elastometry.shape._shooting import thinned_mesh

    points = np.array([0.0, 1.0, 2.0, 3.0, 10.0, 11.0, 20.0, 21.0, 22.0, 23.0, 24.0])
    thinned, offsets = thinned_mesh((points, np.array([0, 4, 6, 11])))
    assert thinned.tolist() == [0.0, 2.0, 3.0, 10.0, 11.0, 20.0, 22.0, 24.0]
    assert offsets.tolist() == [0, 3, 5, 8] and offsets.dtype == np.int64
