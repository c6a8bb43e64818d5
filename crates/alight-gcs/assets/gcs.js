// alight ground station: the camera view with the detections, the instruments, the last
// minute's plots and the operator's controls. Fed live over /ws or by a recording from
// /api/replay. Angles arrive in radians inside `command`, in degrees elsewhere (field suffixes).
"use strict";

const query = location.search;
const $ = (id) => document.getElementById(id);
// the plots span the last minute; a report's, the whole flight
let PLOT_S = 60;
// ILS full-scale deflections: glide path 0.7 deg, course 2.5 deg
const GLIDE_FULL_DEG = 0.7;
const COURSE_FULL_DEG = 2.5;
const PHASE_COLOUR = {
  standby: "#555b63", search: "#8a6fd1", track: "#2d9c5a", flare: "#2d6cdf",
  go_around: "#c98a1b", landed: "#e0e0e0", crash: "#b3262e", aborted: "#b3262e",
  acquire: "#8a6fd1", centre: "#2d9c5a", descend: "#2d6cdf", reacquire: "#c98a1b",
};

// What the page has drawn, for a test driving it and for the operator's status line.
const seen = {
  framesDrawn: 0, lastSeq: -1, latenciesMs: [], rollDrawnDeg: null, rollDrawnAtS: null, lastTickS: null,
  phase: null, events: [], acks: [], wsOpen: false, frameTimes: [],
};
window.alightGcs = seen;

let hello = {};
let ticks = [];
let last = null;
let lastFrame = null;
let lastRunway = null;
let phases = [];
let dirty = true;

const fmt = (v, digits, unit) =>
  v === null || v === undefined || !Number.isFinite(v) ? "–" : `${v.toFixed(digits)}${unit ? " " + unit : ""}`;
const deg = (rad) => (rad * 180) / Math.PI;
const vtol = () => hello.vehicle === "vtol";
// the attitude shown: the estimate's, or where the estimator has none (VTOL) the simulated
// vehicle's or the autopilot's own
const attitudeOf = (k) =>
  k && k.estimate && k.estimate.roll_deg !== undefined ? k.estimate : k && (k.truth || k.autopilot);

function note(text) {
  const log = $("control-log");
  log.textContent = `${text}\n${log.textContent}`.slice(0, 4000);
}

// ---- the camera view ----
// A frame and what was found on it, on the camera view or on `canvas` (a report's strip) at most
// `maxWidth` pixels wide.
function drawFrame(bitmap, h, canvas, maxWidth) {
  const c = canvas || $("camera");
  const g = c.getContext("2d");
  // shown up to twice its size, at most 720 pixels wide
  const scale = Math.min(2, (maxWidth || 720) / h.width);
  const W = Math.round(h.width * scale);
  const H = Math.round(h.height * scale);
  if (c.width !== W || c.height !== H) {
    c.width = W;
    c.height = H;
    if (!canvas) $("timeline").width = W;
  }
  const s = c.width / h.width;
  g.drawImage(bitmap, 0, 0, c.width, c.height);
  const px = (p) => [p[0] * s + s / 2, p[1] * s + s / 2];
  const line = (seg, colour, width) => {
    const a = px(seg[0]);
    const b = px(seg[1]);
    g.strokeStyle = colour;
    g.lineWidth = width;
    g.beginPath();
    g.moveTo(a[0], a[1]);
    g.lineTo(b[0], b[1]);
    g.stroke();
  };
  const o = h.overlay || {};
  // a horizon frame keeps the last runway found, faded, with its age
  if (canvas) {
    // a strip's frames stand alone
  } else if (o.runway) lastRunway = { overlay: o.runway, time_s: h.time_s };
  else if (h.runway_frame || (lastRunway && (h.time_s < lastRunway.time_s || h.time_s - lastRunway.time_s > 1.0))) lastRunway = null;
  const runway = o.runway || (!canvas && lastRunway && lastRunway.overlay);
  const faded = !o.runway;
  if (o.horizon) {
    g.fillStyle = "#ffd54a";
    for (const p of o.horizon.inliers) {
      const q = px(p);
      g.fillRect(q[0] - 1, q[1] - 1, 2, 2);
    }
    line(o.horizon.line, "#3fd0ff", 2);
  }
  if (runway) {
    g.globalAlpha = faded ? 0.45 : 1;
    g.setLineDash(faded ? [6, 6] : []);
    for (const e of runway.edges) line(e, "#ff4fd8", 2);
    if (runway.threshold) line(runway.threshold, "#6dff6d", 3);
    g.strokeStyle = "#6dff6d";
    for (const [, p] of runway.corners) {
      const q = px(p);
      g.beginPath();
      g.arc(q[0], q[1], 5, 0, 2 * Math.PI);
      g.stroke();
    }
    const vp = runway.vanishing_point;
    if (vp) {
      const q = px(vp);
      g.strokeStyle = "#ff4fd8";
      g.beginPath();
      g.moveTo(q[0] - 8, q[1]);
      g.lineTo(q[0] + 8, q[1]);
      g.moveTo(q[0], q[1] - 8);
      g.lineTo(q[0], q[1] + 8);
      g.stroke();
    }
    g.globalAlpha = 1;
    g.setLineDash([]);
  }
  if (o.target) {
    const t = o.target;
    g.setLineDash(t.withheld ? [6, 5] : []);
    g.strokeStyle = "#6dff6d";
    g.lineWidth = 2;
    g.beginPath();
    t.outline.forEach((p, i) => {
      const q = px(p);
      if (i) g.lineTo(q[0], q[1]);
      else g.moveTo(q[0], q[1]);
    });
    g.closePath();
    g.stroke();
    g.setLineDash([]);
    if (t.axes) {
      line([t.origin, t.axes[0]], "#ff5252", 3);
      line([t.origin, t.axes[1]], "#3fd0ff", 3);
    }
  }
  g.fillStyle = "rgba(0,0,0,0.55)";
  g.fillRect(0, 0, canvas ? 64 : 340, 22);
  g.fillStyle = "#fff";
  g.font = "13px system-ui";
  const kind = vtol() ? (o.target ? "T found" : "no T") : h.runway_frame ? "runway frame" : "horizon frame";
  const age = faded && runway ? `, runway from ${fmt(h.time_s - lastRunway.time_s, 1, "s")} ago` : "";
  if (canvas) {
    g.fillText(`t ${fmt(h.time_s, 1, "s")}`, 6, 15);
    return;
  }
  g.fillText(`t ${fmt(h.time_s, 2, "s")}  #${h.seq}  ${kind}${age}`, 6, 15);
  const st = h.stages_ms || {};
  $("stages").textContent =
    Object.entries(st).map(([k, v]) => `${k} ${fmt(v, 1, "ms")}`).join(" · ") +
    (o.runway ? ` · runway confidence ${fmt(o.runway.confidence, 2)}` : "") +
    (o.horizon ? ` · horizon confidence ${fmt(o.horizon.confidence, 2)}` : "") +
    (o.target && o.target.withheld ? " · T pose withheld" : "");
  lastFrame = h;
}

