"""The dashboard (`imita serve`) in a real browser: Debian's headless Chromium driven
through its chromedriver (WebDriver, selenium's client; no downloaded browser).

Every number is read from the page (the exact values the cells carry in data-value)
and compared with the command line's JSON for the same run: `show --json`, `resume
--binding ... --max-evals 0 --json` (on a copy of the database, so the page's
preview is checked against what storing the intervals gives), `export`, `sections
--json`. The redraw after a binding change is timed with the Performance API on a
run of 100 000 stored points. A server killed with SIGKILL while a run it started
is going loses nothing committed, and the run resumes from the page after a restart.

Run by `.ci/browser` (which installs chromium and chromium-driver where absent):
IMITA_BIN=target/release/imita pytest -q -s tests/browser
"""

import csv
import io
import json
import os
import re
import signal
import sqlite3
import subprocess
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait

ROOT = Path(__file__).resolve().parents[2]
BIN = os.environ.get("IMITA_BIN", str(ROOT / "target" / "release" / "imita"))
TASK = str(ROOT / "tests" / "fixtures" / "dashboard" / "task.toml")
SHOTS = os.environ.get("IMITA_SCREENSHOTS")  # a directory: the README's screenshots are taken there
# The redraw's target (200 ms) is a speed target: measured and printed by the test below (the
# README's figure), held by it only as a guard five times wider, which an accidental O(n^2)
# redraw breaks and a busy machine does not (212 ms was measured once with two builds running).
REDRAW_TARGET_MS = 200.0
REDRAW_GUARD_MS = 5 * REDRAW_TARGET_MS


def imita(db, *args, check=True):
    out = subprocess.run([BIN, "--db", str(db / "timings.sled"), *args], capture_output=True, text=True, cwd=ROOT)
    if check and out.returncode != 0:
        raise AssertionError(f"imita {' '.join(args)} failed ({out.returncode}):\n{out.stderr}")
    return out


def imita_json(db, *args):
    return json.loads(imita(db, *args, "--json").stdout)


