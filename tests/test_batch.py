"""The batch runner: any executor gives the serial results, an interrupted batch keeps its work and resumes."""

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from capsule_elastometry.fitting import batch
from capsule_elastometry.fitting.batch import run_batch
from capsule_elastometry.fitting.fit_store import FitStore, read_fit_store
from capsule_elastometry.fitting.pipeline import FitTask

SAMPLES = Path(__file__).resolve().parent.parent / "sample_contours"
NAMES = ("shell_clean", "shell_hard", "membrane_clean", "membrane_hard")


def _tasks(stage="contour"):
    return [FitTask(str(SAMPLES / f"{name}.png"), 0.05, gamma=0.01, stage=stage) for name in NAMES]


def test_any_executor_gives_the_serial_results_in_input_order():
    # a thread pool stands in for any concurrent.futures executor (dask's included):
    # results come back in input order whatever the completion order, with equal records
    serial = run_batch(_tasks())
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = run_batch(_tasks(), pool)
    assert [r.path for r in threaded] == [t.path for t in _tasks()]
    assert [r.record for r in threaded] == [r.record for r in serial]


class Interrupted(Exception):
    pass


def test_an_interrupted_batch_keeps_its_results_and_resumes(tmp_path, monkeypatch):
    path = tmp_path / "batch.h5"
    arrived = []

    def stop_after_two(result):
        arrived.append(result)
        if len(arrived) == 2:
            raise Interrupted  # as Ctrl-C or a killed job would, between two images

    with pytest.raises(Interrupted), FitStore(path) as store:
        run_batch(_tasks(), store=store, on_result=stop_after_two)
    stored = read_fit_store(path)["entries"]
    assert [entry["name"] for entry in stored] == [t.path for t in _tasks()[:2]]
    assert all(entry["arrays"]["contour/x"].size > 100 for entry in stored)

    calls = []
    original = batch.run_task
    monkeypatch.setattr(batch, "run_task", lambda task: calls.append(task.path) or original(task))
    with FitStore(path) as store:
        resumed = run_batch(_tasks(), store=store, resume=True)
    assert calls == [t.path for t in _tasks()[2:]]  # only the two the interruption lost
    assert [r.status for r in resumed] == ["ok"] * 4
    assert resumed[0].record == stored[0]["record"]
    entries = read_fit_store(path)["entries"]
    assert len(entries) == 4 and entries[0]["units"]["contour/x"] == "px"
