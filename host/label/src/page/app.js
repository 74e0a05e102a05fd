"use strict";
// The labelling page: two behaviours on one clock (videos, image frames, the warehouse drawn
// natively, or only the words), each event marked under its side as it happens; answers by
// button or key. Rollouts are
// fetched once and cached, the next question's are fetched while the person watches this one
// (prefetch), and the next pair is shown only after the server says the answer is on disk.

const params = new URLSearchParams(location.search);
const TOKEN = params.get("token") || "";
// Steps per second of rollouts without a media frame rate (the warehouse drawn natively).
const STEPS_PER_S = 4;
const $ = (id) => document.getElementById(id);
const annotatorInput = $("annotator");
annotatorInput.value = params.get("annotator") || localStorage.getItem("tp2p-annotator") || DEFAULT_ANNOTATOR;
annotatorInput.addEventListener("change", () => localStorage.setItem("tp2p-annotator", annotatorInput.value));
let CLIENT = sessionStorage.getItem("tp2p-client");
if (!CLIENT) {
  CLIENT = Math.random().toString(36).slice(2) + Date.now().toString(36);
  sessionStorage.setItem("tp2p-client", CLIENT);
}

const cache = new Map();
let current = null;
let shownAt = 0;
let busy = false;
const clock = { t: 0, playing: false, last: 0 };

function api(path, body) {
  const opts = { headers: { "X-Token": TOKEN } };
  if (body !== undefined) {
    opts.method = "POST";
    opts.body = JSON.stringify(body);
    opts.headers["Content-Type"] = "application/json";
  }
  return fetch(path, opts).then((r) => {
    if (!r.ok) return r.text().then((t) => { throw new Error(r.status + " " + t); });
    return r.json();
  });
}

function rollout(id) {
  if (!cache.has(id)) cache.set(id, api("/api/rollout/" + id));
  return cache.get(id);
}

function annotator() { return annotatorInput.value.trim(); }

async function apply(reply) {
  for (const q of reply.questions) { rollout(q.left); rollout(q.right); }
  renderStatus(reply);
  const q = reply.questions[0];
  if (!q) { current = null; showNone(); return; }
  if (current && current.q.lease === q.lease) { setButtons(true); return; }
  const [left, right] = await Promise.all([rollout(q.left), rollout(q.right)]);
  current = { q, left, right };
  shownAt = performance.now();
  showPair();
}

function renderStatus(reply) {
  const s = reply.status;
  const used = s.answered + s.skipped;
  $("progress").textContent = reply.questions.length
    ? `question ${used + 1} of ${s.budget}` : `${used} of ${s.budget} asked`;
  $("progress").dataset.answered = s.answered;
  const leader = s.leader.length ? s.leader.join(" ") : "(empty word)";
  $("leader").textContent = `σmax candidate: ${leader} · P(best) ${s.p_best.toFixed(2)} · ${s.words} words · ${reply.strategy}`;
  const stop = $("stop");
  if (s.stop) {
    stop.hidden = false;
    stop.dataset.stop = s.stop;
    stop.textContent = s.stop === "confident"
      ? `Stop rule met: P(best) of the σmax candidate reached the threshold. ${s.answered} answers saved; you may close this page.`
      : `Budget spent: ${s.answered} answers saved; you may close this page.`;
  } else {
    stop.hidden = true;
  }
}

function showNone() {
  $("pair").style.visibility = "hidden";
  $("qid").textContent = "";
  document.body.dataset.lease = "";
  setButtons(false);
  $("undo").disabled = false;
}

function showPair() {
  $("pair").style.visibility = "visible";
  const q = current.q;
  $("qid").textContent = `q${q.q}:r${q.left}-r${q.right}`;
  document.body.dataset.lease = q.lease;
  for (const side of ["left", "right"]) setupVideo(side, current[side]);
  clock.t = 0;
  play(true);
  draw(); // the words and grids of the new pair, in the same task as its id
  setButtons(true);
}

function setButtons(on) {
  for (const b of document.querySelectorAll("button.answer")) b.disabled = !on;
  $("undo").disabled = !on && !current;
}

