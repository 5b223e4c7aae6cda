"""The extractor's systematic error in the fit's error bars: its calibration, and a coverage check.

Usage: python benchmarks/extraction_systematic.py [--calibrate [--write]] [--coverage] [--seeds N] [--radii R,R,...]

Both parts use images of the independent microscope model (tests/independent/microscope.py).

--calibrate: for every shape (a shell and a membrane, those of benchmarks/extraction_accuracy.py),
edge profile (dark, rim 4 and 12 px, band, Gaussian band, halo), point-spread function (Gaussian
of sd 1 and 1.5 px, a 3 px defocus disk, an Airy pattern) and camera (shot noise, or read noise
of 4 grey levels), at each rest radius of `RADII` (40, 60, 100 and 150 px), it extracts the
outline and splits its error (the signed distance of every point from the truth polygon, px, +
outward) into the displacement modes of `capsule_elastometry.fitting.systematic` by least
squares, and so it does on each image's noise-free twin (an ideal 16-bit camera). A shell's contact
curves are rounded as its true shape is, as `capsule-fit` extracts a shell the second time (with
its first fit's shape: `fitting.contact_rounding`); a membrane's are kinked. Per appearance
the extractor reports and per radius, the amplitude of a mode is the RMS over those images of its
amplitude on the twin plus the mean shift noise adds to it (the twins' mean and spread both count;
the noise's own scatter is in the fit's standard errors: `systematic_amplitudes`). It prints them
as the module `fitting/systematic_calibration.py` holds them; --write rewrites that module
(atomically), the one step of a recalibration after the extractor changed. About 8 minutes on a
busy 2-core machine.

--coverage (the default when neither is given): over images of three parameter points (a shell,
a gamma-dominated membrane, a thick shell; gamma given), six edge profiles, two cameras, --seeds
noise seeds each (default 2) and the rest radii of --radii (default 40, 60 and 100 px: 72 images
each), it fits every image and counts, per modulus and radius, the fits whose truth lies within
2 total standard errors (stderr and systematic in quadrature) and, for comparison, within 2
standard errors alone; each shell is extracted and fitted again with its first fit's contact
rounding, as `capsule-fit` does (tests/coverage_trials.py). Target (issue 10, part 4): >= 90 % for
each modulus, here at each radius.
About 6 minutes; an image whose extraction and fit take longer than --fit-timeout seconds counts
as failed (the extractor takes minutes on a few images).
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))
sys.path.insert(0, HERE)

from coverage_trials import trial_fits  # noqa: E402
from extraction_accuracy import (CAMERA, EDGES, SHAPES, Extractor, extractor_version, image_size,  # noqa: E402
                                 shell_rounding, truth_solution)
from independent.microscope import microscope_image, signed_distance  # noqa: E402

from capsule_elastometry.fitting import systematic, systematic_calibration  # noqa: E402
from capsule_elastometry.io.atomic import write_atomically  # noqa: E402

#: point-spread functions of the calibration: two blurs, defocus and diffraction
PSFS = {"gauss1": ("gaussian", 1.0), "gauss1.5": ("gaussian", 1.5), "disk3": ("disk", 3.0),
        "airy2.5": ("airy", 2.5)}
CAMERAS = {"shot": CAMERA, "read4": dict(bits=8, read_noise=4.0)}
#: (model, sigma/Y, gamma/Y, E_B/(Y R0^2)) of the coverage check, as in tests/test_coverage.py
POINTS = (("shell", 0.5, 0.1, 1e-3), ("membrane", 0.2, 2.0, 0.0), ("shell", 1.0, 0.1, 0.1))
COVERAGE_EDGES = ("dark", "rim4", "rim12", "band6", "gauss2", "halo")
#: rest radii (px) of the calibration: the issue's least, and on up to where the px errors stop changing
RADII = (40, 60, 100, 150)
#: rest radii (px) of the coverage check
COVERAGE_RADII = (40, 60, 100)
#: the camera of the calibration images' noise-free twins: an ideal 16-bit one (rounding only)
NOISE_FREE = dict(bits=16)
#: modes whose amplitude keeps the noise: the kink band is the contact fits' curve, whose points share the
#: noise of one fit over 12 px, not the edge points' correlation that the standard errors assume (without it,
#: two seeds of one dark shell at R0 = 60 px lay 3.4 standard errors below and 4.8 above the truth in E_B and
#: Y_2D, and E_B's coverage there was 85%)
WITH_NOISE = ("kink",)
#: px: the table's unit, and the least amplitude it holds (a mode measured at 0 is not known to be exact)
LEAST_AMPLITUDE = 0.001
TARGET = 0.90
MODULE = os.path.join(HERE, "..", "capsule_elastometry", "fitting", "systematic_calibration.py")


def mode_amplitudes_of(result, truth):
    """Least-squares amplitudes (px) of the displacement modes in one extraction's outline error."""
    points = np.column_stack([result["outline_x"], result["outline_y"]])
    outward = -signed_distance(truth["outline"], points)[0]
    patterns = systematic.mode_patterns(points[:, 0], points[:, 1], truth["centre"],
                                        math.atan(truth["interface_slope"]))
    return np.linalg.lstsq(patterns, outward, rcond=None)[0]


