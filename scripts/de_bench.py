#!/usr/bin/env python3
"""scipy's differential evolution on imita's test-function catalogue, side by side
with `imita bench-search`: the same functions, boxes and minima
(plugins/search/src/functions.rs), seeds 0..49, at most 5000 evaluations, success
when the best value is within 1e-4 (1 + |f*|) of f*; evaluations to success are
counted by a wrapper (the first evaluation that reaches the tolerance).

    pip install scipy && python3 scripts/de_bench.py [SEEDS] [BUDGET] [DIM]

With DIM, only the functions of any dimension run, at DIM (as
`imita bench-search --dim DIM`).
"""
import math
import sys

import numpy as np
from scipy.optimize import differential_evolution

PI, E = math.pi, math.e


def paper(x):
    return sum(v * v - (i + 1) * v for i, v in enumerate(x)) + 40.0 * np.prod(np.sin(x))


SA = [[4, 4, 4, 4], [1, 1, 1, 1], [8, 8, 8, 8], [6, 6, 6, 6], [3, 7, 3, 7], [2, 9, 2, 9], [5, 5, 3, 3],
      [8, 1, 8, 1], [6, 2, 6, 2], [7, 3.6, 7, 3.6]]
SC = [0.1, 0.2, 0.2, 0.4, 0.4, 0.6, 0.3, 0.7, 0.5, 0.5]


def shekel(k):
    return lambda x: -sum(1.0 / (sum((x[j] - SA[i][j]) ** 2 for j in range(4)) + SC[i]) for i in range(k))


HAL = [1.0, 1.2, 3.0, 3.2]
H3A = [[3, 10, 30], [0.1, 10, 35], [3, 10, 30], [0.1, 10, 35]]
H3P = [[0.3689, 0.1170, 0.2673], [0.4699, 0.4387, 0.7470], [0.1091, 0.8732, 0.5547], [0.0381, 0.5743, 0.8828]]
H6A = [[10, 3, 17, 3.5, 1.7, 8], [0.05, 10, 17, 0.1, 8, 14], [3, 3.5, 1.7, 10, 17, 8], [17, 8, 0.05, 10, 0.1, 14]]
H6P = [[0.1312, 0.1696, 0.5569, 0.0124, 0.8283, 0.5886], [0.2329, 0.4135, 0.8307, 0.3736, 0.1004, 0.9991],
       [0.2348, 0.1451, 0.3522, 0.2883, 0.3047, 0.6650], [0.4047, 0.8828, 0.8732, 0.5743, 0.1091, 0.0381]]


def hartmann(a, p, n):
    return lambda x: -sum(HAL[i] * math.exp(-sum(a[i][j] * (x[j] - p[i][j]) ** 2 for j in range(n))) for i in range(4))


def rastrigin(x):
    return 10.0 * len(x) + sum(v * v - 10.0 * math.cos(2 * PI * v) for v in x)


SX = 420.968746359982


def schwefel(x):
    return 418.9828872724338 * len(x) - sum(v * math.sin(math.sqrt(abs(v))) for v in x)


def griewank(x):
    return 1.0 + sum(v * v for v in x) / 4000.0 - np.prod([math.cos(v / math.sqrt(i + 1)) for i, v in enumerate(x)])


def branin(x):
    b, c, t = 5.1 / (4 * PI * PI), 5 / PI, 1 / (8 * PI)
    return (x[1] - b * x[0] ** 2 + c * x[0] - 6) ** 2 + 10 * (1 - t) * math.cos(x[0]) + 10


def camel(x):
    a, b = x
    return (4 - 2.1 * a * a + a ** 4 / 3) * a * a + a * b + (-4 + 4 * b * b) * b * b


def goldstein(x):
    a, b = x
    return (1 + (a + b + 1) ** 2 * (19 - 14 * a + 3 * a * a - 14 * b + 6 * a * b + 3 * b * b)) * (
        30 + (2 * a - 3 * b) ** 2 * (18 - 32 * a + 12 * a * a + 48 * b - 36 * a * b + 27 * b * b))


