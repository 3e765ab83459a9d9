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
window.fingernailDisplay = { frame: null, drawn: 0, received: 0, canvas: null };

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

function draw(frame) {
  ctx.fillStyle = "#000";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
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
  const p = frame.position_mm;
  text("position", p ? p.map((c) => (c >= 0 ? "+" : "") + c.toFixed(2)).join("  ") : "–");
  text("clock", frame.session_s.toFixed(1) + " s");
}

let pending = null;
function render() {
  if (pending) {
    draw(pending);
    describe(pending);
    window.fingernailDisplay.frame = pending;
    window.fingernailDisplay.drawn += 1;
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
