// The teaching studio's page: plain JavaScript, no build step, nothing fetched
// from outside. Paper units <-> canvas pixels come from the view the server sends
// (the top camera's square of the table), so the page shows what the video shows.
"use strict";

const S = {
  config: null,
  object: [0, 1.5],
  start: [0, -1.4],
  joints: null,
  lesson: { records: [], learned: null, version: 0 },
  drawn: null, // the last drawn path (paper units)
  achieved: null, // what the arm did with it
  reproduced: null, // the last test's hand path
  recording: null, // {id, duration_s} of the last microphone upload
  pad: [], // gesture pad points in [-1, 1], y up
  selected: null,
  run: null, // the server run the page last saw (the learned model lives in its memory)
  restarted: false,
};

const $ = (id) => document.getElementById(id);
const ws = $("workspace");
const ctx = ws.getContext("2d");

// ----------------------------------------------------------------- units
function scale() {
  const v = S.config.view;
  return ws.width / (v.x1 - v.x0);
}
function toPx(p) {
  const v = S.config.view, s = scale();
  return [(p[0] - v.x0) * s, (v.y1 - p[1]) * s];
}
function toPaper(px, py) {
  const v = S.config.view, s = scale();
  return [v.x0 + px / s, v.y1 - py / s];
}
function eventPaper(e) {
  const r = ws.getBoundingClientRect();
  return toPaper((e.clientX - r.left) * (ws.width / r.width), (e.clientY - r.top) * (ws.height / r.height));
}
const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1]);

// ----------------------------------------------------------------- status and API
function status(text, kind) {
  const el = $("status");
  el.textContent = text;
  el.className = kind || "";
}
async function api(method, url, body, type) {
  const opts = { method, headers: {} };
  if (body !== undefined) {
    opts.body = type ? body : JSON.stringify(body);
    opts.headers["Content-Type"] = type || "application/json";
  }
  let resp;
  try {
    resp = await fetch(url, opts);
  } catch (err) { // no answer at all: the server is down or restarting
    throw Object.assign(new Error("the studio server does not answer (is it running?)"), { unreachable: true });
  }
  const data = await resp.json().catch(() => ({ error: `HTTP ${resp.status}` }));
  if (!resp.ok) throw new Error(data.error || `HTTP ${resp.status}`);
  return data;
}
// A job lives in the server's memory: a server stopped or restarted meanwhile loses it.
async function pollJob(job, bar, label) {
  for (;;) {
    let j;
    try {
      j = await api("GET", `/api/jobs/${job}`);
    } catch (err) {
      const gone = err.unreachable || /no such job/.test(err.message);
      if (gone) throw new Error("the server stopped or restarted while it ran: start it again if it is down, then run it again");
      throw err;
    }
    bar.value = j.progress;
    label.textContent = j.message || j.state;
    if (j.state === "done") return j.result;
    if (j.state === "failed") throw new Error(j.error);
    await new Promise((r) => setTimeout(r, 250));
  }
}

