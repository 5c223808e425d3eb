"""Command line: ``python -m amd reproduce NAME`` prints a result of the paper as CSV; ``amd fit table1``
fits the unstated choices to Table 1; ``amd teach`` serves the teaching app.

Every ``reproduce`` target calls the same experiment function as the book chapter, so the numbers
printed here are the numbers in the book.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import sys
from typing import Any, Callable, Sequence

__all__ = ["main", "write_csv"]


def write_csv(rows: Sequence[dict[str, Any]], columns: Sequence[str], stream: Any = None) -> None:
    """Write ``rows`` (dicts) as CSV with the given column order."""
    stream = sys.stdout if stream is None else stream
    writer = csv.DictWriter(stream, fieldnames=list(columns), lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _fmt(row[k]) for k in columns})


def _fmt(value: Any) -> Any:
    return repr(round(value, 6)) if isinstance(value, float) else value


def _int_at_least(low: int) -> Callable[[str], int]:
    """An argparse type accepting integers ``>= low`` with a clear message otherwise."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {text!r}") from exc
        if value < low:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {value}")
        return value
    return parse


_positive_int = _int_at_least(1)
_nonneg_int = _int_at_least(0)


def _table1(args: argparse.Namespace) -> None:
    from amd.results.table1 import LEARNERS, TABLE1_COLUMNS, TABLE1_LEARNERS, _load_optional_learners, table1

    _load_optional_learners()
    names = list(TABLE1_LEARNERS) if args.learner == "all" else [args.learner]
    for name in names:
        if name not in LEARNERS:
            raise SystemExit(f"error: --learner must be one of {('all', *LEARNERS)}, got {name!r}")
    options: dict[str, Any] = {}
    if getattr(args, "spec", None) is not None:
        from amd.results.family import spec_run, named_spec

        if names != ["dudc"]:
            raise SystemExit("error: --spec names a DUDC specification: use it with --learner dudc")
        config, task = spec_run(named_spec(args.spec))
        options = {"config": config, **task}
    calls = [{"runs": args.runs, "seed": args.seed, "learner": name, "dims": (dim,), **options}
             for name in names for dim in (2, 5, 10)]
    if getattr(args, "scheduler", None) is None:
        tables = [table1(**c) for c in calls]
    else:
        from amd.results.engine import Engine

        with Engine(args.scheduler, cache=False) as engine:
            tables = engine.map(table1, calls)
    write_csv([row for t in tables for row in t], TABLE1_COLUMNS)


def _sensitivity(args: argparse.Namespace) -> None:
    from amd.results.sensitivity import SENSITIVITY_COLUMNS, sensitivity

    kwargs: dict[str, Any] = {"seed": args.seed}
    if args.runs is not None:
        kwargs["runs"] = args.runs
    if args.scheduler is None:
        rows = sensitivity(**kwargs)
    else:
        from amd.results.engine import Engine

        with Engine(args.scheduler, cache=False) as engine:
            rows = sensitivity(**kwargs, mapper=engine.map)
    write_csv(rows, SENSITIVITY_COLUMNS)


