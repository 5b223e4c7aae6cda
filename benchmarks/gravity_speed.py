"""Timings of solves with gravity and of asymmetric solves without it (issue 13, part 5), printed; not a test.

    python benchmarks/gravity_speed.py            # the timings (~30 s)
    python benchmarks/gravity_speed.py --checks   # also the slow checks of docs/gravity.md (~1 min)
    python benchmarks/gravity_speed.py --fit      # also the fits of the images of tests/meniscus_cases.py (~30 s)
    python benchmarks/gravity_speed.py --grid     # also a grid of 50 asymmetric solves (~1 min)

Targets of the issue: a shell solve with gravity <= 30 ms, an asymmetric solve
without gravity <= 20 ms, one image fitted with gravity <= 2 s. The cases are dimensionless (R0 = Y_2D = 1, g = 1); the
gravity case has the groups of a 1 mm shell with Y_2D = sigma = 0.05 N/m,
gamma = 0.005 N/m, E_B = 5e-11 N m, water (1000 kg/m^3) below an oil of 745 kg/m^3
and a content of 1255 kg/m^3 under g = 9.81 m/s^2: (R0/L_c)^2 = 0.05, (R0/L_g)^2 = 0.1.

The checks: the approach to the weightless solution over four decades of g, and
the floating rigid sphere against a stiff shell over five densities of its content.
"""

import argparse
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_shape

SHELL = dict(model="shell", sigma=1.0, surface_tension=0.1, young_modulus=1.0, bending_modulus=1e-3)
MEMBRANE = dict(model="membrane", sigma=1.0, surface_tension=0.1, young_modulus=1.0)
#: a capsule heavier than the lower liquid, under g = 1: (R0/L_c)^2 = 0.05, (R0/L_g)^2 = 0.1
HEAVY = dict(gravity=1.0, density_lower=0.1, density_upper=0.05, density_inside=0.15)
REPEATS = 11


def median_ms(parameters, repeats=REPEATS):
    solution = solve_shape(parameters)
    assert solution.success, solution.message
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        solve_shape(parameters)
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times)), solution


def timings():
    for name, kwargs in (("shell E_B=1e-3", SHELL), ("membrane", MEMBRANE)):
        weightless, _ = median_ms(ShapeParameters(**kwargs))
        heavy, solution = median_ms(ShapeParameters(**kwargs, **HEAVY))
        print(f"{name:15s} sigma=1 gamma=0.1 with gravity ((R0/L_c)^2 = 0.05, h_m = {solution.meniscus_depth:.4f} R0):"
              f" median {heavy:7.1f} ms (without gravity {weightless:.1f} ms)")
        for ratio in (2.0, 5.0, 10.0):
            elapsed, _ = median_ms(ShapeParameters(**dict(kwargs, surface_tension=0.1 * ratio), surface_tension_b=0.1),
                                   repeats=5)
            print(f"{'':15s} asymmetric without gravity, gamma_A/gamma_B = {ratio:g}: median {elapsed:7.1f} ms")


#: the grid of asymmetric solves without gravity: (gamma_A, gamma_B) pairs in units of Y_2D, at each sigma those that
#: adsorb (sigma > |gamma_A - gamma_B|)
GRID_TENSIONS = ((0.2, 0.1), (0.1, 0.2), (0.5, 0.1), (0.3, 0.25), (1.0, 0.5))
GRID_SIGMAS = (0.3, 1.0, 2.0)
GRID_MATERIALS = (("shell", 1e-2), ("shell", 1e-3), ("shell", 1e-4), ("membrane", None))


def grid_timings():
    """Median time of each asymmetric solve of a grid over model, E_B, sigma and the two tensions, and its spread."""
    times, ratios = [], []
    for model, bending in GRID_MATERIALS:
        for sigma in GRID_SIGMAS:
            for gamma_a, gamma_b in GRID_TENSIONS:
                if sigma <= abs(gamma_a - gamma_b):
                    continue
                extra = {} if bending is None else {"bending_modulus": bending}
                parameters = ShapeParameters(model=model, sigma=sigma, surface_tension=gamma_a,
                                             surface_tension_b=gamma_b, young_modulus=1.0, **extra)
                elapsed, _ = median_ms(parameters, repeats=3)
                symmetric, _ = median_ms(replace(parameters, surface_tension_b=None), repeats=3)
                times.append(elapsed)
                ratios.append(elapsed / symmetric)
                print(f"  {model:8s} E_B {bending or 0:6.0e} sigma {sigma:3.1f} gamma_A {gamma_a:4.2f} gamma_B "
                      f"{gamma_b:4.2f}: {elapsed:6.1f} ms, {ratios[-1]:4.2f} times the symmetric solve at gamma_A",
                      flush=True)
    times, ratios = np.array(times), np.array(ratios)
    print(f"grid of {times.size} asymmetric solves: median {np.median(times):.1f} ms, 90th percentile "
          f"{np.percentile(times, 90):.1f} ms, largest {times.max():.1f} ms; {np.sum(times <= 20)} within 20 ms; "
          f"against the symmetric solve median {np.median(ratios):.2f} times, largest {ratios.max():.2f}")