function frameDrawn(h, live) {
  seen.framesDrawn += 1;
  seen.frameSize = [h.width, h.height];
  seen.canvasSize = [$("camera").width, $("camera").height];
  seen.lastSeq = h.seq;
  if (live) {
    const now = performance.timeOrigin + performance.now();
    seen.latenciesMs.push(now - h.capture_unix_ms);
    if (seen.latenciesMs.length > 2000) seen.latenciesMs.shift();
    seen.frameTimes.push(now);
    while (seen.frameTimes.length && seen.frameTimes[0] < now - 2000) seen.frameTimes.shift();
  }
}

// ---- the instruments ----
function drawAdi() {
  const c = $("adi");
  const g = c.getContext("2d");
  const w = c.width;
  const r = w / 2 - 16;
  const e = attitudeOf(last);
  g.clearRect(0, 0, w, w);
  g.save();
  g.translate(w / 2, w / 2);
  g.beginPath();
  g.arc(0, 0, r, 0, 2 * Math.PI);
  g.clip();
  const k = r / 30; // pixels per degree of pitch
  const roll = e ? e.roll_deg : 0;
  const pitch = e ? e.pitch_deg : 0;
  g.save();
  g.rotate((-roll * Math.PI) / 180);
  g.translate(0, pitch * k);
  g.fillStyle = e ? "#3b78b5" : "#333";
  g.fillRect(-2 * w, -2 * w, 4 * w, 2 * w);
  g.fillStyle = e ? "#7a5230" : "#222";
  g.fillRect(-2 * w, 0, 4 * w, 2 * w);
  g.strokeStyle = "#fff";
  g.lineWidth = 1;
  g.font = "10px system-ui";
  g.fillStyle = "#fff";
  for (let p = -20; p <= 20; p += 5) {
    const y = -p * k;
    const half = p === 0 ? 2 * w : p % 10 === 0 ? 34 : 18;
    g.beginPath();
    g.moveTo(-half, y);
    g.lineTo(half, y);
    g.stroke();
    if (p !== 0 && p % 10 === 0) g.fillText(String(p), half + 4, y + 3);
  }
  g.restore();
  // the truth (or the autopilot's own attitude) as a dashed horizon
  // dashed over it: the truth in a simulation, the autopilot's own attitude when linked
  const t = last && last.estimate && last.estimate.roll_deg !== undefined && (last.truth || last.autopilot);
  if (t) {
    g.save();
    g.rotate((-t.roll_deg * Math.PI) / 180);
    g.translate(0, t.pitch_deg * k);
    g.setLineDash([6, 5]);
    g.strokeStyle = "#ffd54a";
    g.lineWidth = 2;
    g.beginPath();
    g.moveTo(-w, 0);
    g.lineTo(w, 0);
    g.stroke();
    g.restore();
  }
  g.restore();
  // the aircraft symbol and the roll scale
  g.save();
  g.translate(w / 2, w / 2);
  g.strokeStyle = "#ffe000";
  g.lineWidth = 4;
  g.beginPath();
  g.moveTo(-70, 0);
  g.lineTo(-22, 0);
  g.lineTo(-12, 10);
  g.moveTo(70, 0);
  g.lineTo(22, 0);
  g.lineTo(12, 10);
  g.stroke();
  g.strokeStyle = "#fff";
  g.lineWidth = 2;
  for (const a of [-60, -45, -30, -20, -10, 0, 10, 20, 30, 45, 60]) {
    const q = ((a - 90) * Math.PI) / 180;
    const len = a % 30 === 0 ? 12 : 7;
    g.beginPath();
    g.moveTo(Math.cos(q) * r, Math.sin(q) * r);
    g.lineTo(Math.cos(q) * (r + len), Math.sin(q) * (r + len));
    g.stroke();
  }
  const q = ((-roll - 90) * Math.PI) / 180;
  g.fillStyle = "#ffe000";
  g.beginPath();
  g.moveTo(Math.cos(q) * (r - 2), Math.sin(q) * (r - 2));
  g.lineTo(Math.cos(q + 0.06) * (r - 14), Math.sin(q + 0.06) * (r - 14));
  g.lineTo(Math.cos(q - 0.06) * (r - 14), Math.sin(q - 0.06) * (r - 14));
  g.fill();
  g.restore();
  // glide-path (right) and course (bottom) deviation, ILS style: two dots a side, full scale
  const dev = deviations(last && last.estimate);
  g.fillStyle = "#fff";
  for (let i = -2; i <= 2 && !vtol(); i++) {
    if (i === 0) continue;
    g.beginPath();
    g.arc(w - 8, w / 2 + i * 30, 3, 0, 2 * Math.PI);
    g.arc(w / 2 + i * 30, w - 8, 3, 0, 2 * Math.PI);
    g.fill();
  }
  if (dev) {
    const clamp = (v) => Math.max(-1, Math.min(1, v));
    // the diamond shows where the path is: below the aircraft when it is high
    const gy = w / 2 + clamp(dev.glide_deg / GLIDE_FULL_DEG) * 60;
    const cx = w / 2 - clamp(dev.course_deg / COURSE_FULL_DEG) * 60;
    g.fillStyle = "#e040fb";
    diamond(g, w - 8, gy);
    diamond(g, cx, w - 8);
  }
  seen.rollDrawnDeg = e ? roll : null;
  seen.rollDrawnAtS = last ? last.time_s : null;
}

