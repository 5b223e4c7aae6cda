"""The HDF5 fit store: round trip, summary, replacement, resume, crash safety, live reading and its O(1) append."""

import hashlib
import json
import math
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from capsule_elastometry import __version__
from capsule_elastometry.fitting import _store_layout, fit_store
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
    first, second = make_entry("a"), make_entry("b", status="not_converged", young=3.0)
    with FitStore(path, command_line="capsule-fit a.png b.png", settings={"model": "shell", "tol": 1e-6}) as store:
        store.append(first)
        store.append(second)

    stored = read_fit_store(path)
    assert [entry["key"] for entry in stored["entries"]] == ["a", "b"]
    for given, read in zip((first, second), stored["entries"]):
        assert (read["name"], read["key"], read["status"]) == (given["name"], given["key"], given["status"])
        assert list(read["arrays"]) == list(given["arrays"])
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
    assert attrs["format"] == FORMAT and attrs["format_version"] == 2
    assert attrs["software"] == "capsule-elastometry" and attrs["software_version"] == __version__
    assert attrs["command_line"] == "capsule-fit a.png b.png"
    assert attrs["settings"] == '{"model": "shell", "tol": 1e-06}'
    assert attrs["created"].endswith("+00:00") and attrs["modified"] >= attrs["created"]


def test_every_dtype_kind_and_shape_round_trips(tmp_path):
    path = tmp_path / "fits.h5"
    arrays = {"flags": np.array([True, False]), "counts": np.arange(3, dtype=np.uint16),
              "half": np.array([0.5], dtype=np.float16), "waves": np.array([1 + 2j], dtype=np.complex64),
              "scalar": np.float64(7.0), "empty": np.zeros((0, 3)), "big": np.array([2**63 + 1], dtype=np.uint64)}
    with FitStore(path) as store:
        store.append(make_entry("a") | {"arrays": {}, "units": {}})  # a failed image's entry has no arrays
        store.append(make_entry("b") | {"arrays": arrays, "units": {}})
    read = read_fit_store(path)["entries"]
    assert read[0]["arrays"] == {}
    for name, array in arrays.items():
        assert read[1]["arrays"][name].dtype == array.dtype and read[1]["arrays"][name].shape == np.shape(array)
        np.testing.assert_array_equal(read[1]["arrays"][name], array)


def test_summary_columns(tmp_path):
    path = tmp_path / "fits.h5"
    with FitStore(path) as store:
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
        assert list(file["summary/status"][:]) == [b"ok", b"failed"]
        assert list(file["summary/row"][:]) == [0, 1]


def test_the_documented_h5py_recipe_reads_a_row(tmp_path):
    path = tmp_path / "fits.h5"
    with FitStore(path) as store:
        store.append(make_entry("a"))
        store.append(make_entry("b", young=3.0))
    i = 1
    with h5py.File(path, "r", swmr=True) as f:  # the recipe of fit_store's docstring
        def text(field):
            start, stop = f[f"rows/{field}/bounds"][i]
            return f[f"rows/{field}/utf8"][start:stop].tobytes().decode()
        place = json.loads(text("arrays"))["contour/x"]
        size = math.prod(place["shape"])
        x = f[place["dataset"]][place["start"]:place["start"] + size].reshape(place["shape"])
        assert f["rows/count"][()] == 2 and text("key") == "b"
        assert json.loads(text("record"))["young_modulus"]["value"] == 3.0
    np.testing.assert_array_equal(x, make_entry("b")["arrays"]["contour/x"])
    assert place["units"] == "px"


def test_same_key_replaces_entry_for_readers(tmp_path):
    path = tmp_path / "fits.h5"
    with FitStore(path) as store:
        store.append(make_entry("a", status="failed", young=1.0))
        store.append(make_entry("b", young=2.0))
        assert store.completed() == {"b"}
        store.append(make_entry("a", status="ok", young=5.0))
        assert len(store) == 2 and store.completed() == {"a", "b"}

    stored = read_fit_store(path)
    assert [(entry["key"], entry["status"]) for entry in stored["entries"]] == [("a", "ok"), ("b", "ok")]
    assert stored["entries"][0]["record"]["young_modulus"]["value"] == 5.0
    np.testing.assert_array_equal(stored["summary"]["young_modulus"], [5.0, 2.0])
    assert list(stored["summary"]["status"]) == ["ok", "ok"]
    with h5py.File(path, "r") as file:  # the summary slot of "a" is overwritten in place
        np.testing.assert_array_equal(file["summary/young_modulus"][:], [5.0, 2.0])
        assert list(file["summary/row"][:]) == [2, 1]


