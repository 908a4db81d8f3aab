#!/usr/bin/env python3
"""How good is `imita random`'s automatic choice, timed from outside as a user would time it.

For chains of N bodies (non-proportional damping, cross links every 25 bodies) with K
correlation-type random forces on different bodies, every exact random method is run with
`--method M` and the automatic choice without it, each as a whole process, best of
--repeats (interleaved, in an order shuffled for each repeat by --seed); the table gives
each method's time, auto's pick, auto's time over the fastest and the picked method's own
`--method` time over the fastest (`own/best`: the choice without auto's own runs' noise).
`--db PATH` uses that timing database for the automatic runs (for example one trained with
`imita train --kinds random --db PATH`); without it `--no-db`: the built-in priors choose.
The automatic runs never record into the database (they run with `--no-db` or on a copy).

Run: python3 scripts/random_pick_bench.py [--bodies 40 60 80 100 120] [--forces 1 2 4 8]
     [--repeats 3] [--db PATH] [--seed S] [--imita target/release/imita]
"""
import argparse
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
from lapack_bench import chain_model  # noqa: E402  (the same chains, with more forces)
METHODS = ["lyapunov", "modal", "sign", "correlation", "spectral"]


def run(exe, args):
    t = time.perf_counter()
    p = subprocess.run([exe] + args, capture_output=True, text=True)
    dt = time.perf_counter() - t
    if p.returncode != 0:
        return dt, None, p.stderr.strip().splitlines()[-1] if p.stderr.strip() else f"exit {p.returncode}"
    return dt, json.loads(p.stdout), None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bodies", type=int, nargs="+", default=[40, 60, 80, 100, 120])
    ap.add_argument("--forces", type=int, nargs="+", default=[1, 2, 4, 8])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--db", help="timing database for the automatic runs (copied: never written)")
    ap.add_argument("--imita", default=os.path.join(ROOT, "target", "release", "imita"))
    ap.add_argument("--json", help="write the measurements to this file")
    ap.add_argument("--seed", type=int, default=1, help="seed of the run order's shuffles")
    a = ap.parse_args()
    rng = random.Random(a.seed)
    if not os.path.exists(a.imita):
        subprocess.check_call(["cargo", "build", "--release", "--quiet"], cwd=ROOT)
    work = tempfile.mkdtemp(prefix="imita-pick-")
    if a.db:
        db = os.path.join(work, "db")
        shutil.copytree(a.db, db)
        auto_args = ["--db", db]
    else:
        auto_args = ["--no-db"]
    rows = []
    print(f"{'N':>4} {'K':>3} " + " ".join(f"{m:>12}" for m in METHODS) + f" {'auto':>12} {'pick':>12} {'auto/best':>9} {'own/best':>8}")
    for n in a.bodies:
        for k in a.forces:
            path = os.path.join(work, f"chain{n}-{k}.toml")
            with open(path, "w") as f:
                f.write(chain_model(n, forces=k))
            times = {m: [] for m in METHODS + ["auto"]}
            refused = {}
            pick = None
            for _ in range(a.repeats):
                # interleaved, in an order shuffled anew for each repeat (seeded): a run that
                # always came right after the heaviest (spectral, seconds on both cores)
                # would always meet the host as that run left it
                order = METHODS + ["auto"]
                rng.shuffle(order)
                for m in order:
                    if m in refused:
                        continue
                    if m == "auto":
                        dt, out, err = run(a.imita, ["random", path, "--json"] + auto_args)
                        if err:
                            raise SystemExit(f"auto failed on N={n}, K={k}: {err}")
                        pick = out["method"]
                    else:
                        dt, out, err = run(a.imita, ["random", path, "--json", "--no-db", "--method", m])
                        if err:
                            refused[m] = err
                            continue
                    times[m].append(dt)
            best = {m: min(v) for m, v in times.items() if v}
            fastest = min(best[m] for m in METHODS if m in best)
            ratio = best["auto"] / fastest
            own = best[pick] / fastest if pick in best else float("nan")
            cells = [f"{best[m]:12.3f}" if m in best else f"{'refused':>12}" for m in METHODS]
            print(f"{n:>4} {k:>3} " + " ".join(cells) + f" {best['auto']:12.3f} {pick:>12} {ratio:9.2f} {own:8.2f}",
                  flush=True)
            rows.append({"bodies": n, "forces": k, "best": best, "refused": refused, "pick": pick, "ratio": ratio,
                         "own": own})
    within = sum(r["ratio"] <= 1.25 for r in rows)
    print(f"auto within 1.25x of the fastest in {within} of {len(rows)} cases; worst {max(r['ratio'] for r in rows):.2f}x")
    own_within = sum(r["own"] <= 1.25 for r in rows)
    print(f"the picked method's own runs within 1.25x of the fastest in {own_within} of {len(rows)}; "
          f"worst {max(r['own'] for r in rows):.2f}x")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