function diamond(g, x, y) {
  g.beginPath();
  g.moveTo(x, y - 7);
  g.lineTo(x + 6, y);
  g.lineTo(x, y + 7);
  g.lineTo(x - 6, y);
  g.fill();
}

// Above (+) the glide path and right (+) of the course, degrees, seen from the aiming point.
function deviations(e) {
  // before the threshold only: past it the angles from the aiming point mean nothing
  if (!e || hello.glide_deg === undefined || !(e.distance_m > 0)) return null;
  const d = e.distance_m + (hello.aim_m || 0);
  return {
    glide_deg: deg(Math.atan2(e.height_m, d)) - hello.glide_deg,
    course_deg: deg(Math.atan2(e.lateral_m, d)),
  };
}

function linkRows() {
  const l = last && last.link;
  if (!l) return [];
  // each message by direction and name: how many, and how long ago the last
  const each = Object.entries(l.messages || {}).map(([k, [n, ago]]) => [k, String(n), `${fmt(ago, 1, "s")} ago`]);
  return [["MAVLink", `${l.sent} sent · ${l.received} in`, `${l.unreadable} unreadable`], ...each];
}

function drawVtolReadouts() {
  const e = last && last.estimate;
  const t = last && last.truth;
  const v = last && last.vision;
  const off = (x) => (x ? Math.hypot(x.north_m, x.east_m) : NaN);
  const p = last && last.landing_point_cam_m;
  // beside an autopilot: where the T is in the camera (x right, y down, z along the axis)
  const camRows = !e && p ? [
    ["T along the camera axis", fmt(p[2], 2, "m"), ""],
    ["T right of the axis", fmt(p[0], 2, "m"), ""],
    ["T below the axis (image)", fmt(p[1], 2, "m"), ""],
  ] : [];
  const rows = [
    ["phase", last ? last.phase : "–", ""],
    ["time", last ? fmt(last.time_s, 1, "s") : "–", ""],
    ...camRows,
    ["height over the T", e ? fmt(e.height_m, 2, "m") : "–", t ? `truth ${fmt(t.height_m, 2, "m")}` : ""],
    ["north of it", e ? fmt(e.north_m, 2, "m") : "–", t ? `truth ${fmt(t.north_m, 2, "m")}` : ""],
    ["east of it", e ? fmt(e.east_m, 2, "m") : "–", t ? `truth ${fmt(t.east_m, 2, "m")}` : ""],
    ["off centre", e ? fmt(off(e), 2, "m") : "–", t ? `truth ${fmt(off(t), 2, "m")}` : ""],
    ["descent", e ? fmt(-e.climb_mps, 2, "m/s") : "–", ""],
    ["last fix", e && e.fix_age_s !== null ? fmt(e.fix_age_s, 1, "s ago") : "none yet", ""],
    ...(v ? [["vision", `${v.target_fixes ?? v.found} of ${v.frames} frames`, ""]] : []),
    ...linkRows(),
  ];
  $("readouts").innerHTML = rows
    .map(([k, a, b]) => `<tr><td>${k}</td><td class="v">${a}</td><td class="v small">${b}</td></tr>`)
    .join("");
}

