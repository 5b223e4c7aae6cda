"""Pieces shared by the command-line tools: exit codes, one-line errors, output paths."""

from __future__ import annotations

import os
import shlex

import click

EXIT_NOT_CONVERGED = 1
EXIT_BAD_INPUT = 2


class InputError(click.ClickException):
    """Bad input found after parsing: printed as one ``Error: ...`` line, exit code 2."""

    exit_code = EXIT_BAD_INPUT


class OneLineErrors(click.Command):
    """A command whose usage errors print one line, without the usage text.

    It also keeps the raw arguments in ``ctx.meta`` for the HDF5 file's
    ``command_line`` attribute.
    """

    def make_context(self, info_name, args, parent=None, **extra):
        raw = list(args)
        try:
            context = super().make_context(info_name, args, parent=parent, **extra)
        except click.UsageError as error:
            # without ctx, click prints no usage text; some of its messages span lines
            raise click.UsageError(" ".join(error.format_message().split())) from None
        context.meta["command_line"] = shlex.join([info_name or self.name or "capsule", *raw])
        return context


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
