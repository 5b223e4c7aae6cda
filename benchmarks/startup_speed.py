"""How fast the commands start and answer, printed; not a test (issue 14's targets beside each).

    python benchmarks/startup_speed.py

Each command runs as from the shell, through its console script (the one next
to this interpreter, not a version manager's shim), after a first run has
filled numba's cache. Two ways are timed (the median of the runs):
- "own interpreter": ``CAPSULE_ELASTOMETRY_SERVER=0``, every run loads the
  libraries itself (the cold start; ~0.9 s of it is the floor that
  ``benchmarks/startup_floor.py`` measures);
- "server": the run is handed to the resident server (``cli/resident.py``) that
  a first run started; the benchmark waits until it listens.

Cases, with their targets: ``--help`` of the three commands (0.3 s);
``capsule-fit`` of one shipped sample, gamma given, end to end (1.0 s); the
imports before a run does any work (0.3 s): the launcher's when a server
answers, the library's of a fit in its own interpreter; ``capsule-solve`` of one
shell (0.5 s). The server is left running (it stops when idle).
"""

import os
import statistics
import subprocess
import sys
import time

SAMPLE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "sample_contours", "shell_clean.png")
BIN = os.path.dirname(sys.executable)
LAUNCHER_IMPORTS = ("import capsule_elastometry.cli.launch, capsule_elastometry.cli.resident as r; "
                    "r.socket_path(r.runtime_directory())")
FIT_IMPORTS = ("import capsule_elastometry.fitting.pipeline, capsule_elastometry.fitting.shape_fit, "
               "capsule_elastometry.contour.extract, capsule_elastometry.shape.solver")
CASES = (
    ("capsule-fit --help", ["capsule-fit", "--help"], 0.3, 15),
    ("capsule-solve --help", ["capsule-solve", "--help"], 0.3, 15),
    ("capsule-study --help", ["capsule-study", "--help"], 0.3, 15),
    ("capsule-fit one image (gamma given)", ["capsule-fit", SAMPLE, "--sigma", "0.05", "--gamma", "0.01", "-q"], 1.0, 7),
    ("capsule-solve one shell", ["capsule-solve", "--model", "shell", "--sigma", "0.5", "--gamma", "0.1", "--young", "1",
                                 "--bending", "1e-3", "-q"], 0.5, 7),
)


def script(command):
    """The console script next to this interpreter, else the name (found on PATH)."""
    path = os.path.join(BIN, command[0])
    return [path if os.path.exists(path) else command[0], *command[1:]]


def median_seconds(command, runs, server) -> float:
    environment = dict(os.environ, CAPSULE_ELASTOMETRY_SERVER="1" if server else "0")
    subprocess.run(command, capture_output=True, env=environment)  # warm numba's and the table's caches
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(command, capture_output=True, env=environment)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def wait_for_server(timeout=120.0) -> bool:
    """Start the server by one run, then wait until it listens."""
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    from capsule_elastometry.cli import resident

    subprocess.run(script(["capsule-fit", "--help"]), capture_output=True,
                   env=dict(os.environ, CAPSULE_ELASTOMETRY_SERVER="1"))
    folder = resident.runtime_directory()
    deadline = time.monotonic() + timeout
    while folder and time.monotonic() < deadline:
        if resident.answers(resident.socket_path(folder)):
            return True
        time.sleep(0.5)
    return False


def main():
    cold = {label: median_seconds(script(command), runs, False) for label, command, _, runs in CASES}
    cold["imports"] = median_seconds([sys.executable, "-c", FIT_IMPORTS], 5, False)
    served = wait_for_server()
    warm = {label: median_seconds(script(command), runs, True) for label, command, _, runs in CASES} if served else {}
    warm["imports"] = median_seconds([sys.executable, "-c", LAUNCHER_IMPORTS], 5, True)
    print(f"{'case':<38s} {'own interpreter':>16s} {'server':>9s}   target")
    for label, _, target, runs in CASES + (("imports", None, 0.3, 5),):
        server = f"{warm[label]:.3f} s" if label in warm else "n/a"
        print(f"{label:<38s} {cold[label]:>14.3f} s {server:>9s}   <= {target} s (median of {runs})")
    if not served:
        print("the resident server did not start (switched off, or no Unix sockets): no 'server' column")


if __name__ == "__main__":
    main()
