"""The paper's studies (capsule_elastometry.studies, capsule-study) end to end on reduced grids.

Physics of the individual solves is tested elsewhere; here: every study runs,
writes a PNG and an HDF5 file whose datasets all carry units, failed points
are recorded (not raised) while the sweep goes on, and a process pool gives
bit-identical numbers to the serial run.
"""

import shlex
import sys
from concurrent.futures import ProcessPoolExecutor

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from capsule_elastometry import studies
from capsule_elastometry.studies.calibration import measure_curvature_prefactor
from capsule_elastometry.studies import contact_angle_height, edge_curvature, shape_evolution
from capsule_elastometry.studies._storage import read_study_hdf5
from capsule_elastometry.studies._sweeps import SweepTask, solve_task
from capsule_elastometry.shape.parameters import ShapeParameters
from capsule_elastometry.cli.common import not_converged
from capsule_elastometry.cli.study import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def pool():
    with ProcessPoolExecutor(max_workers=2) as executor:
        yield executor


@pytest.fixture(scope="module")
def serial_outputs(tmp_path_factory):
    directory = tmp_path_factory.mktemp("studies")
    return {name: studies.run_study(name, directory, reduced=True) for name in studies.STUDIES}


@pytest.mark.parametrize("name", list(studies.STUDIES))
def test_study_writes_a_png_and_an_hdf5_file_with_units_everywhere(name, serial_outputs):
    output = serial_outputs[name]
    with open(output.plot_path, "rb") as file:
        assert file.read(8) == PNG_MAGIC
    with h5py.File(output.hdf5_path, "r") as file:
        assert file.attrs["study"] == name and file.attrs["software"] == "capsule-elastometry"
        datasets = []
        file.visititems(lambda path, item: datasets.append(item) if isinstance(item, h5py.Dataset) else None)
        assert len(datasets) > 7  # more than the failure table
        assert all("units" in dataset.attrs for dataset in datasets)
    assert output.result.failures == ()  # the reduced grids converge everywhere


@pytest.mark.parametrize("name", list(studies.STUDIES))
def test_process_pool_gives_the_serial_numbers(name, serial_outputs, pool):
    study = studies.load_study(name)
    parallel = study.compute(reduced=True, executor=pool)
    serial_data, _ = study.datasets(serial_outputs[name].result)
    parallel_data, _ = study.datasets(parallel)
    assert serial_data.keys() == parallel_data.keys()
    for key, dataset in serial_data.items():
        expected, actual = np.asarray(dataset.values), np.asarray(parallel_data[key].values)
        if expected.dtype.kind == "f":
            assert np.array_equal(expected, actual, equal_nan=True), key
        else:
            assert np.array_equal(expected, actual), key


def test_a_failed_point_is_recorded_and_the_sweep_goes_on(tmp_path):
    # the liquid lens has no solution beyond complete wetting, sigma/gamma = 2
    config = contact_angle_height.Config(series=(contact_angle_height.Series("liquid", contact_angle_height.LIQUID,
                                                                             (1.0, 2.5, 1.5)),))
    output = studies.run_study("contact-angle-height", tmp_path, config=config)
    series = output.result.series[0]
    assert list(series.converged) == [True, False, True]  # restarted from the sphere after the failure
    assert np.isnan(series.height[1]) and np.isfinite(series.height[[0, 2]]).all()
    (failure,) = output.result.failures
    assert failure.parameters.sigma == 2.5 and failure.message
    stored = read_study_hdf5(output.hdf5_path)
    assert stored["attrs"]["n_failures"] == 1
    assert list(stored["data"]["failures/sigma"]) == [2.5]
    assert stored["data"]["failures/message"][0] == failure.message
    assert stored["units"]["failures/message"] == "text"


def test_an_exception_inside_the_solver_fails_the_rest_of_the_sweep_only(monkeypatch):
    import capsule_elastometry.shape.solver as solver

    def broken(parameters, sigmas, settings=None, progress=None):
        raise FloatingPointError("overflow in the integrator")

    monkeypatch.setattr(solver, "solve_sweep", broken)
    task = SweepTask("broken", ShapeParameters("membrane", 0.0, surface_tension=0.1, young_modulus=1.0), (0.1, 0.2))
    solutions = solve_task(task)
    assert [s.success for s in solutions] == [False, False]
    assert "FloatingPointError: overflow in the integrator" in solutions[0].message


