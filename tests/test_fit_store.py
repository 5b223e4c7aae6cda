"""The crash-safe HDF5 fit store: round trip, summary, replacement, resume and crash safety."""

import hashlib
import math
import os

import h5py
import numpy as np
import pytest

from capsule_elastometry import __version__
from capsule_elastometry.fitting import fit_store
from capsule_elastometry.fitting.fit_store import FORMAT, FitStore, file_hash, read_fit_store


def make_entry(key, status="ok", young=2.5, residual=0.4):
    """One image's entry with nested, None and NaN record values and nested array names."""
    return {
        "name": f"images/{key}.png",
        "key": key,
        "status": status,
        "record": {
            "young_modulus": {"value": young, "stderr": 0.1, "unit": "N/m"},
            "bending_modulus": {"value": None, "stderr": None},
            "surface_tension": {"value": float("nan"), "stderr": 0.01},
            "residual_rms_px": residual,
            "warnings": ["rim not resolved"],
            "fit": {"iterations": 7, "converged": True, "history": [1.0, 0.5, float("inf")]},
        },
        "arrays": {
            "contour/x": np.linspace(0.0, 1.0, 5),
            "contour/z": np.arange(5, dtype=np.int32),
            "model/x": np.array([0.5, 0.25]),
            "covariance": np.array([[1.0, 0.2], [0.2, 3.0]]),
        },
        "units": {"contour/x": "px", "covariance": "1"},
    }


def test_round_trip_of_two_entries(tmp_path):
    path = tmp_path / "fits.h5"
    store = FitStore(path, command_line="capsule-fit a.png b.png", settings={"model": "shell", "tol": 1e-6})
    first, second = make_entry("a"), make_entry("b", status="not_converged", young=3.0)
    store.append(first)
    store.append(second)

    stored = read_fit_store(path)
    assert [entry["key"] for entry in stored["entries"]] == ["a", "b"]
    for given, read in zip((first, second), stored["entries"]):
        assert (read["name"], read["key"], read["status"]) == (given["name"], given["key"], given["status"])
        assert set(read["arrays"]) == set(given["arrays"])
        for name, array in given["arrays"].items():
            np.testing.assert_array_equal(read["arrays"][name], array)
            assert read["arrays"][name].dtype == array.dtype
        assert read["units"] == given["units"]
    record = stored["entries"][1]["record"]
    assert record["young_modulus"] == {"value": 3.0, "stderr": 0.1, "unit": "N/m"}
    assert record["bending_modulus"] == {"value": None, "stderr": None}
    assert record["surface_tension"]["value"] is None
    assert record["fit"] == {"iterations": 7, "converged": True, "history": [1.0, 0.5, None]}
    assert record["warnings"] == ["rim not resolved"]
    assert stored["entries"][0]["arrays"]["covariance"].shape == (2, 2)

    attrs = stored["attrs"]
    assert attrs["format"] == FORMAT and attrs["format_version"] == 1
    assert attrs["software"] == "capsule-elastometry" and attrs["software_version"] == __version__
    assert attrs["command_line"] == "capsule-fit a.png b.png"
    assert attrs["settings"] == '{"model": "shell", "tol": 1e-06}'
    assert attrs["created"].endswith("+00:00") and attrs["modified"] >= attrs["created"]


def test_nested_array_names_are_subgroups_in_the_file(tmp_path):
    path = tmp_path / "fits.h5"
    FitStore(path).append(make_entry("a"))
    with h5py.File(path, "r") as file:
        entry = file["entries/000000"]
        assert isinstance(entry["contour"], h5py.Group)
        assert entry["contour/x"].attrs["units"] == "px"
        assert "units" not in entry["model/x"].attrs


def test_summary_columns(tmp_path):
    path = tmp_path / "fits.h5"
    store = FitStore(path)
    store.append(make_entry("a", young=2.5, residual=0.4))
    store.append({"name": "b.png", "key": "b", "status": "failed", "record": {"error": "no contour"},
                  "arrays": {}})

    summary = read_fit_store(path)["summary"]
    assert list(summary["name"]) == ["images/a.png", "b.png"]
    assert list(summary["key"]) == ["a", "b"]
    assert list(summary["status"]) == ["ok", "failed"]
    np.testing.assert_array_equal(summary["young_modulus"], [2.5, np.nan])
    np.testing.assert_array_equal(summary["young_modulus_stderr"], [0.1, np.nan])
    np.testing.assert_array_equal(summary["bending_modulus"], [np.nan, np.nan])
    np.testing.assert_array_equal(summary["surface_tension"], [np.nan, np.nan])
    np.testing.assert_array_equal(summary["surface_tension_stderr"], [0.01, np.nan])
    np.testing.assert_array_equal(summary["residual_rms_px"], [0.4, np.nan])
    assert all(len(column) == 2 for column in summary.values())
    with h5py.File(path, "r") as file:
        np.testing.assert_array_equal(file["summary/young_modulus"][:], [2.5, np.nan])


