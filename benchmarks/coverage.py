"""Are the fit's error bars honest? z-scores over noise realisations at several parameter points; not a test.

    python benchmarks/coverage.py [TRIALS]

At each point (a shell, a gamma-dominated membrane, a thick shell, a membrane at
a large load), TRIALS images (default 60) of the same capsule are drawn by the
independent microscope model (tests/independent/microscope.py: dark edge,
Gaussian PSF 1 px, read noise 4 grey levels, R0 = 100 px), each with its own
noise seed, and fitted with gamma given. For each free modulus it prints the
mean and the standard deviation of z = (value - truth) / stderr; honest error
bars give sd 1.

The verdict uses a two-sided chi-square test of that sd at level 0.01. With 60
trials the acceptance band for the sd is about [0.77, 1.24]: a factor 1.5
miscalibration either way (sd 1.5 or 0.67) falls outside it with probability
>= 0.95 (the power issue 11 asks of its coverage tests; printed per point).
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

from coverage_trials import LEVEL, band, power, z_scores  # noqa: E402

#: (model, sigma/Y, gamma/Y, E_B/(Y R0^2)) of the points, as in tests/test_coverage.py
POINTS = (("shell", 0.5, 0.1, 1e-3), ("membrane", 0.2, 2.0, 0.0), ("shell", 1.0, 0.1, 0.1),
          ("membrane", 1.0, 0.05, 0.0))


def main():
    trials = int(sys.argv[1]) if len(sys.argv) > 1 else 60
    low, high = band(trials)
    print(f"{trials} trials a point: sd of z accepted in [{low:.2f}, {high:.2f}] (two-sided, level {LEVEL}); "
          f"power against sd 1.5: {power(trials, 1.5):.2f}, against sd 1/1.5: {power(trials, 1 / 1.5):.2f}")
    for point in POINTS:
        start = time.perf_counter()
        names, scores, failures = z_scores(point, trials)
        head = f"{point[0]:8s} sigma/Y {point[1]:4.2f} gamma/Y {point[2]:4.2f} E_B/(Y R0^2) {point[3]:6.0e}"
        if scores.size == 0:
            print(f"{head}: no fit of {trials}")
            continue
        parts = []
        for column, name in enumerate(names):
            sd = float(np.std(scores[:, column], ddof=1))
            verdict = "ok" if low <= sd <= high else ("error bars too large" if sd < low else "error bars too small")
            parts.append(f"{name}: mean z {np.mean(scores[:, column]):+.2f}, sd z {sd:.2f} ({verdict})")
        print(f"{head}: " + "; ".join(parts) + f"  [{len(scores)} fits, {len(failures)} failed, "
              f"{time.perf_counter() - start:.0f} s]")


if __name__ == "__main__":
    main()
