"""Command line: ``python -m amd reproduce NAME`` prints a result of the paper as CSV; ``amd teach``
serves the teaching app.

Every ``reproduce`` target calls the same experiment function as the book chapter, so the numbers
printed here are the numbers in the book.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import os
import sys
from typing import Any, Callable, Sequence

__all__ = ["main", "write_csv", "MAX_RUNS", "MAX_ITERATIONS"]


def write_csv(rows: Sequence[dict[str, Any]], columns: Sequence[str], stream: Any = None) -> None:
    """Write ``rows`` (dicts) as CSV with the given column order."""
    stream = sys.stdout if stream is None else stream
    writer = csv.DictWriter(stream, fieldnames=list(columns), lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _fmt(row[k]) for k in columns})


def _fmt(value: Any) -> Any:
    return repr(round(value, 6)) if isinstance(value, float) else value


#: Largest ``--runs``: every run of a cell is held in memory at once (10^5 runs of Table 1 need
#: about 1 GB); ask for more in several invocations with different seeds.
MAX_RUNS = 100_000
#: Largest ``--iterations`` (per run).
MAX_ITERATIONS = 1_000_000
#: Largest ``--seed`` (numpy seeds are unbounded; this keeps the CSV readable).
MAX_SEED = 2**63 - 1
#: Largest ``--port``.
MAX_PORT = 65535


def _int_in(low: int, high: int) -> Callable[[str], int]:
    """An argparse type accepting integers in ``[low, high]`` with a clear message otherwise."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"expected an integer in [{low}, {high}], got {text!r}") from exc
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected an integer in [{low}, {high}], got {value}")
        return value
    return parse


_runs = _int_in(1, MAX_RUNS)
_iterations = _int_in(1, MAX_ITERATIONS)
_seed = _int_in(0, MAX_SEED)
_port = _int_in(1, MAX_PORT)


def _table1(args: argparse.Namespace) -> None:
    from amd.results.table1 import LEARNERS, TABLE1_COLUMNS, TABLE1_LEARNERS, _load_optional_learners, table1

    _load_optional_learners()
    names = list(TABLE1_LEARNERS) if args.learner == "all" else [args.learner]
    for name in names:
        if name not in LEARNERS:
            raise SystemExit(f"error: --learner must be one of {('all', *LEARNERS)}, got {name!r}")
    rows = [row for name in names for row in table1(runs=args.runs, seed=args.seed, learner=name)]
    write_csv(rows, TABLE1_COLUMNS)


def _lazy(module: str, func: str, columns: str, **kwargs_from_args: str) -> Callable[[argparse.Namespace], None]:
    """A reproduce target implemented in another module (imported only when asked for)."""
    def run(args: argparse.Namespace) -> None:
        mod = importlib.import_module(f"amd.{module}")
        kwargs = {k: getattr(args, v) for k, v in kwargs_from_args.items() if getattr(args, v) is not None}
        rows = getattr(mod, func)(**kwargs)
        write_csv(rows, getattr(mod, columns))
    return run


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="amd", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    rep = sub.add_parser("reproduce", help="print a result of the paper as CSV")
    targets = rep.add_subparsers(dest="target", required=True)

    t1 = targets.add_parser("table1", help="Table 1: steps to converge (Sec. 5.5)")
    t1.add_argument("--runs", type=_runs, default=100)
    t1.add_argument("--seed", type=_seed, default=0)
    t1.add_argument("--learner", default="dudc", help="a learner name or 'all'")
    t1.set_defaults(func=_table1)

    f10 = targets.add_parser("fig10", help="Fig. 10: HCGS convergence, nm = 30 and 100 (Sec. 5.6)")
    f10.add_argument("--runs", type=_runs, default=None)
    f10.add_argument("--iterations", type=_iterations, default=None)
    f10.add_argument("--seed", type=_seed, default=0)
    f10.set_defaults(func=_lazy("algorithms.hcgs", "fig10", "FIG10_COLUMNS", runs="runs",
                                iterations="iterations", seed="seed"))

    f9 = targets.add_parser("fig9", help="Fig. 9: vowel learning with the synthetic teacher (Sec. 5.5)")
    f9.add_argument("--iterations", type=_iterations, default=600)
    f9.add_argument("--runs", type=_runs, default=None)
    f9.add_argument("--seed", type=_seed, default=0)
    f9.set_defaults(func=_lazy("teaching.brain", "fig9", "FIG9_COLUMNS", iterations="iterations",
                               runs="runs", seed="seed"))

    ctx = targets.add_parser("context", help="context-based learning (Sec. 5.2)")
    ctx.add_argument("--iterations", type=_iterations, default=None)
    ctx.add_argument("--seed", type=_seed, default=0)
    ctx.set_defaults(func=_lazy("teaching.brain", "context_learning", "CONTEXT_COLUMNS",
                                iterations="iterations", seed="seed"))

    sens = targets.add_parser("sensitivity", help="Table 1's sensitivity to each unstated choice")
    sens.add_argument("--runs", type=_runs, default=None)
    sens.add_argument("--seed", type=_seed, default=0)
    sens.set_defaults(func=_lazy("results.sensitivity", "sensitivity", "SENSITIVITY_COLUMNS", runs="runs", seed="seed"))

    teach = sub.add_parser("teach", help="serve the teaching app (Voila) on 127.0.0.1")
    teach.add_argument("--port", type=_port, default=8866)
    teach.add_argument("--no-browser", action="store_true")
    teach.set_defaults(func=lambda a: importlib.import_module("amd.teaching.app").serve(port=a.port,
                                                                              open_browser=not a.no_browser))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m amd`` and the ``amd`` console script."""
    args = _parser().parse_args(argv)
    if sys.stdout is None or sys.stdout.closed:
        print("error: standard output is closed; redirect it to a file", file=sys.stderr)
        return 1
    try:
        code = args.func(args)
        sys.stdout.flush()
    except (ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except MemoryError:
        print("error: not enough memory for this run; use fewer --runs or --iterations", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `amd reproduce table1 | head`: the reader left, nothing is wrong
        _silence_stdout()
        return 0
    except OSError as exc:  # e.g. `> /dev/full`: one line, no traceback
        _silence_stdout()
        print(f"error: cannot write the output: {exc.strerror or exc}", file=sys.stderr)
        return 1
    return code if isinstance(code, int) else 0


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush cannot fail again."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except OSError:
        pass
