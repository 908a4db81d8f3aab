"""What imita.search costs from Python above the objective itself (issue: "imita in Python").

For each searcher at m = 10, Rosenbrock's function (numpy) is searched from Python two ways in one run:
  batch   imita.search(f, batch=True): one Python call per series,
  point   imita.search(f): one Python call per trial point.
The objective's own time is measured by replaying exactly the points the search asked
for (the same series, in the same order) through the same callable without imita;
overhead = (search time - replay time) / evaluations. That overhead holds the searcher's
own work too, so the same search is also timed inside the engine (`imita search
--function rosenbrock`, a Rust objective, one thread; the process start-up subtracted):
"binding" is the overhead less that native time, what the package adds.

    python python/benches/overhead.py [--evals 50000] [--repeats 5]
"""

import argparse
import os
import pathlib
import subprocess
import time

import numpy as np

import imita


# Rosenbrock's function over the catalogue's box [-5, 10]^m, as `imita search --function
# rosenbrock` computes it natively: the searchers then walk the same landscape both ways
def rosen_batch(X):
    return (100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2).sum(axis=1)


def rosen_point(x):
    return float((100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2).sum())


def replay_batch(f, X, sizes):
    t = time.perf_counter()
    at = 0
    for n in sizes:
        f(X[at : at + n])
        at += n
    return time.perf_counter() - t


def replay_point(f, X):
    t = time.perf_counter()
    for x in X:
        f(x)
    return time.perf_counter() - t


ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = pathlib.Path(os.environ.get("IMITA_BIN", ROOT / "target" / "release" / "imita"))


def native(searcher, dim, evals, repeats):
    """Seconds per trial point of the same search inside the engine (start-up subtracted)."""
    def run(n):
        args = [str(BIN), "--no-db", "search", "--function", "rosenbrock", "--dim", str(dim), "--searcher", searcher,
                "--max-evals", str(n), "--threads", "1", "--seed", "1", "--json"]
        best = float("inf")
        for _ in range(repeats):
            t = time.perf_counter()
            subprocess.run(args, check=True, capture_output=True)
            best = min(best, time.perf_counter() - t)
        return best
    return (run(evals) - run(1)) / evals


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--evals", type=int, default=50_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--dim", type=int, default=10)
    a = ap.parse_args()
    imita.configure(use_db=False)
    bounds = [(-5.0, 10.0)] * a.dim
    print(f"m = {a.dim}, {a.evals} evaluations, best of {a.repeats}; microseconds per trial point")
    print(f"{'searcher':<8} {'mode':<6} {'search':>9} {'objective':>10} {'overhead':>9} {'native':>8} {'binding':>8}")
    for searcher in ["random", "lptau", "globex"]:
        nat = native(searcher, a.dim, a.evals, a.repeats) * 1e6
        for mode in ["batch", "point"]:
            # the least time of the search and the least of its replay, each over the repeats
            search_s, replay_s, evals = float("inf"), float("inf"), 0
            for _ in range(a.repeats):
                sizes = []
                if mode == "batch":
                    def f(X):
                        sizes.append(len(X))
                        return rosen_batch(X)
                else:
                    f = rosen_point
                t = time.perf_counter()
                r = imita.search(f, bounds, searcher=searcher, max_evals=a.evals, batch=(mode == "batch"), seed=1)
                search_s = min(search_s, time.perf_counter() - t)
                X = np.ascontiguousarray(r.history_x)
                for _ in range(2):
                    obj = replay_batch(rosen_batch, X, sizes) if mode == "batch" else replay_point(rosen_point, X)
                    replay_s = min(replay_s, obj)
                evals = r.evaluations
            best = (search_s / evals * 1e6, replay_s / evals * 1e6)
            over = best[0] - best[1]
            print(f"{searcher:<8} {mode:<6} {best[0]:9.2f} {best[1]:10.2f} {over:9.2f} {nat:8.2f} {over - nat:8.2f}")


if __name__ == "__main__":
    main()