// What a side shows: its video, its image frames, the warehouse drawn from its states, or
// (none of these) only its word on the clock.
function kind(r) {
  if (r.video) return "video";
  if (r.frames > 0) return "frames";
  if (r.warehouse) return "warehouse";
  return "none";
}

// The side's steps per second on the clock: its media's fps, else the page's drawing rate.
function rate(r) { return r.fps || STEPS_PER_S; }

// When event e of r happens on the clock: its time in the media, else its step at the rate.
function eventTime(r, e) { return e.time_s ?? e.t / rate(r); }

function images(r) {
  if (!r.images) {
    r.images = Array.from({ length: r.frames }, (_, i) => {
      const im = new Image();
      im.src = `/media/${r.id}/${i + 1}?token=${encodeURIComponent(TOKEN)}`; // media 0: the video
      return im;
    });
  }
  return r.images;
}

function setupVideo(side, r) {
  const v = $(side + "-video");
  const c = $(side + "-canvas");
  const k = kind(r);
  $(side).dataset.kind = k;
  if (k === "video") {
    v.src = `/video/${r.id}?token=${encodeURIComponent(TOKEN)}`;
    v.hidden = false;
    c.hidden = true;
  } else {
    v.removeAttribute("src");
    v.hidden = true;
    c.hidden = false;
    c.width = 440;
    c.height = 240;
    delete c.dataset.frame;
    if (k === "frames") images(r);
  }
}

function sideDuration(side, r) {
  const v = $(side + "-video");
  switch (kind(r)) {
    case "video": return isFinite(v.duration) ? v.duration : 0;
    case "frames": return r.frames / r.fps;
    case "warehouse": return (r.warehouse.states.length - 1) / STEPS_PER_S;
    default: {
      const last = r.events.length ? eventTime(r, r.events[r.events.length - 1]) : 0;
      return Math.max(last, (r.steps || 0) / rate(r));
    }
  }
}

function duration() {
  return Math.max(sideDuration("left", current.left), sideDuration("right", current.right));
}

// The step button's rate: the finer of the two sides.
function stepRate() { return Math.max(rate(current.left), rate(current.right)); }

function play(on) {
  clock.playing = on;
  clock.last = performance.now();
  $("play").textContent = on ? "❚❚ pause" : "▶ play";
  for (const side of ["left", "right"]) {
    const v = $(side + "-video");
    if (!v.hidden) { if (on) v.play().catch(() => {}); else v.pause(); }
  }
}

function tick(now) {
  if (current) {
    if (clock.playing) {
      clock.t += (now - clock.last) / 1000 * Number($("speed").value);
      if (clock.t >= duration()) { clock.t = duration(); play(false); }
    }
    clock.last = now;
    draw();
  }
  requestAnimationFrame(tick);
}

function draw() {
  $("time").textContent = `t = ${clock.t.toFixed(2)} s`;
  for (const side of ["left", "right"]) {
    const r = current[side];
    const c = $(side + "-canvas");
    const at = (fps, n) => Math.min(Math.floor(clock.t * fps + 1e-9), n - 1);
    switch (kind(r)) {
      case "video": {
        const v = $(side + "-video");
        v.playbackRate = Number($("speed").value);
        // Playing, a video drifts a little and is sought back past 0.15 s; paused (after a step or
        // a pause) it shows the clock's time exactly.
        // Past its end (the other side is longer) it shows its last frame.
        const tolerance = clock.playing ? 0.15 : 0.02;
        const target = Math.min(clock.t, v.duration || 0);
        if (Math.abs(v.currentTime - target) > tolerance) v.currentTime = target;
        break;
      }
      case "frames": drawFrame(c, images(r), at(r.fps, r.frames)); break;
      case "warehouse": {
        const states = r.warehouse.states;
        drawGrid(c, r.warehouse.env, states[at(STEPS_PER_S, states.length)].state);
        break;
      }
      default: drawBlank(c);
    }
    drawWord($(side + "-word"), r);
  }
}

