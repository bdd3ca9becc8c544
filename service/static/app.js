// kcurve playground: draw points, fit through POST /v1/curves (warm-started with `state`),
// show the curve, its curvature comb, its |κ| maxima and inflections, the diagnostics; vectorize
// a dropped sketch through POST /v1/vectorize. No dependencies, no build step.
"use strict";

const SVGNS = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);

const model = {
  points: [],          // [[x, y], ...] in canvas units (y down), sent as is
  opts: [],            // per point: {corner, a, weight, tangent (deg), curvature}
  selected: -1,
  state: null,         // warm-start blob of the last converged solve
  response: null,      // last /v1/curves answer
  request: null,       // last /v1/curves request body
  sketch: null,        // last /v1/vectorize answer
  sketchFile: null,
  lastExport: "curve", // which answer the export buttons use
};

let inflight = false;
let pending = false;
let drag = null;         // {index, moved}
let solveCount = 0;

function el(tag, attrs, parent) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function canvasPoint(evt) {
  const svg = $("canvas");
  const pt = svg.createSVGPoint();
  pt.x = evt.clientX;
  pt.y = evt.clientY;
  const p = pt.matrixTransform(svg.getScreenCTM().inverse());
  return [Math.round(p.x * 100) / 100, Math.round(p.y * 100) / 100];
}

function family() { return $("family").value; }

// ---------------------------------------------------------------- request building
function buildRequest() {
  const fam = family();
  const n = model.points.length;
  const closed = $("closed").checked;
  const options = {};
  if (model.opts.some((o) => o.corner)) options.corners = model.opts.map((o) => !!o.corner);
  if (fam === "epsilon" || fam === "epsilon-trig") {
    const def = fam === "epsilon" ? 2 / 3 : 0.75;
    if (model.opts.some((o) => o.a != null)) options.a = model.opts.map((o) => (o.a != null ? o.a : def));
  }
  if (fam === "rational") {
    if (model.opts.some((o) => o.weight != null)) options.weights = model.opts.map((o) => (o.weight != null ? o.weight : 1));
    else options.weights = $("weights-rule").value;
  }
  if (fam === "hermite") {
    const ends = (i) => !closed && (i === 0 || i === n - 1);
    if (model.opts.some((o) => o.tangent != null))
      options.tangents = model.opts.map((o, i) => (o.tangent != null && !ends(i) ? (o.tangent * Math.PI) / 180 : null));
    if (model.opts.some((o) => o.curvature != null))
      options.curvatures = model.opts.map((o, i) => (o.curvature != null && !ends(i) ? o.curvature : null));
  }
  const body = { points: model.points, closed, family: fam, options };
  if (fam === "epsilon-trig") body.output = "cubic"; // cubics within tolerance: the comb is drawn from them
  if (model.state && model.state.controls && model.state.controls.length === (closed ? n : n - 2)
      && model.state.closed === closed) body.state = model.state;
  return body;
}

function minPoints() { return $("closed").checked ? 3 : 2; }

async function solve() {
  if (model.points.length < minPoints()) {
    model.response = null;
    render();
    showDiag(`add ${minPoints() - model.points.length} more point(s)`);
    return;
  }
  if (inflight) { pending = true; return; }
  inflight = true;
  const body = buildRequest();
  model.request = body;
  try {
    const resp = await fetch("/v1/curves", {
      method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body),
    });
    const data = await resp.json();
    if (!resp.ok) {
      model.response = null;
      showDiag(`${data.status} ${data.title}: ${data.detail}`, true);
    } else {
      model.response = data;
      model.lastExport = "curve";
      if (data.state && data.diagnostics.converged) model.state = data.state;
      solveCount += 1;
      showDiag(summary(data));
    }
  } catch (err) {
    showDiag(`request failed: ${err}`, true);
  } finally {
    inflight = false;
    render();
    updateCurl();
    if (pending) { pending = false; solve(); }
  }
}

function summary(data) {
  const d = data.diagnostics;
  const lines = [
    `status: ${d.status}${d.converged ? "" : " (NOT converged)"}`,
    `iterations: ${d.iterations} (warm start: ${d.warm_start})`,
    `residuals: interpolation ${fmt(d.residuals.interpolation)}, vertex ${fmt(d.residuals.vertex)}, curvature ${fmt(d.residuals.curvature)}`,
    `max interpolation error: ${fmt(d.max_interpolation_error)}`,
    `max G1 angle: ${fmt(d.max_g1_angle)} rad, max |κ| mismatch: ${fmt(d.max_curvature_mismatch)}`,
    `|κ| maxima: ${d.peaks.length} (off the points: ${d.off_point_peaks.length})`,
    `inflections at joins: ${JSON.stringify(d.inflections)}`,
    `segments: ${data.segments.length}`,
  ];
  if (d.notes && d.notes.length) lines.push("notes:", ...d.notes.map((s) => "  " + s));
  return lines.join("\n");
}

