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
let designs = { designs: [], current: null, switchable: false };
let design = null;                  // the design file shown (folder viewers only), else null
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
const rangeState = { check: null, seq: -1, busy: false, pending: false };
window.viewer = { state, stats, drawnSeq, rangeState, get seq() { return seq; }, get design() { return design; },
                  get info() { return info; }, applyPreset: (n) => preset(n), switchDesign: (n) => switchDesign(n),
                  idle: () => !busy.target && !busy.display && !wanted.target && !wanted.display
                    && !rangeState.busy && !rangeState.pending };

function $(id) { return document.getElementById(id); }
function range() { return info ? 1.5 * info.display.angular_range : 0.06; }
function omega() { return info ? info.range.omega_m : 0.04; }
function deg(t) { return Math.atan(t) * 180 / Math.PI; }
// a tangent and its angle, e.g. "+0.0100 (+0.57°)"
function tanDeg(t) { const s = (v, n) => (v >= 0 ? "+" : "\u2212") + Math.abs(v).toFixed(n); return `${s(t, 4)} (${s(deg(t), 2)}°)`; }
function withDesign(p) { if (design) p.set("design", design); return p; }
function lightParams() {
  const p = new URLSearchParams({
    lx: state.lx.toFixed(6), ly: state.ly.toFixed(6), vx: state.vx.toFixed(6), vy: state.vy.toFixed(6), light: state.light,
  });
  if (state.light === "point") p.set("h_mm", state.h_mm.toFixed(3));
  return withDesign(p);
}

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
  return "/api/render.png?" + withDesign(p).toString();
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
    img.dataset.range = r.headers.get("X-Range") || "";
    scaleBar($("bar-" + side), info.image.shape[1] * info.image.pitch_m[1] * 1e3, img.clientWidth);
    const dl = $("dl-" + side);
    dl.href = img.dataset.url;
    dl.download = `${stem()}-${side}-l${state.lx.toFixed(4)}_${state.ly.toFixed(4)}-v${state.vx.toFixed(4)}_${state.vy.toFixed(4)}.png`;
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
  checkRange();
  drawDiscs();
  readouts();
  saveHash();
}

// -- the display's range: the server's check, shown as text above the images --------
function checkRange() {
  if (rangeState.busy) { rangeState.pending = true; return; }
  rangeState.busy = true; rangeState.pending = false;
  const mySeq = seq;
  fetch("/api/range.json?" + lightParams().toString()).then(async (r) => {
    if (!r.ok) throw new Error(await r.text());
    const c = await r.json();
    if (mySeq < rangeState.seq) return;
    rangeState.check = c; rangeState.seq = mySeq;
    const box = $("range-warning");
    box.replaceChildren(...c.messages.map((m) => { const e = document.createElement("p"); e.textContent = "\u26a0 " + m; return e; }));
    box.hidden = c.ok;
  }).catch((e) => { $("status").textContent = "error: " + String(e.message || e).slice(0, 200); })
    .finally(() => { rangeState.busy = false; if (rangeState.pending) checkRange(); });
}

// -- the state in the page's address (#lx=...&design=...) --------------------------
const HASH_NUMBERS = ["lx", "ly", "vx", "vy", "h_mm", "size_deg", "exposure"];
function saveHash() {
  const p = new URLSearchParams();
  for (const k of HASH_NUMBERS) p.set(k, String(+state[k].toFixed(6)));
  p.set("light", state.light); p.set("optics", state.optics);
  if (design) p.set("design", design);
  history.replaceState(null, "", "#" + p.toString());
}
function readHash() {
  const p = new URLSearchParams(location.hash.slice(1));
  const lim = { lx: range(), ly: range(), vx: range(), vy: range(), h_mm: [5, 500], size_deg: [0.1, 5], exposure: [1e-3, 1e3] };
  for (const k of HASH_NUMBERS) {
    if (!p.has(k)) continue;
    const v = Number(p.get(k));
    if (!Number.isFinite(v)) continue;
    const [lo, hi] = Array.isArray(lim[k]) ? lim[k] : [-lim[k], lim[k]];
    state[k] = Math.max(lo, Math.min(hi, v));
  }
  if (["collimated", "point"].includes(p.get("light"))) state.light = p.get("light");
  if (["paraxial", "exact"].includes(p.get("optics"))) state.optics = p.get("optics");
  return p.get("design");
}
function syncControls() {
  document.querySelectorAll('input[name="light"]').forEach((el) => { el.checked = el.value === state.light; });
  document.querySelectorAll('input[name="optics"]').forEach((el) => { el.checked = el.value === state.optics; });
  $("height").value = String(Math.round(1000 * Math.log(state.h_mm / 5) / Math.log(100)));
  $("size").value = String(state.size_deg);
  $("exposure").value = String(Math.log10(state.exposure));
}

