"""Tests of `capsule-solve` and its output layer (JSON, HDF5, plot, atomic writing).

Small fast cases only: the CLI is a thin layer, so the physics is tested
elsewhere; here the numbers only have to be the library's, bit for bit.
"""

import errno
import json
import os

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

import capsule_elastometry
from capsule_elastometry.io import atomic, json_format
from capsule_elastometry.shape_output.hdf5 import read_solutions_hdf5
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.shape.solver import solve_shape, solve_sweep
from capsule_elastometry.cli.common import not_converged
from capsule_elastometry.cli.solve import main

CASES = {
    "liquid": (["--sigma", "0.5", "--gamma", "1"], dict(sigma=0.5, surface_tension=1.0)),
    "membrane": (["--sigma", "0.5", "--gamma", "0.1", "--young", "1"], dict(sigma=0.5, surface_tension=0.1,
                                                                            young_modulus=1.0)),
    "shell": (["--sigma", "0.5", "--gamma", "0.1", "--young", "1", "--bending", "1e-2"],
              dict(sigma=0.5, surface_tension=0.1, young_modulus=1.0, bending_modulus=1e-2)),
}
REQUIRED_KEYS = {
    "model", "parameters", "converged", "message", "warnings", "height", "contact_radius", "contact_angle",
    "effective_contact_angle", "edge_curvature", "pressure", "volume", "energy", "adsorption_energy",
    "hard_adsorption_energy", "adsorption_ratio", "dimensionless", "lambda_s_range", "lambda_phi_range",
    "min_tension", "solver", "units",
}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
MEMBRANE = ["--model", "membrane", "--gamma", "0.1", "--young", "1"]


def run(*args):
    return CliRunner().invoke(main, list(args))


@pytest.mark.parametrize("model", CASES)
def test_json_has_the_documented_keys_and_the_library_values(model, tmp_path):
    options, values = CASES[model]
    path = tmp_path / "out.json"
    result = run("--model", model, *options, "--json", str(path))
    assert result.exit_code == 0, result.output
    record = json.loads(path.read_text())
    assert REQUIRED_KEYS <= set(record)
    assert record["model"] == model and record["converged"] is True
    assert set(record["energy"]) == {"stretching", "bending", "surface"}
    assert set(record["solver"]) == {"residual_norm", "iterations", "continuation_steps", "n_segments"}
    assert (record["contact_angle"] is None) == (model == "shell")
    assert (record["edge_curvature"] is None) == (model != "shell")
    # every number has a unit, with the same nesting
    for key, value in record.items():
        if key not in ("model", "converged", "message", "warnings", "units", "software_version"):
            assert key in record["units"], key
            if isinstance(value, dict):
                assert set(value) - {"tension_scale", "model", "law"} <= set(record["units"][key]), key  # names

    # The CLI calls the same deterministic solver: the JSON round trip of a float is
    # exact, so the values must be equal, not merely close.
    solution = solve_shape(ShapeParameters(model, **values))
    assert record["parameters"] == ShapeParameters(model, **values).as_dict()
    for name in ("height", "contact_radius", "effective_contact_angle", "pressure", "volume",
                 "adsorption_energy", "hard_adsorption_energy", "adsorption_ratio", "min_tension"):
        assert record[name] == getattr(solution, name), name
    for name in ("contact_angle", "edge_curvature"):
        assert record[name] == getattr(solution, name), name
    for name in ("stretching", "bending", "surface"):
        assert record["energy"][name] == getattr(solution.energy, name)
    assert record["lambda_phi_range"] == list(solution.lambda_phi_range)
    assert record["warnings"] == list(solution.warnings)
    reduced = ShapeParameters(model, **values).dimensionless()
    assert record["dimensionless"]["reduced_sigma"] == reduced.sigma
    assert record["dimensionless"]["reduced_bending"] == reduced.reduced_bending
    assert record["units"]["pressure"] == "N m^-2" and record["units"]["energy"]["bending"] == "N m"


def test_summary_shows_parameters_groups_and_scalars_with_units():
    options, _ = CASES["shell"]
    result = run("--model", "shell", *options)
    assert result.exit_code == 0
    for text in ("Parameters", "E_B/(T R0^2)", "Converged", "edge_curvature", "m^-1", "N m^-2"):
        assert text in result.stdout, text
    assert "\n  contact_angle " not in result.stdout  # a shell has none


def test_json_to_stdout_is_pure_json():
    options, _ = CASES["liquid"]
    result = run("--model", "liquid", *options, "--json", "-")
    assert result.exit_code == 0
    assert json.loads(result.stdout)["converged"] is True  # the summary went to stderr
    assert "Parameters" in result.stderr


