"""imita from Python: the engine's own calls, not a subprocess.

Models of rigid bodies joined by massless elastic and damping links with nonlinear
characteristics; their eigen analysis, transient motion and stationary random response;
Globex's global search of any Python objective; optimization runs kept in the results
database that the command line shares.

    >>> import imita
    >>> m = imita.Model.load("examples/tutorial/model.toml")
    >>> modes = m.eigen()
    >>> modes.frequency_hz                      # numpy array, one per mode
    >>> run = m.simulate(t_end=8.0, dt=0.002, skip=4.0)
    >>> run.t, run.q[:, 0], run.outputs["x_rel"]["rms"]
    >>> res = imita.search(lambda x: (x**2).sum(), [(-5, 5)] * 3, extremes=2, seed=1)
    >>> res.best.x, res.best.f

Every result keeps the JSON value the command line prints for the same input in
``.json``; its numbers are those of ``imita ... --json`` bit for bit. Methods are chosen
as on the command line (the timing database in its default place, ``method=None``), or
named (``method="rk45"``); :func:`configure` chooses another database or none.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _imita
from ._imita import AnalysisError, ImitaError, ModelError, TestFunction

__all__ = [
    "AnalysisError",
    "Eigen",
    "Extreme",
    "ImitaError",
    "Mode",
    "Model",
    "ModelError",
    "Random",
    "Report",
    "Run",
    "SearchResult",
    "TestFunction",
    "Transient",
    "configure",
    "methods",
    "optimize",
    "resume",
    "runs",
    "search",
    "selector_explain",
]

__version__ = _imita.__version__


def configure(db: Optional[str] = None, use_db: bool = True, plugins: Sequence[str] = ()) -> None:
    """Set up the engine every later call uses.

    ``db``: the timing database directory (``None``: the default place, as the command
    line: ``$IMITA_HOME``, else ``$XDG_DATA_HOME/imita``, else ``~/.local/share/imita``);
    the results database of optimization runs lives beside it. ``use_db=False``: no
    database (methods chosen by their built-in priors, as ``imita --no-db``; runs cannot
    be kept). ``plugins``: shared-library plugins to load (``--plugin``).
    """
    _imita.configure(db, use_db, list(plugins))


def _pandas():
    try:
        import pandas  # noqa: PLC0415
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("to_pandas() needs pandas: pip install pandas") from e
    return pandas


@dataclass
class Mode:
    """One eigenvalue ``lambda = -mu +- i nu`` of the linear part and its mode."""

    mu: float
    """Decay rate (1/s)."""
    nu: float
    """Damped angular frequency (rad/s)."""
    frequency_hz: float
    natural_frequency_hz: float
    damping_ratio: Optional[float]
    """``None`` for a rigid-body mode."""
    shape: Optional[Dict[str, complex]] = None
    """The mode shape by coordinate, when asked for (``shapes=True``)."""


@dataclass
class Eigen:
    """The result of :meth:`Model.eigen`."""

    method: str
    coordinates: List[str]
    modes: List[Mode]
    json: Dict[str, Any] = field(repr=False)

    @property
    def mu(self) -> np.ndarray:
        return np.array([m.mu for m in self.modes])

    @property
    def nu(self) -> np.ndarray:
        return np.array([m.nu for m in self.modes])

    @property
    def frequency_hz(self) -> np.ndarray:
        return np.array([m.frequency_hz for m in self.modes])

    @property
    def damping_ratio(self) -> np.ndarray:
        """Damping ratios, NaN for rigid-body modes."""
        return np.array([np.nan if m.damping_ratio is None else m.damping_ratio for m in self.modes])

    @property
    def shapes(self) -> Optional[np.ndarray]:
        """Mode shapes as a complex array, one row per mode, one column per coordinate."""
        if not self.modes or self.modes[0].shape is None:
            return None
        return np.array([[m.shape[c] for c in self.coordinates] for m in self.modes])

    def to_pandas(self):
        """The modes as a DataFrame (one row per mode)."""
        pd = _pandas()
        return pd.DataFrame(
            {"mu": self.mu, "nu": self.nu, "frequency_hz": self.frequency_hz, "damping_ratio": self.damping_ratio}
        )


@dataclass
class Transient:
    """The result of :meth:`Model.simulate`: the kept samples and the outputs' statistics."""

    method: str
    coordinates: List[str]
    t: np.ndarray
    q: np.ndarray
    """Coordinates, one row per sample, one column per coordinate."""
    v: np.ndarray
    """Velocities, as ``q``."""
    outputs: Dict[str, Dict[str, float]]
    """Every output's ``min``, ``max``, ``swing`` and ``rms`` over ``[skip, t_end]``."""
    switches: int
    impacts: Dict[str, Any]
    json: Dict[str, Any] = field(repr=False)

    def __getitem__(self, coordinate: str) -> np.ndarray:
        """The history of one coordinate."""
        return self.q[:, self.coordinates.index(coordinate)]

    def to_pandas(self):
        """The samples as a DataFrame indexed by time: each coordinate, each velocity as ``v.<name>``."""
        pd = _pandas()
        cols = {c: self.q[:, i] for i, c in enumerate(self.coordinates)}
        cols.update({f"v.{c}": self.v[:, i] for i, c in enumerate(self.coordinates)})
        return pd.DataFrame(cols, index=pd.Index(self.t, name="t"))


