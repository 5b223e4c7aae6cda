"""capsule-fit with gravity (issue 13, part 3): millimetre capsules fitted with the gravity solver.

Images from the independent microscope model of shells solved in SI under gravity,
their interface the solver's meniscus: a 1 mm shell with Y_2D = 0.05 N/m,
sigma = 0.1 Y_2D, gamma = 0.05 Y_2D, E_B = 1e-2 Y_2D R0^2, heavy at Bond number 1
(60 px per mm), light at 0.3 and heavy at 0.05 (40 px per mm), the cases of `meniscus_cases` in SI
(the densities scaled by Y_2D / (g R0^2) and offset by 1000 kg m^-3, which changes
no hydrostatic difference).

Tolerances: each value within 4 of the fit's own total standard errors, and within
a stated relative bound of about 3 of the largest of those errors here, so that an
inflated error cannot pass alone. With sigma given: Y_2D 1.5 % (its total SE is
0.22-0.45 %), E_B 6 % (0.6-1.6 %: the rim of a 40 px capsule is ~10 px). With sigma
free: Y_2D 4 % (0.8-1.4 %), E_B 6 %, sigma 3 % (0.4-0.9 %). Sigma from the meniscus
alone 8 % (as in test_meniscus_tension).
"""

import json
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from capsule_elastometry.cli.fit import main
from capsule_elastometry.imaging.rendering import write_image
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_shape
from independent.microscope import microscope_image
from meniscus_cases import CASES, LIQUIDS, LOOKS, PSF_SD, READ_NOISE, SHELL, solved

RADIUS, YOUNG, G = 1e-3, 0.05, 9.81
#: kg m^-3 per unit of the dimensionless densities, and the offset of all three
DENSITY_SCALE, DENSITY_OFFSET = YOUNG / (G * RADIUS**2), 1000.0
GRAVITY_KEYS = ("meniscus_depth", "meniscus_angle", "bond_number_capillary", "bond_number_elastic", "body_force")


def si_case(name):
    """(ShapeParameters in SI, densities as options, R0 in px) of a case of `meniscus_cases`."""
    densities, radius_px, _ = CASES[name]
    si = {key: DENSITY_OFFSET + DENSITY_SCALE * value for key, value in densities.items()}
    parameters = ShapeParameters(model="shell", sigma=SHELL["sigma"] * YOUNG,
                                 surface_tension=SHELL["surface_tension"] * YOUNG, young_modulus=YOUNG,
                                 bending_modulus=SHELL["bending_modulus"] * YOUNG * RADIUS**2, radius=RADIUS,
                                 gravity=G, **si)
    return parameters, si, radius_px


def case_image(name, folder, look=None, sigma=None, seed=1, flat=False):
    """(parameters, solution, path, options) of a case's image written to ``folder``: the interface's look a key
    of `meniscus_cases.LOOKS` (default the dark line), sigma in N/m (default the case's); ``flat``: the interface
    drawn straight (no meniscus to trace)."""
    parameters, densities, radius_px = si_case(name)
    if sigma is not None:
        parameters = replace(parameters, sigma=sigma)
    solution = solve_shape(parameters)
    assert solution.success, solution.message
    line, liquids = LOOKS[look] if look else (None, LIQUIDS)
    image, _ = microscope_image(solution.contour.r / RADIUS, solution.contour.z / RADIUS,
                                outline_psi=solution.contour.psi, rest_radius_px=radius_px,
                                size=CASES[name][2], liquids=liquids, psf=("gaussian", PSF_SD),
                                camera=dict(read_noise=READ_NOISE), interface_line=line,
                                interface_profile=None if flat else (solution.meniscus.r / RADIUS,
                                                                     solution.meniscus.z / RADIUS),
                                seed=seed)
    path = folder / f"capsule_{seed}_{parameters.sigma:.6g}{'_flat' if flat else ''}.png"
    write_image(path, image)
    options = ["--gamma", str(parameters.surface_tension), "--model", "shell", "--gravity", str(G),
               "--pixel-size", repr(RADIUS / radius_px)]
    for key, value in densities.items():
        options += ["--" + key.replace("_", "-"), repr(value)]
    return parameters, solution, str(path), options


@pytest.fixture(scope="module", params=list(CASES))
def gravity_image(request, tmp_path_factory):
    return case_image(request.param, tmp_path_factory.mktemp("gravity"))


def fitted(path, sigma, options, tmp_path, *more):
    out = tmp_path / "fit.json"
    result = CliRunner().invoke(main, [path, "--sigma", sigma, *options, "--json", str(out), *more])
    assert result.exit_code == 0, result.output
    return json.loads(out.read_text()), result.output


