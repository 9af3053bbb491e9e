// heightnorm studio: the page. Plain JavaScript, no build step, no network beyond this server.
// The controls are built from /api/options (the CLI's own option table); every request carries
// the run's token. Renders are coalesced: one request in flight, the latest settings wait.
"use strict";

const TOKEN = document.body.dataset.token;
const $ = (id) => document.getElementById(id);
const state = { controls: [], image: null, view: null, maxUpload: 0, renders: [],
                renderFailed: false };

function url(path, params = {}) {
  const query = new URLSearchParams({ token: TOKEN, ...params });
  return `${path}?${query}`;
}

async function api(path, body, params) {
  const response = await fetch(url(path, params), {
    method: body === undefined ? "GET" : "POST",
    headers: body instanceof Blob ? { "Content-Type": "application/octet-stream" }
                                  : { "Content-Type": "application/json" },
    body: body === undefined ? undefined : (body instanceof Blob ? body : JSON.stringify(body)),
  });
  return response;
}

async function apiJSON(path, body, params) {
  const response = await api(path, body, params);
  let data = {};
  try { data = await response.json(); } catch (e) { data = { error: response.statusText }; }
  if (!response.ok) {
    const err = new Error(data.error || `${response.status} ${response.statusText}`);
    err.status = response.status;
    err.data = data;
    throw err;
  }
  return data;
}

function message(text, ok = false) {
  const box = $("message");
  box.textContent = text ? (ok ? text : `heightnorm: error: ${text}`) : "";
  box.className = ok ? "ok" : "";
}

// -- controls, from the CLI's description -------------------------------------------------------

function numberPair(spec, value, onInput) {
  const row = document.createElement("div");
  row.className = "row";
  const range = document.createElement("input");
  range.type = "range";
  range.min = spec.min; range.max = spec.max; range.step = spec.step;
  const box = document.createElement("input");
  box.type = "number";
  box.step = spec.step;
  range.value = box.value = value;
  range.addEventListener("input", () => { box.value = range.value; onInput(false); });
  range.addEventListener("change", () => onInput(true));
  box.addEventListener("input", () => { if (box.value !== "") { range.value = box.value; onInput(false); } });
  box.addEventListener("change", () => onInput(true));
  row.append(range, box);
  return { row, range, box };
}

function buildControl(spec) {
  const div = document.createElement("div");
  div.className = "control";
  div.dataset.dest = spec.dest;
  const head = document.createElement("div");
  head.className = "row";
  const label = document.createElement("label");
  label.textContent = spec.dest.replace(/_/g, " ");
  const flag = document.createElement("span");
  flag.className = "flag";
  const shownDefault = spec.default === null ? "off" :
    (Array.isArray(spec.default) ? spec.default.join(",") : String(spec.default));
  flag.textContent = `${spec.flag} (default ${shownDefault})`;
  head.append(label, flag);
  div.append(head);
  const changed = (final) => { refreshChanged(); settingsChanged(final); };
  const control = { spec, div };
  if (spec.kind === "flag") {
    const box = document.createElement("input");
    box.type = "checkbox";
    box.id = `c-${spec.dest}`;
    label.htmlFor = box.id;
    box.addEventListener("change", () => changed(true));
    head.prepend(box);
    control.get = () => box.checked;
    control.set = (v) => { box.checked = !!v; };
  } else if (spec.kind === "choice") {
    const select = document.createElement("select");
    select.id = `c-${spec.dest}`;
    label.htmlFor = select.id;
    for (const choice of spec.choices) {
      const option = document.createElement("option");
      option.value = String(choice);
      option.textContent = String(choice);
      select.append(option);
    }
    select.addEventListener("change", () => changed(true));
    head.append(select);
    const numeric = spec.choices.every((c) => typeof c === "number");
    control.get = () => (numeric ? Number(select.value) : select.value);
    control.set = (v) => { select.value = String(v); };
  } else if (spec.kind === "number") {
    const pair = numberPair(spec, spec.default ?? 0, changed);
    pair.range.id = `c-${spec.dest}`;
    label.htmlFor = pair.range.id;
    div.append(pair.row);
    control.get = () => {
      const v = Number(pair.box.value);
      return spec.default === null && v === 0 ? null : v;
    };
    control.set = (v) => { pair.range.value = pair.box.value = v ?? 0; };
  } else if (spec.kind === "bands") {
    const on = document.createElement("input");
    on.type = "checkbox";
    on.id = `c-${spec.dest}`;
    label.htmlFor = on.id;
    head.prepend(on);
    const pairs = [0, 1, 2, 3].map((k) => {
      const pair = numberPair(spec, 1, (final) => { on.checked = true; changed(final); });
      pair.range.setAttribute("aria-label", `${spec.dest} weight ${k}`);
      const name = document.createElement("span");
      name.className = "flag";
      name.textContent = `W${k}`;
      pair.row.prepend(name);
      div.append(pair.row);
      return pair;
    });
    on.addEventListener("change", () => changed(true));
    control.get = () => (on.checked ? pairs.map((p) => Number(p.box.value)) : null);
    control.set = (v) => {
      on.checked = v !== null;
      pairs.forEach((p, k) => { p.range.value = p.box.value = v === null ? 1 : v[k]; });
    };
  }
  const help = document.createElement("div");
  help.className = "help";
  help.textContent = spec.help;
  div.append(help);
  control.set(spec.default);
  return control;
}