@dataclass
class Random:
    """The result of :meth:`Model.random`: the stationary response's moments."""

    method: str
    coordinates: List[str]
    mean: np.ndarray
    dispersion: np.ndarray
    """Covariance about the mean, coordinates by coordinates."""
    rms: Dict[str, float]
    """The rms of every coordinate and of every output that is linear in them."""
    iterations: int
    ignored: List[str]
    tau: Optional[np.ndarray]
    correlation: Optional[np.ndarray]
    """``K_qq(tau)`` for each lag asked, shape ``(lags, n, n)``."""
    confidence_95: Optional[np.ndarray]
    mean_confidence_95: Optional[np.ndarray]
    json: Dict[str, Any] = field(repr=False)

    def to_pandas(self):
        """Mean, variance and rms by coordinate."""
        pd = _pandas()
        return pd.DataFrame(
            {"mean": self.mean, "variance": np.diag(self.dispersion), "rms": [self.rms[c] for c in self.coordinates]},
            index=pd.Index(self.coordinates, name="coordinate"),
        )


def _eigen(j: Dict[str, Any], coordinates: List[str]) -> Eigen:
    modes = []
    for m in j["modes"]:
        shape = m.get("shape")
        if shape is not None:
            shape = {c: complex(z[0], z[1]) for c, z in shape.items()}
        modes.append(
            Mode(m["mu"], m["nu"], m["frequency_hz"], m["natural_frequency_hz"], m["damping_ratio"], shape)
        )
    return Eigen(j["method"], coordinates, modes, j)


def _columns(series: Mapping[str, List[float]], coordinates: List[str], n: int) -> np.ndarray:
    if not coordinates:
        return np.zeros((n, 0))
    return np.column_stack([np.asarray(series[c], dtype=float) for c in coordinates]).reshape(n, len(coordinates))


def _transient(j: Dict[str, Any], coordinates: List[str]) -> Transient:
    t = np.asarray(j["t"], dtype=float)
    return Transient(
        j["method"],
        coordinates,
        t,
        _columns(j["q"], coordinates, len(t)),
        _columns(j["v"], coordinates, len(t)),
        j["outputs"],
        j["switches"],
        j["impacts"],
        j,
    )


def _opt_array(x) -> Optional[np.ndarray]:
    return None if x is None else np.asarray(x, dtype=float)


def _random(j: Dict[str, Any]) -> Random:
    corr = j.get("correlation")
    return Random(
        j["method"],
        j["coordinates"],
        np.asarray(j["mean"], dtype=float),
        np.asarray(j["dispersion"], dtype=float),
        j["rms"],
        j["iterations"],
        j["ignored"],
        None if corr is None else np.asarray(corr["tau"], dtype=float),
        None if corr is None else np.asarray(corr["kqq"], dtype=float),
        _opt_array(j.get("confidence_95")),
        _opt_array(j.get("mean_confidence_95")),
        j,
    )