def test_completed_excludes_failed(tmp_path):
    with FitStore(tmp_path / "fits.h5") as store:
        assert store.completed() == set() and len(store) == 0 and store.entries() == []
        store.append(make_entry("a", status="ok"))
        store.append(make_entry("b", status="not_converged"))
        store.append(make_entry("c", status="failed"))
        assert store.completed() == {"a", "b"}
        assert len(store) == 3


def test_one_writer_per_file_in_a_process(tmp_path):
    path = tmp_path / "fits.h5"
    first = FitStore(path)
    first.append(make_entry("a"))
    with pytest.raises(BlockingIOError, match="another FitStore of this process"):
        FitStore(path).append(make_entry("b"))
    first.append(make_entry("c"))
    del first  # a store dropped without close closes its file when collected
    with FitStore(path) as second:
        second.append(make_entry("b"))
    assert [entry["key"] for entry in read_fit_store(path)["entries"]] == ["a", "c", "b"]


def test_entries_of_some_keys_with_or_without_arrays(tmp_path):
    path = tmp_path / "fits.h5"
    store = FitStore(path)
    with store:
        for key in "abc":
            store.append(make_entry(key))
        open_read = store.entries(["c", "a", "missing"], arrays=False)  # through the writer's handle
    closed_read = store.entries(["c", "a"])  # through a reader's
    assert [entry["key"] for entry in open_read] == ["a", "c"] and "arrays" not in open_read[0]
    assert open_read[1]["record"] == closed_read[1]["record"] == read_fit_store(path)["entries"][2]["record"]
    np.testing.assert_array_equal(closed_read[0]["arrays"]["model/x"], [0.5, 0.25])


def test_reopened_store_keeps_entries_and_records_both_command_lines(tmp_path):
    path = tmp_path / "fits.h5"
    with FitStore(path, command_line="capsule-fit --first", settings={"run": 1}) as store:
        store.append(make_entry("a"))
    created = read_fit_store(path)["attrs"]["created"]

    with FitStore(path, command_line="capsule-fit --resume", settings={"run": 2}) as reopened:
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
    pytest.param({"arrays": {"x": np.zeros(2, dtype=np.longdouble)}},
                 marks=pytest.mark.skipif(np.dtype(np.longdouble).itemsize <= 8, reason="long double is a double")),
])
def test_bad_entry_raises_value_error_and_writes_nothing(tmp_path, change):
    path = tmp_path / "fits.h5"
    with FitStore(path) as store:
        store.append(make_entry("a"))
        before = path.read_bytes()
        with pytest.raises(ValueError):
            store.append(make_entry("b") | change)
        assert path.read_bytes() == before


def test_record_nan_is_stored_as_json_null(tmp_path):
    path = tmp_path / "fits.h5"
    with FitStore(path) as store:
        store.append(make_entry("a"))
    with h5py.File(path, "r") as file:
        text = file["rows/record/utf8"][:].tobytes().decode()
    assert json.loads(text)["surface_tension"]["value"] is None
    assert "NaN" not in text and "Infinity" not in text
    assert math.isnan(read_fit_store(path)["summary"]["surface_tension"][0])


def test_an_interrupted_append_commits_all_of_the_entry_or_none(tmp_path, monkeypatch):
    path = tmp_path / "fits.h5"
    store = FitStore(path)
    store.append(make_entry("a", young=1.0))
    extend = _store_layout._extend
    calls = []

    def interrupted_extend(dataset, values):  # Ctrl-C after the arrays and the first text are written
        calls.append(dataset.name)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return extend(dataset, values)

    monkeypatch.setattr(_store_layout, "_extend", interrupted_extend)
    with pytest.raises(KeyboardInterrupt):
        store.append(make_entry("torn"))
    monkeypatch.setattr(_store_layout, "_extend", extend)
    store.append(make_entry("b", young=2.0))

    def interrupted_summary(*args):  # Ctrl-C after the commit, before the summary slot
        raise KeyboardInterrupt

    monkeypatch.setattr(_store_layout, "_write_summary_row", interrupted_summary)
    with pytest.raises(KeyboardInterrupt):
        store.append(make_entry("c", young=3.0))
    monkeypatch.undo()
    store.close()

    assert [entry["key"] for entry in read_fit_store(path)["entries"]] == ["a", "b", "c"]
    with h5py.File(path, "r") as file:
        assert file["summary/young_modulus"].shape == (2,)  # c's slot was never written
    FitStore(path).open().close()  # opening repairs the summary
    with h5py.File(path, "r") as file:
        np.testing.assert_array_equal(file["summary/young_modulus"][:], [1.0, 2.0, 3.0])
        assert list(file["summary/row"][:]) == [0, 1, 2]


