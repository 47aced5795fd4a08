// The Monte-Carlo page: a scenario preset or a reference mission with its own disturbances,
// flown many times; progress with a cancel, then statistics, reserve shares, the energy
// histogram with its KDE, the SOC and voltage bands, the per-run table and a replay of run k.
// Errors are RFC 9457 problem+json; those naming a field are shown next to it.

import { $, cancelJob, clearErrors, load, option, placeFieldErrors, Poller, queuedNote,
  showProblem, submitJob, value, watchReadiness } from "./common.js";
import { bandPlot, histogramPlot } from "./plot.js";

const POLL_MS = 400;
const FAST_DT_S = 0.01;
// The disturbances with their own inputs (ids d-<name>-mean, d-<name>-std).
const FIXED = ["mass_kg", "wind_speed_m_s", "wind_from_deg", "battery_capacity_ah"];
// Rows of the statistics table: API key, label, scale, decimals.
const FIGURES = [
  ["energy_j", "Energy (kJ)", 0.001, 3],
  ["flight_time_s", "Flight time (s)", 1, 1],
  ["final_soc_pct", "Final SOC (%)", 1, 2],
  ["min_voltage_v", "Min voltage (V)", 1, 3],
];
const COLUMNS = ["n", "mean", "std", "min", "max", "p5", "p50", "p95"];

const scenarios = {}; // name -> ScenarioPublic
const poller = new Poller(POLL_MS, () => { $("cancel").hidden = true; }); // the Monte-Carlo job
const replayPoller = new Poller(POLL_MS); // the replay of run k

// --- the request --------------------------------------------------------------------------

// What the user typed, as a number where it is one; the server says what is wrong otherwise.
function source() {
  return document.querySelector("input[name=mc-source]:checked").value;
}

function otherName() {
  return $("d-other-name").value.trim();
}

function disturbances() {
  const out = {};
  const put = (name, prefix) => {
    const mean = value(`${prefix}-mean`);
    const std = value(`${prefix}-std`);
    if (mean !== undefined || std !== undefined) out[name] = { mean, std };
  };
  for (const name of FIXED) put(name, `d-${name}`);
  if (otherName()) put(otherName(), "d-other");
  return out;
}

function requestBody() {
  const mc = { runs: value("runs"), seed: value("seed"), reserve_soc_pct: value("reserve"),
    histogram_bins: value("bins") };
  let body;
  if (source() === "scenario") {
    const name = $("scenario").value;
    const preset = scenarios[name];
    body = preset ? structuredClone(preset.request) : { mission: { type: "reference" } };
    body.monte_carlo = { ...body.monte_carlo, ...mc, scenario: name };
  } else {
    body = { mission: { type: "reference", name: $("mission-name").value },
      monte_carlo: { ...mc, disturbances: disturbances() } };
  }
  if ($("fast").checked) body.options = { ...body.options, dt_s: FAST_DT_S };
  return JSON.parse(JSON.stringify(body)); // drops the undefined members: server defaults
}

async function submit(event) {
  event.preventDefault();
  clearErrors();
  poller.stop();
  const job = await submitJob("/v1/predictions", requestBody(), placement);
  if (job) startJob(job);
}

// --- problems -----------------------------------------------------------------------------

// Field errors: the disturbance typed in "other parameter" is shown there.
const placement = {
  rename: (parts) => (parts[0] === "monte_carlo" && parts[1] === "disturbances"
    && parts.length > 2 && parts[2] === otherName() && !FIXED.includes(parts[2])
    ? [...parts.slice(0, 2), "other", ...parts.slice(3)] : parts),
};

// --- the job ------------------------------------------------------------------------------

function startJob(job) {
  $("job").hidden = false;
  $("results").hidden = true;
  $("replay-result").hidden = true;
  delete document.body.dataset.done;
  $("job-id").textContent = job.id;
  $("job-status").textContent = job.status;
  $("job-status").dataset.status = job.status;
  $("job-runs").textContent = "";
  $("job-progress").value = 0;
  $("cancel").hidden = false;
  poller.start(job.id, `/v1/jobs/${job.id}/monte-carlo`, (mc) => showProgress(job.id, mc));
}

