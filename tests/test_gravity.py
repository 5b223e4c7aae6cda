"""Gravity (issue 13): hydrostatic pressures, the meniscus and the force balance, against limits and closed forms.

Dimensionless cases (R0 = 1, Y_2D = 1, g = 1 unless scaled), so that a density is
a hydrostatic gradient in units of Y_2D / R0^2. Derivations: docs/gravity.md.
"""

import json
import math

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from scipy.integrate import quad
from scipy.interpolate import CubicSpline
from scipy.special import k0, k1

from capsule_elastometry.cli.solve import main
from capsule_elastometry.shape import _gravity
from capsule_elastometry.shape._asymmetric import AsymmetricShooting
from capsule_elastometry.shape._contact_line import solve_asymmetric_dimensionless
from capsule_elastometry.shape._meniscus import meniscus_ends, meniscus_profile
from capsule_elastometry.shape._shooting import SolverSettings, newton
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_shape
from independent.floating_sphere import float_sphere

SHELL = dict(model="shell", sigma=1.0, surface_tension=0.1, young_modulus=1.0, bending_modulus=1e-3)
MEMBRANE = dict(model="membrane", sigma=1.0, surface_tension=0.1, young_modulus=1.0)
#: a capsule heavier than both liquids (rho_C > rho_A > rho_B), under g = 1
HEAVY = dict(gravity=1.0, density_lower=0.1, density_upper=0.05, density_inside=0.15)
GRAVITY_KEYS = {"meniscus_depth", "meniscus_angle", "bond_number_capillary", "bond_number_elastic", "body_force",
                "gravitational_energy"}


def solved(**kwargs):
    solution = solve_shape(ShapeParameters(**kwargs))
    assert solution.success, solution.message
    return solution


@pytest.fixture(scope="module")
def heavy_shell():
    return solved(**SHELL, **HEAVY)


def contact_points(contour):
    """Indices of the contact line's two copies (end of the lower branch, start of the upper)."""
    lower = int(np.argmin(np.abs(np.diff(contour.s0))))
    return lower, lower + 1


def axial_force(contour, k):
    """q cos psi + tau_s sin psi: the vertical force per length the wall carries at point k."""
    return contour.q[k] * math.cos(contour.psi[k]) + contour.tau_s[k] * math.sin(contour.psi[k])


def radial_force(contour, k):
    return contour.q[k] * math.sin(contour.psi[k]) - contour.tau_s[k] * math.cos(contour.psi[k])


# ---- limits -------------------------------------------------------------------------------------

@pytest.mark.parametrize("gammas", [dict(surface_tension=0.1), dict(surface_tension=0.3, surface_tension_b=0.1)],
                         ids=["symmetric", "asymmetric"])
def test_equal_densities_reproduce_the_solution_without_gravity(gammas):
    # all three densities equal: no hydrostatic pressure difference anywhere, the
    # interface stays flat, and the shape must be the one without gravity (the issue
    # asks for 1e-10); every gravity output is zero and the warning says so
    base = dict(MEMBRANE, **gammas)
    weightless = solved(**base)
    flat = solved(**base, gravity=9.81, density_lower=1000.0, density_upper=1000.0, density_inside=1000.0)
    for name in ("height", "height_lower", "contact_radius", "pressure", "adsorption_energy", "contact_arclength"):
        assert getattr(flat, name) == pytest.approx(getattr(weightless, name), abs=1e-10), name
    assert np.allclose(flat.contour.z, weightless.contour.z, rtol=0, atol=1e-10)
    assert flat.meniscus_depth == flat.meniscus_angle == flat.body_force == flat.gravitational_energy == 0.0
    assert flat.bond_number_capillary == 0.0 and flat.bond_number_elastic == 0.0
    assert np.all(flat.meniscus.z == 0.0) and flat.meniscus.r[0] == flat.contact_radius
    assert any("gravity is negligible" in warning for warning in flat.warnings)