def bond_convergence():
    """Changes from the weightless shape against g: slope 1 in log-log (docs/gravity.md section 10)."""
    weightless = solve_shape(ShapeParameters(**MEMBRANE))
    print("approach to the weightless membrane (rho 1, 0.5, 1.5): t, change of cap height above the contact line, "
          "local log-log slope")
    previous = None
    for t in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
        s = solve_shape(ShapeParameters(**MEMBRANE, gravity=t, density_lower=1.0, density_upper=0.5,
                                        density_inside=1.5))
        change = abs(s.height + s.meniscus_depth - weightless.height)
        slope = "" if previous is None else f"{math.log10(previous / change):.4f}"
        print(f"  {t:8.0e} {change:.4e} {slope}")
        previous = change


def floating_spheres():
    """A stiff shell (sigma/Y = 1e-3) against the independent rigid sphere, over the content's density."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from independent.floating_sphere import float_sphere

    ratio = 1e-3
    print("floating sphere (sigma 1, gamma_A 0.6, gamma_B 0.4, rho_A 1, rho_B 0.2, g 1): rho_C, force on the "
          "sphere F/(sigma R0), immersion alpha, differences capsule - sphere in (r_c, h_m, theta, top) / (sigma/Y)")
    for rho_c in (0.0, 0.3, 0.6, 1.1, 1.6):
        sphere = float_sphere(1.0, 1.0, 0.6, 0.4, (1.0, 0.2, rho_c), 1.0)
        s = solve_shape(ShapeParameters("shell", ratio, surface_tension=0.6 * ratio, surface_tension_b=0.4 * ratio,
                                        young_modulus=1.0, bending_modulus=1e-2, gravity=ratio, density_lower=1.0,
                                        density_upper=0.2, density_inside=rho_c))
        if not s.success:
            print(f"  {rho_c:4.1f}: capsule did not converge: {s.message}")
            continue
        force = -2 * math.pi * sphere["contact_radius"] * math.sin(sphere["meniscus_angle"])
        differences = np.array([s.contact_radius - sphere["contact_radius"], s.meniscus_depth - sphere["meniscus_depth"],
                                s.meniscus_angle - sphere["meniscus_angle"], s.height - sphere["top"]]) / ratio
        print(f"  {rho_c:4.1f} {force:+.5f} {sphere['alpha']:.5f} {np.array2string(differences, precision=3)}")


def fits():
    """Extraction and shape fit (sigma given and free) of the three microscope-model images under gravity."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from meniscus_cases import CASES, SHELL, meniscus_image

    from capsule_elastometry.contour import extract_contour
    from capsule_elastometry.fitting.gravity import Gravity
    from capsule_elastometry.fitting.meniscus_tension import fit_meniscus_tension
    from capsule_elastometry.fitting.shape_fit import fit_shape
    from capsule_elastometry.shape import solver

    solves = []
    counted = solver.solve_asymmetric
    solver.solve_asymmetric = lambda *args, **kwargs: solves.append(1) or counted(*args, **kwargs)
    print("fits under gravity (tests/meniscus_cases.py, seed 1): extraction, then the shape fit with sigma given "
          "and free, with its number of solves")
    extract_contour(meniscus_image(next(iter(CASES)), seed=1)[1])  # imports and first calls out of the timings
    for name, (densities, radius_px, _) in CASES.items():
        image = meniscus_image(name, seed=1)[1]
        start = time.perf_counter()
        contour = extract_contour(image)
        extraction = time.perf_counter() - start
        gravity = Gravity(SHELL["gravity"], densities["density_lower"], densities["density_upper"],
                          densities["density_inside"], 1.0 / radius_px)
        alone = fit_meniscus_tension(contour.meniscus, 1.0 / radius_px, SHELL["gravity"], densities["density_lower"],
                                     densities["density_upper"]).surface_tension
        line = f"  {name:17s} extraction {extraction:.2f} s"
        for label, sigma, free in (("given", SHELL["sigma"], False), ("free", alone, True)):
            solves.clear()
            start = time.perf_counter()
            fit_shape(contour, sigma, SHELL["surface_tension"], model="shell", gravity=gravity, sigma_free=free)
            line += f", sigma {label}: fit {time.perf_counter() - start:.2f} s ({len(solves)} solves)"
        print(line)
    solver.solve_asymmetric = counted


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checks", action="store_true", help="also run the slow checks")
    parser.add_argument("--fit", action="store_true", help="also time the fits of three images under gravity")
    parser.add_argument("--grid", action="store_true", help="also time a grid of asymmetric solves (~1 min)")
    arguments = parser.parse_args()
    timings()
    if arguments.grid:
        grid_timings()
    if arguments.fit:
        fits()
    if arguments.checks:
        bond_convergence()
        floating_spheres()


if __name__ == "__main__":
    main()
