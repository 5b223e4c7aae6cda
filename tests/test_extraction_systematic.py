"""The extractor's systematic error in the fit's error bars (issue 10, part 4).

The modes' geometry on an exact example; their propagation against refits of
displaced outlines; the records, the terminal and the HDF5 store carrying the
systematic and total errors; and a small coverage check on the independent
microscope model (the full one, 216 fits at R0 = 40, 60 and 100 px, is
benchmarks/extraction_systematic.py).

Power of the small check: 24 fits (12 cases of edge profile, parameter point and
R0, 100 px or the issue's least, 40 px; 2 noise seeds each; 16 of them shells with
E_B), Y_2D allowed 3 fits whose truth lies beyond 2 total standard errors and E_B 2.
Honest error bars (coverage >= 95%) pass with probability >= 0.96; error bars that
cover half the fits, as the standard errors alone do on some of these images, fail
with probability >= 0.99; error bars 1.5 times too small (coverage 82%) fail with
probability 0.66 for Y_2D and 0.58 for E_B, and 2 times too small (68%) with 0.97
and 0.92 (`test_the_small_coverage_check_has_the_stated_power`). The benchmark's 72
fits per radius catch error bars 1.5 times too small with probability 0.98 each.
"""

import math
import time
from dataclasses import replace

import h5py
import numpy as np
import pytest
from scipy import stats

from coverage_trials import trial_fits

from capsule_elastometry.contour import extract_contour
from capsule_elastometry.fitting import systematic, systematic_calibration
from capsule_elastometry.fitting.fit_store import FitStore, read_fit_store
from capsule_elastometry.fitting.outline_model import signed_distances
from capsule_elastometry.fitting.report import FitContext, fit_record, format_fit
from capsule_elastometry.fitting.shape_fit import fit_shape
from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
from capsule_elastometry.shape import ShapeParameters, solve_shape

SIGMA, GAMMA, BENDING = 0.5, 0.1, 1e-3


@pytest.fixture(scope="module")
def shell():
    solution = solve_shape(ShapeParameters("shell", sigma=SIGMA, surface_tension=GAMMA, young_modulus=1.0,
                                           bending_modulus=BENDING))
    rendered = render_shape(solution, ImageGeometry(rest_radius=150.0, width=560, height=340),
                            Appearance(blur=1.5, noise=0.02, seed=3))
    contour = extract_contour(rendered.image)
    assert contour.success, contour.message
    return contour


@pytest.fixture(scope="module")
def shell_fit(shell):
    fit = fit_shape(shell, SIGMA, GAMMA, model="shell")
    assert fit.success, fit.message
    return fit