// ----------------------------------------------------------------- drawing
function polyline(points, color, width, dash) {
  if (!points || points.length < 2) return;
  ctx.save();
  ctx.strokeStyle = color;
  ctx.lineWidth = width;
  ctx.setLineDash(dash || []);
  ctx.beginPath();
  points.forEach((p, i) => {
    const [x, y] = toPx(p);
    if (i === 0) ctx.moveTo(x, y);
    else ctx.lineTo(x, y);
  });
  ctx.stroke();
  ctx.restore();
}
function disc(p, r, fill, stroke) {
  const [x, y] = toPx(p);
  ctx.beginPath();
  ctx.arc(x, y, r, 0, 2 * Math.PI);
  if (fill) { ctx.fillStyle = fill; ctx.fill(); }
  if (stroke) { ctx.strokeStyle = stroke; ctx.lineWidth = 2.5; ctx.stroke(); }
}
function drawGrid() {
  const v = S.config.view, s = scale();
  ctx.strokeStyle = "rgba(0,0,0,0.07)";
  ctx.lineWidth = 1;
  for (let x = Math.ceil(v.x0); x <= v.x1; x++) {
    const [px] = toPx([x, 0]);
    ctx.beginPath(); ctx.moveTo(px, 0); ctx.lineTo(px, ws.height); ctx.stroke();
  }
  for (let y = Math.ceil(v.y0); y <= v.y1; y++) {
    const [, py] = toPx([0, y]);
    ctx.beginPath(); ctx.moveTo(0, py); ctx.lineTo(ws.width, py); ctx.stroke();
  }
  const r = S.config.reach;
  const [ax, ay] = toPx([r.x0, r.y1]);
  ctx.strokeStyle = "rgba(30,60,120,0.5)";
  ctx.setLineDash([6, 4]);
  ctx.strokeRect(ax, ay, (r.x1 - r.x0) * s, (r.y1 - r.y0) * s);
  ctx.setLineDash([]);
  ctx.fillStyle = "rgba(30,60,120,0.7)";
  ctx.fillText("reach of the arm", ax + 4, ay + 12);
  const [ox, oy] = toPx([0, 0]);
  ctx.fillStyle = "rgba(0,0,0,0.4)";
  ctx.fillRect(ox - 4, oy - 0.5, 8, 1);
  ctx.fillRect(ox - 0.5, oy - 4, 1, 8);
}
function drawArm() {
  if (!S.joints) return;
  polyline(S.joints, "#3a4d6e", 7);
  S.joints.forEach((p) => disc(p, 4, "#253044"));
  disc(S.config.arm.base, 10, "#5a5d66");
}
function draw() {
  if (!S.config) return;
  ctx.clearRect(0, 0, ws.width, ws.height);
  drawGrid();
  for (const rec of S.lesson.records) {
    if (rec.role !== "demo") continue;
    const sel = rec.id === S.selected;
    polyline(rec.xy, sel ? "rgba(208,138,0,0.9)" : "rgba(120,110,90,0.25)", sel ? 2.5 : 1.2);
  }
  drawArm();
  polyline(S.drawn, "#d08a00", 2.5);
  polyline(S.achieved, "#2050c0", 1.8, [5, 3]);
  polyline(S.reproduced, "#10a050", 3);
  disc(S.object, S.config.puck_radius * scale(), "rgba(26,158,90,0.9)", "#0b5a32");
  disc(S.start, 0.15 * scale(), null, "#2050c0");
}

// ----------------------------------------------------------------- the arm
async function updatePose() {
  const r = await api("GET", `/api/pose?x=${S.start[0]}&y=${S.start[1]}`);
  S.joints = r.joints;
  draw();
}

// ----------------------------------------------------------------- context
function speechContext() {
  const kind = document.querySelector("input[name=speech]:checked").value;
  if (kind === "word") return { kind, text: $("word-text").value, voice: $("word-voice").value };
  if (kind === "recording") {
    if (!S.recording) throw new Error("record the word first (microphone)");
    return { kind, recording: S.recording.recording };
  }
  return { kind: "none" };
}
function gestureContext() {
  const kind = document.querySelector("input[name=gesture]:checked").value;
  if (kind === "drawn") return { kind, points: S.pad };
  if (kind === "lasa") return { kind, shape: $("lasa-shape").value };
  return { kind: "none" };
}
function context() {
  return {
    object: S.object,
    start: S.start,
    speech: speechContext(),
    gesture: gestureContext(),
    label: $("label").value,
    contact: $("contact").checked,
  };
}

