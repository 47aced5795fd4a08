// The flight-log page: upload a log, follow its parse, show its summary; then validate the
// model against it (a job), follow the job, show the comparison and plot the overlay.
// Errors are RFC 9457 problem+json; those naming a field are shown next to it.

import { $, clearErrors, Poller, showProblem, showRequestProblem, value } from "./common.js";
import { linePlot } from "./plot.js";

const POLL_MS = 250;
const MAX_PLOT_POINTS = 2000;
const FAST_DT_S = 0.01;

let log = null; // the FlightLogPublic shown

// --- requests -----------------------------------------------------------------------------

async function send(url, init) {
  let response;
  try {
    response = await fetch(url, init);
  } catch (err) {
    return { ok: false, body: { title: "No answer from the server", detail: String(err) } };
  }
  const body = await response.json().catch(() => null);
  return { ok: response.ok, status: response.status,
    body: body || { title: response.statusText, status: response.status } };
}

// --- formatting ---------------------------------------------------------------------------

const fixed = (v, d) => (v === null || v === undefined ? "–" : v.toFixed(d));

function pick(obj, key) {
  return key.split(".").reduce((o, k) => (o === null || o === undefined ? o : o[k]), obj);
}

// Each dd[data-key] of `root` from `obj`: data-value holds the API's value, the text its
// scaled and rounded form, or data-none (else "–") when it is null.
function fillFigures(root, obj) {
  for (const dd of root.querySelectorAll("dd[data-key]")) {
    const raw = pick(obj, dd.dataset.key);
    const none = raw === null || raw === undefined;
    dd.dataset.value = none ? "" : String(raw);
    if (none) dd.textContent = dd.dataset.none || "–";
    else if (typeof raw === "number") {
      const scaled = raw * Number(dd.dataset.scale || 1);
      dd.textContent = scaled.toFixed(Number(dd.dataset.digits || 0));
    } else dd.textContent = String(raw);
  }
}

function fillRows(table, items, cells) {
  const body = table.querySelector("tbody");
  body.replaceChildren(...items.map((item) => {
    const row = document.createElement("tr");
    for (const text of cells(item)) {
      const td = document.createElement("td");
      td.textContent = text;
      row.append(td);
    }
    return row;
  }));
}

function fillList(list, lines) {
  list.replaceChildren(...lines.map((line) => {
    const li = document.createElement("li");
    li.textContent = line;
    return li;
  }));
}

function setStatus(id, status, detail = "") {
  $(`${id}-status`).textContent = status;
  $(`${id}-status`).dataset.status = status;
  $(`${id}-detail`).textContent = detail;
}

// One poll at a time: the log while it parses, then its validation's job.
const poller = new Poller(POLL_MS, () => { $("cancel").hidden = true; });

// --- the log ------------------------------------------------------------------------------

async function upload(event) {
  event.preventDefault();
  const form = $("upload");
  clearErrors(form);
  const file = $("log-file").files[0];
  if (!file) {
    showRequestProblem({ title: "No file",
      errors: [{ loc: ["body", "file"], message: "choose a log file" }] }, { scope: form },
    $("upload-error"));
    return;
  }
  const data = new FormData();
  data.append("file", file, file.name);
  $("upload-submit").disabled = true;
  const { ok, status, body } = await send("/v1/flight-logs", { method: "POST", body: data });
  $("upload-submit").disabled = false;
  if (!ok) {
    showRequestProblem(body, { scope: form }, $("upload-error"));
    return;
  }
  history.replaceState(null, "", `/logs?log=${encodeURIComponent(body.id)}`);
  openLog(body, status === 200 ? "already stored: the earlier upload is shown" : "");
}

function openLog(found, detail = "") {
  poller.stop();
  log = found;
  for (const id of ["job", "result", "plots", "validation"]) $(id).hidden = true;
  $("log").hidden = false;
  $("log-id").textContent = found.id;
  $("log-filename").textContent = found.filename;
  $("log-detail").textContent = detail;
  document.body.removeAttribute("data-log");
  document.body.removeAttribute("data-plotted");
  poller.start(found.id, found.url, showLog, found);
}

