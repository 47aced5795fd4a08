// Helpers every page of the web UI uses: reading inputs, showing a problem+json answer,
// loading a list into a <select>. Plain ES module, no dependencies.

export const $ = (id) => document.getElementById(id);

/** An input's value: a number when it parses as one, else the text (the server says what is
 * wrong with it), undefined when empty. */
export function value(id) {
  const text = $(id).value.trim();
  if (text === "") return undefined;
  const n = Number(text);
  return Number.isFinite(n) ? n : text;
}

/** Ask the service to cancel job `id`: the job as it is now, or null after showing the
 * problem in `errorBox`. */
export async function cancelJob(id, errorBox) {
  const response = await fetch(`/v1/jobs/${id}/cancel`, { method: "POST" });
  const body = await response.json().catch(() => ({}));
  if (response.ok) return body;
  showProblem(errorBox, body);
  return null;
}

/** Fill `box` with a problem's title, status and detail, and show it. */
export function showProblem(box, problem) {
  box.replaceChildren();
  const title = document.createElement("strong");
  title.textContent = problem.title || "Error";
  box.append(title);
  if (problem.status) box.append(` (${problem.status})`);
  if (problem.detail) {
    const detail = document.createElement("p");
    detail.textContent = problem.detail;
    box.append(detail);
  }
  box.hidden = false;
}

/** GET `url` and hand its JSON to `fill`; a network error shows in `errorBox` (the page's
 * #form-error by default). */
export async function load(url, fill, errorBox = $("form-error")) {
  try {
    const response = await fetch(url);
    if (response.ok) fill(await response.json());
  } catch (err) {
    showProblem(errorBox, { title: `Could not load ${url}`, detail: String(err) });
  }
}

/** Append an <option> to a <select>. */
export function option(select, value, text) {
  const node = document.createElement("option");
  node.value = value;
  node.textContent = text;
  select.append(node);
}

// --- field errors: a problem's `errors` next to the inputs they name ------------------------
// An element with data-error-for="KEY" shows the errors whose location (after the request
// member) begins with KEY, the longest such KEY; inputs with data-field="KEY" are marked
// aria-invalid. Every page of the UI places its errors so.

/** Empty the field errors, unmark the inputs and hide the problem boxes inside `scope`. */
export function clearErrors(scope = document) {
  for (const node of scope.querySelectorAll(".field-error")) node.textContent = "";
  for (const node of scope.querySelectorAll("[data-field]")) node.removeAttribute("aria-invalid");
  for (const node of scope.querySelectorAll(".problem")) {
    node.hidden = true;
    node.replaceChildren();
  }
}

// ["waypoints_ned_m", "0", "2"] -> "waypoints_ned_m[0][2]"
function subPath(parts) {
  return parts.map((p, i) => (/^\d+$/.test(p) ? `[${p}]` : (i ? `.${p}` : p))).join("");
}

/** The element of `scope` that shows errors at location `loc`: { key, target, rest } or null.
 * `rename(parts)` may rewrite the location first (e.g. to the input a value was typed in). */
function fieldFor(loc, scope, rename) {
  const parts = rename(loc.map(String).filter((p, i) => i || (p !== "body" && p !== "request")));
  for (let n = parts.length; n > 0; n -= 1) {
    const key = parts.slice(0, n).join(".");
    const target = scope.querySelector(`[data-error-for="${CSS.escape(key)}"]`);
    if (target) return { key, target, rest: parts.slice(n) };
  }
  return null;
}

// The inputs of a field: the one the rest of the location names (mass_kg.std), else the
// field's own, else all of its parts (mass_kg.mean, mass_kg.std).
function markInvalid(scope, key, rest) {
  const exact = scope.querySelector(`[data-field="${CSS.escape([key, ...rest].join("."))}"]`)
    || scope.querySelector(`[data-field="${CSS.escape(key)}"]`);
  const inputs = exact ? [exact] : scope.querySelectorAll(`[data-field^="${CSS.escape(key)}."]`);
  for (const input of inputs) input.setAttribute("aria-invalid", "true");
}

/** Put each of a problem's `errors` next to its field inside `scope`; returns the errors no
 * field takes. */