def test_sweep_gives_one_row_per_value(tmp_path):
    json_path, hdf5_path = tmp_path / "sweep.json", tmp_path / "sweep.h5"
    result = run(*MEMBRANE, "--sigma", "0:0.5:3", "--json", str(json_path), "--hdf5", str(hdf5_path))
    assert result.exit_code == 0, result.output
    records = json.loads(json_path.read_text())
    assert [record["parameters"]["sigma"] for record in records] == [0.0, 0.25, 0.5]
    assert all(record["converged"] for record in records)
    table_rows = [line for line in result.stdout.splitlines() if line.split()[:2] in (["0", "yes"], ["0.25", "yes"],
                                                                                       ["0.5", "yes"])]
    assert len(table_rows) == 3
    assert len(read_solutions_hdf5(hdf5_path)) == 3
    # the sweep is the library's continuation, value for value
    library = solve_sweep(ShapeParameters("membrane", 0.0, surface_tension=0.1, young_modulus=1.0), [0.0, 0.25, 0.5])
    assert [record["height"] for record in records] == [solution.height for solution in library]


def test_sigma_list_and_single_value_shapes(tmp_path):
    path = tmp_path / "list.json"
    assert run(*MEMBRANE, "--sigma", "0.1, 0.2", "--json", str(path), "-q").exit_code == 0
    assert [r["parameters"]["sigma"] for r in json.loads(path.read_text())] == [0.1, 0.2]
    assert run(*MEMBRANE, "--sigma", "0.1", "--json", str(path), "-q").exit_code == 0
    assert isinstance(json.loads(path.read_text()), dict)  # one value: one object, not a list


def test_hdf5_has_units_on_every_dataset_and_metadata(tmp_path):
    path = tmp_path / "out.h5"
    options, values = CASES["shell"]
    assert run("--model", "shell", *options, "--hdf5", str(path)).exit_code == 0
    datasets = []
    with h5py.File(path, "r") as file:
        assert file.attrs["software_version"] == capsule_elastometry.__version__
        assert "--bending 1e-2" in file.attrs["command_line"]
        assert file.attrs["created"] and json.loads(file.attrs["solver_settings"])["rtol"] > 0
        assert len(file.attrs["input_hash"]) == 64
        group = file["solution_000"]
        assert group.attrs["model"] == "shell" and group.attrs["bending_modulus"] == 1e-2
        assert bool(group.attrs["converged"]) and group.attrs["message"] == "converged"
        file.visititems(lambda name, item: datasets.append((name, item)) if isinstance(item, h5py.Dataset) else None)
        assert len(datasets) > 30
        for name, dataset in datasets:
            assert "units" in dataset.attrs, name
        assert group["contour/m_s"].attrs["units"] == "N" and group["contour/psi"].attrs["units"] == "rad"
        assert "contact_angle" not in group  # a shell has none
    (read,) = read_solutions_hdf5(path)
    solution = solve_shape(ShapeParameters("shell", **values))
    assert read["height"] == solution.height and read["contact_angle"] is None
    assert read["energy"]["bending"] == solution.energy.bending
    np.testing.assert_array_equal(read["contour"]["kappa_s"], solution.contour.kappa_s)


@pytest.mark.parametrize("model", ["shell", "membrane"])
def test_plot_is_a_png(model, tmp_path):
    path = tmp_path / "profile.png"
    options = ["--model", "shell", *CASES["shell"][0]] if model == "shell" else [*MEMBRANE, "--sigma", "0.2,0.5"]
    result = run(*options, "--plot", str(path))
    assert result.exit_code == 0, result.output
    assert path.read_bytes()[:8] == PNG_MAGIC
    assert [name for name in os.listdir(tmp_path) if name != "profile.png"] == []  # no temporary left


@pytest.mark.parametrize("args", [
    [*MEMBRANE[:-1], "-1", "--sigma", "0.5"],                                  # negative young
    [*MEMBRANE, "--sigma", "0.5", "--poisson", "1.5"],
    [*MEMBRANE, "--sigma", "nan"],
    [*MEMBRANE, "--sigma", "0.5", "--gamma", "inf"],
    [*MEMBRANE, "--sigma", "0.5", "--bending", "1e-3"],                       # membrane with bending
    ["--model", "shell", "--sigma", "0.5", "--gamma", "0.1", "--young", "1"],  # shell without bending
    ["--model", "membrane", "--sigma", "0.5", "--gamma", "0.1"],               # membrane without young
    ["--model", "liquid", "--sigma", "0.5", "--gamma", "1", "--young", "1"],
    [*MEMBRANE, "--sigma", "0:1"],
    [*MEMBRANE, "--sigma", "0:1:x"],
    [*MEMBRANE, "--sigma", "0:1:1"],
    [*MEMBRANE, "--sigma", "0.1,abc"],
    [*MEMBRANE, "--sigma", ","],
    ["--model", "plate", "--sigma", "0.5"],
    ["--sigma", "0.5", "--gamma", "1"],                                        # no model
    [*MEMBRANE, "--sigma", "0.5", "--json", "/nonexistent-directory/out.json"],
    [*MEMBRANE, "--sigma", "0.5", "--plot", "profile.txt"],
])
def test_bad_input_is_one_line_and_exit_code_2(args):
    result = run(*args)
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit)  # not an uncaught exception
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: "), result.stderr
    assert "Traceback" not in result.output


