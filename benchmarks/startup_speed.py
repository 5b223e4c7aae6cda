"""How fast the commands answer --help, printed; not a test.

    python benchmarks/startup_speed.py

Each command runs as from the shell (a fresh interpreter per run, through its
console script); the median of 15 runs is printed next to the 0.3 s target.
"""

import shutil
import statistics
import subprocess
import time

COMMANDS = ("capsule-fit", "capsule-solve", "capsule-study")
RUNS = 15
TARGET = 0.3


def median_seconds(command) -> float:
    times = []
    for _ in range(RUNS):
        start = time.perf_counter()
        subprocess.run([command, "--help"], check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main():
    for command in COMMANDS:
        if shutil.which(command) is None:
            print(f"{command}: not installed (pip install .)")
            continue
        print(f"{command} --help: median {median_seconds(command):.3f} s over {RUNS} runs (target <= {TARGET} s)")


if __name__ == "__main__":
    main()