export function placeFieldErrors(errors, { scope = document, rename = (parts) => parts } = {}) {
  const rest = [];
  for (const err of errors) {
    const found = fieldFor(err.loc || [], scope, rename);
    if (!found) {
      rest.push(err);
      continue;
    }
    const { key, target, rest: below } = found;
    const message = below.length ? `${subPath(below)}: ${err.message}` : err.message;
    target.textContent = target.textContent ? `${target.textContent}; ${message}` : message;
    markInvalid(scope, key, below);
  }
  return rest;
}

/** Show a problem+json answer to a form: its field errors next to their fields
 * (:func:`placeFieldErrors` with `placement`), the rest in `box`. */
export function showRequestProblem(problem, placement = {}, box = $("form-error")) {
  const rest = problem.errors ? placeFieldErrors(problem.errors, placement) : [];
  if (!problem.errors || rest.length) {
    const detail = rest.length ? rest.map((e) => `${e.field}: ${e.message}`).join("; ")
      : problem.detail;
    showProblem(box, { ...problem, detail });
  } else {
    showProblem(box, { title: problem.title, status: problem.status,
      detail: "See the marked fields." });
  }
}

// API keys (MISSION_ENERGY_AUTH=required, docs/security.md): every request of the pages to
// the API carries the key this browser keeps (localStorage); on a 401 the page asks for a key
// once, keeps it and sends the request again. Without auth nothing is asked or sent.
const KEY_STORE = "mission-energy-api-key";
const plainFetch = window.fetch.bind(window);

function withKey(input, init, key) {
  if (!key) return plainFetch(input, init);
  const headers = new Headers((init && init.headers) || {});
  headers.set("Authorization", `Bearer ${key}`);
  return plainFetch(input, { ...init, headers });
}

let asking = null; // the one prompt in flight: requests that fail together ask once

function askForKey() {
  asking ??= Promise.resolve().then(() => {
    const key = (window.prompt("This server needs an API key (mission-energy keys create):")
      || "").trim();
    if (key) localStorage.setItem(KEY_STORE, key);
    asking = null;
    return key;
  });
  return asking;
}

window.fetch = async (input, init = {}) => {
  const url = typeof input === "string" ? input : input.url;
  if (!new URL(url, location.href).pathname.startsWith("/v1/")) return plainFetch(input, init);
  const sentKey = localStorage.getItem(KEY_STORE);
  const response = await withKey(input, init, sentKey);
  if (response.status !== 401) return response;
  const stored = localStorage.getItem(KEY_STORE);  // another request may have asked already
  const key = stored && stored !== sentKey ? stored : await askForKey();
  return key ? withKey(input, init, key) : response;
};

// --- readiness (issue 14): /ready is 503 while the workers start (a first start compiles the
// kernels: 24-33 s on 2 cores, docs/benchmarks.md); the page says so and polls until the
// server is ready. ---------------------------------------------------------------------------
export const readiness = { ready: false, detail: "" };
const READY_POLL_MS = 1000;
const WARMING = "Workers warming up: queued jobs start when they are ready";

/** Poll /ready into `readiness` and the banner `node` (hidden once ready); `onChange` is
 * called on every change. The 503 body's `detail` is shown when it has one. */
export async function watchReadiness(node, onChange = () => {}) {
  let detail = "";
  let ready = false;
  try {
    const response = await plainFetch("/ready", { cache: "no-store" });
    ready = response.ok;
    if (!ready) {
      const body = await response.json().catch(() => ({}));
      detail = typeof body.detail === "string" ? body.detail : "";
    }
  } catch (err) {
    detail = `no answer from the server (${err})`;
  }
  const changed = ready !== readiness.ready || detail !== readiness.detail;
  readiness.ready = ready;
  readiness.detail = detail;
  if (node) {
    node.hidden = ready;
    node.dataset.ready = String(ready);
    node.textContent = ready ? "" : `${WARMING}${detail ? ` (${detail})` : " (on a first start "
      + "the kernels compile, under a minute)"}.`;
  }
  if (changed) onChange(readiness);
  if (!ready) setTimeout(() => watchReadiness(node, onChange), READY_POLL_MS);
}

