// passive3d viewer page: two discs steer the light and the viewpoint; the
// server renders target and display images per request (see docs/viewer.md).
"use strict";

const state = {
  lx: 0, ly: 0, vx: 0, vy: 0,
  light: "collimated", h_mm: 100, size_deg: 1, radius_mm: 0.5,
  optics: "paraxial", exposure: 1,
};
const SIDES = ["target", "display"];
let info = null;
let seq = 0;                        // increases with every state change
const busy = { target: false, display: false };
const inflight = { target: null, display: null };  // quality of the request in flight, or null
const generation = { target: 0, display: 0 };     // which request owns the side's busy flag
const wanted = { target: null, display: null };  // quality wanted next, or null
// this page's token: the server drops or cancels this page's older renders of a side when a newer one comes
const client = "p" + Math.random().toString(36).slice(2, 12);
const drawnSeq = { target: -1, display: -1 };
const stats = { updates: 0, times: [], lastMs: 0, errors: 0 };
let dragging = false;

// Expose for tests and for the curious.
window.viewer = { state, stats, drawnSeq, get seq() { return seq; },
                  idle: () => !busy.target && !busy.display && !wanted.target && !wanted.display };

function $(id) { return document.getElementById(id); }
function range() { return info ? 1.5 * info.display.angular_range : 0.06; }

function query(side, quality) {
  const p = new URLSearchParams({
    side, quality, seq: String(seq), client,
    lx: state.lx.toFixed(6), ly: state.ly.toFixed(6),
    vx: state.vx.toFixed(6), vy: state.vy.toFixed(6),
    light: state.light, optics: state.optics,
    exposure: state.exposure.toFixed(4),
  });
  if (state.light === "point") { p.set("h_mm", state.h_mm.toFixed(3)); p.set("radius_mm", String(state.radius_mm)); }
  else { p.set("size_deg", state.size_deg.toFixed(3)); }
  return "/api/render.png?" + p.toString();
}

function request(side, quality) {
  // a draft waits for the request in flight, except a fine one: that is replaced at once (the
  // server cancels it, as this page's older render of the side) so dragging never waits for it
  if (busy[side] && inflight[side] !== "fine") {
    wanted[side] = (wanted[side] === "draft" && quality === "draft") ? "draft" : quality; return;
  }
  busy[side] = true;
  inflight[side] = quality;
  wanted[side] = null;
  const gen = ++generation[side];
  const mySeq = seq;
  const t0 = performance.now();
  $("status").textContent = "rendering";
  fetch(query(side, quality)).then(async (r) => {
    if (r.status === 409 && r.headers.get("X-Superseded")) return;  // replaced by a newer request
    if (r.status === 503) {  // the render queue is full: ask again after Retry-After, unless replaced
      const wait = 1000 * (+(r.headers.get("Retry-After") || 1));
      await new Promise((res) => setTimeout(res, wait));
      if (gen === generation[side] && !wanted[side]) wanted[side] = quality;
      return;
    }
    if (!r.ok) { throw new Error(await r.text()); }
    const blob = await r.blob();
    if (mySeq < drawnSeq[side]) return;  // a newer image is on screen already
    const img = $("img-" + side);
    const old = img.dataset.url;
    img.dataset.url = URL.createObjectURL(blob);
    await new Promise((res) => { img.onload = res; img.onerror = res; img.src = img.dataset.url; });
    if (old) URL.revokeObjectURL(old);
    img.dataset.seq = String(mySeq);
    img.dataset.quality = quality;
    img.dataset.cache = r.headers.get("X-Ray-Cache") || "";
    drawnSeq[side] = mySeq;
    stats.lastMs = performance.now() - t0;
    stats.updates += 1;
    stats.times.push(performance.now());
    $("ms").textContent = (r.headers.get("X-Render-Ms") || "?");
  }).catch((e) => {
    stats.errors += 1;
    $("status").textContent = "error: " + String(e.message || e).slice(0, 200);
  }).finally(() => {
    if (gen !== generation[side]) return;  // a newer request owns this side now
    busy[side] = false;
    inflight[side] = null;
    if (wanted[side]) { request(side, wanted[side]); }
    else if (!busy.target && !busy.display) {
      if (!$("status").textContent.startsWith("error")) $("status").textContent = "idle";
    }
  });
}

function update(quality) {
  seq += 1;
  for (const s of SIDES) request(s, quality);
  drawDiscs();
  readouts();
}

function rate() {
  const now = performance.now();
  stats.times = stats.times.filter((t) => now - t < 2000);
  // one update = a new pair of images (target and display)
  $("rate").textContent = (stats.times.length / 2 / 2).toFixed(1);
}
setInterval(rate, 500);

