"""One slow import the Jupyter stack never needs, kept out of the book's processes (Chapter 7; ``make book``,
``make test``, the app's server).

jsonschema, which nbformat, papermill, Voilà, Jupyter Server and Jupyter Book load to validate notebooks
and events, imports ``rfc3987_syntax`` at its own import only to check the ``iri`` and ``iri-reference``
formats; that import builds a Lark Earley parser of RFC 3987's grammar, about 2 s of a core, in every
process that reads a notebook (each chapter's interpreter, each test worker, each app server, the HTML
build). No schema those processes validate uses the two formats (nbformat's validator checks no format
at all; no event schema of Jupyter Server or Voilà names them). :func:`skip_iri_parser`, called before
jsonschema is first imported, makes that optional import fail as for an absent package, which
jsonschema handles by not registering the two checks; nothing else changes.

A chapter's kernel reads notebooks too (myst-nb's ``glue`` loads nbformat at its first call), so the book's
kernels load this module as an IPython extension (:data:`KERNEL_ARGUMENTS`, :func:`load_ipython_extension`).
"""

from __future__ import annotations

import sys

__all__ = ["skip_iri_parser", "JUPYTER_BOOK", "KERNEL_ARGUMENTS", "load_ipython_extension"]

#: ``python -c JUPYTER_BOOK build ...`` runs the ``jupyter-book`` command without the slow import.
JUPYTER_BOOK = ("import sys; from amd.app.lean_imports import skip_iri_parser; skip_iri_parser(); "
                "from jupyter_book.cli.main import main; sys.exit(main())")

#: The arguments that make an IPython kernel load this module as an extension before any cell runs
#: (``NotebookClient.extra_arguments`` of the book's and the tests' papermill runs).
KERNEL_ARGUMENTS = ["--ext=amd.app.lean_imports"]


def skip_iri_parser() -> None:
    """Keep ``rfc3987_syntax`` from being imported in this process (module docstring). Call it before
    anything imports jsonschema; a process that already imported it keeps its checks."""
    sys.modules.setdefault("rfc3987_syntax", None)  # type: ignore[arg-type]


def load_ipython_extension(ipython: object) -> None:
    """IPython's hook for ``--ext=amd.app.lean_imports``: :func:`skip_iri_parser` in the kernel, before its
    first cell."""
    skip_iri_parser()
