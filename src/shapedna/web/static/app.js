// shapedna's page: submit a part, follow its job, show the verdict, matches, spectrum, eigenfunctions and map.
// Everything comes from this server (/api/v1 and /static); no inline script (the page's CSP forbids it).
"use strict";

const $ = (id) => document.getElementById(id);
const state = { view: null, viewUrl: null, mapIds: [] };

// plotly.js (4.8 MB) is loaded after the page is up, so that the page shows and takes an upload at once;
// every plot waits for it
let plotlyLoading = null;
function plotly() {
  if (!plotlyLoading) {
    plotlyLoading = new Promise((resolve, reject) => {
      const script = document.createElement("script");
      script.src = "/static/plotly.min.js";
      script.onload = () => resolve(window.Plotly);
      script.onerror = () => reject(new Error("plotly.js did not load"));
      document.head.appendChild(script);
    });
  }
  return plotlyLoading;
}

async function api(path, options) {
  const response = await fetch(path, options);
  const body = await response.json().catch(() => ({ error: `HTTP ${response.status}` }));
  if (!response.ok) throw new Error(body.error || `HTTP ${response.status}`);
  return body;
}

function short(text) {
  return String(text || "").split("/").pop();
}

function fmt(x, digits = 4) {
  if (x === null || x === undefined) return "—";
  return Number(x).toPrecision(digits);
}

function setStatus(text, failed = false) {
  const s = $("status");
  s.textContent = text;
  s.classList.toggle("failed", failed);
}

// -- submitting ------------------------------------------------------------------------------------------------

async function submit(file) {
  const form = new FormData();
  form.append("file", file, file.name);
  form.append("k", $("k").value);
  form.append("degree", $("degree").value);
  const headers = {};
  if ($("store").checked) {
    form.append("store", "true");
    headers.Authorization = `Bearer ${$("token").value}`;
  }
  setStatus(`${file.name}: sending`);
  try {
    const job = await api("/api/v1/jobs", { method: "POST", body: form, headers });
    await follow(job.id, file.name);
  } catch (err) {
    setStatus(`${file.name}: ${err.message}`, true);
  }
}

async function follow(id, label) {
  for (;;) {
    const job = await api(`/api/v1/jobs/${id}`);
    if (job.state === "done") {
      setStatus(`${label}: done`);
      await showJob(job);
      return;
    }
    if (job.state === "failed" || job.state === "cancelled") {
      setStatus(`${label}: ${job.error}`, true);
      return;
    }
    setStatus(`${label}: ${job.phase}`);
    await new Promise((r) => setTimeout(r, 250));
  }
}

// -- the verdict and the matches -------------------------------------------------------------------------------

function showVerdict(ident) {
  const v = $("verdict");
  v.className = "verdict";
  if (!ident || !ident.verdict) {
    v.textContent = ident && ident.notes && ident.notes.length ? ident.notes[0] : "no verdict";
    return;
  }
  const match = ident.match ? ` of ${short(ident.match.name || ident.match.source)} (#${ident.match.id})` : "";
  v.textContent = `${ident.verdict}${match}`;
  v.classList.add(ident.verdict.replace(" ", "-"));
}

function shapeLink(id, text) {
  const a = document.createElement("a");
  a.className = "shape";
  a.textContent = text;
  a.dataset.id = id;
  a.addEventListener("click", () => openShape(id));
  return a;
}

function cell(row, content, cls) {
  const td = document.createElement("td");
  if (content instanceof Node) td.appendChild(content);
  else td.textContent = content;
  if (cls) td.className = cls;
  row.appendChild(td);
}

function showMatches(ident) {
  const body = $("matches").querySelector("tbody");
  body.replaceChildren();
  const rows = (ident && ident.candidates) || [];
  rows.forEach((c, i) => {
    const tr = document.createElement("tr");
    cell(tr, String(i + 1));
    cell(tr, shapeLink(c.id, short(c.name || c.source)));
    cell(tr, fmt(c.distance), "num");
    cell(tr, `[${fmt(c.distance_low, 3)}, ${fmt(c.distance_high, 3)}]`, "num");
    cell(tr, fmt(c.threshold, 3), "num");
    cell(tr, c.decision);
    body.appendChild(tr);
  });
}

async function showJob(job) {
  const r = job.result;
  showVerdict(r.identification);
  showMatches(r.identification);
  await showSpectrum(job.label, r.spectrum);
  $("nearest").querySelector("tbody").replaceChildren();
  if (r.view) await loadView(`/api/v1/jobs/${job.id}/view`);
  await loadMap();
  await loadCollection();
}

// -- the spectrum ----------------------------------------------------------------------------------------------

async function showSpectrum(name, spectrum) {
  const Plotly = await plotly();
  $("shape-name").textContent = name;
  const lam = spectrum.eigenvalues;
  const trace = { x: lam.map((_, i) => i), y: lam, mode: "markers", type: "scatter", name: "λ" };
  if (spectrum.errors) trace.error_y = { type: "data", array: spectrum.errors, visible: true };
  Plotly.react("spectrum", [trace], {
    margin: { t: 10, r: 10, b: 40, l: 60 },
    xaxis: { title: { text: "index" } },
    yaxis: { title: { text: "eigenvalue" } },
  }, { displaylogo: false, responsive: true });
}

// -- the 3-D view ----------------------------------------------------------------------------------------------

function unpack(buffer) {
  const n = new DataView(buffer).getUint32(0, true);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 4, n)));
  const base = 4 + n;
  const types = { float32: Float32Array, int32: Int32Array, float64: Float64Array };
  const out = {};
  for (const h of header) {
    const count = h.shape.reduce((a, b) => a * b, 1);
    out[h.name] = { data: new types[h.dtype](buffer, base + h.offset, count), shape: h.shape };
  }
  return out;
}