def within(quantity, truth, relative):
    error = quantity["value"] - truth
    return abs(error) < 4 * quantity["total_stderr"] and abs(error) < relative * abs(truth)


def test_fit_with_gravity_recovers_the_moduli(gravity_image, tmp_path):
    parameters, solution, path, options = gravity_image
    plot = tmp_path / "fit.png"  # the overlay draws the outline points the fit used with their residuals
    record, output = fitted(path, repr(parameters.sigma), options, tmp_path, "--plot", str(plot))
    assert record["plot"] == str(plot) and plot.read_bytes()[:4] == b"\x89PNG"
    assert within(record["young_modulus"], YOUNG, 0.015)
    assert within(record["bending_modulus"], parameters.bending_modulus, 0.06)
    # sigma from the meniscus, next to the given one
    meniscus = record["sigma_meniscus"]
    assert record["sigma_source"] == "given" and record["sigma"] == parameters.sigma
    assert meniscus["success"] and abs(meniscus["value"] - parameters.sigma) < 4 * meniscus["stderr"]
    assert abs(meniscus["value"] / parameters.sigma - 1) < 0.08
    # the gravity outputs of the fitted capsule, as capsule-solve gives them; they follow from the fitted
    # moduli, good to ~1 %, so the truth's within 5 %
    for key in GRAVITY_KEYS:
        assert record[key]["value"] == pytest.approx(getattr(solution, key), rel=0.05), key
    assert record["meniscus_depth"]["unit"] == "m" and record["body_force"]["unit"] == "N"
    assert "sigma from the meniscus" in output and "meniscus depth" in output


def test_sigma_free_is_fitted_with_the_meniscus(gravity_image, tmp_path):
    # sigma is a parameter of the same least squares as the moduli: the meniscus' shape (its capillary length,
    # its amplitude tied to the capsule's force balance, its level free) measures it; the bounds as in the
    # module docstring
    parameters, _, path, options = gravity_image
    record, output = fitted(path, "free", options, tmp_path)
    assert record["sigma_source"] == "fitted"
    assert record["sigma"] == record["interface_tension"]["value"]
    assert within(record["interface_tension"], parameters.sigma, 0.03)
    assert within(record["young_modulus"], YOUNG, 0.04)
    assert within(record["bending_modulus"], parameters.bending_modulus, 0.06)
    assert "fitted with the meniscus" in output


def test_stage_contour_reports_the_meniscus_and_sigma_from_it(gravity_image, tmp_path):
    # --stage contour with gravity: the contour, the traced meniscus and sigma from the meniscus alone (its
    # tolerance as in test_meniscus_tension); the depth is below the extractor's far-field line, off the
    # true far field by the meniscus' tails (< 1 px here), and the contact points' height is good to ~0.5 px
    parameters, solution, path, options = gravity_image
    out = tmp_path / "contour.json"
    gravity_only = options[4:]  # without --gamma and --model, which --stage contour does not take
    stages = tmp_path / "stages.png"  # the debug plot, which draws the traced meniscus (test_meniscus_trace)
    result = CliRunner().invoke(main, [path, "--stage", "contour", *gravity_only, "--json", str(out),
                                       "--debug-plot", str(stages)])
    assert result.exit_code == 0, result.output
    assert stages.read_bytes()[:4] == b"\x89PNG"
    record = json.loads(out.read_text())
    pixel = float(options[options.index("--pixel-size") + 1])
    assert record["meniscus_depth"] == pytest.approx(solution.meniscus_depth, abs=1.5 * pixel)
    meniscus = record["sigma_meniscus"]
    assert meniscus["success"] and abs(meniscus["value"] / parameters.sigma - 1) < 0.08
    assert "sigma from the meniscus" in result.output and "meniscus depth" in result.output


#: (case, look of `meniscus_cases.LOOKS`): the pairs `test_meniscus_trace` traces
OTHER_LOOKS = [(name, "bright line") for name in CASES] + [
    ("heavy, Bond 1", "step"), ("light, Bond 0.3", "step"), ("heavy, Bond 0.05", "step, lower liquid darker")]


