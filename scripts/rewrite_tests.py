"""Write pytest's assertion-rewritten bytecode of the test modules once, before a test run (``make test-bytecode``).

pytest compiles each test module (``test_*.py``, ``conftest.py``) with its asserts rewritten, and keeps that
code in ``__pycache__/NAME.cpython-311-pytest-VERSION.pyc`` — unless ``PYTHONDONTWRITEBYTECODE`` is set, as
on this project's machines: then every pytest process rewrites every test module again when it collects
(about 3 s of a core for the some 80 modules; ``make test`` starts three such processes at the same moment,
before any test runs). pytest reads such a file whatever that setting, and uses it only when the hash
of its source matches (a checked hash-based pyc, PEP 552), so a stale one is never used.

This writes those files with pytest's own functions, the way its import hook does (the rewrite of a
run without ``enable_assertion_pass_hook``, which this project never sets), on every core;
``tests/book/test_bytecode.py`` checks that they hold the code pytest writes itself, and that pytest uses them.
A module whose file is up to date is skipped; the files are written atomically.

Usage: ``python scripts/rewrite_tests.py [FOLDER ...]`` (default ``tests``).
"""

from __future__ import annotations

import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Fewer modules than this are written in this process: starting the workers would cost more.
SERIAL_BELOW = 8


def modules(folders: list[Path]) -> list[Path]:
    """The files pytest rewrites under ``folders``: its default ``python_files`` (``test_*.py``,
    ``*_test.py``, the project sets no other) and ``conftest.py``."""
    out: set[Path] = set()
    for folder in folders:
        for pattern in ("test_*.py", "*_test.py", "conftest.py"):
            out.update(p for p in folder.rglob(pattern) if "__pycache__" not in p.parts)
    return sorted(out)


def _pyc(source: Path) -> Path:
    from _pytest.assertion.rewrite import PYC_TAIL, get_cache_dir

    return get_cache_dir(source) / (source.name[:-3] + PYC_TAIL)


def write(source: Path) -> bool:
    """Write the rewritten bytecode of ``source`` where pytest looks for it; False if it was up to date
    or cannot be written there (a read-only folder: pytest then rewrites the module itself, as it does
    without this script)."""
    from _pytest.assertion.rewrite import _read_pyc, _rewrite_test, _write_pyc_fp

    pyc = _pyc(source)
    if _read_pyc(source, pyc) is not None:
        return False
    source_hash, code = _rewrite_test(source, None)  # type: ignore[arg-type] - no config: pytest's defaults
    partial = pyc.with_name(f"{pyc.name}.{os.getpid()}")
    try:
        pyc.parent.mkdir(exist_ok=True)
        with open(partial, "wb") as f:
            _write_pyc_fp(f, source_hash, code)
        os.replace(partial, pyc)
    except OSError:
        _remove(partial)
        return False
    return True


def _remove(path: Path) -> None:
    try:
        path.unlink(missing_ok=True)
    except OSError:  # its folder is not one: nothing was written
        pass


def _write_all(sources: list[str]) -> int:
    return sum(write(Path(s)) for s in sources)


def _pytest_has_them() -> bool:
    """Whether this pytest has the functions used here (they are internal: a later pytest may not)."""
    try:
        from _pytest.assertion import rewrite
    except ImportError:
        return False
    return all(hasattr(rewrite, n) for n in ("_read_pyc", "_rewrite_test", "_write_pyc_fp", "PYC_TAIL",
                                             "get_cache_dir"))


def main(argv: list[str]) -> int:
    folders = [Path(a) for a in argv] or [ROOT / "tests"]
    missing = [str(f) for f in folders if not f.is_dir()]
    if missing:
        print(f"rewrite_tests: no such folder: {', '.join(missing)}", file=sys.stderr)
        return 2
    if not _pytest_has_them():
        print("rewrite_tests: this pytest lacks the functions it uses; skipped (each pytest process rewrites "
              "the test modules itself, as before)", file=sys.stderr)
        return 0
    files = [str(p) for p in modules(folders)]
    jobs = min(len(os.sched_getaffinity(0)), len(files))
    if jobs <= 1 or len(files) < SERIAL_BELOW:
        _write_all(files)
        return 0
    with ProcessPoolExecutor(jobs) as pool:  # interleaved chunks: the long modules spread over the cores
        list(pool.map(_write_all, [files[i::jobs] for i in range(jobs)]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