function drawReadouts() {
  if (vtol()) return drawVtolReadouts();
  const e = last && last.estimate;
  const t = last && last.truth;
  const sig = e && e.sigma_m ? e.sigma_m : [NaN, NaN, NaN];
  const v = last && last.vision;
  const dev = deviations(e);
  const rows = [
    ["phase", last ? last.phase : "–", ""],
    ["time", last ? fmt(last.time_s, 1, "s") : "–", ""],
    ["to threshold", e ? fmt(e.distance_m, 0, "m") : "–", `± ${fmt(sig[0], 1, "m")}`],
    ["height", e ? fmt(e.height_m, 1, "m") : "–", `± ${fmt(sig[2], 1, "m")}`],
    ["lateral", e ? fmt(e.lateral_m, 1, "m") : "–", `± ${fmt(sig[1], 1, "m")}`],
    ["glide path", dev ? fmt(dev.glide_deg, 2, "°") : "–", "above +"],
    ["airspeed", e ? fmt(e.airspeed_mps, 1, "m/s") : "–", ""],
    ["sink", e ? fmt(-e.climb_mps, 2, "m/s") : "–", ""],
    ["last runway fix", e ? fmt(e.fix_age_s, 1, "s ago") : "–", ""],
    ...(v ? [["vision", v.runway_fixes !== undefined ? `${v.runway_fixes} runway · ${v.horizon_fixes} horizon` : `${v.found} found`, `${v.frames} frames`]] : []),
  ];
  if (t) rows.push(["truth", `${fmt(t.distance_m, 0, "m")} · ${fmt(t.height_m, 1, "m")}`, `${fmt(t.lateral_m, 1, "m")} lat`]);
  rows.push(...linkRows());
  $("readouts").innerHTML = rows
    .map(([k, a, b]) => `<tr><td>${k}</td><td class="v">${a}</td><td class="v small">${b}</td></tr>`)
    .join("");
}

