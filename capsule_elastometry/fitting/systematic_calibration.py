"""Calibrated amplitudes of the extractor's systematic outline error (`fitting.systematic`).

Written by ``python benchmarks/extraction_systematic.py --calibrate --write``; rerun that command
after the extractor changes rather than editing the numbers here.
"""

#: when and on what the calibration ran: 128 dark, 256 rim images
CALIBRATED = "2026-12-17"
EXTRACTOR_COMMIT = "6f6d1a4"
#: rest radii (px) of the calibration images
CALIBRATION_RADII = (40, 60, 100, 150)
#: appearance -> mode -> systematic amplitude (px, outward) of that mode at each radius
MODE_AMPLITUDES = {
    "dark": {
        "uniform": (0.006, 0.006, 0.005, 0.006),
        "contact": (0.005, 0.007, 0.005, 0.001),
        "corner": (0.005, 0.009, 0.004, 0.004),
        "kink": (0.017, 0.022, 0.02, 0.018),
        "upper_cap": (0.003, 0.005, 0.003, 0.001),
        "lower_cap": (0.003, 0.004, 0.003, 0.001),
    },
    "rim": {
        "uniform": (0.006, 0.003, 0.004, 0.004),
        "contact": (0.009, 0.001, 0.002, 0.001),
        "corner": (0.013, 0.026, 0.008, 0.005),
        "kink": (0.045, 0.03, 0.026, 0.024),
        "upper_cap": (0.006, 0.001, 0.001, 0.001),
        "lower_cap": (0.008, 0.001, 0.001, 0.002),
    },
}