class Model:
    """A validated model (TOML, the format of ``docs/model-format.md``)."""

    def __init__(self, inner: "_imita.Model"):
        self._inner = inner
        self._coordinates: List[str] = inner.coordinates

    @staticmethod
    def load(path: str) -> "Model":
        """Read and validate a model file; a bad one raises :class:`ModelError` with its place."""
        return Model(_imita.Model.load(str(path)))

    @staticmethod
    def from_toml(text: str, file: str = "<string>") -> "Model":
        """Validate model text; ``file`` names it in error messages."""
        return Model(_imita.Model.from_toml(text, file))

    @property
    def file(self) -> str:
        return self._inner.file

    @property
    def text(self) -> str:
        """The model's TOML text (with the values set by :meth:`with_values`)."""
        return self._inner.text

    @property
    def coordinates(self) -> List[str]:
        return list(self._coordinates)

    def check(self) -> Dict[str, Any]:
        """The summary ``imita check --json`` prints: coordinates, links, excitations, outputs, features."""
        return self._inner.check()

    def with_values(self, values: Mapping[str, float]) -> "Model":
        """This model with numbers replaced at the task format's paths
        (``{"links.S1.stiffness[2]": 2e5, "bodies.m1.mass": 12.0}``), validated as a whole.
        A path that names no number raises :class:`ModelError` listing the valid paths near it."""
        return Model(self._inner.with_values([(str(k), float(v)) for k, v in values.items()]))

    def eigen(
        self, method: Optional[str] = None, *, linalg: Optional[str] = None, shapes: bool = False,
        omega: Optional[float] = None,
    ) -> Eigen:
        """Eigenvalues (and with ``shapes`` the mode shapes) of the linear part, as ``imita eigen``."""
        return _eigen(self._inner.eigen(method, linalg, shapes, omega), self._coordinates)

    def simulate(
        self, t_end: float, dt: float, method: Optional[str] = None, *, tolerance: float = 1e-8, seed: int = 0,
        skip: float = 0.0, terms: int = 16, max_events: int = 1_000_000, every: int = 1,
        max_memory: float = 1e9, push_out: bool = False, fine_dt: bool = False,
    ) -> Transient:
        """The transient from rest (or the model's initial state) to ``t_end``, sampled every
        ``dt`` (every ``every``-th sample kept), as ``imita simulate``."""
        j = self._inner.simulate(
            t_end, dt, method, tolerance, seed, skip, terms, max_events, every, max_memory, push_out, fine_dt
        )
        return _transient(j, self._coordinates)

    def random(
        self, method: Optional[str] = None, *, tolerance: float = 1e-10, tolerance_percent: float = 0.1,
        samples: int = 16, confidence_percent: Optional[float] = 2.0, terms: int = 128, seed: int = 0,
        tau: Sequence[float] = (),
    ) -> Random:
        """The stationary random response (means, dispersions, correlation functions at the
        lags ``tau``), as ``imita random``. ``confidence_percent=None``: Monte Carlo makes
        exactly ``samples`` realizations."""
        j = self._inner.random(
            method, tolerance, tolerance_percent, samples, confidence_percent, terms, seed, [float(t) for t in tau]
        )
        return _random(j)

    def explain(self, t_end: float = 10.0, dt: float = 0.01) -> Dict[str, Any]:
        """What the selector would choose for each analysis and why (``imita selector explain --json``)."""
        return self._inner.explain(t_end, dt)

    def __repr__(self) -> str:
        return repr(self._inner)


def methods() -> List[Dict[str, Any]]:
    """Every registered method: name, kind, origin, version, description, what it handles."""
    return _imita.methods()["methods"]


def selector_explain(model: Union[Model, str], t_end: float = 10.0, dt: float = 0.01) -> Dict[str, Any]:
    """:meth:`Model.explain` of a model or a model file."""
    m = model if isinstance(model, Model) else Model.load(model)
    return m.explain(t_end, dt)


@dataclass
class Extreme:
    """A distinct extreme: the point, the objective there, and whether it is a converged
    local minimum (polished, and no descent among the probes around it at the final step);
    ``note`` says why not (a trial point standing in for an extreme not found, descent
    that remained, a check the budget cut short)."""

    x: np.ndarray
    f: float
    converged: bool = True
    note: Optional[str] = None


@dataclass
class SearchResult:
    """The result of :func:`search`."""

    searcher: str
    best: Optional[Extreme]
    extremes: List[Extreme]
    """Distinct extremes, best first."""
    evaluations: int
    series: int
    stop: str
    """``finished``, ``budget`` or ``interrupted`` (by the callback or Ctrl-C)."""
    history_x: np.ndarray = field(repr=False)
    """Every trial point in the order evaluated, one row each."""
    history_f: np.ndarray = field(repr=False)
    """Their values (NaN where undefined)."""
    json: Dict[str, Any] = field(repr=False)


def _bounds(bounds) -> Tuple[List[float], List[float]]:
    b = np.asarray(bounds, dtype=float)
    if b.ndim != 2 or (b.shape[1] != 2 and b.shape[0] != 2):
        raise ValueError("bounds: expected one (lower, upper) pair per variable, such as [(-5, 5), (0, 1)]")
    if b.shape[1] != 2:
        b = b.T
    return [float(v) for v in b[:, 0]], [float(v) for v in b[:, 1]]


