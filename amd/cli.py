"""Command line: ``python -m amd reproduce NAME`` prints a result of the book as CSV; ``amd fit table1``
fits the unstated choices to Table 1; ``amd teach`` serves the teaching app.

The targets are :data:`amd.results.RESULTS`, the same functions the chapters call, so the numbers
printed here are the numbers in the book. ``python -m amd list`` names them with their chapters.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
from typing import Any, Callable, Sequence

from amd.results import RESULTS
from amd.results.base import Option, Result

__all__ = ["main", "write_csv", "MAX_RUNS", "MAX_ITERATIONS"]

#: Largest ``--runs``: every run of a cell is held in memory at once (10^5 runs of Table 1 need
#: about 1 GB); ask for more in several invocations with different seeds.
MAX_RUNS = 100_000
#: Largest ``--iterations`` and any other size option (per run).
MAX_ITERATIONS = 1_000_000
#: Largest ``--seed`` (numpy seeds are unbounded; this keeps the CSV readable).
MAX_SEED = 2**63 - 1
#: Largest ``--port``.
MAX_PORT = 65535
#: The upper limit of each integer option by name (others: :data:`MAX_ITERATIONS`).
_HIGH = {"runs": MAX_RUNS, "seeds": MAX_RUNS, "seed": MAX_SEED}


def write_csv(rows: Sequence[dict[str, Any]], columns: Sequence[str], stream: Any = None) -> None:
    """Write ``rows`` (dicts) as CSV with the given column order."""
    stream = sys.stdout if stream is None else stream
    writer = csv.DictWriter(stream, fieldnames=list(columns), lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _fmt(row[k]) for k in columns})


def _fmt(value: Any) -> Any:
    return repr(round(value, 6)) if isinstance(value, float) else value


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


def _add_option(parser: argparse.ArgumentParser, option: Option) -> None:
    flag = "--" + option.name.replace("_", "-")
    if option.kind == "int":
        high = _HIGH.get(option.name, MAX_ITERATIONS)
        parser.add_argument(flag, dest=option.name, type=_int_in(option.low, high), default=option.default,
                            help=_help(f"{option.help} (an integer in [{option.low}, {high}])"))
    else:
        parser.add_argument(flag, dest=option.name, default=option.default, choices=option.choices,
                            help=_help(option.help))


def _help(text: str | None) -> str | None:
    """``text`` for argparse, which reads ``%`` as a format code ("25 % lapses" broke ``--help``)."""
    return None if text is None else text.replace("%", "%%")


def _reproduce(result: Result) -> Callable[[argparse.Namespace], None]:
    def run(args: argparse.Namespace) -> None:
        kwargs = {n: getattr(args, n) for n in result.option_names() if getattr(args, n) is not None}
        if result.name == "table1" and (args.spec is not None or args.scheduler is not None):
            write_csv(_table1_on_engine(args, kwargs), result.columns)
        elif result.name == "sensitivity" and args.scheduler is not None:
            from amd.results.engine import Engine  # Dask: loaded only when asked for

            with Engine(args.scheduler, cache=False) as engine:
                write_csv(result(**kwargs, mapper=engine.map), result.columns)
        else:
            write_csv(result(**kwargs), result.columns)
    return run


def _table1_on_engine(args: argparse.Namespace, kwargs: dict[str, Any]) -> list[dict[str, Any]]:
    """Table 1 of a named specification (``--spec``) and/or on a Dask scheduler (``--scheduler``)."""
    from amd.results.family import named_spec, spec_run
    from amd.algorithms.registry import TABLE1_LEARNERS
    from amd.results.table1 import table1

    learner = kwargs.get("learner", "dudc")
    names = list(TABLE1_LEARNERS) if learner == "all" else [learner]
    options: dict[str, Any] = {}
    if args.spec is not None:
        if names != ["dudc"]:
            raise ValueError("--spec names a DUDC specification: use it with --learner dudc")
        config, task = spec_run(named_spec(args.spec))
        options = {"config": config, **task}
    calls = [{"runs": kwargs.get("runs", 100), "seed": kwargs.get("seed", 0), "learner": name, "dims": (dim,),
              **options} for name in names for dim in (2, 5, 10)]
    if args.scheduler is None:
        tables = [table1(**c) for c in calls]
    else:
        from amd.results.engine import Engine

        with Engine(args.scheduler, cache=False) as engine:
            tables = engine.map(table1, calls)
    return [row for t in tables for row in t]


def _fit(args: argparse.Namespace) -> None:
    from amd.results.engine import Engine, ProgressBar  # Dask: loaded only when asked for
    from amd.results.fit import FIT_COLUMNS, FitSettings, fit_rows, fit_table1, write_fit

    settings = FitSettings(budget=args.budget, seed=args.seed, runs=args.runs)
    cache = False if args.no_cache else args.cache
    with Engine(args.scheduler, workers=args.workers, cache=cache, progress=ProgressBar()) as engine:
        fit = fit_table1(engine, settings, cross_validate=not args.no_cv)
        engine.progress.close()
    if args.data is not None:
        write_fit(fit, args.data, command=" ".join(["python -m amd", *sys.argv[1:]]))
    write_csv(fit_rows(fit), FIT_COLUMNS)


def _list(args: argparse.Namespace) -> None:
    write_csv([{"name": r.name, "chapter": r.chapter, "summary": r.summary} for r in RESULTS],
              ("name", "chapter", "summary"))


def _teach(args: argparse.Namespace) -> None:
    from amd.app import server as app  # the app needs Voilà and ipywidgets: loaded only to serve it

    app.serve(port=args.port, open_browser=not args.no_browser)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="amd", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    rep = sub.add_parser("reproduce", help="print a result of the book as CSV")
    targets = rep.add_subparsers(dest="target", required=True, metavar="TARGET",
                                 title="targets (python -m amd list: each with its chapter)")
    for result in RESULTS:
        target = targets.add_parser(result.name, help=_help(result.summary), description=result.summary)
        for option in result.options:
            _add_option(target, option)
        if result.name == "table1":
            target.add_argument("--spec", default=None, choices=("adopted", "literal", "fitted"),
                                help="a named DUDC specification (default: the adopted one, Chapter 9)")
        if result.name in ("table1", "sensitivity"):
            target.add_argument("--scheduler", default=None, metavar="ADDRESS",
                                help="run on this Dask scheduler (tcp://host:port); default in-process")
        target.set_defaults(func=_reproduce(result), spec=None, scheduler=None)

    lst = sub.add_parser("list", help="list the results with their chapters (CSV)")
    lst.set_defaults(func=_list)

    fit = sub.add_parser("fit", help="fit the unstated choices to a result of the paper; print CSV")
    fits = fit.add_subparsers(dest="target", required=True)
    ft1 = fits.add_parser("table1", help="fit DUDC's unstated choices to Table 1 (Sec. 5.5)")
    ft1.add_argument("--budget", type=_int_in(20, MAX_ITERATIONS), default=200,
                     help="evaluations of the main search (cross-validation: a third as many per fold)")
    ft1.add_argument("--seed", type=_int_in(0, MAX_SEED), default=0, help="seed of the search")
    ft1.add_argument("--runs", type=_int_in(1, MAX_RUNS), default=100, help="runs per cell and seed")
    ft1.add_argument("--scheduler", default=None, metavar="ADDRESS",
                     help="an existing Dask scheduler (tcp://host:port); default a LocalCluster")
    ft1.add_argument("--workers", type=_int_in(1, 1024), default=None,
                     help="LocalCluster workers (default: one per core)")
    ft1.add_argument("--cache", default=None, metavar="DIR", help="cache folder (default .cache/fit)")
    ft1.add_argument("--no-cache", action="store_true", help="do not read or write the cache")
    ft1.add_argument("--no-cv", action="store_true", help="skip the cross-validation")
    ft1.add_argument("--data", default=None, metavar="DIR",
                     help="also write DIR/fit_table1.csv and DIR/fit_table1.json with provenance")
    ft1.set_defaults(func=_fit)

    teach = sub.add_parser("teach", help="serve the teaching app (Voila) on 127.0.0.1")
    teach.add_argument("--port", type=_int_in(1, MAX_PORT), default=8866)
    teach.add_argument("--no-browser", action="store_true")
    teach.set_defaults(func=_teach)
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
