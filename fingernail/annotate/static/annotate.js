// fingernail-annotate: click the finger and nail contours of a session's images.
// Image coordinates are those of the data contract: (x, y) with pixel centres at integers,
// so pixel (0, 0) covers [-0.5, 0.5]²; the view maps them to canvas CSS pixels by
// screen = (x + 0.5) · scale + offset.
"use strict";

const COLORS = { finger: "#ff9f1a", nail: "#1ad1ff", lmFinger: "#ffe14d", lmNail: "#ff4dd2" };
const HIT_PX = 7;        // a press within this many screen px of a point grabs it (if it drags)
const DRAG_PX = 4;       // a press that moves further than this drags (a point) or pans instead of clicking
const PREVIEW_DELAY_MS = 120;
const MIN_POINTS = 4;

const $ = (id) => document.getElementById(id);
const canvas = $("canvas");
const ctx = canvas.getContext("2d");

const app = {
  session: null,         // /api/session
  index: -1,             // current image
  drafts: new Map(),     // image name -> draft
  image: null,           // the current HTMLImageElement
  view: { scale: 1, ox: 0, oy: 0 },
  press: null,           // current mouse gesture
  previewSeq: 0,
  previewTimer: null,
  ready: false,
};

function newDraft(saved) {
  return {
    finger: saved ? saved.finger.map((p) => p.slice()) : [],
    nail: saved ? saved.nail.map((p) => p.slice()) : [],
    active: saved ? "nail" : "finger",
    undo: [],
    preview: null,
    messages: [],
    dirty: false,
  };
}

const current = () => app.session.images[app.index];
const draft = () => app.drafts.get(current().name);

// ------------------------------------------------------------------------------ view

function resizeCanvas() {
  const r = canvas.getBoundingClientRect();
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.round(r.width * dpr);
  canvas.height = Math.round(r.height * dpr);
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  render();
}

function fit() {
  if (!app.session) return;
  const r = canvas.getBoundingClientRect();
  const [w, h] = app.session.size;
  const s = Math.min(r.width / w, r.height / h) * 0.96;
  app.view = { scale: s, ox: (r.width - w * s) / 2, oy: (r.height - h * s) / 2 };
  render();
}

function zoomAt(factor, sx, sy) {
  const v = app.view;
  const s = Math.min(64, Math.max(0.1, v.scale * factor));
  const f = s / v.scale;
  app.view = { scale: s, ox: sx - (sx - v.ox) * f, oy: sy - (sy - v.oy) * f };
  render();
}

function zoomCentre(factor) {
  const r = canvas.getBoundingClientRect();
  zoomAt(factor, r.width / 2, r.height / 2);
}

const toScreen = ([x, y]) => [(x + 0.5) * app.view.scale + app.view.ox, (y + 0.5) * app.view.scale + app.view.oy];
const toImage = (sx, sy) => [(sx - app.view.ox) / app.view.scale - 0.5, (sy - app.view.oy) / app.view.scale - 0.5];

function eventPos(e) {
  const r = canvas.getBoundingClientRect();
  return [e.clientX - r.left, e.clientY - r.top];
}

// ------------------------------------------------------------------------------ drawing

function polyline(points, closed, color, width, radius) {
  if (!points.length) return;
  ctx.strokeStyle = color;
  ctx.lineWidth = width;
  ctx.beginPath();
  points.forEach((p, i) => {
    const [sx, sy] = toScreen(p);
    if (i === 0) ctx.moveTo(sx, sy); else ctx.lineTo(sx, sy);
  });
  if (closed && points.length > 2) ctx.closePath();
  ctx.stroke();
  ctx.fillStyle = color;
  for (const p of points) {
    const [sx, sy] = toScreen(p);
    ctx.beginPath();
    ctx.arc(sx, sy, radius, 0, 2 * Math.PI);
    ctx.fill();
  }
}