// ---- plots of the last minute ----
function plot(id, title, unit, series, now) {
  const c = $(id);
  const g = c.getContext("2d");
  const W = c.width;
  const H = c.height;
  const L = 46;
  const T = 30;
  const B = 22;
  g.clearRect(0, 0, W, H);
  // the last minute, or the flight so far when it is shorter
  const t0 = Math.max(0, now - PLOT_S);
  const span = Math.max(now - t0, 5);
  let lo = Infinity;
  let hi = -Infinity;
  for (const s of series)
    for (const p of s.points) {
      if (p[0] < t0 || !Number.isFinite(p[1])) continue;
      const a = s.band ? p[1] - p[2] : p[1];
      const b = s.band ? p[1] + p[2] : p[1];
      if (Number.isFinite(a)) lo = Math.min(lo, a);
      if (Number.isFinite(b)) hi = Math.max(hi, b);
    }
  if (!Number.isFinite(lo)) {
    lo = -1;
    hi = 1;
  }
  if (hi - lo < 1e-6) {
    hi += 0.5;
    lo -= 0.5;
  }
  const pad = 0.06 * (hi - lo);
  lo -= pad;
  hi += pad;
  const x = (t) => L + ((t - t0) / span) * (W - L - 8);
  const y = (v) => T + (1 - (v - lo) / (hi - lo)) * (H - T - B);
  g.fillStyle = "#d8dde3";
  g.font = "12px system-ui";
  g.fillText(`${title} (${unit})`, 4, 13);
  // the legend above the axes, never over the data
  let lx = 4;
  for (const s of series) {
    g.fillStyle = s.colour;
    g.fillRect(lx, 19, 12, 3);
    g.fillStyle = "#9aa3ad";
    g.fillText(s.name, lx + 15, 25);
    lx += 22 + g.measureText(s.name).width;
  }
  g.strokeStyle = "#2a2f36";
  g.fillStyle = "#9aa3ad";
  g.font = "10px system-ui";
  for (let i = 0; i <= 4; i++) {
    const v = lo + ((hi - lo) * i) / 4;
    g.beginPath();
    g.moveTo(L, y(v));
    g.lineTo(W - 8, y(v));
    g.stroke();
    g.fillText(v.toPrecision(3), 2, y(v) + 3);
  }
  g.fillText(`${fmt(t0, 0, "s")}`, L, H - 6);
  g.fillText(`${fmt(t0 + span, 0, "s")}`, W - 40, H - 6);
  g.save();
  g.beginPath();
  g.rect(L, T, W - L - 8, H - T - B);
  g.clip();
  for (const s of series) {
    const pts = s.points.filter((p) => p[0] >= t0 && Number.isFinite(p[1]));
    if (s.band) {
      g.fillStyle = s.colour + "33";
      g.beginPath();
      pts.forEach((p, i) => (i ? g.lineTo(x(p[0]), y(p[1] + p[2])) : g.moveTo(x(p[0]), y(p[1] + p[2]))));
      for (let i = pts.length - 1; i >= 0; i--) g.lineTo(x(pts[i][0]), y(pts[i][1] - pts[i][2]));
      g.fill();
    }
    g.strokeStyle = s.colour;
    g.lineWidth = 1.5;
    g.setLineDash(s.dashed ? [5, 4] : []);
    g.beginPath();
    let up = false;
    for (const p of pts) {
      if (up) g.lineTo(x(p[0]), y(p[1]));
      else g.moveTo(x(p[0]), y(p[1]));
      up = true;
    }
    g.stroke();
  }
  g.restore();
}

function drawVtolPlots(now) {
  const est = (f) => ticks.map((k) => [k.time_s, k.estimate ? f(k.estimate) : NaN]);
  const tru = (f) => ticks.filter((k) => k.truth).map((k) => [k.time_s, f(k.truth)]);
  plot("plot-height", "height over the T", "m", [
    { name: "estimate", colour: "#3fd0ff", points: est((e) => e.height_m) },
    { name: "truth", colour: "#ffd54a", points: tru((t) => t.height_m), dashed: true },
    { name: "T along the camera axis", colour: "#aed581",
      points: ticks.map((k) => [k.time_s, k.landing_point_cam_m ? k.landing_point_cam_m[2] : NaN]) },
  ], now);
  plot("plot-lateral", "north and east of the T", "m", [
    { name: "north", colour: "#3fd0ff", points: est((e) => e.north_m) },
    { name: "east", colour: "#aed581", points: est((e) => e.east_m) },
    { name: "north truth", colour: "#ffd54a", points: tru((t) => t.north_m), dashed: true },
    { name: "east truth", colour: "#ff8a65", points: tru((t) => t.east_m), dashed: true },
  ], now);
  const att = (f) => ticks.map((k) => [k.time_s, attitudeOf(k) ? f(attitudeOf(k)) : NaN]);
  plot("plot-roll", "bank and pitch", "deg", [
    { name: "bank", colour: "#3fd0ff", points: att((a) => a.roll_deg) },
    { name: "pitch", colour: "#aed581", points: att((a) => a.pitch_deg) },
  ], now);
  plot("plot-command", "rotor speed commands", "rad/s", [0, 1, 2, 3].map((i) => ({
    name: `rotor ${i + 1}`, colour: ["#ff8a65", "#aed581", "#ce93d8", "#3fd0ff"][i],
    points: ticks.map((k) => [k.time_s, k.rotor_speed_commands_radps ? k.rotor_speed_commands_radps[i] : NaN]),
  })), now);
  plot("plot-sink", "descent rate", "m/s", [
    { name: "estimate", colour: "#3fd0ff", points: est((e) => -e.climb_mps) },
    { name: "truth", colour: "#ffd54a", points: tru((t) => t.sink_mps), dashed: true },
  ], now);
}

