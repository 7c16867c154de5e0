"""What a command hands back and the one function that writes it: the report protocol and its emitter.

A command parses its options, calls the library and describes its output
as a :class:`Report`: the files of its output set (JSON, CSV, text, arrays,
figures as callables that draw into a path), the console lines, the names
the set supersedes, lines for standard error and the exit status.
:func:`emit` then does what every command did by hand: stage every file
in the output set (an :class:`~alloc.runtime.output_set.AtomicWriter`:
the folder's lock, staged files, the commit journal), commit them as one set
or none, print the console text with the ``wrote ...`` line, and honour
``--quiet`` and ``--no-figures``.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import AllocError
from ._files import ArraysFile, CsvFile, Figure, JsonFile, OutputFile, TextFile
from ._writers import rows_text

if TYPE_CHECKING:
    from ..runtime.output_set import AtomicWriter

__all__ = [
    "Report",
    "emit",
    "file_writers",
    "output_file",
    "rows_format",
    "rows_report",
    "written_lines",
]


# ----------------------------------------------------------------- the report
@dataclass(frozen=True)
class Report:
    """What a command writes and prints, for :func:`emit`.

    Attributes
    ----------
    files : sequence of OutputFile
        The output set, staged in this order (the order of the ``wrote`` line).
    lines : sequence of str, or a callable returning one
        Console text printed in order after the set is committed, then the
        ``wrote`` line; nothing under ``--quiet``.  A callable is called only
        when the lines are printed (for text that costs work).
    replaces : sequence of str
        Names of files an earlier run wrote into the folder that this set
        supersedes: each is removed at the commit when this run does not
        write it (a figure it has no data for, a design it did not find).
        The report's figures are always among them.
    warnings : sequence of str
        Lines for standard error, printed even under ``--quiet`` (after the
        console text).
    status : int
        The exit status :func:`emit` returns (0 ok, 1 a result the command
        reports as a failure: a disagreement, an untrimmed point, no feasible
        design).
    """

    files: Sequence[OutputFile] = ()
    lines: Sequence[str] | Callable[[], Sequence[str]] = ()
    replaces: Sequence[str] = ()
    warnings: Sequence[str] = ()
    status: int = 0

    def __post_init__(self) -> None:
        for name in ("files", "replaces", "warnings"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if not callable(self.lines):
            object.__setattr__(self, "lines", tuple(self.lines))
        for f in self.files:
            if not isinstance(f, (JsonFile, CsvFile, TextFile, ArraysFile, Figure)):
                raise TypeError(f"Report.files holds a {type(f).__name__}; expected JsonFile, CsvFile, TextFile, ArraysFile or Figure")
        if not isinstance(self.status, int) or isinstance(self.status, bool):
            raise TypeError(f"Report.status must be an int; got {self.status!r}")


def emit(report: Report, writer: AtomicWriter | Mapping[Path, AtomicWriter] | None, *, quiet: bool = False,
         figures: bool = True) -> int:
    """Write a report's files as one output set, print its console text; return its exit status.

    Parameters
    ----------
    report : Report
        What to write and print.
    writer : AtomicWriter, mapping of Path to AtomicWriter, or None
        The output set: one writer (the ``--out`` folder, made before the
        run so a bad folder is refused before any work), or one per file the
        user named (a file's ``target`` to its folder's writer; files in one
        folder share it, see :func:`file_writers`); None when the report
        has no files.
    quiet : bool
        ``--quiet``: print nothing but :attr:`Report.warnings`.
    figures : bool
        False for ``--no-figures``: no figure is drawn, and the earlier run's
        copies are removed at the commit.

    Returns
    -------
    int
        :attr:`Report.status`.

    Raises
    ------
    AllocError
        A file cannot be staged or a figure not drawn: nothing is committed,
        and every folder keeps its previous set.  (Files the user named in
        two folders are two sets, committed one after the other: a failure
        while the second commits leaves the first's new file.)
    """
    staged = [f for f in report.files if figures or not f.is_figure]
    folder, by_target = _writers_of(report, writer)
    with contextlib.ExitStack() as stack:  # every set commits on success; any error aborts them all
        for w in dict.fromkeys([w for w in (folder, *by_target.values()) if w is not None]):
            stack.enter_context(w)
        if folder is not None:
            folder.discard(*report.replaces, *(f.name for f in report.files if f.is_figure))
        for f in staged:
            f.stage(folder if f.target is None else by_target[f.target])
    if not quiet:
        for line in report.lines() if callable(report.lines) else report.lines:
            print(line)
        if folder is not None and any(f.target is None for f in report.files):
            for line in written_lines(folder):
                print(line)
        for f in staged:
            if f.target is not None:
                print(f"wrote {f.target}")
    for line in report.warnings:
        print(line, file=sys.stderr)
    return report.status


def _writers_of(report: Report, writer) -> tuple[AtomicWriter | None, dict[Path, AtomicWriter]]:
    """The writer of the folder's set (files without a target) and the writer of each file's ``target``."""
    targets = [f.target for f in report.files if f.target is not None]
    if isinstance(writer, Mapping):
        folder, by_target = None, dict(writer)
    else:
        folder, by_target = writer, dict.fromkeys(targets, writer)
    missing = [f.name for f in report.files if (folder if f.target is None else by_target.get(f.target)) is None]
    if missing:
        raise ValueError(f"no output writer for {', '.join(missing)}")
    return folder, by_target


def written_lines(writer: AtomicWriter) -> list[str]:
    """The ``wrote ...`` line of a command, and a ``removed ...`` line for stale figures it removed."""
    lines = [f"wrote {', '.join(str(p) for p in writer.written)}"]
    if writer.removed:
        lines.append(f"removed {', '.join(str(p) for p in writer.removed)} (from an earlier run; not written by this one)")
    return lines


# ----------------------------------------------------------------- files the user names (--out FILE)
def output_file(path: Path, *, endings: tuple[str, ...] | None = None) -> AtomicWriter:
    """Check an ``--out FILE`` before the run: its ending, that it is not a folder, and that its folder is writable.

    Parameters
    ----------
    path : pathlib.Path
        The file the user named.
    endings : tuple of str, optional
        Accepted endings without the dot (``("csv", "json")``); None accepts any.

    Returns
    -------
    AtomicWriter
        A writer for the file's folder (created when the file is staged);
        give it to :func:`emit` with a file whose ``target`` is ``path``.

    Raises
    ------
    AllocError
        A wrong ending, an existing folder of that name, or a folder that
        cannot be created or written (every message names ``path``).
    """
    from ..runtime.output_set import AtomicWriter

    if endings is not None and path.suffix.lower().lstrip(".") not in endings:
        raise AllocError(f"--out {str(path)!r} must end in {' or '.join('.' + e for e in endings)}")
    if path.is_dir():
        raise AllocError(f"--out {str(path)!r} is a folder; expected a file name")
    return AtomicWriter(path.parent if str(path.parent) else Path("."), target=path)


def file_writers(paths: Sequence[tuple[Path, tuple[str, ...] | None]]) -> dict[Path, AtomicWriter]:
    """One writer per folder for files the user named (``--out FILE``, ``--figure FILE``), each checked by :func:`output_file`.

    A folder's lock is held by its writer for the whole run, so two files in
    one folder share the first file's writer (a second writer there would
    wait on the first).

    Parameters
    ----------
    paths : sequence of (Path, endings)
        Each file with its accepted endings (None: any).

    Returns
    -------
    dict of Path to AtomicWriter
    """
    out: dict[Path, AtomicWriter] = {}
    for path, endings in paths:
        same = next((w for p, w in out.items() if p.parent.resolve() == path.parent.resolve()), None)
        out[path] = same if same is not None else output_file(path, endings=endings)
    return out


def rows_format(path: Path | None, default: str) -> str:
    """The format of a rows command (``"csv"`` or ``"json"``): ``--out``'s ending, or ``default`` when printed.

    Checks ``--out`` (ending, folder) so a bad one is refused before any work.
    """
    if path is None:
        return default
    output_file(path, endings=("csv", "json"))
    return path.suffix.lower().lstrip(".")


def rows_report(path: Path | None, columns: Mapping[str, object], default: str, *, extra: Mapping[str, object] | None = None,
                warnings: Sequence[str] = (), status: int = 0) -> tuple[Report, AtomicWriter | None]:
    """The report of per-row results: a CSV or JSON file (by ``--out``'s ending), or the text on standard output.

    Parameters
    ----------
    path : pathlib.Path or None
        ``--out``; None prints ``default`` (``"csv"`` or ``"json"``) to stdout.
    columns : dict of str to ndarray
        One entry per column (see :func:`~alloc.cli._writers.rows_text`).
    default : str
        The format printed without ``--out``.
    extra : dict, optional
        Further JSON fields written before the columns; CSV has no room for them.
    warnings, status
        As :class:`Report`'s.

    Returns
    -------
    report : Report
    writer : AtomicWriter or None
        For :func:`emit` (None: printed).
    """
    kind = rows_format(path, default)
    text = rows_text(columns, kind, extra)
    if path is None:
        return Report(lines=(text[:-1],), warnings=warnings, status=status), None  # print adds the last newline back
    return Report(files=(TextFile(path.name, text, target=path),), warnings=warnings, status=status), output_file(path)