function render() {
  const r = canvas.getBoundingClientRect();
  ctx.clearRect(0, 0, r.width, r.height);
  if (!app.image || !app.session) return;
  const [w, h] = app.session.size;
  const v = app.view;
  ctx.imageSmoothingEnabled = v.scale < 2; // show the pixels when zoomed in
  ctx.drawImage(app.image, v.ox, v.oy, w * v.scale, h * v.scale);
  const d = draft();
  ctx.globalAlpha = 0.75; // the clicks under the landmarks: the landmarks are what the workflow uses
  for (const which of ["finger", "nail"]) {
    const active = d.active === which;
    polyline(d[which], which === "nail", COLORS[which], active ? 1.5 : 1, active ? 4.5 : 3.5);
  }
  ctx.globalAlpha = 1;
  const lm = d.preview;
  if (lm && lm.finger) {
    polyline(lm.finger, false, COLORS.lmFinger, 1, 2.2);
    polyline(lm.nail, true, COLORS.lmNail, 1, 2.2);
  }
  const pts = d[d.active];
  if (pts.length) { // ring the active contour's last point: the next click follows it
    const [sx, sy] = toScreen(pts[pts.length - 1]);
    ctx.strokeStyle = "#ffffff";
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.arc(sx, sy, 7, 0, 2 * Math.PI);
    ctx.stroke();
  }
}

// ------------------------------------------------------------------------------ panels

function showStatus() {
  const d = draft();
  const e = current();
  $("mode-finger").classList.toggle("active", d.active === "finger");
  $("mode-nail").classList.toggle("active", d.active === "nail");
  const what = d.active === "finger"
    ? "clicking the <b>finger</b> contour (open, around the outside edge); Enter when done"
    : "clicking the <b>nail</b> contour (closed, along the nail edge inside the free margin)";
  $("status").innerHTML = `finger: ${d.finger.length} point(s) · nail: ${d.nail.length} point(s)<br>${what}`;
  $("image-title").textContent = `${e.name}  (${app.index + 1} of ${app.session.images.length})  ${e.why}`
    + (d.dirty ? "  · unsaved" : e.annotated ? "  · saved" : "");
  const ul = $("messages");
  ul.replaceChildren(...d.messages.map((m) => {
    const li = document.createElement("li");
    li.className = m.level;
    li.textContent = m.text;
    return li;
  }));
  ul.dataset.ok = d.preview && d.preview.ok ? "true" : "false";
  showList();
}

function showList() {
  const ul = $("images");
  ul.replaceChildren(...app.session.images.map((e, i) => {
    const li = document.createElement("li");
    const d = app.drafts.get(e.name);
    li.className = [i === app.index ? "current" : "", e.annotated ? "annotated" : "",
      d && d.dirty ? "dirty" : ""].join(" ");
    li.dataset.name = e.name;
    li.innerHTML = `<span class="mark"></span><span>${e.name}</span>`;
    li.title = e.why;
    li.addEventListener("click", () => goTo(i));
    return li;
  }));
}

// ------------------------------------------------------------------------------ editing

function changed() {
  const d = draft();
  d.dirty = true;
  d.preview = null;
  render();
  showStatus();
  schedulePreview();
}

function addPoint(p) {
  const d = draft();
  d[d.active].push(p);
  d.undo.push({ kind: "add", contour: d.active });
  changed();
}

function deletePoint(contour, i) {
  const d = draft();
  const [p] = d[contour].splice(i, 1);
  d.undo.push({ kind: "delete", contour, index: i, point: p });
  changed();
}

function setActive(which, record = true) {
  const d = draft();
  if (d.active === which) return;
  if (record) d.undo.push({ kind: "mode", from: d.active });
  d.active = which;
  render();
  showStatus();
}

function undo() {
  const d = draft();
  const op = d.undo.pop();
  if (!op) return;
  if (op.kind === "add") d[op.contour].pop();
  else if (op.kind === "delete") d[op.contour].splice(op.index, 0, op.point);
  else if (op.kind === "move") d[op.contour][op.index] = op.from;
  else if (op.kind === "clear") d[op.contour] = op.points;
  else if (op.kind === "mode") { d.active = op.from; render(); showStatus(); return; }
  changed();
}

function clearActive() {
  const d = draft();
  if (!d[d.active].length) return;
  d.undo.push({ kind: "clear", contour: d.active, points: d[d.active] });
  d[d.active] = [];
  changed();
}

function finishContour() {
  const d = draft();
  if (d.active === "finger") {
    if (d.finger.length < MIN_POINTS) {
      d.messages = [{ level: "error", text: `the finger contour needs at least ${MIN_POINTS} points` }];
      showStatus();
      return;
    }
    setActive("nail");
  }
}

