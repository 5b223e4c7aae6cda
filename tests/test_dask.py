"""capsule-fit --dask: the batch on a dask.distributed cluster (a LocalCluster on loopback here).

Needs the optional extra (`pip install '.[dask]'`, which .ci/run installs); without it the tests skip.
"""

import json
import os
from pathlib import Path

import pytest
from click.testing import CliRunner

pytest.importorskip("distributed")

from capsule_elastometry.cli.fit import main  # noqa: E402
from capsule_elastometry.fitting.distributed import dask_executor  # noqa: E402
from capsule_elastometry.fitting.fit_store import read_fit_store  # noqa: E402

SAMPLES = Path(__file__).resolve().parent.parent / "sample_contours"
IMAGES = [str(SAMPLES / f"{name}.png") for name in ("shell_clean", "membrane_clean")]


def _fit(tmp_path, name, *options):
    out = tmp_path / f"{name}.json"
    result = CliRunner().invoke(main, [*IMAGES, "--sigma", "0.05", "--gamma", "0.01", "--json", str(out), "-q",
                                       *options])
    assert result.exit_code == 0, result.output
    return json.loads(out.read_text())


def test_a_local_cluster_gives_the_serial_results_and_the_client_writes_the_store(tmp_path):
    serial = _fit(tmp_path, "serial", "--jobs", "1")
    store = tmp_path / "fits.h5"
    cluster = _fit(tmp_path, "cluster", "--dask", "local", "--jobs", "2", "--hdf5", str(store))
    # each image is fitted on its own from its own start: the numbers do not depend on where
    assert [dict(r, settings=None) for r in cluster] == [dict(r, settings=None) for r in serial]
    assert sorted(entry["name"] for entry in read_fit_store(store)["entries"]) == sorted(IMAGES)


def _die_once(marker):
    """Kill the worker process the first time (as a crash would), succeed when run again."""
    if not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    return "done"


def test_a_task_whose_worker_dies_is_run_again(tmp_path):
    with dask_executor("local", workers=2) as executor:
        assert executor.submit(_die_once, str(tmp_path / "died")).result(timeout=120) == "done"
