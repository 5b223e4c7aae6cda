"""Timings of the forward solver (issue 2 targets), printed; not a test.

    python benchmarks/solver_speed.py

Reports, on this machine: the numba compile / cache-load cost of the first solve,
the median of a shell and a membrane solve from scratch (continuation from the
sphere), the median of one step of a sigma continuation, the speed of the
compiled integrator against the scipy DOP853 reference path on the same shape,
and asymmetric solves (gamma_A != gamma_B, contact line at the energy minimum)
in units of the symmetric solve from scratch.
"""

import time

import numpy as np

from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import SolverSettings, solve_shape

SHELL = dict(model="shell", surface_tension=0.1, young_modulus=1.0, bending_modulus=1e-3)
MEMBRANE = dict(model="membrane", surface_tension=0.1, young_modulus=1.0)
REPEATS = 21


def median_ms(function, repeats=REPEATS):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def first_solve():
    start = time.perf_counter()
    solution = solve_shape(ShapeParameters(sigma=0.5, **SHELL))
    assert solution.success, solution.message
    return time.perf_counter() - start


def from_scratch(kwargs, sigma=0.5):
    return median_ms(lambda: solve_shape(ShapeParameters(sigma=sigma, **kwargs)))


def continuation_step(kwargs, step=0.01, count=40):
    """Median time of solve_shape(start=previous) along a sweep sigma = 0.5, 0.51, ..."""
    previous = solve_shape(ShapeParameters(sigma=0.5 - step, **kwargs))
    previous = solve_shape(ShapeParameters(sigma=0.5, **kwargs), start=previous)
    times, iterations = [], []
    for i in range(1, count + 1):
        start = time.perf_counter()
        previous = solve_shape(ShapeParameters(sigma=0.5 + i * step, **kwargs), start=previous)
        times.append(time.perf_counter() - start)
        iterations.append(previous.iterations)
    return 1e3 * float(np.median(times)), float(np.median(iterations))


def integrator_ratio(kwargs):
    """Integration of one converged half contour: compiled vs scipy, same tolerances."""
    solution = solve_shape(ShapeParameters(sigma=0.5, **kwargs))
    problem, x = solution.warm_start.problem, solution.warm_start.outcome.x
    scipy_problem = type(problem)(problem.params, SolverSettings(integrator="scipy"), problem.n_segments)
    compiled = median_ms(lambda: problem.evaluate(x))
    reference = median_ms(lambda: scipy_problem.evaluate(x), repeats=3)
    return compiled, reference


def asymmetric(kwargs, gamma_a, gamma_b, repeats=5):
    """Median time of an asymmetric solve (from gamma_A = gamma_B and the sphere)."""
    parameters = ShapeParameters(sigma=1.0, **dict(kwargs, surface_tension=gamma_a), surface_tension_b=gamma_b)
    solution = solve_shape(parameters)
    assert solution.success, solution.message
    return median_ms(lambda: solve_shape(parameters), repeats)


def main():
    print(f"first solve in this process (numba cache load or compile): {first_solve():.2f} s")
    for name, kwargs in (("shell E_B=1e-3", SHELL), ("membrane", MEMBRANE)):
        print(f"{name:15s} sigma=0.5 gamma=0.1: from scratch median {from_scratch(kwargs):7.2f} ms")
        step_ms, step_iterations = continuation_step(kwargs)
        print(f"{'':15s} continuation step (dsigma = 0.01) median {step_ms:7.2f} ms "
              f"({step_iterations:.0f} quasi-Newton iterations)")
        compiled, reference = integrator_ratio(kwargs)
        print(f"{'':15s} one residual evaluation: compiled {compiled:.3f} ms, scipy DOP853 {reference:.1f} ms "
              f"-> {reference / compiled:.0f}x")
        symmetric = from_scratch(kwargs, sigma=1.0)  # the same load, gamma_A = gamma_B = 0.1
        for gamma_a in (0.2, 0.5, 1.0):
            elapsed = asymmetric(kwargs, gamma_a, 0.1)
            print(f"{'':15s} asymmetric sigma=1 gamma_A/gamma_B={gamma_a / 0.1:g}: median {elapsed:7.1f} ms "
                  f"= {elapsed / symmetric:.0f} symmetric solves at sigma=1 ({symmetric:.1f} ms)")


if __name__ == "__main__":
    main()
