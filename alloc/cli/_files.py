"""The files of a report's output set: JSON, CSV, text, arrays and figures, each staged into an output writer.

Each kind is a small frozen record with a ``name`` (the file's name in the
output folder), an optional ``target`` (the path the user named, ``--out
FILE``) and ``stage(writer)``, which writes it through
:class:`~alloc.runtime.output_set.AtomicWriter`; :func:`~alloc.cli._emit.emit`
stages them in order.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

from ..errors import AllocError
from ._writers import csv_text, dumps, report_json

if TYPE_CHECKING:
    from ..runtime.output_set import AtomicWriter

__all__ = ["ArraysFile", "CsvFile", "Figure", "JsonFile", "OutputFile", "TextFile"]


@dataclass(frozen=True, eq=False)
class JsonFile:
    """A JSON file: ``data`` through the one JSON writer (:func:`~alloc.cli._writers.dumps`: NaN and ±inf as null).

    Attributes
    ----------
    name : str
        File name in the output folder.
    data : mapping
        The JSON object.
    provenance : bool
        Add the run's :func:`~alloc.cli._provenance.provenance` (a report); False writes ``data`` as it is (a set
        file, or rows that carry their own).
    target : pathlib.Path or None
        The path the user named for this file (``--out FILE``); None: a file of the output folder.
    """

    name: str
    data: Mapping[str, object]
    provenance: bool = True
    target: Path | None = None
    is_figure = False

    def stage(self, writer: AtomicWriter) -> None:
        """Stage the file in ``writer``."""
        writer.write_text(self.name, report_json(self.data) if self.provenance else dumps(self.data))


@dataclass(frozen=True, eq=False)
class CsvFile:
    """A CSV file of ``rows`` (the first the header; floats as ``repr``, None as an empty cell)."""

    name: str
    rows: Sequence[Sequence[object]]
    target: Path | None = None
    is_figure = False

    def stage(self, writer: AtomicWriter) -> None:
        """Stage the file in ``writer``."""
        writer.write_text(self.name, csv_text(self.rows))


@dataclass(frozen=True, eq=False)
class TextFile:
    """A text file written as given (a Markdown table, a plant file, CSV or JSON text made elsewhere)."""

    name: str
    text: str
    target: Path | None = None
    is_figure = False

    def stage(self, writer: AtomicWriter) -> None:
        """Stage the file in ``writer``."""
        writer.write_text(self.name, self.text)


@dataclass(frozen=True, eq=False)
class ArraysFile:
    """A binary file (an ``.npz``) written by ``save(file)``, e.g. a result's ``to_npz``."""

    name: str
    save: Callable[[BinaryIO], None]
    target: Path | None = None
    is_figure = False

    def stage(self, writer: AtomicWriter) -> None:
        """Stage the file in ``writer``."""
        with open(writer.path(self.name), "wb") as fh:
            self.save(fh)


@dataclass(frozen=True, eq=False)
class Figure:
    """A figure drawn by ``draw(path)`` (skipped by ``--no-figures``, which then removes an earlier run's copy).

    A ``draw`` that raises anything but an :class:`~alloc.errors.AllocError`
    or ``OSError`` is reported as one line naming the figure; the output set
    is then not written.
    """

    name: str
    draw: Callable[[Path], None]
    target: Path | None = None
    is_figure = True

    def stage(self, writer: AtomicWriter) -> None:
        """Draw the figure into a staged path of ``writer``."""
        path = writer.path(self.name)
        try:
            self.draw(path)
        except (AllocError, OSError):
            raise
        except Exception as exc:
            text = (str(exc).splitlines() or [""])[0]
            raise AllocError(f"figure {self.name!r} could not be drawn ({type(exc).__name__}: {text}); "
                             "nothing was written") from exc


#: One file of a report.
OutputFile = JsonFile | CsvFile | TextFile | ArraysFile | Figure