def test_a_format_1_store_is_read_and_converted_on_append(tmp_path):
    path = tmp_path / "old.h5"
    _write_format_1(path, [make_entry("a", young=1.0), make_entry("b", status="failed")])
    old = read_fit_store(path)
    assert old["attrs"]["format_version"] == 1
    assert [entry["key"] for entry in old["entries"]] == ["a", "b"]
    np.testing.assert_array_equal(old["entries"][0]["arrays"]["contour/z"], np.arange(5))
    assert old["entries"][0]["units"] == {"contour/x": "px", "covariance": "1"}
    assert FitStore(path).completed() == {"a"}

    with FitStore(path, command_line="capsule-fit --resume") as store:
        store.append(make_entry("b", young=2.0))
        store.append(make_entry("c", young=3.0))
    new = read_fit_store(path)
    assert new["attrs"]["format_version"] == 2 and new["attrs"]["created"] == old["attrs"]["created"]
    assert new["attrs"]["command_lines"] == '["capsule-fit --old", "capsule-fit --resume"]'
    assert [(entry["key"], entry["status"]) for entry in new["entries"]] == [("a", "ok"), ("b", "ok"), ("c", "ok")]
    for name, array in old["entries"][0]["arrays"].items():
        np.testing.assert_array_equal(new["entries"][0]["arrays"][name], array)
    assert new["entries"][0]["record"] == old["entries"][0]["record"]
    assert sorted(os.listdir(tmp_path)) == ["old.h5"]


def _write_format_1(path, entries):
    """A store as format 1 wrote it: a group per entry under /entries, attributes for the texts."""
    with h5py.File(path, "w") as file:
        file.attrs.update(format=FORMAT, format_version=1, software="capsule-elastometry", software_version="0.1",
                          created="2025-01-01T00:00:00+00:00", modified="2025-01-01T00:00:00+00:00",
                          command_line="capsule-fit --old", command_lines='["capsule-fit --old"]', settings="null")
        for index, entry in enumerate(entries):
            group = file.create_group(f"entries/{index:06d}")
            group.attrs.update(name=entry["name"], key=entry["key"], status=entry["status"],
                               record=json.dumps(entry["record"]).replace("NaN", "null").replace("Infinity", "null"))
            for name, array in entry["arrays"].items():
                group.create_dataset(name, data=array)
                if name in entry["units"]:
                    group[name].attrs["units"] = entry["units"][name]


# ------------------------------------------------------------------------------ other processes


def numbered_entry(key: str) -> dict:
    """The entry of key "PREFIX-N", rebuilt from the key alone: ~40 kB of arrays, a record of up to ~2 kB."""
    index = int(key.rsplit("-", 1)[1])
    arrays = {"contour/x": np.arange(2000.0) + index, "contour/y": np.full(3000, index, dtype=np.float64),
              "covariance": index * np.eye(3), "frame": np.array([index], dtype=np.int32)}
    return {"name": f"frames/{key}.png", "key": key, "status": "failed" if index % 7 == 3 else "ok",
            "record": {"index": index, "note": "x" * (40 * (index % 50)), "young_modulus": {"value": float(index)}},
            "arrays": {} if index % 7 == 3 else arrays, "units": {} if index % 7 == 3 else {"contour/x": "px"}}


def append_and_report(path: str, prefix: str, count: int, pause: float) -> None:
    """The writer process: append ``count`` numbered entries, printing each key once its append returned."""
    with FitStore(path, command_line=f"writer {prefix}") as store:
        for index in range(count):
            store.append(numbered_entry(f"{prefix}-{index}"))
            print(f"{prefix}-{index}", flush=True)
            time.sleep(pause)