function buildControls(specs) {
  const form = $("controls");
  form.textContent = "";
  const groups = new Map();
  for (const spec of specs) {
    if (!groups.has(spec.group)) {
      const fieldset = document.createElement("fieldset");
      const legend = document.createElement("legend");
      legend.textContent = spec.group;
      fieldset.append(legend);
      form.append(fieldset);
      groups.set(spec.group, fieldset);
    }
    const control = buildControl(spec);
    groups.get(spec.group).append(control.div);
    state.controls.push(control);
  }
}

function settings() {
  const out = {};
  for (const c of state.controls) out[c.spec.dest] = c.get();
  return out;
}

function refreshChanged() {
  for (const c of state.controls) {
    c.div.classList.toggle("changed", JSON.stringify(c.get()) !== JSON.stringify(c.spec.default));
  }
}

// -- rendering: latest settings win ----------------------------------------------------------

const renderQueue = { busy: false, pending: null, fullTimer: null };

function viewSettings() {
  return { ...state.view, yaw: Number($("view-yaw").value), pitch: Number($("view-pitch").value),
           shape: $("view-shape").value, albedo: $("view-albedo").value,
           input: $("view-input").value };
}

function requestRender(quality) {
  if (!state.image) return;
  renderQueue.pending = { id: state.image.id, quality, settings: settings(), view: viewSettings() };
  pump();
}

async function pump() {
  if (renderQueue.busy || !renderQueue.pending) return;
  const job = renderQueue.pending;
  renderQueue.pending = null;
  renderQueue.busy = true;
  const t0 = performance.now();
  try {
    const result = await apiJSON("/api/render", job);
    if (!result.superseded) {
      const ms = performance.now() - t0;
      $("normal-view").src = result.normal;
      $("lit-view").src = result.lit;
      if (result.height) $("input-view").src = result.height;  // the height after the details
      $("map-quality").textContent = job.quality === "draft" ? "(draft)" : "";
      $("normal-view").dataset.quality = job.quality;
      const now = performance.now();
      state.renders = state.renders.filter((t) => now - t < 1000).concat([now]);
      const t = result.timings;
      $("status").textContent = `${job.quality} ${t.size[0]}x${t.size[1]}: map ${t.map_ms.toFixed(0)} ms, ` +
        `lit ${t.lit_ms.toFixed(0)} ms, round trip ${ms.toFixed(0)} ms, ` +
        `${state.renders.length} updates/s`;
      document.body.dataset.renders = String(Number(document.body.dataset.renders || 0) + 1);
      if (state.renderFailed) message("");  // clear only a render's own error, not Save's news
      state.renderFailed = false;
    }
  } catch (err) {
    message(err.message);
    state.renderFailed = true;
  } finally {
    renderQueue.busy = false;
    pump();
  }
}

function settingsChanged(final) {
  updateCommand();
  clearTimeout(renderQueue.fullTimer);
  if (final) {
    requestRender("full");
  } else {
    requestRender("draft");
    renderQueue.fullTimer = setTimeout(() => requestRender("full"), 350);
  }
}

// The command line: also one request in flight, the latest settings next (a slider sends
// 60 events a second; each would otherwise be a request).
const commandQueue = { busy: false, again: false };

async function updateCommand() {
  if (commandQueue.busy) { commandQueue.again = true; return; }
  commandQueue.busy = true;
  try {
    const result = await apiJSON("/api/command", { settings: settings() });
    $("command").textContent = result.command;
    $("output").textContent = result.output ? `Save writes ${result.output}` : "";
  } catch (err) {
    message(err.message);
  } finally {
    commandQueue.busy = false;
    if (commandQueue.again) { commandQueue.again = false; updateCommand(); }
  }
}

// -- the light: drag on the lit preview --------------------------------------------------------

function lightFromPointer(event) {
  const box = $("lit-view").getBoundingClientRect();
  let x = ((event.clientX - box.left) / box.width) * 2 - 1;
  let y = 1 - ((event.clientY - box.top) / box.height) * 2;
  const r = Math.hypot(x, y);
  if (r > 0.98) { x *= 0.98 / r; y *= 0.98 / r; }
  return [x, y, Math.sqrt(Math.max(0, 1 - x * x - y * y)) + 0.05];
}

