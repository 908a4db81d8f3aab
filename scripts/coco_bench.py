#!/usr/bin/env python3
"""imita's searcher against BIPOP-CMA-ES (pycma) and differential evolution (scipy) on COCO's bbob.

The same problems for all three: COCO's bbob suite (24 functions, the instances asked,
each rotated and shifted as COCO defines it), the same budget of --budget x dimension
evaluations per problem, independent restarts while budget is left, a run stopping once
COCO's final target f_opt + 1e-8 is hit. imita runs as `imita bench-coco` (built with
`--features coco`: COCO's C code through coco-rs); pycma and scipy through `cocoex`.
COCO's observer writes each algorithm's data folder under target/coco/exdata; `cocopp`
draws the comparison (runtime ECDFs per function group) into target/coco/ppdata, and the
table printed (and written with --markdown) is the fraction of the 51 standard targets
10^2 .. 10^-8 reached within 10^2 d, 10^3 d and 10^4 d evaluations, over functions,
instances and targets, per group.

A virtual environment with numpy, scipy, cma, coco-experiment and cocopp is made in
.venv-coco when they are missing.

Run: python3 scripts/coco_bench.py [--dims 5 10] [--instances 1-15] [--functions 1-24]
     [--budget 10000] [--algorithms imita bipop de] [--markdown FILE] [--figures DIR]
"""
import argparse
import glob
import os
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WORK = os.path.join(ROOT, "target", "coco")  # --work changes it
GROUPS = [("separable", range(1, 6)), ("moderate", range(6, 10)), ("ill-conditioned", range(10, 15)),
          ("multimodal", range(15, 20)), ("weak structure", range(20, 25))]
NAMES = {"imita": "imita-globex", "bipop": "pycma-bipop", "de": "scipy-de"}


def ensure_packages():
    venv = os.path.join(ROOT, ".venv-coco")
    try:
        import cma  # noqa: F401
        import cocoex  # noqa: F401
        import cocopp  # noqa: F401
        import scipy  # noqa: F401
        return
    except ImportError:
        if os.path.realpath(sys.prefix) == os.path.realpath(venv):
            raise  # installed, and still missing: say what
    py = os.path.join(venv, "bin", "python")
    if not os.path.exists(py):
        subprocess.check_call([sys.executable, "-m", "venv", venv])
    # cocopp imports six without declaring it
    subprocess.check_call([py, "-m", "pip", "install", "-q", "numpy", "scipy", "cma", "coco-experiment", "cocopp", "six"])
    os.execv(py, [py] + sys.argv)