@pytest.mark.parametrize("name, look", OTHER_LOOKS, ids=[" / ".join(pair) for pair in OTHER_LOOKS])
def test_fit_with_gravity_through_a_bright_line_or_a_step(name, look, tmp_path):
    # the meniscus traced as a bright line or a plain step serves the fit as the dark line does: the bounds of
    # the dark line's fit (the module docstring) and of sigma from the meniscus alone
    parameters, _, path, options = case_image(name, tmp_path, look)
    record, _ = fitted(path, repr(parameters.sigma), options, tmp_path)
    assert within(record["young_modulus"], YOUNG, 0.015)
    assert within(record["bending_modulus"], parameters.bending_modulus, 0.06)
    meniscus = record["sigma_meniscus"]
    assert meniscus["success"] and abs(meniscus["value"] - parameters.sigma) < 4 * meniscus["stderr"]
    assert abs(meniscus["value"] / parameters.sigma - 1) < 0.08
    # and with sigma free, the bounds of `test_sigma_free_is_fitted_with_the_meniscus` (on the heavy case's
    # bright line the edge-bias warning names the fitted sigma, which once raised a KeyError)
    record, _ = fitted(path, "free", options, tmp_path)
    assert within(record["interface_tension"], parameters.sigma, 0.03)
    assert within(record["young_modulus"], YOUNG, 0.04)
    assert within(record["bending_modulus"], parameters.bending_modulus, 0.06)


def test_the_model_outline_has_one_vertex_at_each_kink():
    # The solver's half profile has a kink at the contact point, where its two pieces meet (under gravity ~1e-12 R0
    # apart). The fit's model outline has one vertex there: as two, the edge of ~1e-10 px between them had an
    # arbitrary normal, a point next to it was projected on the wrong segment (its distance off by ~1e-3 px), and
    # where that flipped between the solves of a modulus step of 1e-5 its Jacobian entries came out ~100 times the
    # others: the fits that used the contact points' corner had error bars 4-7 times too small (and were 2-2.4 of
    # them off)
    from capsule_elastometry.fitting.outline_model import _piece_counts, _resample

    radius_px = CASES["light, Bond 0.3"][1]
    solution = solved("light, Bond 0.3")
    counts = _piece_counts(solution, radius_px)
    r, z = _resample(solution, counts)
    assert len(counts) == 2 and r.size == sum(counts) - 1
    # the spacing is a quarter of a px of rest arc length
    assert np.min(np.hypot(np.diff(r), np.diff(z))) * radius_px > 0.1


def test_joint_fit_with_gravity(tmp_path):
    # two images of the heavy Bond-number-1 shell at sigma = 0.1 and 0.07 Y_2D (other noise seeds), fitted
    # jointly with shared moduli, each image's meniscus part of the fit: the bounds with sigma given (the module
    # docstring); the joint values lie within 3 of each single fit's total errors (the joint errors are smaller);
    # and each image's entry carries sigma from its meniscus (8 %) and its gravity outputs (5 %, as for one fit)
    first = case_image("heavy, Bond 1", tmp_path)
    second = case_image("heavy, Bond 1", tmp_path, sigma=0.7 * first[0].sigma, seed=2)
    out = tmp_path / "joint.json"
    result = CliRunner().invoke(main, [first[2], second[2], "--sigma", repr(first[0].sigma), "--sigma",
                                       repr(second[0].sigma), *first[3], "--json", str(out)])
    assert result.exit_code == 0, result.output
    *singles, joint = json.loads(out.read_text())
    assert joint["kind"] == "joint" and joint["converged"], joint["message"]
    bending = first[0].bending_modulus
    assert within(joint["young_modulus"], YOUNG, 0.015)
    assert within(joint["bending_modulus"], bending, 0.06)
    for key in ("young_modulus", "bending_modulus"):
        for single in singles:
            assert abs(joint[key]["value"] - single[key]["value"]) < 3 * single[key]["total_stderr"], key
    assert joint["sigma_source"] == "given" and joint["gravity_parameters"]["pixel_size"] == pytest.approx(1 / 60e3)
    for image, (parameters, solution, _, _) in zip(joint["images"], (first, second)):
        assert image["sigma"] == parameters.sigma
        assert abs(image["sigma_meniscus"]["value"] / parameters.sigma - 1) < 0.08
        for key in GRAVITY_KEYS:
            assert image[key]["value"] == pytest.approx(getattr(solution, key), rel=0.05), key
    assert "sigma from the meniscus" in result.output.split("joint fit")[1]