function fmt(v) { return typeof v === "number" ? v.toExponential(2) : String(v); }

function showDiag(text, error = false) {
  const pre = $("diag");
  pre.textContent = text;
  pre.classList.toggle("error", error);
}

// ---------------------------------------------------------------- segment geometry (for the comb)
function evalSegment(seg, t) {
  const P = seg.points;
  const s = 1 - t;
  if (seg.type === "line") return [P[0][0] * s + P[1][0] * t, P[0][1] * s + P[1][1] * t];
  if (seg.type === "quadratic") {
    return [0, 1].map((k) => s * s * P[0][k] + 2 * s * t * P[1][k] + t * t * P[2][k]);
  }
  if (seg.type === "rational") {
    const w = seg.weight;
    const den = s * s + 2 * s * t * w + t * t;
    return [0, 1].map((k) => (s * s * P[0][k] + 2 * s * t * w * P[1][k] + t * t * P[2][k]) / den);
  }
  if (seg.type === "cubic") {
    return [0, 1].map((k) => s * s * s * P[0][k] + 3 * s * s * t * P[1][k] + 3 * s * t * t * P[2][k] + t * t * t * P[3][k]);
  }
  return null; // trig segments are requested as cubics
}

function combSamples(segments, perSeg) {
  const out = [];
  const h = 1e-4;
  for (const seg of segments) {
    for (let i = 0; i <= perSeg; i += 1) {
      const t = Math.min(Math.max(i / perSeg, h), 1 - h);
      const p = evalSegment(seg, t);
      if (!p) continue;
      const a = evalSegment(seg, t - h), b = evalSegment(seg, t + h);
      const d1 = [(b[0] - a[0]) / (2 * h), (b[1] - a[1]) / (2 * h)];
      const d2 = [(b[0] - 2 * p[0] + a[0]) / (h * h), (b[1] - 2 * p[1] + a[1]) / (h * h)];
      const speed = Math.hypot(d1[0], d1[1]);
      if (speed === 0) continue;
      const k = (d1[0] * d2[1] - d1[1] * d2[0]) / (speed * speed * speed);
      const normal = [-d1[1] / speed, d1[0] / speed]; // centre of curvature at p + normal / k
      out.push({ p, k, normal });
    }
  }
  return out;
}

// ---------------------------------------------------------------- rendering
function render() {
  const data = model.response;
  $("curve").setAttribute("d", data ? data.svg.path : "");
  const comb = $("comb");
  comb.replaceChildren();
  if (data && $("show-comb").checked) {
    const scale = Number($("comb-scale").value);
    const samples = combSamples(data.segments, 24);
    const env = [];
    for (const { p, k, normal } of samples) {
      const q = [p[0] - normal[0] * k * scale, p[1] - normal[1] * k * scale];
      el("line", { x1: p[0], y1: p[1], x2: q[0], y2: q[1] }, comb);
      env.push(`${q[0]},${q[1]}`);
    }
    el("polyline", { points: env.join(" ") }, comb);
  }
  const peaks = $("peaks");
  peaks.replaceChildren();
  const infl = $("inflections");
  infl.replaceChildren();
  if (data) {
    for (const pk of data.diagnostics.peaks) {
      el("circle", { cx: pk.location[0], cy: pk.location[1], r: 3, class: pk.point == null ? "off" : "on" }, peaks);
    }
    for (const j of data.diagnostics.joins) {
      if (j.inflection) el("rect", { x: j.location[0] - 3, y: j.location[1] - 3, width: 6, height: 6 }, infl);
    }
  }
  const layer = $("points");
  layer.replaceChildren();
  model.points.forEach((p, i) => {
    const c = el("circle", { cx: p[0], cy: p[1], r: 6, "data-index": i }, layer);
    if (model.opts[i].corner) c.classList.add("corner");
    if (i === model.selected) c.classList.add("selected");
  });
  syncPanel();
}

function syncPanel() {
  const fam = family();
  document.querySelectorAll(".fam").forEach((e) => {
    e.style.display = e.classList.contains("fam-" + fam) ? "block" : "none";
  });
  $("weights-rule-row").style.display = fam === "rational" ? "block" : "none";
  const i = model.selected;
  $("point-index").textContent = i < 0 ? "(none selected)" : `#${i}`;
  const o = i >= 0 ? model.opts[i] : {};
  $("opt-corner").checked = !!o.corner;
  $("opt-a").value = o.a ?? "";
  $("opt-weight").value = o.weight ?? "";
  $("opt-tangent").value = o.tangent ?? "";
  $("opt-curvature").value = o.curvature ?? "";
  document.querySelectorAll("#point-panel input").forEach((e) => { e.disabled = i < 0; });
}