async function noView(text) {
  $("view-note").textContent = text;
  (await plotly()).purge("view");
  $("mode").replaceChildren();
  state.view = null;
}

async function loadView(url) {
  const response = await fetch(url);
  if (!response.ok) {
    const body = await response.json().catch(() => ({}));
    await noView(body.error || "no mesh is kept for this shape");
    return;
  }
  const v = unpack(await response.arrayBuffer());
  const nv = v.vertices.shape[0];
  const xyz = [0, 1, 2].map((c) => Array.from({ length: nv }, (_, i) => v.vertices.data[3 * i + c]));
  const nt = v.triangles.shape[0];
  const ijk = [0, 1, 2].map((c) => Array.from({ length: nt }, (_, t) => v.triangles.data[3 * t + c]));
  state.view = { v, xyz, ijk, nv };
  const select = $("mode");
  select.replaceChildren();
  const modes = v.values.shape[0];
  for (let j = 0; j < modes; j++) {
    const o = document.createElement("option");
    o.value = String(j);
    o.textContent = `${j}: λ = ${fmt(v.eigenvalues.data[j], 5)}`;
    select.appendChild(o);
  }
  select.value = String(Math.min(1, modes - 1));
  $("view-note").textContent = `${nv} vertices, ${nt} triangles`;
  await drawMode();
}

async function drawMode() {
  if (!state.view) return;
  const Plotly = await plotly();
  const { v, xyz, ijk, nv } = state.view;
  const j = Number($("mode").value);
  const values = Array.from(v.values.data.subarray(j * nv, (j + 1) * nv));
  const trace = {
    type: "mesh3d", x: xyz[0], y: xyz[1], z: xyz[2], i: ijk[0], j: ijk[1], k: ijk[2],
    intensity: values, colorscale: "RdBu", cmid: 0, showscale: true, flatshading: false,
  };
  Plotly.react("view", [trace], {
    margin: { t: 0, r: 0, b: 0, l: 0 },
    scene: { aspectmode: "data", xaxis: { visible: false }, yaxis: { visible: false }, zaxis: { visible: false } },
  }, { displaylogo: false, responsive: true });
}

// -- the collection --------------------------------------------------------------------------------------------

async function loadMap() {
  const m = await api("/api/v1/map");
  state.mapIds = m.ids;
  if (!m.ids.length) {
    $("map-note").textContent = (m.notes && m.notes[0]) || "the store is empty";
    return;
  }
  $("map-note").textContent =
    `${m.ids.length} shapes, ${m.method}, ${(100 * m.explained).toFixed(1)} % of the variance in 2-D`;
  const labelled = m.ids.length <= 60;  // names beside the points of a small collection; on hover otherwise
  const trace = {
    type: m.ids.length > 2000 ? "scattergl" : "scatter", mode: labelled ? "markers+text" : "markers",
    x: m.x, y: m.y, text: m.names.map(short), customdata: m.ids, textposition: "top center",
    marker: { size: labelled ? 11 : 6, color: "#23395b" }, hoverinfo: "text",
  };
  const gd = $("map");
  const Plotly = await plotly();
  await Plotly.react(gd, [trace], {
    margin: { t: 10, r: 10, b: 30, l: 40 }, hovermode: "closest", showlegend: false,
  }, { displaylogo: false, responsive: true });
  if (!gd.dataset.bound) {
    gd.on("plotly_click", (e) => openShape(e.points[0].customdata));
    gd.dataset.bound = "1";
  }
}

async function openShape(id) {
  try {
    const s = await api(`/api/v1/shapes/${id}`);
    await showSpectrum(short(s.name || s.source), s.spectrum);
    $("shape-name").dataset.id = String(id);
    const near = await api(`/api/v1/shapes/${id}/nearest?n=5`);
    const body = $("nearest").querySelector("tbody");
    body.replaceChildren();
    for (const h of near.nearest) {
      const tr = document.createElement("tr");
      cell(tr, shapeLink(h.id, short(h.name || h.source)));
      cell(tr, fmt(h.distance), "num");
      body.appendChild(tr);
    }
    if (s.view) await loadView(`/api/v1/shapes/${id}/view`);
    else await noView("no mesh is kept for this shape (it was stored by `db add`: the store keeps spectra only)");
  } catch (err) {
    setStatus(`shape #${id}: ${err.message}`, true);
  }
}

async function loadCollection() {
  const h = await api("/api/v1/health");
  $("collection").textContent = `collection: ${h.shapes} stored shapes${h.stores ? "" : " (read-only)"}`;
}

// -- wiring ----------------------------------------------------------------------------------------------------

function wire() {
  const drop = $("drop");
  drop.addEventListener("dragover", (e) => { e.preventDefault(); drop.classList.add("over"); });
  drop.addEventListener("dragleave", () => drop.classList.remove("over"));
  drop.addEventListener("drop", (e) => {
    e.preventDefault();
    drop.classList.remove("over");
    if (e.dataTransfer.files.length) submit(e.dataTransfer.files[0]);
  });
  $("file").addEventListener("change", (e) => { if (e.target.files.length) submit(e.target.files[0]); });
  $("mode").addEventListener("change", drawMode);
  loadCollection().catch((err) => setStatus(err.message, true));
  $("map-note").textContent = "drawing the map …";
  loadMap().catch((err) => { $("map-note").textContent = err.message; });  // waits for plotly.js
}

document.addEventListener("DOMContentLoaded", wire);