function drawPlots(now) {
  if (vtol()) return drawVtolPlots(now);
  const est = (f) => ticks.map((k) => [k.time_s, k.estimate ? f(k.estimate) : NaN, k.estimate && k.estimate.sigma_m ? 2 * f.sigma(k.estimate) : NaN]);
  const tru = (f) => ticks.filter((k) => k.truth).map((k) => [k.time_s, f(k.truth)]);
  const withSigma = (f, s) => Object.assign(f, { sigma: s });
  const h = withSigma((e) => e.height_m, (e) => e.sigma_m[2]);
  const y = withSigma((e) => e.lateral_m, (e) => e.sigma_m[1]);
  plot("plot-height", "height above the runway", "m", [
    { name: "estimate ±2σ", colour: "#3fd0ff", points: est(h), band: true },
    { name: "truth", colour: "#ffd54a", points: tru((t) => t.height_m), dashed: true },
  ], now);
  plot("plot-lateral", "right of the centreline", "m", [
    { name: "estimate ±2σ", colour: "#3fd0ff", points: est(y), band: true },
    { name: "truth", colour: "#ffd54a", points: tru((t) => t.lateral_m), dashed: true },
  ], now);
  plot("plot-roll", "bank", "deg", [
    { name: "estimate", colour: "#3fd0ff", points: ticks.map((k) => [k.time_s, k.estimate ? k.estimate.roll_deg : NaN]) },
    { name: "truth", colour: "#ffd54a", points: tru((t) => t.roll_deg), dashed: true },
  ], now);
  plot("plot-command", "commands", "deg, throttle %", [
    { name: "elevator", colour: "#ff8a65", points: ticks.map((k) => [k.time_s, k.command ? deg(k.command.elevator) : NaN]) },
    { name: "aileron", colour: "#aed581", points: ticks.map((k) => [k.time_s, k.command ? deg(k.command.aileron) : NaN]) },
    { name: "throttle/10", colour: "#ce93d8", points: ticks.map((k) => [k.time_s, k.command ? k.command.throttle * 10 : NaN]) },
  ], now);
  plot("plot-sink", "sink rate", "m/s", [
    { name: "estimate", colour: "#3fd0ff", points: ticks.map((k) => [k.time_s, k.estimate ? -k.estimate.climb_mps : NaN]) },
    { name: "truth", colour: "#ffd54a", points: tru((t) => t.sink_mps), dashed: true },
  ], now);
}

// The approach's phases along the flight: one coloured run each.
function drawTimeline(until) {
  const c = $("timeline");
  const g = c.getContext("2d");
  g.clearRect(0, 0, c.width, c.height);
  const end = Math.max(until, hello.duration_s || 0, 1);
  const x = (t) => (t / end) * c.width;
  for (let i = 0; i < phases.length; i++) {
    const [t, p] = phases[i];
    const t1 = i + 1 < phases.length ? phases[i + 1][0] : until;
    g.fillStyle = PHASE_COLOUR[p] || "#777";
    g.fillRect(x(t), 4, Math.max(1, x(t1) - x(t)), 12);
    g.fillStyle = "#d8dde3";
    g.font = "11px system-ui";
    if (x(t1) - x(t) > 40) g.fillText(p.replace("_", " "), x(t) + 3, 30);
  }
  g.fillStyle = "#fff";
  g.fillRect(x(until) - 1, 0, 2, 18);
}

function takeTick(k) {
  ticks.push(k);
  while (ticks.length && ticks[0].time_s < k.time_s - PLOT_S) ticks.shift();
  if (!phases.length || phases[phases.length - 1][1] !== k.phase) phases.push([k.time_s, k.phase]);
  last = k;
  seen.lastTickS = k.time_s;
  seen.phase = k.phase;
  invalidate();
}

// the plots are redrawn at most four times a second, the instruments at every tick but no faster
// than a paced flight's ticks (25 a second): an unpaced flight's hundreds a second cannot be
// read, and drawing them would take the CPU the flight needs. Nothing is drawn while nothing
// changes (an animation loop left running costs the browser a frame sixty times a second).
const PLOT_PERIOD_MS = 250;
const DRAW_PERIOD_MS = 40;
let plotted = -Infinity;
let instrumentsDrawn = -Infinity;
let plotsDirty = false;
let drawAt = Infinity;
let drawTimer = null;

// a draw at the first animation frame after `at` (performance.now() milliseconds), or sooner
// when one is already asked for
function queueDraw(at) {
  if (at >= drawAt) return;
  drawAt = at;
  clearTimeout(drawTimer);
  drawTimer = setTimeout(() => requestAnimationFrame(render), Math.max(0, at - performance.now()));
}

// something changed: the instruments and plots are drawn again when their periods allow
function invalidate() {
  dirty = true;
  plotsDirty = true;
  queueDraw(instrumentsDrawn + DRAW_PERIOD_MS);
}

// the frame rate and the frame-to-screen latency of the last 20 frames, as text
function drawRates() {
  const fps = seen.frameTimes.length > 1 ? (1000 * (seen.frameTimes.length - 1)) / (seen.frameTimes[seen.frameTimes.length - 1] - seen.frameTimes[0]) : 0;
  const lat = seen.latenciesMs.slice(-20);
  const med = lat.length ? lat.slice().sort((a, b) => a - b)[lat.length >> 1] : NaN;
  $("rates").textContent = `${fmt(fps, 1, "frames/s")} · frame to screen ${fmt(med, 0, "ms")}`;
}

