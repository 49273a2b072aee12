"""What every command line of the project shares: help that shows each flag's default and choices, and bad input
answered with one line and exit code 2."""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from .errors import SceneError
from .tables import umask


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


def check_unique(flag: str, raw: str, names: list[str], what: str) -> None:
    """A SceneError naming ``flag`` when a name of its comma list is given twice (it would be run twice, or
    once in silence)."""
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise SceneError(flag, raw, f"each {what} once (given more than once: {', '.join(twice)})")


RESULT_FILES = ("history.csv", "summary.json", "tip_radius.png", "hub.png", "snapshots.png", "deployment.gif",
                "ensemble.csv", "hub_rate_band.png", "compare.md", "compare.csv", "compare.png")


class StagedOutput:
    """The folder a run writes into, staged: ``dir`` is a new hidden folder beside ``final``, and ``commit()``
    moves its files into ``final``. A run that fails or is stopped leaves ``final`` as it was (old results
    kept); two runs aimed at one folder never mix (the second to finish is refused, its files kept in ``dir``)."""

    def __init__(self, final: Path, force: bool):
        self.final, self.force = final, force
        try:
            final.parent.mkdir(parents=True, exist_ok=True)
            self.dir = Path(tempfile.mkdtemp(prefix=f".{final.name}.partial-", dir=final.parent))
        except OSError as exc:
            from .errors import SceneError

            raise SceneError("--out", str(final), f"a folder this user can create and write ({exc.strerror})") \
                from None
        os.chmod(self.dir, 0o777 & ~umask())

    def commit(self) -> None:
        from .errors import SceneError

        if self.final.is_dir() and any(self.final.iterdir()):
            if not self.force:
                raise SceneError("--out", str(self.final), f"still empty at the end of the run (another run wrote "
                                 f"there meanwhile); this run's files are in {self.dir}")
            for name in RESULT_FILES:
                (self.final / name).unlink(missing_ok=True)
            for item in self.dir.iterdir():
                os.replace(item, self.final / item.name)
            self.dir.rmdir()
            return
        try:
            os.replace(self.dir, self.final)  # onto a missing or empty folder: atomic
        except OSError:
            raise SceneError("--out", str(self.final), f"still empty at the end of the run (another run wrote there "
                             f"meanwhile); this run's files are in {self.dir}") from None

    def discard(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)


@contextlib.contextmanager
def staged_output(path: str | None, stem: str, force: bool = False):
    """``with staged_output(...) as stage:`` write into ``stage.dir``; on a normal exit the files move into
    ``stage.final`` (output_dir's folder), on an exception they are discarded and ``final`` is untouched."""
    stage = StagedOutput(output_dir(path, stem, force, clear=False), force)
    try:
        yield stage
    except BaseException:
        stage.discard()
        raise
    stage.commit()


def output_dir(path: str | None, stem: str, force: bool = False, clear: bool = True) -> Path:
    """The folder a run writes into, checked before any work: without a path a new ``out/STEM-<time>`` folder
    (two runs never mix); an existing folder must be empty, or ``force`` removes the result files a run writes
    there (nothing else). A file in the way is refused. Raises SceneError naming ``--out``."""
    from .errors import SceneError

    if path is None:  # reserved by creating it: two runs started in the same second get two folders
        base = Path("out") / f"{stem}-{time.strftime('%Y%m%d-%H%M%S')}"
        out, k = base, 1
        base.parent.mkdir(parents=True, exist_ok=True)
        while True:
            try:
                out.mkdir()
                return out
            except FileExistsError:
                out, k = base.with_name(f"{base.name}-{k}"), k + 1
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise SceneError("--out", str(out), "a folder (this is a file)")
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise SceneError("--out", str(out), "an empty or new folder, or --force to replace the result files in it")
        if clear:
            for name in RESULT_FILES:
                (out / name).unlink(missing_ok=True)
    return out
