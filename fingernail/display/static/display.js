// The subject's display (dissertation §2.3.2, fig. 2.4), drawn from the frames the session
// runner publishes (fingernail/display/feed.py). The page computes nothing of its own: the
// cross-hairs, the circle's radius and its colour arrive as numbers (fingernail/display/view.py),
// the same the simulated subject reads.
"use strict";

const WORKSPACE_MM = 12;           // the white circle: the workspace's largest radius
const CROSS_MM = 4;                // length of each arm of the L-shaped cross-hairs
const COLOURS = { green: "#00ff00", red: "#ff0000", magenta: "#ff00ff" };
const canvas = document.getElementById("workspace");
const ctx = canvas.getContext("2d");
const scale = (canvas.width / 2) * 0.8 / WORKSPACE_MM;   // pixels per millimetre

// what the page last drew, for the experimenter's console and the browser test
// `shown`: each change of status the page drew, in order ({status, seq, trajectory, message}), so that a
// reader (a test, a person at the console) can see what the subject was shown without watching
window.fingernailDisplay = { frame: null, drawn: 0, received: 0, canvas: null, shown: [] };

function toCanvas(xmm, ymm) {        // workspace x right, y up
  return [canvas.width / 2 + xmm * scale, canvas.height / 2 - ymm * scale];
}

function lShape(xmm, ymm, colour, width) {
  const [cx, cy] = toCanvas(xmm, ymm);
  ctx.strokeStyle = colour;
  ctx.lineWidth = width;
  ctx.beginPath();
  ctx.moveTo(cx + CROSS_MM * scale, cy);
  ctx.lineTo(cx, cy);
  ctx.lineTo(cx, cy - CROSS_MM * scale);
  ctx.stroke();
}

function circle(rmm, colour, width) {
  const [cx, cy] = toCanvas(0, 0);
  ctx.strokeStyle = colour;
  ctx.lineWidth = width;
  ctx.beginPath();
  ctx.arc(cx, cy, rmm * scale, 0, 2 * Math.PI);
  ctx.stroke();
}

// ---------------------------------------------------------------- the fixed force sensor's display
// shear plane on the left (the friction cone's section at the target's normal force, the target's
// point, the current force's point), the normal force as a bar on the right with the target's level
const SHEAR_SPAN_N = 6;            // the plane shows ±6 N of shear
const NORMAL_SPAN_N = 8;           // the bar shows 0–8 N of normal force

function drawForce(v) {
  const side = canvas.height * 0.9, x0 = canvas.width * 0.05, y0 = canvas.height * 0.05;
  const plane = side * 0.78, cx = x0 + plane / 2, cy = y0 + side / 2, k = plane / 2 / SHEAR_SPAN_N;
  const toPlane = (sx, sy) => [cx + sx * k, cy - sy * k];
  ctx.strokeStyle = "#555"; ctx.lineWidth = 1;
  ctx.beginPath(); ctx.moveTo(cx - plane / 2, cy); ctx.lineTo(cx + plane / 2, cy);
  ctx.moveTo(cx, cy - plane / 2); ctx.lineTo(cx, cy + plane / 2); ctx.stroke();
  ctx.strokeStyle = "#ffffff"; ctx.lineWidth = 2;          // the friction cone at the target's normal force
  ctx.beginPath(); ctx.arc(cx, cy, v.cone_radius_N * k, 0, 2 * Math.PI); ctx.stroke();
  const [tx, ty] = toPlane(v.target_shear_N[0], v.target_shear_N[1]);
  ctx.strokeStyle = "#ffff00"; ctx.lineWidth = 3;          // the target: a yellow cross
  ctx.beginPath(); ctx.moveTo(tx - 12, ty); ctx.lineTo(tx + 12, ty); ctx.moveTo(tx, ty - 12); ctx.lineTo(tx, ty + 12);
  ctx.stroke();
  const [fx, fy] = toPlane(v.shear_N[0], v.shear_N[1]);
  ctx.fillStyle = "#00ffff";                               // the current shear: a cyan dot
  ctx.beginPath(); ctx.arc(fx, fy, 7, 0, 2 * Math.PI); ctx.fill();
  const bx = x0 + plane + side * 0.1, bw = side * 0.1, kb = side / NORMAL_SPAN_N;
  ctx.strokeStyle = "#ffffff"; ctx.lineWidth = 2; ctx.strokeRect(bx, y0, bw, side);
  const level = Math.max(0, Math.min(v.normal_N, NORMAL_SPAN_N));
  ctx.fillStyle = "#00ffff"; ctx.fillRect(bx + 2, y0 + side - level * kb, bw - 4, level * kb);
  const ty2 = y0 + side - Math.max(0, Math.min(v.target_normal_N, NORMAL_SPAN_N)) * kb;
  ctx.strokeStyle = "#ffff00"; ctx.lineWidth = 4;
  ctx.beginPath(); ctx.moveTo(bx - 10, ty2); ctx.lineTo(bx + bw + 10, ty2); ctx.stroke();
  window.fingernailDisplay.canvas = { shear: [fx, fy], target: [tx, ty], bar: [bx, y0, bw, side], crosshair: null };
}

