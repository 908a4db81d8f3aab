//! `imita serve`: the dialog on screen (seed 001, section 4: the third step is
//! "mainly interactive"). A local web dashboard over the results database: every
//! run (also those other processes are writing now), each run live while it runs,
//! the binding-interval dialog that re-scores every stored design on the server
//! the instant a handle moves, jobs of its own (resume with new intervals,
//! sections of the criterion) and the sections stored with each run.
//!
//! Rooms: [`http`] (the little HTTP/1.1 it speaks), [`api`] (the JSON, through the
//! same task-layer functions the command line prints), [`jobs`] (resume and
//! section jobs on threads), [`pages`] (server-rendered HTML; the JavaScript and
//! the vendored charting library, uPlot, are compiled into the binary: no CDN).
//!
//! Access: it binds the loopback address unless told otherwise, and every request
//! must carry the token printed at start-up (`?token=`, the `X-Imita-Token` header,
//! or the cookie the first page sets), as Jupyter does.

pub mod api;
pub mod http;
pub mod jobs;
pub mod pages;

use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use self::http::{Request, Response};
use self::jobs::{JobKind, Jobs};
use crate::task::section::{SectionControl, SectionSpec};
use crate::task::{RunObserver, RunOptions, TaskError};
use crate::Engine;

/// How to serve.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// The address to bind.
    pub host: String,
    /// The port (0: any free one).
    pub port: u16,
    /// The access token (default: 32 random hex digits).
    pub token: Option<String>,
    /// Worker threads of the jobs.
    pub threads: Option<usize>,
}

impl Default for ServeOptions {
    fn default() -> Self {
        ServeOptions { host: "127.0.0.1".into(), port: 8765, token: None, threads: None }
    }
}

/// Errors of the server.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The address could not be bound.
    #[error("cannot listen on {addr}: {source} (another program may hold the port: choose another with --port)")]
    Bind {
        /// host:port.
        addr: String,
        /// Why.
        source: std::io::Error,
    },
    /// The results database could not be opened.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// A bad option.
    #[error("{0}")]
    Argument(String),
}

/// 32 hex digits from the system's entropy.
fn random_token() -> String {
    use std::io::Read as _;
    let mut b = [0u8; 16];
    let got = std::fs::File::open("/dev/urandom").and_then(|mut f| f.read_exact(&mut b));
    if got.is_err() {
        // no /dev/urandom: the clock and the pid, hashed
        let t = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
        let h = imita_registry::results::content_hash(&format!("{t}-{}", std::process::id()));
        return h.chars().filter(|c| c.is_ascii_hexdigit()).take(32).collect();
    }
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// Constant-time comparison of the token.
fn same(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

struct Server<'e> {
    engine: &'e Engine,
    token: String,
    threads: Option<usize>,
    views: api::Views,
    jobs: Jobs,
}

/// Where the server listens, told once it does.
#[derive(Debug, Clone)]
pub struct Listening {
    /// The address to open, with the token.
    pub url: String,
    /// The results database served.
    pub db: std::path::PathBuf,
    /// Bound to an address other than loopback: others on the network can reach it.
    pub exposed: bool,
}

/// Serve until the process ends; `ready` is told where, once listening.
pub fn serve(engine: &Engine, o: &ServeOptions, ready: &dyn Fn(&Listening)) -> Result<(), ServeError> {
    let token = o.token.clone().unwrap_or_else(random_token);
    if token.is_empty() || !token.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_') {
        return Err(ServeError::Argument("--token: expected letters, digits, `-` or `_`".into()));
    }
    // the database first: a bad one is an error at start-up, not on the first page
    engine.results_db()?;
    let addr = format!("{}:{}", o.host, o.port);
    let listener = TcpListener::bind(&addr).map_err(|source| ServeError::Bind { addr: addr.clone(), source })?;
    let local: SocketAddr = listener.local_addr().map_err(|source| ServeError::Bind { addr: addr.clone(), source })?;
    let shown = if local.ip().is_unspecified() { format!("127.0.0.1:{}", local.port()) } else { local.to_string() };
    ready(&Listening {
        url: format!("http://{shown}/?token={token}"),
        db: engine.results_db()?.path().to_path_buf(),
        exposed: !local.ip().is_loopback(),
    });
    let server = Server { engine, token, threads: o.threads, views: api::Views::default(), jobs: Jobs::default() };
    std::thread::scope(|scope| {
        for stream in listener.incoming() {
            let Ok(stream) = stream else { continue };
            let server = &server;
            scope.spawn(move || server.connection(stream, scope));
        }
    });
    Ok(())
}