def test_both_rows_of_the_shape_evolution_are_complete(serial_outputs):
    result = serial_outputs["shape-evolution"].result
    assert result.skipped == ()
    config = result.config
    for model in shape_evolution.MODELS:
        row = result.asymmetric[model]
        ratios = [s.parameters.surface_tension / s.parameters.surface_tension_b for s in row]
        assert ratios == pytest.approx(list(config.gamma_ratios))
        assert all(s.success for s in row)
        # gamma_A = gamma_B is the symmetric capsule; gamma_A > gamma_B pushes it into liquid B
        assert row[0].contact_arclength == pytest.approx(np.pi / 2, abs=1e-8)
        assert row[-1].contact_arclength < np.pi / 2 and row[-1].height > row[-1].height_lower
        assert all(abs(s.transversality_residual) < 1e-7 for s in row)
    for model in shape_evolution.MODELS:
        assert [s.parameters.sigma for s in result.solutions[model]] == list(config.sigmas)
        assert all(s.success for s in result.solutions[model])
    sphere = result.solutions["membrane"][list(config.sigmas).index(0.0)]
    assert sphere.height == pytest.approx(1.0, abs=1e-8)
    stored = read_study_hdf5(serial_outputs["shape-evolution"].hdf5_path)
    assert "asymmetric/shell/height" in stored["data"]


def test_edge_curvature_fit_is_the_calibration_fit(serial_outputs):
    result = serial_outputs["edge-curvature"].result
    config = result.config
    reference = measure_curvature_prefactor(config.sigmas, config.bendings, config.poisson)
    assert np.array_equal(result.curvatures, reference.curvatures)
    assert result.fit.prefactor == pytest.approx(reference.prefactor, rel=1e-14)
    assert "paper: 40.9" in edge_curvature.prefactor_text(result)


def test_progress_counts_every_point():
    counted = []
    config = shape_evolution.Config.reduced()
    shape_evolution.compute(config, progress=counted.append)
    assert sum(counted) == shape_evolution.total_points(config)


def test_command_line_writes_the_files_and_records_its_arguments(tmp_path, monkeypatch):
    # sys.argv is the caller's (here pytest's): the files must record this command, not it
    monkeypatch.setattr(sys, "argv", ["pytest", "-k", "nothing"])
    args = ["edge-curvature", "stretch-profiles", "--out", str(tmp_path / "out"), "--reduced", "--jobs", "1"]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    assert "paper: 40.9" in result.output
    for name in ("edge-curvature", "stretch-profiles"):
        assert (tmp_path / "out" / f"{name}.png").is_file() and (tmp_path / "out" / f"{name}.h5").is_file()
        with h5py.File(tmp_path / "out" / f"{name}.h5", "r") as file:
            assert file.attrs["command_line"] == shlex.join(["capsule-study", *args])


@pytest.mark.parametrize("args", [
    ["edge-curvature", "--out", "{tmp}", "--jobs", "0"],
    ["edge-curvature", "--out", "{tmp}", "--jobs", "two"],
    ["no-such-study", "--out", "{tmp}"],
    ["--out", "{tmp}"],                               # no study
    ["edge-curvature"],                               # no --out
    ["edge-curvature", "--out", "{tmp}/file.txt"],    # --out is a file
    ["edge-curvature", "--out", "{tmp}/file.txt/sub"],  # --out cannot be created
    ["edge-curvature", "--out", "{tmp}", "--bogus"],
])
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, args):
    (tmp_path / "file.txt").write_text("not a folder")
    result = CliRunner().invoke(main, [arg.format(tmp=tmp_path) for arg in args])
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit)  # not an uncaught exception
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: "), result.stderr


def test_command_line_exits_1_when_points_fail_and_still_writes_the_outputs(tmp_path, monkeypatch):
    failing = contact_angle_height.Config(series=(contact_angle_height.Series("liquid", contact_angle_height.LIQUID,
                                                                              (1.0, 2.5)),))
    monkeypatch.setattr(studies, "default_config", lambda name, reduced=False: failing)
    result = CliRunner().invoke(main, ["contact-angle-height", "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 1
    assert (tmp_path / "contact-angle-height.h5").is_file() and (tmp_path / "contact-angle-height.png").is_file()
    # the line every command prints for what did not converge
    failures = read_study_hdf5(tmp_path / "contact-angle-height.h5")["data"]
    label, message = failures["failures/label"][0], failures["failures/message"][0]
    assert result.stderr.splitlines() == [not_converged(f"contact-angle-height: {label}, sigma = 2.5", message)]


def test_a_study_runs_under_another_stretching_law(tmp_path):
    # capsule-study --law: the elastic capsules of the study follow the law, the file records it,
    # and the result differs from Hooke's (C_E over the reduced grid: 1.73 neo-Hookean, ~1.6 Hooke)
    import dataclasses
    import json

    from capsule_elastometry.cli.study import main

    result = CliRunner().invoke(main, ["edge-curvature", "--out", str(tmp_path), "--reduced", "--law", "neo-hookean",
                                       "-q"])
    assert result.exit_code == 0, result.output
    with h5py.File(tmp_path / "edge-curvature.h5", "r") as file:
        assert json.loads(file.attrs["config"])["law"] == "neo-hookean"
    neo = studies.load_study("edge-curvature").compute(
        dataclasses.replace(studies.default_config("edge-curvature", reduced=True), law="neo-hookean"))
    hooke = studies.load_study("edge-curvature").compute(reduced=True)
    assert abs(neo.fit.prefactor / hooke.fit.prefactor - 1) > 0.01