// While the job runs: true (poll again); at its end the last results and the failure if any.
function showProgress(id, mc) {
  $("job-status").textContent = mc.status;
  $("job-status").dataset.status = mc.status;
  $("job-runs").textContent = mc.status === "queued" && queuedNote("queued")
    ? queuedNote("queued") : `${mc.runs_done} / ${mc.runs} runs`;
  $("job-runs").dataset.done = String(mc.runs_done);
  $("job-progress").value = mc.progress_pct;
  if (mc.runs_flown > 0) showResults(mc);
  if (mc.status === "queued" || mc.status === "running") return true;
  if (mc.status === "failed") showJobError(id);
  document.body.dataset.done = id;
  return false;
}

async function showJobError(id) {
  const response = await fetch(`/v1/jobs/${id}`);
  const job = await response.json().catch(() => ({}));
  showProblem($("job-error"), (response.ok ? job.error : job) || { title: "Failed" });
}

async function cancel() {
  if (poller.id === null) return;
  const job = await cancelJob(poller.id, $("job-error"));
  if (job) poller.refresh(); // the answer is the job; the page shows its Monte-Carlo view
}

// --- the results --------------------------------------------------------------------------

function fixed(raw, scale, digits) {
  return raw === null || raw === undefined ? "–" : (raw * scale).toFixed(digits);
}

function cell(row, text, raw) {
  const td = document.createElement("td");
  td.textContent = text;
  if (raw !== undefined) td.dataset.value = raw === null ? "" : String(raw);
  row.append(td);
}

function showStatistics(statistics) {
  const body = $("statistics").querySelector("tbody");
  body.replaceChildren(...FIGURES.map(([key, name, scale, digits]) => {
    const row = document.createElement("tr");
    row.dataset.key = key;
    const th = document.createElement("th");
    th.textContent = name;
    row.append(th);
    const s = statistics[key] || {};
    for (const c of COLUMNS) {
      if (c === "n") cell(row, String(s.n ?? "–"), s.n ?? null);
      else cell(row, fixed(s[c], scale, digits), s[c] ?? null);
    }
    return row;
  }));
}

function showShare(id, share) {
  $(id).dataset.value = share === null ? "" : String(share);
  $(id).textContent = fixed(share, 100, 1);
}

function showResults(mc) {
  showStatistics(mc.statistics);
  showShare("share-below-reserve", mc.share_below_reserve);
  showShare("share-depleted", mc.share_depleted);
  $("reserve-shown").textContent = `${mc.reserve_soc_pct} % SOC`;
  $("runs-flown").textContent = String(mc.runs_flown);
  $("outcomes").textContent = `Outcomes: ${Object.entries(mc.outcomes)
    .map(([k, n]) => `${k} ${n}`).join(" · ")}`;
  $("partial").hidden = mc.complete;
  $("runs-csv").href = mc.runs_csv_url;
  $("runs-json").href = mc.runs_url;
  $("job-json").href = `/v1/jobs/${mc.job_id}`;
  plotHistogram(mc.energy_histogram, mc.energy_kde);
  const band = (svg, b, yLabel) => bandPlot($(svg), b.time_s, b.p5, b.p50, b.p95,
    { xLabel: "time (s)", yLabel });
  band("plot-soc-band", mc.soc_band, "%");
  band("plot-voltage-band", mc.voltage_band, "V");
  $("results").hidden = false;
}

// Counts per bin, and the KDE (1/J) as the count a bin of the same width would hold.
function plotHistogram({ edges, counts }, kde) {
  const n = counts.reduce((a, b) => a + b, 0);
  const width = edges.length > 1 ? edges[1] - edges[0] : 0;
  const curve = kde && width > 0
    ? { x: kde.x.map((x) => x / 1000), y: kde.density.map((d) => d * n * width) } : null;
  histogramPlot($("plot-histogram"), edges.map((e) => e / 1000), counts,
    { curve, xLabel: "energy (kJ)", yLabel: "runs" });
}

// --- replay of run k ----------------------------------------------------------------------