impl<'e> Server<'e> {
    fn connection<'s>(&'s self, stream: TcpStream, scope: &'s std::thread::Scope<'s, '_>) {
        let _ = stream.set_read_timeout(Some(Duration::from_secs(30)));
        let req = match http::read_request(&stream) {
            Ok(Some(r)) => r,
            Ok(None) => return,
            Err((status, m)) => {
                let _ = http::write_response(&stream, &Response::error(status, m));
                return;
            }
        };
        let by_query = req.query.get("token").is_some_and(|t| same(t, &self.token));
        let allowed = by_query
            || req.headers.get("x-imita-token").is_some_and(|t| same(t, &self.token))
            || req.cookie("imita_token").is_some_and(|t| same(t, &self.token));
        if !allowed {
            let r = Response::new(
                403,
                "text/plain; charset=utf-8",
                "403: this imita dashboard needs its token: open the address `imita serve` printed (…/?token=...)\n",
            );
            let _ = http::write_response(&stream, &r);
            return;
        }
        if req.method == "GET" && req.path == "/api/events" {
            self.events(&stream, &req);
            return;
        }
        let mut r = self.route(&req, scope);
        if by_query {
            r = r.header("Set-Cookie", format!("imita_token={}; HttpOnly; SameSite=Strict; Path=/", self.token));
        }
        let _ = http::write_response(&stream, &r);
    }

    fn route<'s>(&'s self, req: &Request, scope: &'s std::thread::Scope<'s, '_>) -> Response {
        let segs: Vec<&str> = req.path.trim_matches('/').split('/').filter(|s| !s.is_empty()).collect();
        let body = || -> Result<Value, Response> {
            if req.body.is_empty() {
                return Ok(json!({}));
            }
            serde_json::from_slice(&req.body).map_err(|e| Response::error(400, format!("request body: {e}")))
        };
        let out = match (req.method.as_str(), segs.as_slice()) {
            ("GET", []) => self.runs_page(),
            ("GET", ["runs", id]) => self.run_page(id),
            ("GET", ["assets", name]) => pages::asset(name),
            ("GET", ["api", "runs"]) => self
                .store()
                .and_then(|s| crate::json::runs(s).map_err(|e| err(e.into())))
                .map(|v| Response::json(200, &v)),
            ("GET", ["api", "runs", id]) => self.with_view(id, |v| Ok(v.json())),
            ("GET", ["api", "runs", id, "points"]) => {
                let from = req.query.get("from").and_then(|s| s.parse().ok()).unwrap_or(0);
                self.with_view(id, |v| Ok(crate::json::point_columns(&v.stored.task, &v.points, &v.parts, from)))
            }
            ("GET", ["api", "runs", id, "column"]) => {
                let name = req.query.get("name").cloned().unwrap_or_default();
                self.with_view(id, |v| {
                    crate::json::state_column(&v.points, &name)
                        .ok_or_else(|| Response::error(404, format!("no state variable `{name}`")))
                })
            }
            ("GET", ["api", "runs", id, "sections"]) => {
                self.engine.sections(id).map(|s| Response::json(200, &json!({ "sections": s }))).map_err(err)
            }
            ("POST", ["api", "runs", id, "rescore"]) => body().and_then(|b| {
                let changes = api::bindings_of(&b).map_err(|e| Response::error(400, e))?;
                if req.query.get("format").map(String::as_str) == Some("binary") {
                    let view = self.views.get(self.engine, id).map_err(err)?;
                    let v = view.lock().unwrap_or_else(|e| e.into_inner());
                    v.preview_binary(self.engine, &changes)
                        .map(|b| Response::new(200, "application/octet-stream", b))
                        .map_err(err)
                } else {
                    self.with_view(id, |v| v.preview(self.engine, &changes).map_err(err))
                }
            }),
            ("POST", ["api", "runs", id, "apply"]) => body().and_then(|b| self.apply(id, &b)),
            ("POST", ["api", "runs", id, "resume"]) => body().and_then(|b| self.start_resume(id, &b, scope)),
            ("POST", ["api", "runs", id, "sections"]) => body().and_then(|b| self.start_section(id, &b, scope)),
            ("POST", ["api", "runs", id, "delete"]) => self.delete(id),
            ("GET", ["api", "jobs"]) => Ok(Response::json(200, &self.jobs.json())),
            ("GET", ["api", "jobs", id]) => match id.parse().ok().and_then(|k| self.jobs.get(k)) {
                Some(j) => Ok(Response::json(200, &j.json())),
                None => Err(Response::error(404, format!("no job {id}"))),
            },
            ("POST", ["api", "jobs", id, "cancel"]) => match id.parse().ok().and_then(|k| self.jobs.get(k)) {
                Some(j) => {
                    j.cancel.store(true, Ordering::SeqCst);
                    Ok(Response::json(202, &j.json()))
                }
                None => Err(Response::error(404, format!("no job {id}"))),
            },
            (_, _) => Err(Response::error(404, format!("no page {} {}", req.method, req.path))),
        };
        out.unwrap_or_else(|r| r)
    }

    fn store(&self) -> Result<&imita_registry::Results, Response> {
        self.engine.results_db().map_err(err)
    }

    fn with_view(
        &self,
        id: &str,
        f: impl FnOnce(&api::RunView) -> Result<Value, Response>,
    ) -> Result<Response, Response> {
        let view = self.views.get(self.engine, id).map_err(err)?;
        let v = view.lock().unwrap_or_else(|e| e.into_inner());
        f(&v).map(|j| Response::json(200, &j))
    }

    /// The run is not being written by another process or job.
    fn idle(&self, id: &str) -> Result<(), Response> {
        if self.jobs.busy(id) {
            return Err(Response::error(
                409,
                format!("a job of this dashboard works on run {id}: wait for it or cancel it"),
            ));
        }
        match self.store()?.run(id).map_err(|e| err(e.into()))? {
            Some(m) if m.status == "running" => Err(Response::error(
                409,
                format!("run {id} is being written by another process (its state is `running`): wait for it to stop"),
            )),
            Some(_) => Ok(()),
            None => Err(err(self.engine.stored_run(id).err().unwrap_or_else(|| TaskError::Argument("no run".into())))),
        }
    }

    /// The intervals stored with the run: `imita resume RUN --binding ... --max-evals 0`.
    fn apply(&self, id: &str, b: &Value) -> Result<Response, Response> {
        let changes = api::bindings_of(b).map_err(|e| Response::error(400, e))?;
        self.idle(id)?;
        let o = RunOptions { max_evals: Some(0), threads: self.threads, ..Default::default() };
        let report = self.engine.resume(id, &changes, &o).map_err(err)?;
        Ok(Response::json(200, &json!({ "report": report })))
    }

    fn start_resume<'s>(
        &'s self,
        id: &str,
        b: &Value,
        scope: &'s std::thread::Scope<'s, '_>,
    ) -> Result<Response, Response> {
        let changes = api::bindings_of(b).map_err(|e| Response::error(400, e))?;
        let max_evals = match b.get("max_evals") {
            None | Some(Value::Null) => None,
            Some(v) => {
                Some(v.as_u64().ok_or_else(|| Response::error(400, "`max_evals`: expected a whole number >= 0"))?
                    as usize)
            }
        };
        self.idle(id)?;
        // bad intervals are refused now, not in the job
        let stored = self.engine.stored_run(id).map_err(err)?;
        crate::task::rebind::merged_bindings(&stored.task, &stored.meta, &changes).map_err(err)?;
        let job = self.jobs.add(JobKind::Resume, id).map_err(|e| Response::error(409, e))?;
        let j = job.clone();
        let id = id.to_string();
        scope.spawn(move || {
            let jj = j.clone();
            let progress =
                RunObserver(Arc::new(move |p: &crate::task::RunProgress| jj.progress(p.evaluations, p.budget)));
            let o = RunOptions {
                max_evals,
                threads: self.threads,
                progress: Some(progress),
                stop: Some(j.cancel.clone()),
                ..Default::default()
            };
            j.run(|| self.engine.resume(&id, &changes, &o));
        });
        Ok(Response::json(202, &job.json()))
    }

    fn start_section<'s>(
        &'s self,
        id: &str,
        b: &Value,
        scope: &'s std::thread::Scope<'s, '_>,
    ) -> Result<Response, Response> {
        let spec: SectionSpec = serde_json::from_value(b.clone()).map_err(|e| {
            Response::error(400, format!("section: {e} (expected {{\"design\": K, \"vary\": [NAME], \"ranges\": [[LO, HI]], \"points\": N}})"))
        })?;
        let stored = self.engine.stored_run(id).map_err(err)?;
        let job = self.jobs.add(JobKind::Section, id).map_err(|e| Response::error(409, e))?;
        let j = job.clone();
        scope.spawn(move || {
            let tell = |done: usize, total: usize| j.progress(done, total);
            let control = SectionControl { progress: Some(&tell), cancel: Some(&j.cancel), threads: self.threads };
            j.run(|| self.engine.section(&stored, &spec, &control, None));
        });
        Ok(Response::json(202, &job.json()))
    }

    fn delete(&self, id: &str) -> Result<Response, Response> {
        self.idle(id)?;
        let removed = self.store()?.remove_run(id).map_err(|e| err(e.into()))?;
        self.views.forget(id);
        if !removed {
            return Err(Response::error(404, format!("no run `{id}`")));
        }
        Ok(Response::json(200, &json!({ "deleted": id })))
    }

    /// Server-sent events, at most once a second: the runs' states (and the run's, with
    /// `?run=`) and the jobs, whenever they change.
    fn events(&self, stream: &TcpStream, req: &Request) {
        if http::start_events(stream).is_err() {
            return;
        }
        let run = req.query.get("run").cloned();
        let mut last = String::new();
        let mut quiet = Instant::now();
        loop {
            let mut state = json!({ "jobs": self.jobs.json() });
            if let Ok(store) = self.engine.results_db() {
                if let Ok(runs) = store.runs() {
                    state["runs"] = Value::Array(
                        runs.iter()
                            .map(|m| {
                                json!({"run": m.id, "status": m.status, "evaluations": m.evaluations, "step": m.step,
                                "series": m.series, "rebinds": m.rebinds})
                            })
                            .collect(),
                    );
                }
            }
            if let Some(id) = &run {
                if let Ok(view) = self.views.get(self.engine, id) {
                    let v = view.lock().unwrap_or_else(|e| e.into_inner());
                    let best = v.parts.iter().copied().min_by(|a, b| a.total().total_cmp(&b.total()));
                    state["run"] = json!({ "run": id, "status": v.stored.meta.status, "evaluations": v.stored.meta.evaluations,
                        "points": v.points.len(), "step": v.stored.meta.step, "series": v.stored.meta.series,
                        "rebinds": v.stored.meta.rebinds, "bindings": v.stored.meta.bindings,
                        "best": best.map(|p| json!({"F": p.total(), "F1": p.f1, "F2": p.f2, "F3": p.f3})) });
                }
            }
            let text = state.to_string();
            let sent = if text != last {
                last = text;
                quiet = Instant::now();
                http::event(stream, "state", &last)
            } else if quiet.elapsed() > Duration::from_secs(15) {
                quiet = Instant::now();
                // a comment line keeps proxies and the browser from timing out
                std::io::Write::write_all(&mut &*stream, b": still here\n\n")
            } else {
                Ok(())
            };
            if sent.is_err() {
                return;
            }
            std::thread::sleep(Duration::from_secs(1));
        }
    }

    fn runs_page(&self) -> Result<Response, Response> {
        let runs = crate::json::runs(self.store()?).map_err(|e| err(e.into()))?;
        Ok(Response::new(200, "text/html; charset=utf-8", pages::runs(&runs)))
    }

    fn run_page(&self, id: &str) -> Result<Response, Response> {
        let view = self.views.get(self.engine, id).map_err(err)?;
        let v = view.lock().unwrap_or_else(|e| e.into_inner());
        Ok(Response::new(200, "text/html; charset=utf-8", pages::run(&v.stored, &v.json())))
    }
}

/// A task-layer error as a response: bad input 400, an unknown run 404, the database 500.
fn err(e: TaskError) -> Response {
    let status = match &e {
        TaskError::UnknownRun { .. } => 404,
        TaskError::Argument(_) | TaskError::Model(_) | TaskError::RunExists(_) => 400,
        _ => 500,
    };
    Response::error(status, e)
}
