"""Benchmark: IHDR update/retrieve latency against brute force and a rebuilt k-d tree.

One stream of 500-D contexts (``amd.results.memory.relevant_regression``: x ~ N(0, I), two
relevant dimensions) grows every memory to 10³, 10⁴ and 10⁵ stored samples; at each size, side by
side in the same run and on the same queries:

* **IHDR** (``amd.memory.IHDR``, default parameters): mean time of the next ``--updates``
  ``update`` calls and of ``--queries`` ``retrieve`` calls;
* **IHDR, stable ids** (``freeze_depth=0``, nodes frozen at birth: the brain's setting), the same;
* **brute force (numpy)**: exact 1-NN scan ``argmin(‖x_j‖² − 2 x_j·q)`` over the stored array;
  an update is writing one row into a preallocated array;
* **cKDTree (rebuilt)**: ``scipy.spatial.cKDTree`` on all stored samples; to stay exact after
  every insertion it must be rebuilt, so its update latency is one build; retrieval is
  ``query(q, k=1)``.

Targets (issue 4): IHDR retrieval ≤ 1 ms at 10⁵ stored, ≥ 10× faster than brute force there, and
growth sublinear in the number stored (a log-log slope below 1). The test MSE of the retrieved
outputs is printed too. BLAS runs single-threaded by default (``--threads``) so that the
comparison does not depend on what else the machine is doing with its other cores.

Usage::

    python benchmarks/bench_memory.py            # 1e3, 1e4, 1e5 (a few minutes)
    python benchmarks/bench_memory.py --quick    # 1e3, 3e3
"""

from __future__ import annotations

