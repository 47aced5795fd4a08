// The what-if sweep page (issue 11): submit POST /v1/sweeps, poll the job, then plot energy
// and landing SOC against the swept value (with the reserve line) and list the rows.

import { $, cancelJob, clearErrors, load, option, Poller, queuedNote, showJobState, showProblem,
  submitJob, value, watchReadiness } from "./common.js";
import { linePlot } from "./plot.js";

const POLL_MS = 250;
const references = {}; // name -> { wind }
let shownWind = null; // the user's own wind inputs while the reference's wind is shown

// --- the request --------------------------------------------------------------------------

function request() {
  const body = {
    mission: { type: "reference", name: $("mission-name").value },
    vehicle: { id: $("vehicle-id").value },
    initial_soc_pct: value("initial-soc"),
    reserve: { soc_pct: value("reserve") },
    options: { dt_s: $("fast").checked ? 0.01 : 0.001 },
    param: { name: $("param-name").value, start: value("param-start"), stop: value("param-stop"),
      step: value("param-step"), worst_direction: $("worst-direction").checked },
  };
  if (!$("wind-reference").checked) {
    body.wind = { speed_m_s: value("wind-speed"), from_deg: value("wind-from"),
      turbulence: $("wind-turbulence").checked };
  }
  return JSON.parse(JSON.stringify(body)); // drops the undefined members: server defaults
}

// Inputs the sweep ignores are disabled: the wind inputs while the reference's own wind is
// flown (they show it), the worst direction except for a wind-speed sweep.
function applyInputs() {
  const own = $("wind-reference").checked;
  const ref = references[$("mission-name").value];
  if (!own && shownWind) { // back to the user's own values (calm at first)
    $("wind-speed").value = shownWind.speed;
    $("wind-from").value = shownWind.from;
    $("wind-turbulence").checked = shownWind.turbulence;
    shownWind = null;
  } else if (own && !shownWind) {
    shownWind = { speed: $("wind-speed").value, from: $("wind-from").value,
      turbulence: $("wind-turbulence").checked };
  }
  for (const id of ["wind-speed", "wind-from", "wind-turbulence"]) $(id).disabled = own;
  if (own && ref && ref.wind) {
    $("wind-speed").value = String(ref.wind.speed_m_s);
    $("wind-from").value = String(ref.wind.from_deg);
    $("wind-turbulence").checked = ref.wind.turbulence;
  }
  const windSpeed = $("param-name").value === "wind_speed_m_s";
  $("worst-direction").disabled = !windSpeed;
  if (!windSpeed) $("worst-direction").checked = false;
  $("param-hint").textContent = windSpeed
    ? "Worst direction: each speed flown from 12 directions, the worst kept (12 flights a value)."
    : "From start to stop included, by step (negative to sweep downwards).";
}

// --- problems -----------------------------------------------------------------------------

async function submit(event) {
  event.preventDefault();
  clearErrors();
  poller.stop();
  const job = await submitJob("/v1/sweeps", request());
  if (!job) return;
  $("job").hidden = false;
  $("results").hidden = true;
  $("job-id").textContent = job.id;
  $("cancel").hidden = false;
  poller.start(job.id, `/v1/jobs/${job.id}`, (j) => showJob(job.id, j), job);
}

// --- the job ------------------------------------------------------------------------------

const poller = new Poller(POLL_MS, () => { $("cancel").hidden = true; });

// While the job runs: true (poll again); at its end the sweep.
function showJob(id, job) {
  if (showJobState(job)) return true;
  if (job.status === "succeeded") showSweep(id);
  return false;
}

async function cancel() {
  if (poller.id === null) return;
  const job = await cancelJob(poller.id, $("job-error"));
  if (job) poller.feed(job);
}

// --- the result ---------------------------------------------------------------------------

const fixed = (v, d) => (v === null || v === undefined ? "–" : v.toFixed(d));

async function showSweep(id) {
  const response = await fetch(`/v1/jobs/${id}/sweep`);
  const sweep = await response.json();
  if (!response.ok) {
    showProblem($("job-error"), sweep);
    return;
  }
  const unit = sweep.unit ? ` (${sweep.unit})` : "";
  $("sweep-parameter").textContent = `${sweep.parameter}${unit}`;
  $("least-energy").textContent = sweep.least_energy_value === null ? "–"
    : `${sweep.least_energy_value}${unit}`;
  $("highest-go").textContent = sweep.highest_go_value === null ? "–"
    : `${sweep.highest_go_value}${unit}`;
  $("go-count").textContent = `${sweep.rows.filter((r) => r.verdict === "go").length} of ` +
    `${sweep.rows.length}`;
  const xs = sweep.rows.map((r) => r.value);
  const label = `${sweep.parameter}${unit}`;
  const points = (ys, name) => sweep.rows.map((r, i) => ({ x: xs[i], y: ys[i],
    name: `point ${name} ${r.verdict}` }));
  const energy = sweep.rows.map((r) => r.energy_wh);
  const soc = sweep.rows.map((r) => r.landing_soc_pct);
  linePlot($("plot-energy"), xs, energy, { xLabel: label, yLabel: "Wh", name: "energy",
    markers: points(energy, "energy") });
  const more = [];
  if (sweep.reserve_soc_pct !== null) {
    more.push({ xs: [Math.min(...xs), Math.max(...xs)],
      ys: [sweep.reserve_soc_pct, sweep.reserve_soc_pct], name: "reserve" });
  }
  linePlot($("plot-landing-soc"), xs, soc, { xLabel: label, yLabel: "%", name: "soc", more,
    markers: points(soc, "soc") });
  const body = $("rows").querySelector("tbody");
  body.replaceChildren(...sweep.rows.map((r) => {
    const row = document.createElement("tr");
    row.dataset.verdict = r.verdict;
    for (const text of [String(r.value), r.outcome, r.verdict, fixed(r.energy_wh, 2),
      fixed(r.flight_time_s, 1), fixed(r.landing_soc_pct, 1), fixed(r.margin_wh, 1),
      fixed(r.margin_hover_min, 1), r.limited_by || "–", fixed(r.wind_from_deg, 0)]) {
      const td = document.createElement("td");
      td.textContent = text;
      row.append(td);
    }
    return row;
  }));
  $("results").hidden = false;
  document.body.dataset.plotted = id;
}

// --- start --------------------------------------------------------------------------------

async function init() {
  $("sweep").addEventListener("submit", submit);
  $("cancel").addEventListener("click", cancel);
  for (const id of ["mission-name", "wind-reference", "param-name"]) {
    $(id).addEventListener("change", applyInputs);
  }
  const readyKnown = watchReadiness($("ready-banner"), () => {
    if (poller.last && poller.last.status === "queued") {
      $("job-detail").textContent = queuedNote("queued");
    }
  });
  await Promise.all([
    readyKnown, // the first answer of /ready, before a job can be submitted
    load("/v1/reference-missions", (missions) => {
      for (const m of missions) {
        option($("mission-name"), m.name, `${m.name} (${m.waypoints} waypoints)`);
        references[m.name] = { wind: m.wind };
      }
    }),
    load("/v1/vehicles", (vehicles) => {
      for (const v of vehicles.items) option($("vehicle-id"), v.id, `${v.name} (${v.id})`);
    }),
  ]);
  const short = [...$("mission-name").options].find((o) => o.value === "short-triangle");
  if (short) $("mission-name").value = short.value; // the quick one first
  applyInputs();
  document.body.dataset.ready = "true";
}

init();