// -- presets ------------------------------------------------------------
function clampDisc(k) { state[k] = Math.max(-range(), Math.min(range(), state[k])); }
function preset(name) {
  const om = omega();
  if (name === "mirror") {          // the mirror direction of the light: a flat mirror is bright at v = -l
    state.vx = -state.lx; state.vy = -state.ly;
  } else if (name === "grazing") {  // the most oblique collimated light the design supports, along the light's azimuth
    const n = Math.max(Math.abs(state.lx), Math.abs(state.ly));
    const [ux, uy] = n > 1e-9 ? [state.lx / n, state.ly / n] : [1, 0];
    state.light = "collimated"; state.lx = 0.98 * om * ux; state.ly = 0.98 * om * uy;
  } else if (name === "overhead") { // above the centre, at the lowest height whose light reaches every pixel within Omega_M
    const [l, r, t, b] = info.image.extent_m, [py, px] = info.image.pitch_m;
    const reach = Math.max(Math.abs(l + px / 2), Math.abs(r - px / 2), Math.abs(t + py / 2), Math.abs(b - py / 2));
    state.light = "point"; state.lx = 0; state.ly = 0;
    state.h_mm = Math.max(5, Math.min(500, 1e3 * reach / om * 1.001));
  } else if (name === "headon") {
    state.light = "collimated"; state.lx = 0; state.ly = 0; state.vx = 0; state.vy = 0;
  } else return;
  for (const k of ["lx", "ly", "vx", "vy"]) clampDisc(k);
  syncControls();
  update("fine");
}

// -- scale bars and the slope colourbar --------------------------------
function niceLength(maxMm) {
  const steps = [0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100];
  let best = steps[0];
  for (const s of steps) if (s <= maxMm) best = s;
  return best;
}
// a bar of a round length in mm over at most a quarter of an image `widthMm` wide shown `widthPx` wide
function scaleBar(el, widthMm, widthPx) {
  if (!el || !(widthPx > 0)) return;
  const mm = niceLength(widthMm / 4), px = (mm / widthMm) * widthPx;
  el.replaceChildren();
  const bar = document.createElement("span"); bar.className = "bar"; bar.style.width = px.toFixed(1) + "px";
  const lab = document.createElement("span"); lab.className = "label"; lab.textContent = `${mm} mm`;
  el.append(bar, lab);
  el.dataset.mm = String(mm); el.dataset.px = px.toFixed(2);
}
function imageBars() {
  const [ny, nx] = info.image.shape, [py, px] = info.image.pitch_m;
  for (const side of SIDES) scaleBar($("bar-" + side), nx * px * 1e3, $("img-" + side).clientWidth);
}
function layerBar(img) {
  const w = info.layer.size_m[1] * 1e3;
  const go = () => scaleBar(img.parentElement.querySelector(".scalebar"), w, img.clientWidth);
  if (img.complete && img.naturalWidth) go(); else img.addEventListener("load", go, { once: true });
}
function colourbar() {
  const m = info.slope_map;
  $("colourbar").style.background = `linear-gradient(to right, ${m.palette.join(", ")})`;
  $("cb-bounds").textContent = `front layer: B = 2 S_M = ${tanDeg(m.bounds.front)}; back layer: B = S_M = ${tanDeg(m.bounds.back)}`;
  $("cb-over").style.background = m.over_colour;
}
function stem() { return (info ? info.name : "design").replace(/\.npz$/, "").replace(/[^A-Za-z0-9._-]/g, "_"); }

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
  if (info) {  // the range: tangents within +-Omega_M in x and in y
    const h = r * omega() / range();
    c.setLineDash([4, 4]); c.strokeStyle = "#7a8";
    c.strokeRect(o - h, o - h, 2 * h, 2 * h);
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
  const what = state.light === "point" ? "position/H" : "tangent";
  $("light-readout").textContent = `${what} x ${tanDeg(state.lx)}, y ${tanDeg(state.ly)}`;
  $("view-readout").textContent = `tangent x ${tanDeg(state.vx)}, y ${tanDeg(state.vy)}`;
  $("height-out").textContent = state.h_mm.toFixed(1) + " mm";
  $("size-out").textContent = state.size_deg.toFixed(1) + "°";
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
  for (const n of ["mirror", "grazing", "overhead", "headon"]) $("preset-" + n).addEventListener("click", () => preset(n));
  $("design-select").addEventListener("change", () => switchDesign($("design-select").value));
  $("height").addEventListener("input", () => { state.h_mm = heightFromSlider(+$("height").value); update("draft"); });
  $("height").addEventListener("change", () => update("fine"));
  $("size").addEventListener("input", () => { state.size_deg = +$("size").value; update("draft"); });
  $("size").addEventListener("change", () => update("fine"));
  $("exposure").addEventListener("input", () => { state.exposure = Math.pow(10, +$("exposure").value); update("draft"); });
  $("exposure").addEventListener("change", () => update("fine"));
}

