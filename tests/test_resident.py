"""The resident server (`cli/resident.py`): a run it serves behaves as a run in its own interpreter.

What is compared is the run itself: exit code, standard output, the files written
and where (the caller's directory), and the one-line error of bad input. The
reference is the same command in its own interpreter (server switched off). Each
test uses its own runtime directory, so that it starts its own server, and stops
it at the end.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import pytest

from capsule_elastometry.cli import resident

SAMPLE = os.path.join(os.path.dirname(__file__), "..", "sample_contours", "shell_clean.png")
LAUNCH = "import sys; from capsule_elastometry.cli.launch import {0}; sys.argv[0] = 'capsule-{0}'; {0}()"

pytestmark = pytest.mark.skipif(not (hasattr(os, "fork") and hasattr(resident.socket, "send_fds")),
                                reason="the resident server needs fork and descriptor passing")


@pytest.fixture
def runtime():
    """A fresh runtime directory (short: a socket's path must stay under ~100 characters), server on."""
    folder = tempfile.mkdtemp(prefix="ce-")
    environment = dict(os.environ, XDG_RUNTIME_DIR=folder, CAPSULE_ELASTOMETRY_SERVER="1",
                       CAPSULE_ELASTOMETRY_SERVER_IDLE="120")
    yield environment
    subprocess.run([sys.executable, "-m", "capsule_elastometry.cli.resident", "stop"], env=environment, cwd=folder,
                   capture_output=True, timeout=30)
    shutil.rmtree(folder, ignore_errors=True)


def command(name, *arguments, env, cwd=None, **options):
    """Run a console script's launcher as the shell would, from ``cwd`` (default: the runtime folder).

    Not from the source checkout: ``python -c`` puts its directory first on the path, and the
    source tree's package (without the installed `cli`) would shadow the installed one.
    """
    return subprocess.run([sys.executable, "-c", LAUNCH.format(name), *map(str, arguments)], env=env,
                          cwd=cwd or env["XDG_RUNTIME_DIR"], capture_output=True, text=True, timeout=300, **options)


def served_runs(environment):
    log = os.path.join(environment["XDG_RUNTIME_DIR"], "capsule-elastometry", "server.log")
    return open(log).read().splitlines() if os.path.exists(log) else []


def wait_until_listening(environment, timeout=180.0):
    """The server starts after a first run and listens once it has loaded everything (seconds)."""
    folder = os.path.join(environment["XDG_RUNTIME_DIR"], "capsule-elastometry")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        sockets = [name for name in os.listdir(folder) if name.endswith(".sock")] if os.path.isdir(folder) else []
        if sockets and resident.answers(os.path.join(folder, sockets[0])):
            return os.path.join(folder, sockets[0])
        time.sleep(0.5)
    pytest.fail("the resident server did not start listening")


def test_a_served_run_matches_a_run_in_its_own_interpreter(runtime, tmp_path):
    arguments = (os.path.abspath(SAMPLE), "--sigma", 0.05, "--stage", "contour", "--json", "-", "-q")
    own = command("fit", *arguments, env=runtime)  # the first run: in its own interpreter, then starts the server
    assert own.returncode == 0, own.stderr
    assert served_runs(runtime) == []
    socket_file = wait_until_listening(runtime)
    served = command("fit", *arguments, env=runtime)
    assert served.returncode == 0, served.stderr
    assert len(served_runs(runtime)) == 1 and "--stage contour" in served_runs(runtime)[0]
    first, second = json.loads(own.stdout), json.loads(served.stdout)
    for record in (first, second):
        record.pop("provenance", None)
    assert second == first
    # relative paths are the caller's: the output lands in the caller's directory
    relative = command("fit", os.path.abspath(SAMPLE), "--sigma", 0.05, "--stage", "contour", "--json", "out.json",
                       "-q", env=runtime, cwd=tmp_path)
    assert relative.returncode == 0 and (tmp_path / "out.json").exists()
    # bad input: the same one-line error and exit code as in its own interpreter
    bad = command("fit", "no-such.png", "--sigma", 0.05, env=runtime)
    alone = command("fit", "no-such.png", "--sigma", 0.05, env=dict(runtime, CAPSULE_ELASTOMETRY_SERVER="0"))
    assert (bad.returncode, bad.stderr, bad.stdout) == (alone.returncode, alone.stderr, alone.stdout) \
        == (2, "Error: no-such.png: no such file\n", "")
    assert len(served_runs(runtime)) == 3
    solve = command("solve", "--model", "shell", "--sigma", 0.5, "--gamma", 0.1, "--young", 1, "--bending", 1e-3,
                    "--json", "-", "-q", env=runtime)
    assert solve.returncode == 0 and json.loads(solve.stdout)["converged"]
    assert len(served_runs(runtime)) == 4
    stop = subprocess.run([sys.executable, "-m", "capsule_elastometry.cli.resident", "stop"], env=runtime,
                          cwd=runtime["XDG_RUNTIME_DIR"], capture_output=True, text=True, timeout=30)
    assert "asked 1 server" in stop.stdout
    deadline = time.monotonic() + 30
    while resident.answers(socket_file) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not resident.answers(socket_file)


def test_a_termination_signal_reaches_the_served_run(runtime, tmp_path):
    """SIGTERM to the caller reaches the server's child, which ends as a killed command would: the batch
    stops early and the caller exits 1, saying the run ended without an exit code.

    Not SIGINT: a Ctrl-C that lands inside a compiled kernel comes back as a SystemError that the batch
    counts as one image's internal error, in a run of its own interpreter too (see the closing note).
    """
    command("fit", "--help", env=runtime)
    wait_until_listening(runtime)
    images = []
    for index in range(30):
        images.append(tmp_path / f"frame{index}.png")
        shutil.copy(SAMPLE, images[-1])
    began = time.monotonic()
    caller = subprocess.Popen([sys.executable, "-c", LAUNCH.format("fit"), *map(str, images), "--sigma", "0.05",
                               "-q"], env=runtime, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    time.sleep(3.0)  # the caller connects within ~0.2 s; the batch takes >= 15 s
    caller.send_signal(signal.SIGTERM)
    _, stderr = caller.communicate(timeout=60)
    assert caller.returncode == 1 and "ended without an exit code" in stderr, stderr
    assert time.monotonic() - began < 10.0  # the batch of 30 (~15 s) did not run on
    assert served_runs(runtime) == []  # the child was killed before it could log its end


def test_the_fingerprint_follows_sources_and_load_time_settings(tmp_path, monkeypatch):
    source = tmp_path / "module.py"
    source.write_text("x = 1\n")
    first = resident.fingerprint([str(tmp_path)])
    assert resident.fingerprint([str(tmp_path)]) == first
    for name in ("SOME_UNRELATED_SETTING", "CAPSULE_ELASTOMETRY_SERVER", "CAPSULE_ELASTOMETRY_SERVER_IDLE"):
        monkeypatch.setenv(name, "1")  # read when a command runs, not when the libraries load
        assert resident.fingerprint([str(tmp_path)]) == first
    link = tmp_path.parent / f"{tmp_path.name}-link"
    link.symlink_to(tmp_path)
    assert resident.fingerprint([str(link)]) == first  # one installation, however it is reached
    os.utime(source, ns=(0, 10**9))
    touched = resident.fingerprint([str(tmp_path)])
    assert touched != first
    monkeypatch.setenv("NUMBA_DISABLE_JIT", "1")
    assert resident.fingerprint([str(tmp_path)]) != touched


def test_switched_off_nothing_is_started_or_used(monkeypatch):
    import subprocess as processes

    monkeypatch.setenv("CAPSULE_ELASTOMETRY_SERVER", "0")
    started = []
    monkeypatch.setattr(processes, "Popen", lambda *a, **k: started.append(a))
    assert not resident.enabled()
    resident.start_server()
    assert started == []