function render(now) {
  drawAt = Infinity;
  if (!last) return;
  if (dirty && now - instrumentsDrawn >= DRAW_PERIOD_MS - 1) {
    instrumentsDrawn = now;
    drawAdi();
    drawReadouts();
    dirty = false;
  }
  if (plotsDirty && now - plotted >= PLOT_PERIOD_MS - 1) {
    plotted = now;
    drawPlots(last.time_s);
    drawTimeline(last.time_s);
    if (hello.mode === "live") drawRates();
    plotsDirty = false;
  }
  if (dirty) queueDraw(instrumentsDrawn + DRAW_PERIOD_MS);
  if (plotsDirty) queueDraw(plotted + PLOT_PERIOD_MS);
}

// ---- live ----
let nextId = 1;
let socket = null;
const pressed = new Map();

function send(control) {
  if (!socket || socket.readyState !== WebSocket.OPEN) {
    note(`${control}: not connected`);
    return;
  }
  const id = nextId++;
  pressed.set(id, performance.now());
  socket.send(JSON.stringify({ control, id }));
  note(`sent ${control} #${id}`);
}

function onText(m) {
  if (m.kind === "history") m.ticks.forEach(takeTick);
  else if (m.kind === "tick") takeTick(m);
  else if (m.kind === "ack") {
    seen.acks.push(m);
    note(`station queued ${m.control} #${m.id}`);
  } else if (m.kind === "refused") note(`station refused: ${m.reason}`);
  else if (m.kind === "event") {
    if (m.id !== undefined && pressed.has(m.id)) m.round_trip_ms = performance.now() - pressed.get(m.id);
    seen.events.push(m);
    note(`t ${fmt(m.time_s, 2, "s")}: ${m.text}${m.round_trip_ms !== undefined ? ` (${fmt(m.round_trip_ms, 0, "ms")} from the press)` : ""}`);
    if (m.outcome) {
      phases.push([m.time_s, m.outcome]);
      $("status").textContent = `flight over: ${m.outcome.replace("_", " ")}`;
      $("status").className = "status over";
      invalidate();
    }
  }
}

function live() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  socket = new WebSocket(`${scheme}://${location.host}/ws${query}`);
  socket.binaryType = "arraybuffer";
  socket.onopen = () => {
    seen.wsOpen = true;
    $("status").textContent = "live";
    $("status").className = "status live";
  };
  socket.onclose = () => {
    seen.wsOpen = false;
    if ($("status").className !== "status over") {
      $("status").textContent = "disconnected";
      $("status").className = "status";
    }
  };
  // frames are decoded one at a time, the newest first, and no faster than DRAW_PERIOD_MS: a
  // browser behind the stream, or an unpaced flight's, skips the frames it could not show in
  // time instead of queueing them
  let newest = null;
  let decoding = false;
  let frameDrawnAt = -Infinity;
  const decode = async () => {
    decoding = true;
    while (newest) {
      const wait = frameDrawnAt + DRAW_PERIOD_MS - performance.now();
      if (wait > 0) await new Promise((r) => setTimeout(r, wait));
      frameDrawnAt = performance.now();
      const buf = newest;
      newest = null;
      const n = new DataView(buf).getUint32(0, true);
      const h = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
      const bitmap = await createImageBitmap(new Blob([new Uint8Array(buf, 4 + n)], { type: "image/jpeg" }));
      drawFrame(bitmap, h);
      frameDrawn(h, true);
    }
    decoding = false;
  };
  socket.onmessage = (ev) => {
    if (typeof ev.data === "string") {
      onText(JSON.parse(ev.data));
      return;
    }
    newest = ev.data;
    if (!decoding) decode();
  };
  $("engage").onclick = () => send("engage");
  $("go-around").onclick = () => send("go_around");
  // abort asks twice: the second button stands for five seconds
  $("abort").onclick = () => {
    $("abort-confirm").hidden = false;
    setTimeout(() => ($("abort-confirm").hidden = true), 5000);
  };
  $("abort-confirm").onclick = () => {
    $("abort-confirm").hidden = true;
    send("abort");
  };
}

// ---- replay and report ----
// The recording from the station (`/api/replay`, frames from `/api/frame/N`), or carried in the
// page (a report): its ticks, its frames' headers, and frame N's JPEG.
async function recording() {
  const R = window.ALIGHT_REPORT;
  if (R) {
    const bytes = (b64) => Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    return {
      ticks: R.ticks,
      frames: R.frames.map((f) => f.header),
      jpeg: async (i) => new Blob([bytes(R.frames[i].jpeg)], { type: "image/jpeg" }),
    };
  }
  const r = await (await fetch(`/api/replay${query}`)).json();
  return {
    ticks: r.ticks,
    frames: r.frames,
    jpeg: async (i) => (await fetch(`/api/frame/${i}${query}`)).blob(),
  };
}