/** What to show beside a job's status: why a queued job waits, when the workers warm up. */
export function queuedNote(status) {
  if (status !== "queued" || readiness.ready) return "";
  return `workers warming up${readiness.detail ? `: ${readiness.detail}` : ""}`;
}

/** POST `body` (an object, sent as JSON, or a FormData) to `url`: the answer's JSON when the
 * server accepts it, else null after showing why: no answer in #form-error, a problem with
 * its field errors next to the fields (`placement`, as for showRequestProblem). */
export async function submitJob(url, body, placement = {}) {
  const init = body instanceof FormData ? { method: "POST", body }
    : { method: "POST", headers: { "content-type": "application/json" },
      body: JSON.stringify(body) };
  let response;
  try {
    response = await fetch(url, init);
  } catch (err) {
    showProblem($("form-error"), { title: "No answer from the server", detail: String(err) });
    return null;
  }
  const answer = await response.json().catch(() => null);
  if (response.ok) return answer;
  showRequestProblem(answer || { title: response.statusText, status: response.status },
    placement);
  return null;
}

/** Polls one thing at a time, the way every page follows a job or a log: `start(id, url,
 * show, first)` hands `show` each answer of GET `url` (JSON) every `intervalMs` for as long as
 * it returns true; a failed request is retried four times more slowly. With `first` (a body
 * already in hand, e.g. the job a POST answered) `show` gets it at once, else the first request
 * goes at once; `refresh()` asks again now. `start` again replaces the earlier poll, `stop()` ends it: its late
 * answers are dropped. `feed(body)` shows a body got otherwise (a cancel's answer) as if polled.
 * `onEnd` runs when a poll ends (`show` said false, or `stop()`), not when one is replaced.
 * `id` and `last` are the polled thing's, null when none. */
export class Poller {
  #mine = null;

  constructor(intervalMs, onEnd = () => {}) {
    this.intervalMs = intervalMs;
    this.onEnd = onEnd;
  }

  get id() { return this.#mine ? this.#mine.id : null; }

  get last() { return this.#mine ? this.#mine.last : null; }

  start(id, url, show, first) {
    if (this.#mine) clearTimeout(this.#mine.timer);
    const mine = { id, url, show, timer: null, last: first === undefined ? null : first };
    this.#mine = mine;
    if (first === undefined) this.#next(mine, 0);
    else this.#handle(mine, first);
  }

  stop() {
    const mine = this.#mine;
    if (!mine) return;
    clearTimeout(mine.timer);
    this.#mine = null;
    this.onEnd();
  }

  refresh() {
    if (this.#mine) this.#next(this.#mine, 0);
  }

  feed(body) {
    if (this.#mine) this.#handle(this.#mine, body);
  }

  #next(mine, ms) {
    clearTimeout(mine.timer);
    mine.timer = setTimeout(() => this.#step(mine), ms);
  }

  async #step(mine) {
    let body = null;
    let ok = false;
    try {
      const response = await fetch(mine.url);
      body = await response.json();
      ok = response.ok;
    } catch (err) {
      ok = false;
    }
    if (this.#mine !== mine) return;
    if (ok) this.#handle(mine, body);
    else this.#next(mine, this.intervalMs * 4);
  }

  #handle(mine, body) {
    mine.last = body;
    if (mine.show(body)) {
      if (this.#mine === mine) this.#next(mine, this.intervalMs);
    } else if (this.#mine === mine) {
      this.stop();
    }
  }
}

/** Show `job`'s state in the page's #job-status, #job-progress and #job-detail (`more`: text
 * after the running percentage); true while it is queued or running. When it has ended the
 * bar is full if it succeeded, and a failure's problem shows in #job-error. */
export function showJobState(job, more = "") {
  $("job-status").textContent = job.status;
  $("job-status").dataset.status = job.status;
  const pct = job.progress_pct;
  $("job-progress").value = pct === null ? 0 : pct;
  $("job-detail").textContent = job.status === "running" && pct !== null
    ? `${pct.toFixed(1)} %${more}` : queuedNote(job.status);
  if (job.status === "queued" || job.status === "running") return true;
  if (job.status === "succeeded") $("job-progress").value = 100;
  else if (job.status === "failed" && job.error) showProblem($("job-error"), job.error);
  return false;
}