def ackley(x):
    m = len(x)
    s = math.sqrt(sum(v * v for v in x) / m)
    c = sum(math.cos(2 * PI * v) for v in x) / m
    return -20 * math.exp(-0.2 * s) - math.exp(c) + 20 + E


def rosenbrock(x):
    return sum(100 * (x[i + 1] - x[i] ** 2) ** 2 + (1 - x[i]) ** 2 for i in range(len(x) - 1))


FREE = {  # functions of any dimension: box per coordinate and minimum at m
    "rastrigin": ((-5.12, 5.12), lambda m: 0.0),
    "schwefel": ((-500, 500), lambda m: schwefel([SX] * m)),
    "griewank": ((-600, 600), lambda m: 0.0),
    "ackley": ((-32.768, 32.768), lambda m: 0.0),
    "rosenbrock": ((-5, 10), lambda m: 0.0),
}

SUITE = [
    ("paper", paper, [(-10, 10)] * 4, -42.92576855625333),
    ("shekel5", shekel(5), [(0, 10)] * 4, -10.15319967905823),
    ("shekel7", shekel(7), [(0, 10)] * 4, -10.40294056681865),
    ("shekel10", shekel(10), [(0, 10)] * 4, -10.53640981669204),
    ("hartmann3", hartmann(H3A, H3P, 3), [(0, 1)] * 3, -3.862779787332663),
    ("hartmann6", hartmann(H6A, H6P, 6), [(0, 1)] * 6, -3.322368011415515),
    ("rastrigin", rastrigin, [(-5.12, 5.12)] * 4, 0.0),
    ("schwefel", schwefel, [(-500, 500)] * 4, schwefel([SX] * 4)),
    ("griewank", griewank, [(-600, 600)] * 4, 0.0),
    ("branin", branin, [(-5, 10), (0, 15)], 0.3978873577297381),
    ("camel", camel, [(-3, 3), (-2, 2)], -1.031628453489877),
    ("goldstein-price", goldstein, [(-2, 2)] * 2, 3.0),
    ("ackley", ackley, [(-32.768, 32.768)] * 4, 0.0),
    ("rosenbrock", rosenbrock, [(-5, 10)] * 4, 0.0),
]


class Budget(Exception):
    pass


def run(f, bounds, f_star, seed, budget):
    tol = 1e-4 * (1 + abs(f_star))
    state = {"n": 0, "hit": None, "best": math.inf}

    def g(x):
        if state["n"] >= budget:
            raise Budget
        state["n"] += 1
        v = f(list(x))
        if v < state["best"]:
            state["best"] = v
            if state["hit"] is None and v - f_star <= tol:
                state["hit"] = state["n"]
        return v

    try:
        differential_evolution(g, bounds, seed=seed, maxiter=100000, tol=1e-12)
    except Budget:
        pass
    return state["hit"]


def main():
    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 50
    budget = int(sys.argv[2]) if len(sys.argv) > 2 else 5000
    dim = int(sys.argv[3]) if len(sys.argv) > 3 else None
    suite = SUITE
    if dim is not None:
        suite = [(n, f, [FREE[n][0]] * dim, FREE[n][1](dim)) for n, f, _, _ in SUITE if n in FREE]
    print(f"scipy differential_evolution (defaults: best1bin, popsize 15, polish by L-BFGS-B), {seeds} seeds, {budget} evaluations")
    for name, f, bounds, f_star in suite:
        hits = [run(f, bounds, f_star, s, budget) for s in range(seeds)]
        ok = sorted(h for h in hits if h is not None)
        med = ok[len(ok) // 2] if ok else None
        name = f"{name} ({len(bounds)})"
        print(f"{name:<21} success {100.0 * len(ok) / seeds:5.1f}%  median evals to success {med if med else '-':>6}")


if __name__ == "__main__":
    main()
