"""Globex over Python objectives: batch and per-point calls, undefined regions,
interruption, and the command line's answer on the same objective."""

import numpy as np
import pytest

import imita
from conftest import cli_json

# four wells at (+-1, +-sqrt(0.95)), f = -0.0025, written with operations of two operands
# only, so that the Python objective and the command line's expression (whose evaluator
# may group a longer sum otherwise) give the same values at the same points
EXPR = "(x1*x1 - 1)*(x1*x1 - 1) + (x2*x2 - 1)*(x2*x2 - 0.9)"


def four_wells(x):
    return (x[0] * x[0] - 1) * (x[0] * x[0] - 1) + (x[1] * x[1] - 1) * (x[1] * x[1] - 0.9)


def four_wells_batch(X):
    a, b = X[:, 0], X[:, 1]
    return (a * a - 1) * (a * a - 1) + (b * b - 1) * (b * b - 0.9)


def test_per_point_batch_and_command_line_find_the_same_extremes(no_db):
    kw = dict(max_evals=3000, extremes=4, seed=7)
    one = imita.search(four_wells, [(-2, 2), (-2, 2)], **kw)
    many = imita.search(four_wells_batch, [(-2, 2), (-2, 2)], batch=True, **kw)
    cli = cli_json("search", "--expr", EXPR, "--bounds", "-2:2,-2:2", "--max-evals", 3000, "--extremes", 4,
                   "--seed", 7, "--json")
    assert one.json == cli
    assert many.json == cli
    assert np.array_equal(one.history_x, many.history_x)
    assert np.array_equal(one.history_f, many.history_f)
    assert len(one.history_f) == one.evaluations
    # all four wells
    assert len(one.extremes) == 4
    for e in one.extremes:
        assert e.converged and e.note is None
        assert e.f == pytest.approx(-0.0025, abs=1e-10)
        assert np.allclose(np.abs(e.x), [1.0, np.sqrt(0.95)], atol=1e-3)
    corners = sorted((float(np.sign(e.x[0])), float(np.sign(e.x[1]))) for e in one.extremes)
    assert corners == [(-1, -1), (-1, 1), (1, -1), (1, 1)]


def test_a_vectorised_objective_costs_one_call_per_series(no_db):
    calls = []

    def f(X):
        assert X.ndim == 2 and X.shape[1] == 3 and X.dtype == np.float64
        calls.append(len(X))
        return (X**2).sum(axis=1)

    r = imita.search(f, [(-5, 5)] * 3, max_evals=2000, batch=True, seed=1)
    assert len(calls) == r.series and sum(calls) == r.evaluations
    assert r.best.f < 1e-8


def test_exceptions_and_nan_are_undefined_regions(no_db):
    def f(x):
        if x[0] > 1.0:
            raise ValueError("no design here")
        if x[1] > 1.0:
            return float("nan")
        return (x[0] - 0.5) ** 2 + (x[1] - 0.5) ** 2

    r = imita.search(f, [(-2, 2), (-2, 2)], max_evals=2000, seed=3)
    assert np.allclose(r.best.x, [0.5, 0.5], atol=1e-4)
    undefined = np.isnan(r.history_f)
    assert undefined.any()
    outside = (r.history_x[:, 0] > 1.0) | (r.history_x[:, 1] > 1.0)
    assert np.array_equal(undefined, outside)


def test_a_batch_that_raises_leaves_its_series_undefined(no_db):
    sizes = []

    def f(X):
        sizes.append(len(X))
        if len(sizes) == 2:
            raise RuntimeError("the second series is lost")
        return ((X - 0.25) ** 2).sum(axis=1)

    r = imita.search(f, [(-2, 2), (-2, 2)], max_evals=1500, batch=True, seed=2)
    lost = np.isnan(r.history_f)
    assert lost.sum() == sizes[1]
    assert lost[sizes[0] : sizes[0] + sizes[1]].all()
    assert r.best.f < 1e-6


def test_the_callback_stops_the_search(no_db):
    seen = []

    def cb(report):
        seen.append(report)
        return report["series"] < 3

    r = imita.search(lambda x: float((x**2).sum()), [(-1, 1)] * 4, max_evals=10_000, callback=cb, seed=0)
    assert r.stop == "interrupted" and r.series == 3
    assert [s["series"] for s in seen] == [1, 2, 3]
    assert seen[-1]["evaluations"] == r.evaluations == len(r.history_f)
    assert seen[-1]["best_f"] == pytest.approx(min(r.history_f))


def test_ctrl_c_in_the_objective_returns_what_the_search_has(no_db):
    count = [0]

    def f(x):
        count[0] += 1
        if count[0] == 300:
            raise KeyboardInterrupt
        return float((x**2).sum())

    r = imita.search(f, [(-1, 1)] * 2, max_evals=10_000, seed=0)
    assert r.stop == "interrupted"
    assert 300 <= r.evaluations < 10_000 and r.best is not None


def test_a_real_sigint_stops_the_search_cleanly(no_db, sigint):
    import os
    import signal

    count = [0]

    def f(x):
        count[0] += 1
        if count[0] == 200:
            os.kill(os.getpid(), signal.SIGINT)
        return float((x**2).sum())

    r = imita.search(f, [(-1, 1)] * 2, max_evals=100_000, seed=0)
    assert r.stop == "interrupted" and r.evaluations < 100_000
    assert len(r.history_f) == r.evaluations


def test_a_batch_returning_the_wrong_count_is_an_error(no_db):
    with pytest.raises(ValueError, match="returned 1 values"):
        imita.search(lambda X: np.zeros(1), [(-1, 1)] * 2, batch=True, max_evals=100)


def test_bad_bounds_and_settings_are_value_errors(no_db):
    with pytest.raises(ValueError, match="variable 2"):
        imita.search(lambda x: 0.0, [(-1, 1), (2, 1)])
    with pytest.raises(ValueError, match="settings"):
        imita.search(lambda x: 0.0, [(-1, 1)], settings={"no_such_setting": 1.0})
    with pytest.raises(imita.AnalysisError):
        imita.search(lambda x: 0.0, [(-1, 1)], searcher="no-such-searcher")


def test_workers_do_not_change_the_result(no_db):
    a = imita.search(four_wells, [(-2, 2), (-2, 2)], max_evals=1000, seed=5)
    b = imita.search(four_wells, [(-2, 2), (-2, 2)], max_evals=1000, seed=5, workers=2)
    assert a.json == b.json


def test_a_moved_catalogue_function_from_python_equals_the_command_line(no_db):
    tf = imita.TestFunction("rastrigin", 4, rotate=3, shift=3)
    assert tf.dim == 4 and tf.f_star == 0.0
    assert tf(np.asarray(tf.x_opt)) == pytest.approx(0.0, abs=1e-9)
    r = imita.search(tf.batch, tf.bounds, max_evals=3000, seed=1, batch=True)
    cli = cli_json("search", "--function", "rastrigin", "--rotate", 3, "--shift", 3, "--max-evals", 3000, "--seed", 1,
                   "--json")
    assert r.json == cli
    # a strided view is evaluated as its copy
    X = np.asfortranarray(r.history_x[:5])
    assert [tf(X[i]) for i in range(5)] == list(tf.batch(np.ascontiguousarray(X)))
    with pytest.raises(ValueError, match="minimizer is not known"):
        imita.TestFunction("shekel5", rotate=1)