// Show the log's state; true while it is still parsing.
function showLog(found) {
  log = found;
  $("log-status").textContent = found.status;
  $("log-status").dataset.status = found.status;
  $("log-progress").hidden = found.status !== "parsing";
  $("log-error").hidden = true;
  $("log-summary").hidden = true;
  if (found.status === "parsing") return true;
  if (found.status === "failed" && found.error) {
    // Errors naming the file go next to the file input, as an upload refused at once does.
    showRequestProblem(found.error, { scope: $("upload") }, $("log-error"));
  }
  if (found.status === "ready") {
    showSummary(found.summary);
    $("validation").hidden = false;
  }
  document.body.dataset.log = found.id;
  return false;
}

// What an operator should know about the log before comparing with it.
function summaryNotes(s) {
  const gap = (g) => `${fixed(g.start_s, 1)}–${fixed(g.end_s, 1)} s`;
  return [
    [!s.has_battery_data, "no battery data: no voltage or current logged, no energy to compare"],
    [s.no_flight_reason, `no flight: ${s.no_flight_reason}`],
    [s.is_sitl, `written by ${s.autopilot === "px4" ? "PX4" : "ArduPilot"}'s simulator (SITL)`],
    [s.truncated, "the log file is truncated"],
    [s.nan_current_samples, `${s.nan_current_samples} current samples are NaN`],
    [s.decode_warnings, `${s.decode_warnings} messages could not be decoded`],
    [s.gaps && s.gaps.length, `gaps in the log: ${(s.gaps || []).map(gap).join(", ")}`],
    [s.logged_energy_wh !== null, `logged EnrgTot: ${fixed(s.logged_energy_wh, 2)} Wh`],
    [s.logged_charge_ah !== null, `logged CurrTot: ${fixed(s.logged_charge_ah, 3)} Ah`],
    [s.vehicle_type, `vehicle type: ${s.vehicle_type}; format: ${s.source_format}`],
    ...(s.notes || []).map((note) => [true, note]),
  ].filter(([when]) => when).map(([, text]) => text);
}

function showSummary(summary) {
  fillFigures($("log-summary"), summary);
  fillRows($("sessions"), summary.sessions.map((s, i) => ({ ...s, i })), (s) => [
    String(s.i), fixed(s.start_s, 1), fixed(s.end_s, 1), fixed(s.flight_start_s, 1),
    fixed(s.flight_end_s, 1), fixed(s.flight_time_s, 1), s.energy_wh !== null
      ? fixed(s.energy_wh, 2) : summary.has_battery_data ? "no flight" : "no battery data",
  ]);
  fillList($("log-notes"), summaryNotes(summary));
  $("log-summary").hidden = false;
}

// --- the validation -----------------------------------------------------------------------

async function validate(event) {
  event.preventDefault();
  const form = $("validation");
  clearErrors(form);
  if (!log) return;
  const body = JSON.parse(JSON.stringify({ // drops the undefined members: server defaults
    vehicle: { id: $("vehicle-id").value },
    mass_kg: value("mass"),
    dt_s: $("fast").checked ? FAST_DT_S : undefined,
  }));
  const { ok, body: v } = await send(log.validations_url, {
    method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body),
  });
  if (!ok) {
    showRequestProblem(v, { scope: form }, $("validation-error"));
    return;
  }
  for (const id of ["result", "plots"]) $(id).hidden = true;
  document.body.removeAttribute("data-plotted");
  $("job").hidden = false;
  $("job-id").textContent = v.id;
  $("job-error").hidden = true;
  $("job-progress").value = 0;
  setStatus("job", v.status);
  const showJob = (job) => {
    const pct = job.progress_pct;
    $("job-progress").value = pct === null ? 0 : pct;
    const running = job.status === "running" && pct !== null;
    setStatus("job", job.status, running ? `${pct.toFixed(1)} %` : "");
    if (job.status === "queued" || job.status === "running") return true;
    $("cancel").hidden = true;
    finish(v.url, job);
    return false;
  };
  poller.start(v.id, v.job_url, showJob);
  $("cancel").hidden = false;
  $("cancel").onclick = async () => {
    const { ok: done, body: job } = await send(`${v.job_url}/cancel`, { method: "POST" });
    if (!done) showProblem($("job-error"), job);
  };
}

