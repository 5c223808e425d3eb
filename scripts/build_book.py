"""Build the Jupyter Book strictly (warnings are errors).

``--full``  executes every notebook at the paper's size (``make book``).
``--fast``  builds from the notebooks that ``tests/test_notebooks.py`` already executed with FAST
            parameters (``artifacts/executed/``), without executing again (``make test``).
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXECUTED = ROOT / "artifacts" / "executed"
FAST_ROOT = ROOT / "artifacts" / "book-fast"


def toc_notebooks() -> list[str]:
    """Notebook stems listed in _toc.yml (``notebooks/NAME``)."""
    return re.findall(r"file:\s*notebooks/(\S+)", (ROOT / "_toc.yml").read_text())


def jupyter_book(source: Path, output: Path) -> int:
    exe = Path(sys.executable).with_name("jupyter-book")
    cmd = [str(exe), "build", str(source), "--path-output", str(output), "-W", "--keep-going"]
    print("+", " ".join(cmd), flush=True)
    return subprocess.call(cmd, cwd=source)


def build_full() -> int:
    return jupyter_book(ROOT, ROOT)


def build_fast() -> int:
    missing = [n for n in toc_notebooks() if not (EXECUTED / f"{n}.ipynb").is_file()]
    if missing:
        print(f"error: not executed yet (run the notebook tests first): {missing}", file=sys.stderr)
        return 1
    if FAST_ROOT.exists():
        shutil.rmtree(FAST_ROOT)
    shutil.copytree(ROOT / "book", FAST_ROOT / "book")
    (FAST_ROOT / "notebooks").mkdir(parents=True)
    for name in toc_notebooks():
        shutil.copy(EXECUTED / f"{name}.ipynb", FAST_ROOT / "notebooks" / f"{name}.ipynb")
    shutil.copy(ROOT / "_toc.yml", FAST_ROOT / "_toc.yml")
    config = (ROOT / "_config.yml").read_text()
    config, n = re.subn(r"execute_notebooks:\s*\w+", "execute_notebooks: \"off\"", config)
    if n != 1:
        print("error: _config.yml has no execute_notebooks setting to switch off", file=sys.stderr)
        return 1
    (FAST_ROOT / "_config.yml").write_text(config)
    return jupyter_book(FAST_ROOT, FAST_ROOT)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--full", action="store_true")
    mode.add_argument("--fast", action="store_true")
    args = parser.parse_args()
    return build_full() if args.full else build_fast()


if __name__ == "__main__":
    sys.exit(main())