import argparse
import os
import sys
import time


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="small sizes (1e3, 3e3)")
    parser.add_argument("--sizes", type=int, nargs="+", help="stored sizes to measure at")
    parser.add_argument("--dim", type=int, default=500, help="input dimension (default 500)")
    parser.add_argument("--queries", type=int, default=200, help="timed retrievals per size")
    parser.add_argument("--updates", type=int, default=200, help="timed updates per size")
    parser.add_argument("--kdtree-queries", type=int, default=20,
                        help="timed cKDTree queries per size (they are slow in 500-D)")
    parser.add_argument("--threads", type=int, default=1, help="BLAS threads (default 1)")
    parser.add_argument("--seed", type=int, default=0)
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(args.threads)  # before numpy is imported
    import numpy as np
    from scipy.spatial import cKDTree

    from amd.memory import IHDR
    from amd.results.memory import relevant_regression

    sizes = sorted(args.sizes or ((1000, 3000) if args.quick else (1000, 10_000, 100_000)))
    rng = np.random.default_rng(args.seed)
    total = sizes[-1] + args.updates * len(sizes)
    x, y = relevant_regression(total, args.dim, rng)
    queries, query_y = relevant_regression(args.queries, args.dim, rng)

    ihdr = IHDR(args.dim, 1)
    stable = IHDR(args.dim, 1, freeze_depth=0)
    stored_sq = np.empty(total)
    filled = 0
    rows = []

    def timed(fn, items) -> tuple[list, float, float]:
        """``[fn(item) ...]`` and the mean wall-clock and CPU seconds per call."""
        wall, cpu = time.perf_counter(), time.process_time()
        out = [fn(item) for item in items]
        return (out, (time.perf_counter() - wall) / len(items),
                (time.process_time() - cpu) / len(items))

    def grow(count: int) -> tuple[float, float, float]:
        """Stream ``count`` samples into both IHDRs and the brute-force array: mean IHDR wall and
        CPU seconds, mean brute-force seconds, mean stable-IHDR wall and CPU seconds."""
        nonlocal filled
        _, elapsed, cpu = timed(lambda i: ihdr.update(x[i], y[i]), range(filled, filled + count))
        _, s_elapsed, s_cpu = timed(lambda i: stable.update(x[i], y[i]), range(filled, filled + count))
        start = time.perf_counter()
        for i in range(filled, filled + count):  # brute force: write the row (x is preallocated)
            stored_sq[i] = x[i] @ x[i]
        brute_elapsed = time.perf_counter() - start
        filled += count
        return elapsed, cpu, brute_elapsed / count, s_elapsed, s_cpu

    build_start = time.perf_counter()
    for size in sizes:
        grow(size - filled)
        n = filled
        # retrieval, same queries for every method
        ihdr_pred, ihdr_ret, ihdr_ret_cpu = timed(lambda q: ihdr.retrieve(q)[0], queries)
        stable_pred, stable_ret, stable_ret_cpu = timed(lambda q: stable.retrieve(q)[0], queries)
        nearest, brute_ret, brute_ret_cpu = timed(
            lambda q: int(np.argmin(stored_sq[:n] - 2.0 * (x[:n] @ q))), queries)
        nearest = np.array(nearest)
        (tree,), tree_build, tree_build_cpu = timed(lambda rows: cKDTree(x[:rows]), [n])
        kq = queries[: args.kdtree_queries]
        tree_nearest, tree_ret, tree_ret_cpu = timed(lambda q: tree.query(q, k=1)[1], kq)
        assert np.array_equal(tree_nearest, nearest[: len(kq)]), "k-d tree and scan disagree"
        del tree
        ihdr_mse = float(np.mean((np.array(ihdr_pred) - query_y[:, 0]) ** 2))
        stable_mse = float(np.mean((np.array(stable_pred) - query_y[:, 0]) ** 2))
        brute_mse = float(np.mean((y[nearest, 0] - query_y[:, 0]) ** 2))
        stats = {"depth": ihdr.depth(), "leaves": ihdr.n_leaves(), "prototypes": len(ihdr),
                 "mbytes": ihdr.memory_bytes() / 1e6}
        # updates at this size (they stay in the memory; the next size continues the stream)
        ihdr_upd, ihdr_upd_cpu, brute_upd, stable_upd, stable_upd_cpu = grow(args.updates)
        rows.append({"n": n, "ihdr_upd": ihdr_upd, "ihdr_upd_cpu": ihdr_upd_cpu,
                     "stable_upd": stable_upd, "stable_upd_cpu": stable_upd_cpu,
                     "stable_ret": stable_ret, "stable_ret_cpu": stable_ret_cpu,
                     "stable_mse": stable_mse,
                     "ihdr_ret": ihdr_ret, "ihdr_ret_cpu": ihdr_ret_cpu, "ihdr_mse": ihdr_mse,
                     "brute_upd": brute_upd, "brute_upd_cpu": brute_upd, "brute_ret": brute_ret,
                     "brute_ret_cpu": brute_ret_cpu, "brute_mse": brute_mse,
                     "tree_upd": tree_build, "tree_upd_cpu": tree_build_cpu, "tree_ret": tree_ret,
                     "tree_ret_cpu": tree_ret_cpu, **stats})
        print(f"  measured at {n} stored ({time.perf_counter() - build_start:.0f} s so far)",
              file=sys.stderr, flush=True)

    us = 1e6
    print(f"\nIHDR memory benchmark: d = {args.dim}, {args.queries} queries "
          f"({args.kdtree_queries} for cKDTree), {args.updates} updates per size, "
          f"BLAS threads = {args.threads}, numpy {np.__version__}\n")
    header = (f"{'stored':>8} | {'method':<20} | {'update µs':>11} | {'(CPU)':>11} | "
              f"{'retrieve µs':>12} | {'(CPU)':>10} | {'test MSE':>8}")
    print(header)
    print("-" * len(header))
    for r in rows:
        for name, key, mse in [("IHDR", "ihdr", f"{r['ihdr_mse']:.3f}"),
                               ("IHDR, stable ids", "stable", f"{r['stable_mse']:.3f}"),
                               ("brute force (numpy)", "brute", f"{r['brute_mse']:.3f}"),
                               ("cKDTree (rebuilt)", "tree", "same")]:
            print(f"{r['n']:>8} | {name:<20} | {r[key + '_upd'] * us:>11.1f} | "
                  f"{r[key + '_upd_cpu'] * us:>11.1f} | {r[key + '_ret'] * us:>12.1f} | "
                  f"{r[key + '_ret_cpu'] * us:>10.1f} | {mse:>8}")
    print()
    print("(wall-clock means; CPU = process time, which leaves out waiting for a busy machine;\n"
          " brute-force update = writing one row, timed in wall-clock only)\n")
    print(f"{'stored':>8} | {'brute/IHDR':>10} | {'kdtree/IHDR':>11} | {'depth':>5} | "
          f"{'leaves':>6} | {'prototypes':>10} | {'IHDR MB':>8}")
    for r in rows:
        print(f"{r['n']:>8} | {r['brute_ret'] / r['ihdr_ret']:>10.1f} | "
              f"{r['tree_ret'] / r['ihdr_ret']:>11.1f} | {r['depth']:>5} | {r['leaves']:>6} | "
              f"{r['prototypes']:>10} | {r['mbytes']:>8.1f}")
    if len(rows) > 1:
        first, last = rows[0], rows[-1]
        span = np.log(last["n"] / first["n"])
        print("\nlog-log growth of retrieval time from "
              f"{first['n']} to {last['n']} stored (1 = linear):")
        for key, name in [("ihdr_ret", "IHDR"), ("brute_ret", "brute force"),
                          ("tree_ret", "cKDTree")]:
            print(f"  {name:<12} {np.log(last[key] / first[key]) / span:5.2f}")
        slope = np.log(last["ihdr_ret"] / first["ihdr_ret"]) / span
        print(f"\ntargets at {last['n']} stored: retrieve <= 1 ms: "
              f"{'yes' if last['ihdr_ret'] <= 1e-3 else 'NO'} ({last['ihdr_ret'] * us:.0f} µs); "
              f">= 10x faster than brute force: "
              f"{'yes' if last['brute_ret'] >= 10 * last['ihdr_ret'] else 'NO'} "
              f"({last['brute_ret'] / last['ihdr_ret']:.1f}x); sublinear growth: "
              f"{'yes' if slope < 1 else 'NO'} (slope {slope:.2f})")


if __name__ == "__main__":
    main()