function hit(sx, sy) {
  const d = draft();
  let best = null;
  for (const contour of [d.active, d.active === "finger" ? "nail" : "finger"]) {
    d[contour].forEach((p, i) => {
      const [px, py] = toScreen(p);
      const dist = Math.hypot(px - sx, py - sy);
      if (dist <= HIT_PX && (!best || dist < best.dist)) best = { contour, index: i, dist };
    });
    if (best) return best; // the active contour's points win over the other's
  }
  return best;
}

// ------------------------------------------------------------------------------ server

async function api(path, body) {
  const opts = body === undefined ? {} : {
    method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
  };
  const r = await fetch(path, opts);
  const data = await r.json();
  if (!r.ok && !(data && data.messages)) throw new Error(`${path}: HTTP ${r.status}`);
  return data;
}

function schedulePreview() {
  clearTimeout(app.previewTimer);
  app.previewTimer = setTimeout(preview, PREVIEW_DELAY_MS);
}

async function preview() {
  const name = current().name;
  const d = draft();
  const seq = ++app.previewSeq;
  $("messages").dataset.pending = "true";
  const res = await api("/api/preview", { image: name, finger: d.finger, nail: d.nail });
  if (seq !== app.previewSeq) return; // a newer edit is on its way
  $("messages").dataset.pending = "false";
  d.preview = res;
  d.messages = res.messages;
  if (current().name === name) { render(); showStatus(); }
}

// saves the current image through the server: its clicks, or that the finger is not in view
async function saveAs(path, body, onSaved) {
  const e = current();
  const d = draft();
  const annotator = $("annotator").value.trim();
  localStorage.setItem("fingernail.annotator", annotator);
  clearTimeout(app.previewTimer);
  ++app.previewSeq;
  const res = await api(path, { image: e.name, annotator, ...body });
  d.preview = res;
  d.messages = res.messages;
  if (res.ok && res.saved) {
    e.annotated = true;
    d.dirty = false;
    if (onSaved) onSaved(d);
    $("view").dataset.saved = e.name;
  }
  render();
  showStatus();
}

function save() {
  const d = draft();
  return saveAs("/api/save", { finger: d.finger, nail: d.nail });
}

function saveNotInView() {
  return saveAs("/api/not_in_view", {}, (d) => { d.finger = []; d.nail = []; });
}

// ------------------------------------------------------------------------------ navigation

async function goTo(i) {
  if (i < 0 || i >= app.session.images.length || i === app.index) return;
  app.ready = false;
  $("view").dataset.ready = "false";
  app.index = i;
  const e = current();
  if (!app.drafts.has(e.name)) {
    const saved = e.annotated ? await api(`/api/annotation/${e.name}`) : null;
    app.drafts.set(e.name, newDraft(saved && saved.finger ? saved : null));
  }
  const img = new Image();
  img.src = `/api/image/${e.name}`;
  await img.decode();
  if (current().name !== e.name) return; // moved on while loading
  app.image = img;
  fit();
  showStatus();
  if (draft().finger.length || draft().nail.length) preview();
  app.ready = true;
  $("view").dataset.ready = "true";
  $("view").dataset.image = e.name;
}

// ------------------------------------------------------------------------------ input

canvas.addEventListener("contextmenu", (e) => e.preventDefault());

canvas.addEventListener("mousedown", (e) => {
  if (!app.ready) return;
  const [sx, sy] = eventPos(e);
  if (e.button !== 0) { // middle or right button: pan
    app.press = { kind: "pan", sx, sy, ox: app.view.ox, oy: app.view.oy };
    return;
  }
  const h = hit(sx, sy);
  if (h && e.shiftKey) { deletePoint(h.contour, h.index); app.press = null; return; }
  if (h) {
    const d = draft();
    app.press = { kind: "point", contour: h.contour, index: h.index, from: d[h.contour][h.index].slice(),
      sx, sy, moved: false };
    return;
  }
  app.press = { kind: "click", sx, sy, ox: app.view.ox, oy: app.view.oy };
});

window.addEventListener("mousemove", (e) => {
  const [sx, sy] = eventPos(e);
  if (app.session && app.ready) {
    const [x, y] = toImage(sx, sy);
    $("cursor").textContent = `cursor x ${x.toFixed(1)}, y ${y.toFixed(1)} px · zoom ${app.view.scale.toFixed(2)}×`;
  }
  const p = app.press;
  if (!p) return;
  if (p.kind === "click" && Math.hypot(sx - p.sx, sy - p.sy) > DRAG_PX) p.kind = "pan";
  if (p.kind === "pan") {
    app.view.ox = p.ox + sx - p.sx;
    app.view.oy = p.oy + sy - p.sy;
    render();
  } else if (p.kind === "point" && (p.moved || Math.hypot(sx - p.sx, sy - p.sy) > DRAG_PX)) {
    draft()[p.contour][p.index] = toImage(sx, sy);
    p.moved = true;
    render();
  }
});

