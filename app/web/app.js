// The prediction page: build a request from the form, submit it, poll the job, show the
// summary and plot the time series. Errors are RFC 9457 problem+json; those naming a field
// are shown next to it.

import { $, cancelJob, clearErrors, load, option, placeFieldErrors, Poller, queuedNote,
  showJobState, submitJob, value, watchReadiness } from "./common.js";
import { showVerdict, trackMarkers } from "./gonogo.js";
import { linePlot } from "./plot.js";

const POLL_MS = 250;
const MAX_PLOT_POINTS = 2000;

const references = {}; // name -> { description, wind } (GET /v1/reference-missions)
let shownWind = null; // the user's own wind inputs while a reference's wind is shown

// --- the request --------------------------------------------------------------------------

// What the user typed, as a number where it is one; the server says what is wrong otherwise.
function requestFields() {
  const body = {
    vehicle: { id: $("vehicle-id").value },
    initial_soc_pct: value("initial-soc"),
    reserve: { soc_pct: value("reserve") },
    options: {
      dt_s: value("dt"),
      output_rate_hz: value("output-rate"),
      controller_rate_hz: value("controller-rate"),
    },
  };
  if ($("no-return").checked) body.point_of_no_return = true;
  if (!ownWind()) {
    body.wind = {
      speed_m_s: value("wind-speed"),
      from_deg: value("wind-from"),
      turbulence: $("wind-turbulence").checked,
      seed: value("wind-seed"),
    };
  }
  return JSON.parse(JSON.stringify(body)); // drops the undefined members: server defaults
}

function source() {
  return document.querySelector("input[name=mission-source]:checked").value;
}

// A reference flies its own wind unless the box is unticked; a file has none of its own.
function ownWind() {
  return source() === "reference" && $("wind-reference").checked;
}

// What a mission file may lack (MissionFileOptionsIn): a home, the terrain, a cruise speed.
function missionOptions() {
  const options = { terrain_amsl_m: value("terrain-amsl"), cruise_speed_m_s: value("file-cruise") };
  const home = { lat_deg: value("home-lat"), lon_deg: value("home-lon"), alt_m: value("home-alt") };
  if (home.lat_deg !== undefined || home.lon_deg !== undefined) options.home = home;
  return JSON.parse(JSON.stringify(options));
}

// --- inputs the chosen mission kind ignores are disabled -----------------------------------

function fmt(v, digits) {
  return Number.isInteger(v) ? String(v) : v.toFixed(digits);
}

function applyKind() {
  const file = source() === "file";
  $("file-options").disabled = !file;
  $("file-options-hint").hidden = file;
  const ref = references[$("mission-name").value];
  $("wind-reference").disabled = file;
  $("wind-reference-label").textContent = file ? "the reference mission's own wind (a file "
    + "has none: the wind below is flown)" : "the reference mission's own wind";
  const own = ownWind();
  // The inputs show what is flown: the reference's wind while it is, else the user's own
  // values (kept aside meanwhile; calm at first).
  if (own && !shownWind) {
    shownWind = { speed: $("wind-speed").value, from: $("wind-from").value,
      turbulence: $("wind-turbulence").checked };
  } else if (!own && shownWind) {
    $("wind-speed").value = shownWind.speed;
    $("wind-from").value = shownWind.from;
    $("wind-turbulence").checked = shownWind.turbulence;
    shownWind = null;
  }
  for (const id of ["wind-speed", "wind-from", "wind-turbulence"]) $(id).disabled = own;
  if (own && ref && ref.wind) {
    $("wind-speed").value = fmt(ref.wind.speed_m_s, 2);
    $("wind-from").value = fmt(ref.wind.from_deg, 1);
    $("wind-turbulence").checked = ref.wind.turbulence;
  }
  $("wind-seed").disabled = own || !$("wind-turbulence").checked;
  $("wind").dataset.own = String(own);
  $("wind-hint").textContent = own
    ? "Flown in the reference's own wind (shown above; the paper's seeds). Untick to set one."
    : (!$("wind-turbulence").checked ? "The seed is used with turbulence only." : "");
}

async function submit(event) {
  event.preventDefault();
  clearErrors();
  poller.stop();
  const fields = requestFields();
  let job;
  if (source() === "file") {
    const file = $("mission-file").files[0];
    if (!file) {
      placeFieldErrors([{ loc: ["file"], message: "choose a mission file" }], placement);
      return;
    }
    const form = new FormData();
    form.append("file", file, file.name);
    form.append("request", JSON.stringify(fields));
    form.append("mission_options", JSON.stringify(missionOptions()));
    job = await submitJob("/v1/predictions/upload", form, placement);
  } else {
    const body = { ...fields, mission: { type: "reference", name: $("mission-name").value } };
    job = await submitJob("/v1/predictions", body, placement);
  }
  if (job) startJob(job);
}

// --- problems -----------------------------------------------------------------------------

// Field errors: the mission of an uploaded file is the file.
const placement = {
  rename: (parts) => (parts[0] === "mission" && source() === "file" ? ["file", ...parts.slice(1)]
    : parts),
};

// --- the job ------------------------------------------------------------------------------

const poller = new Poller(POLL_MS, () => { $("cancel").hidden = true; });

function startJob(job) {
  $("job").hidden = false;
  $("summary").hidden = true;
  $("plots").hidden = true;
  $("job-id").textContent = job.id;
  $("cancel").hidden = false;
  poller.start(job.id, `/v1/jobs/${job.id}`, showJob, job);
}

// While the job runs: true (poll again); at its end the result.
function showJob(job) {
  const sim = job.simulated_time_s;
  if (showJobState(job, sim !== null ? `, ${sim.toFixed(0)} s of flight simulated` : "")) {
    return true;
  }
  if (job.status === "succeeded") showResult(job);
  return false;
}

