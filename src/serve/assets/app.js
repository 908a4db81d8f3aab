// imita dashboard: the live parts of the pages `imita serve` renders.
// Every number shown carries its exact value in a data-value attribute (the tests read
// those and compare them with the command line's JSON).
"use strict";
(function () {
  const $ = (id) => document.getElementById(id);
  const el = (tag, attrs, ...kids) => {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === "class") e.className = v;
      else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
      else e.setAttribute(k, v);
    }
    for (const c of kids) e.append(c);
    return e;
  };
  const fmt = (v, d) => (v === null || v === undefined || !Number.isFinite(v) ? "–" : Math.abs(v) !== 0 && (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e5) ? v.toExponential(d ?? 4) : (+v.toPrecision(d ?? 6)).toString());
  const num = (v, d) => el("td", { class: "num", "data-value": v === null || v === undefined ? "null" : String(v) }, fmt(v, d));
  async function api(path, body) {
    const r = await fetch(path, body === undefined ? {} : { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
    const j = await r.json().catch(() => ({ error: "HTTP " + r.status }));
    if (!r.ok) throw new Error(j.error || "HTTP " + r.status);
    return j;
  }
  function flash(msg, bad) {
    const n = el("div", { class: "flash" + (bad ? " bad" : "") }, msg);
    document.body.append(n);
    setTimeout(() => n.remove(), bad ? 8000 : 3000);
  }
  function live(on) {
    const l = $("live");
    if (l) { l.textContent = on ? "●" : "○"; l.className = "live" + (on ? " on" : ""); }
  }

  // ---------------------------------------------------------------- runs page
  function runsPage() {
    document.querySelectorAll("button[data-delete]").forEach((b) => b.addEventListener("click", async () => {
      const id = b.getAttribute("data-delete");
      if (!confirm("Delete run " + id + " with all its points? This cannot be undone.")) return;
      try { await api("/api/runs/" + encodeURIComponent(id) + "/delete", {}); b.closest("tr").remove(); flash("deleted " + id); }
      catch (e) { flash(e.message, true); }
    }));
    const es = new EventSource("/api/events");
    es.onopen = () => live(true);
    es.onerror = () => live(false);
    es.addEventListener("state", (ev) => {
      const s = JSON.parse(ev.data);
      const rows = new Map([...document.querySelectorAll("#runs tbody tr")].map((r) => [r.getAttribute("data-run"), r]));
      let changed = (s.runs || []).length !== rows.size;
      for (const r of s.runs || []) {
        const tr = rows.get(r.run);
        if (!tr) { changed = true; continue; }
        const badge = tr.querySelector(".state .badge");
        if (badge.textContent !== r.status || tr.querySelector(".evals").textContent !== String(r.evaluations)) changed = true;
      }
      if (changed && !document.querySelector("dialog[open]")) location.reload();
    });
  }

  // ---------------------------------------------------------------- run page
  const COLORS = { 1: "#d62728", 2: "#ff7f0e", 3: "#1f77b4" };
  function runPage(data) {
    const id = data.run;
    const base = "/api/runs/" + encodeURIComponent(id);
    const S = { data, report: data.report, seq: [], F: [], step: [], x: data.variables.map(() => []), preview: null, plots: {}, sections: [] };
    window.imitaView = S;

    // --- progress header
    function header(d) {
      $("status").textContent = d.status; $("status").className = "badge " + d.status;
      $("p-evals").textContent = d.evaluations; $("p-step").textContent = d.step; $("p-series").textContent = d.series;
      const b = d.best || d.best_parts;
      for (const k of ["F", "F1", "F2", "F3"]) { $("p-" + k).textContent = b ? fmt(b[k]) : "–"; $("p-" + k).setAttribute("data-value", b ? String(b[k]) : "null"); }
    }

    // --- the F history: one uPlot, a series per step, log scale
    function historyData(F, step) {
      const xs = S.seq, ys = [1, 2, 3].map(() => new Array(xs.length).fill(null));
      for (let i = 0; i < xs.length; i++) { const f = F[i]; if (f !== null && f > 0) ys[step[i] - 1][i] = f; else if (f !== null) ys[step[i] - 1][i] = 1e-12; }
      return [xs, ...ys];
    }
    // a scatter of many points: small squares straight onto the canvas (uPlot's own point
    // markers are arcs, which 100 000 points make slow)
    function dots(u, si, i0, i1) {
      const ctx = u.ctx, xs = u.data[0], ys = u.data[si], r = Math.max(1, Math.round(1.5 * devicePixelRatio));
      const { left, top, width, height } = u.bbox;
      ctx.save(); ctx.beginPath(); ctx.rect(left, top, width, height); ctx.clip();
      ctx.fillStyle = COLORS[si];
      // one square per device pixel: points that land on a pixel already drawn are skipped
      const W = Math.ceil(width) + 1, H = Math.ceil(height) + 1, seen = new Uint8Array(W * H);
      for (let i = i0; i <= i1; i++) {
        const y = ys[i];
        if (y === null || y === undefined) continue;
        const px = Math.round(u.valToPos(xs[i], "x", true)), py = Math.round(u.valToPos(y, "y", true));
        const k = (py - Math.floor(top)) * W + (px - Math.floor(left));
        if (k >= 0 && k < seen.length) { if (seen[k]) continue; seen[k] = 1; }
        ctx.fillRect(px - r / 2, py - r / 2, r, r);
      }
      ctx.restore();
      return null;
    }
    function drawHistory() {
      const F = S.preview ? S.preview.F : S.F, step = S.preview ? S.preview.step : S.step;
      const d = historyData(F, step);
      if (!S.plots.history) {
        const w = Math.max(400, $("history").clientWidth || 900);
        S.plots.history = new uPlot({
          width: w, height: 280, scales: { x: { time: false }, y: { distr: 3 } }, legend: { show: true },
          axes: [{ label: "trial point (sequence number)" }, { label: "F" }],
          series: [{ label: "seq" }, ...[1, 2, 3].map((k) => ({ label: "step " + k, stroke: COLORS[k], fill: COLORS[k], paths: dots, points: { show: false } }))],
        }, d, $("history"));
      } else S.plots.history.setData(d);
    }

    // --- the best list, MQN bars, margins
    function bestTable(report) {
      const t = $("best"); t.innerHTML = "";
      const vars = data.variables.map((v) => v.name), mqs = data.minimized.map((m) => m.name);
      t.append(el("thead", {}, el("tr", {}, ...["#", "F", "F1", "F2", "F3", ...vars, ...mqs.map((m) => "MQN " + m), "converged"].map((h) => el("th", {}, h)))));
      const tb = el("tbody");
      report.best.forEach((b, k) => {
        const binds = mqs.length ? mqs.reduce((a, m) => (Math.abs(b.normalized[m] ?? 0) > Math.abs(b.normalized[a] ?? 0) ? m : a), mqs[0]) : null;
        tb.append(el("tr", { "data-k": String(k + 1) }, el("td", {}, String(k + 1)), num(b.F), num(b.F1, 3), num(b.F2, 3), num(b.F3),
          ...vars.map((v) => num(b.x[v])), ...mqs.map((m) => { const c = num(b.normalized[m], 4); if (m === binds) c.classList.add("binds"); return c; }),
          el("td", { title: b.note || "" }, b.converged ? "yes" : "no")));
      });
      t.append(tb);
      // MQN bars: one group per design, a bar per quantity, the binding one marked
      const box = $("mqn"); box.innerHTML = "";
      report.best.slice(0, 8).forEach((b, k) => {
        const g = el("div", { class: "mqn-design" }, el("span", { class: "mqn-title" }, "design " + (k + 1)));
        let worst = null;
        for (const m of mqs) if (worst === null || Math.abs(b.normalized[m] ?? 0) > Math.abs(b.normalized[worst] ?? 0)) worst = m;
        for (const m of mqs) {
          const v = b.normalized[m];
          const w = Math.min(1.5, Math.abs(v ?? 0)) / 1.5 * 50;
          const bar = el("span", { class: "bar" + (v < 0 ? " neg" : "") + (m === worst ? " binds" : ""), style: (v < 0 ? "right:50%;" : "left:50%;") + "width:" + w + "%" });
          g.append(el("div", { class: "mqn-row", "data-name": m, "data-value": String(v) }, el("span", { class: "mqn-name" }, m), el("span", { class: "track" }, el("span", { class: "unit-mark" }), bar), el("span", { class: "mqn-v" }, fmt(v, 4) + (m === worst ? " (binds)" : ""))));
        }
        box.append(g);
      });
      // designs for margins and sections
      for (const sel of [$("margin-design"), $("s-design")]) {
        const keep = sel.value; sel.innerHTML = "";
        report.best.forEach((b, k) => sel.append(el("option", { value: String(k + 1) }, (k + 1) + " (F " + fmt(b.F, 4) + ")")));
        if (keep && +keep <= report.best.length) sel.value = keep;
      }
      margins(report);
    }
    function margins(report) {
      const t = $("margins"); t.innerHTML = "";
      const b = report.best[(+$("margin-design").value || 1) - 1];
      if (!b) return;
      t.append(el("thead", {}, el("tr", {}, ...["quantity", "kind", "value", "min", "max", "margin (inside > 0)"].map((h) => el("th", {}, h)))));
      const tb = el("tbody");
      const row = (name, kind, lo, hi) => {
        const v = b.state[name];
        const m = v === undefined ? null : Math.min(lo === null ? Infinity : v - lo, hi === null ? Infinity : hi - v);
        const tr = el("tr", { class: m !== null && m < 0 ? "violated" : "" }, el("td", {}, name), el("td", {}, kind), num(v), num(lo), num(hi), num(Number.isFinite(m) ? m : null));
        tb.append(tr);
      };
      for (const c of data.constraints) row(c.state, "constraint", c.min, c.max);
      for (const q of data.minimized) row(q.state, "side constraint of " + q.name, q.side[0], q.side[1]);
      t.append(tb);
    }

    // --- parallel coordinates of the best N points
    function parallel() {
      const c = $("parallel"), g = c.getContext("2d");
      c.width = Math.max(400, c.parentElement.clientWidth - 30);
      g.clearRect(0, 0, c.width, c.height);
      const F = S.preview ? S.preview.F : S.F;
      const n = Math.max(2, +$("pc-n").value || 50);
      // the best n in one pass (a sorted list of at most n)
      const idx = [];
      for (let i = 0; i < F.length; i++) {
        const f = F[i];
        if (f === null || (idx.length === n && f >= F[idx[n - 1]])) continue;
        let k = idx.length;
        while (k > 0 && F[idx[k - 1]] > f) k--;
        idx.splice(k, 0, i);
        if (idx.length > n) idx.pop();
      }
      const vars = data.variables, m = vars.length, pad = 40;
      const X = (k) => pad + (m === 1 ? (c.width - 2 * pad) / 2 : (k * (c.width - 2 * pad)) / (m - 1));
      const Y = (k, v) => { const { min, max } = vars[k]; return c.height - 30 - ((v - min) / (max - min || 1)) * (c.height - 60); };
      g.strokeStyle = "#888"; g.fillStyle = "#222"; g.font = "12px sans-serif";
      vars.forEach((v, k) => { g.beginPath(); g.moveTo(X(k), 30); g.lineTo(X(k), c.height - 30); g.stroke(); g.fillText(v.name, X(k) - 20, 18); g.fillText(fmt(v.min, 3), X(k) + 3, c.height - 18); g.fillText(fmt(v.max, 3), X(k) + 3, 40); });
      idx.slice().reverse().forEach((i, r) => {
        const t = 1 - r / Math.max(1, idx.length - 1);
        g.strokeStyle = `hsla(${220 - 200 * (1 - t)}, 70%, 45%, ${0.25 + 0.6 * (1 - t)})`;
        g.beginPath();
        vars.forEach((_, k) => { const y = Y(k, S.x[k][i]); if (k === 0) g.moveTo(X(k) - (m === 1 ? 30 : 0), y); else g.lineTo(X(k), y); if (m === 1) g.lineTo(X(k) + 30, y); });
        g.stroke();
      });
    }

    // --- projection of a state variable against a design variable
    async function projection() {
      const yn = $("proj-y").value, xk = +$("proj-x").value;
      if (!yn) return;
      const col = await api(base + "/column?name=" + encodeURIComponent(yn));
      const pts = S.x[xk].map((x, i) => [x, col.values[i]]).filter((p) => p[1] !== null && p[0] !== null).sort((a, b) => a[0] - b[0]);
      const d = [pts.map((p) => p[0]), pts.map((p) => p[1])];
      if (S.plots.proj) S.plots.proj.destroy();
      S.plots.proj = new uPlot({ width: Math.max(400, $("projection").clientWidth || 900), height: 260, scales: { x: { time: false } },
        axes: [{ label: data.variables[xk].name }, { label: yn }],
        series: [{}, { label: yn, stroke: "#1f77b4", paths: () => null, points: { show: true, size: 3, fill: "#1f77b4" } }] }, d, $("projection"));
    }

    // --- the binding-interval dialog
    const stored = () => Object.fromEntries(data.minimized.map((m) => [m.name, m.binding.slice()]));
    let current = stored();
    function intervals() {
      const box = $("intervals"); box.innerHTML = "";
      if (!data.minimized.length) { box.append(el("p", { class: "note" }, "This task has a criterion, not minimized quantities: no binding intervals.")); $("apply").disabled = true; return; }
      for (const m of data.minimized) {
        const [lo, hi] = current[m.name], tb = m.task_binding, span = Math.max(tb[1] - tb[0], hi - lo, 1e-300);
        const smin = Math.min(lo, tb[0] - span, m.normalize === "zero" ? 0 : -Infinity), smax = Math.max(hi, tb[1] + span);
        const step = (smax - smin) / 1000;
        const mk = (k, v) => el("input", { type: "range", min: String(smin), max: String(smax), step: String(step), value: String(v), "data-name": m.name, "data-end": k, class: "handle" });
        const nb = (k, v) => el("input", { type: "number", step: "any", value: String(v), "data-name": m.name, "data-end": k, class: "typed" });
        box.append(el("div", { class: "interval", "data-name": m.name }, el("div", { class: "iv-name" }, m.name + " (" + m.state + (m.unit ? ", " + m.unit : "") + ")" + (m.rebound ? " · re-bound" : "")),
          el("div", { class: "handles" }, mk(0, lo), mk(1, hi)), el("div", {}, nb(0, lo), " : ", nb(1, hi), el("span", { class: "note" }, "  task's [" + tb[0] + ", " + tb[1] + "]"))));
      }
      box.querySelectorAll("input").forEach((inp) => inp.addEventListener("input", () => {
        const name = inp.getAttribute("data-name"), k = +inp.getAttribute("data-end");
        let v = parseFloat(inp.value);
        if (!Number.isFinite(v)) return;
        const other = current[name][1 - k];
        if (k === 0 && v >= other) v = other - Math.abs(other) * 1e-9 - 1e-300;
        if (k === 1 && v <= other) v = other + Math.abs(other) * 1e-9 + 1e-300;
        current[name][k] = v;
        box.querySelectorAll(`input[data-name="${CSS.escape(name)}"][data-end="${k}"]`).forEach((o) => { if (o !== inp) o.value = String(v); });
        rescore();
      }));
    }
    function changes() {
      const out = {};
      for (const m of data.minimized) { const c = current[m.name]; if (c[0] !== m.binding[0] || c[1] !== m.binding[1]) out[m.name] = c.slice(); }
      return out;
    }
    // the server's binary preview: a JSON head, then F (f64) and the step (u8) of every point
    async function preview(ch) {
      const r = await fetch(base + "/rescore?format=binary", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify({ bindings: ch }) });
      if (!r.ok) { const j = await r.json().catch(() => ({})); throw new Error(j.error || "HTTP " + r.status); }
      const buf = await r.arrayBuffer(), n = new DataView(buf).getUint32(0, true);
      const head = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
      const off = Math.ceil((4 + n) / 8) * 8, m = head.points;
      const F64 = new Float64Array(buf, off, m), steps = new Uint8Array(buf, off + 8 * m, m);
      head.F = Array.from(F64, (f) => (Number.isNaN(f) ? null : f));
      head.step = Array.from(steps);
      return head;
    }
    let pending = false, again = false;
    async function rescore() {
      performance.mark("rebind-start");
      if (pending) { again = true; return; }
      pending = true;
      try {
        const ch = changes();
        if (!Object.keys(ch).length) { S.preview = null; S.report = data.report; }
        else { const r = await preview(ch); S.preview = r; S.report = r.report; $("rescore-note").textContent = `re-scored ${r.F.length} stored points in ${r.server_ms.toFixed(1)} ms on the server (preview: not stored)`; }
        const t1 = performance.now();
        bestTable(S.report);
        const t2 = performance.now();
        drawHistory();
        const t3 = performance.now();
        parallel();
        const t4 = performance.now();
        await new Promise((res) => requestAnimationFrame(() => res()));
        S.timings = { fetch: t1 - performance.getEntriesByName("rebind-start").pop().startTime, best: t2 - t1, history: t3 - t2, parallel: t4 - t3, frame: performance.now() - t4 };
        performance.mark("rebind-end");
        const m = performance.measure("rebind", "rebind-start", "rebind-end");
        S.lastRebindMs = m.duration;
        document.body.setAttribute("data-rebound", JSON.stringify(ch));
      } catch (e) { flash(e.message, true); }
      pending = false;
      if (again) { again = false; rescore(); }
    }
    $("reset").addEventListener("click", () => { current = stored(); intervals(); rescore(); });
    $("apply").addEventListener("click", async () => {
      try { const r = await api(base + "/apply", { bindings: changes() }); flash("intervals stored with run " + id); await reload(r.report); }
      catch (e) { flash(e.message, true); }
    });
    $("continue").addEventListener("click", async () => {
      try { const j = await api(base + "/resume", { bindings: changes(), max_evals: +$("more").value }); flash("job " + j.id + ": resuming " + id); }
      catch (e) { flash(e.message, true); }
    });
    async function reload() {
      const d = await api(base);
      Object.assign(data, d); S.report = d.report; S.preview = null; current = stored();
      header(d); intervals(); bestTable(S.report);
      await points(true);
    }

    // --- points, live
    // one load at a time: a live update never appends what the first load is still reading
    let loading = Promise.resolve();
    function points(all) {
      loading = loading.then(() => loadPoints(all)).catch((e) => flash(e.message, true));
      return loading;
    }
    async function loadPoints(all) {
      const from = all ? 0 : S.seq.length;
      const p = await api(base + "/points?from=" + from);
      if (all) { S.seq = []; S.F = []; S.step = []; S.x = data.variables.map(() => []); }
      S.seq.push(...p.seq); S.F.push(...p.F); S.step.push(...p.step); p.x.forEach((c, k) => S.x[k].push(...c));
      if (!S.preview) { drawHistory(); parallel(); }
    }

    // --- sections
    function sectionForm() {
      const vars = data.variables;
      for (const [sel, none] of [[$("s-var1"), false], [$("s-var2"), true]]) {
        sel.innerHTML = ""; if (none) sel.append(el("option", { value: "" }, "(none)"));
        vars.forEach((v) => sel.append(el("option", { value: v.name }, v.name)));
      }
      const fill = (k) => { const v = vars.find((x) => x.name === $("s-var" + k).value); $("s-lo" + k).value = v ? v.min : ""; $("s-hi" + k).value = v ? v.max : ""; };
      $("s-var1").addEventListener("change", () => fill(1)); $("s-var2").addEventListener("change", () => fill(2)); fill(1); fill(2);
      $("section-form").addEventListener("submit", async (ev) => {
        ev.preventDefault();
        const vary = [$("s-var1").value], ranges = [[+$("s-lo1").value, +$("s-hi1").value]];
        if ($("s-var2").value) { vary.push($("s-var2").value); ranges.push([+$("s-lo2").value, +$("s-hi2").value]); }
        try { const j = await api(base + "/sections", { design: +$("s-design").value, vary, ranges, points: +$("s-points").value }); flash("job " + j.id + ": section"); S.sectionJob = j.id; }
        catch (e) { flash(e.message, true); }
      });
    }
    async function loadSections(show) {
      const r = await api(base + "/sections");
      S.sections = r.sections;
      const box = $("section-list"); box.innerHTML = "";
      r.sections.forEach((s) => box.append(el("button", { class: "section-btn", "data-id": String(s.id), onclick: () => drawSection(s) }, "section " + s.id + ": design " + s.spec.design + ", " + s.axes.map((a) => a.name).join(" × ") + " (" + s.points.length + " points)")));
      if (show && r.sections.length) drawSection(r.sections[r.sections.length - 1]);
    }
    function drawSection(s) {
      const box = $("section-plot"); box.innerHTML = "";
      if (S.plots.section) { S.plots.section.destroy(); S.plots.section = null; }
      box.setAttribute("data-section", String(s.id));
      const names = ["F", "F1", "F2", "F3", ...Object.keys(s.points.find((p) => !p.failure)?.state || {})];
      const sel = el("select", { id: "section-var" }, ...names.map((n) => el("option", { value: n }, n)));
      box.append(el("div", {}, "show ", sel, s.axes.length === 1 ? "  (red points: a pure constraint is violated; the black line: the design)" : "  (log10 of the value; darker hatched cells: a pure constraint is violated; ✚ the design)"));
      const val = (p, n) => (n in p ? p[n] : p.state[n] ?? null);
      const area = el("div", { id: "section-chart" }); box.append(area);
      const draw = () => {
        const n = sel.value; area.innerHTML = "";
        if (S.plots.section) { S.plots.section.destroy(); S.plots.section = null; }
        if (s.axes.length === 1) {
          const xs = s.points.map((p) => p.at[0]), ys = s.points.map((p) => val(p, n));
          const bad = s.points.map((p, i) => (p.step === 1 ? ys[i] : null));
          const design = s.axes[0].design;
          S.plots.section = new uPlot({ width: Math.max(400, box.clientWidth || 900), height: 300, scales: { x: { time: false } },
            axes: [{ label: s.axes[0].name }, { label: n }],
            series: [{}, { label: n, stroke: "#1f77b4", width: 2, points: { show: true, size: 5 } }, { label: "constraint violated", stroke: "#d62728", paths: () => null, points: { show: true, size: 7, fill: "#d62728" } }],
            hooks: { draw: [(u) => { const x = u.valToPos(design, "x", true); const c = u.ctx; c.save(); c.strokeStyle = "#000"; c.setLineDash([5, 4]); c.beginPath(); c.moveTo(x, u.bbox.top); c.lineTo(x, u.bbox.top + u.bbox.height); c.stroke(); c.restore(); }] } },
            [xs, ys, bad], area);
        } else heatmap(area, s, (p) => val(p, n));
      };
      sel.addEventListener("change", draw); draw();
      // the values as a table (exact in data-value)
      const t = el("table", { id: "section-table", class: "compact" });
      t.append(el("thead", {}, el("tr", {}, ...[...s.axes.map((a) => a.name), "F", "F1", "F2", "F3", "step"].map((h) => el("th", {}, h)))));
      const tb = el("tbody");
      s.points.forEach((p) => tb.append(el("tr", {}, ...p.at.map((v) => num(v)), num(p.F), num(p.F1, 3), num(p.F2, 3), num(p.F3), el("td", {}, String(p.step)))));
      t.append(tb);
      box.append(el("details", {}, el("summary", {}, "values"), t));
    }
    function heatmap(area, s, get) {
      const [a, b] = s.axes, nx = a.values.length, ny = b.values.length;
      const c = el("canvas", { width: "640", height: "480" }); area.append(c);
      const g = c.getContext("2d"), L = 70, T = 20, W = c.width - L - 20, H = c.height - T - 50;
      const z = s.points.map((p) => { const v = get(p); return v === null ? null : Math.log10(Math.max(Math.abs(v), 1e-300)); });
      const fin = z.filter((v) => v !== null), lo = Math.min(...fin), hi = Math.max(...fin), span = hi - lo || 1;
      const color = (t) => `hsl(${240 - 240 * t}, 75%, ${35 + 25 * t}%)`;
      for (let i = 0; i < nx; i++) for (let j = 0; j < ny; j++) {
        const k = i * ny + j, v = z[k];
        const x0 = L + (i * W) / nx, y0 = T + H - ((j + 1) * H) / ny;
        g.fillStyle = v === null ? "#bbb" : color((v - lo) / span); g.fillRect(x0, y0, W / nx + 0.5, H / ny + 0.5);
        if (s.points[k].step === 1) { g.strokeStyle = "rgba(0,0,0,0.45)"; g.beginPath(); g.moveTo(x0, y0 + H / ny); g.lineTo(x0 + W / nx, y0); g.stroke(); }
      }
      // contours (marching squares on the cell centres), ten levels
      const cx = (i) => L + ((i + 0.5) * W) / nx, cy = (j) => T + H - ((j + 0.5) * H) / ny;
      g.strokeStyle = "rgba(255,255,255,0.8)"; g.lineWidth = 1;
      for (let l = 1; l < 10; l++) {
        const lev = lo + (l * span) / 10;
        for (let i = 0; i + 1 < nx; i++) for (let j = 0; j + 1 < ny; j++) {
          const q = [z[i * ny + j], z[(i + 1) * ny + j], z[(i + 1) * ny + j + 1], z[i * ny + j + 1]];
          if (q.some((v) => v === null)) continue;
          const P = [[cx(i), cy(j)], [cx(i + 1), cy(j)], [cx(i + 1), cy(j + 1)], [cx(i), cy(j + 1)]];
          const cuts = [];
          for (let e = 0; e < 4; e++) { const u = q[e], w = q[(e + 1) % 4]; if ((u < lev) !== (w < lev)) { const t = (lev - u) / (w - u); cuts.push([P[e][0] + t * (P[(e + 1) % 4][0] - P[e][0]), P[e][1] + t * (P[(e + 1) % 4][1] - P[e][1])]); } }
          for (let k = 0; k + 1 < cuts.length; k += 2) { g.beginPath(); g.moveTo(...cuts[k]); g.lineTo(...cuts[k + 1]); g.stroke(); }
        }
      }
      const X = (v) => L + ((v - a.values[0]) / (a.values[nx - 1] - a.values[0])) * (W - W / nx) + W / nx / 2;
      const Y = (v) => T + H - ((v - b.values[0]) / (b.values[ny - 1] - b.values[0])) * (H - H / ny) - H / ny / 2;
      g.strokeStyle = "#000"; g.lineWidth = 3; const dx = X(a.design), dy = Y(b.design);
      g.beginPath(); g.moveTo(dx - 8, dy); g.lineTo(dx + 8, dy); g.moveTo(dx, dy - 8); g.lineTo(dx, dy + 8); g.stroke();
      g.fillStyle = "#222"; g.font = "12px sans-serif"; g.lineWidth = 1;
      g.fillText(a.name, L + W / 2 - 20, c.height - 10); g.fillText(fmt(a.values[0], 3), L, T + H + 15); g.fillText(fmt(a.values[nx - 1], 3), L + W - 40, T + H + 15);
      g.save(); g.translate(14, T + H / 2 + 20); g.rotate(-Math.PI / 2); g.fillText(b.name, 0, 0); g.restore();
      g.fillText(fmt(b.values[0], 3), 18, T + H); g.fillText(fmt(b.values[ny - 1], 3), 18, T + 10);
      area.append(el("div", { class: "note" }, `log10 from ${fmt(lo, 3)} (blue) to ${fmt(hi, 3)} (red)`));
    }

    // --- jobs
    function jobs(list) {
      const t = $("jobs"); t.innerHTML = "";
      const mine = list.filter((j) => j.run === id);
      if (!mine.length) { t.append(el("tr", {}, el("td", {}, "no jobs on this run"))); return; }
      t.append(el("thead", {}, el("tr", {}, ...["job", "kind", "state", "progress", ""].map((h) => el("th", {}, h)))));
      const tb = el("tbody");
      for (const j of mine) {
        const pct = j.total ? Math.round((100 * j.done) / j.total) : 0;
        tb.append(el("tr", { "data-job": String(j.id), "data-state": j.state }, el("td", {}, String(j.id)), el("td", {}, j.kind), el("td", {}, j.state + (j.error ? ": " + j.error : "")),
          el("td", {}, el("progress", { max: "100", value: String(pct) }), " " + j.done + " / " + j.total),
          el("td", {}, j.state === "running" ? el("button", { onclick: () => api("/api/jobs/" + j.id + "/cancel", {}).catch((e) => flash(e.message, true)) }, "cancel") : "")));
      }
      t.append(tb);
      const sj = mine.filter((j) => j.kind === "section");
      $("section-jobs").innerHTML = "";
      for (const j of sj.filter((j) => j.state === "running")) $("section-jobs").append(el("div", {}, "section job " + j.id + ": ", el("progress", { max: String(j.total || 1), value: String(j.done) }), ` ${j.done} / ${j.total}`));
      const done = sj.filter((j) => j.state === "finished").map((j) => j.id);
      const newest = Math.max(0, ...done);
      if (newest > (S.sectionsSeen || 0)) { S.sectionsSeen = newest; loadSections(true); }
    }

    // --- boot
    header(data); intervals(); bestTable(S.report); sectionForm();
    const py = $("proj-y"), px = $("proj-x");
    data.states.forEach((n) => py.append(el("option", { value: n }, n)));
    data.variables.forEach((v, k) => px.append(el("option", { value: String(k) }, v.name)));
    py.addEventListener("change", projection); px.addEventListener("change", projection);
    $("margin-design").addEventListener("change", () => margins(S.report));
    $("pc-n").addEventListener("input", parallel);
    points(true).then(() => { projection(); document.body.setAttribute("data-ready", "1"); });
    loadSections(false);
    let last = { evaluations: data.evaluations, status: data.status, rebinds: data.rebinds, bindings: JSON.stringify(data.bindings) };
    const es = new EventSource("/api/events?run=" + encodeURIComponent(id));
    es.onopen = () => live(true);
    es.onerror = () => live(false);
    es.addEventListener("state", async (ev) => {
      const s = JSON.parse(ev.data);
      jobs(s.jobs || []);
      if (!s.run) return;
      header(s.run);
      const bindings = JSON.stringify(s.run.bindings);
      if (s.run.rebinds !== last.rebinds || bindings !== last.bindings || s.run.status !== last.status) {
        last = { evaluations: s.run.evaluations, status: s.run.status, rebinds: s.run.rebinds, bindings };
        const keep = S.preview ? changes() : null;
        await reload();
        if (keep && Object.keys(keep).length) { for (const [k, v] of Object.entries(keep)) current[k] = v; intervals(); rescore(); }
      } else if (s.run.points > S.seq.length) {
        last.evaluations = s.run.evaluations;
        await points(false);
        if (!S.preview) { const d = await api(base); S.report = d.report; data.report = d.report; bestTable(S.report); }
      }
    });
  }

  window.imita = { runsPage, runPage };
})();
