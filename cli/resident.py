"""A resident server that keeps the libraries and compiled kernels loaded, so that a command answers at once.

A command in a fresh interpreter spends ~0.9 s before it does any work: numba's
import and its CPU target, scipy, OpenCV and h5py (``benchmarks/startup_floor.py``).
So the first run of ``capsule-fit``, ``capsule-solve`` or ``capsule-study`` runs in
its own interpreter and then starts this server in the background. The server
loads everything, runs one small solve and one small fit to load the kernels,
and listens on a Unix socket. Later runs (`run_on_server`) connect and pass it
their command line, working directory, environment, umask and their standard
input, output and error as file descriptors. The server forks a child per run,
which takes over those descriptors and runs the command's ``main`` as the
interpreter would have: same code, same output on the caller's terminal, same
files, same exit code. The caller forwards Ctrl-C and other termination signals
to the child's process group.

- The socket's name holds a fingerprint of the interpreter, of every source file
  of the package (path, size, modification time) and of the environment
  variables read when the libraries load (`LOAD_TIME_VARIABLES`): after an
  upgrade, an edit or another setting, a run finds no server of its own kind
  and starts a fresh one; the old one ends when it has been idle for
  `IDLE_SECONDS`.
- The socket lives in ``$XDG_RUNTIME_DIR``, or else in a directory of its own in
  the temporary directory that only the user may enter; runs log one line each
  to ``server.log`` there.
- ``CAPSULE_ELASTOMETRY_SERVER=0`` turns it off (nothing is started or used);
  ``python -m capsule_elastometry.cli.resident stop`` stops every server of the user.
- Without Unix sockets that carry descriptors (Windows) commands always run in
  their own interpreter.

Only the standard library and ``capsule_elastometry``'s light root are imported
here: this module is what a run loads before it knows whether a server answers.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import socket
import struct
import sys
import tempfile
import time

#: the switch: "0" turns the server off
SWITCH = "CAPSULE_ELASTOMETRY_SERVER"
#: seconds a server waits for a run before it ends (environment CAPSULE_ELASTOMETRY_SERVER_IDLE)
IDLE_SECONDS = 900.0
#: environment variables that take effect when the libraries load, not when a command runs
LOAD_TIME_VARIABLES = ("PYTHONPATH", "PYTHONHASHSEED", "PYTHONWARNINGS", "LANG", "LC_ALL", "LC_CTYPE", "XDG_CACHE_HOME")
LOAD_TIME_PREFIXES = ("NUMBA_", "OMP_", "OPENBLAS_", "MKL_")
#: the commands a server runs: name -> module of `capsule_elastometry.cli`
COMMANDS = {"fit": "fit", "solve": "solve", "study": "study"}
_CODE = struct.Struct("!i")


def enabled() -> bool:
    """Whether runs may use and start a server: on a system with descriptor passing, unless switched off."""
    return os.environ.get(SWITCH, "1") != "0" and hasattr(socket, "send_fds") and hasattr(os, "fork")


def runtime_directory() -> str | None:
    """The user's directory for the socket and the log (created 0700), None if it is not safely ours."""
    base = os.environ.get("XDG_RUNTIME_DIR")
    folder = os.path.join(base, "capsule-elastometry") if base else \
        os.path.join(tempfile.gettempdir(), f"capsule-elastometry-{os.getuid()}")
    try:
        os.makedirs(folder, mode=0o700, exist_ok=True)
        status = os.stat(folder)
    except OSError:
        return None
    private = status.st_uid == os.getuid() and not status.st_mode & 0o077
    return folder if private else None


def fingerprint(roots=None) -> str:
    """SHA-256 (16 hex digits) of the interpreter, the source files and the load-time environment.

    Parameters
    ----------
    roots : iterable of str, optional
        Folders whose ``.py`` files (path, size, modification time) count;
        default the package's and the command-line tools'.
    """
    if roots is None:
        import capsule_elastometry

        roots = {os.path.dirname(capsule_elastometry.__file__), os.path.dirname(__file__)}
    digest = hashlib.sha256(os.path.realpath(sys.executable).encode())
    # real paths: a package reached through a symbolic link is the same installation
    for root in sorted({os.path.realpath(root) for root in roots}):
        for folder, subfolders, files in os.walk(root):
            subfolders.sort()
            for name in sorted(files):
                if name.endswith(".py"):
                    status = os.stat(os.path.join(folder, name))
                    digest.update(f"{folder}/{name} {status.st_size} {status.st_mtime_ns}\n".encode())
    for name in sorted(os.environ):
        if name in LOAD_TIME_VARIABLES or name.startswith(LOAD_TIME_PREFIXES):
            digest.update(f"{name}={os.environ[name]}\n".encode())
    return digest.hexdigest()[:16]


def socket_path(folder: str) -> str:
    """The socket of the server of this installation and environment, in ``folder``."""
    return os.path.join(folder, f"server-{fingerprint()}.sock")