// -- discs --------------------------------------------------------------
function drawDisc(canvas, x, y, colour) {
  const c = canvas.getContext("2d");
  const w = canvas.width, r = w / 2 - 4, o = w / 2;
  c.clearRect(0, 0, w, w);
  c.strokeStyle = "#445"; c.lineWidth = 1;
  c.beginPath(); c.arc(o, o, r, 0, 2 * Math.PI); c.stroke();
  c.beginPath(); c.moveTo(o - r, o); c.lineTo(o + r, o); c.moveTo(o, o - r); c.lineTo(o, o + r); c.stroke();
  if (info) {
    c.setLineDash([4, 4]); c.strokeStyle = "#7a8";
    c.beginPath(); c.arc(o, o, r * info.display.angular_range / range(), 0, 2 * Math.PI); c.stroke();
    c.setLineDash([]);
  }
  const px = o + (x / range()) * r, py = o + (y / range()) * r;
  c.fillStyle = colour; c.beginPath(); c.arc(px, py, 7, 0, 2 * Math.PI); c.fill();
}
function drawDiscs() {
  drawDisc($("disc-light"), state.lx, state.ly, "#f90");
  drawDisc($("disc-view"), state.vx, state.vy, "#4af");
}
function readouts() {
  $("light-readout").textContent = `(${state.lx.toFixed(4)}, ${state.ly.toFixed(4)})`;
  $("view-readout").textContent = `(${state.vx.toFixed(4)}, ${state.vy.toFixed(4)})`;
  $("height-out").textContent = state.h_mm.toFixed(1) + " mm";
  $("size-out").textContent = state.size_deg.toFixed(1) + " deg";
  $("exposure-out").textContent = "x" + state.exposure.toFixed(2);
  $("height-row").classList.toggle("disabled", state.light !== "point");
}

function bindDisc(canvas, kx, ky) {
  function set(ev) {
    const b = canvas.getBoundingClientRect();
    const r = b.width / 2 - 4;
    let x = (ev.clientX - b.left - b.width / 2) / r, y = (ev.clientY - b.top - b.height / 2) / r;
    const n = Math.hypot(x, y);
    if (n > 1) { x /= n; y /= n; }
    state[kx] = x * range(); state[ky] = y * range();
  }
  canvas.addEventListener("pointerdown", (ev) => {
    canvas.setPointerCapture(ev.pointerId); dragging = true; set(ev); update("draft");
  });
  canvas.addEventListener("pointermove", (ev) => { if (dragging) { set(ev); update("draft"); } });
  const end = () => { if (dragging) { dragging = false; update("fine"); } };
  canvas.addEventListener("pointerup", end);
  canvas.addEventListener("pointercancel", end);
  canvas.addEventListener("keydown", (ev) => {
    const step = 0.1 * (info ? info.display.angular_range : 0.04);
    const d = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] }[ev.key];
    if (!d) return;
    ev.preventDefault();
    state[kx] = Math.max(-range(), Math.min(range(), state[kx] + d[0]));
    state[ky] = Math.max(-range(), Math.min(range(), state[ky] + d[1]));
    update("fine");
  });
}

// -- controls -----------------------------------------------------------
function heightFromSlider(v) { return 5 * Math.pow(100, v / 1000); }  // 5 mm .. 500 mm, log scale

function bindControls() {
  document.querySelectorAll('input[name="light"]').forEach((el) =>
    el.addEventListener("change", () => { state.light = el.value; update("fine"); }));
  document.querySelectorAll('input[name="optics"]').forEach((el) =>
    el.addEventListener("change", () => { state.optics = el.value; update("fine"); }));
  $("height").addEventListener("input", () => { state.h_mm = heightFromSlider(+$("height").value); update("draft"); });
  $("height").addEventListener("change", () => update("fine"));
  $("size").addEventListener("input", () => { state.size_deg = +$("size").value; update("draft"); });
  $("size").addEventListener("change", () => update("fine"));
  $("exposure").addEventListener("input", () => { state.exposure = Math.pow(10, +$("exposure").value); update("draft"); });
  $("exposure").addEventListener("change", () => update("fine"));
}

function loadPanels() {
  for (const layer of ["front", "back"]) {
    for (const axis of ["x", "y"]) $(`slope-${layer}-${axis}`).src = `/api/slopes.png?layer=${layer}&axis=${axis}`;
    fetch(`/api/frame.png?layer=${layer}`).then(async (r) => {
      if (r.ok) { $(`frame-${layer}`).src = URL.createObjectURL(await r.blob()); }
      else { $(`frame-${layer}`).remove(); $(`frame-${layer}-msg`).textContent = await r.text(); }
    });
  }
}

function describe() {
  const d = info.display, s = info.scene;
  $("design-name").textContent = info.name;
  $("design-info").textContent =
    `${s.name}: ${s.description} · method ${info.method} · D = ${(d.layer_distance_m * 1e3).toFixed(1)} mm · ` +
    `Ω_M = ${d.angular_range.toFixed(4)} · S_M = ${d.slope_bound.toFixed(4)} · ` +
    `${info.image.shape[1]}×${info.image.shape[0]} dots of ${(s.dot_size_m * 1e6).toFixed(0)} µm`;
  if (info.slope_report) {
    const r = info.slope_report;
    $("slope-summary").textContent = r.summary || JSON.stringify(r);
  }
  const [ny, nx] = info.image.shape;
  for (const side of SIDES) { const img = $("img-" + side); img.width = nx * 3; img.height = ny * 3; img.style.width = nx * 3 + "px"; img.style.height = ny * 3 + "px"; }
}

async function start() {
  const r = await fetch("/api/info");
  info = await r.json();
  state.h_mm = heightFromSlider(+$("height").value);
  describe();
  bindDisc($("disc-light"), "lx", "ly");
  bindDisc($("disc-view"), "vx", "vy");
  bindControls();
  loadPanels();
  update("fine");
}
start();