def test_same_key_replaces_entry_in_its_slot(tmp_path):
    path = tmp_path / "fits.h5"
    store = FitStore(path)
    store.append(make_entry("a", status="failed", young=1.0))
    store.append(make_entry("b", young=2.0))
    store.append(make_entry("a", status="ok", young=5.0))

    assert len(store) == 2
    stored = read_fit_store(path)
    assert [(entry["key"], entry["status"]) for entry in stored["entries"]] == [("a", "ok"), ("b", "ok")]
    assert stored["entries"][0]["record"]["young_modulus"]["value"] == 5.0
    np.testing.assert_array_equal(stored["summary"]["young_modulus"], [5.0, 2.0])
    assert list(stored["summary"]["status"]) == ["ok", "ok"]


def test_completed_excludes_failed(tmp_path):
    store = FitStore(tmp_path / "fits.h5")
    assert store.completed() == set() and len(store) == 0
    store.append(make_entry("a", status="ok"))
    store.append(make_entry("b", status="not_converged"))
    store.append(make_entry("c", status="failed"))
    assert store.completed() == {"a", "b"}
    assert len(store) == 3


def test_reopened_store_keeps_entries_and_records_both_command_lines(tmp_path):
    path = tmp_path / "fits.h5"
    FitStore(path, command_line="capsule-fit --first", settings={"run": 1}).append(make_entry("a"))
    created = read_fit_store(path)["attrs"]["created"]

    reopened = FitStore(path, command_line="capsule-fit --resume", settings={"run": 2})
    assert reopened.completed() == {"a"}
    reopened.append(make_entry("b"))

    stored = read_fit_store(path)
    assert [entry["key"] for entry in stored["entries"]] == ["a", "b"]
    assert stored["attrs"]["command_line"] == "capsule-fit --resume"
    assert stored["attrs"]["command_lines"] == '["capsule-fit --first", "capsule-fit --resume"]'
    assert stored["attrs"]["settings"] == '{"run": 2}'
    assert stored["attrs"]["created"] == created


def test_non_store_files_raise_value_error(tmp_path):
    other_hdf5 = tmp_path / "other.h5"
    with h5py.File(other_hdf5, "w") as file:
        file.attrs["software"] = "something else"
    text = tmp_path / "notes.txt"
    text.write_text("not hdf5\n")
    for path in (other_hdf5, text):
        with pytest.raises(ValueError, match=f"{path.name} is not a capsule-elastometry fit store"):
            FitStore(path)
        with pytest.raises(ValueError, match="not a capsule-elastometry fit store"):
            read_fit_store(path)


def test_crash_during_append_leaves_previous_file(tmp_path, monkeypatch):
    path = tmp_path / "fits.h5"
    store = FitStore(path)
    store.append(make_entry("a"))
    before = path.read_bytes()

    written = []

    def crash_after_entry(summary, index, entry):
        written.append(index)  # the entry group of the copy is already written
        raise RuntimeError("simulated crash")

    monkeypatch.setattr(fit_store, "_write_summary_row", crash_after_entry)
    with pytest.raises(RuntimeError, match="simulated crash"):
        store.append(make_entry("b"))

    assert written == [1]
    assert path.read_bytes() == before
    assert [entry["key"] for entry in read_fit_store(path)["entries"]] == ["a"]
    assert os.listdir(tmp_path) == ["fits.h5"]


def test_crash_during_first_append_creates_no_file(tmp_path, monkeypatch):
    def crash(*args):
        raise RuntimeError("simulated crash")

    monkeypatch.setattr(fit_store, "_write_entry", crash)
    with pytest.raises(RuntimeError):
        FitStore(tmp_path / "fits.h5").append(make_entry("a"))
    assert os.listdir(tmp_path) == []


def test_file_hash_is_sha256_of_the_bytes(tmp_path, monkeypatch):
    monkeypatch.setattr(fit_store, "_CHUNK_BYTES", 7)  # several chunks
    path = tmp_path / "data.bin"
    content = bytes(range(256)) * 3
    path.write_bytes(content)
    assert file_hash(path) == hashlib.sha256(content).hexdigest()


@pytest.mark.parametrize("change", [
    {"status": "weird"},
    {"key": ""},
    {"name": None},
    {"arrays": {"labels": np.array(["a", "b"])}},
    {"arrays": {"contour": np.zeros(2), "contour/x": np.zeros(2)}},
    {"units": {"missing": "px"}},
    {"record": {"when": object()}},
])
def test_bad_entry_raises_value_error_and_writes_nothing(tmp_path, change):
    path = tmp_path / "fits.h5"
    store = FitStore(path)
    store.append(make_entry("a"))
    before = path.read_bytes()
    with pytest.raises(ValueError):
        store.append(make_entry("b") | change)
    assert path.read_bytes() == before


def test_record_nan_is_stored_as_json_null(tmp_path):
    path = tmp_path / "fits.h5"
    FitStore(path).append(make_entry("a"))
    with h5py.File(path, "r") as file:
        text = file["entries/000000"].attrs["record"]
    assert "NaN" not in text and "Infinity" not in text
    assert math.isnan(read_fit_store(path)["summary"]["surface_tension"][0])
