"""What every command line of the project shares: help that shows each flag's default and choices, and bad input
answered with one line and exit code 2."""

from __future__ import annotations

import argparse
import sys


class DefaultsHelp(argparse.HelpFormatter):
    """Appends ``(default: X)`` to a flag's help unless it names its default itself or has none to name."""

    def _get_help_string(self, action):
        text = action.help or ""
        if ("default" in text or not action.option_strings or action.default in (None, False)
                or action.default is argparse.SUPPRESS):
            return text
        return text + " (default: %(default)s)"


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose help appends every flag's default (subcommands inherit it) and whose errors are one
    line: ``prog: error: message`` on stderr, exit code 2."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", DefaultsHelp)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        print(f"{self.prog}: error: {message} (see --help)", file=sys.stderr)
        raise SystemExit(2)


def iter_actions(parser: argparse.ArgumentParser):
    """(parser, action) for every flag of a parser and of its subcommands, recursively."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from iter_actions(sub)
        else:
            yield parser, action
