#include "monitor/page.h"

namespace vsds::monitor {

// One self-contained page: dygraphs comes from the monitor itself (/dygraph.min.js, Debian's
// libjs-dygraphs), nothing from the internet. Live: an EventSource on /api/stream; view: /api/log.
// The token for the POST endpoints is the URL's ?token= (vsds run prints the URL).
const char* PageHtml() {
  return R"HTML(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>vsds monitor</title>
<link rel="stylesheet" href="/dygraph.min.css">
<script src="/dygraph.min.js"></script>
<style>
body { font-family: sans-serif; margin: 8px; font-size: 13px; }
#top { display: flex; gap: 16px; flex-wrap: wrap; }
table.kv td { padding: 1px 6px; } table.kv td:first-child { color: #555; }
#plots { display: grid; grid-template-columns: 1fr 1fr; gap: 6px; }
.plot { height: 190px; }
.state-RUNNING { color: #060; font-weight: bold; } .state-FAULT { color: #b00; font-weight: bold; }
.state-STOPPING, .state-RESTRAINED, .state-RELEASING { color: #a60; font-weight: bold; }
.refused { color: #b00; } .accepted { color: #060; }
button { margin: 2px; }
</style></head><body>
<h3>vsds <span id="mode"></span>: <span id="scenario"></span>, config <span id="config_hash"></span></h3>
<div id="top">
<table class="kv">
<tr><td>state</td><td><span id="state"></span></td></tr>
<tr><td>fault</td><td id="fault"></td></tr>
<tr><td>stop path</td><td id="stop_path"></td></tr>
<tr><td>loop time</td><td><span id="t"></span> s</td></tr>
<tr><td>airspeed</td><td><span id="airspeed"></span> m/s</td></tr>
<tr><td>run</td><td id="finished"></td></tr>
</table>
<table class="kv">
<tr><td>step time p50 / p99 / max</td><td><span id="step_p50"></span> / <span id="step_p99"></span> / <span id="step_max"></span> ns</td></tr>
<tr><td>wake latency p50 / p99 / max</td><td><span id="wake_p50"></span> / <span id="wake_p99"></span> / <span id="wake_max"></span> ns</td></tr>
<tr><td>overruns</td><td id="overruns"></td></tr>
<tr><td>records written / dropped</td><td><span id="records_written"></span> / <span id="records_dropped"></span></td></tr>
<tr><td>monitor samples dropped</td><td id="samples_dropped"></td></tr>
<tr><td>laws</td><td id="laws"></td></tr>
</table>
<div>
<div><b>Live change</b> (within the config's live_bounds)<br>
<select id="param"></select> = <input id="value" size="8"> ramp <input id="ramp" size="4" value="0.5"> s
<button id="apply">apply</button><br><span id="set_result"></span><br>
<span id="bound"></span></div>
<div><button id="stop">Stop (restrain)</button> <button id="wind_off">Wind is off (release)</button>
<span id="cmd_result"></span></div>
<div>window <select id="window"><option>5</option><option selected>10</option><option>30</option>
<option>60</option><option>120</option><option value="1e9">all</option></select> s</div>
</div>
</div>
<div><b>live changes</b>: <span id="changes">none</span></div>
<div id="plots">
<div id="plot_h" class="plot"></div><div id="plot_alpha" class="plot"></div>
<div id="plot_force" class="plot"></div><div id="plot_torque" class="plot"></div>
<div id="plot_u" class="plot"></div><div id="plot_d" class="plot"></div>
</div>
<script>
"use strict";
const token = new URLSearchParams(location.search).get("token") || "";
const SERIES = [
  {id: "plot_h", title: "h [m]", cols: ["h_m"]},
  {id: "plot_alpha", title: "alpha [rad]", cols: ["alpha_rad"]},
  {id: "plot_force", title: "plunge force vs reference [N]", cols: ["force_n", "ref_plunge_n"]},
  {id: "plot_torque", title: "pitch torque vs reference [N m]", cols: ["torque_nm", "ref_pitch_nm"]},
  {id: "plot_u", title: "drive voltages [V]", cols: ["u_plunge_v", "u_pitch_v"]},
  {id: "plot_d", title: "UIE d_hat_e [V]", cols: ["d_hat_plunge_v", "d_hat_pitch_v"]},
];
let info = null, cols = [], data = [], graphs = {}, events = [], dirty = false, live = false;
const $ = (id) => document.getElementById(id);
const fmt = (v, d) => (v === null || v === undefined) ? "-" :
  (typeof v === "number" ? (Math.abs(v) >= 1e4 || d === 0 ? v.toFixed(0) : v.toPrecision(d || 4)) : String(v));
function setText(id, v, d) { $(id).textContent = fmt(v, d); }
function lawText(l) { return "k = [" + l.stiffness_poly.map((k) => fmt(k)).join(", ") + "], c = " + fmt(l.damping); }

function rowsFor(s, rows) {
  const idx = s.cols.map((c) => cols.indexOf(c));
  return rows.map((r) => [r[0]].concat(idx.map((i) => r[i])));
}
function drawEvents(canvas, area, g) {
  canvas.fillStyle = "rgba(200, 0, 200, 0.8)";
  for (const e of events) {
    if (e.t_s === null || e.t_s === undefined) continue;
    const x = g.toDomXCoord(e.t_s);
    canvas.fillRect(x, area.y, 2, area.h);
  }
}
function makeGraphs(rows) {
  for (const s of SERIES) {
    const init = rows.length ? rowsFor(s, rows) : [[0].concat(s.cols.map(() => null))];
    graphs[s.id] = new Dygraph($(s.id), init, {
      labels: ["t"].concat(s.cols), title: s.title, xlabel: "t [s]", legend: "always",
      labelsSeparateLines: false, showRangeSelector: !live, underlayCallback: drawEvents,
      connectSeparatedPoints: true,
    });
  }
}
function redraw() {
  if (!dirty || !data.length) return;
  dirty = false;
  const tmax = data[data.length - 1][0], w = Number($("window").value);
  let first = data.length - 1;
  while (first > 0 && data[first - 1][0] >= tmax - w) first--;
  const rows = data.slice(first);
  for (const s of SERIES) graphs[s.id].updateOptions({file: rowsFor(s, rows)});
}
function showChanges(list) {
  events = list || [];
  if (!events.length) { $("changes").textContent = "none"; return; }
  $("changes").textContent = events.map((e) => "#" + e.id + " " + JSON.stringify(e.set || {}) +
      " ramp " + e.ramp_s + " s, in effect from t = " + fmt(e.t_s) + " s").join("; ");
}
function showState(s) {
  if (info && s.laws) info.laws = s.laws;
  if (s.state !== undefined) { $("state").textContent = s.state; $("state").className = "state-" + s.state; }
  setText("fault", s.fault); setText("stop_path", s.stop_path); setText("t", s.t_s, 5);
  setText("airspeed", s.airspeed_mps); setText("overruns", s.overruns, 0);
  setText("step_p50", s.step_ns.p50, 0); setText("step_p99", s.step_ns.p99, 0); setText("step_max", s.step_ns.max, 0);
  setText("wake_p50", s.wake_latency_ns.p50, 0); setText("wake_p99", s.wake_latency_ns.p99, 0);
  setText("wake_max", s.wake_latency_ns.max, 0);
  setText("records_written", s.records_written, 0); setText("records_dropped", s.records_dropped, 0);
  setText("samples_dropped", s.samples_dropped, 0);
  $("laws").textContent = "plunge " + lawText(s.laws.plunge) + "; pitch " + lawText(s.laws.pitch);
  $("finished").textContent = s.finished ? ("finished: " + (s.summary ? s.summary.final_state : "")) : "live";
  showChanges(s.changes);
}
function fillParams() {
  const sel = $("param");
  for (const dof of ["plunge", "pitch"]) {
    const b = info.live_bounds[dof];
    sel.add(new Option(dof + ".damping", dof + ".damping"));
    b.stiffness_poly.forEach((_, i) => sel.add(new Option(dof + ".k" + i, dof + ".k" + i)));
  }
  sel.onchange = () => {
    const [dof, p] = sel.value.split(".");
    const b = info.live_bounds[dof], l = info.laws[dof];
    const range = p === "damping" ? b.damping : b.stiffness_poly[Number(p.slice(1))];
    const cur = p === "damping" ? l.damping : (l.stiffness_poly[Number(p.slice(1))] || 0);
    $("bound").textContent = "bounds [" + fmt(range[0]) + ", " + fmt(range[1]) + "], now " + fmt(cur);
  };
  sel.onchange();
  $("ramp").value = info.default_ramp_s;
}
async function post(path, body, out) {
  if (!token) { $(out).textContent = "no token in this page's URL (vsds run prints the URL)"; $(out).className = "refused"; return; }
  const r = await fetch(path, {method: "POST", headers: {"X-Vsds-Token": token, "Content-Type": "application/json"},
                               body: JSON.stringify(body || {})});
  const j = await r.json();
  $(out).textContent = r.ok ? (path + ": " + JSON.stringify(j)) : ("refused (" + r.status + "): " + j.error);
  $(out).className = r.ok ? "accepted" : "refused";
}
$("apply").onclick = () => {
  const changes = {}; changes[$("param").value] = Number($("value").value);
  post("/api/set", {changes: changes, ramp_s: Number($("ramp").value)}, "set_result");
};
$("stop").onclick = () => post("/api/stop", {}, "cmd_result");
$("wind_off").onclick = () => post("/api/wind_off", {}, "cmd_result");
$("window").onchange = () => { dirty = true; redraw(); };

async function main() {
  info = await (await fetch("/api/info")).json();
  cols = info.columns;
  live = info.mode === "live";
  $("mode").textContent = live ? "live run" : "finished log";
  setText("scenario", info.metadata.scenario); setText("config_hash", info.metadata.config_hash);
  if (live) {
    fillParams();
    makeGraphs([]);
    const es = new EventSource("/api/stream");
    es.addEventListener("update", (ev) => {
      const m = JSON.parse(ev.data);
      for (const r of m.samples) data.push(r);
      const keep = 120 * info.sample_rate_hz;
      if (data.length > keep) data.splice(0, data.length - keep);
      if (m.samples.length) dirty = true;
      showState(m.state);
    });
    setInterval(redraw, 250);
  } else {
    for (const id of ["apply", "stop", "wind_off", "param", "value", "ramp"]) $(id).disabled = true;
    const log = await (await fetch("/api/log")).json();
    data = log.samples;
    const md = log.metadata;
    $("state").textContent = md.final_state || "-"; $("state").className = "state-" + md.final_state;
    setText("fault", md.safe_stop); setText("stop_path", md.stop_path);
    setText("records_written", log.rows, 0); setText("records_dropped", md.records_dropped);
    const tm = log.timing;
    setText("step_p50", tm.step_ns.p50, 0); setText("step_p99", tm.step_ns.p99, 0); setText("step_max", tm.step_ns.max, 0);
    setText("wake_p50", tm.wake_latency_ns.p50, 0); setText("wake_p99", tm.wake_latency_ns.p99, 0);
    setText("wake_max", tm.wake_latency_ns.max, 0); setText("overruns", tm.overruns, 0);
    $("finished").textContent = "finished log " + log.path + " (" + log.rows + " records, every " + log.every + ". shown)";
    showChanges(log.events.map((e) => Object.assign({set: {plunge: e.plunge.to, pitch: e.pitch.to}}, e)));
    $("window").value = "1e9";
    makeGraphs(data);
  }
}
main();
</script></body></html>
)HTML";
}

}  // namespace vsds::monitor