def run_on_server(command: str, argv: list) -> int | None:
    """Run ``command`` with ``argv`` on this user's server; its exit code, or None if no server answers.

    Parameters
    ----------
    command : str
        A key of `COMMANDS`.
    argv : list of str
        ``sys.argv`` of the run (its first entry the program's name).

    Returns
    -------
    int or None
        The command's exit code; None when no server of this installation is
        listening (the caller then runs the command itself).
    """
    folder = runtime_directory()
    try:
        cwd = os.getcwd()
        for descriptor in (0, 1, 2):  # a closed one cannot be passed: the run goes its own way
            os.fstat(descriptor)
    except OSError:
        return None
    if folder is None:
        return None
    connection = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        connection.connect(socket_path(folder))
    except OSError:
        connection.close()
        return None
    with connection:
        umask = os.umask(0o022)
        os.umask(umask)
        _send_request(connection, {"command": command, "argv": list(argv), "cwd": cwd, "env": dict(os.environ),
                                   "umask": umask})
        child = _receive_code(connection)
        if child is None:
            return None  # the server closed before forking (it is ending): run here
        with _forwarding_signals(child):
            code = _receive_code(connection)
    if code is None:
        print(f"capsule-{command}: the resident server's run ended without an exit code; "
              f"run again with {SWITCH}=0 to run in this process", file=sys.stderr)
        return 1
    return code


def _send_request(connection, header: dict) -> None:
    """Send a request: its header's length with this process's descriptors 0, 1 and 2, then the JSON header."""
    data = json.dumps(header).encode()
    socket.send_fds(connection, [_CODE.pack(len(data))], [0, 1, 2])
    connection.sendall(data)


def _receive_code(connection) -> int | None:
    """The next integer the server sends (a child's pid, an exit code), None if it closed first."""
    try:
        return _CODE.unpack(_receive_exactly(connection, _CODE.size))[0]
    except ConnectionError:
        return None


class _forwarding_signals:
    """Context in which Ctrl-C, SIGTERM and SIGHUP are passed on to the process group of the server's child."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

    def __init__(self, child):
        self.child = child
        self.previous = {}

    def _forward(self, number, frame):
        try:
            os.killpg(self.child, number)
        except OSError:
            pass

    def __enter__(self):
        self.previous = {number: signal.signal(number, self._forward) for number in self.SIGNALS}
        return self

    def __exit__(self, *exc):
        for number, handler in self.previous.items():
            signal.signal(number, handler)


def start_server() -> None:
    """Start this installation's server in the background, detached, unless one runs or it is switched off."""
    folder = runtime_directory() if enabled() else None
    if folder is None or answers(socket_path(folder)):
        return
    import subprocess

    # started in its own folder: in a source checkout the run's directory would shadow the installed package
    subprocess.Popen([sys.executable, "-m", "capsule_elastometry.cli.resident", "serve"], start_new_session=True,
                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, close_fds=True,
                     cwd=folder)


def answers(path) -> bool:
    """Whether a server listens on the socket ``path``."""
    probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        probe.connect(path)
        return True
    except OSError:
        return False
    finally:
        probe.close()


def serve() -> None:
    """Load everything, listen on this installation's socket and fork a child per run until idle."""
    folder = runtime_directory()
    if folder is None:
        return
    path = socket_path(folder)
    _warm_up()
    if answers(path):
        return  # another server of this kind started meanwhile
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass
    listener.bind(path)
    listener.listen(16)
    listener.settimeout(float(os.environ.get("CAPSULE_ELASTOMETRY_SERVER_IDLE", IDLE_SECONDS)))
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # children are reaped by the system
    log = os.path.join(folder, "server.log")
    try:
        while True:
            try:
                connection, _ = listener.accept()
            except socket.timeout:
                break
            if not _handle(connection, listener, log):
                break
    finally:
        listener.close()
        _remove_if_ours(path)


def _remove_if_ours(path):
    """Remove the socket file unless a newer server has replaced it (then connecting to it works)."""
    if not answers(path):
        try:
            os.unlink(path)
        except FileNotFoundError:
            pass


def _handle(connection, listener, log) -> bool:
    """Fork a child for one run; False when the run asks the server to stop."""
    with connection:
        size, descriptors = _receive_header_size(connection)
        if size is None:
            return True
        header = json.loads(_receive_exactly(connection, size))
        if header["command"] == "stop":
            _close(descriptors)
            return False
        child = os.fork()
        if child == 0:
            listener.close()
            _run_child(connection, header, descriptors, log)
        _close(descriptors)
    return True


def _close(descriptors):
    for descriptor in descriptors:
        os.close(descriptor)