class Server:
    """`imita serve --port 0` on the loopback address; its URL and token from its first line."""

    def __init__(self, db):
        self.db = db
        self.proc = subprocess.Popen(
            [BIN, "--db", str(db / "timings.sled"), "serve", "--port", "0", "--threads", "2"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
        )
        line = self.proc.stdout.readline()
        m = re.search(r"(http://[0-9.:]+)/\?token=([0-9a-f]+)", line)
        assert m, f"no URL in `{line}`: {self.proc.stderr.read() if self.proc.poll() is not None else ''}"
        self.base, self.token = m.group(1), m.group(2)

    def url(self, path):
        return f"{self.base}{path}{'&' if '?' in path else '?'}token={self.token}"

    def get(self, path, token=True):
        req = urllib.request.Request(self.base + path, headers={"X-Imita-Token": self.token} if token else {})
        with urllib.request.urlopen(req, timeout=30) as r:
            return json.loads(r.read())

    def kill(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.kill()


@pytest.fixture(scope="module")
def browser():
    o = webdriver.ChromeOptions()
    o.binary_location = os.environ.get("CHROMIUM", "/usr/bin/chromium")
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
              "--disable-background-networking", "--disable-component-update", "--disable-sync",
              "--disable-dev-shm-usage", "--window-size=1400,2200"):
        o.add_argument(a)
    d = webdriver.Chrome(service=Service(os.environ.get("CHROMEDRIVER", "/usr/bin/chromedriver")), options=o)
    d.set_script_timeout(60)
    yield d
    d.quit()


def wait(d, cond, timeout=60, what="the page"):
    return WebDriverWait(d, timeout, poll_frequency=0.1).until(lambda d: d.execute_script(cond), f"{what}: {cond}")


def shot(d, name):
    if SHOTS:
        Path(SHOTS).mkdir(parents=True, exist_ok=True)
        d.save_screenshot(str(Path(SHOTS) / name))


def cells(row):
    """The exact numbers of a table row (its data-value cells)."""
    out = []
    for c in row.find_elements(By.CSS_SELECTOR, "td[data-value]"):
        v = c.get_attribute("data-value")
        out.append(None if v == "null" else float(v))
    return out


def best_rows(d):
    return [cells(r) for r in d.find_elements(By.CSS_SELECTOR, "#best tbody tr")]


def cli_rows(task_vars, mqs, report):
    """The best list of a CLI report in the page's column order: F, F1, F2, F3, the variables, the MQNs."""
    return [[b["F"], b["F1"], b["F2"], b["F3"], *[b["x"][v] for v in task_vars], *[b["normalized"].get(m) for m in mqs]]
            for b in report["best"]]


def export(db, run):
    """`imita export RUN --csv -` as rows (its `#` comment line, the intervals, left out)."""
    text = imita(db, "export", run, "--csv", "-").stdout
    return list(csv.DictReader(io.StringIO("".join(l for l in text.splitlines(True) if not l.startswith("#")))))


def copy_db(src, dst):
    """A consistent copy of the results database while the server holds it (SQLite's backup)."""
    dst.mkdir(parents=True, exist_ok=True)
    a = sqlite3.connect(str(src / "results.sqlite"))
    b = sqlite3.connect(str(dst / "results.sqlite"))
    a.backup(b)
    a.close()
    b.close()


def move_interval(d, name, end, value):
    """Type a value into an interval's box (as a user does) and wait for the redraw; the
    Performance API's measure of it (input event to the frame after the redraw), in ms."""
    d.execute_script("document.body.removeAttribute('data-rebound')")
    box = d.find_element(By.CSS_SELECTOR, f'input.typed[data-name="{name}"][data-end="{end}"]')
    d.execute_script("arguments[0].value = arguments[1]; arguments[0].dispatchEvent(new Event('input'));", box, str(value))
    wait(d, "return document.body.hasAttribute('data-rebound')", what="the re-scored page")
    return d.execute_script("return window.imitaView.lastRebindMs")


def test_token_is_required(tmp_path):
    imita(tmp_path, "optimize", TASK, "--run", "dash", "--max-evals", "50")
    s = Server(tmp_path)
    try:
        for path in ("/", "/api/runs", "/runs/dash", "/assets/app.js"):
            with pytest.raises(urllib.error.HTTPError) as e:
                urllib.request.urlopen(s.base + path, timeout=10)
            assert e.value.code == 403, path
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(urllib.request.Request(s.base + "/api/runs", headers={"X-Imita-Token": "0" * 32}))
        assert e.value.code == 403
        assert [r["run"] for r in s.get("/api/runs")["runs"]] == ["dash"]
    finally:
        s.stop()


def test_run_page_binding_dialog_and_section_equal_the_cli(tmp_path, browser):
    d = browser
    imita(tmp_path, "optimize", TASK, "--run", "dash")
    s = Server(tmp_path)
    try:
        # the runs page: the same rows as `runs --json`
        d.get(s.url("/"))
        runs = imita_json(tmp_path, "runs")["runs"]
        rows = d.find_elements(By.CSS_SELECTOR, "#runs tbody tr")
        assert [r.get_attribute("data-run") for r in rows] == [r["run"] for r in runs]
        assert float(rows[0].find_element(By.CSS_SELECTOR, "td.best").get_attribute("data-value")) == runs[0]["best_f"]
        assert rows[0].find_element(By.CSS_SELECTOR, "td.evals").text == str(runs[0]["evaluations"])
        shot(d, "runs.png")

        # the run page: its best list equals `show --json`
        d.get(s.url("/runs/dash"))
        wait(d, "return document.body.getAttribute('data-ready') === '1'")
        data = d.execute_script("return window.imitaView.data")
        task_vars = [v["name"] for v in data["variables"]]
        mqs = [m["name"] for m in data["minimized"]]
        shown = imita_json(tmp_path, "show", "dash")
        assert best_rows(d) == cli_rows(task_vars, mqs, shown)
        assert float(d.find_element(By.ID, "p-F").get_attribute("data-value")) == min(b["F"] for b in shown["best"])
        # the F history: every stored point, F as `export` scores it
        exported = export(tmp_path, "dash")
        history = d.execute_script("return [window.imitaView.seq, window.imitaView.F]")
        assert history[0] == [int(r["seq"]) for r in exported]
        assert history[1] == [float(r["F"]) for r in exported]
        # the design variables the parallel coordinates and projections draw, and a projected state variable
        xs = d.execute_script("return window.imitaView.x")
        assert xs == [[float(r["x." + v]) for r in exported] for v in task_vars]
        name = d.execute_script("return document.getElementById('proj-y').value")
        col = s.get("/api/runs/dash/column?name=" + name)["values"]
        assert col == [float(r[name]) if r[name] != "" else None for r in exported]
        # the constraints' margins of design 1: its state values as `show` prints them
        margins = {r.find_element(By.CSS_SELECTOR, "td").text: cells(r)[0]
                   for r in d.find_elements(By.CSS_SELECTOR, "#margins tbody tr")}
        assert margins == {k: shown["best"][0]["state"][k] for k in margins}
        assert len(margins) == len(data["constraints"]) + len(data["minimized"])
        shot(d, "run.png")

        # move a binding interval: the preview equals what storing it gives (on a copy)
        ms = move_interval(d, "f2", 1, 3.5)
        print(f"\nredraw after a binding change, {len(exported)} points: {ms:.1f} ms")
        copy = tmp_path / "copy"
        copy_db(tmp_path, copy)
        stored = imita_json(copy, "resume", "dash", "--binding", "f2=0:3.5", "--max-evals", "0")
        assert best_rows(d) == cli_rows(task_vars, mqs, stored)
        re_exported = export(copy, "dash")
        assert d.execute_script("return window.imitaView.preview.F") == [float(r["F"]) for r in re_exported]
        # the page's MQN bars carry the same numbers
        bars = d.execute_script(
            "return [...document.querySelectorAll('#mqn .mqn-design')].map(g => [...g.querySelectorAll('.mqn-row')]"
            ".map(r => Number(r.getAttribute('data-value'))))")
        assert bars == [[b["normalized"][m] for m in mqs] for b in stored["best"][:8]]
        shot(d, "binding.png")

        # a 1-D section of 11 points from the page equals `sections --json`
        d.execute_script("document.getElementById('s-points').value = '11'")
        d.find_element(By.ID, "s-run").click()
        wait(d, "return !!document.querySelector('#section-plot[data-section]')", what="the section")
        page = [cells(r) for r in d.find_elements(By.CSS_SELECTOR, "#section-table tbody tr")]
        cli = imita_json(tmp_path, "sections", "dash", "--design", "1", "--vary", "k_iso", "--points", "11")
        assert page == [[*p["at"], p["F"], p["F1"], p["F2"], p["F3"]] for p in cli["points"]]
        stored_sections = s.get("/api/runs/dash/sections")["sections"]
        assert [x["id"] for x in stored_sections] == [1, 2]  # the page's, then the command line's
        d.execute_script("document.getElementById('sections').scrollIntoView()")
        shot(d, "section.png")

        # a 2-D section: a heat map with contours, the same numbers as the command line's
        d.execute_script("const v = document.getElementById('s-var2'); v.value = 'k_mount'; v.dispatchEvent(new Event('change'));"
                         "document.getElementById('s-points').value = '7'")
        d.find_element(By.ID, "s-run").click()
        wait(d, "return document.querySelector('#section-plot').getAttribute('data-section') === '3'", what="the 2-D section")
        page = [cells(r) for r in d.find_elements(By.CSS_SELECTOR, "#section-table tbody tr")]
        cli = imita_json(tmp_path, "sections", "dash", "--vary", "k_iso,k_mount", "--points", "7")
        assert len(page) == 49
        assert page == [[*p["at"], p["F"], p["F1"], p["F2"], p["F3"]] for p in cli["points"]]
        d.execute_script("document.getElementById('sections').scrollIntoView()")
        shot(d, "section-2d.png")
    finally:
        s.stop()


def test_redraw_after_a_binding_change_with_100000_points(tmp_path, browser):
    d = browser
    imita(tmp_path, "optimize", TASK, "--run", "big", "--max-evals", "100000")
    s = Server(tmp_path)
    try:
        d.get(s.url("/runs/big"))
        wait(d, "return document.body.getAttribute('data-ready') === '1'", timeout=120)
        assert d.execute_script("return window.imitaView.seq.length") == 100000
        times = [move_interval(d, "f2", 1, v) for v in (5.0, 4.0, 3.0, 4.5, 3.5)]
        server = d.execute_script("return window.imitaView.preview.server_ms")
        med = sorted(times)[len(times) // 2]
        print(f"\nredraw after a binding change, 100000 points: median {med:.1f} ms of {[round(t, 1) for t in times]}"
              f" (server's preview {server:.1f} ms)")
        assert med <= REDRAW_GUARD_MS, f"the page redrew in {med:.1f} ms (median of 5), more than {REDRAW_GUARD_MS}"
    finally:
        s.stop()


def points_of(db, run):
    c = sqlite3.connect(str(db / "results.sqlite"))
    try:
        return c.execute("SELECT seq, x FROM points WHERE run = ? ORDER BY seq", (run,)).fetchall()
    finally:
        c.close()


def test_a_run_started_from_the_page_survives_sigkill_and_resumes_from_the_page(tmp_path, browser):
    d = browser
    imita(tmp_path, "optimize", TASK, "--run", "long", "--max-evals", "100")
    s = Server(tmp_path)
    try:
        d.get(s.url("/runs/long"))
        wait(d, "return document.body.getAttribute('data-ready') === '1'")
        d.execute_script("document.getElementById('more').value = '2000000'")
        d.find_element(By.ID, "continue").click()
        deadline = time.time() + 60
        while s.get("/api/runs/long")["evaluations"] < 3000:
            assert time.time() < deadline, "the resumed run did not get going"
            time.sleep(0.2)
        before = points_of(tmp_path, "long")
        s.kill()
    finally:
        s.stop()
    after = points_of(tmp_path, "long")
    # nothing committed is lost, and the points are whole series in sequence
    assert len(after) >= len(before) > 100
    assert after[: len(before)] == before
    assert [p[0] for p in after] == list(range(len(after)))
    runs = {r["run"]: r for r in imita_json(tmp_path, "runs")["runs"]}
    assert runs["long"]["status"] == "interrupted"
    assert runs["long"]["evaluations"] == len(after)

    s = Server(tmp_path)
    try:
        d.get(s.url("/runs/long"))
        wait(d, "return document.body.getAttribute('data-ready') === '1'")
        assert d.find_element(By.ID, "status").text == "interrupted"
        d.execute_script("document.getElementById('more').value = '500'")
        d.find_element(By.ID, "continue").click()
        wait(d, "return !!document.querySelector('#jobs tr[data-state=\"finished\"]')", what="the resumed job")
        resumed = points_of(tmp_path, "long")
        assert resumed[: len(after)] == after
        assert [p[0] for p in resumed] == list(range(len(resumed)))
        assert len(resumed) == len(after) + 500
        wait(d, f"return document.getElementById('p-evals').textContent === '{len(resumed)}'", what="the live header")
        shown = imita_json(tmp_path, "show", "long")
        assert shown["evaluations"] == len(resumed)
    finally:
        s.stop()


def post(s, path, body):
    req = urllib.request.Request(s.base + path, data=json.dumps(body).encode(), method="POST",
                                 headers={"X-Imita-Token": s.token, "Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


def test_a_section_job_is_cancelled_on_request_and_not_stored(tmp_path):
    imita(tmp_path, "optimize", TASK, "--run", "c", "--max-evals", "100")
    s = Server(tmp_path)
    try:
        job = post(s, "/api/runs/c/sections", {"design": 1, "vary": ["k_iso", "k_mount"], "points": 400})
        post(s, f"/api/jobs/{job['id']}/cancel", {})
        deadline = time.time() + 60
        while (j := s.get(f"/api/jobs/{job['id']}"))["state"] == "running":
            assert time.time() < deadline
            time.sleep(0.1)
        assert j["state"] == "cancelled" and j["done"] < 160000, j
        assert s.get("/api/runs/c/sections")["sections"] == []
        # bad requests: what was expected, not a panic
        for body, needle in [({"design": 1, "vary": ["nope"], "points": 5}, "no design variable `nope`"),
                             ({"design": 1, "points": 5}, "missing field `vary`")]:
            try:
                job = post(s, "/api/runs/c/sections", body)
            except urllib.error.HTTPError as e:
                assert e.code == 400 and needle in json.loads(e.read())["error"]
                continue
            while (j := s.get(f"/api/jobs/{job['id']}"))["state"] == "running":
                time.sleep(0.1)
            assert j["state"] == "failed" and needle in j["error"], j
    finally:
        s.stop()


def test_a_run_another_process_is_writing_shows_live(tmp_path, browser):
    d = browser
    imita(tmp_path, "optimize", TASK, "--run", "w", "--max-evals", "50")
    s = Server(tmp_path)
    writer = None
    try:
        d.get(s.url("/runs/w"))
        wait(d, "return document.body.getAttribute('data-ready') === '1'")
        writer = subprocess.Popen([BIN, "--db", str(tmp_path / "timings.sled"), "resume", "w", "--max-evals", "60000",
                                   "--threads", "1"], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wait(d, "return document.getElementById('status').textContent === 'running'", what="the running state")
        first = d.execute_script("return window.imitaView.seq.length")
        wait(d, f"return window.imitaView.seq.length > {first} + 1000", what="the history growing")
        assert writer.wait(timeout=300) == 0
        total = imita_json(tmp_path, "runs")["runs"][0]["evaluations"]
        wait(d, f"return window.imitaView.seq.length === {total} && "
                "document.getElementById('status').textContent !== 'running'", what="the finished run")
        assert d.execute_script("return window.imitaView.seq") == list(range(total))
        shown = imita_json(tmp_path, "show", "w")
        data = d.execute_script("return window.imitaView.data")
        task_vars = [v["name"] for v in data["variables"]]
        mqs = [m["name"] for m in data["minimized"]]
        wait(d, "return document.querySelectorAll('#best tbody tr').length > 0")
        assert best_rows(d) == cli_rows(task_vars, mqs, shown)
        # delete it from the runs page, confirming
        d.get(s.url("/"))
        d.find_element(By.CSS_SELECTOR, 'button[data-delete="w"]').click()
        d.switch_to.alert.accept()
        wait(d, "return document.querySelectorAll('#runs tbody tr').length === 0", what="the deleted row")
        assert imita_json(tmp_path, "runs")["runs"] == []
    finally:
        if writer and writer.poll() is None:
            writer.kill()
        s.stop()