// ---------------------------------------------------------------- interaction
function topologyChanged() { model.state = null; solve(); }

$("canvas").addEventListener("pointerdown", (evt) => {
  const target = evt.target;
  if (target.tagName === "circle" && target.parentNode.id === "points") {
    const index = Number(target.getAttribute("data-index"));
    model.selected = index;
    drag = { index, moved: false };
    $("canvas").setPointerCapture(evt.pointerId);
    render();
    evt.preventDefault();
    return;
  }
  if (evt.button !== 0) return;
  model.points.push(canvasPoint(evt));
  model.opts.push({});
  model.selected = model.points.length - 1;
  render();
  topologyChanged();
});

$("canvas").addEventListener("pointermove", (evt) => {
  if (!drag) return;
  model.points[drag.index] = canvasPoint(evt);
  drag.moved = true;
  render();
  solve();
});

$("canvas").addEventListener("pointerup", () => { drag = null; });

function deleteSelected() {
  const i = model.selected;
  if (i < 0) return;
  model.points.splice(i, 1);
  model.opts.splice(i, 1);
  model.selected = Math.min(i, model.points.length - 1);
  render();
  topologyChanged();
}

document.addEventListener("keydown", (evt) => {
  if ((evt.key === "Delete" || evt.key === "Backspace") && evt.target.tagName !== "INPUT") deleteSelected();
});
$("delete").addEventListener("click", deleteSelected);
$("clear").addEventListener("click", () => {
  model.points = []; model.opts = []; model.selected = -1; model.response = null;
  topologyChanged();
});
$("closed").addEventListener("change", topologyChanged);
$("family").addEventListener("change", topologyChanged);
$("weights-rule").addEventListener("change", topologyChanged);
$("show-comb").addEventListener("change", render);
$("comb-scale").addEventListener("input", render);

function optionInput(id, key, parse) {
  $(id).addEventListener("change", () => {
    const i = model.selected;
    if (i < 0) return;
    const raw = $(id).value;
    model.opts[i][key] = parse(raw);
    model.state = null;
    render();
    solve();
  });
}
optionInput("opt-a", "a", (v) => (v === "" ? null : Number(v)));
optionInput("opt-weight", "weight", (v) => (v === "" ? null : Number(v)));
optionInput("opt-tangent", "tangent", (v) => (v === "" ? null : Number(v)));
optionInput("opt-curvature", "curvature", (v) => (v === "" ? null : Number(v)));
$("opt-corner").addEventListener("change", () => {
  const i = model.selected;
  if (i < 0) return;
  model.opts[i].corner = $("opt-corner").checked;
  model.state = null;
  render();
  solve();
});

// ---------------------------------------------------------------- sketches
function sketchQuery() {
  return new URLSearchParams({
    mode: $("v-mode").value, ink: $("v-ink").value, detector: $("v-detector").value,
    tolerance: $("v-tolerance").value,
  });
}

let sketchRequests = 0; // only the latest request's answer is shown (options change quickly)

async function vectorize(file) {
  model.sketchFile = file;
  const form = new FormData();
  form.append("image", file, file.name || "sketch.png");
  const query = sketchQuery();
  const mine = ++sketchRequests;
  $("vdiag").textContent = "vectorizing…";
  try {
    const resp = await fetch("/v1/vectorize?" + query, { method: "POST", body: form });
    const data = await resp.json();
    if (mine !== sketchRequests) return; // a later request is under way
    if (!resp.ok) {
      $("vdiag").textContent = `${data.status} ${data.title}: ${data.detail}`;
      $("vdiag").classList.add("error");
      return;
    }
    $("vdiag").classList.remove("error");
    model.sketch = data;
    model.lastExport = "sketch";
    showSketch(file, data);
    updateCurl();
  } catch (err) {
    if (mine === sketchRequests) $("vdiag").textContent = `request failed: ${err}`;
  }
}