function draw(frame) {
  ctx.fillStyle = "#000";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  if (frame.view && frame.view.kind === "force") {
    drawForce(frame.view);
    return;
  }
  circle(WORKSPACE_MM, "#ffffff", 2);
  lShape(0, 0, "#ffffff", 2);
  const v = frame.view;
  if (v) {
    const colour = COLOURS[v.colour];
    if (v.radius_mm > 0) circle(v.radius_mm, colour, 3);
    lShape(v.x_mm, v.y_mm, colour, 3);
  }
  window.fingernailDisplay.canvas = {
    scale: scale, centre: toCanvas(0, 0),
    crosshair: v ? toCanvas(v.x_mm, v.y_mm) : null,
  };
}

function text(id, value) { document.getElementById(id).textContent = value; }

function describe(frame) {
  text("session", frame.session || "waiting for the session…");
  const status = document.getElementById("status");
  status.textContent = frame.status;
  status.className = "status " + frame.status;
  text("countdown", frame.countdown_s > 0 ? Math.ceil(frame.countdown_s) + " s" : "");
  text("message", frame.message);
  text("trajectory", frame.trajectory ? `${frame.trajectory} of ${frame.n_trajectories}` : "–");
  text("region", frame.region || "–");
  text("target", frame.n_targets ? `${frame.target} of ${frame.n_targets}` : "–");
  text("images", frame.images);
  const v = frame.view, p = frame.position_mm;
  if (v) text("help", v.kind === "force"
    ? "Bring the cyan dot onto the yellow cross and the cyan bar to the yellow line, and hold them there."
    : "Keep the coloured cross-hairs on the white ones and the circle green: red means the flotor is too "
      + "high, magenta too low.");
  const signed = (c) => (c >= 0 ? "+" : "") + c.toFixed(2);
  if (v && v.kind === "force") {
    text("position-label", "force (N)");
    text("position", `normal ${v.normal_N.toFixed(2)} (target ${v.target_normal_N.toFixed(2)}), shear `
      + `${signed(v.shear_N[0])} ${signed(v.shear_N[1])}`);
  } else {
    text("position-label", "flotor (mm)");
    text("position", p ? p.map(signed).join("  ") : "–");
  }
  text("clock", frame.session_s.toFixed(1) + " s");
}

let pending = null;
function render() {
  if (pending) {
    draw(pending);
    describe(pending);
    const d = window.fingernailDisplay, last = d.shown[d.shown.length - 1];
    if (!last || last.status !== pending.status) {
      d.shown.push({ status: pending.status, seq: pending.seq, trajectory: pending.trajectory,
                     message: pending.message });
    }
    d.frame = pending;
    d.drawn += 1;
    pending = null;
  }
  requestAnimationFrame(render);
}

function connect() {
  const source = new EventSource("/events");
  source.onmessage = (event) => {
    pending = JSON.parse(event.data);
    window.fingernailDisplay.received += 1;
    if (pending.status === "done") source.close();
  };
}

fetch("/api/frame").then((r) => r.json()).then((frame) => {
  if (frame) pending = frame;
  else draw({ view: null });
});
connect();
requestAnimationFrame(render);
