"""The rich console that prints to standard output under the command-line contract."""

from __future__ import annotations

import argparse
import sys


def stdout_console():
    """A ``rich.console.Console`` on stdout whose closed pipe raises ``BrokenPipeError``.

    Why: rich's own handler exits 1 there, where every other write to a reader that has
    gone is exit 141 (``planopt.cli.exit_code``)."""
    from rich.console import Console

    class _Console(Console):
        def on_broken_pipe(self) -> None:
            self.quiet = True
            raise BrokenPipeError

    return _Console()


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser, except that help or usage that cannot be written raises.

    Why: argparse drops an OSError from its own writes (``_print_message``), so
    ``planopt --help > /dev/full`` printed nothing and exited 0; raised, it reaches
    ``planopt.cli.exit_code``, which says that standard output cannot be written."""

    def _print_message(self, message: str, file=None) -> None:
        if message:
            (file or sys.stderr).write(message)
