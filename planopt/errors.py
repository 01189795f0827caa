"""The one exception type for bad user input (exit code 2, no traceback)."""

from __future__ import annotations


class InputError(Exception):
    """Bad input: a scenario, flag, option or checkpoint the user can fix.

    Printed by the CLI as ``error: <source>: <field>: <message>``; several problems can be
    carried at once (``problems``), one line each.
    """

    def __init__(self, message: str, *, source: str | None = None, field: str | None = None,
                 problems: list[tuple[str | None, str]] | None = None):
        self.source = source
        self.problems = problems if problems is not None else [(field, message)]
        super().__init__(self.format())

    def format(self) -> str:
        lines = []
        for field, message in self.problems:
            parts = ["error"]
            if self.source:
                parts.append(self.source)
            if field:
                parts.append(field)
            parts.append(message)
            lines.append(": ".join(parts))
        return "\n".join(lines)

    def with_source(self, source: str) -> InputError:
        return InputError("", source=source, problems=self.problems)

    def __reduce__(self):
        # rebuilt from its parts (a process pool pickles it), not from the formatted text
        return _rebuild, (self.source, self.problems)


def _rebuild(source: str | None, problems: list[tuple[str | None, str]]) -> InputError:
    return InputError("", source=source, problems=problems)


class OptionError(InputError):
    """A solver option that its type and range allow but the solver cannot use (e.g. a
    ``hint`` naming a solver of another model); raised by a solver's constructor."""

    def __init__(self, option: str, message: str):
        self.option = option
        super().__init__(message, field=f"solver.options.{option}")