def test_the_contact_and_cap_modes_hold_their_points_about_a_tilted_interface_line():
    tilt, centre = 0.1, (200.0, 150.0)
    along, normal = np.array([math.cos(tilt), math.sin(tilt)]), np.array([-math.sin(tilt), math.cos(tilt)])
    offsets = np.array([-100.0, -40.0, -29.9, -9.9, -2.9, 0.0, 3.1, 29.9, 30.1, 80.0])  # px from the line, both sides
    points = np.array(centre) + np.outer(offsets, normal) + np.outer(np.linspace(-60.0, 80.0, offsets.size), along)
    patterns = systematic.mode_patterns(points[:, 0], points[:, 1], centre, tilt)
    assert systematic.MODES == ("uniform", "contact", "corner", "kink", "upper_cap", "lower_cap")
    np.testing.assert_array_equal(patterns[:, 0], 1.0)
    # caps 100 and 80 px deep: the reaches are the full 30, 10 and 3 px
    np.testing.assert_array_equal(patterns[:, 1], [0, 0, 1, 1, 1, 1, 1, 1, 0, 0])
    np.testing.assert_array_equal(patterns[:, 2], [0, 0, 0, 1, 1, 1, 1, 0, 0, 0])
    np.testing.assert_array_equal(patterns[:, 3], [0, 0, 0, 0, 1, 1, 0, 0, 0, 0])
    # the caps: 100 px above the line is the top, so beyond 50 px; 80 px below the bottom, so beyond 40 px
    np.testing.assert_array_equal(patterns[:, 4], [1, 0, 0, 0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(patterns[:, 5], [0, 0, 0, 0, 0, 0, 0, 0, 0, 1])


def test_on_a_small_capsule_each_mode_holds_at_most_half_the_one_before():
    # a shallower cap of 24 px (R0 = 40 px): the contact mode holds its half next to the line (12 px), the corner
    # mode half of that (6 px), the kink mode its 3 px; no mode holds all points of another
    np.testing.assert_allclose(systematic.mode_reaches(24.0), (12.0, 6.0, 3.0))
    np.testing.assert_allclose(systematic.mode_reaches(16.0), (8.0, 4.0, 2.0))
    np.testing.assert_allclose(systematic.mode_reaches(200.0), (30.0, 10.0, 3.0))
    above = np.array([24.0, 12.1, 11.9, 6.1, 5.9, 2.9, -3.1, -11.9, -12.1, -30.0])
    patterns = systematic.mode_patterns(np.zeros(above.size), -above, (0.0, 0.0), 0.0)
    np.testing.assert_array_equal(patterns[:, 1], [0, 0, 1, 1, 1, 1, 1, 1, 0, 0])
    np.testing.assert_array_equal(patterns[:, 2], [0, 0, 0, 0, 1, 1, 1, 0, 0, 0])
    np.testing.assert_array_equal(patterns[:, 3], [0, 0, 0, 0, 0, 1, 0, 0, 0, 0])
    np.testing.assert_array_equal(patterns[:, 4], [1, 1, 0, 0, 0, 0, 0, 0, 0, 0])


def test_the_contact_modes_lie_about_a_meniscus_contact_height():
    # under gravity the contact points lie on the meniscus, 13 px below the far-field line here: the contact,
    # corner and kink modes hold the points about that height, the caps stay measured from the line
    tilt, centre = 0.1, (200.0, 150.0)
    along, normal = np.array([math.cos(tilt), math.sin(tilt)]), np.array([-math.sin(tilt), math.cos(tilt)])
    above = np.array([80.0, 17.1, 16.9, -3.1, -10.9, -13.0, -15.1, -22.9, -23.1, -42.9, -43.1, -100.0])
    points = np.array(centre) - np.outer(above, normal) + np.outer(np.linspace(-60.0, 60.0, above.size), along)
    patterns = systematic.mode_patterns(points[:, 0], points[:, 1], centre, tilt, contact_height=-13.0)
    np.testing.assert_array_equal(patterns[:, 1], [0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0])
    np.testing.assert_array_equal(patterns[:, 2], [0, 0, 0, 1, 1, 1, 1, 1, 0, 0, 0, 0])
    np.testing.assert_array_equal(patterns[:, 3], [0, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(patterns[:, 4], [1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0])
    # below half the lowest point's depth (50 px)
    np.testing.assert_array_equal(patterns[:, 5], [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1])


def test_amplitudes_by_appearance_radius_and_source():
    table, radii = systematic_calibration.MODE_AMPLITUDES, systematic_calibration.CALIBRATION_RADII
    for appearance, row in table.items():
        # at each calibration radius its own amplitudes, and beyond the radii those of the nearest
        for k, radius in enumerate(radii):
            np.testing.assert_allclose(systematic.mode_amplitudes(appearance, radius),
                                       [row[m][k] for m in systematic.MODES], rtol=1e-12)
        np.testing.assert_allclose(systematic.mode_amplitudes(appearance, 0.5 * radii[0]),
                                   [row[m][0] for m in systematic.MODES], rtol=1e-12)
        np.testing.assert_allclose(systematic.mode_amplitudes(appearance, 4 * radii[-1]),
                                   [row[m][-1] for m in systematic.MODES], rtol=1e-12)
        # between two radii, linear in log R0: at their geometric mean, the mean of the two
        middle = math.sqrt(radii[0] * radii[1])
        np.testing.assert_allclose(systematic.mode_amplitudes(appearance, middle),
                                   [0.5 * (row[m][0] + row[m][1]) for m in systematic.MODES], rtol=1e-12)
    # an appearance the calibration has not seen gets the largest amplitude of each mode
    unseen = systematic.mode_amplitudes("glowing", radii[1])
    for column, mode in enumerate(systematic.MODES):
        assert unseen[column] == max(row[mode][1] for row in table.values())
    # a contour file's points did not come from the extractor
    np.testing.assert_array_equal(systematic.mode_amplitudes("dark", 100.0, "contour file"), 0.0)
    assert all(value > 0 for row in table.values() for values in row.values() for value in values)
    assert all(len(values) == len(radii) for row in table.values() for values in row.values())


def _moved(contour, fit, displacement):
    """The contour with every point moved outward (along the fitted outline's normal) by ``displacement`` px."""
    x, y = contour.outline_x, contour.outline_y
    _, normal_x, normal_y, _, _ = signed_distances(x, y, *fit.model_outlines[0])
    return replace(contour, outline_x=x + displacement * normal_x, outline_y=y + displacement * normal_y)


def test_the_systematic_error_matches_refits_of_outlines_moved_by_each_mode(shell, shell_fit):
    # independent of the pseudo-inverse: the fitter itself refits the outline moved by each mode
    fit = shell_fit
    amplitudes = systematic.mode_amplitudes(shell.appearance, shell.profile.rest_radius)
    centre = (fit.value("axis_x"), fit.value("interface_y"))
    patterns = systematic.mode_patterns(shell.outline_x, shell.outline_y, centre, shell.interface_tilt)
    shifts = []
    for column in range(len(systematic.MODES)):
        refit = fit_shape(_moved(shell, fit, amplitudes[column] * patterns[:, column]), SIGMA, GAMMA, model="shell")
        assert refit.success, refit.message
        shifts.append(refit.values - fit.values)
    refitted = np.sqrt(np.sum(np.square(shifts), axis=0))
    for name in ("young_modulus", "reduced_bending", "rest_radius"):
        index = fit.names.index(name)
        print(f"{name}: systematic {fit.systematic[index]:.4g}, from refits {refitted[index]:.4g}")
        # 2%: second-order terms of a displacement of ~0.2 px (measured 0.1%) and the refits' convergence
        assert fit.systematic[index] == pytest.approx(refitted[index], rel=0.02)


def test_records_carry_the_systematic_and_total_errors_of_moduli_and_derived_values(shell_fit):
    record = fit_record(shell_fit, FitContext(pixel_size=1e-7))
    for key in ("young_modulus", "reduced_bending", "bending_modulus", "rest_radius"):
        quantity = record[key]
        assert quantity["systematic"] > 0, key
        assert quantity["total_stderr"] == pytest.approx(math.hypot(quantity["stderr"], quantity["systematic"]))
    assert record["young_modulus"]["systematic"] == pytest.approx(shell_fit.systematic_error("young_modulus"))
    # given gamma: no errors at all
    assert record["surface_tension"]["systematic"] is None and record["surface_tension"]["total_stderr"] is None
    # the FvK number 1/b propagates like d(1/b) = db / b^2
    reduced, fvk = record["reduced_bending"], record["derived"]["foppl_von_karman_number"]
    assert fvk["systematic"] == pytest.approx(reduced["systematic"] / reduced["value"] ** 2, rel=1e-4)
    for key in ("thickness", "young_modulus_3d"):
        assert record["derived"][key]["systematic"] > 0, key
    line = next(line for line in format_fit(record | {"source": "x.png"}).splitlines() if "Y_2D  " in line)
    young = record["young_modulus"]
    assert f"systematic {young['systematic']:.2g}" in line and f"total +- {young['total_stderr']:.2g}" in line


def test_a_contour_file_has_no_systematic_error(shell, shell_fit):
    fit = fit_shape(replace(shell, source="contour file"), SIGMA, GAMMA, model="shell", start=(1.0, BENDING))
    assert fit.success, fit.message
    np.testing.assert_array_equal(fit.systematic, 0.0)
    np.testing.assert_allclose(fit.total_error("young_modulus"), fit.error("young_modulus"))


def test_the_store_summary_holds_the_systematic_columns_also_of_an_older_store(tmp_path):
    path = tmp_path / "fits.h5"
    young = {"value": 2.0, "stderr": 0.1, "systematic": 0.2, "total_stderr": math.hypot(0.1, 0.2)}
    entry = {"name": "a.png", "key": "a", "status": "ok", "record": {"young_modulus": young}, "arrays": {}}
    with FitStore(path) as store:
        store.append(entry)
    with h5py.File(path, "a") as file:  # a store written before these columns existed
        for column in ("young_modulus_systematic", "young_modulus_total_stderr"):
            del file[f"summary/{column}"]
    with FitStore(path) as store:
        store.append(entry | {"key": "b", "name": "b.png"})
    with h5py.File(path, "r") as file:
        np.testing.assert_array_equal(file["summary/young_modulus_systematic"][:], [np.nan, 0.2])
        np.testing.assert_array_equal(file["summary/young_modulus_stderr"][:], [0.1, 0.1])
    summary = read_fit_store(path)["summary"]
    np.testing.assert_array_equal(summary["young_modulus_total_stderr"], [young["total_stderr"]] * 2)


#: the small coverage check: (point, edge, R0 px) of one image each, of dark, rim-mode, halo and Gaussian-band
#: edges of the microscope model at a shell and a gamma-dominated membrane (points of tests/test_coverage.py)
_HALO = dict(kind="dark", level=0.3, halo=0.25, halo_width=3.0)
_SHELL, _MEMBRANE = ("shell", 0.5, 0.1, 1e-3), ("membrane", 0.2, 2.0, 0.0)
COVERAGE_CASES = ([(_SHELL, edge, 100.0) for edge in
                   ("dark", dict(kind="rim", width=4.0), dict(kind="rim", width=12.0), _HALO, "gaussian_band")]
                  + [(_MEMBRANE, edge, 100.0) for edge in ("dark", dict(kind="rim", width=12.0), _HALO)]
                  + [(_SHELL, edge, 40.0) for edge in ("dark", dict(kind="rim", width=4.0), "gaussian_band")]
                  + [(_MEMBRANE, "dark", 40.0)])
#: noise seeds per case
SEEDS = 2
#: misses allowed per modulus (Y_2D has len(COVERAGE_CASES) * SEEDS = 24 fits, E_B 16)
ALLOWED_MISSES = {"young_modulus": 3, "reduced_bending": 2}


def test_the_small_coverage_check_has_the_stated_power():
    shells = sum(point[0] == "shell" for point, _, _ in COVERAGE_CASES)
    fits = {"young_modulus": len(COVERAGE_CASES) * SEEDS, "reduced_bending": shells * SEEDS}
    assert fits == {"young_modulus": 24, "reduced_bending": 16}
    # (coverage of 2 total SE, least probability of failing): honest ones pass with >= 0.96, half coverage fails
    # with >= 0.99, errors 1.5 times too small (2 SE / 1.5 cover 81.8%) with 0.66 and 0.58, twice too small
    # (68.3%) with 0.97 and 0.92
    powers = {"young_modulus": (0.66, 0.97), "reduced_bending": (0.57, 0.92)}
    for name, allowed in ALLOWED_MISSES.items():
        n = fits[name]
        assert stats.binom.cdf(allowed, n, 0.05) >= 0.95, name
        assert stats.binom.cdf(allowed, n, 0.5) <= 0.01, name
        for coverage, power in zip((stats.norm.cdf(2 / 1.5) * 2 - 1, stats.norm.cdf(1.0) * 2 - 1), powers[name]):
            assert stats.binom.sf(allowed, n, 1 - coverage) >= power, (name, coverage)


@pytest.mark.slow
def test_the_truth_lies_within_two_total_errors_on_images_of_the_independent_model():
    misses, count = {}, 0
    for seed, (point, edge, radius) in enumerate(COVERAGE_CASES):
        start = time.perf_counter()
        seeds = range(500 + SEEDS * seed, 500 + SEEDS * (seed + 1))
        truths, fits, failures = trial_fits(point, seeds, {"edge": edge}, rest_radius_px=radius)
        assert not failures, failures
        count += len(fits)
        for fit in fits:
            for name, truth in truths.items():
                error = fit.value(name) - truth
                print(f"{point} {edge} R0 {radius:g}: {name} z {error / fit.error(name):+.2f}, "
                      f"total z {error / fit.total_error(name):+.2f}")
                misses[name] = misses.get(name, 0) + (abs(error) > 2 * fit.total_error(name))
        print(f"  {time.perf_counter() - start:.1f} s")
    assert count == len(COVERAGE_CASES) * SEEDS
    for name, missed in misses.items():
        assert missed <= ALLOWED_MISSES[name], (name, missed)