def index_list(spec):
    """COCO's `1-5,7` syntax as a list."""
    out = []
    for part in spec.split(","):
        if "-" in part:
            a, b = part.split("-")
            out += list(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def run_imita(a, exe):
    cmd = [exe, "--no-db", "bench-coco", "--dims", ",".join(map(str, a.dims)), "--functions", a.functions,
           "--instances", a.instances, "--budget", str(a.budget), "--folder", NAMES["imita"], "--seed", str(a.seed)]
    subprocess.run(cmd, cwd=WORK, check=True, stdout=subprocess.DEVNULL)


def cocoex_problems(a, name, info):
    import cocoex
    cocoex.log_level("warning")
    suite = cocoex.Suite("bbob", f"instances: {a.instances}",
                         f"dimensions: {','.join(map(str, a.dims))} function_indices: {a.functions}")
    observer = cocoex.Observer("bbob", f"result_folder: {name} algorithm_name: {name} algorithm_info: \"{info}\"")
    for problem in suite:
        problem.observe_with(observer)
        yield problem
        problem.free()


class Spent(Exception):
    """The problem's budget is spent."""


def budgeted(problem, budget):
    """The problem, refusing evaluations beyond `budget` (so no peer runs over it)."""
    def f(x):
        if problem.evaluations >= budget:
            raise Spent
        return problem(x)
    return f


def run_bipop(a):
    import cma
    import numpy as np
    for problem in cocoex_problems(a, NAMES["bipop"], "pycma BIPOP-CMA-ES, 9 restarts, sigma0 2"):
        d = problem.dimension
        budget = int(a.budget * d)
        rng = np.random.default_rng(a.seed)
        while problem.evaluations < budget and not problem.final_target_hit:
            left = budget - problem.evaluations
            x0 = rng.uniform(-4, 4, d)
            opts = {"maxfevals": left, "verbose": -9, "seed": int(rng.integers(1, 2**31)),
                    "bounds": [-5, 5], "tolfun": 1e-11, "tolx": 1e-11}
            if hasattr(problem, "final_target_fvalue1"):
                opts["ftarget"] = problem.final_target_fvalue1
            try:
                cma.fmin2(budgeted(problem, budget), x0, 2.0, opts, restarts=9, bipop=True, incpopsize=2)
            except Spent:
                break


def run_de(a):
    import numpy as np
    from scipy.optimize import differential_evolution
    for problem in cocoex_problems(a, NAMES["de"], "scipy differential_evolution, defaults, restarts"):
        d = problem.dimension
        budget = int(a.budget * d)
        bounds = [(-5, 5)] * d
        seed = a.seed
        while problem.evaluations < budget and not problem.final_target_hit:
            left = budget - problem.evaluations
            pop = 15 * d
            # evaluations: pop (init) + pop per generation + the polish; leave the polish room
            gens = max(1, (left - pop) // pop - 1)
            if left < 2 * pop:
                x = np.random.default_rng(seed).uniform(-5, 5, (left, d))
                for xi in x:
                    problem(xi)
                break
            try:
                differential_evolution(budgeted(problem, budget), bounds, maxiter=int(gens), seed=seed, polish=True,
                                       callback=lambda *_, **__: bool(problem.final_target_hit))
            except Spent:
                break
            seed += 1


def table(folders, dims, functions):
    import numpy as np
    import cocopp
    targets = 10.0 ** np.linspace(2, -8, 51)
    rows = []
    for alg, folder in folders.items():
        dsl = cocopp.load(folder)
        for d in dims:
            for gname, fs in GROUPS:
                fs = [f for f in fs if f in functions]
                if not fs:
                    continue
                reached = {b: [] for b in (1e2, 1e3, 1e4)}
                for ds in dsl:
                    if ds.dim != d or ds.funcId not in fs:
                        continue
                    evals = ds.detEvals(targets)  # per target: evaluations per run, nan if not reached
                    for e in evals:
                        e = np.asarray(e, dtype=float)
                        for b in reached:
                            reached[b] += list(np.where(np.isnan(e), False, e <= b * d))
                rows.append((alg, d, gname, {b: (np.mean(v) if v else float("nan")) for b, v in reached.items()}))
    return rows


def main():
    global WORK
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dims", type=int, nargs="+", default=[5, 10])
    ap.add_argument("--instances", default="1-15")
    ap.add_argument("--functions", default="1-24")
    ap.add_argument("--budget", type=float, default=1e4, help="evaluations per problem, times the dimension")
    ap.add_argument("--algorithms", nargs="+", default=["imita", "bipop", "de"], choices=list(NAMES))
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--imita", default=os.path.join(ROOT, "target", "release", "imita"))
    ap.add_argument("--markdown", help="write the table here")
    ap.add_argument("--figures", help="copy cocopp's ECDF figures per group here (PNG)")
    ap.add_argument("--no-cocopp", action="store_true", help="skip cocopp's figures (the table still needs it)")
    ap.add_argument("--work", default=os.path.join(ROOT, "target", "coco"), help="where exdata/ and ppdata/ go (default target/coco)")
    ap.add_argument("--table-only", action="store_true", help="no runs: the table (and figures) of the data in --work")
    a = ap.parse_args()
    WORK = os.path.abspath(a.work)
    ensure_packages()
    os.makedirs(WORK, exist_ok=True)
    if "imita" in a.algorithms and not a.table_only:
        probe = subprocess.run([a.imita, "bench-coco", "--help"], capture_output=True, text=True)
        built = probe.returncode == 0 and os.path.exists(a.imita)
        if built:
            check = subprocess.run([a.imita, "--no-db", "bench-coco", "--dims", "2", "--functions", "1",
                                    "--instances", "1", "--budget", "1", "--folder", "probe"],
                                   cwd=WORK, capture_output=True, text=True)
            built = check.returncode == 0
        if not built:
            subprocess.check_call(["cargo", "build", "--release", "--features", "coco", "--quiet"], cwd=ROOT)
        for p in glob.glob(os.path.join(WORK, "exdata", "probe*")):
            shutil.rmtree(p, ignore_errors=True)
    os.chdir(WORK)
    folders = {}
    for alg in a.algorithms:
        folders[alg] = os.path.join(WORK, "exdata", NAMES[alg])
        if a.table_only:
            continue
        for old in glob.glob(os.path.join(WORK, "exdata", NAMES[alg] + "*")):
            shutil.rmtree(old)
        t = time.perf_counter()
        {"imita": lambda: run_imita(a, a.imita), "bipop": lambda: run_bipop(a), "de": lambda: run_de(a)}[alg]()
        print(f"{alg}: {time.perf_counter() - t:.0f} s", flush=True)
    rows = table(folders, a.dims, index_list(a.functions))
    head = "| algorithm | d | group | 10^2 d | 10^3 d | 10^4 d |\n|---|---:|---|---:|---:|---:|"
    lines = [head] + [f"| {alg} | {d} | {g} | {r[1e2]:.2f} | {r[1e3]:.2f} | {r[1e4]:.2f} |" for alg, d, g, r in rows]
    text = "\n".join(lines)
    print(text)
    if a.markdown:
        with open(a.markdown, "w") as f:
            f.write(f"bbob, dimensions {a.dims}, instances {a.instances}, functions {a.functions}, "
                    f"budget {a.budget:g} x d, seed {a.seed}\n\n{text}\n")
    if not a.no_cocopp:
        import cocopp
        cocopp.genericsettings.figure_file_formats = ["svg", "png"]
        out = os.path.join(WORK, "ppdata")
        shutil.rmtree(out, ignore_errors=True)
        cocopp.main(["-o", out] + list(folders.values()))
        if a.figures:
            os.makedirs(a.figures, exist_ok=True)
            for png in glob.glob(os.path.join(out, "**", "pprldmany_*D_*.png"), recursive=True):
                shutil.copy(png, a.figures)
            print(f"figures copied to {a.figures}")


if __name__ == "__main__":
    sys.exit(main())
