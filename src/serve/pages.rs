//! The dashboard's pages: server-rendered HTML (the runs table, a run's header,
//! its task and intervals) and the assets compiled into the binary: `app.js` (the
//! live parts: charts, the binding dialog, sections, jobs), `app.css`, and uPlot
//! 1.6.32 (MIT, vendored: users are often offline).

use serde_json::Value;

use super::http::Response;
use crate::task::run::Stored;

const APP_JS: &str = include_str!("assets/app.js");
const APP_CSS: &str = include_str!("assets/app.css");
const UPLOT_JS: &str = include_str!("assets/vendor/uPlot.iife.min.js");
const UPLOT_CSS: &str = include_str!("assets/vendor/uPlot.min.css");

/// A static asset by name.
pub fn asset(name: &str) -> Result<Response, Response> {
    let (ty, body) = match name {
        "app.js" => ("text/javascript; charset=utf-8", APP_JS),
        "app.css" => ("text/css; charset=utf-8", APP_CSS),
        "uPlot.iife.min.js" => ("text/javascript; charset=utf-8", UPLOT_JS),
        "uPlot.min.css" => ("text/css; charset=utf-8", UPLOT_CSS),
        _ => return Err(Response::error(404, format!("no asset {name}"))),
    };
    Ok(Response::new(200, ty, body))
}

/// HTML-escaped text.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;").replace('\'', "&#39;")
}

/// A path segment percent-encoded.
fn seg(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

fn page(title: &str, body: &str, script: &str) -> String {
    format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{} · imita</title>\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <link rel=\"stylesheet\" href=\"/assets/uPlot.min.css\"><link rel=\"stylesheet\" href=\"/assets/app.css\">\
         </head><body><header><a href=\"/\" class=\"home\">imita</a> <span class=\"where\">{}</span>\
         <span id=\"live\" class=\"live\" title=\"live updates\">○</span></header><main>{body}</main>\
         <script src=\"/assets/uPlot.iife.min.js\"></script><script src=\"/assets/app.js\"></script>\
         <script>{script}</script></body></html>\n",
        esc(title),
        esc(title)
    )
}

/// The runs page, from the JSON `imita runs --json` prints.
pub fn runs(runs: &Value) -> String {
    let mut rows = String::new();
    let list = runs["runs"].as_array().cloned().unwrap_or_default();
    for r in &list {
        let id = r["run"].as_str().unwrap_or_default();
        let best = r["best_f"].as_f64().map(|f| format!("{f:.6e}")).unwrap_or_else(|| "–".into());
        rows.push_str(&format!(
            "<tr data-run=\"{ide}\"><td><a href=\"/runs/{link}\">{ide}</a></td><td>{}</td>\
             <td class=\"state\"><span class=\"badge {st}\">{st}</span></td><td>{}</td><td class=\"num evals\">{}</td>\
             <td class=\"num step\">{}</td><td class=\"num best\" data-value=\"{}\">{best}</td><td>{}</td>\
             <td><button class=\"danger\" data-delete=\"{ide}\">delete</button></td></tr>",
            esc(r["task"].as_str().unwrap_or_default()),
            crate::json::utc_minute(r["created"].as_u64().unwrap_or(0)),
            r["evaluations"],
            r["step"],
            r["best_f"],
            if r["feasible"].as_bool() == Some(true) { "yes" } else { "no" },
            ide = esc(id),
            link = seg(id),
            st = esc(r["status"].as_str().unwrap_or_default()),
        ));
    }
    let empty = if list.is_empty() {
        "<p class=\"empty\">No runs in the database yet: start one with <code>imita optimize TASK.toml</code>.</p>"
    } else {
        ""
    };
    let body = format!(
        "<h1>Runs</h1>{empty}<table id=\"runs\"><thead><tr><th>run</th><th>task</th><th>state</th><th>started (UTC)</th>\
         <th>evaluations</th><th>step</th><th>best F</th><th>all constraints met</th><th></th></tr></thead>\
         <tbody>{rows}</tbody></table>"
    );
    page("runs", &body, "imita.runsPage();")
}