def test_small_bond_numbers_approach_the_solution_without_gravity_linearly():
    # Scaling g by t scales every hydrostatic gradient by t: to first order the shape
    # changes in proportion to t (an odd part a z and an even part (a_A - a_B) |z| / 2
    # of the pressure, both O(t)), so from t = 1e-4 to 1e-5 the changes must shrink
    # tenfold. The next order is O(t ln t) relative (the meniscus depth carries a
    # ln L_c ~ ln t): 2% covers it, and the solver's noise (~1e-9 against changes
    # of ~5e-6) is far below.
    weightless = solved(**MEMBRANE)
    changes = []
    for t in (1e-4, 1e-5):
        s = solved(**MEMBRANE, gravity=t, density_lower=1.0, density_upper=0.5, density_inside=1.5)
        changes.append(np.array([s.height + s.meniscus_depth - weightless.height,  # cap above the contact line
                                 s.height_lower - s.meniscus_depth - weightless.height_lower,
                                 s.contact_radius - weightless.contact_radius]))
    assert np.all(np.abs(changes[1]) > 1e-8)
    np.testing.assert_allclose(changes[0] / changes[1], 10.0, rtol=0.02)


def test_weak_gravity_meniscus_is_the_small_slope_solution_of_the_weightless_capsule():
    # At small t the capsule is the weightless one, its body force is the Archimedes
    # force of the half-immersed capsule, t g V ((rho_A + rho_B) / 2 - rho_C), and the
    # meniscus is the small-slope one that balances it: sin theta = -F / (2 pi r_c sigma),
    # h_m = L_c theta K0(r_c / L_c) / K1(r_c / L_c). Corrections are O(t ln(1/t))
    # relative (observed 0.4 t ln(1/t)); the bound is t ln(1/t).
    t = 1e-5
    weightless = solved(**MEMBRANE)
    s = solved(**MEMBRANE, gravity=t, density_lower=1.0, density_upper=0.5, density_inside=1.5)
    length = 1.0 / math.sqrt(s.bond_number_capillary)
    radius = weightless.contact_radius
    force = t * 4 * math.pi / 3 * ((1.0 + 0.5) / 2 - 1.5)
    angle = -force / (2 * math.pi * radius * MEMBRANE["sigma"])
    depth = length * angle * k0(radius / length) / k1(radius / length)
    bound = t * math.log(1 / t)
    assert s.meniscus_angle == pytest.approx(angle, rel=bound)
    assert s.meniscus_depth == pytest.approx(depth, rel=bound)
    assert s.body_force == pytest.approx(force, rel=bound)


# ---- the meniscus ------------------------------------------------------------------------------

@pytest.mark.parametrize("length", [0.1, 1.0, 100.0])
def test_meniscus_is_the_bessel_solution_at_small_slopes(length):
    # The exact meniscus against the small-slope closed form z = -A K0(r / L_c):
    # at theta = 1e-6 they differ by O(theta^2) (nonlinear terms) plus the
    # integration error (~4 rtol = 4e-10 relative): 1e-8 of the depth bounds both.
    # At larger slopes the difference must grow as theta^2 (factor 4 when the
    # slope doubles from 0.01 to 0.02, within 1%: the next term is O(theta^4)).
    radius, inverse = 1.0, length**-2

    def amplitude(slope):  # the small-slope depth whose meniscus leaves r_c at that slope
        return slope * length * k0(radius / length) / k1(radius / length)

    small = amplitude(1e-6)
    r, z = meniscus_profile(radius, small, inverse)
    closed = -small * k0(r / length) / k0(radius / length)
    assert np.max(np.abs(z - closed)) < 1e-8 * small
    assert math.tan(float(meniscus_ends(radius, small, inverse).angle)) == pytest.approx(1e-6, rel=1e-8)

    def deviation(slope):
        return float(meniscus_ends(radius, amplitude(slope), inverse).depth) / amplitude(slope) - 1.0

    assert deviation(0.02) / deviation(0.01) == pytest.approx(4.0, rel=0.01)


# ---- force balance and the body force -----------------------------------------------------------

def test_force_balance_holds_on_the_returned_contour(heavy_shell):
    # The solver imposes eq. theta as f_body + 2 pi r_c sigma sin(theta) = 0 with f_body
    # from its volumes; the wall's own tensions at the contact line (two copies of the
    # point in the contour) must balance the meniscus' pull sigma (cos theta, sin theta)
    # in both directions. That follows from the shape equations' first integral, so it
    # holds to the integration error: <= 1e-9 (of sigma = 1) as the issue asks.
    s, c = heavy_shell, heavy_shell.contour
    lower, upper = contact_points(c)
    theta, sigma = s.meniscus_angle, SHELL["sigma"]
    assert c.z[lower] == c.z[upper] == pytest.approx(-s.meniscus_depth, abs=1e-15)
    assert abs(axial_force(c, upper) - axial_force(c, lower) + sigma * math.sin(theta)) <= 1e-9
    assert abs(radial_force(c, upper) - radial_force(c, lower) - sigma * math.cos(theta)) <= 1e-9
    assert abs(s.body_force + 2 * math.pi * s.contact_radius * sigma * math.sin(theta)) <= 1e-9


