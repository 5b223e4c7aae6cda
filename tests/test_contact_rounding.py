"""A shell's contact points with the contact curves rounded as the fitted shape is (issue 10, part 2's contact radius
at small R0).

The extractor's contact curves draw a kink at the line (`edges._curve_u`), a membrane's corner. A shell's outline is
smooth there on the scale of its bending length ~ sqrt(E_B / gamma) R0: 4 px for the shell below at R0 = 40 px,
which the blur hides. Told the rounding, the contact fits draw the corner as a hyperbola of that apex radius;
`capsule-fit` takes it from a first fit (`fitting.contact_rounding`). The truths are the solver's (its outline,
its contact radius) and the microscope model's images (tests/independent), not the extractor's.
"""

import math

import numpy as np
import pytest

from independent import edge_cases
from independent.microscope import microscope_image

from capsule_elastometry.contour import edges
from capsule_elastometry.contour.extract import extract_contour
from capsule_elastometry.contour.result import ContourResult
from capsule_elastometry.fitting import contact_rounding
from capsule_elastometry.fitting.pipeline import FitTask, run_task
from capsule_elastometry.fitting.report import format_fit
from capsule_elastometry.shape import ShapeParameters, solve_shape

REST_RADIUS_PX = 40.0
SHELL = ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0, bending_modulus=1e-3)
#: the issue's target for the contact radius
RELATIVE = 1e-3


@pytest.fixture(scope="module")
def shell():
    return solve_shape(SHELL)


def _curve(p, z, rounding):
    """The contact curve written out independently of `edges._curve_u`: the kinked cubics' mean slope, plus half
    their slopes' jump times the hyperbola sqrt(t^2 + rho^2) - rho, plus each branch's t^2 and t^3 terms."""
    t = np.asarray(z, float) / edges.CONTACT_REACH
    rho = rounding / edges.CONTACT_REACH
    upper = p[2] * t**2 + p[3] * t**3
    lower = p[5] * t**2 + p[6] * t**3
    return (p[0] + 0.5 * (p[1] + p[4]) * t + 0.5 * (p[1] - p[4]) * (np.sqrt(t**2 + rho**2) - rho)
            + np.where(t >= 0, upper, lower))


P = np.array([50.0, 3.0, -1.0, 0.3, -6.0, 0.8, -0.2])


def test_the_unrounded_curve_is_the_kinked_cubics():
    """At rounding 0 each branch is its own cubic, exactly (the contact fits before the rounding)."""
    z = np.linspace(-12, 12, 97)
    t = z / edges.CONTACT_REACH
    kinked = np.where(t >= 0, P[0] + P[1] * t + P[2] * t**2 + P[3] * t**3, P[0] + P[4] * t + P[5] * t**2 + P[6] * t**3)
    np.testing.assert_allclose(edges._curve_u(P, z), kinked, rtol=0, atol=1e-12)
    np.testing.assert_allclose(edges._curve_u(P, z, 3.0), _curve(P, z, 3.0), rtol=0, atol=1e-12)


def test_the_rounded_curve_passes_its_contact_point_smoothly_and_meets_the_kink_far_from_it():
    """u(0) is the contact point; the slope is continuous at 0 (the kink's is not); far from the line the rounded
    curve is the kinked one moved by half the slopes' jump times the rounding (sqrt(t^2 + rho^2) -> |t| - rho)."""
    rounding = 3.0
    fit = edges.ContactFit(1, P[0], tuple(P[1:4]), tuple(P[4:7]), 0.0, True, rounding)
    assert fit.u_at(0.0) == pytest.approx(P[0], abs=1e-12)
    assert fit.slope_at(1e-9) == pytest.approx(fit.slope_at(-1e-9), abs=1e-6)
    kinked = edges.ContactFit(1, P[0], tuple(P[1:4]), tuple(P[4:7]), 0.0, True)
    assert kinked.slope_at(1e-9) - kinked.slope_at(-1e-9) == pytest.approx((P[1] - P[4]) / edges.CONTACT_REACH)
    # the lines alone (no t^2, t^3 terms), 10^6 px out: sqrt(t^2 + rho^2) - |t| is then rho^2 / 2|t| ~ 4e-7
    lines = np.array([P[0], P[1], 0.0, 0.0, P[4], 0.0, 0.0])
    far = np.array([-1e6, 1e6])
    shift = 0.5 * (P[1] - P[4]) * rounding / edges.CONTACT_REACH
    np.testing.assert_allclose(edges._curve_u(lines, far, rounding) - edges._curve_u(lines, far), -shift, rtol=0,
                               atol=1e-5)
    # the slope against a central difference of u
    z = np.linspace(-11, 11, 23) + 0.013
    np.testing.assert_allclose(fit.slope_at(z), (fit.u_at(z + 1e-6) - fit.u_at(z - 1e-6)) / 2e-6, atol=1e-6)