function setupLight() {
  const lit = $("lit-view");
  let dragging = false;
  lit.addEventListener("pointerdown", (event) => {
    dragging = true;
    lit.setPointerCapture(event.pointerId);
    state.view.light = lightFromPointer(event);
    requestRender("draft");
  });
  lit.addEventListener("pointermove", (event) => {
    if (!dragging) return;
    state.view.light = lightFromPointer(event);
    requestRender("draft");
  });
  const stop = () => { if (dragging) { dragging = false; requestRender("full"); } };
  lit.addEventListener("pointerup", stop);
  lit.addEventListener("pointercancel", stop);
  for (const id of ["view-yaw", "view-pitch"]) {
    $(id).addEventListener("input", () => requestRender("draft"));
    $(id).addEventListener("change", () => requestRender("full"));
  }
  for (const id of ["view-shape", "view-albedo", "view-input"]) {
    $(id).addEventListener("change", () => requestRender("full"));
  }
  $("view-input").addEventListener("change", () => {
    if ($("view-input").value === "image" && state.image) {
      $("input-view").src = url("/api/input.png", { id: state.image.id });
    }
  });
}

// -- images ------------------------------------------------------------------------------------

function showImage(info) {
  state.image = info;
  $("image-info").textContent = `${info.name}: ${info.width}x${info.height}, ${info.channels} ` +
    `channel${info.channels > 1 ? "s" : ""}, ${info.dtype}` +
    (info.draft_scale < 1 ? ` (drafts at 1/${Math.round(1 / info.draft_scale)})` : "");
  $("input-view").src = url("/api/input.png", { id: info.id });
  updateCommand();
  requestRender("full");
}

async function upload(file) {
  if (file.size > state.maxUpload) {
    message(`${file.name}: ${file.size} bytes is over the upload limit of ${state.maxUpload} ` +
            `bytes (--max-upload)`);
    return;
  }
  message("");
  $("status").textContent = `reading ${file.name}...`;
  try {
    showImage(await apiJSON("/api/upload", file, { name: file.name }));
  } catch (err) {
    message(err.message);
    $("status").textContent = "";
  }
}

function setupFiles() {
  $("file").addEventListener("change", () => {
    if ($("file").files.length) upload($("file").files[0]);
  });
  document.addEventListener("dragover", (event) => {
    event.preventDefault();
    document.body.classList.add("dragging");
  });
  document.addEventListener("dragleave", () => document.body.classList.remove("dragging"));
  document.addEventListener("drop", (event) => {
    event.preventDefault();
    document.body.classList.remove("dragging");
    if (event.dataTransfer.files.length) upload(event.dataTransfer.files[0]);
  });
}

// -- save, download, copy ----------------------------------------------------------------------

async function save(overwrite = false) {
  if (!state.image) { message("open an image first"); return; }
  try {
    const result = await apiJSON("/api/save", { id: state.image.id, settings: settings(), overwrite });
    message(`saved ${result.path}`, true);
  } catch (err) {
    if (err.status === 409 && err.data && err.data.exists && !overwrite) {
      if (window.confirm(`${err.data.path} already exists. Replace it?`)) {
        await save(true);
      } else {
        message("not saved: the file exists", true);
      }
      return;
    }
    message(err.message);
  }
}

async function download() {
  if (!state.image) { message("open an image first"); return; }
  const response = await api("/api/download", { id: state.image.id, settings: settings() });
  if (!response.ok) {
    const data = await response.json().catch(() => ({}));
    message(data.error || response.statusText);
    return;
  }
  const disposition = response.headers.get("Content-Disposition") || "";
  const match = /filename\*=UTF-8''([^;]+)/.exec(disposition);
  const link = document.createElement("a");
  link.href = URL.createObjectURL(await response.blob());
  link.download = match ? decodeURIComponent(match[1]) : "normal.png";
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(link.href), 10000);
}

async function copyCommand() {
  const text = $("command").textContent;
  try {
    await navigator.clipboard.writeText(text);
    message("command copied", true);
  } catch (err) {
    const range = document.createRange();
    range.selectNodeContents($("command"));
    const selection = window.getSelection();
    selection.removeAllRanges();
    selection.addRange(range);
    message("select and copy the command (Ctrl-C)", true);
  }
}

// -- start -------------------------------------------------------------------------------------

async function start() {
  let options;
  try {
    options = await apiJSON("/api/options");
  } catch (err) {
    message(err.message);
    return;
  }
  state.view = { ...options.view };
  state.maxUpload = options.max_upload;
  buildControls(options.controls);
  for (const [id, values, current] of [["view-shape", options.shapes, state.view.shape],
                                       ["view-albedo", options.albedos, state.view.albedo],
                                       ["view-input", options.input_views, state.view.input]]) {
    for (const value of values) {
      const option = document.createElement("option");
      option.value = option.textContent = value;
      $(id).append(option);
    }
    $(id).value = current;
  }
  setupFiles();
  setupLight();
  $("copy").addEventListener("click", copyCommand);
  $("save").addEventListener("click", () => save(false));
  $("download").addEventListener("click", download);
  $("reset").addEventListener("click", () => {
    for (const c of state.controls) c.set(c.spec.default);
    refreshChanged();
    settingsChanged(true);
  });
  updateCommand();
  if (options.image) showImage(options.image);
  document.body.dataset.ready = "1";
}

start();