def test_body_force_is_the_pressure_on_the_wall_and_not_the_papers_eq_fbody(heavy_shell):
    # The body force integrated here from the returned contour: the pressure across
    # the wall, Pi + (rho - rho_C) g z (rho = rho_A below the contact line, rho_B above),
    # over the projected area d(pi r^2), by quadrature of cubic splines through the
    # contour's points (its error, ~1e-8 of the force here, sets the 1e-6 bound).
    # The closed form it must equal is g (rho_A - rho_C) V + g (rho_A - rho_B)
    # (pi r_c^2 h_m - V+); the paper's eq. fbody has rho_A - 2 rho_C and is off by
    # g rho_C V (0.63 here, far beyond the bound).
    s, c = heavy_shell, heavy_shell.contour
    g, rho_a, rho_b, rho_c = HEAVY["gravity"], HEAVY["density_lower"], HEAVY["density_upper"], HEAVY["density_inside"]
    lower, upper = contact_points(c)
    parts = {}
    for name, rows, rho in (("lower", slice(0, lower + 1), rho_a), ("upper", slice(upper, None), rho_b)):
        s0 = c.s0[rows]
        r, z = CubicSpline(s0, c.r[rows]), CubicSpline(s0, c.z[rows])
        pressure = quad(lambda x: (s.pressure + (rho - rho_c) * g * z(x)) * 2 * math.pi * r(x) * r(x, 1),
                        s0[0], s0[-1], limit=400)[0]
        volume = quad(lambda x: math.pi * r(x) ** 2 * z(x, 1), s0[0], s0[-1], limit=400)[0]
        parts[name] = pressure, volume
    # the wall's outward normal points down on the lower branch (dr > 0 there) and up on the upper (dr < 0)
    from_contour = -(parts["lower"][0] + parts["upper"][0])
    assert s.body_force == pytest.approx(from_contour, rel=1e-6)
    volume, volume_upper = s.volume, parts["upper"][1]
    column = math.pi * s.contact_radius**2 * s.meniscus_depth - volume_upper
    derived = g * (rho_a - rho_c) * volume + g * (rho_a - rho_b) * column
    paper = g * (rho_a - 2 * rho_c) * volume + g * (rho_a - rho_b) * column
    assert s.body_force == pytest.approx(derived, rel=1e-6)
    assert abs(paper - s.body_force) == pytest.approx(g * rho_c * volume, rel=1e-6)


# ---- the contact line at the energy minimum -------------------------------------------------------

@pytest.fixture(scope="module")
def heavy_shell_optimum():
    params = ShapeParameters(**SHELL, **HEAVY).dimensionless()
    settings = SolverSettings()
    result = solve_asymmetric_dimensionless(params, settings, 9)
    assert result.success, result.message
    return params, settings, result


def energy_at(params, settings, result, arc):
    """G and the transversality residual solved with the contact line held at ``arc``."""
    problem = result.problem.moved_to(arc, params, free_arc=False)
    outcome = newton(problem, result.outcome.x[:problem.n_unknowns])
    assert outcome.success, outcome.message
    ends = problem.evaluate(outcome.x, outcome.meshes)[1]
    return problem.free_energy(ends), problem.transversality_residual(ends)


def test_contact_line_minimises_the_free_energy_with_gravity(heavy_shell_optimum):
    # Under gravity the solver places l where the transversality condition holds
    # ((tau_s - gamma) continuous, derived to be dG/dl = 0 under gravity too,
    # docs/gravity.md section 6). G, with the meniscus' area and the hydrostatic
    # energies, must be minimal there: solved with l held 1e-3 away on either side
    # it is higher, by ~G'' 1e-6 / 2 ~ 5e-6 (observed), far above the ~1e-11
    # accuracy of G, and the transversality residual is ~1e-2 there against
    # ~1e-12 at the solution.
    params, settings, result = heavy_shell_optimum
    arc = result.problem.arc_of(result.outcome.x)
    centre, residual = energy_at(params, settings, result, arc)
    assert abs(residual) < 1e-9 and abs(result.transversality_residual) < 1e-9
    for step in (-1e-3, 1e-3):
        shifted, shifted_residual = energy_at(params, settings, result, arc + step)
        assert shifted - centre > 1e-7
        assert abs(shifted_residual) > 1e-4