function showSketch(file, data) {
  const { width, height } = data.image;
  $("canvas").setAttribute("viewBox", `0 0 ${width} ${height}`);
  const img = $("sketch-image");
  img.setAttribute("href", URL.createObjectURL(file));
  img.setAttribute("width", width);
  img.setAttribute("height", height);
  img.setAttribute("visibility", "visible");
  img.setAttribute("opacity", "0.45");
  const paths = $("sketch-paths");
  paths.replaceChildren();
  const marks = $("sketch-points");
  marks.replaceChildren();
  const kinds = {};
  for (const p of data.paths) {
    el("path", { d: p.path, class: p.kind }, paths);
    for (const q of p.points) {
      kinds[q.kind] = (kinds[q.kind] || 0) + 1;
      const [x, y] = q.position;
      if (q.kind === "corner") el("rect", { x: x - 2.5, y: y - 2.5, width: 5, height: 5, class: q.kind }, marks);
      else el("circle", { cx: x, cy: y, r: 2.5, class: q.kind }, marks);
    }
  }
  const t = Object.entries(data.timings).map(([k, v]) => `${k} ${v.toFixed(1)}`).join(", ");
  $("vdiag").textContent = [
    `${data.paths.length} paths, ${data.segments} segments (${data.image.ink} ink, threshold ${data.image.threshold})`,
    `points: ${Object.entries(kinds).map(([k, v]) => `${k} ${v}`).join(", ")}`,
    `within tolerance: ${data.paths.filter((p) => p.diagnostics.within_tolerance).length} of ${data.paths.length}`,
    `failed traces: ${data.failed.length}`,
    `timings (ms): ${t}`,
  ].join("\n");
}

$("file").addEventListener("change", () => { if ($("file").files[0]) vectorize($("file").files[0]); });
const stage = $("stage");
stage.addEventListener("dragover", (evt) => { evt.preventDefault(); stage.classList.add("dragover"); });
stage.addEventListener("dragleave", () => stage.classList.remove("dragover"));
stage.addEventListener("drop", (evt) => {
  evt.preventDefault();
  stage.classList.remove("dragover");
  const file = evt.dataTransfer.files[0];
  if (file) vectorize(file);
});
// a changed option vectorizes the sketch again
for (const id of ["v-mode", "v-ink", "v-detector", "v-tolerance"]) {
  $(id).addEventListener("change", () => { if (model.sketch && model.sketchFile) vectorize(model.sketchFile); });
}
$("v-clear").addEventListener("click", () => {
  model.sketch = null;
  $("sketch-paths").replaceChildren();
  $("sketch-points").replaceChildren();
  $("sketch-image").setAttribute("visibility", "hidden");
  $("canvas").setAttribute("viewBox", "0 0 800 600");
  $("vdiag").textContent = "no sketch";
  model.lastExport = "curve";
  updateCurl();
});

// ---------------------------------------------------------------- export
function exportData() {
  if (model.lastExport === "sketch" && model.sketch) return { svg: model.sketch.svg, json: model.sketch, name: "sketch" };
  if (model.response) return { svg: model.response.svg.document, json: model.response, name: "curve" };
  return null;
}

async function copyText(text) {
  try {
    await navigator.clipboard.writeText(text);
  } catch {
    const area = $("curl");
    const saved = area.value;
    area.value = text;
    area.select();
    document.execCommand("copy");
    area.value = saved;
  }
}

function download(text, name, type) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([text], { type }));
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
}

$("copy-svg").addEventListener("click", () => { const e = exportData(); if (e) copyText(e.svg); });
$("download-svg").addEventListener("click", () => { const e = exportData(); if (e) download(e.svg, e.name + ".svg", "image/svg+xml"); });
$("copy-json").addEventListener("click", () => { const e = exportData(); if (e) copyText(JSON.stringify(e.json, null, 2)); });
$("download-json").addEventListener("click", () => {
  const e = exportData();
  if (e) download(JSON.stringify(e.json, null, 2), e.name + ".json", "application/json");
});

function shellQuote(s) { return "'" + s.replace(/'/g, "'\\''") + "'"; }

function updateCurl() {
  const base = window.location.origin;
  let cmd = "";
  if (model.lastExport === "sketch" && model.sketch && model.sketchFile) {
    const query = sketchQuery();
    cmd = `curl -s ${shellQuote(base + "/v1/vectorize?" + query)} -F image=@${shellQuote(model.sketchFile.name || "sketch.png")}`;
  } else if (model.request) {
    const body = { ...model.request };
    delete body.state; // the warm start is an optimisation, not part of the curve
    cmd = `curl -s ${base}/v1/curves -H 'content-type: application/json' -d ${shellQuote(JSON.stringify(body))}`;
  }
  $("curl").value = cmd;
}

window.kcurvePlayground = {
  model,
  solveCount: () => solveCount,
  // settled: no request in flight or queued, and the last answer is for the points shown
  settled: () => !inflight && !pending && (model.request ? model.request.points.length === model.points.length : true),
};
render();