def test_joint_fit_with_sigma_free(tmp_path):
    # the two images of `test_joint_fit_with_gravity` fitted jointly with --sigma free: Y_2D, E_B and gamma shared,
    # each image's sigma its own, started from its meniscus alone and measured by its meniscus in the fit.
    # Y_2D, E_B and each sigma lie within 2 of the joint fit's total standard errors of the truth (0.4-0.9 of them
    # measured): 2, not the module's 4, because these errors are conservative (their scatter over noise seeds is
    # 0.33-0.57 of them, docs/gravity.md section 14), so 2 of them are > 3.5 sd of the scatter, and the seeds are
    # fixed. The shared moduli make the joint Y_2D's standard error smaller than either single fit's (0.69 % against
    # 0.81 % and 1.24 %). Each image's entry reports its fitted sigma like the single fit's interface_tension
    first = case_image("heavy, Bond 1", tmp_path)
    second = case_image("heavy, Bond 1", tmp_path, sigma=0.7 * first[0].sigma, seed=2)
    out = tmp_path / "joint.json"
    result = CliRunner().invoke(main, [first[2], second[2], "--sigma", "free", "--joint", *first[3],
                                       "--json", str(out)])
    assert result.exit_code == 0, result.output
    *singles, joint = json.loads(out.read_text())
    assert joint["kind"] == "joint" and joint["converged"], joint["message"]

    def near(quantity, truth):
        return abs(quantity["value"] - truth) < 2 * quantity["total_stderr"]

    assert near(joint["young_modulus"], YOUNG) and near(joint["bending_modulus"], first[0].bending_modulus)
    assert all(joint["young_modulus"]["stderr"] < single["young_modulus"]["stderr"] for single in singles)
    assert joint["sigma_source"] == "fitted"
    terminal = result.output.split("joint fit")[1]
    for image, (parameters, solution, path, _) in zip(joint["images"], (first, second)):
        tension = image["interface_tension"]
        assert {"value", "stderr", "systematic", "total_stderr"} <= set(tension) and tension["unit"] == "N/m"
        assert image["sigma_source"] == "fitted" and image["sigma"] == tension["value"]
        assert near(tension, parameters.sigma)
        assert image["sigma_meniscus"]["success"]
        for key in GRAVITY_KEYS:
            assert image[key]["value"] == pytest.approx(getattr(solution, key), rel=0.05), key
        assert f"{path}: sigma {tension['value']:.5g} +- " in terminal
    assert terminal.count("(fitted with the meniscus)") == 2


def test_joint_fit_with_sigma_free_refuses_an_image_without_meniscus(tmp_path):
    # an image whose interface is straight next to the capsule has no meniscus to measure its sigma: the joint fit
    # with --sigma free fails naming it (its own fit fails too), in one line on stderr and exit 1; the other image
    # is still fitted and reported. fit_joint itself refuses such a contour, naming it
    from capsule_elastometry.contour import extract_contour
    from capsule_elastometry.fitting.gravity import Gravity
    from capsule_elastometry.fitting.shape_fit import fit_joint

    curved = case_image("heavy, Bond 1", tmp_path)
    flat = case_image("heavy, Bond 1", tmp_path, seed=2, flat=True)
    out = tmp_path / "joint.json"
    result = CliRunner().invoke(main, [curved[2], flat[2], "--sigma", "free", "--joint", *curved[3],
                                       "--json", str(out)])
    assert result.exit_code == 1 and "Traceback" not in result.output
    errors = [line for line in result.stderr.strip().splitlines() if line != "fitting"]  # the progress bar's label
    assert len(errors) == 1 and flat[2] in errors[0] and "no meniscus" in errors[0]
    single, unfitted, joint = json.loads(out.read_text())
    assert single["converged"] and unfitted["status"] == "failed"
    assert joint["status"] == "failed" and joint["message"].startswith(f"{flat[2]}: --sigma free in a joint fit")
    options = dict(zip(curved[3][::2], curved[3][1::2]))
    gravity = Gravity(G, *(float(options[f"--density-{which}"]) for which in ("lower", "upper", "inside")),
                      float(options["--pixel-size"]))
    with pytest.raises(ValueError, match="contour 1 has none"):
        fit_joint([extract_contour(curved[2]), extract_contour(flat[2])], [0.005, 0.005], gamma=0.0025,
                  gravity=gravity, sigma_free=True)


@pytest.mark.parametrize("arguments, words", [
    (["--gravity", "9.81", "--density-lower", "1000", "--density-upper", "800", "--density-inside", "900"],
     "--gravity needs --pixel-size"),
    (["--gravity", "9.81", "--density-lower", "1000", "--density-upper", "800", "--pixel-size", "1e-5"],
     "missing --density-inside"),
    (["--gravity", "9.81", "--density-lower", "800", "--density-upper", "1000", "--density-inside", "900",
      "--pixel-size", "1e-5"], "must not exceed --density-lower"),
    (["--density-lower", "1000"], "--density-lower acts only under gravity"),
    (["--gravity", "0", "--density-lower", "1000", "--density-upper", "800", "--density-inside", "900",
      "--pixel-size", "1e-5"], "--gravity must be a positive"),
])
def test_bad_gravity_input_is_one_line_and_exit_1(arguments, words, tmp_path):
    image = tmp_path / "blank.png"
    write_image(image, np.full((40, 40), 200, np.uint8))
    result = CliRunner().invoke(main, [str(image), "--sigma", "0.03", *arguments])
    assert result.exit_code == 1
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in result.output


