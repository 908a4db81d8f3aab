"""Optimization runs through the results database the command line shares."""

import csv
import io
import subprocess

import numpy as np

import imita
from conftest import BIN, EXAMPLES, ROOT, cli_json

TASK = EXAMPLES / "tutorial" / "task.toml"


def test_optimize_resume_with_new_intervals_and_points_round_trip(db):
    r = imita.optimize(str(TASK), run="tut", max_evals=60, seed=2)
    assert r.run == "tut" and r.evaluations == 60
    assert r.json == cli_json("show", "tut", "--json", db=db) | {"simulations": r.simulations, "stop": r.stop}
    (listed,) = [x for x in imita.runs() if x["run"] == "tut"]
    assert listed == next(x for x in cli_json("runs", "--json", db=db)["runs"] if x["run"] == "tut")
    pts = imita.Run("tut").points()
    assert len(pts) == 60
    assert pts.dtype.names[:7] == ("seq", "series", "x.k_iso", "F", "F1", "F2", "F3")
    assert list(pts["seq"]) == list(range(60))
    assert np.array_equal(pts["F"], pts["F1"] + pts["F2"] + pts["F3"])

    # new binding intervals: every stored point re-scored, nothing simulated
    again = imita.resume("tut", binding={"ground_force": (0.0, 500.0)}, max_evals=0)
    assert again.simulations == 0 and again.evaluations == 60
    assert again.json == cli_json("show", "tut", "--json", db=db) | {"simulations": 0, "stop": again.stop}
    rescored = imita.Run("tut").points()
    assert np.array_equal(rescored["x.k_iso"], pts["x.k_iso"])
    assert not np.array_equal(np.nan_to_num(rescored["F3"]), np.nan_to_num(pts["F3"]))
    # the best design under the new intervals is the least F among the stored points
    finite = rescored["F"][np.isfinite(rescored["F"])]
    assert again.best[0]["F"] == finite.min()

    # and the search goes on from there
    more = imita.resume(imita.Run("tut"), max_evals=20)
    assert more.evaluations == 80 and more.simulations == 20
    assert len(imita.Run("tut").points()) == 80


def test_ctrl_c_leaves_a_run_interrupted_and_resumable(db, sigint):
    import signal
    import threading

    timer = threading.Timer(1.0, lambda: signal.raise_signal(signal.SIGINT))
    timer.start()
    try:
        r = imita.optimize(str(TASK), run="cut", max_evals=100_000, threads=1)
    finally:
        timer.cancel()
    assert r.stop == "interrupted" and 0 < r.evaluations < 100_000
    (listed,) = [x for x in imita.runs() if x["run"] == "cut"]
    assert listed["status"] == "interrupted" and listed["evaluations"] == r.evaluations
    more = imita.resume("cut", max_evals=10)
    assert more.evaluations == r.evaluations + 10


def test_a_bad_task_raises_model_error_with_its_place(db, tmp_path):
    bad = tmp_path / "task.toml"
    bad.write_text(TASK.read_text().replace('model = "model.toml"', f'model = "{EXAMPLES / "tutorial" / "model.toml"}"')
                   .replace("max_evals = 300", "max_evals = -3"))
    try:
        imita.optimize(str(bad), max_evals=5)
    except imita.ModelError as e:
        assert e.file == str(bad) and e.line == 8 and e.key is not None
    else:
        raise AssertionError("a negative max_evals was accepted")


def test_an_unknown_run_is_an_analysis_error(db):
    try:
        imita.Run("never-made").points()
    except imita.AnalysisError as e:
        assert "never-made" in str(e)
    else:
        raise AssertionError("an unknown run gave points")


def test_points_equal_the_command_lines_export_bit_for_bit(db):
    imita.optimize(str(TASK), run="csv", max_evals=40, seed=4)
    imita.resume("csv", binding={"ground_force": (0.0, 800.0)}, max_evals=0)
    out = subprocess.run([str(BIN), "--db", str(db), "export", "csv", "--csv", "-"], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout
    lines = [l for l in out.splitlines() if not l.startswith("#")]
    rows = list(csv.DictReader(io.StringIO("\n".join(lines))))
    pts = imita.Run("csv").points()
    assert len(rows) == len(pts) == 40
    for name in pts.dtype.names:
        mine = pts[name]
        theirs = [r[name] for r in rows]
        if name == "failure":
            assert list(mine) == theirs
        elif name in ("seq", "series"):
            assert list(mine) == [int(v) for v in theirs]
        else:
            col = np.array([float(v) if v != "" else np.nan for v in theirs])
            assert np.array_equal(mine, col, equal_nan=True), name