// ----------------------------------------------------------------- workspace pointer
// Arrange mode drags the markers. Demonstrate mode records the hand: pointer
// events with their timestamps (coalesced events included), rests filled in
// (fillRests). Recording starts at the first movement and stops at release.
let drag = null;
function mode() {
  return document.querySelector("input[name=mode]:checked").value;
}
function push(rec, t, p) {
  const last = rec.t.length ? rec.t[rec.t.length - 1] : -Infinity;
  if (t <= last + 0.5) return; // milliseconds: times must increase
  rec.t.push(t);
  rec.xy.push(p);
}
// Chromium fires pointermove whenever the pointer moves (coalesced per frame, at
// 60 Hz or more), so a gap of more than REST_MS between events means the pointer
// rested: the gap is filled with the rest position every 20 ms up to 20 ms before
// the next event, so the path is sampled at >= 50 Hz and the rest stays a rest.
const REST_MS = 100;
function fillRests(rec) {
  const t = [rec.t[0]], xy = [rec.xy[0]];
  for (let i = 1; i < rec.t.length; i++) {
    const prev = rec.t[i - 1];
    if (rec.t[i] - prev > REST_MS) {
      for (let u = prev + 20; u < rec.t[i] - 20; u += 20) { t.push(u); xy.push(rec.xy[i - 1]); }
    }
    t.push(rec.t[i]);
    xy.push(rec.xy[i]);
  }
  return { t, xy };
}
ws.addEventListener("pointerdown", (e) => {
  const p = eventPaper(e);
  ws.setPointerCapture(e.pointerId);
  if (mode() === "arrange") {
    const which = dist(p, S.object) <= S.config.puck_radius + 0.15 ? "object" : dist(p, S.start) <= 0.35 ? "start" : null;
    if (which) drag = { kind: "arrange", which, offset: [S[which][0] - p[0], S[which][1] - p[1]] };
    return;
  }
  if (dist(p, S.start) > 0.35) {
    status("Press on the hand start (the blue ring) to demonstrate.", "error");
    return;
  }
  drag = { kind: "demo", press: p, rec: { t: [], xy: [] } };
  S.drawn = null; S.achieved = null; S.reproduced = null;
  status("Drawing: move the hand, release to finish.");
});
function handAt(d, p) {
  return [S.start[0] + p[0] - d.press[0], S.start[1] + p[1] - d.press[1]];
}
ws.addEventListener("pointermove", (e) => {
  if (!drag) return;
  if (drag.kind === "arrange") {
    const p = eventPaper(e), v = S.config.view;
    const clamp = (x, lo, hi) => Math.min(hi, Math.max(lo, x));
    // kept inside the view, so that a marker dragged off the canvas can be taken back
    S[drag.which] = [clamp(p[0] + drag.offset[0], v.x0, v.x1), clamp(p[1] + drag.offset[1], v.y0, v.y1)];
    draw();
    return;
  }
  const events = e.getCoalescedEvents ? e.getCoalescedEvents() : [e];
  for (const ev of events.length ? events : [e]) {
    const p = handAt(drag, eventPaper(ev));
    if (!drag.rec.t.length) {
      if (dist(p, S.start) < 1e-6) continue;
      push(drag.rec, ev.timeStamp - 1000 / 60, S.start.slice());
    }
    push(drag.rec, ev.timeStamp, p);
  }
  S.drawn = drag.rec.xy;
  draw();
});
async function release(e) {
  if (!drag) return;
  const d = drag;
  drag = null;
  if (d.kind === "arrange") {
    S[d.which] = S[d.which].map((v) => Math.round(v * 1000) / 1000);
    if (d.which === "start") await updatePose().catch((err) => status(err.message, "error"));
    draw();
    return;
  }
  if (d.rec.t.length < 2) { status("No movement recorded.", "error"); return; }
  push(d.rec, e.timeStamp, handAt(d, eventPaper(e)));
  const rec = fillRests(d.rec), t0 = rec.t[0];
  const path = { t: rec.t.map((t) => (t - t0) / 1000), xy: rec.xy };
  await submitDemo(path);
}
ws.addEventListener("pointerup", release);
ws.addEventListener("pointercancel", () => {
  if (drag && drag.kind === "demo") status("The browser cancelled the pointer: nothing recorded.", "error");
  drag = null;
});

async function submitDemo(path) {
  let body;
  try {
    body = { ...context(), path };
  } catch (err) {
    status(err.message, "error");
    return;
  }
  const n = path.t.length, secs = path.t[n - 1];
  status(`Replaying ${n} samples (${secs.toFixed(1)} s, ${((n - 1) / secs).toFixed(0)} Hz) through the arm...`);
  try {
    const r = await api("POST", "/api/demos", body);
    S.achieved = r.achieved;
    S.selected = r.record.id;
    const p = r.path, rest = p.rest_s >= 0.05 ? ` (the ${p.rest_s.toFixed(1)} s of rest around it left out)` : "";
    status(`Stored ${r.record.id} (${r.record.task}): ${p.samples} samples at ${((p.samples - 1) / p.duration_s).toFixed(0)} Hz over ${p.duration_s.toFixed(1)} s of movement${rest}; the arm followed it within ${r.tracking.tracking_max.toPrecision(2)} units (RMS ${r.tracking.tracking_rms.toPrecision(2)}).`, "ok");
    await refresh();
  } catch (err) {
    S.achieved = null;
    status(`Refused, nothing stored: ${err.message}`, "error");
    draw();
  }
}