async function finish(url, job) {
  const { ok, body: v } = await send(url);
  if (!ok) {
    showProblem($("job-error"), v);
    return;
  }
  if (v.status === "failed" && v.error) showProblem($("job-error"), v.error);
  if (v.status !== "succeeded" || !v.comparison) return;
  $("job-progress").value = 100;
  showComparison(v, job.warnings || []);
  const every = Math.max(1, Math.ceil(v.n_samples / MAX_PLOT_POINTS));
  const series = await send(`${v.series_url}?every=${every}`);
  if (!series.ok) {
    showProblem($("job-error"), series.body);
    return;
  }
  plotSeries(series.body);
  document.body.dataset.plotted = v.id;
}

function showComparison(v, warnings) {
  const c = v.comparison;
  fillFigures($("result"), c);
  const m = c.manoeuvres;
  fillList($("result-notes"), [...c.notes, ...(m ? m.warnings : []), ...warnings]);
  fillRows($("channels"), Object.entries(c.channels), ([name, ch]) => [
    name, ch.group, ch.unit, String(ch.n), fixed(ch.rmse, 4), fixed(ch.tic, 4)]);
  const kj = (j) => (j === null ? "–" : (j / 1000).toFixed(3));
  $("pieces").hidden = !m;
  $("classes").hidden = !m;
  if (m) {
    fillRows($("pieces"), m.pieces, (p) => [String(p.route_index), p.name, kj(p.measured_energy_j),
      kj(p.predicted_energy_j), fixed(p.energy_error_pct, 1), fixed(p.measured_duration_s, 1),
      fixed(p.predicted_duration_s, 1)]);
    fillRows($("classes"), m.classes, (k) => [k.name, String(k.measured_count),
      String(k.predicted_count), kj(k.measured_energy_j), kj(k.predicted_energy_j),
      fixed(k.energy_error_pct, 1)]);
  }
  $("series-json").href = v.series_url;
  $("series-csv").href = v.series_csv_url;
  $("result").hidden = false;
}

function plotSeries({ columns, rows }) {
  const col = (name) => {
    const i = columns.indexOf(name);
    return i < 0 ? rows.map(() => null) : rows.map((r) => r[i]);
  };
  const t = col("sim_time_s");
  const time = { xLabel: "time from lift-off (s)" };
  const overlay = (id, channel, yLabel, extra = [], f = (x) => x) => {
    const m = col(`${channel}_measured`).map((y) => (y === null ? null : f(y)));
    const p = col(`${channel}_predicted`).map((y) => (y === null ? null : f(y)));
    linePlot($(id), t, m, { ...time, yLabel, name: "measured",
      more: [{ xs: t, ys: p, name: "predicted" }, ...extra] });
  };
  const openLoop = { xs: t, ys: col("power_w_open_loop"), name: "open_loop" };
  overlay("plot-power", "power_w", "W", [openLoop]);
  overlay("plot-current", "battery_current_a", "A");
  overlay("plot-voltage", "battery_voltage_v", "V");
  overlay("plot-altitude", "z_m", "m", [], (z) => -z);
  linePlot($("plot-track"), col("y_m_measured"), col("x_m_measured"), {
    xLabel: "east (m)", yLabel: "north (m)", equal: true, name: "measured",
    more: [{ xs: col("y_m_predicted"), ys: col("x_m_predicted"), name: "predicted" }],
  });
  $("plots").hidden = false;
}

// --- start --------------------------------------------------------------------------------

async function init() {
  $("upload").addEventListener("submit", upload);
  $("validation").addEventListener("submit", validate);
  $("log-file").addEventListener("change", () => clearErrors($("upload")));
  const masses = {};
  const { ok, body } = await send("/v1/vehicles");
  if (ok) {
    for (const v of body.items) {
      const node = document.createElement("option");
      node.value = v.id;
      node.textContent = `${v.name} (${v.id})`;
      $("vehicle-id").append(node);
      masses[v.id] = v.params.mass_kg;
    }
  } else showProblem($("validation-error"), body);
  const placeholder = () => {
    const kg = masses[$("vehicle-id").value];
    $("mass").placeholder = kg === undefined ? "" : String(kg);
  };
  $("vehicle-id").addEventListener("change", placeholder);
  placeholder();
  const id = new URLSearchParams(location.search).get("log");
  if (id) {
    const found = await send(`/v1/flight-logs/${encodeURIComponent(id)}`);
    if (found.ok) openLog(found.body);
    else showProblem($("upload-error"), found.body);
  }
  document.body.dataset.ready = "true";
}

init();
