"""Calibrated amplitudes of the extractor's systematic outline error (`fitting.systematic`).

Written by ``python benchmarks/extraction_systematic.py --calibrate --write``; rerun that command
after the extractor changes rather than editing the numbers here.
"""

#: when and on what the calibration ran: 32 dark, 64 rim images
CALIBRATED = "2026-12-16"
EXTRACTOR_COMMIT = "8d6e918"
#: appearance -> mode -> RMS amplitude (px, outward) of that mode in the extraction errors
MODE_AMPLITUDES = {
    "dark": {"uniform": 0.01, "contact": 0.008, "corner": 0.011, "upper_cap": 0.006, "lower_cap": 0.007},
    "rim": {"uniform": 0.007, "contact": 0.009, "corner": 0.014, "upper_cap": 0.008, "lower_cap": 0.007},
}