def test_the_curve_basis_is_the_derivative_of_the_curve():
    """`_curve_basis` (the contact fits' linearised distances) against central differences of `_curve_u`."""
    z = np.linspace(-14, 14, 57)
    for rounding in (0.0, 2.5):
        basis = edges._curve_basis(z, rounding)
        for k in range(7):
            step = np.zeros(7)
            step[k] = 1e-6
            numeric = (edges._curve_u(P + step, z, rounding) - edges._curve_u(P - step, z, rounding)) / 2e-6
            np.testing.assert_allclose(basis[:, k], numeric, atol=1e-7)


@pytest.mark.parametrize("rounding", [0.0, 1.5, 4.0])
def test_outline_rounding_recovers_the_rounding_of_a_member_of_the_family(rounding):
    """A curve of the family itself, sampled every 0.25 px: its rounding comes back, within 1e-4 px (at 0 the
    rounding's square is the parameter, whose gradient vanishes there: it stops at ~1e-5 px). Roundings near the
    12 px reach trade against the cubics (9 px is fitted by a kink to 0.0006 px RMS, the contact points 0.0005 px
    apart): the contact fits' contact point, not the rounding, is what they must get right."""
    z = np.arange(-20.0, 20.0, 0.25) + 0.1
    found = edges.outline_rounding(_curve(P, z, rounding), z)
    assert found.rounding == pytest.approx(rounding, abs=1e-4)
    # the kink nearest to the curve has its corner between the curve's contact point and its lines' meeting point
    # (half the slopes' jump times the rounding further out: here in, as the jump is positive)
    lines_meet = 0.5 * (P[1] - P[4]) * rounding / edges.CONTACT_REACH
    if rounding == 0:
        assert found.offset == pytest.approx(0.0, abs=1e-4)
    else:
        assert 0 < found.offset < lines_meet


def test_outline_rounding_needs_points_on_both_sides_of_the_line():
    with pytest.raises(ValueError, match="too few"):
        edges.outline_rounding(np.arange(10.0), np.arange(10.0) + 1.0)


def test_a_shells_rounding_follows_its_bending_length_and_vanishes_with_it():
    """shell -> membrane as E_B -> 0: the fitted shape's rounding scales with the bending length
    l_B = sqrt(E_B / gamma) R0 while l_B is well inside the contact fits' 12 px reach (between 0.5 and 2 l_B: the
    tension at the rim is gamma and the elastic tension together, so l_B sets the scale, not the prefactor), and so
    goes to 0 with E_B; a membrane has a kink (no rounding)."""
    for gamma in (0.1, 0.4):
        roundings = []
        for bending in (2.5e-4, 5e-4, 1e-3):
            solution = solve_shape(ShapeParameters("shell", 0.5, surface_tension=gamma, young_modulus=1.0,
                                                   bending_modulus=bending))
            rounding = contact_rounding.shape_rounding(solution, REST_RADIUS_PX).rounding
            bending_length = math.sqrt(bending / gamma) * REST_RADIUS_PX
            assert 0.5 * bending_length < rounding < 2.0 * bending_length, (gamma, bending, rounding)
            roundings.append(rounding)
        assert np.all(np.diff(roundings) > 0)
        # the exponent of l_B: 1/2 of E_B's, here 0.47-0.72
        exponent = math.log(roundings[-1] / roundings[0]) / math.log(4.0)
        assert 0.3 < exponent < 0.9, exponent


