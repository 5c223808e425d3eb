"""How a result is declared: a function returning rows, its CSV columns and its CLI options.

Every result of the book (a table or the data of a figure) is a :class:`Result`. The chapter
modules of :mod:`amd.results` each end in a tuple ``RESULTS`` of them; :data:`amd.results.RESULTS`
joins those tuples in chapter order, and the command line (``python -m amd reproduce NAME``), the
notebooks and the tests all enumerate that one list.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

__all__ = ["Option", "Result", "RUNS", "SEED", "ITERATIONS"]


@dataclass(frozen=True)
class Option:
    """A command-line option of a result: ``--name`` passed to the function as keyword ``name``.

    Parameters
    ----------
    name : str
        Keyword of the function (``--name`` on the command line; ``_`` becomes ``-``).
    kind : {"int", "str"}
        Integers are checked against ``low``; strings against ``choices`` when given.
    default : int, str or None
        Default; ``None`` means "not passed", so the function's own default applies.
    help : str
        One line for ``--help``.
    low : int
        Smallest allowed integer.
    choices : tuple of str, optional
        Allowed strings.
    """

    name: str
    kind: str = "int"
    default: Any = None
    help: str = ""
    low: int = 1
    choices: tuple[str, ...] | None = None


#: The options most results share.
RUNS = Option("runs", help="runs per cell or curve")
SEED = Option("seed", default=0, low=0, help="seed: the same seed gives the same rows")
ITERATIONS = Option("iterations", help="iterations per run")


@dataclass(frozen=True)
class Result:
    """One result of the book.

    Parameters
    ----------
    name : str
        Target of ``python -m amd reproduce NAME``.
    chapter : str
        The notebook (stem) that shows it, e.g. ``"02_reversible_step_size_table1"``.
    func : callable
        ``func(**options) -> list[dict]``, one dict per CSV row.
    columns : tuple of str
        The CSV columns, in order (rows may carry more keys; they are not printed).
    summary : str
        One line: what the result is, with the paper's section or figure.
    options : tuple of Option
        The command-line options, each a keyword of ``func``.
    """

    name: str
    chapter: str
    func: Callable[..., list[dict[str, Any]]]
    columns: tuple[str, ...]
    summary: str
    options: tuple[Option, ...] = field(default=(SEED,))

    def __call__(self, **kwargs: Any) -> list[dict[str, Any]]:
        """Compute the rows (keywords as for :attr:`func`)."""
        return self.func(**kwargs)

    def option_names(self) -> Sequence[str]:
        """The keywords the command line may pass."""
        return [o.name for o in self.options]
