"""Calibrated amplitudes of the extractor's systematic outline error (`fitting.systematic`).

Written by ``python benchmarks/extraction_systematic.py --calibrate --write``; rerun that command
after the extractor changes rather than editing the numbers here.
"""

#: when and on what the calibration ran: 128 dark, 256 rim images
CALIBRATED = "2026-12-17"
EXTRACTOR_COMMIT = "5e9df8a"
#: rest radii (px) of the calibration images
CALIBRATION_RADII = (40, 60, 100, 150)
#: appearance -> mode -> systematic amplitude (px, outward) of that mode at each radius
MODE_AMPLITUDES = {
    "dark": {
        "uniform": (0.006, 0.006, 0.005, 0.006),
        "contact": (0.005, 0.007, 0.005, 0.001),
        "corner": (0.005, 0.009, 0.004, 0.004),
        "kink": (0.017, 0.024, 0.02, 0.018),
        "upper_cap": (0.003, 0.005, 0.003, 0.001),
        "lower_cap": (0.003, 0.004, 0.003, 0.001),
    },
    "rim": {
        "uniform": (0.006, 0.004, 0.004, 0.004),
        "contact": (0.008, 0.001, 0.002, 0.001),
        "corner": (0.021, 0.027, 0.011, 0.01),
        "kink": (0.071, 0.056, 0.033, 0.025),
        "upper_cap": (0.005, 0.002, 0.001, 0.001),
        "lower_cap": (0.007, 0.001, 0.001, 0.002),
    },
}