def _shell_image(solution, edge, psf, seed, camera=None):
    """The microscope model's image of ``solution`` at R0 = 40 px (a margin of 0.4 R0 + 30 px), by default noise-free
    (16 bit)."""
    c = solution.contour
    margin = 0.4 * REST_RADIUS_PX + 30
    size = (int(2 * c.r.max() * REST_RADIUS_PX + 2 * margin), int(np.ptp(c.z) * REST_RADIUS_PX + 2 * margin))
    return microscope_image(c.r, c.z, outline_psi=c.psi, rest_radius_px=REST_RADIUS_PX, size=size,
                            edge=edge_cases.EDGES[edge], psf=edge_cases.PSFS[psf], camera=camera or dict(bits=16),
                            seed=seed)[0]


#: the edges whose contact radius the rounding brings within the target at R0 = 40 px (rims and Gaussian bands have
#: errors of their own there, -0.08..-0.47 % with the rounding: docs/fit_statistics.md section 11), over the PSFs
ROUNDED_CASES = [("dark", "gauss1.5"), ("dark", "disk3"), ("dark", "airy2.5"), ("band6", "disk3"),
                 ("halo", "gauss1.5")]


@pytest.mark.parametrize("edge,psf", ROUNDED_CASES)
def test_told_the_shells_rounding_the_contact_radius_is_within_the_target(shell, edge, psf):
    """Noise-free images (16 bit) of the shell at R0 = 40 px: with the kink the contact radius is 0.47-0.75 % out
    (asserted > 0.3 %, so the case tests the rounding); with the shape's rounding within the issue's 0.1 %."""
    image = _shell_image(shell, edge, psf, seed=5)
    truth = shell.contact_radius * REST_RADIUS_PX
    kinked = extract_contour(image)
    rounding = contact_rounding.shape_rounding(shell, REST_RADIUS_PX).rounding
    rounded = extract_contour(image, contact_rounding=rounding)
    assert kinked.success and rounded.success, (kinked.message, rounded.message)
    assert kinked.profile.contact_radius / truth - 1 > 3e-3
    assert abs(rounded.profile.contact_radius / truth - 1) <= RELATIVE
    assert rounded.contact_rounding == rounding and kinked.contact_rounding == 0.0
    assert rounded.record()["contact_rounding"] == pytest.approx(rounding)


def test_capsule_fit_refits_a_shell_with_its_rounding_and_its_bending_modulus_comes_out_right(shell, tmp_path):
    """The whole pipeline on a noisy 8-bit image of the shell at R0 = 40 px: the record's rounding is the true
    shape's within 10 % (it comes from the first fit's E_B, which the kink puts 6-8 % low: the rounding goes as its
    square root), and E_B / (Y R0^2) within 2 total standard errors of the truth (with the kink alone it was
    2.4 total SE low on this image: measured with this code); the terminal says the contact points were
    extracted again and with what rounding."""
    import cv2

    noisy = _shell_image(shell, "dark", "gauss1.5", seed=3, camera={"bits": 8, "read_noise": 2.0})
    path = tmp_path / "shell40.png"
    cv2.imwrite(str(path), np.asarray(noisy).astype(np.uint8))
    result = run_task(FitTask(str(path), sigma=0.5, gamma=0.1, model="shell"))
    assert result.status == "ok", result.message
    record = result.record
    truth = contact_rounding.shape_rounding(shell, REST_RADIUS_PX).rounding
    assert record["fit"]["contact_rounding_px"] == pytest.approx(truth, rel=0.1)
    bending = record["reduced_bending"]
    assert abs(bending["value"] - 1e-3) <= 2 * bending["total_stderr"]
    assert result.contour.contact_rounding == record["fit"]["contact_rounding_px"]
    rounding = record["fit"]["contact_rounding_px"]
    assert f"their corner rounded as the fitted shell's (apex radius {rounding:.3g} px)" in format_fit(record)
    # kinked (a contour file's fit, say): no such line
    record["fit"]["contact_rounding_px"] = 0.0
    assert "rounded as the fitted shell's" not in format_fit(record)


class _Fit:
    """A stand-in for a converged single-image ShapeFit of the shell (what `fitted_rounding` reads)."""

    def __init__(self, solution, success=True, model="shell", message="converged", rest_radius=REST_RADIUS_PX):
        self.solutions, self.success, self.model, self.message = (solution,), success, model, message
        self.rest_radius = rest_radius

    def value(self, name):
        assert name == "rest_radius"
        return self.rest_radius


