"""Pieces shared by the command-line tools: the command class, one-line errors, shared options, output paths.

Only click and the standard library are imported here, so that ``--help`` answers at once.
"""

from __future__ import annotations

import os
import re
import shlex

import click

EXIT_NOT_CONVERGED = 1
EXIT_BAD_INPUT = 2
HDF5_SUFFIXES = (".h5", ".hdf5")
#: the key under which `OneLineErrors` keeps the arguments of its command in ``ctx.meta``
_ARGUMENTS = "capsule_elastometry.cli.arguments"


class InputError(click.ClickException):
    """Bad input found after parsing: printed as one ``Error: ...`` line, exit code 2."""

    exit_code = EXIT_BAD_INPUT


class OneLineErrors(click.Command):
    """A command whose usage errors print one line, without the usage text.

    It keeps the arguments it parses in ``ctx.meta`` for `command_line`, and is
    called by its own name (``capsule-fit``) unless given another, not after
    ``sys.argv[0]``, which is the caller's (``pytest``) when run as a library.
    """

    def main(self, args=None, prog_name=None, *rest, **extra):
        """`click.Command.main`, by default under the command's own name."""
        return super().main(args, prog_name or self.name, *rest, **extra)

    def make_context(self, info_name, args, parent=None, **extra):
        """`click.Command.make_context` that keeps ``args`` and folds a usage error into one line."""
        arguments = tuple(args)
        try:
            context = super().make_context(info_name, args, parent=parent, **extra)
        except click.UsageError as error:
            # without ctx, click prints no usage text; some of its messages span lines
            raise click.UsageError(" ".join(error.format_message().split())) from None
        context.meta[_ARGUMENTS] = arguments
        return context


def command(name):
    """Decorator of a command-line tool called ``name``: `OneLineErrors`, with ``-h`` for ``--help``."""
    return click.command(name, cls=OneLineErrors, context_settings={"help_option_names": ["-h", "--help"]})


def command_line(ctx: click.Context | None = None) -> str:
    """The command line to record in output files: the command path and the arguments click parsed.

    Taken from the click context (the current one by default), so it is right
    under CliRunner and in library calls, where ``sys.argv`` is the caller's.
    """
    ctx = ctx or click.get_current_context()
    arguments = shlex.join(ctx.meta.get(_ARGUMENTS, ()))
    return f"{ctx.command_path} {arguments}" if arguments else ctx.command_path


def not_converged(label: str, message: str) -> str:
    """The one stderr line of every command for a solve or fit that did not converge.

    ``did not converge: <label>: <message>``, with the message's line breaks
    folded into spaces.
    """
    return f"did not converge: {label}: {' '.join(str(message).split())}"


def json_option():
    """``--json FILE`` (parameter ``json_path``): the results as JSON, '-' for stdout."""
    return click.option("--json", "json_path", type=OutputPath(allow_dash=True),
                        help="Write the results as JSON ('-': stdout).")


def hdf5_option(what: str):
    """``--hdf5 FILE`` (parameter ``hdf5_path``), ending in .h5 or .hdf5, that holds ``what``."""
    return click.option("--hdf5", "hdf5_path", type=OutputPath(suffixes=HDF5_SUFFIXES),
                        help=f"HDF5 file (.h5 or .hdf5) of {what}.")


def plot_option(suffixes: tuple, what: str):
    """``--plot FILE`` (parameter ``plot_path``), ending in one of ``suffixes``, that draws ``what``."""
    kinds = [suffix.lstrip(".").upper() for suffix in suffixes]
    kind = kinds[0] if len(kinds) == 1 else f"{', '.join(kinds[:-1])} or {kinds[-1]}"
    return click.option("--plot", "plot_path", type=OutputPath(suffixes=suffixes), help=f"{kind} file of {what}.")


def jobs_option():
    """``--jobs N`` / ``-j N`` (parameter ``jobs``): worker processes, default 1."""
    return click.option("--jobs", "-j", type=click.IntRange(min=1), default=1, show_default=True,
                        help="Worker processes (1: serial); the results do not depend on it.")


def quiet_option():
    """``--quiet`` / ``-q`` (parameter ``quiet``): no summary and no progress bar."""
    return click.option("--quiet", "-q", is_flag=True,
                        help="No summary or progress bar (failures still reported on stderr).")


class OutputPath(click.ParamType):
    """A file that can be created: its directory exists and is writable ('-' allowed if ``allow_dash``)."""

    name = "FILE"

    def __init__(self, allow_dash=False, suffixes=None):
        self.allow_dash = allow_dash
        self.suffixes = suffixes

    def convert(self, value, param, ctx):
        if self.allow_dash and value == "-":
            return value
        directory = os.path.dirname(os.path.abspath(value))
        if os.path.isdir(value):
            self.fail(f"{value!r} is a directory", param, ctx)
        if not os.path.isdir(directory):
            self.fail(f"directory {directory!r} does not exist", param, ctx)
        if not os.access(directory, os.W_OK | os.X_OK) or (os.path.exists(value) and not os.access(value, os.W_OK)):
            self.fail(f"cannot write {value!r}: permission denied", param, ctx)
        if self.suffixes and os.path.splitext(value)[1].lower() not in self.suffixes:
            self.fail(f"{value!r} must end in one of {', '.join(self.suffixes)}", param, ctx)
        return value


def write_output(path, what, write, report, quiet):
    """Run ``write`` (an atomic writer of ``path``); an OSError becomes a one-line InputError."""
    try:
        write()
    except OSError as error:
        raise InputError(f"cannot write {what} file {path!r}: {error.strerror or error}") from None
    if not quiet:
        click.echo(f"wrote {what}: {path}", file=report)


def announce_compilation(quiet: bool) -> None:
    """Say on stderr, once after an installation, that the first solve compiles the kernels."""
    from capsule_elastometry.shape.solver import kernels_compiled

    if not quiet and not kernels_compiled():
        click.echo("compiling the solver kernels, once, ~15 s", err=True)


#: library parameter -> the option that sets it, where the spellings differ
OPTION_OF_PARAMETER = {"surface_tension": "gamma", "surface_tension_b": "gamma-b", "young_modulus": "young",
                       "bending_modulus": "bending"}


def option_names(message: str) -> str:
    """A library error's first line with its parameters named as options: `young_modulus` -> --young."""
    def option(match):
        name = match.group(1)
        return "--" + OPTION_OF_PARAMETER.get(name, name.replace("_", "-"))

    return re.sub(r"`(\w+)`", option, message.splitlines()[0])


def check_law(law: str, poisson: float, psi: float) -> None:
    """InputError, naming the options, for a stretching law that does not admit ``poisson`` or ``psi``."""
    from capsule_elastometry.shape.laws import LAWS

    try:
        LAWS[law].check(poisson, psi)
    except ValueError as error:
        raise InputError(option_names(str(error))) from None
