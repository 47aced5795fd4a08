// The flight-log page's calibration form: pick stored logs and a base profile, start a
// calibration job (POST /v1/vehicles/{id}/calibrations), follow it, show the fitted values,
// the logs used or refused and the cross-validation. Problems naming a field show beside it.

import { $, option, Poller, showProblem, value } from "./common.js";

const POLL_MS = 500;
const fmt = (v, d) => (v === null || v === undefined ? "–" : Number(v).toPrecision(d));
const fixed = (v, d) => (v === null || v === undefined ? "–" : v.toFixed(d));

function row(tbody, cells) {
  const tr = document.createElement("tr");
  for (const c of cells) {
    const td = document.createElement("td");
    if (c instanceof Node) td.append(c);
    else td.textContent = c;
    tr.append(td);
  }
  tbody.append(tr);
}

function clear() {
  const form = $("calibration");
  for (const node of form.querySelectorAll(".field-error")) node.textContent = "";
  $("calibration-error").hidden = true;
}

function showFieldErrors(problem) {
  const rest = [];
  for (const err of problem.errors || []) {
    const loc = (err.loc || []).map(String);
    const key = loc[0] === "body" ? loc[1] : loc[0];
    const target = $("calibration").querySelector(`[data-error-for="${CSS.escape(key || "")}"]`);
    if (target) target.textContent = err.message;
    else rest.push(err);
  }
  const detail = rest.length ? rest.map((e) => `${e.field}: ${e.message}`).join("; ")
    : (problem.errors ? "See the fields marked above." : problem.detail);
  showProblem($("calibration-error"), { ...problem, detail });
}

async function loadLogs() {
  const tbody = $("cal-logs").querySelector("tbody");
  const response = await fetch("/v1/flight-logs?limit=200");
  if (!response.ok) return;
  const page = await response.json();
  tbody.replaceChildren();
  for (const log of page.items) {
    const box = document.createElement("input");
    box.type = "checkbox";
    box.value = log.id;
    box.className = "cal-log";
    box.setAttribute("aria-label", `use ${log.filename}`);
    const s = log.summary || {};
    row(tbody, [box, log.filename, fixed(s.flight_time_s, 1), fixed(s.measured_energy_wh, 2)]);
  }
  document.body.dataset.calLogs = String(page.items.length);
}

async function loadVehicles() {
  const response = await fetch("/v1/vehicles");
  if (!response.ok) return;
  const select = $("cal-base");
  select.replaceChildren();
  for (const v of (await response.json()).items) option(select, v.id, v.name);
}

function show(cal) {
  $("cal-result").hidden = false;
  $("cal-id").textContent = cal.id;
  $("cal-status").textContent = cal.status;
  $("cal-vehicle").textContent = cal.vehicle_id
    ? `stored as profile ${cal.vehicle_id}; the base profile ${cal.base_vehicle_id} is kept` : "";
  if (cal.error) showProblem($("calibration-error"), cal.error);
  const report = cal.report;
  if (!report) return;
  const fitted = $("cal-fitted").querySelector("tbody");
  fitted.replaceChildren();
  for (const [name, f] of Object.entries(report.fitted)) {
    row(fitted, [name, fmt(f.value, 5), fmt(f.std_error, 3), f.from]);
  }
  const flights = $("cal-flights").querySelector("tbody");
  flights.replaceChildren();
  for (const f of report.flights) row(flights, [f.log, f.used ? "yes" : "no", f.reason || ""]);
  const cv = $("cal-cv").querySelector("tbody");
  cv.replaceChildren();
  for (const c of report.cross_validation) {
    row(cv, [c.log, fixed(c.energy_error_pct, 2), fixed(c.open_loop_energy_error_pct, 2),
      fixed(c.flight_time_error_pct, 2), fixed(c.voltage_rmse_v, 3)]);
  }
  $("cal-cv").hidden = report.cross_validation.length === 0;
  const notes = $("cal-notes");
  notes.replaceChildren();
  for (const n of report.notes) {
    const li = document.createElement("li");
    li.textContent = n;
    notes.append(li);
  }
}

const poller = new Poller(POLL_MS);

// Follow the calibration at `url` until it ends.
function follow(url) {
  poller.start(url, url, (cal) => {
    show(cal);
    if (cal.status === "queued" || cal.status === "running") return true;
    $("calibrate").disabled = false;
    document.body.dataset.calibrated = cal.status;
    if (cal.vehicle_id) loadVehicles();
    return false;
  });
}

async function submit(event) {
  event.preventDefault();
  clear();
  const ids = [...document.querySelectorAll(".cal-log:checked")].map((b) => b.value);
  const body = { flight_log_ids: ids, mass_kg: value("cal-mass") ?? null };
  const capacity = value("cal-capacity");
  if (capacity !== undefined) body.capacity_ah = capacity;
  const name = $("cal-name").value.trim();
  if (name) body.name = name;
  const base = $("cal-base").value;
  $("calibrate").disabled = true;
  let response;
  try {
    response = await fetch(`/v1/vehicles/${encodeURIComponent(base)}/calibrations`, {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify(body) });
  } catch (err) {
    $("calibrate").disabled = false;
    showProblem($("calibration-error"), { title: "No answer from the server", detail: String(err) });
    return;
  }
  const answer = await response.json().catch(() => ({ title: response.statusText }));
  if (!response.ok) {
    $("calibrate").disabled = false;
    showFieldErrors(answer);
    return;
  }
  follow(answer.url);
}

function init() {
  $("calibration").addEventListener("submit", submit);
  $("cal-refresh").addEventListener("click", loadLogs);
  loadLogs();
  loadVehicles();
}

init();
