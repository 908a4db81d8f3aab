"""Shared fixtures: the repository, the `imita` binary the package is compared with, and
an engine on a private database (or none), so tests never touch the user's."""

import json
import os
import pathlib
import subprocess

import pytest

import imita

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def _binary() -> pathlib.Path:
    b = os.environ.get("IMITA_BIN")
    if b:
        return pathlib.Path(b)
    b = ROOT / "target" / "release" / "imita"
    if not b.exists():
        subprocess.run(["cargo", "build", "--release", "--bin", "imita"], cwd=ROOT, check=True)
    return b


BIN = _binary()


def cli_json(*args, db=None):
    """The command line's JSON for the same input (`--no-db` unless a database is named)."""
    head = ["--db", str(db)] if db is not None else ["--no-db"]
    out = subprocess.run([str(BIN), *head, *map(str, args)], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.fixture()
def no_db():
    imita.configure(use_db=False)
    yield
    imita.configure(use_db=False)


@pytest.fixture()
def db(tmp_path):
    path = tmp_path / "db" / "timings.sled"
    imita.configure(db=str(path))
    yield path
    imita.configure(use_db=False)


@pytest.fixture()
def sigint():
    """Python's own Ctrl-C handler for the test, whatever the process inherited: a shell
    that starts a job in the background without job control starts it with SIGINT
    ignored, and Python then installs no handler, so a test's SIGINT would vanish."""
    import signal

    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)