def _contour(message="contour extracted", success=True, contact_fits=2):
    return ContourResult(success, message, ("first",), "image", extra={"contact_fits": contact_fits})


def test_a_rounded_refit_that_converges_replaces_the_first(shell):
    contour, fit = _contour(), _Fit(shell)
    rounded, refit = _contour("rounded"), _Fit(shell, message="refitted")
    asked = []
    got = contact_rounding.refit_rounded(contour, fit, lambda rounding: asked.append(rounding) or rounded,
                                         lambda c: refit if c is rounded else pytest.fail("refitted another contour"))
    assert got == (rounded, refit)
    assert asked == [pytest.approx(contact_rounding.shape_rounding(shell, REST_RADIUS_PX).rounding)]


def test_a_shell_whose_corner_a_kink_draws_as_well_is_not_reextracted(shell):
    """At R0 = 150 px the shell's kinked and rounded curves put its contact point 0.008 px apart (below
    `SMALLEST_OFFSET`; at 40 px 0.23 px, the kinked extraction's +0.26 px): no second extraction."""
    large = _Fit(shell, rest_radius=150.0)
    corner = contact_rounding.shape_rounding(shell, 150.0)
    assert abs(corner.offset) < contact_rounding.SMALLEST_OFFSET
    assert contact_rounding.fitted_rounding(large) == 0.0
    contour = _contour()
    assert contact_rounding.refit_rounded(contour, large, pytest.fail, pytest.fail) == (contour, large)
    small = contact_rounding.shape_rounding(shell, REST_RADIUS_PX)
    assert 0.15 < -small.offset < 0.35
    assert contact_rounding.fitted_rounding(_Fit(shell)) == small.rounding


def test_a_membranes_fit_is_not_refitted(shell):
    contour, fit = _contour(), _Fit(shell, model="membrane")
    assert contact_rounding.refit_rounded(contour, fit, pytest.fail, pytest.fail) == (contour, fit)


def test_a_contour_file_is_not_reextracted(shell):
    contour, fit = ContourResult(True, "contour read", (), "contour file"), _Fit(shell)
    assert contact_rounding.refit_rounded(contour, fit, pytest.fail, pytest.fail) == (contour, fit)


@pytest.mark.parametrize("failing", ["extraction", "contact fits", "fit"])
def test_a_rounded_refit_that_fails_keeps_the_first_fit_and_says_so(shell, failing):
    """The first fit stands, and the contour's warnings say the contact points are drawn as a kink and why."""
    contour, fit = _contour(), _Fit(shell)
    rounded = _contour("outline: lost", success=failing != "extraction",
                       contact_fits=1 if failing == "contact fits" else 2)
    refit = _Fit(shell, success=False, message="did not converge")
    got_contour, got_fit = contact_rounding.refit_rounded(contour, fit, lambda rounding: rounded, lambda c: refit)
    assert got_fit is fit
    assert got_contour.warnings[0] == "first"
    reason = {"extraction": "outline: lost", "contact fits": "fewer contact points fitted",
              "fit": "did not converge"}[failing]
    assert "could not be refitted with the fitted shell's rounding" in got_contour.warnings[-1]
    assert reason in got_contour.warnings[-1]


def test_a_corner_rounded_beyond_the_contact_fits_reach_is_not_reextracted():
    """A thick shell (E_B/(Y_2D R0^2) = 0.1, gamma/Y_2D = 0.1, sigma/Y_2D = 1; the coverage check's) has a bending
    length sqrt(E_B/gamma) = R0, 40 px at R0 = 40 px: its corner is rounded over more than the 12 px reach, where
    the curve's slopes' jump is lost among its other terms (an extraction so rounded took 580 s). The first fit
    stands, and the contour's warning says why."""
    thick = solve_shape(ShapeParameters("shell", 1.0, surface_tension=0.1, young_modulus=1.0, bending_modulus=0.1))
    fit = _Fit(thick)
    assert contact_rounding.fitted_rounding(fit) > contact_rounding.MAX_ROUNDING
    contour = _contour()
    got_contour, got_fit = contact_rounding.refit_rounded(contour, fit, pytest.fail, pytest.fail)
    assert got_fit is fit and got_contour.warnings[0] == "first"
    assert "more than the contact fits' reach" in got_contour.warnings[-1]