function loadPanels() {
  const q = (o) => withDesign(new URLSearchParams(o)).toString();
  for (const layer of ["front", "back"]) {
    for (const axis of ["x", "y"]) {
      const img = $(`slope-${layer}-${axis}`);
      img.src = `/api/slopes.png?${q({ layer, axis })}`;
      layerBar(img);
    }
    const img = $(`frame-${layer}`), msg = $(`frame-${layer}-msg`), dl = $(`dl-frame-${layer}`);
    msg.textContent = ""; img.hidden = false; dl.removeAttribute("href");
    fetch(`/api/frame.png?${q({ layer })}`).then(async (r) => {
      if (r.ok) {
        img.src = URL.createObjectURL(await r.blob());
        layerBar(img);
        dl.href = `/api/frame.png?${q({ layer, download: "1" })}`;
        dl.download = `${stem()}-${layer}-slm.png`;
      } else { img.hidden = true; img.removeAttribute("src"); msg.textContent = await r.text(); }
    });
  }
}

function describe() {
  const d = info.display, s = info.scene;
  $("design-name").textContent = info.name;
  $("design-info").textContent =
    `${s.name}: ${s.description} · method ${info.method} · D = ${(d.layer_distance_m * 1e3).toFixed(1)} mm · ` +
    `Ω_M = ${d.angular_range.toFixed(4)} (${deg(d.angular_range).toFixed(2)}°) · ` +
    `S_M = ${d.slope_bound.toFixed(4)} (${deg(d.slope_bound).toFixed(2)}°) · ` +
    `${info.image.shape[1]}×${info.image.shape[0]} dots of ${(s.dot_size_m * 1e6).toFixed(0)} µm`;
  if (info.slope_report) {
    const r = info.slope_report;
    $("slope-summary").textContent = r.summary || JSON.stringify(r);
  }
  const [ny, nx] = info.image.shape;
  for (const side of SIDES) { const img = $("img-" + side); img.width = nx * 3; img.height = ny * 3; img.style.width = nx * 3 + "px"; img.style.height = ny * 3 + "px"; }
  imageBars();
  colourbar();
}

async function loadInfo() {
  const r = await fetch("/api/info?" + withDesign(new URLSearchParams()).toString());
  if (!r.ok) throw new Error(await r.text());
  info = await r.json();
  describe();
}

function showError(e) { $("status").textContent = "error: " + String(e.message || e).trim().slice(0, 200); }

async function switchDesign(name) {
  if (!designs.switchable || !designs.designs.includes(name)) return;
  const before = design;
  design = name;
  try { await loadInfo(); } catch (e) {  // a file that does not load: say so, stay on the design shown
    design = before; $("design-select").value = before; showError(e); return;
  }
  $("design-select").value = name;
  for (const s of SIDES) { drawnSeq[s] = -1; $("dl-" + s).removeAttribute("href"); }
  for (const k of ["lx", "ly", "vx", "vy"]) clampDisc(k);
  loadPanels();
  update("fine");
}

async function start() {
  designs = await (await fetch("/api/designs")).json();
  state.h_mm = heightFromSlider(+$("height").value);
  const wantedDesign = readHash();
  if (designs.switchable) {
    design = designs.designs.includes(wantedDesign) ? wantedDesign : designs.current;
    const sel = $("design-select");
    sel.replaceChildren(...designs.designs.map((n) => { const o = document.createElement("option"); o.value = n; o.textContent = n; return o; }));
    sel.value = design;
    $("design-pick").hidden = false;
  }
  let loaded = true;
  try { await loadInfo(); } catch (e) {  // say why; with a folder the menu still switches to another design
    loaded = false;
    $("design-info").textContent = String(e.message || e).trim().slice(0, 300);
    showError(e);
  }
  if (loaded) readHash();  // once more: the tangents' limits come with the design's range
  syncControls();
  bindDisc($("disc-light"), "lx", "ly");
  bindDisc($("disc-view"), "vx", "vy");
  bindControls();
  if (!loaded) return;
  loadPanels();
  update("fine");
}
start();
