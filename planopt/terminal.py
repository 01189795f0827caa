"""The rich console that prints to standard output under the command-line contract."""

from __future__ import annotations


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
