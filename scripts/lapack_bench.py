#!/usr/bin/env python3
"""imita's dense eigen and Lyapunov analyses against numpy/scipy over OpenBLAS, side by side.

For each state order it writes a chain model (non-proportional damping, cross links every
25 bodies, one correlation-type random force), builds the same matrices from that model
file here (M, B, C, the state matrix W and the system augmented with the force's shaping
filter), and times, interleaved, median of --repeats:

  imita eigen MODEL --no-db --json            numpy.linalg.eigvals(W)
  imita eigen MODEL --no-db --json --shapes   numpy.linalg.eig(W)
  imita random MODEL --no-db --method M       scipy.linalg.solve_continuous_lyapunov(F, -R)

imita is timed as a whole process, as a user runs it (start-up, parsing, assembly and
the checks included). Agreement is checked: eigenvalues against LAPACK's (relative),
dispersions against scipy's (relative to the largest) and imita's methods against each
other (scipy's Bartels-Stewart does not balance F, imita's does). Beside them, each Lyapunov
solution's relative residual ||F X + X F^T + R||_F / (2 ||F||_F ||X||_F + ||R||_F):
scipy's formed here in full, imita's as imita reports it (its JSON `residual`, estimated
from four sign probes; the unit test residual_estimate_is_within_a_factor_of_three_of_the_formed_residual
holds the estimate to the formed one). Above 1e-10 a residual is marked "ABOVE 1e-10".
`--ill` adds a chain with nearly critically damped cells (built to make the modal basis
ill-conditioned; `modal` on the sparse pencil's shapes still applies, kappa below 1e7), and
`--critical` one built to be nearly defective: every body critically damped on the ground
and weakly coupled, every mode one of a nearly defective pair (the dense eigenvector basis is
ill-conditioned; `modal` on the sparse pencil's vectors passes its bound at
orders 1000 and 2000, and `lyapunov`, Bartels-Stewart, is the fallback where it does not).

Run: python3 scripts/lapack_bench.py [--orders 1000 2000] [--repeats 3]
It creates a virtual environment with numpy and scipy (.venv-bench) when they are missing,
and builds imita (cargo build --release) when target/release/imita is missing.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def ensure_numpy():
    try:
        import numpy  # noqa: F401
        import scipy  # noqa: F401
        return
    except ImportError:
        pass
    venv = os.path.join(ROOT, ".venv-bench")
    py = os.path.join(venv, "bin", "python")
    if not os.path.exists(py):
        subprocess.check_call([sys.executable, "-m", "venv", venv])
        subprocess.check_call([py, "-m", "pip", "install", "-q", "numpy", "scipy"])
    os.execv(py, [py] + sys.argv)


def chain_model(bodies, ill=False, forces=1, critical=False):
    """A chain of `bodies` masses with `forces` correlation-type random forces; the TOML text.

    `critical`: every body critically damped on the ground (c = 2 sqrt(k m)) and coupled to
    its neighbour by a spring of a thousandth of its ground stiffness, so that every mode is
    one of a nearly defective pair and the dense modal basis is ill-conditioned."""
    out = ['[model]', f'name = "chain{bodies}"', 'structure = "chain"']
    for i in range(bodies):
        out += ['[[bodies]]', f'name = "b{i}"', f'mass = {float(i % 5 + 1)}']
    if critical:
        for i in range(bodies):
            m, k = float(i % 5 + 1), [1e4, 2e4, 3e4][i % 3]
            out += ['[[links]]', f'name = "g{i}"', f'bodies = ["b{i}", "ground"]', f'stiffness = {k}',
                    f'damping = {2.0 * (k * m) ** 0.5}']
            if i > 0:
                out += ['[[links]]', f'name = "k{i}"', f'bodies = ["b{i}", "b{i - 1}"]', f'stiffness = {1e-3 * k}',
                        'damping = 0.0']
        out += ['[[excitations]]', 'name = "f"', 'kind = "random"', f'body = "b{3 % bodies}"',
                'correlation = { variance = 1.0, alpha = 1.0, beta = 5.0 }']
        return "\n".join(out) + "\n"
    for i in range(bodies):
        other = "ground" if i == 0 else f"b{i - 1}"
        k = [1e4, 2e4, 3e4][i % 3]
        c = [2.0, 3.0, 4.0, 5.0][i % 4]
        if ill and i % 2 == 1:
            # nearly critically damped against its neighbour: c close to 2 sqrt(k m)
            c = 2.0 * (k * (i % 5 + 1)) ** 0.5 * (1.0 + 1e-4 * (i % 7))
        out += ['[[links]]', f'name = "k{i}"', f'bodies = ["b{i}", "{other}"]', f'stiffness = {k}', f'damping = {c}']
        if i >= 25 and i % 25 == 0:
            out += ['[[links]]', f'name = "x{i}"', f'bodies = ["b{i}", "b{i - 25}"]', 'stiffness = 5000.0', 'damping = 1.0']
    for j in range(forces):
        name = "f" if forces == 1 else f"f{j}"
        body = (3 + j * max(1, bodies // forces)) % bodies
        out += ['[[excitations]]', f'name = "{name}"', 'kind = "random"', f'body = "b{body}"',
                f'correlation = {{ variance = {1.0 + j}, alpha = {1.0 + 0.5 * j}, beta = {5.0 + j} }}']
    return "\n".join(out) + "\n"


def matrices(path):
    """M, B, C, W and the augmented (F, R) of a chain model file, built here from its text."""
    import numpy as np
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        import tomli as tomllib
    with open(path, "rb") as f:
        doc = tomllib.load(f)
    names = [b["name"] for b in doc["bodies"]]
    index = {n: i for i, n in enumerate(names)}
    n = len(names)
    M = np.diag([float(b["mass"]) for b in doc["bodies"]])
    B = np.zeros((n, n))
    C = np.zeros((n, n))
    for link in doc["links"]:
        ends = [index.get(b) for b in link["bodies"]]
        for mat, key in ((C, "stiffness"), (B, "damping")):
            v = float(link.get(key, 0.0))
            live = [e for e in ends if e is not None]
            for a in live:
                mat[a, a] += v
            if len(live) == 2:
                mat[live[0], live[1]] -= v
                mat[live[1], live[0]] -= v
    Ai = np.linalg.inv(M)
    W = np.block([[-Ai @ B, -Ai @ C], [np.eye(n), np.zeros((n, n))]])
    # augmented with the shaping filter y'' + 2 alpha y' + (alpha^2 + beta^2) y = w of a
    # correlation D exp(-alpha |tau|) cos(beta tau) force (w of intensity 4 alpha D w0^2),
    # states (q, q', y, y')
    ex = doc["excitations"][0]
    cor = ex["correlation"]
    alpha, beta, D = cor["alpha"], cor["beta"], cor["variance"]
    w2 = alpha * alpha + beta * beta
    F = np.zeros((2 * n + 2, 2 * n + 2))
    F[:n, n:2 * n] = np.eye(n)
    F[n:2 * n, :n] = -Ai @ C
    F[n:2 * n, n:2 * n] = -Ai @ B
    p = np.zeros(n)
    p[index[ex["body"]]] = 1.0
    F[n:2 * n, 2 * n] = Ai @ p
    F[2 * n, 2 * n + 1] = 1.0
    F[2 * n + 1, 2 * n] = -w2
    F[2 * n + 1, 2 * n + 1] = -2.0 * alpha
    g = np.zeros(2 * n + 2)
    g[2 * n + 1] = 1.0
    R = 4.0 * alpha * D * w2 * np.outer(g, g)
    return M, B, C, W, F, R


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def run_imita(exe, args, may_refuse=False):
    p = subprocess.run([exe] + args, capture_output=True, text=True)
    if p.returncode != 0:
        if may_refuse:
            return RuntimeError(p.stderr.strip().splitlines()[-1])
        raise SystemExit(f"imita {' '.join(args)} failed:\n{p.stderr}")
    return p.stdout


def lambdas(eigen_json):
    import numpy as np
    out = []
    for m in json.loads(eigen_json)["modes"]:
        out.append(complex(-m["mu"], m["nu"]))
    return np.array(out)


def match_error(ours, ref):
    """Largest relative distance from each reference eigenvalue (Im >= 0) to its nearest computed one."""
    import numpy as np
    ref = ref[ref.imag >= 0]
    worst = 0.0
    for lam in ref:
        d = np.min(np.abs(ours - lam))
        worst = max(worst, d / max(abs(lam), 1e-300))
    return worst


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--orders", type=int, nargs="+", default=[1000, 2000], help="state orders (2 x bodies)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--imita", default=os.path.join(ROOT, "target", "release", "imita"))
    ap.add_argument("--lyapunov", nargs="+", default=["auto", "lyapunov", "modal", "sign"],
                    help="imita random methods to time (auto: the engine's own choice)")
    ap.add_argument("--ill", action="store_true", help="also the chain with nearly critically damped cells")
    ap.add_argument("--critical", action="store_true",
                    help="also the chain of critically damped bodies, whose modal basis is ill-conditioned")
    ap.add_argument("--eigen-only", action="store_true",
                    help="time the eigen analyses alone (no Lyapunov equations)")
    ap.add_argument("--linalg", default="auto", help="imita eigen's --linalg")
    ap.add_argument("--json", help="write the measurements to this file")
    a = ap.parse_args()
    if a.eigen_only:
        a.lyapunov = []
    ensure_numpy()
    import numpy as np
    import scipy.linalg as sl
    if not os.path.exists(a.imita):
        subprocess.check_call(["cargo", "build", "--release", "--quiet"], cwd=ROOT)
    workdir = os.path.join(ROOT, "target", "lapack-bench")
    os.makedirs(workdir, exist_ok=True)
    print(f"numpy {np.__version__}, scipy {__import__('scipy').__version__}; BLAS: ", end="")
    try:
        cfg = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        print(f"{cfg.get('name')} {cfg.get('version')}, {os.cpu_count()} cores")
    except Exception:
        print("?")
    results = []
    cases = ([(o, "") for o in a.orders] + ([(o, "ill") for o in a.orders] if a.ill else [])
             + ([(o, "critical") for o in a.orders] if a.critical else []))
    for order, variant in cases:
        bodies = order // 2
        ill = variant == "ill"
        path = os.path.join(workdir, f"chain{bodies}{'-' + variant if variant else ''}.toml")
        with open(path, "w") as f:
            f.write(chain_model(bodies, ill, critical=variant == "critical"))
        M, B, C, W, F, R = matrices(path)
        common = [path, "--no-db", "--json"]
        linalg = [] if a.linalg == "auto" else ["--linalg", a.linalg]
        rows = {}
        jobs = [
            ("imita eigen", lambda: run_imita(a.imita, ["eigen"] + common + linalg)),
            ("numpy eigvals", lambda: np.linalg.eigvals(W)),
            ("imita eigen --shapes", lambda: run_imita(a.imita, ["eigen", "--shapes"] + common + linalg)),
            ("numpy eig", lambda: np.linalg.eig(W)),
        ]
        if not a.eigen_only:
            jobs.append(("scipy lyapunov", lambda: sl.solve_continuous_lyapunov(F, -R)))
        for m in a.lyapunov:
            method = [] if m == "auto" else ["--method", m]
            jobs.append((f"imita random {m}", lambda method=method: run_imita(a.imita, ["random"] + method + common, True)))
        outs = {}
        for _ in range(a.repeats):
            for name, fn in jobs:  # interleaved: one of each per round
                t, out = timed(fn)
                rows.setdefault(name, []).append(t)
                outs[name] = out
        med = {k: statistics.median(v) for k, v in rows.items()}
        ref = outs["numpy eigvals"]
        err_vals = match_error(lambdas(outs["imita eigen"]), ref)
        err_vecs = match_error(lambdas(outs["imita eigen --shapes"]), ref)
        X = outs.get("scipy lyapunov")
        n = M.shape[0]
        lyap = {}
        picked = {}
        residual = {}
        answers = {}
        for m in a.lyapunov:
            out = outs[f"imita random {m}"]
            if isinstance(out, Exception):
                lyap[m] = f"refused: {out}"
                continue
            doc = json.loads(out)
            picked[m] = doc["method"]
            residual[m] = doc.get("residual", float("nan"))
            d = np.array(doc["dispersion"])
            answers[m] = d
            ref_d = X[:n, :n]
            lyap[m] = float(np.abs(d - ref_d).max() / np.abs(ref_d).max())
        if X is not None:
            fro = np.linalg.norm
            residual["scipy"] = float(fro(F @ X + X @ F.T + R) / (2 * fro(F) * fro(X) + fro(R)))
        label = f"{order}{({'ill': ' (nearly critically damped cells)', 'critical': ' (critically damped bodies)'}).get(variant, '')}"
        print(f"\nstate order {label}: seconds, median of {a.repeats}")
        for k, v in med.items():
            note = ""
            if k.startswith("imita random "):
                m = k[len("imita random "):]
                note = f"  ({lyap[m]})" if isinstance(lyap[m], str) else f"  (ran {picked[m]})"
            print(f"  {k:28s} {v:8.3f}{note}")
        ratios = [f"eigen/eigvals {med['imita eigen'] / med['numpy eigvals']:.2f}x",
                  f"shapes/eig {med['imita eigen --shapes'] / med['numpy eig']:.2f}x"]
        ratios += [f"{m}/scipy {med[f'imita random {m}'] / med['scipy lyapunov']:.2f}x"
                   for m in a.lyapunov if not isinstance(lyap[m], str)]
        print("  " + ", ".join(ratios))
        print(f"  agreement: eigenvalues {err_vals:.1e} (values) {err_vecs:.1e} (shapes) relative to LAPACK; "
              + ", ".join(f"{m} dispersion {e:.1e}" for m, e in lyap.items() if not isinstance(e, str))
              + " relative to scipy")
        if len(answers) > 1:
            # imita's methods against each other (scipy's Bartels-Stewart, unbalanced, may be the one off)
            names = sorted(answers)
            spread = max(float(np.abs(answers[p] - answers[q]).max() / np.abs(answers[q]).max())
                         for p in names for q in names if p < q)
            print(f"  imita's methods ({', '.join(names)}) agree with each other to {spread:.1e}")
        if residual:
            print("  Lyapunov residuals: " + ", ".join(
                f"{m} {r:.1e}" + (" ABOVE 1e-10" if not r <= 1e-10 else "") for m, r in residual.items()))
        results.append({"order": order, "variant": variant or "chain", "median_s": med, "eigen_error": err_vals,
                        "shapes_error": err_vecs, "dispersion_error": lyap, "residual": residual})
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
