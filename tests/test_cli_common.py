"""What the three commands share (`capsule_elastometry.cli.common`): options, the recorded command line,
the not-converged line, and a fast ``--help``."""

import os
import shlex
import subprocess
import sys

import h5py
import pytest
from click.testing import CliRunner

from capsule_elastometry.cli import fit, solve, study
from capsule_elastometry.cli.common import not_converged

COMMANDS = {"capsule-solve": solve.main, "capsule-fit": fit.main, "capsule-study": study.main}
#: what `--help` must not load: the compiled solver and the libraries behind the outputs and the fits
HEAVY = ("numba", "h5py", "matplotlib", "scipy", "cv2", "capsule_elastometry.shape.solver")
MEMBRANE = ["--model", "membrane", "--gamma", "0.1", "--young", "1", "--sigma", "0.2"]


@pytest.mark.parametrize("module", ["solve", "fit", "study"])
def test_help_imports_no_heavy_module(module):
    # in a fresh interpreter, as from the shell: help that loads none of these answers in ~0.05 s, with
    # them it takes seconds (the time itself is measured in benchmarks/startup_speed.py, not here)
    code = ("import sys; from click.testing import CliRunner; "
            f"from capsule_elastometry.cli.{module} import main; "
            "assert CliRunner().invoke(main, ['--help']).exit_code == 0; "
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))")
    output = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                            cwd=os.path.dirname(__file__)).stdout
    assert output.strip() == "[]"


def test_commands_are_called_by_their_names():
    for name, command in COMMANDS.items():
        result = CliRunner().invoke(command, ["--help"])
        assert result.output.startswith(f"Usage: {name} "), result.output


@pytest.mark.parametrize("option", ["--json", "--jobs", "--quiet", "--hdf5", "--plot"])
def test_shared_options_are_the_same_in_every_command(option):
    found = {name: next(p for p in command.params if option in p.opts)
             for name, command in COMMANDS.items() if any(option in p.opts for p in command.params)}
    assert len(found) >= 2, found
    first, *others = found.values()
    for other in others:
        assert (other.opts, other.secondary_opts, other.name, type(other.type)) == \
               (first.opts, first.secondary_opts, first.name, type(first.type))
        assert other.default == first.default and other.show_default == first.show_default
        if option in ("--json", "--jobs", "--quiet"):  # --hdf5 and --plot say what each command writes
            assert other.help == first.help and vars(other.type) == vars(first.type)


def test_not_converged_is_one_line():
    assert not_converged("sigma = 3",
                         "stalled\n  after 12 steps") == "did not converge: sigma = 3: stalled after 12 steps"


def test_recorded_command_line_comes_from_the_click_context(tmp_path, monkeypatch):
    # sys.argv is the caller's (here pytest's): it must not end up in the file
    monkeypatch.setattr(sys, "argv", ["pytest", "-k", "nothing"])
    path = tmp_path / "out put.h5"
    args = [*MEMBRANE, "--hdf5", str(path), "-q"]
    assert CliRunner().invoke(solve.main, args).exit_code == 0
    with h5py.File(path, "r") as file:
        assert file.attrs["command_line"] == shlex.join(["capsule-solve", *args])
    # called as a library: the command's own name, not sys.argv[0]
    solve.main.main(args, standalone_mode=False)
    with h5py.File(path, "r") as file:
        assert shlex.split(file.attrs["command_line"]) == ["capsule-solve", *args]


def test_the_first_compilation_is_announced_once(monkeypatch):
    # after a solve numba's cache holds the kernels: nothing to announce; with an empty cache
    # (faked here) each command says once, on stderr, that the first solve compiles
    from capsule_elastometry.shape import solver

    assert CliRunner().invoke(solve.main, MEMBRANE).exit_code == 0
    assert solver.kernels_compiled()
    monkeypatch.setattr(solver, "kernels_compiled", lambda: False)
    result = CliRunner().invoke(solve.main, MEMBRANE)
    assert result.exit_code == 0 and result.stderr.count("compiling the solver kernels, once, ~15 s") == 1
    quiet = CliRunner().invoke(solve.main, [*MEMBRANE, "-q"])
    assert "compiling" not in quiet.stderr