def calibration_images():
    """(label, shape, R0 px, microscope options) of every calibration image."""
    cases = []
    for radius in RADII:
        for shape in SHAPES:
            for edge in EDGES:
                for psf in PSFS:
                    for camera in CAMERAS:
                        options = dict(edge=EDGES[edge], psf=PSFS[psf], camera=CAMERAS[camera], seed=len(cases))
                        cases.append((f"{shape:<9}{radius:>4} {edge:<7}{psf:<9}{camera:<7}", shape, radius, options))
    return cases


def calibrate(timeout):
    """Mode amplitudes of every calibration image and of its noise-free twin, by appearance and radius:
    {appearance: {radius: array (images, 2, modes)}} (the image's, then its twin's)."""
    solutions = {name: truth_solution(parameters) for name, parameters in SHAPES.items()}
    print(f"{'shape':<9}{'R0':>4} {'edge':<7}{'psf':<9}{'camera':<7}{'appearance':<11}"
          + "".join(f"{mode:>9}" for mode in systematic.MODES) + "  (px, + outward) | the noise-free twin's")
    roundings = {(shape, radius): shell_rounding(shape, solutions[shape], radius)
                 for shape in SHAPES for radius in RADII}
    extract, found, twins = Extractor(timeout), {}, {}
    try:
        for label, shape, radius, options in calibration_images():
            twin = label.rsplit(maxsplit=1)[0]  # the twin is the same image without noise, whatever the camera
            rounding = roundings[shape, radius]
            if twin not in twins:
                twins[twin] = _extracted_amplitudes(extract, solutions[shape], radius, dict(options, camera=NOISE_FREE),
                                                    rounding)
            result, amplitudes = _extracted_amplitudes(extract, solutions[shape], radius, options, rounding)
            failed = next((each for each in (result, twins[twin][0]) if not each["success"]), None)
            if failed is not None:
                print(f"{label}failed: {failed['message'][:80]}")
                continue
            pair = np.array([amplitudes, twins[twin][1]])
            found.setdefault(result["appearance"], {}).setdefault(radius, []).append(pair)
            print(f"{label}{result['appearance']:<11}" + "".join(f"{a:+9.3f}" for a in pair[0]) + " |"
                  + "".join(f"{a:+7.3f}" for a in pair[1]), flush=True)
    finally:
        extract.close()
    return {appearance: {radius: np.array(rows) for radius, rows in by_radius.items()}
            for appearance, by_radius in found.items()}


def _extracted_amplitudes(extract, solution, radius, options, rounding):
    """(the extraction's result, its mode amplitudes or None) of one microscope image of ``solution``, its contact
    curves rounded with ``rounding`` px."""
    contour = solution.contour
    image, truth = microscope_image(contour.r, contour.z, outline_psi=contour.psi, rest_radius_px=radius,
                                    size=image_size(solution, radius), **options)
    try:
        result = extract(image, rounding)
    except TimeoutError as error:
        result = dict(success=False, message=str(error))
    return result, (mode_amplitudes_of(result, truth) if result["success"] else None)