// Frame i of a rollout's images, once it has loaded (the last loaded one stays until then).
function drawFrame(canvas, ims, i) {
  const im = ims[i];
  if (!im || !im.complete || !im.naturalWidth || canvas.dataset.frame === String(i)) return;
  if (canvas.width !== im.naturalWidth || canvas.height !== im.naturalHeight) {
    canvas.width = im.naturalWidth;
    canvas.height = im.naturalHeight;
  }
  canvas.getContext("2d").drawImage(im, 0, 0);
  canvas.dataset.frame = String(i);
}

function drawBlank(canvas) {
  if (canvas.dataset.frame === "none") return;
  const ctx = canvas.getContext("2d");
  ctx.fillStyle = "#111";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.fillStyle = "#bbb";
  ctx.font = "16px DejaVu Sans, sans-serif";
  ctx.fillText("no video or frames: the events below follow the clock", 12, canvas.height / 2);
  canvas.dataset.frame = "none";
}

// The word under a side: each event marked once the clock passes its time, the latest one
// highlighted for a second as it happens.
const RECENT_S = 1;

function drawWord(ol, r) {
  const times = r.events.map((e) => eventTime(r, e));
  const done = times.filter((t) => t <= clock.t + 1e-9).length;
  const recent = done > 0 && clock.t - times[done - 1] < RECENT_S;
  const key = `${r.id}:${done}:${recent}`;
  if (ol.dataset.key === key) return;
  ol.dataset.key = key;
  ol.replaceChildren(...r.events.map((e, i) => {
    const li = document.createElement("li");
    li.textContent = e.event;
    li.className = i < done ? (recent && i === done - 1 ? "done now" : "done") : "later";
    li.dataset.time = times[i].toFixed(3);
    li.dataset.at = `${times[i].toFixed(1)} s`;
    li.title = `step ${e.t}, ${times[i].toFixed(2)} s`;
    return li;
  }));
  ol.classList.toggle("empty", r.events.length === 0);
}

const COLORS = { red: "#ff3030", green: "#30c030", blue: "#3060ff", purple: "#a050e0", yellow: "#f0e020", grey: "#909090" };

function drawGrid(canvas, env, s) {
  const W = env.config.width, H = env.config.height;
  const ctx = canvas.getContext("2d");
  const cell = Math.floor(Math.min(canvas.width / W, canvas.height / H));
  ctx.fillStyle = "#111";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  const wall = Math.floor(W / 2);
  const at = (x, y) => [x * cell, y * cell];
  for (let y = 0; y < H; y++) {
    for (let x = 0; x < W; x++) {
      const [px, py] = at(x, y);
      const border = x === 0 || y === 0 || x === W - 1 || y === H - 1;
      if (border || (x === wall && y !== env.layout.door_y)) {
        ctx.fillStyle = "#777";
        ctx.fillRect(px, py, cell, cell);
      } else {
        ctx.strokeStyle = "#333";
        ctx.strokeRect(px + 0.5, py + 0.5, cell - 1, cell - 1);
      }
    }
  }
  const keyColor = COLORS[env.config.key_color] || "#ff0";
  const boxColor = COLORS[env.config.box_color] || "#a5e";
  const [dx, dy] = at(wall, env.layout.door_y);
  ctx.strokeStyle = keyColor;
  ctx.lineWidth = 3;
  if (s.door === "locked") { ctx.fillStyle = keyColor; ctx.fillRect(dx + 2, dy + 2, cell - 4, cell - 4); }
  else if (s.door === "closed") { ctx.strokeRect(dx + 3, dy + 3, cell - 6, cell - 6); }
  else { ctx.strokeRect(dx + 2, dy + 2, 4, cell - 4); }
  ctx.lineWidth = 1;
  const carried = [];
  if (s.key.floor) drawKey(ctx, ...at(s.key.floor.x, s.key.floor.y), cell, keyColor);
  else if (s.key === "carried") carried.push(["key", keyColor]);
  if (s.box.floor) drawBox(ctx, ...at(s.box.floor.x, s.box.floor.y), cell, boxColor);
  else if (s.box === "carried") carried.push(["box", boxColor]);
  drawAgent(ctx, ...at(s.agent.x, s.agent.y), cell, s.dir);
  ctx.font = `${Math.max(10, cell / 3)}px DejaVu Sans, sans-serif`;
  ctx.fillStyle = "#eee";
  ctx.fillText(carried.length ? "carrying " + carried.map((c) => c[0]).join(", ") : "", 4, canvas.height - 4);
}

