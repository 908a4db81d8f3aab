"""Models and analyses: the same numbers as `imita ... --json`, and closed forms."""

import math

import numpy as np
import pytest

import imita
from conftest import EXAMPLES, cli_json

SDOF = """
[model]
name = "sdof"
structure = "chain"
[[bodies]]
name = "m"
mass = {mass}
[[links]]
name = "spring"
bodies = ["m", "ground"]
stiffness = {k}
damping = {c}
[[excitations]]
name = "noise"
kind = "random"
body = "m"
white = {{ intensity = {s0} }}
[[outputs]]
name = "x"
kind = "displacement"
body = "m"
"""

MODELS = [
    EXAMPLES / "tutorial" / "model.toml",
    EXAMPLES / "power-unit" / "model.toml",
    EXAMPLES / "random" / "two-mass.toml",
    EXAMPLES / "pwl-chain" / "chain-3.toml",
]


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.parent.name + "/" + p.name)
def test_check_and_eigen_equal_the_command_lines_json(no_db, path):
    m = imita.Model.load(str(path))
    assert m.check() == cli_json("check", path, "--json")
    e = m.eigen(shapes=True)
    assert e.json == cli_json("eigen", path, "--shapes", "--json")
    assert list(e.mu) == [md["mu"] for md in e.json["modes"]]
    assert e.shapes.shape == (len(e.modes), len(m.coordinates))


def test_eigen_of_every_method_equals_the_command_line(no_db):
    path = EXAMPLES / "tutorial" / "model.toml"
    m = imita.Model.load(str(path))
    names = [x["name"] for x in imita.methods() if x["kind"] == "eigen"]
    assert len(names) >= 2
    for name in names:
        assert m.eigen(name).json == cli_json("eigen", path, "--method", name, "--json"), name


def test_sdof_frequency_and_white_noise_variance_match_closed_forms(no_db):
    mass, k, c, s0 = 2.0, 800.0, 4.0, 0.05
    m = imita.Model.from_toml(SDOF.format(mass=mass, k=k, c=c, s0=s0))
    (mode,) = m.eigen().modes
    w0 = math.sqrt(k / mass)
    zeta = c / (2 * math.sqrt(k * mass))
    assert mode.nu == pytest.approx(w0 * math.sqrt(1 - zeta**2), rel=1e-12)
    assert mode.mu == pytest.approx(zeta * w0, rel=1e-12)
    assert mode.damping_ratio == pytest.approx(zeta, rel=1e-12)
    # two-sided density S0: K(t) = 2 pi S0 delta(t), so the variance is pi S0 / (c k)
    r = m.random("lyapunov")
    assert r.dispersion[0, 0] == pytest.approx(math.pi * s0 / (c * k), rel=1e-10)
    assert r.rms["x"] == pytest.approx(math.sqrt(math.pi * s0 / (c * k)), rel=1e-10)


@pytest.mark.parametrize("method", [None, "rk45", "newmark", "stitching"])
def test_simulate_equals_the_command_lines_json(no_db, method):
    path = EXAMPLES / "tutorial" / "model.toml"
    m = imita.Model.load(str(path))
    args = ["simulate", path, "--t-end", 2.0, "--dt", 0.01, "--skip", 1.0, "--json"]
    if method:
        args += ["--method", method]
    r = m.simulate(2.0, 0.01, method, skip=1.0)
    assert r.json == cli_json(*args)
    assert r.q.shape == (len(r.t), 2)
    assert np.array_equal(r["machine.x"], np.asarray(r.json["q"]["machine.x"]))


@pytest.mark.parametrize("method", ["lyapunov", "spectral", "correlation"])
def test_random_equals_the_command_lines_json(no_db, method):
    path = EXAMPLES / "random" / "two-mass.toml"
    r = imita.Model.load(str(path)).random(method, tau=[0.0, 0.1])
    assert r.json == cli_json("random", path, "--method", method, "--tau", "0,0.1", "--json")
    assert r.correlation.shape == (2, 2, 2)
    assert np.allclose(r.correlation[0], r.dispersion, rtol=1e-8, atol=0)