// A report's summary table and its strip of frames, each a way into the flight.
async function reportExtras(rec, seek) {
  const R = window.ALIGHT_REPORT;
  document.title = R.title;
  $("summary").hidden = false;
  $("summary").innerHTML =
    `<h1>${R.title}</h1><table>` +
    R.summary.map(([k, v]) => `<tr><td>${k}</td><td class="v">${v}</td></tr>`).join("") +
    "</table>";
  const strip = $("strip");
  strip.hidden = false;
  const n = rec.frames.length;
  const picks = [...new Set(Array.from({ length: Math.min(12, n) }, (_, i) => Math.round((i * (n - 1)) / Math.max(1, Math.min(12, n) - 1))))];
  for (const i of picks) {
    const c = document.createElement("canvas");
    c.title = `t ${fmt(rec.frames[i].time_s, 1, "s")}: show the flight here`;
    c.onclick = () => seek(rec.frames[i].time_s + 1e-6);
    strip.appendChild(c);
    drawFrame(await createImageBitmap(await rec.jpeg(i)), rec.frames[i], c, 170);
  }
}

async function replay() {
  const rec = await recording();
  const all = rec.ticks;
  const frames = rec.frames;
  const duration = all.length ? all[all.length - 1].time_s : 0;
  hello.duration_s = duration;
  if (hello.mode === "report") PLOT_S = Math.max(duration, 1);
  $("replay").hidden = false;
  $("controls").hidden = true;
  $("status").textContent = hello.outcome ? `${hello.mode}: ${hello.outcome.replace("_", " ")}` : hello.mode;
  const slider = $("slider");
  slider.max = String(duration);
  const cache = new Map();
  let shownFrame = -1;
  let playing = false;
  let wallStart = 0;
  let simStart = 0;
  const allPhases = [];
  for (const k of all) if (!allPhases.length || allPhases[allPhases.length - 1][1] !== k.phase) allPhases.push([k.time_s, k.phase]);
  if (hello.outcome) allPhases.push([duration, hello.outcome]);
  async function showAt(t) {
    // the ticks of the minute before t, the last at or before t
    let hi = all.findIndex((k) => k.time_s > t);
    if (hi < 0) hi = all.length;
    ticks = all.slice(0, hi).filter((k) => k.time_s >= t - PLOT_S);
    last = hi > 0 ? all[hi - 1] : null;
    phases = allPhases.filter((p) => p[0] <= t);
    invalidate();
    $("clock").textContent = `${fmt(t, 1, "s")} of ${fmt(duration, 1, "s")}`;
    let fi = -1;
    for (let i = 0; i < frames.length && frames[i].time_s <= t; i++) fi = i;
    if (fi >= 0 && fi !== shownFrame) {
      shownFrame = fi;
      if (!cache.has(fi)) cache.set(fi, await createImageBitmap(await rec.jpeg(fi)));
      if (shownFrame === fi) {
        drawFrame(cache.get(fi), frames[fi]);
        frameDrawn(frames[fi], false);
      }
    }
  }
  slider.oninput = () => {
    playing = false;
    $("play").textContent = "play";
    showAt(Number(slider.value));
  };
  $("play").onclick = () => {
    playing = !playing;
    $("play").textContent = playing ? "pause" : "play";
    wallStart = performance.now();
    simStart = Number(slider.value) >= duration ? 0 : Number(slider.value);
  };
  function tickPlay() {
    if (playing) {
      const t = Math.min(duration, simStart + (performance.now() - wallStart) / 1000);
      slider.value = String(t);
      showAt(t);
      if (t >= duration) {
        playing = false;
        $("play").textContent = "play";
      }
    }
    setTimeout(tickPlay, 50);
  }
  const seek = (t) => {
    playing = false;
    $("play").textContent = "play";
    slider.value = String(t);
    showAt(t);
  };
  if (hello.mode === "report") {
    // a report opens on the whole flight
    seek(duration);
    await reportExtras(rec, seek);
  } else showAt(0);
  tickPlay();
}

async function start() {
  hello = window.ALIGHT_REPORT ? window.ALIGHT_REPORT.hello : await (await fetch(`/api/hello${query}`)).json();
  $("what").textContent = [hello.what, hello.mode].filter(Boolean).join(" · ");
  for (const b of ["engage", "go-around", "abort"]) $(b).disabled = !hello.controls;
  if (hello.mode === "replay" || hello.mode === "report") await replay();
  else live();
}

start();