def _receive_header_size(connection):
    message, descriptors, _, _ = socket.recv_fds(connection, _CODE.size, 3)
    if len(message) != _CODE.size or len(descriptors) != 3:
        _close(descriptors)
        return None, []
    return _CODE.unpack(message)[0], descriptors


def _receive_exactly(connection, size) -> bytes:
    """``size`` bytes from the socket (ConnectionError if it closes first)."""
    data = b""
    while len(data) < size:
        chunk = connection.recv(size - len(data))
        if not chunk:
            raise ConnectionError("the other end closed the connection")
        data += chunk
    return data


def _run_child(connection, header, descriptors, log):
    """In the forked child: take over the run's terminal, directory and environment, run it, send its code."""
    code = 1
    started = time.perf_counter()
    try:
        os.setpgid(0, 0)
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        _take_over(header, descriptors)
        connection.sendall(_CODE.pack(os.getpid()))
        code = _run_command(header["command"], header["argv"])
    except BaseException as error:  # noqa: B902 - the child must always answer and exit
        print(f"capsule-{header.get('command')}: resident server: {type(error).__name__}: {error}", file=sys.stderr)
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        try:
            connection.sendall(_CODE.pack(code))
            with open(log, "a") as file:
                file.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} pid {os.getpid()} exit {code} "
                           f"{time.perf_counter() - started:.3f} s: {' '.join(header['argv'])}\n")
        finally:
            os._exit(0)


def _take_over(header, descriptors):
    """Make the run's descriptors this process's 0, 1 and 2, and its directory, environment and umask ours."""
    for target, descriptor in enumerate(descriptors):
        os.dup2(descriptor, target)
        os.close(descriptor)
    sys.stdin = open(0, closefd=False)
    sys.stdout = open(1, "w", buffering=1 if os.isatty(1) else -1, closefd=False)
    sys.stderr = open(2, "w", buffering=1, closefd=False)
    os.chdir(header["cwd"])
    os.environ.clear()
    os.environ.update(header["env"])
    os.umask(header["umask"])
    tempfile.tempdir = None  # chosen again from the run's environment
    sys.argv = list(header["argv"])


def _run_command(command, argv) -> int:
    """Run a command's click ``main`` on ``argv[1:]`` as its console script would; its exit code."""
    import importlib

    main = importlib.import_module(f"capsule_elastometry.cli.{COMMANDS[command]}").main
    try:
        main(argv[1:])
    except SystemExit as done:
        if done.code is None or isinstance(done.code, int):
            return int(done.code or 0)
        print(done.code, file=sys.stderr)
        return 1
    return 0


def _warm_up():
    """Import the commands and run one small solve and one small fit, so that every kernel is loaded.

    OpenCV gets one thread first: a forked child that touched a thread pool its
    parent had started would wait for threads the fork did not copy.
    """
    import contextlib
    import io

    import cv2

    cv2.setNumThreads(1)
    from capsule_elastometry.cli import fit, solve, study  # noqa: F401 - loaded for the children
    from capsule_elastometry.imaging.rendering import Appearance, ImageGeometry, render_shape
    from capsule_elastometry.shape import ShapeParameters, solve_shape

    with tempfile.TemporaryDirectory() as folder, contextlib.redirect_stdout(io.StringIO()), \
            contextlib.redirect_stderr(io.StringIO()):
        image = os.path.join(folder, "warm.png")
        shape = solve_shape(ShapeParameters("shell", 0.5, surface_tension=0.1, young_modulus=1.0,
                                            bending_modulus=1e-3))
        cv2.imwrite(image, render_shape(shape, ImageGeometry(rest_radius=60.0, width=240, height=160),
                                        Appearance(noise=0.01, seed=0)).image)
        for command, arguments in (("fit", [image, "--sigma", "0.5", "--gamma", "0.1", "-q"]),
                                   ("solve", ["--model", "shell", "--sigma", "0.5", "--gamma", "0.1", "--young", "1",
                                              "--bending", "1e-3", "--json", os.path.join(folder, "s.json")])):
            with contextlib.suppress(BaseException):
                _run_command(command, [command, *arguments])
    tempfile.tempdir = None


def stop_servers() -> int:
    """Ask every server of this user to stop; the number asked."""
    folder = runtime_directory()
    if folder is None:
        return 0
    asked = 0
    for name in os.listdir(folder):
        if not (name.startswith("server-") and name.endswith(".sock")):
            continue
        connection = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            connection.connect(os.path.join(folder, name))
            _send_request(connection, {"command": "stop"})
            asked += 1
        except OSError:
            os.unlink(os.path.join(folder, name))  # a server that died left it
        finally:
            connection.close()
    return asked


if __name__ == "__main__":
    if sys.argv[1:] == ["serve"]:
        serve()
    elif sys.argv[1:] == ["stop"]:
        print(f"asked {stop_servers()} server(s) to stop")
    else:
        sys.exit("usage: python -m capsule_elastometry.cli.resident serve|stop")