@pytest.mark.parametrize("sigma", ["given", "free"])
def test_stage_estimate_with_gravity_is_the_weightless_estimate_warned_of(sigma, tmp_path):
    # --stage estimate under gravity: the weightless closed forms on the extracted contour, sigma from the meniscus
    # next to them (with --sigma free the estimates' sigma), the Bond numbers, and a warning that gravity is
    # neglected. On the Bond-0.05 image they are held to the bounds of tests/test_estimates.py for weightless
    # images: the solver table's Y_2D within 5 %, E_B within 50 % (the rim curvature of a blurred image; stage 1's
    # E_B on independent-model images is off by -21 % to +61 %, docs/fit_statistics.md section 10). Measured:
    # Y_2D +0.4 % (given) and +1.3 % (from the meniscus, itself +0.8 % off), E_B -19 % and -18 %
    parameters, _, path, options = case_image("heavy, Bond 0.05", tmp_path)
    record, output = fitted(path, repr(parameters.sigma) if sigma == "given" else "free", options, tmp_path,
                            "--stage", "estimate")
    assert record["stage"] == "estimate" and record["success"]
    assert abs(record["young_modulus"]["value"] / YOUNG - 1) < 0.05
    assert abs(record["bending_modulus"]["value"] / parameters.bending_modulus - 1) < 0.5
    meniscus = record["sigma_meniscus"]
    assert meniscus["success"] and abs(meniscus["value"] / parameters.sigma - 1) < 0.08
    if sigma == "given":
        assert record["sigma_source"] == "given" and record["sigma"] == parameters.sigma
    else:
        assert record["sigma_source"] == "meniscus" and record["sigma"] == meniscus["value"]
    # R0 and sigma give (R0/L_c)^2 to the accuracy of sigma; Y_2D gives (R0/L_g)^2 to its own
    assert record["bond_number_capillary"]["value"] == pytest.approx(parameters.bond_number_capillary, rel=0.08)
    assert record["bond_number_elastic"]["value"] == pytest.approx(parameters.bond_number_elastic, rel=0.08)
    warning = next(w for w in record["warnings"] if "neglect gravity" in w)
    assert "(R0/L_c)^2 = 0.05" in warning and "off by the order" not in warning
    assert "neglect gravity" in output and "sigma from the meniscus" in output and "(R0/L_c)^2" in output


def test_stage_one_bond_numbers_and_the_warning_at_a_large_one():
    # (R0/L_c)^2 = (rho_A - rho_B) g R0^2 / sigma and (R0/L_g)^2 = Delta rho g R0^2 / Y_2D of stage 1's values; the
    # latter only where Y_2D is a value, not the upper bound of an unknown gamma. Above (R0/L_c)^2 = 0.1 the warning
    # says the estimates may be off by the order of it
    from capsule_elastometry.fitting.estimates import Estimate, Quantity
    from capsule_elastometry.fitting.gravity import Gravity, estimate_bond_numbers, weightless_warning

    gravity = Gravity(10.0, 1100.0, 1000.0, 1300.0, 1e-5)
    estimate = Estimate(True, "", young_modulus=Quantity(0.5, "N/m", "solver table"), rest_radius=1e-3)
    numbers = estimate_bond_numbers(estimate, 0.02, gravity)
    assert numbers["bond_number_capillary"] == (pytest.approx(100 * 10 * 1e-6 / 0.02), "1")
    assert numbers["bond_number_elastic"] == (pytest.approx(300 * 10 * 1e-6 / 0.5), "1")
    bound = Estimate(True, "", young_modulus=Quantity(0.5, "N/m", "solver table", "upper"), rest_radius=1e-3)
    assert estimate_bond_numbers(bound, 0.02, gravity)["bond_number_elastic"] == (None, "1")
    assert "off by the order of the Bond number, 30%" in weightless_warning({"bond_number_capillary": (0.3, "1")})
    assert "off by the order" not in weightless_warning({"bond_number_capillary": (0.05, "1")})


def test_sigma_free_without_gravity_is_refused(tmp_path):
    image = tmp_path / "blank.png"
    write_image(image, np.full((40, 40), 200, np.uint8))
    result = CliRunner().invoke(main, [str(image), "--sigma", "free"])
    assert result.exit_code == 1 and "--sigma free acts only under gravity" in result.output