def _writer(path, prefix, count, pause=0.0) -> subprocess.Popen:
    code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import test_fit_store; "
            f"test_fit_store.append_and_report({str(path)!r}, {prefix!r}, {count}, {pause})")
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)


def _assert_intact(entry):
    expected = numbered_entry(entry["key"])
    assert (entry["name"], entry["status"], entry["record"]) == (expected["name"], expected["status"], expected["record"])
    assert list(entry["arrays"]) == list(expected["arrays"]) and entry["units"] == expected["units"]
    for name, array in expected["arrays"].items():
        np.testing.assert_array_equal(entry["arrays"][name], array)
        assert entry["arrays"][name].dtype == array.dtype


def test_a_writer_killed_mid_append_keeps_every_committed_entry(tmp_path):
    path = tmp_path / "fits.h5"
    delays = random.Random(14)
    kept = []
    for run in range(5):
        writer = _writer(path, f"run{run}", count=100_000)
        printed = [writer.stdout.readline().strip() for _ in range(5)]
        time.sleep(delays.uniform(0.0, 0.03))  # the kill lands at a random point of some append
        writer.kill()
        writer.wait()
        printed += writer.stdout.read().split()
        writer.stdout.close()
        with pytest.raises(OSError, match="already open for write"):
            h5py.File(path, "r")  # a plain reader is refused: HDF5 marked the file as being written

        entries = read_fit_store(path)["entries"]
        keys = [entry["key"] for entry in entries]
        for entry in entries:
            _assert_intact(entry)
        committed = keys[len(kept):]
        assert keys[:len(kept)] == kept and committed[:len(printed)] == printed
        assert len(committed) - len(printed) <= 1  # at most the append that was killed after its commit

        with FitStore(path, command_line="after the crash") as store:  # recovers the file, then appends
            store.append(numbered_entry(f"after{run}-0"))
        kept = keys + [f"after{run}-0"]
        assert [entry["key"] for entry in read_fit_store(path)["entries"]] == kept
        with h5py.File(path, "r") as file:  # recovered: plain readers open it again
            assert file.attrs["format_version"] == 2
    assert sorted(os.listdir(tmp_path)) == ["fits.h5"]


def test_readers_see_complete_entries_while_the_writer_appends(tmp_path):
    path = tmp_path / "fits.h5"
    writer = _writer(path, "live", count=120, pause=0.005)
    assert writer.stdout.readline().strip() == "live-0"
    with pytest.raises(BlockingIOError, match="open in another process"):
        FitStore(path).append(numbered_entry("second-0"))  # one writer at a time
    counts = []
    while writer.poll() is None:
        entries = read_fit_store(path)["entries"]
        assert [entry["key"] for entry in entries] == [f"live-{index}" for index in range(len(entries))]
        for entry in entries:
            _assert_intact(entry)
        counts.append(len(entries))
    writer.stdout.close()
    assert writer.returncode == 0
    assert counts == sorted(counts) and len(set(counts)) >= 3 and 0 < counts[0] < 120
    assert len(read_fit_store(path)["entries"]) == 120


# ------------------------------------------------------------------------------ cost


def _bytes_written() -> int:
    """Bytes this process has passed to write() so far (Linux)."""
    with open("/proc/self/io") as io:
        return int(next(line for line in io if line.startswith("wchar:")).split()[1])


@pytest.mark.skipif(not os.path.exists("/proc/self/io"), reason="counts the bytes written through /proc/self/io")
def test_an_append_costs_the_same_in_a_large_store(tmp_path):
    path = tmp_path / "fits.h5"
    with FitStore(path) as store:
        store.open()
        header = os.path.getsize(path)
        written, sizes = [], {}
        for index in range(400):
            before = _bytes_written()
            store.append(numbered_entry(f"cost-{index}"))
            written.append(_bytes_written() - before)
            sizes[index + 1] = os.path.getsize(path)
    # the bytes an append writes do not grow with the store, and are a small part of it (format 1 copied it whole)
    early, late = np.mean(written[20:60]), np.mean(written[-40:])
    assert late < 1.3 * early
    assert late < 0.02 * sizes[400]
    # and the file grows linearly: the second 200 entries take the room of the first 200
    assert sizes[400] - sizes[200] == pytest.approx(sizes[200] - header, rel=0.05)