def test_energy_changes_with_gravity_as_its_hydrostatic_part(heavy_shell_optimum):
    # Envelope theorem: at an equilibrium (the shape, the meniscus and l stationary) dG/dg
    # is the partial derivative at fixed shape, the hydrostatic part of G over g
    # (the meniscus' area term does not depend on g). This ties the energy to the
    # equations the solver imposes. Central difference in g with a 1e-3 step:
    # truncation ~1e-6 relative; 1e-4 leaves room for the noise of G (~1e-11 / 2e-3).
    params, settings, result = heavy_shell_optimum
    problem, x = result.problem, result.outcome.x
    ends = problem.evaluate(x, result.outcome.meshes)[1]
    line = _gravity.contact_line(*(part[None] for part in ends))
    hydrostatic = float(_gravity.gravitational_energy(params, line)[0] - params.sigma * line.excess_area[0])
    energies = []
    for factor in (1 - 1e-3, 1 + 1e-3):
        scaled = params.replace(hydrostatic_lower=factor * params.hydrostatic_lower,
                                hydrostatic_upper=factor * params.hydrostatic_upper)
        again = solve_asymmetric_dimensionless(scaled, settings, 9)
        assert again.success, again.message
        energies.append(again.free_energy)
    assert (energies[1] - energies[0]) / 2e-3 == pytest.approx(hydrostatic, rel=1e-4)


# ---- the rigid limit: a floating sphere ---------------------------------------------------------

@pytest.fixture(scope="module", params=[1.1, 0.3], ids=["heavy", "light"])
def floating(request):
    """(densities, the independent rigid sphere) with sigma = 1, gamma_A = 0.6, gamma_B = 0.4, g = 1."""
    densities = (1.0, 0.2, request.param)
    return densities, float_sphere(1.0, 1.0, 0.6, 0.4, densities, 1.0)


def test_stiff_capsule_floats_like_a_rigid_sphere(floating):
    # A shell with sigma, gamma and rho g R0^2 all 1e-2 or 1e-3 of Y_2D (E_B = 1e-2 Y R0^2)
    # hardly deforms: it must float like a rigid sphere of radius R0 (tests/independent:
    # Young's law, the exact meniscus by collocation, the pressures integrated over the
    # sphere), with the vertical force on it set by where it is immersed. Its
    # deformation is O(sigma / Y): the differences d in contact radius, meniscus depth
    # and angle and top height are up to 1.3 sigma / Y (observed), so 2 sigma / Y bounds
    # them, and d / (sigma / Y) must be the same at both stiffnesses but for the
    # O(sigma / Y) rest (observed <= 0.0035; bound 0.01), so d -> 0 linearly.
    # (Far stiffer, at sigma / Y = 1e-4, the contact line's energy minimum is as flat
    # as the noise of G: its absolute tolerances are in units of Y R0^2.)
    densities, sphere = floating
    keys = ("contact_radius", "meniscus_depth", "meniscus_angle", "top")
    scaled = []
    for ratio in (1e-2, 1e-3):
        s = solved(model="shell", sigma=ratio, surface_tension=0.6 * ratio, surface_tension_b=0.4 * ratio,
                   young_modulus=1.0, bending_modulus=1e-2, gravity=ratio, density_lower=densities[0],
                   density_upper=densities[1], density_inside=densities[2])
        capsule = dict(contact_radius=s.contact_radius, meniscus_depth=s.meniscus_depth,
                       meniscus_angle=s.meniscus_angle, top=s.height)
        scaled.append(np.array([capsule[key] - sphere[key] for key in keys]) / ratio)
        assert np.all(np.abs(scaled[-1]) < 2), (ratio, scaled[-1])
        # the vertical force on the floating body: F = -2 pi r_c sigma sin(theta) of the sphere
        force = -2 * math.pi * sphere["contact_radius"] * math.sin(sphere["meniscus_angle"])
        assert s.body_force / ratio == pytest.approx(force, abs=4 * ratio)
    np.testing.assert_allclose(scaled[0], scaled[1], rtol=0, atol=0.01)