def test_model_messages_name_the_options():
    result = run("--model", "shell", "--sigma", "0.5", "--young", "1")
    assert "--bending" in result.stderr


def test_no_convergence_is_reported_with_exit_code_1(tmp_path):
    # No liquid lens exists for sigma > 2 gamma (2 cos theta = sigma / gamma): the
    # continuation must stall and say so.
    path = tmp_path / "failed.json"
    result = run("--model", "liquid", "--sigma", "3", "--gamma", "1", "--json", str(path))
    assert result.exit_code == 1
    assert "DID NOT CONVERGE" in result.stdout and "Results" not in result.stdout
    record = json.loads(path.read_text())
    assert record["converged"] is False and record["message"] and record["height"] is None
    # the line every command prints for what did not converge, with or without --quiet
    assert result.stderr.splitlines() == [not_converged("sigma = 3", record["message"])]
    quiet = run("--model", "liquid", "--sigma", "3", "--gamma", "1", "-q")
    assert quiet.exit_code == 1 and quiet.stdout == ""
    assert quiet.stderr.splitlines() == [not_converged("sigma = 3", record["message"])]
    # a sweep names each point that failed
    sweep = run("--model", "liquid", "--sigma", "1,3", "--gamma", "1", "--json", str(path), "-q")
    records = json.loads(path.read_text())
    assert sweep.exit_code == 1 and [r["converged"] for r in records] == [True, False]
    assert sweep.stderr.splitlines() == [not_converged("sigma = 3", records[1]["message"])]


def test_failed_write_leaves_the_previous_file_intact(tmp_path, monkeypatch):
    path = tmp_path / "out.json"
    path.write_text("previous")

    def half_written(temporary):
        with open(temporary, "w") as file:
            file.write("{ half")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError):
        atomic.write_atomically(path, half_written)
    assert path.read_text() == "previous"
    assert os.listdir(tmp_path) == ["out.json"]

    # the same through the command line, for the JSON and the HDF5 writer
    hdf5_path = tmp_path / "out.h5"
    assert run(*MEMBRANE, "--sigma", "0.1", "--hdf5", str(hdf5_path), "-q").exit_code == 0
    before = hdf5_path.read_bytes()

    def half_open(file, mode="r", *args, **kwargs):
        handle = open(file, mode, *args, **kwargs)
        if "w" in mode:
            handle.write("{ half")
            handle.close()
            raise OSError(errno.ENOSPC, "No space left on device")
        return handle

    def half_group(group, solution):
        group.create_dataset("height", data=1.0)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(atomic, "open", half_open, raising=False)
    monkeypatch.setattr("capsule_elastometry.shape_output.hdf5._write_solution", half_group)
    for option, target in (("--json", path), ("--hdf5", hdf5_path)):
        result = run(*MEMBRANE, "--sigma", "0.2", option, str(target), "-q")
        assert result.exit_code == 2, result.output
        assert result.stderr.strip().splitlines() == [
            f"Error: cannot write {option[2:].upper()} file {str(target)!r}: No space left on device"]
    assert path.read_text() == "previous" and hdf5_path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["out.h5", "out.json"]


def test_write_atomically_keeps_permissions(tmp_path):
    path = tmp_path / "out.json"
    path.write_text("old")
    path.chmod(0o640)
    json_format.write_json(path, {"a": float("nan")})
    assert json.loads(path.read_text()) == {"a": None}
    assert path.stat().st_mode & 0o777 == 0o640


def test_render_writes_an_image_the_extractor_reads(tmp_path):
    import cv2
    from capsule_elastometry.contour import extract_contour

    path = tmp_path / "capsule.png"
    result = run(*MEMBRANE, "--sigma", "0.5", "--render", str(path), "--render-radius", "80",
                 "--render-size", "320x200", "--render-appearance", "rim", "--render-bit-depth", "16", "-q")
    assert result.exit_code == 0, result.output
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert image.shape == (200, 320) and image.dtype == np.uint16
    extracted = extract_contour(path)
    assert extracted.success and extracted.appearance == "rim"
    assert extracted.profile.rest_radius == pytest.approx(80.0, rel=3e-3)


@pytest.mark.parametrize("options, text", [
    (["--render-size", "big"], "--render-size"),
    (["--render-blur", "-1"], "--render-blur"),
    (["--render-radius", "0"], "--render-radius"),
])
def test_render_bad_options_are_one_line_errors(tmp_path, options, text):
    result = run(*MEMBRANE, "--sigma", "0.5", "--render", str(tmp_path / "x.png"), *options)
    assert result.exit_code == 2 and text in result.output and len(result.output.strip().splitlines()) == 1


def test_render_refuses_sweeps_and_other_suffixes(tmp_path):
    result = run(*MEMBRANE, "--sigma", "0.1,0.2", "--render", str(tmp_path / "x.png"))
    assert result.exit_code == 2 and "single --sigma" in result.output
    result = run(*MEMBRANE, "--sigma", "0.1", "--render", str(tmp_path / "x.jpg"))
    assert result.exit_code == 2 and "--render" in result.output