def test_nonlinear_random_by_monte_carlo_equals_the_command_line(no_db):
    path = EXAMPLES / "random-nonlinear" / "dead-zone.toml"
    r = imita.Model.load(str(path)).random("monte-carlo", samples=4, confidence_percent=None, seed=3)
    assert r.json == cli_json("random", path, "--method", "monte-carlo", "--samples", 4, "--confidence-percent", 0,
                              "--seed", 3, "--json")
    # the exact variance (Fokker-Planck) in the file's header: 1.60823e-3 m^2, within Monte Carlo's spread
    assert r.dispersion[0, 0] == pytest.approx(1.60823e-3, rel=0.15)


def test_with_values_varies_a_parameter_without_editing_text(no_db):
    m = imita.Model.from_toml(SDOF.format(mass=1.0, k=100.0, c=0.0, s0=1.0))
    stiffer = m.with_values({"links.spring.stiffness": 400.0})
    assert stiffer.eigen().modes[0].nu == pytest.approx(20.0, rel=1e-12)
    assert m.eigen().modes[0].nu == pytest.approx(10.0, rel=1e-12)
    # and again, on the changed text
    again = stiffer.with_values({"bodies.m.mass": 4.0})
    assert again.eigen().modes[0].nu == pytest.approx(10.0, rel=1e-12)


def test_an_unknown_value_path_raises_model_error_naming_nearby_paths(no_db):
    m = imita.Model.from_toml(SDOF.format(mass=1.0, k=100.0, c=1.0, s0=1.0), file="sdof.toml")
    with pytest.raises(imita.ModelError) as e:
        m.with_values({"links.sprung.stiffness": 1.0})
    assert e.value.key == "links.sprung.stiffness"
    assert "links.spring.stiffness" in str(e.value)


def test_bad_model_text_raises_model_error_with_its_place(no_db):
    text = SDOF.format(mass=1.0, k=100.0, c=1.0, s0=1.0).replace("mass = 1.0", "mass = -1.0")
    with pytest.raises(imita.ModelError) as e:
        imita.Model.from_toml(text, file="bad.toml")
    err = e.value
    assert (err.file, err.line) == ("bad.toml", 7)
    assert err.column >= 1 and err.key is not None
    assert str(err).startswith("bad.toml:7:")
    with pytest.raises(imita.ModelError) as e:
        imita.Model.load("/nonexistent/model.toml")
    assert e.value.file == "/nonexistent/model.toml" and e.value.line is None


def test_an_analysis_that_cannot_be_made_raises_analysis_error(no_db):
    m = imita.Model.load(str(EXAMPLES / "tutorial" / "model.toml"))
    with pytest.raises(imita.AnalysisError):
        m.eigen("no-such-method")
    with pytest.raises(ValueError):
        m.simulate(-1.0, 0.01)
    with pytest.raises(ValueError):
        m.random(samples=1)
    assert issubclass(imita.ModelError, imita.ImitaError) and issubclass(imita.AnalysisError, imita.ImitaError)


def test_methods_and_selector_explain_equal_the_command_line(no_db):
    assert {"name": "rk45"}.items() <= next(x for x in imita.methods() if x["name"] == "rk45").items()
    assert imita.methods() == cli_json("methods", "--json")["methods"]
    path = EXAMPLES / "tutorial" / "model.toml"
    mine = imita.selector_explain(str(path), t_end=5.0, dt=0.01)
    theirs = cli_json("selector", "explain", path, "--t-end", 5.0, "--dt", 0.01, "--json")
    assert mine == theirs
    assert mine["kinds"]["transient"]["choice"] in [x["name"] for x in imita.methods()]


def test_to_pandas_where_pandas_is_installed(no_db):
    pd = pytest.importorskip("pandas")
    m = imita.Model.load(str(EXAMPLES / "tutorial" / "model.toml"))
    df = m.simulate(1.0, 0.01).to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns[:2]) == m.coordinates
