"""What every command line of the project shares: help that shows each flag's default and choices, and bad input
answered with one line and exit code 2."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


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


RESULT_FILES = ("history.csv", "summary.json", "tip_radius.png", "hub.png", "snapshots.png", "deployment.gif",
                "ensemble.csv", "hub_rate_band.png", "compare.md", "compare.csv", "compare.png")


def output_dir(path: str | None, stem: str, force: bool = False) -> Path:
    """The folder a run writes into, checked before any work: without a path a new ``out/STEM-<time>`` folder
    (two runs never mix); an existing folder must be empty, or ``force`` removes the result files a run writes
    there (nothing else). A file in the way is refused. Raises SceneError naming ``--out``."""
    from .errors import SceneError

    if path is None:
        base = Path("out") / f"{stem}-{time.strftime('%Y%m%d-%H%M%S')}"
        out, k = base, 1
        while out.exists():
            out, k = base.with_name(f"{base.name}-{k}"), k + 1
        return out
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise SceneError("--out", str(out), "a folder (this is a file)")
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise SceneError("--out", str(out), "an empty or new folder, or --force to replace the result files in it")
        for name in RESULT_FILES:
            (out / name).unlink(missing_ok=True)
    return out