# ---- validity and no equilibrium ---------------------------------------------------------------------

def test_negligible_gravity_is_reported_and_strong_gravity_is_not(heavy_shell):
    weak = solved(**MEMBRANE, gravity=1e-6, density_lower=1.0, density_upper=0.5, density_inside=1.5)
    assert any("gravity is negligible" in warning for warning in weak.warnings)
    assert not any("gravity" in warning for warning in heavy_shell.warnings)


def test_no_finite_meniscus_between_equally_dense_liquids():
    # rho_A = rho_B: no hydrostatic restoring force on the interface, so a capsule
    # that is not neutrally buoyant cannot be held by any finite meniscus
    s = solve_shape(ShapeParameters(**MEMBRANE, gravity=1.0, density_lower=1.0, density_upper=1.0,
                                    density_inside=1.2))
    assert not s.success and "no equilibrium" in s.message and "equally dense" in s.message


def test_a_capsule_too_heavy_for_the_meniscus_sinks():
    # the weight contrast (rho_C - rho_A) g V ~ 42 sigma R0 exceeds the largest pull of the
    # meniscus, 2 pi r_c sigma ~ 11 sigma R0: no equilibrium, and the message says it sinks
    s = solve_shape(ShapeParameters(**MEMBRANE, gravity=1.0, density_lower=1.0, density_upper=0.5,
                                    density_inside=11.0))
    assert not s.success and "no equilibrium" in s.message and "sink" in s.message


@pytest.mark.parametrize("kwargs, words", [
    (dict(gravity=1.0, density_lower=0.5, density_upper=1.0, density_inside=1.0), "lighter"),
    (dict(density_lower=1.0), "only under gravity"),
    (dict(gravity=-1.0), "non-negative"),
    (dict(gravity=1.0, sigma=-0.5), "positive `sigma`"),
])
def test_bad_gravity_parameters_are_rejected(kwargs, words):
    values = dict(MEMBRANE, **kwargs)
    with pytest.raises(ValueError, match=words):
        ShapeParameters(**values)


# ---- command line ---------------------------------------------------------------------------------

MILLIMETRE = ["--model", "shell", "--sigma", "0.03", "--gamma", "0.005", "--young", "0.05", "--bending", "5e-11",
              "--radius", "1e-3"]
WATER_OIL = ["--gravity", "9.81", "--density-lower", "1000", "--density-upper", "800"]


def run(*args):
    return CliRunner().invoke(main, list(args))


def test_cli_gravity_json_hdf5_and_plot(tmp_path):
    json_path, hdf5_path, plot_path = tmp_path / "g.json", tmp_path / "g.h5", tmp_path / "g.png"
    result = run(*MILLIMETRE, *WATER_OIL, "--density-inside", "1100", "--json", str(json_path),
                 "--hdf5", str(hdf5_path), "--plot", str(plot_path))
    assert result.exit_code == 0, result.output
    record = json.loads(json_path.read_text())
    assert GRAVITY_KEYS <= set(record)
    units = record["units"]
    assert units["meniscus_depth"] == "m" and units["meniscus_angle"] == "rad" and units["body_force"] == "N"
    assert units["parameters"]["density_inside"] == "kg m^-3" and units["parameters"]["gravity"] == "m s^-2"
    assert record["parameters"]["density_inside"] == 1100.0
    # a 1 mm capsule heavier than water: it sits below the far-field interface and the meniscus descends to it
    assert record["meniscus_depth"] > 0 and record["meniscus_angle"] > 0 and record["body_force"] < 0
    radius, sigma = 1e-3, 0.03
    assert record["bond_number_capillary"] == pytest.approx(200 * 9.81 * radius**2 / sigma, rel=1e-12)
    # Delta rho = max(|rho_A - rho_C|, |rho_B - rho_C|) = 300 kg/m^3
    assert record["bond_number_elastic"] == pytest.approx(300 * 9.81 * radius**2 / 0.05, rel=1e-12)
    with h5py.File(hdf5_path, "r") as file:
        group = file["solution_000"]
        r, z = group["meniscus/r"], group["meniscus/z"]
        assert r.attrs["units"] == "m" and z.attrs["units"] == "m"
        assert r[0] == pytest.approx(record["contact_radius"], rel=1e-12)
        assert z[0] == pytest.approx(-record["meniscus_depth"], rel=1e-12)
        assert np.all(np.diff(r[()]) > 0) and abs(z[-1]) < 1e-6 * record["meniscus_depth"]
        assert group["contour/z"][()].min() < -record["meniscus_depth"]
    assert plot_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def darkest_rows(image, columns, top, rows=60):
    """Sub-pixel row of each column's darkest point in rows [top, top + rows): a parabola through the three."""
    band = image[top:top + rows, columns]
    best = np.clip(np.argmin(band, axis=0), 1, band.shape[0] - 2)
    k = np.arange(columns.size)
    low, mid, high = band[best - 1, k], band[best, k], band[best + 1, k]
    return top + best + 0.5 * (low - high) / (low - 2 * mid + high)