def systematic_amplitudes(pairs):
    """Each mode's systematic amplitude (px) from (image, noise-free twin) amplitude pairs, shape (images, 2, modes).

    The RMS over the images of the twin's amplitude plus the mean shift that noise adds to it: the edge
    points' noise is in the fit's standard errors already. Counted in full, it made the total errors at R0 =
    100 px twice the errors' scatter. The modes of `WITH_NOISE` keep it (the RMS of the image's amplitudes).
    """
    shift = np.mean(pairs[:, 0] - pairs[:, 1], axis=0)
    without = np.sqrt(np.mean((pairs[:, 1] + shift) ** 2, axis=0))
    keeping = np.array([mode in WITH_NOISE for mode in systematic.MODES])
    return np.where(keeping, np.sqrt(np.mean(pairs[:, 0] ** 2, axis=0)), without)


def calibration_module(found, commit):
    """The text of `fitting/systematic_calibration.py` for the measured amplitudes."""
    for appearance, by_radius in found.items():
        if set(by_radius) != set(RADII):
            raise RuntimeError(f"no {appearance} image was extracted at R0 = {sorted(set(RADII) - set(by_radius))} px")
    amplitudes = {appearance: {radius: systematic_amplitudes(by_radius[radius]) for radius in RADII}
                  for appearance, by_radius in found.items()}
    table = {appearance: {mode: tuple(max(round(float(by_radius[radius][column]), 3), LEAST_AMPLITUDE)
                                      for radius in RADII)
                          for column, mode in enumerate(systematic.MODES)}
             for appearance, by_radius in amplitudes.items()}
    counts = ", ".join(f"{sum(map(len, by_radius.values()))} {appearance}" for appearance, by_radius in found.items())
    lines = ['"""Calibrated amplitudes of the extractor\'s systematic outline error (`fitting.systematic`).',
             "",
             "Written by ``python benchmarks/extraction_systematic.py --calibrate --write``; rerun that command",
             "after the extractor changes rather than editing the numbers here.",
             '"""',
             "",
             f"#: when and on what the calibration ran: {counts} images",
             f'CALIBRATED = "{datetime.date.today().isoformat()}"',
             f'EXTRACTOR_COMMIT = "{commit}"',
             "#: rest radii (px) of the calibration images",
             f"CALIBRATION_RADII = {RADII}",
             "#: appearance -> mode -> systematic amplitude (px, outward) of that mode at each radius",
             "MODE_AMPLITUDES = {"]
    for appearance, row in table.items():
        modes = [f'        "{mode}": {values},' for mode, values in row.items()]
        lines += [f'    "{appearance}": {{', *modes, "    },"]
    return "\n".join(lines + ["}", ""])


def run_calibration(write, timeout):
    """Calibrate: the amplitudes of every image, their statistics per appearance, the module's text (and write it)."""
    start = time.perf_counter()
    commit = extractor_version()
    print(f"extractor at commit {commit}\n")
    found = calibrate(timeout)
    text = calibration_module(found, commit)
    print("\nper appearance and radius, mean and sd of each mode's amplitude (px), with noise and without:")
    for appearance, by_radius in found.items():
        for radius, rows in sorted(by_radius.items()):
            print(f"  {appearance:<6} R0 {radius:>3} ({len(rows)} images): " + "; ".join(
                f"{mode} {rows[:, 0, c].mean():+.3f} sd {rows[:, 0, c].std():.3f} / {rows[:, 1, c].mean():+.3f} sd "
                f"{rows[:, 1, c].std():.3f}" for c, mode in enumerate(systematic.MODES)))
    print(f"\nthe constants ({time.perf_counter() - start:.0f} s):\n\n{text}")
    if write:
        def save(path):
            with open(path, "w") as handle:
                handle.write(text)

        write_atomically(MODULE, save)
        print(f"wrote {os.path.normpath(MODULE)}")