async function cancel() {
  if (poller.id === null) return;
  const job = await cancelJob(poller.id, $("job-error"));
  if (job) poller.feed(job);
}

// --- the result ---------------------------------------------------------------------------

function showSummary(summary) {
  for (const dd of document.querySelectorAll("#summary dd[data-key]")) {
    const raw = summary[dd.dataset.key];
    dd.dataset.value = raw === null || raw === undefined ? "" : String(raw);
    if (typeof raw === "number") {
      const scaled = raw * Number(dd.dataset.scale || 1);
      dd.textContent = scaled.toFixed(Number(dd.dataset.digits || 0));
    } else {
      dd.textContent = raw === null || raw === undefined ? "–" : String(raw);
    }
  }
  $("summary-reason").textContent = summary.reason ? `Ended: ${summary.reason}.` : "";
  showVerdict(summary.feasibility);
  $("summary").hidden = false;
}

function cell(row, text) {
  const td = document.createElement("td");
  td.textContent = text;
  row.append(td);
}

// One row per manoeuvre class (absent for jobs stored before manoeuvres existed).
function showManoeuvres(manoeuvres) {
  const body = $("manoeuvres").querySelector("tbody");
  body.replaceChildren();
  $("manoeuvres").hidden = !manoeuvres;
  if (!manoeuvres) return;
  const fixed = (v, d) => (v === null || v === undefined ? "–" : v.toFixed(d));
  for (const c of manoeuvres.classes) {
    const row = document.createElement("tr");
    row.dataset.name = c.name;
    cell(row, c.name);
    cell(row, String(c.count));
    cell(row, fixed(c.total_energy_j / 1000, 3));
    cell(row, fixed(c.share_pct, 1));
    cell(row, fixed(c.mean_energy_j / 1000, 3));
    cell(row, fixed(c.mean_power_w, 1));
    body.append(row);
  }
}

function showWarnings(warnings) {
  $("warnings").replaceChildren(...(warnings || []).map((w) => {
    const li = document.createElement("li");
    li.textContent = w;
    return li;
  }));
}

async function showResult(job) {
  const { result } = job;
  showSummary(result.summary);
  showManoeuvres(result.manoeuvres);
  showWarnings(job.warnings);
  $("series-json").href = result.series_url;
  $("series-csv").href = result.series_csv_url;
  const every = Math.max(1, Math.ceil(result.n_samples / MAX_PLOT_POINTS));
  const response = await fetch(`${result.series_url}?every=${every}`);
  const series = await response.json();
  if (!response.ok) {
    showProblem($("job-error"), series);
    return;
  }
  plotSeries(series, trackMarkers(result.feasibility || result.summary.feasibility));
}

function plotSeries({ columns, rows }, markers) {
  const col = (name) => {
    const i = columns.indexOf(name);
    return rows.map((r) => r[i]);
  };
  const t = col("time_s");
  const voltage = col("battery_voltage_v");
  const current_ = col("battery_current_a");
  const power = voltage.map((u, i) => (u === null || current_[i] === null ? null : u * current_[i]));
  const altitude = col("z_m").map((z) => (z === null ? null : -z));
  linePlot($("plot-power"), t, power, { xLabel: "time (s)", yLabel: "W" });
  linePlot($("plot-soc"), t, col("soc_pct"), { xLabel: "time (s)", yLabel: "%" });
  linePlot($("plot-voltage"), t, voltage, { xLabel: "time (s)", yLabel: "V" });
  linePlot($("plot-altitude"), t, altitude, { xLabel: "time (s)", yLabel: "m" });
  linePlot($("plot-track"), col("y_m"), col("x_m"),
    { xLabel: "east (m)", yLabel: "north (m)", equal: true, markers });
  $("track-legend").textContent = markers.length
    ? ` · marked: ${markers.map((m) => m.label).join(", ")}` : "";
  $("plots").hidden = false;
  document.body.dataset.plotted = $("job-id").textContent;
}

// --- start --------------------------------------------------------------------------------

async function init() {
  $("prediction").addEventListener("submit", submit);
  $("cancel").addEventListener("click", cancel);
  $("mission-file").addEventListener("change", () => {
    document.querySelector("input[name=mission-source][value=file]").checked = true;
    applyKind();
  });
  $("mission-name").addEventListener("change", () => {
    document.querySelector("input[name=mission-source][value=reference]").checked = true;
    describe();
  });
  for (const node of document.querySelectorAll("input[name=mission-source]")) {
    node.addEventListener("change", applyKind);
  }
  $("wind-reference").addEventListener("change", applyKind);
  $("wind-turbulence").addEventListener("change", applyKind);
  const describe = () => {
    const ref = references[$("mission-name").value];
    $("mission-description").textContent = ref ? ref.description : "";
    applyKind();
  };
  const readyKnown = watchReadiness($("ready-banner"), () => {  // a queued job's note follows the banner
    if (poller.last && poller.last.status === "queued") {
      $("job-detail").textContent = queuedNote("queued");
    }
  });
  await Promise.all([
    readyKnown, // the first answer of /ready, before a job can be submitted
    load("/v1/reference-missions", (missions) => {
      for (const m of missions) {
        option($("mission-name"), m.name, `${m.name} (${m.waypoints} waypoints)`);
        references[m.name] = { description: m.description, wind: m.wind };
      }
      describe();
    }),
    load("/v1/vehicles", (vehicles) => {
      for (const v of vehicles.items) option($("vehicle-id"), v.id, `${v.name} (${v.id})`);
    }),
  ]);
  document.body.dataset.ready = "true";
}

init();