def test_cli_render_draws_the_meniscus(tmp_path):
    # Under gravity the rendered interface line is the meniscus: each column's darkest row outside the capsule
    # (noise-free, 16 bit) lies on the meniscus profile written to HDF5, scaled to the rendered R0 of 150 px.
    # The darkest point of the line's band sits off its centre by the step between the liquids' levels; that
    # offset is measured on the flat line of the same render without gravity and taken off. The rest is the
    # parabola's error on a 2 px band blurred by 1.5 px, ~0.05 px: 0.1 px. The meniscus is 7.6 px deep here.
    import cv2

    render = ["--render-noise", "0", "--render-bit-depth", "16"]
    flat_path, image_path, hdf5_path = tmp_path / "flat.png", tmp_path / "mm.png", tmp_path / "mm.h5"
    assert run(*MILLIMETRE, "--render", str(flat_path), *render).exit_code == 0
    result = run(*MILLIMETRE, *WATER_OIL, "--density-inside", "1100", "--render", str(image_path), "--hdf5",
                 str(hdf5_path), *render)
    assert result.exit_code == 0, result.output
    with h5py.File(hdf5_path, "r") as file:
        r, z = (file["solution_000/meniscus/" + name][()] / 1e-3 * 150.0 for name in ("r", "z"))
    axis_x, interface_y = (640 - 1) / 2 + 0.27, (400 - 1) / 2 + 0.41  # the renderer's default centre
    borders = np.concatenate([np.arange(5, 40), np.arange(600, 635)])
    flat = cv2.imread(str(flat_path), cv2.IMREAD_UNCHANGED).astype(float)
    offset = float(np.mean(darkest_rows(flat, borders, int(interface_y) - 30) - interface_y))
    image = cv2.imread(str(image_path), cv2.IMREAD_UNCHANGED).astype(float)
    columns = np.concatenate([np.arange(10, int(axis_x - r[0]) - 6), np.arange(int(axis_x + r[0]) + 7, 630)])
    found = darkest_rows(image, columns, int(interface_y) - 5)
    expected = interface_y - np.interp(np.abs(columns - axis_x), r, z) + offset
    assert np.max(np.abs(found - expected)) < 0.1
    assert -z[0] > 5.0 and abs(offset) < 0.5


def test_cli_without_gravity_has_no_gravity_outputs(tmp_path):
    path = tmp_path / "plain.json"
    assert run(*MILLIMETRE, "--json", str(path), "-q").exit_code == 0
    record = json.loads(path.read_text())
    assert not GRAVITY_KEYS & set(record) and "gravity" not in record["parameters"]
    assert "gravity" not in record["units"]["parameters"]


def test_cli_no_equilibrium_exits_1_and_says_why():
    result = run(*MILLIMETRE, "--gravity", "9.81", "--density-lower", "1000", "--density-upper", "1000",
                 "--density-inside", "1100", "-q")
    assert result.exit_code == 1 and "no equilibrium" in result.stderr and "equally dense" in result.stderr


@pytest.mark.parametrize("args, words", [
    (["--density-lower", "1000"], "--density-lower acts only under gravity"),
    (["--gravity", "9.81", "--density-lower", "1000", "--density-upper", "800"], "missing --density-inside"),
    ([*WATER_OIL[:2], "--density-lower", "800", "--density-upper", "1000", "--density-inside", "900"],
     "--density-lower 800.0 < --density-upper 1000.0"),
])
def test_cli_bad_gravity_options_are_one_line_errors(args, words, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run(*MILLIMETRE, *args)
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: ") and words in lines[0], result.stderr
