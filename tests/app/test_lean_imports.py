"""jsonschema's slow optional import is kept out, and nothing the book validates changes (Chapter 7;
``amd.app.lean_imports``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

PROBE = """
import json, sys
{block}
import nbformat, jsonschema
from jupyter_events.validators import draft7_format_checker
loaded = sys.modules.get("rfc3987_syntax") is not None
for path in sys.argv[1:]:
    nbformat.validate(nbformat.read(path, as_version=4))  # raises on an invalid notebook
print(json.dumps({{"loaded": loaded, "iri": "iri" in draft7_format_checker.checkers,
                   "uri": "uri" in draft7_format_checker.checkers}}))
"""


def _probe(block: str) -> dict:
    notebooks = sorted(str(p) for p in (ROOT / "notebooks").glob("*.ipynb"))
    out = subprocess.run([sys.executable, "-c", PROBE.format(block=block), *notebooks], capture_output=True,
                         text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_the_parser_is_not_built_and_every_notebook_still_validates() -> None:
    plain = _probe("")
    lean = _probe("from amd.app.lean_imports import skip_iri_parser; skip_iri_parser()")
    assert plain["loaded"] and plain["iri"]  # the import the module keeps out happens without it
    assert not lean["loaded"] and not lean["iri"]
    assert lean["uri"] == plain["uri"]  # the other format checks stay


def test_no_schema_of_the_stack_names_the_formats_left_out() -> None:
    """The two checks left out are the ``iri`` formats: no JSON schema that nbformat, Jupyter Server,
    jupyter-events or Voilà ship asks for them."""
    import jupyter_events
    import jupyter_server
    import nbformat
    import voila

    names = []
    for package in (nbformat, jupyter_server, jupyter_events, voila):
        for path in Path(package.__file__).parent.rglob("*"):
            if path.suffix in (".json", ".yaml", ".yml") and path.is_file():
                text = path.read_text(encoding="utf-8", errors="replace")
                if '"iri' in text or "format: iri" in text:
                    names.append(str(path))
    assert not names, names


def test_the_jupyter_book_command_runs_through_it() -> None:
    from amd.app.lean_imports import JUPYTER_BOOK

    out = subprocess.run([sys.executable, "-c", JUPYTER_BOOK, "--version"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert "Jupyter Book" in out.stdout + out.stderr


def test_the_books_kernels_load_it_before_their_first_cell(tmp_path: Path) -> None:
    """A kernel started with the book's configuration (``scripts/book_execute.py``, which the build and the
    notebook tests use) has the import kept out before its first cell, and myst-nb's ``glue`` still works."""
    import nbformat
    import papermill

    from script_modules import load_script

    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(
        "import sys\nkept_out = 'rfc3987_syntax' in sys.modules and sys.modules['rfc3987_syntax'] is None\n"
        "from myst_nb import glue\nglue('x', 1, display=False)\nprint(kept_out)")]
    source, out = tmp_path / "probe.ipynb", tmp_path / "out.ipynb"
    nbformat.write(nb, source)
    papermill.execute_notebook(str(source), str(out), kernel_name="python3", progress_bar=False,
                               config=load_script("book_execute").kernel_config())
    outputs = nbformat.read(out, as_version=4).cells[0].outputs
    printed = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    assert printed.strip() == "True", outputs