def coverage_cases(seeds, radii):
    """(point, image options, R0 px, seeds, label) of every case of the coverage check."""
    cases = []
    for radius in radii:
        for point in POINTS:
            for edge in COVERAGE_EDGES:
                for camera in CAMERAS:
                    first = 1000 + seeds * len(cases)
                    cases.append((point, dict(edge=EDGES[edge], camera=CAMERAS[camera]), radius,
                                  range(first, first + seeds), f"{edge}/{camera}"))
    return cases


def fitted_errors(point, seed, options, radius):
    """Worker: per free modulus (name, value - truth, stderr, total error) of one image's fit, or a failure message."""
    truths, fits, failed = trial_fits(point, [seed], options, rest_radius_px=radius)
    if failed:
        return failed[0]
    return [(name, fits[0].value(name) - truth, fits[0].error(name), fits[0].total_error(name))
            for name, truth in truths.items()]


def coverage(seeds, radii, timeout):
    """Fit every coverage image, printing its z-scores; per (modulus, radius) (within 2 total SE, within 2 SE) of
    each fit, and the failures."""
    covered, failures, work = {}, [], Extractor(timeout, fitted_errors)
    try:
        for point, options, radius, seed_range, label in coverage_cases(seeds, radii):
            for seed in seed_range:
                try:
                    result = work(point, seed, options, radius)
                except TimeoutError as error:
                    result = str(error)
                if isinstance(result, str):
                    failures.append(f"{point[0]} R0 {radius:g} {label} seed {seed}: {result}")
                    continue
                parts = []
                for name, error, stderr, total in result:
                    covered.setdefault((name, radius), []).append((abs(error) <= 2 * total, abs(error) <= 2 * stderr))
                    parts.append(f"{name} z {error / stderr:+6.2f}, total z {error / total:+6.2f}")
                print(f"{point[0]:<8} sigma/Y {point[1]:4.2f} R0 {radius:>3g} {label:<13} " + "; ".join(parts),
                      flush=True)
    finally:
        work.close()
    return covered, failures


def run_coverage(seeds, radii, timeout):
    """The coverage check: each fit's z-scores, then the pass rates per modulus and radius."""
    start = time.perf_counter()
    print(f"calibration of {systematic_calibration.CALIBRATED} (extractor {systematic_calibration.EXTRACTOR_COMMIT},"
          f" R0 = {systematic_calibration.CALIBRATION_RADII} px): {systematic_calibration.MODE_AMPLITUDES}\n")
    covered, failures = coverage(seeds, radii, timeout)
    elapsed = time.perf_counter() - start
    fits = sum(len(rows) for (name, _), rows in covered.items() if name == "young_modulus")
    print(f"\n{fits} fits, {len(failures)} failed ({elapsed:.0f} s)")
    for failure in failures:
        print(f"  failed: {failure[:110]}")
    for (name, radius), rows in covered.items():
        total, alone = np.mean([r[0] for r in rows]), np.mean([r[1] for r in rows])
        verdict = "meets" if total >= TARGET else "misses"
        print(f"{name} at R0 = {radius:g} px: truth within 2 total standard errors in {total:.1%} of {len(rows)} fits "
              f"({verdict} the target {TARGET:.0%}); within 2 standard errors alone in {alone:.1%}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calibrate", action="store_true", help="measure the mode amplitudes")
    parser.add_argument("--write", action="store_true", help="with --calibrate: rewrite systematic_calibration.py")
    parser.add_argument("--coverage", action="store_true", help="the coverage check (default)")
    parser.add_argument("--seeds", type=int, default=2, help="noise seeds per coverage case (36 cases per radius)")
    parser.add_argument("--radii", default=",".join(map(str, COVERAGE_RADII)),
                        help="rest radii of the coverage check, px (comma-separated)")
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds before an extraction counts as failed")
    parser.add_argument("--fit-timeout", type=float, default=90.0,
                        help="seconds before a coverage image (render, extraction, fit) counts as failed")
    args = parser.parse_args(argv)
    if args.calibrate:
        run_calibration(args.write, args.timeout)
    if args.coverage or not args.calibrate:
        run_coverage(args.seeds, [float(radius) for radius in args.radii.split(",")], args.fit_timeout)


if __name__ == "__main__":
    main()