// ----------------------------------------------------------------- the lesson
function describe(rec) {
  const st = rec.studio || {};
  const sp = st.speech || {};
  const g = st.gesture || {};
  const parts = [];
  if (sp.kind === "word") parts.push(`"${sp.text}" (${sp.voice})`);
  else if (sp.kind === "recording") parts.push(`recorded ${sp.duration_s.toFixed(1)} s`);
  else parts.push("silent");
  if (g.kind === "drawn") parts.push("drawn gesture");
  else if (g.kind === "lasa") parts.push(`gesture ${g.shape}`);
  return parts.join(", ");
}
function renderLesson() {
  const list = $("demo-list");
  list.textContent = "";
  const demos = S.lesson.records.filter((r) => r.role === "demo");
  for (const rec of demos) {
    const li = document.createElement("li");
    li.dataset.id = rec.id;
    if (rec.id === S.selected) li.className = "selected";
    const tr = (rec.studio || {}).tracking;
    li.textContent = `${rec.id} [${rec.task}] ${describe(rec)}` + (tr ? `, tracking error ${tr.tracking_max.toPrecision(2)}` : "");
    li.addEventListener("click", () => { S.selected = rec.id; renderLesson(); draw(); });
    const del = document.createElement("button");
    del.textContent = "delete";
    del.className = "delete";
    del.addEventListener("click", async (ev) => {
      ev.stopPropagation();
      try {
        await api("DELETE", `/api/demos/${rec.id}`);
        status(`Deleted ${rec.id}.`, "ok");
        await refresh();
      } catch (err) { status(err.message, "error"); }
    });
    li.appendChild(del);
    list.appendChild(li);
  }
  const tests = S.lesson.records.length - demos.length;
  $("lesson-summary").textContent = `${demos.length} demonstrations, ${tests} tests`;
  renderGroups(S.lesson.learned);
  renderLearnState(demos.length);
}
// Whether Test can run, and why not: the learned model lives in the server's memory
// only, so a restarted server has the lesson but not what was learned from it.
function renderLearnState(nDemos) {
  const el = $("learn-state"), learned = S.lesson.learned;
  let text, stale = true;
  if (learned && learned.version === S.lesson.version) {
    text = "Learned from this lesson: Test is ready."; stale = false;
  } else if (learned) text = "The lesson changed since Learn: press Learn again before Test.";
  else if (S.restarted) text = "The server restarted: the demonstrations are as they were, but what Learn made was in its memory only. Press Learn again.";
  else if (nDemos < 2) text = "Show at least two demonstrations, then press Learn.";
  else text = "Nothing learned in this server run: press Learn before Test (what Learn makes is kept in the server's memory only, not in the lesson folder).";
  el.textContent = text;
  el.className = stale ? "stale" : "";
}
function renderGroups(learned) {
  const box = $("groups");
  box.textContent = "";
  if (!learned) return;
  const stale = learned.version !== S.lesson.version;
  for (const [name, groups] of Object.entries(learned.groups)) {
    const h = document.createElement("h3");
    const n = groups.filter((g) => g.group >= 0).length;
    h.textContent = `${name} learner: ` + (n ? `${n} group${n > 1 ? "s" : ""}` : "found no group (nothing to test with it)") + (stale ? " (lesson changed since: Learn again)" : "");
    box.appendChild(h);
    for (const g of groups) {
      const div = document.createElement("div");
      div.className = "group";
      div.dataset.learner = name;
      div.dataset.framing = g.framing || "";
      const trig = g.trigger && g.trigger.only ? "the only group: every context calls for it"
        : g.trigger && g.trigger.channels.length ? `triggered by ${g.trigger.channels.join(" + ")}` : "no one part of the context triggers it";
      div.innerHTML = "<h4></h4><div></div>";
      div.firstChild.textContent = g.group < 0 ? "not grouped" : `group ${g.group}: framing ${g.framing}, ${trig}`;
      div.lastChild.textContent = g.members.map((id) => {
        const rec = S.lesson.records.find((r) => r.id === id);
        return rec ? `${id} [${rec.task}]` : id;
      }).join(", ");
      box.appendChild(div);
    }
  }
}
async function refresh() {
  S.lesson = await api("GET", "/api/lesson");
  const run = S.lesson.revision[2];
  if (S.run && run !== S.run) {
    S.restarted = true;
    status("The server restarted: the lesson is as it was; press Learn again before Test.", "error");
  }
  S.run = run;
  renderLesson();
  draw();
}
// Another tab (or a browser elsewhere) may change the lesson: poll its revision.
async function poll() {
  try {
    const r = await api("GET", "/api/revision");
    if (JSON.stringify(r.revision) !== JSON.stringify(S.lesson.revision) && !drag) await refresh();
  } catch (err) { /* the server may be restarting: try again later */ }
  setTimeout(poll, 1500);
}