window.addEventListener("mouseup", (e) => {
  const p = app.press;
  app.press = null;
  if (!p) return;
  const [sx, sy] = eventPos(e);
  if (p.kind === "click" || (p.kind === "point" && !p.moved)) {
    // a press on a point that does not drag it is a click: points may be clicked close together
    addPoint(toImage(sx, sy));
  } else if (p.kind === "point" && p.moved) {
    const d = draft();
    d[p.contour][p.index] = toImage(sx, sy);
    d.undo.push({ kind: "move", contour: p.contour, index: p.index, from: p.from });
    changed();
  }
});

canvas.addEventListener("wheel", (e) => {
  e.preventDefault();
  const [sx, sy] = eventPos(e);
  zoomAt(Math.pow(1.15, -e.deltaY / 100), sx, sy);
}, { passive: false });

document.addEventListener("keydown", (e) => {
  if (!app.session || e.target.tagName === "INPUT") {
    if (e.key === "Enter" && e.target.tagName === "INPUT") e.target.blur();
    return;
  }
  const k = e.key;
  const ctrl = e.ctrlKey || e.metaKey;
  let done = true;
  if ((ctrl && k.toLowerCase() === "z") || (!ctrl && k === "u")) undo();
  else if ((ctrl && k.toLowerCase() === "s") || (!ctrl && k === "s")) save();
  else if (!ctrl && k === "v") saveNotInView();
  else if (k === "n" || k === "ArrowRight") goTo(app.index + 1);
  else if (k === "p" || k === "ArrowLeft") goTo(app.index - 1);
  else if (k === "Enter") finishContour();
  else if (k === "Tab") setActive(draft().active === "finger" ? "nail" : "finger");
  else if (k === "Backspace" || k === "Delete") {
    const d = draft();
    if (d[d.active].length) deletePoint(d.active, d[d.active].length - 1);
  } else if (k === "f") fit();
  else if (k === "+" || k === "=") zoomCentre(1.25);
  else if (k === "-" || k === "_") zoomCentre(0.8);
  else done = false;
  if (done) e.preventDefault();
});

$("prev").onclick = () => goTo(app.index - 1);
$("next").onclick = () => goTo(app.index + 1);
$("mode-finger").onclick = () => setActive("finger");
$("mode-nail").onclick = () => setActive("nail");
$("undo").onclick = undo;
$("clear").onclick = clearActive;
$("fit").onclick = fit;
$("zoom-in").onclick = () => zoomCentre(1.25);
$("zoom-out").onclick = () => zoomCentre(0.8);
$("save").onclick = save;
$("not-in-view").onclick = saveNotInView;
// buttons must not keep the focus: Enter or Space would press them again
document.querySelectorAll("button").forEach((b) => b.addEventListener("mouseup", () => b.blur()));

window.addEventListener("resize", resizeCanvas);
window.addEventListener("beforeunload", (e) => {
  if ([...app.drafts.values()].some((d) => d.dirty)) e.preventDefault();
});

// the page's state for tests and the curious: read-only
window.fingernailAnnotator = {
  imageToCanvas: (x, y) => toScreen([x, y]),
  draft: () => JSON.parse(JSON.stringify({ ...draft(), undo: draft().undo.length })),
  get ready() { return app.ready; },
};

(async function start() {
  app.session = await api("/api/session");
  document.title = `fingernail-annotate · ${app.session.session}`;
  $("session").textContent = app.session.session;
  const s = app.session.settings;
  $("settings").textContent = `preview as the workflow: ${s.points} landmarks, ${s.interpolation} interpolation, `
    + (s.snap_radius_px > 0 ? `snapped to edges within ${s.snap_radius_px} px` : "no edge snapping");
  $("annotator").value = app.session.annotator || localStorage.getItem("fingernail.annotator") || "";
  resizeCanvas();
  const first = app.session.images.findIndex((e) => !e.annotated);
  await goTo(first >= 0 ? first : 0);
})();