def _fit(args: argparse.Namespace) -> None:
    from amd.results.engine import Engine, ProgressBar
    from amd.results.fit import FIT_COLUMNS, FitSettings, fit_rows, fit_table1, write_fit

    settings = FitSettings(budget=args.budget, seed=args.seed, runs=args.runs)
    cache = False if args.no_cache else args.cache
    with Engine(args.scheduler, workers=args.workers, cache=cache, progress=ProgressBar()) as engine:
        fit = fit_table1(engine, settings, cross_validate=not args.no_cv)
        engine.progress.close()
    if args.data is not None:
        write_fit(fit, args.data, command=" ".join(["python -m amd", *sys.argv[1:]]))
    write_csv(fit_rows(fit), FIT_COLUMNS)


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
    t1.add_argument("--runs", type=_positive_int, default=100)
    t1.add_argument("--seed", type=_nonneg_int, default=0)
    t1.add_argument("--learner", default="dudc", help="a learner name or 'all'")
    t1.add_argument("--spec", default=None, choices=("adopted", "literal", "fitted"),
                    help="a named DUDC specification (default: the adopted one)")
    t1.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run on this Dask scheduler (tcp://host:port); default in-process")
    t1.set_defaults(func=_table1)

    f10 = targets.add_parser("fig10", help="Fig. 10: HCGS convergence, nm = 30 and 100 (Sec. 5.6)")
    f10.add_argument("--runs", type=_positive_int, default=None)
    f10.add_argument("--iterations", type=_positive_int, default=None)
    f10.add_argument("--seed", type=_nonneg_int, default=0)
    f10.set_defaults(func=_lazy("algorithms.hcgs", "fig10", "FIG10_COLUMNS", runs="runs",
                                iterations="iterations", seed="seed"))

    f9 = targets.add_parser("fig9", help="Fig. 9: vowel learning with the synthetic teacher (Sec. 5.5)")
    f9.add_argument("--iterations", type=_positive_int, default=600)
    f9.add_argument("--runs", type=_positive_int, default=None)
    f9.add_argument("--seed", type=_nonneg_int, default=0)
    f9.set_defaults(func=_lazy("teaching.brain", "fig9", "FIG9_COLUMNS", iterations="iterations",
                               runs="runs", seed="seed"))

    ctx = targets.add_parser("context", help="context-based learning (Sec. 5.2)")
    ctx.add_argument("--iterations", type=_positive_int, default=None)
    ctx.add_argument("--seed", type=_nonneg_int, default=0)
    ctx.set_defaults(func=_lazy("teaching.brain", "context_learning", "CONTEXT_COLUMNS",
                                iterations="iterations", seed="seed"))

    sens = targets.add_parser("sensitivity", help="Table 1's sensitivity to each unstated choice")
    sens.add_argument("--runs", type=_positive_int, default=None)
    sens.add_argument("--seed", type=_nonneg_int, default=0)
    sens.add_argument("--scheduler", default=None, metavar="ADDRESS",
                      help="run on this Dask scheduler (tcp://host:port); default in-process")
    sens.set_defaults(func=_sensitivity)

    fit = sub.add_parser("fit", help="fit the unstated choices to a result of the paper; print CSV")
    fits = fit.add_subparsers(dest="target", required=True)
    ft1 = fits.add_parser("table1", help="fit DUDC's unstated choices to Table 1 (Sec. 5.5)")
    ft1.add_argument("--budget", type=_int_at_least(20), default=200,
                     help="evaluations of the main search (cross-validation: a third as many per fold)")
    ft1.add_argument("--seed", type=_nonneg_int, default=0, help="seed of the search")
    ft1.add_argument("--runs", type=_positive_int, default=100, help="runs per cell and seed")
    ft1.add_argument("--scheduler", default=None, metavar="ADDRESS",
                     help="an existing Dask scheduler (tcp://host:port); default a LocalCluster")
    ft1.add_argument("--workers", type=_positive_int, default=None,
                     help="LocalCluster workers (default: one per core)")
    ft1.add_argument("--cache", default=None, metavar="DIR", help="cache folder (default .cache/fit)")
    ft1.add_argument("--no-cache", action="store_true", help="do not read or write the cache")
    ft1.add_argument("--no-cv", action="store_true", help="skip the cross-validation")
    ft1.add_argument("--data", default=None, metavar="DIR",
                     help="also write DIR/fit_table1.csv and DIR/fit_table1.json with provenance")
    ft1.set_defaults(func=_fit)

    teach = sub.add_parser("teach", help="serve the teaching app (Voila) on 127.0.0.1")
    teach.add_argument("--port", type=_positive_int, default=8866)
    teach.add_argument("--no-browser", action="store_true")
    teach.set_defaults(func=lambda a: importlib.import_module("amd.teaching.app").serve(port=a.port,
                                                                              open_browser=not a.no_browser))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m amd`` and the ``amd`` console script."""
    args = _parser().parse_args(argv)
    try:
        args.func(args)
    except (ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `amd reproduce table1 | head`: the reader left, nothing is wrong
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    return 0