// ----------------------------------------------------------------- speech
$("say").addEventListener("click", () => {
  const text = $("word-text").value, voice = $("word-voice").value;
  const audio = new Audio(`/api/speech?text=${encodeURIComponent(text)}&voice=${encodeURIComponent(voice)}`);
  audio.play().catch((err) => status(`cannot play: ${err.message}`, "error"));
});
let recorder = null;
function encodeWav(chunks, rate) {
  const n = chunks.reduce((a, c) => a + c.length, 0);
  const buf = new ArrayBuffer(44 + 2 * n);
  const v = new DataView(buf);
  const str = (o, s) => [...s].forEach((ch, i) => v.setUint8(o + i, ch.charCodeAt(0)));
  str(0, "RIFF"); v.setUint32(4, 36 + 2 * n, true); str(8, "WAVE");
  str(12, "fmt "); v.setUint32(16, 16, true); v.setUint16(20, 1, true); v.setUint16(22, 1, true);
  v.setUint32(24, rate, true); v.setUint32(28, 2 * rate, true); v.setUint16(32, 2, true); v.setUint16(34, 16, true);
  str(36, "data"); v.setUint32(40, 2 * n, true);
  let o = 44;
  for (const c of chunks) for (const x of c) { v.setInt16(o, Math.max(-1, Math.min(1, x)) * 32767, true); o += 2; }
  return new Blob([buf], { type: "audio/wav" });
}
async function startRecording() {
  const stream = await navigator.mediaDevices.getUserMedia({
    audio: { echoCancellation: false, noiseSuppression: false, autoGainControl: false, channelCount: 1 },
  });
  const ac = new AudioContext();
  const src = ac.createMediaStreamSource(stream);
  const node = ac.createScriptProcessor(4096, 1, 1);
  const chunks = [];
  node.onaudioprocess = (ev) => chunks.push(new Float32Array(ev.inputBuffer.getChannelData(0)));
  src.connect(node);
  node.connect(ac.destination);
  const cap = S.config.limits.max_recording_s * 1000 - 300;
  recorder = { stream, ac, node, chunks, timer: setTimeout(stopRecording, cap) };
  $("record").textContent = "Stop";
  $("record-status").textContent = "recording...";
}
async function stopRecording() {
  if (!recorder) return;
  const r = recorder;
  recorder = null;
  clearTimeout(r.timer);
  r.node.disconnect();
  r.stream.getTracks().forEach((t) => t.stop());
  const rate = r.ac.sampleRate;
  await r.ac.close();
  $("record").textContent = "Record";
  const wav = encodeWav(r.chunks, rate);
  try {
    S.recording = await api("POST", "/api/recordings", wav, "audio/wav");
    $("speech-recording").checked = true;
    $("record-status").textContent = `recorded ${S.recording.duration_s.toFixed(2)} s at ${S.recording.sample_rate} Hz`;
    if (S.recording.cut_off.length)
      status(`The word seems cut off at its ${S.recording.cut_off.join(" and ")}: record it again, with a pause before and after.`, "warn");
  } catch (err) {
    S.recording = null;
    $("record-status").textContent = "no recording";
    status(`Recording refused: ${err.message}`, "error");
  }
}
$("record").addEventListener("click", () => {
  if (recorder) stopRecording();
  else startRecording().catch((err) => status(`microphone: ${err.message}`, "error"));
});

// ----------------------------------------------------------------- gesture pad
const pad = $("pad");
const pctx = pad.getContext("2d");
let padDown = false;
function padPoint(e) {
  const r = pad.getBoundingClientRect();
  return [2 * (e.clientX - r.left) / r.width - 1, 1 - 2 * (e.clientY - r.top) / r.height];
}
function drawPad() {
  pctx.clearRect(0, 0, pad.width, pad.height);
  pctx.strokeStyle = "#553399";
  pctx.lineWidth = 3;
  pctx.beginPath();
  S.pad.forEach(([x, y], i) => {
    const px = (x + 1) / 2 * pad.width, py = (1 - y) / 2 * pad.height;
    if (i === 0) pctx.moveTo(px, py); else pctx.lineTo(px, py);
  });
  pctx.stroke();
  $("pad-status").textContent = S.pad.length ? `${S.pad.length} points` : "pad empty";
}
pad.addEventListener("pointerdown", (e) => {
  pad.setPointerCapture(e.pointerId);
  padDown = true;
  S.pad = [padPoint(e)];
  $("gesture-drawn").checked = true;
  drawPad();
});
pad.addEventListener("pointermove", (e) => {
  if (!padDown) return;
  for (const ev of e.getCoalescedEvents ? e.getCoalescedEvents() : [e]) S.pad.push(padPoint(ev));
  drawPad();
});
pad.addEventListener("pointerup", () => { padDown = false; });
$("pad-clear").addEventListener("click", () => { S.pad = []; drawPad(); });