function drawKey(ctx, x, y, c, color) {
  ctx.fillStyle = color;
  ctx.beginPath();
  ctx.arc(x + c * 0.35, y + c * 0.5, c * 0.18, 0, 2 * Math.PI);
  ctx.fill();
  ctx.fillRect(x + c * 0.45, y + c * 0.45, c * 0.4, c * 0.1);
  ctx.fillRect(x + c * 0.72, y + c * 0.5, c * 0.08, c * 0.18);
}

function drawBox(ctx, x, y, c, color) {
  ctx.strokeStyle = color;
  ctx.lineWidth = 3;
  ctx.strokeRect(x + c * 0.15, y + c * 0.15, c * 0.7, c * 0.7);
  ctx.beginPath();
  ctx.moveTo(x + c * 0.15, y + c * 0.5);
  ctx.lineTo(x + c * 0.85, y + c * 0.5);
  ctx.stroke();
  ctx.lineWidth = 1;
}

function drawAgent(ctx, x, y, c, dir) {
  const angle = { right: 0, down: Math.PI / 2, left: Math.PI, up: -Math.PI / 2 }[dir] || 0;
  ctx.save();
  ctx.translate(x + c / 2, y + c / 2);
  ctx.rotate(angle);
  ctx.fillStyle = "#f33";
  ctx.beginPath();
  ctx.moveTo(c * 0.35, 0);
  ctx.lineTo(-c * 0.3, -c * 0.28);
  ctx.lineTo(-c * 0.3, c * 0.28);
  ctx.closePath();
  ctx.fill();
  ctx.restore();
}

function answer(verdict) {
  if (!current || busy) return;
  busy = true;
  setButtons(false);
  const body = {
    client: CLIENT, annotator: annotator(), lease: current.q.lease, verdict,
    time_s: (performance.now() - shownAt) / 1000,
  };
  // Not busy any more once the server has acknowledged: the next pair may be answered as
  // soon as it is shown (its id appears in the same task as `current`).
  api("/api/answer", body)
    .then((reply) => {
      current = null;
      busy = false;
      $("saved").textContent = verdict === "skip" ? "skipped" : "answer saved";
      return apply(reply);
    })
    .catch((e) => { busy = false; $("saved").textContent = "not saved: " + e.message; return refresh(); });
}

function undo() {
  if (busy) return;
  busy = true;
  api("/api/undo", { client: CLIENT, annotator: annotator() })
    .then((reply) => {
      current = null;
      busy = false;
      $("saved").textContent = reply.undone ? "withdrawn: " + reply.undone : "nothing to undo";
      return apply(reply);
    })
    .catch((e) => { busy = false; $("saved").textContent = "undo failed: " + e.message; });
}

function refresh() {
  return api("/api/questions?client=" + encodeURIComponent(CLIENT)).then(apply);
}

$("left-better").onclick = () => answer("left");
$("right-better").onclick = () => answer("right");
$("equal").onclick = () => answer("equal");
$("skip").onclick = () => answer("skip");
$("undo").onclick = undo;
$("play").onclick = () => play(!clock.playing);
$("step").onclick = () => {
  if (!current) return;
  play(false);
  const k = stepRate();
  clock.t = Math.min((Math.floor(clock.t * k + 1e-9) + 1) / k, duration());
};
$("replay").onclick = () => { clock.t = 0; play(true); };

document.addEventListener("keydown", (e) => {
  if (e.target === annotatorInput || e.ctrlKey || e.metaKey || e.altKey) return;
  const actions = {
    ArrowLeft: () => answer("left"), ArrowRight: () => answer("right"), ArrowDown: () => answer("equal"),
    s: () => answer("skip"), u: undo, Backspace: undo, " ": () => play(!clock.playing),
    ".": () => $("step").click(), r: () => $("replay").click(),
  };
  const f = actions[e.key];
  if (f) { e.preventDefault(); f(); }
});

refresh().catch((e) => { $("progress").textContent = "cannot reach the labelling server: " + e.message; });
requestAnimationFrame(tick);
