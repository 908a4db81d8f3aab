#!/usr/bin/env python3
"""Globex against pycma's BIPOP-CMA-ES and scipy's differential evolution on the transformed
catalogue, side by side in one run: the same functions (imita's own code, rotated and
shifted as BBOB moves its functions: f(x* + R (x - x_opt)), R a seeded rotation, x_opt
seeded within 0.8 of each half-side), boxes, seeds and budget.

Every searcher calls the same objective, `imita.TestFunction(name, dim, rotate=seed,
shift=seed)`; globex through `imita.search(..., batch=True)`. A run succeeds when its best
value within the budget is within 1e-4 (1 + |f*|) of the minimum (imita bench-search's rule);
the table gives the success rate and the median evaluations to success.

    python3 -m venv /tmp/v && /tmp/v/bin/pip install ./python cma scipy
    /tmp/v/bin/python scripts/transformed_bench.py [--seeds 20] [--dims 4,8] [--per-dim 2500]
"""

import argparse
import math
import statistics

import numpy as np

import imita

FUNCTIONS = ["rastrigin", "griewank", "ackley", "schaffer-f7", "rosenbrock", "ellipsoid"]


class Counted:
    """The objective, counting evaluations and noting when the target was first reached;
    beyond the budget it answers the worst value seen so that no peer gains from overrun."""

    def __init__(self, f, budget, target):
        self.f, self.budget, self.target = f, budget, target
        self.evals, self.best, self.hit = 0, math.inf, None

    def one(self, x):
        if self.evals >= self.budget:
            return 1e300
        self.evals += 1
        v = self.f(np.asarray(x, dtype=float))
        if v < self.best:
            self.best = v
            if self.hit is None and v <= self.target:
                self.hit = self.evals
        return v

    def many(self, X):
        return np.array([self.one(x) for x in X])


def run_globex(tf, budget, seed, target):
    c = Counted(tf, budget, target)
    imita.search(c.many, tf.bounds, max_evals=budget, seed=seed, batch=True)
    return c


def run_cma(tf, budget, seed, target):
    import cma

    c = Counted(tf, budget, target)
    lo = np.array([b[0] for b in tf.bounds])
    hi = np.array([b[1] for b in tf.bounds])
    rng = np.random.default_rng(seed)
    x0 = lo + (hi - lo) * rng.random(len(lo))
    opts = {"bounds": [list(lo), list(hi)], "maxfevals": budget, "seed": seed + 1, "verbose": -9,
            "tolfun": 1e-12, "tolx": 1e-12}
    try:
        cma.fmin2(c.one, x0, 0.3 * float(np.max(hi - lo)), opts, restarts=9, bipop=True)
    except Exception:  # noqa: BLE001 - a peer's own stop (budget answers) ends its run
        pass
    return c


def run_de(tf, budget, seed, target):
    from scipy.optimize import differential_evolution

    c = Counted(tf, budget, target)
    m = tf.dim
    popsize = 15
    maxiter = max(1, budget // (popsize * m) - 1)
    differential_evolution(c.one, tf.bounds, seed=seed, maxiter=maxiter, popsize=popsize, tol=0, polish=False)
    return c


PEERS = {"globex": run_globex, "bipop-cma-es": run_cma, "scipy-de": run_de}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--dims", default="4,8")
    ap.add_argument("--per-dim", type=int, default=2500)
    ap.add_argument("--functions", default=",".join(FUNCTIONS))
    a = ap.parse_args()
    imita.configure(use_db=False)
    print(f"success / median evaluations to success; {a.seeds} seeds, budget {a.per_dim} m, rotated and shifted")
    print(f"| function (m) | {' | '.join(PEERS)} |")
    print("|---|" + "---:|" * len(PEERS))
    for m in [int(d) for d in a.dims.split(",")]:
        for name in a.functions.split(","):
            cells = []
            for peer, run in PEERS.items():
                hits = []
                for seed in range(a.seeds):
                    tf = imita.TestFunction(name, m, rotate=seed, shift=seed)
                    target = tf.f_star + 1e-4 * (1 + abs(tf.f_star))
                    c = run(tf, a.per_dim * m, seed, target)
                    if c.hit is not None:
                        hits.append(c.hit)
                rate = 100.0 * len(hits) / a.seeds
                med = f" / {statistics.median(hits):.0f}" if hits else ""
                cells.append(f"{rate:.0f}%{med}")
            print(f"| {name} ({m}) | {' | '.join(cells)} |", flush=True)


if __name__ == "__main__":
    main()
