"""Calibrated amplitudes of the extractor's systematic outline error (`fitting.systematic`).

Written by ``python benchmarks/extraction_systematic.py --calibrate --write``; rerun that command
after the extractor changes rather than editing the numbers here.
"""

#: when and on what the calibration ran: 128 dark, 256 rim images
CALIBRATED = "2026-12-17"
EXTRACTOR_COMMIT = "b93c167"
#: rest radii (px) of the calibration images
CALIBRATION_RADII = (40, 60, 100, 150)
#: appearance -> mode -> systematic amplitude (px, outward) of that mode at each radius
MODE_AMPLITUDES = {
    "dark": {
        "uniform": (0.007, 0.005, 0.005, 0.006),
        "contact": (0.005, 0.008, 0.005, 0.001),
        "corner": (0.012, 0.009, 0.004, 0.004),
        "kink": (0.034, 0.021, 0.03, 0.023),
        "upper_cap": (0.003, 0.005, 0.003, 0.001),
        "lower_cap": (0.003, 0.004, 0.003, 0.001),
    },
    "rim": {
        "uniform": (0.007, 0.003, 0.004, 0.004),
        "contact": (0.007, 0.001, 0.002, 0.001),
        "corner": (0.02, 0.039, 0.012, 0.011),
        "kink": (0.063, 0.047, 0.036, 0.028),
        "upper_cap": (0.004, 0.002, 0.001, 0.001),
        "lower_cap": (0.005, 0.001, 0.001, 0.002),
    },
}
