"""The shape fit under a nonlinear stretching law, and `--law compare`.

The images are rendered from solver shapes of a known law; the extractor and the fit see only
pixels. At sigma = 0.5 Y_2D the strains reach ~0.4, where the laws' shapes differ by tenths of a
px: the right law recovers Y_2D, a wrong one misfits (larger residuals, a biased Y_2D). At small
loads the laws agree to first order and the comparison must say the image cannot tell them apart.
"""

import json

import pytest
from click.testing import CliRunner

from capsule_elastometry.cli.fit import main
from capsule_elastometry.contour import extract_contour
from capsule_elastometry.fitting import fit_shape
from capsule_elastometry.fitting.law_comparison import compare_laws, comparison_record
from capsule_elastometry.fitting.report import FitContext
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape, write_image
from capsule_elastometry.shape import ShapeParameters, solve_shape

GEOMETRY = ImageGeometry(rest_radius=150.0, width=560, height=340)
GAMMA, BENDING = 0.1, 1e-3


def extracted(model, sigma, law, poisson=0.5, seed=3):
    solution = solve_shape(ShapeParameters(model, sigma, surface_tension=GAMMA, young_modulus=1.0,
                                           bending_modulus=BENDING if model == "shell" else 0.0, poisson=poisson,
                                           law=law))
    assert solution.success, solution.message
    image = render_shape(solution, GEOMETRY, Appearance(blur=1.5, noise=0.02, seed=seed)).image
    contour = extract_contour(image)
    assert contour.success, contour.message
    return contour, image


@pytest.fixture(scope="module")
def neo_hookean_shell():
    return extracted("shell", 0.5, "neo-hookean")


def test_the_right_law_recovers_the_moduli_and_a_wrong_one_misfits(neo_hookean_shell):
    contour, _ = neo_hookean_shell
    right = fit_shape(contour, 0.5, GAMMA, model="shell", law="neo-hookean")
    wrong = fit_shape(contour, 0.5, GAMMA, model="shell", law="hooke")
    assert right.success and wrong.success
    # the extractor's bias on rendered images is ~0.01 px: Y_2D to 1%, E_B/(Y R0^2) to 5% (as for Hooke)
    assert right.young_modulus == pytest.approx(1.0, rel=0.01)
    assert right.value("reduced_bending") == pytest.approx(BENDING, rel=0.05)
    assert right.law == "neo-hookean"
    # Hooke misreads a neo-Hookean capsule at these strains: measured 0.66 Y_2D and 1.7x the residual RMS
    assert abs(wrong.young_modulus - 1.0) > 0.2 and wrong.residual_rms_px > 1.3 * right.residual_rms_px


def test_compare_prefers_the_law_that_drew_the_image(neo_hookean_shell):
    contour, _ = neo_hookean_shell
    fits = compare_laws(lambda law: fit_shape(contour, 0.5, GAMMA, model="shell", law=law), 0.5, 0.5)
    record = comparison_record(fits, FitContext())
    assert record["preferred"] == "neo-hookean" and record["distinguishable"]
    assert set(record["laws"]) == {"hooke", "neo-hookean", "mooney-rivlin", "skalak"}
    assert record["laws"]["neo-hookean"]["outline_difference_px"]["max"] == 0.0
    assert record["largest_outline_difference_px"] > 0.2  # ~0.46 px: Skalak's outline against neo-Hookean's


@pytest.mark.parametrize("model", ["membrane", "shell"])
def test_at_small_strain_the_comparison_says_the_image_cannot_tell_the_laws_apart(model):
    # sigma = 0.005 Y_2D: strains ~1e-3, outlines within ~1e-3 px of each other, noise ~0.05 px
    contour, _ = extracted(model, 0.005, "skalak", poisson=0.4)
    fits = compare_laws(lambda law: fit_shape(contour, 0.005, GAMMA, model=model, law=law, poisson=0.4), 0.4, 1.0)
    record = comparison_record(fits, FitContext())
    assert not record["distinguishable"] and "cannot tell the laws apart" in record["verdict"]
    # neo-Hookean and Mooney-Rivlin admit only nu = 1/2: not fitted at 0.4, and the record says why
    assert "admits only" in record["laws"]["neo-hookean"]["not_fitted"]
    for name in ("hooke", "skalak"):
        assert record["laws"][name]["young_modulus"]["value"] == pytest.approx(1.0, rel=0.03)


def test_a_skalak_membrane_is_recovered_under_its_law():
    contour, _ = extracted("membrane", 0.5, "skalak", poisson=0.4, seed=5)
    fit = fit_shape(contour, 0.5, GAMMA, model="membrane", law="skalak", poisson=0.4)
    assert fit.success and fit.young_modulus == pytest.approx(1.0, rel=0.01)


def test_command_line_law_options(neo_hookean_shell, tmp_path):
    _, image = neo_hookean_shell
    path = tmp_path / "capsule.png"
    write_image(path, image)
    out = tmp_path / "fit.json"
    result = CliRunner().invoke(main, [str(path), "--sigma", "0.5", "--gamma", "0.1", "--law", "compare",
                                       "--mooney-rivlin-psi", "0.5", "--json", str(out)])
    assert result.exit_code == 0, result.output
    record = json.loads(out.read_text())
    assert record["law"] == "neo-hookean" and record["law_comparison"]["preferred"] == "neo-hookean"
    assert "laws compared" in result.output and "residuals prefer neo-hookean" in result.output
    for arguments, message in ((["--law", "neo-hookean", "--poisson", "0.4"], "admits only --poisson"),
                               (["--law", "mooney-rivlin", "--mooney-rivlin-psi", "1.5"], "--mooney-rivlin-psi"),
                               (["--law", "compare", "--sigma", "0.4"], "joint fit")):
        result = CliRunner().invoke(main, [str(path), str(path), "--sigma", "0.5", *arguments])
        assert result.exit_code == 2 and message in result.stderr, result.output
        assert len(result.stderr.strip().splitlines()) == 1