/// A run's page: the header and task rendered here, the live parts by `app.js` from the same JSON.
pub fn run(stored: &Stored, data: &Value) -> String {
    let m = &stored.meta;
    let t = &stored.task;
    let vars: String =
        t.variables.iter().map(|v| format!("<li><b>{}</b> in [{}, {}]</li>", esc(&v.name), v.min, v.max)).collect();
    let cons: String = t
        .constraints
        .iter()
        .map(|c| format!("<li>{} in [{}, {}] {}</li>", esc(&c.state), c.min, c.max, esc(&c.unit)))
        .collect();
    let body = format!(
        "<h1>Run <span id=\"run-name\">{id}</span> <span id=\"status\" class=\"badge {st}\">{st}</span></h1>\
         <p class=\"task\">task <b>{task}</b> ({file}), searcher {searcher}, budget {budget} evaluations</p>\
         <section class=\"progress\"><div>evaluations <b id=\"p-evals\">{evals}</b></div><div>step <b id=\"p-step\">{step}</b></div>\
         <div>best F <b id=\"p-F\">–</b></div><div>F1 <b id=\"p-F1\">–</b></div><div>F2 <b id=\"p-F2\">–</b></div>\
         <div>F3 <b id=\"p-F3\">–</b></div><div>series <b id=\"p-series\">{series}</b></div></section>\
         <div class=\"grid\">\
         <section class=\"card wide\"><h2>F of every trial point</h2><div id=\"history\"></div>\
         <p class=\"note\">log scale; colour: the strategy step of the point (1 red: a pure constraint violated, 2 orange: a side constraint, 3 blue: compromise)</p></section>\
         <section class=\"card\" id=\"dialog\"><h2>Binding intervals</h2><div id=\"intervals\"></div>\
         <p class=\"note\" id=\"rescore-note\"></p>\
         <div class=\"buttons\"><button id=\"apply\">store these intervals with the run</button>\
         <button id=\"reset\">back to the stored ones</button></div>\
         <div class=\"buttons\"><label>more evaluations <input id=\"more\" type=\"number\" min=\"0\" step=\"1\" value=\"{more}\"></label>\
         <button id=\"continue\">continue the search with these intervals</button></div></section>\
         <section class=\"card wide\"><h2>Best distinct designs</h2><table id=\"best\"></table>\
         <h3>Normalized minimized quantities (MQN) of the best designs</h3><div id=\"mqn\"></div></section>\
         <section class=\"card wide\"><h2>Constraints' margins of design <select id=\"margin-design\"></select></h2><table id=\"margins\"></table></section>\
         <section class=\"card wide\"><h2>Design variables of the best <input id=\"pc-n\" type=\"number\" min=\"2\" value=\"50\"> points</h2><canvas id=\"parallel\" width=\"900\" height=\"260\"></canvas></section>\
         <section class=\"card wide\"><h2>Projection: <select id=\"proj-y\"></select> against <select id=\"proj-x\"></select></h2><div id=\"projection\"></div></section>\
         <section class=\"card wide\" id=\"sections\"><h2>Sections of the criterion</h2>\
         <form id=\"section-form\">design <select id=\"s-design\"></select> vary <select id=\"s-var1\"></select> \
         <input id=\"s-lo1\" size=\"9\"> : <input id=\"s-hi1\" size=\"9\"> and <select id=\"s-var2\"><option value=\"\">(none)</option></select> \
         <input id=\"s-lo2\" size=\"9\"> : <input id=\"s-hi2\" size=\"9\"> points <input id=\"s-points\" type=\"number\" min=\"2\" value=\"11\" size=\"4\"> \
         <button id=\"s-run\" type=\"submit\">simulate</button></form>\
         <div id=\"section-jobs\"></div><div id=\"section-list\"></div><div id=\"section-plot\"></div></section>\
         <section class=\"card wide\"><h2>Jobs</h2><table id=\"jobs\"></table></section>\
         </div><details><summary>task</summary><ul>{vars}</ul><ul>{cons}</ul></details>",
        id = esc(&m.id),
        st = esc(&m.status),
        task = esc(&t.name),
        file = esc(&m.task_file),
        searcher = esc(&t.searcher),
        budget = t.max_evals,
        evals = m.evaluations,
        step = m.step,
        series = m.series,
        more = t.max_evals,
    );
    let boot = format!(
        "imita.runPage({});",
        serde_json::to_string(data).unwrap_or_else(|_| "null".into()).replace("</", "<\\/")
    );
    page(&format!("run {}", m.id), &body, &boot)
}