// ----------------------------------------------------------------- learn and test
$("learn-button").addEventListener("click", () => followLearn(null));
// Start Learn (job null) or follow a Learn already running (after a reload).
async function followLearn(job) {
  $("learn-button").disabled = true;
  $("learn-status").textContent = "starting";
  status("Learning from the lesson's demonstrations...");
  try {
    if (!job) job = (await api("POST", "/api/learn", {})).job;
    await pollJob(job, $("learn-progress"), $("learn-status"));
    await refresh();
    $("learn-status").textContent = "learned";
    status("Learned: the groups are below. Set a new context and press Go to test.", "ok");
  } catch (err) {
    $("learn-status").textContent = "";
    $("learn-progress").value = 0;
    status(`Learn failed: ${err.message}`, "error");
  } finally {
    $("learn-button").disabled = false;
  }
}
$("go").addEventListener("click", () => followTest(null));
// Start a Test of the context set on the page (job null) or follow one already running.
async function followTest(job) {
  $("go").disabled = true;
  status("Testing: selecting a group and reproducing it on the body...");
  try {
    if (!job) job = (await api("POST", "/api/tests", { ...context(), learner: $("test-learner").value })).job;
    const r = await pollJob(job, $("test-progress"), $("test-status"));
    S.reproduced = r.hand;
    S.lastTest = r;
    S.drawn = null; S.achieved = null;
    draw();
    const video = $("test-video");
    video.src = r.video;
    video.hidden = false;
    video.play().catch(() => {});
    // Which parts of the context, each alone, choose this group, and which another.
    const parts = Object.entries(r.channels || {});
    const agree = parts.filter(([, g]) => g === r.group).map(([ch]) => ch);
    const other = parts.filter(([, g]) => g !== r.group).map(([ch, g]) => `${ch} group ${g}`);
    const why = `chosen by ${agree.join(" and ") || "no part alone"}` + (other.length ? `; alone, ${other.join(", ")}` : "");
    $("test-status").textContent = `${r.test}: group ${r.group} (framing ${r.framing}, demos ${r.members.join(", ")}); ${why}` + (r.failure ? `; the body stopped: ${r.failure}` : "");
    status(`Tested ${r.test}: the ${r.learner} learner chose group ${r.group} (${r.framing} framing); green: the reproduced hand.`, "ok");
    $("test-status").dataset.group = r.group;
    await refresh();
  } catch (err) {
    $("test-status").textContent = "";
    $("test-progress").value = 0;
    status(`Test refused: ${err.message}`, "error");
  } finally {
    $("go").disabled = false;
  }
}

// ----------------------------------------------------------------- start
async function init() {
  S.config = await api("GET", "/api/config");
  S.object = S.config.defaults.object.slice();
  S.start = S.config.defaults.start.slice();
  for (const v of S.config.voices) $("word-voice").add(new Option(v, v));
  for (const s of S.config.lasa_shapes) $("lasa-shape").add(new Option(s, s));
  for (const l of S.config.learners) $("test-learner").add(new Option(l, l));
  await updatePose();
  await refresh();
  drawPad();
  status("Arrange the context, then demonstrate.");
  for (const j of S.lesson.jobs) (j.kind === "learn" ? followLearn : followTest)(j.job); // after a reload
  setTimeout(poll, 1500);
  document.body.dataset.ready = "1";
}
init().catch((err) => status(`cannot start: ${err.message}`, "error"));

// For tests and scripts: where a paper point is on the page (CSS pixels).
window.studio = {
  state: S,
  pagePoint(p) {
    const r = ws.getBoundingClientRect();
    const [x, y] = toPx(p);
    return [r.left + x * r.width / ws.width, r.top + y * r.height / ws.height];
  },
  padPoint(p) {
    const r = pad.getBoundingClientRect();
    return [r.left + (p[0] + 1) / 2 * r.width, r.top + (1 - p[1]) / 2 * r.height];
  },
};