async function replay(event) {
  event.preventDefault();
  const jobId = $("job-id").textContent;
  clearErrors($("replay-form"));
  replayPoller.stop();
  const run = $("replay-run").value.trim();
  const response = await fetch(
    `/v1/jobs/${jobId}/monte-carlo/runs/${encodeURIComponent(run)}/replay`, { method: "POST" });
  const job = await response.json().catch(() => ({}));
  if (!response.ok) {
    // A bad k is a 422 at path.run; a run not flown a 409: both belong to the k field.
    const errors = job.errors ? job.errors.map((e) => ({ ...e, loc: ["replay"] }))
      : [{ loc: ["replay"], message: job.detail || job.title || response.statusText }];
    placeFieldErrors(errors, placement);
    return;
  }
  $("replay-k").textContent = run;
  $("replay-job").textContent = job.id;
  $("replay-job").href = `/v1/jobs/${job.id}`;
  $("replay-energy").textContent = "…";
  $("replay-mc-energy").textContent = "…";
  $("replay-result").hidden = false;
  delete $("replay-result").dataset.done;
  showRunEnergy(jobId, Number(run));
  replayPoller.start(job.id, `/v1/jobs/${job.id}`, showReplay, job);
}

async function showRunEnergy(jobId, run) {
  const response = await fetch(`/v1/jobs/${jobId}/monte-carlo/runs`);
  const table = await response.json().catch(() => null);
  if (!response.ok || !table) return;
  const row = table.rows.find((r) => r[table.columns.indexOf("run")] === run);
  const energy = row ? row[table.columns.indexOf("energy_j")] : null;
  $("replay-mc-energy").dataset.value = energy === null ? "" : String(energy);
  $("replay-mc-energy").textContent = fixed(energy, 0.001, 3);
}

// While the replay runs: true (poll again); at its end its energy and series links.
function showReplay(job) {
  $("replay-status").textContent = job.status;
  $("replay-status").dataset.status = job.status;
  if (job.status === "queued" || job.status === "running") return true;
  if (job.status === "succeeded") {
    const energy = job.result.summary.energy_j;
    $("replay-energy").dataset.value = String(energy);
    $("replay-energy").textContent = fixed(energy, 0.001, 3);
    $("replay-series-csv").href = job.result.series_csv_url;
    $("replay-series-json").href = job.result.series_url;
  } else {
    $("replay-energy").textContent = "–";
  }
  $("replay-result").dataset.done = job.id;
  return false;
}

// --- start --------------------------------------------------------------------------------

function describe() {
  const s = scenarios[$("scenario").value];
  $("scenario-description").textContent = s
    ? `${s.description}; disturbed: ${Object.keys(s.disturbances).join(", ")}.` : "";
}

function choose(value) {
  document.querySelector(`input[name=mc-source][value=${value}]`).checked = true;
}

async function init() {
  $("montecarlo").addEventListener("submit", submit);
  $("cancel").addEventListener("click", cancel);
  $("replay-form").addEventListener("submit", replay);
  $("scenario").addEventListener("change", () => {
    choose("scenario");
    describe();
  });
  $("mission-name").addEventListener("change", () => choose("disturbances"));
  watchReadiness($("ready-banner"));
  $("disturbances").addEventListener("input", () => choose("disturbances"));
  await Promise.all([
    load("/v1/monte-carlo/scenarios", (list) => {
      for (const s of list) {
        scenarios[s.name] = s;
        option($("scenario"), s.name, `${s.name} (${s.runs} runs)`);
      }
      describe();
    }),
    load("/v1/reference-missions", (missions) => {
      for (const m of missions) option($("mission-name"), m.name, `${m.name} (${m.waypoints} waypoints)`);
    }),
    // The names a disturbance may have: the API's own schema, so the list cannot drift.
    load("/openapi.json", (doc) => {
      const names = Object.keys(doc.components.schemas.DisturbancesIn.properties);
      for (const name of names.filter((n) => !FIXED.includes(n))) {
        const node = document.createElement("option");
        node.value = name;
        $("disturbance-names").append(node);
      }
    }),
  ]);
  document.body.dataset.ready = "true";
}

init();
