"""The fit store's cost per frame at 100, 1,000 and (with --large) 10,000 entries, printed; not a test.

Usage: python benchmarks/store_speed.py [--large]

Each case appends N synthetic entries shaped like a full fit's (`_fit_arrays` in
`fitting/pipeline.py` plus the contour, `store_entry` in `fitting/batch.py`:
contour x and y of 3,000 points, model outline and residuals of 400, the fitted
shape's s0, r, z, psi of 300, a 3 x 3 covariance and correlation, a record of
~3 kB of JSON; ~67 kB of arrays) to a fresh store in a temporary folder, which is
deleted after. Printed per case: the mean time of an append over the first and
the last 100 appends (flat if an append costs O(1)), that cost as a fraction of
a ~1 s fit (issue 14's target: <= 5%), the file size per entry, and the time
to read back every record for a resume (`FitStore.entries(arrays=False)`).
The 10,000 case writes ~0.7 GB.
"""

import json
import os
import sys
import tempfile
import time

import numpy as np

from capsule_elastometry.fitting.fit_store import FitStore

FIT_SECONDS = 1.0
WINDOW = 100
ARRAY_SIZES = {"contour/x": 3000, "contour/y": 3000, "model/x": 400, "model/y": 400, "residuals": 400,
               "shape/s0": 300, "shape/r": 300, "shape/z": 300, "shape/psi": 300, "values": 3, "stderr": 3}


def synthetic_entry(index: int, rng) -> dict:
    """One frame's entry: arrays and record of the sizes a full fit stores."""
    arrays = {name: rng.normal(size=size) for name, size in ARRAY_SIZES.items()}
    arrays["covariance"] = arrays["correlation"] = np.eye(3)
    record = {name: {"value": float(rng.normal()), "stderr": 0.01, "unit": "N/m", "fitted": True}
              for name in ("young_modulus", "bending_modulus", "reduced_bending", "surface_tension")}
    record.update(residual_rms_px=0.3, message="converged", warnings=["rim not resolved"] * 3,
                  fit={"history": rng.normal(size=120).tolist()}, source=f"run.avi#frame{index:06d}")
    return {"name": f"run_frame{index:06d}.avi", "key": f"{index:064x}", "status": "ok", "record": record,
            "arrays": arrays, "units": {"contour/x": "px", "contour/y": "px"}}


def measure(count: int, folder: str) -> dict:
    """Append ``count`` entries to a new store; the timings of the first and last `WINDOW` appends."""
    rng = np.random.default_rng(0)
    entries = [synthetic_entry(index, rng) for index in range(WINDOW)]  # reused: building entries is not timed
    path = os.path.join(folder, f"store_{count}.h5")
    times = []
    with FitStore(path, command_line="benchmarks/store_speed.py") as store:
        for index in range(count):
            entry = dict(entries[index % WINDOW], key=f"{index:064x}")
            start = time.perf_counter()
            store.append(entry)
            times.append(time.perf_counter() - start)
    start = time.perf_counter()
    records = FitStore(path).entries(arrays=False)
    read = time.perf_counter() - start
    assert len(records) == count
    size = os.path.getsize(path)
    os.remove(path)
    return {"first": np.mean(times[:WINDOW]), "last": np.mean(times[-WINDOW:]), "size": size / count,
            "read": read, "record_bytes": len(json.dumps(entries[0]["record"]))}


def main(large: bool = False) -> None:
    counts = (100, 1000, 10000) if large else (100, 1000)
    print(f"fit store append, entries of ~{sum(ARRAY_SIZES.values()) * 8 / 1e3:.0f} kB of arrays "
          f"(cost as a fraction of a {FIT_SECONDS:g} s fit; target <= 5%)")
    with tempfile.TemporaryDirectory() as folder:
        for count in counts:
            result = measure(count, folder)
            print(f"{count:6d} entries: first {WINDOW} appends {result['first'] * 1e3:6.2f} ms each, last {WINDOW} "
                  f"{result['last'] * 1e3:6.2f} ms each ({result['last'] / FIT_SECONDS:.2%} of a fit); "
                  f"{result['size'] / 1e3:.0f} kB per entry; every record read back in {result['read']:.2f} s")
    if not large:
        print("(python benchmarks/store_speed.py --large adds 10,000 entries, ~0.7 GB in a temporary folder)")


if __name__ == "__main__":
    main("--large" in sys.argv[1:])