def search(
    f: Callable[[np.ndarray], Any],
    bounds: Sequence[Tuple[float, float]],
    searcher: str = "globex",
    max_evals: int = 5000,
    extremes: int = 1,
    seed: int = 0,
    batch: bool = False,
    workers: Optional[int] = None,
    callback: Optional[Callable[[Dict[str, Any]], Any]] = None,
    settings: Optional[Mapping[str, float]] = None,
) -> SearchResult:
    """Search a box for the distinct extremes (minima) of ``f``.

    ``f(x)`` takes one point, a float64 vector, and returns a number; with ``batch=True``
    it takes a whole series, a 2-D array with one row per trial point, and returns one
    value per row, so a vectorised numpy objective costs one call per series. An exception
    or NaN means "undefined here" (of a batch call: for the whole series), as for Rust
    objectives; a KeyboardInterrupt (Ctrl-C) stops the search after the series in progress
    and returns what it has. ``bounds``: ``(lower, upper)`` per variable. ``callback(report)``
    is told each series (``series``, ``evaluations``, ``extremes``, ``best_x``, ``best_f``);
    returning ``False`` stops the search. ``workers``: threads calling ``f`` (default 1: a
    Python objective holds the GIL). ``settings``: the searcher's settings (Globex:
    ``subregions``, ``points``, ``precision``, ...). Every random choice follows ``seed``.
    """
    lower, upper = _bounds(bounds)
    s = [(str(k), float(v)) for k, v in (settings or {}).items()]
    j = _imita.search(f, lower, upper, searcher, int(max_evals), int(extremes), int(seed), bool(batch), workers,
                      callback, s)
    hx, hf = j.pop("history_x"), j.pop("history_f")
    ex = [Extreme(np.asarray(e["x"], dtype=float), e["f"], e["converged"], e.get("note")) for e in j["extremes"]]
    best = ex[0] if ex else None
    return SearchResult(j["searcher"], best, ex, j["evaluations"], j["series"], j["stop"], hx, hf, j)


@dataclass
class Report:
    """What an optimization run reports (``imita optimize --json``)."""

    run: str
    evaluations: int
    step: int
    """The strategy step of the best point: 1 (pure constraints violated), 2 (side ones), 3."""
    best: List[Dict[str, Any]]
    """The best designs, F ascending: ``x``, ``F``, ``F1``-``F3``, ``state``, ``normalized`` (MQN)."""
    extremes: int
    simulations: int
    stop: str
    json: Dict[str, Any] = field(repr=False)


def _report(j: Dict[str, Any]) -> Report:
    return Report(j["run"], j["evaluations"], j["step"], j["best"], j["extremes"], j["simulations"], j["stop"], j)


def optimize(
    task: str, run: Optional[str] = None, max_evals: Optional[int] = None, seed: Optional[int] = None,
    threads: Optional[int] = None,
) -> Report:
    """Run an optimization task file (``imita optimize``); the run is kept in the results
    database under ``run`` (default: the task's name and a number). Ctrl-C stops it after
    the series in progress, leaving it ``interrupted`` and resumable."""
    return _report(_imita.optimize(str(task), run, max_evals, seed, threads))


def resume(
    run: Union[str, "Run", Report], binding: Optional[Mapping[str, Tuple[float, float]]] = None,
    max_evals: Optional[int] = None, threads: Optional[int] = None,
) -> Report:
    """Re-score a stored run under new binding intervals (``{"x_rel": (0.01, 0.05)}``) and
    search on for ``max_evals`` more evaluations (0: only re-score), as ``imita resume``."""
    name = run.run if isinstance(run, Report) else run.name if isinstance(run, Run) else str(run)
    b = [(str(k), (float(lo), float(hi))) for k, (lo, hi) in (binding or {}).items()]
    return _report(_imita.resume(name, b, max_evals, threads))


def runs() -> List[Dict[str, Any]]:
    """Every run in the results database (``imita runs --json``)."""
    return _imita.runs()["runs"]


class Run:
    """A stored optimization run."""

    def __init__(self, name: str):
        self.name = str(name)

    def report(self) -> Report:
        """The run's report under the binding intervals in force (``imita show --json``)."""
        return _report(_imita.show(self.name))

    def points(self, frame: bool = False):
        """Every trial point of the run, F1-F3 re-scored under the binding intervals in force:
        a numpy structured array with fields ``seq``, ``series``, ``x.<variable>``, ``F``,
        ``F1``, ``F2``, ``F3``, ``failure`` and each state variable (NaN where the point
        failed), or with ``frame=True`` a pandas DataFrame of the same columns."""
        j = _imita.points(self.name)
        cols = j["columns"]
        arrays = {}
        for k in j["order"]:
            v = cols[k]
            if k in ("seq", "series"):
                arrays[k] = np.asarray(v, dtype=np.int64)
            elif k == "failure":
                arrays[k] = np.asarray(["" if s is None else s for s in v], dtype=object)
            else:
                arrays[k] = np.asarray([np.nan if x is None else x for x in v], dtype=float)
        if frame:
            return _pandas().DataFrame(arrays)
        n = j["points"]
        dtype = [(k, a.dtype) for k, a in arrays.items()]
        out = np.empty(n, dtype=dtype)
        for k, a in arrays.items():
            out[k] = a
        return out

    def __repr__(self) -> str:
        return f"Run({self.name!r})"
