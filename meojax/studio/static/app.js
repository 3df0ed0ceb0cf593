// meojax studio: the page. Talks to the server's JSON API (docs/studio.md); draws with three.js.
import * as THREE from "three";
import { OrbitControls } from "/static/vendor/three/OrbitControls.js";

const $ = (id) => document.getElementById(id);
const COLOURS = { left: 0x1e88e5, right: 0xe53935, centre: 0x78909c };
const GHOST = 0x8e24aa;
const BESIDE_M = 1.2; // side by side: the second figure this far to the first's right

const state = {
  skeleton: null, session: null, motions: {}, viewed: null, compared: null,
  frame: 0, time: 0, playing: true, speed: 1, mode: "ghost", busy: false,
};
window.studio = state; // for the browser tests: what is on screen

async function api(path, options = {}) {
  const response = await fetch(path, options);
  const data = await response.json();
  if (!response.ok) throw new Error(data.error || `HTTP ${response.status}`);
  return data;
}
const post = (path, body) => api(path, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });

// ---------------------------------------------------------------------------------- the 3D view

const canvas = $("canvas");
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xfafafa);
const camera = new THREE.PerspectiveCamera(40, 1, 0.05, 200);
camera.position.set(2.6, 1.7, 3.4);
const controls = new OrbitControls(camera, canvas);
state.view = { camera, controls }; // for the tests
controls.target.set(0, 0.9, 0);
scene.add(new THREE.HemisphereLight(0xffffff, 0x888888, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(3, 6, 4);
scene.add(sun);
const GRID_M = 0.5; // the floor grid: 12 m across in 0.5 m squares, kept under the figure
const grid = new THREE.GridHelper(12, 24, 0x607d8b, 0xb0bec5);
scene.add(grid);

class Figure {
  constructor(skeleton, ghost) {
    this.group = new THREE.Group();
    this.parents = skeleton.parents;
    const material = (side) => new THREE.MeshStandardMaterial({
      color: ghost ? GHOST : COLOURS[side], transparent: ghost, opacity: ghost ? 0.35 : 1, depthWrite: !ghost,
    });
    const bone = new THREE.CylinderGeometry(0.022, 0.022, 1, 10);
    this.bones = skeleton.parents.map((p, j) => {
      if (p < 0) return null;
      const mesh = new THREE.Mesh(bone, material(skeleton.sides[j]));
      this.group.add(mesh);
      return mesh;
    });
    this.joints = skeleton.joints.map((name, j) => {
      const r = name === "head" ? 0.09 : 0.035;
      const mesh = new THREE.Mesh(new THREE.SphereGeometry(r, 16, 12), material(skeleton.sides[j]));
      this.group.add(mesh);
      return mesh;
    });
    scene.add(this.group);
  }
  pose(positions, offsetX = 0) {
    const up = new THREE.Vector3(0, 1, 0), a = new THREE.Vector3(), b = new THREE.Vector3(), d = new THREE.Vector3();
    positions.forEach((p, j) => this.joints[j].position.set(p[0] + offsetX, p[1], p[2]));
    this.bones.forEach((mesh, j) => {
      if (!mesh) return;
      a.set(...positions[this.parents[j]]); b.set(...positions[j]);
      d.subVectors(b, a);
      const length = d.length();
      mesh.position.addVectors(a, b).multiplyScalar(0.5).x += offsetX;
      mesh.scale.set(1, Math.max(length, 1e-4), 1);
      mesh.quaternion.setFromUnitVectors(up, d.normalize());
    });
  }
  set visible(v) { this.group.visible = v; }
}

let figure = null, ghost = null;

function resize() {
  const { clientWidth: w, clientHeight: h } = canvas.parentElement;
  renderer.setSize(w, h, false);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
}
new ResizeObserver(resize).observe(canvas.parentElement);

function draw() {
  const m = state.motions[state.viewed];
  if (!m || !figure) return;
  const f = Math.min(state.frame, m.num_frames - 1);
  figure.pose(m.positions[f]);
  const g = state.compared && state.motions[state.compared];
  ghost.visible = !!g;
  if (g) ghost.pose(g.positions[Math.min(f, g.num_frames - 1)], state.mode === "beside" ? BESIDE_M : 0);
  // the camera follows the root: the view keeps its angle and distance as the body moves
  const root = m.positions[f][0];
  const target = new THREE.Vector3(root[0] + (g && state.mode === "beside" ? BESIDE_M / 2 : 0), 0.9, root[2]);
  const shift = target.clone().sub(controls.target).multiplyScalar(0.15);
  controls.target.add(shift);
  camera.position.add(shift);
  grid.position.set(Math.round(controls.target.x / GRID_M) * GRID_M, 0, Math.round(controls.target.z / GRID_M) * GRID_M);
  controls.update();
  renderer.render(scene, camera);
  state.drawn = (state.drawn || 0) + 1;
  $("frame").textContent = `${f} / ${m.num_frames - 1}`;
  $("scrub").value = f;
  const cursor = document.querySelector("#timeline .cursor");
  if (cursor) cursor.style.left = `${(100 * f) / Math.max(m.num_frames - 1, 1)}%`;
}

let last = performance.now();
function tick(now) {
  const m = state.motions[state.viewed];
  if (m && state.playing) {
    state.time += ((now - last) / 1000) * m.fps * state.speed;
    state.frame = Math.floor(state.time) % m.num_frames;
  }
  last = now;
  draw();
  requestAnimationFrame(tick);
}

// ---------------------------------------------------------------------------------- the stack

async function motion(name) {
  if (!state.motions[name]) state.motions[name] = await api(`/api/motion/${name}`);
  return state.motions[name];
}

function entry(name) { return state.session.stack.find((e) => e.name === name); }

async function view(name) {
  await motion(name);
  state.viewed = name;
  if (state.compared === name) state.compared = null;
  const m = state.motions[name];
  $("scrub").max = m.num_frames - 1;
  state.frame = Math.min(state.frame, m.num_frames - 1);
  state.time = state.frame;
  renderStack();
  renderTimeline();
}

async function compare(name) {
  await motion(name);
  state.compared = name === state.viewed ? null : name;
  $("stop-compare").hidden = !state.compared;
  $("ghost-label").textContent = state.compared ? `${state.compared} (${state.mode === "ghost" ? "ghost" : "beside"})` : "";
  renderStack();
}

function renderStack() {
  const list = $("stack");
  list.replaceChildren(...state.session.stack.map((e) => {
    const li = document.createElement("li");
    li.dataset.name = e.name;
    li.className = (e.name === state.viewed ? "viewed " : "") + (e.name === state.compared ? "compared" : "");
    const said = e.instruction ? `“${e.instruction}”` : e.parent ? "a program typed by hand" : "the original motion";
    li.innerHTML = `<button class="compare" title="compare with the motion in view">compare</button>
      <div class="name"></div><div class="said"></div><div class="parent"></div>
      <details><summary>program</summary><pre></pre></details>
      <div class="downloads"><a href="/api/motion/${e.name}/download?format=bvh" download>BVH</a><a href="/api/motion/${e.name}/download?format=npz" download>npz</a></div>`;
    li.querySelector(".name").textContent = `${e.name} · ${e.num_frames} frames`;
    li.querySelector(".said").textContent = said;
    li.querySelector(".parent").textContent = e.parent ? `from ${e.parent}${e.navigation ? " (brought back)" : ""}` : "";
    li.querySelector("pre").textContent = e.program || "(none)";
    li.querySelector("details").hidden = !e.program;
    li.addEventListener("click", (ev) => {
      if (ev.target.closest(".compare")) compare(e.name);
      else if (!ev.target.closest("details, a")) view(e.name);
    });
    return li;
  }));
}

function renderTimeline() {
  const e = entry(state.viewed), m = state.motions[state.viewed];
  const bar = $("timeline");
  const at = (f) => `${(100 * f) / Math.max(m.num_frames - 1, 1)}%`;
  const marks = [];
  for (const [a, b] of e.windows) {
    const w = document.createElement("div");
    w.className = "window"; w.style.left = at(a); w.style.width = `calc(${at(b)} - ${at(a)} + 2px)`;
    w.title = `transition window, frames ${a}-${b}`;
    marks.push(w);
  }
  for (const f of e.keyframes) {
    const k = document.createElement("div");
    k.className = "key"; k.style.left = at(f); k.title = `keyframe ${f}`;
    marks.push(k);
  }
  for (const mo of e.moments) {
    const t = document.createElement("div");
    t.className = "moment"; t.style.left = at(mo.frame); t.title = `${mo.name}: frame ${mo.frame} (${mo.why})`;
    t.addEventListener("click", () => { state.playing = false; state.frame = state.time = mo.frame; playButton(); });
    marks.push(t);
  }
  const cursor = document.createElement("div");
  cursor.className = "cursor";
  bar.replaceChildren(...marks, cursor);
  $("marks").textContent = e.moments.length || e.keyframes.length
    ? [...e.moments.map((mo) => `${mo.name}: frame ${mo.frame}`), e.keyframes.length ? `keyframes ${span(e.keyframes)}` : ""].filter(Boolean).join(" · ")
    : (e.navigation ? "brought back: no program ran" : "");
}

function span(frames) {
  const runs = [];
  let start = frames[0], prev = frames[0];
  for (const f of [...frames.slice(1), null]) {
    if (f !== prev + 1) { runs.push(start === prev ? `${start}` : `${start}-${prev}`); start = f; }
    prev = f;
  }
  return runs.join(", ");
}

// ---------------------------------------------------------------------------------- steps

function status(text, kind = "") { const s = $("status"); s.textContent = text; s.className = kind; }
function log(text, kind = "") {
  const p = document.createElement("div");
  p.className = kind; p.textContent = text;
  $("log").append(p); $("log").scrollTop = $("log").scrollHeight;
}

async function refresh(view_name) {
  state.session = await api("/api/session");
  $("context").textContent = state.session.context;
  if (!state.session.names.includes(state.viewed)) state.viewed = null;
  if (!state.session.names.includes(state.compared)) state.compared = null;
  await view(view_name || state.viewed || state.session.latest);
}

async function step(start) {
  if (state.busy) return;
  state.busy = true;
  const began = performance.now();
  try {
    await start();
    let job;
    do {
      await new Promise((r) => setTimeout(r, 200));
      job = await api("/api/job");
      if (job.state === "running") status(`${job.stage} …`, "busy");
    } while (job.state === "running");
    if (job.state === "failed") {
      status("failed", "failed");
      (job.errors || [job.error]).forEach((e) => log(e, "err"));
      return;
    }
    const r = job.result;
    log(r.program.trim());
    log(`${r.saved} ← ${r.loaded} in ${(r.seconds.total ?? 0).toFixed(1)} s`);
    await refresh(r.saved);
    if ($("program").value === state.template) setTemplate();
    state.frame = state.time = 0; state.playing = true; playButton();
    state.lastStepSeconds = (performance.now() - began) / 1000;
    status(`${r.saved} is playing (${state.lastStepSeconds.toFixed(1)} s from asking)`);
  } catch (error) {
    status("failed", "failed");
    log(error.message, "err");
  } finally {
    state.busy = false;
  }
}

$("chat").addEventListener("submit", (ev) => {
  ev.preventDefault();
  const text = $("say").value.trim();
  if (!text) return;
  log(`> ${text}`, "you");
  $("say").value = "";
  step(() => post("/api/say", { text }));
});

$("run").addEventListener("click", () => step(() => post("/api/run", { program: $("program").value })));

// ---------------------------------------------------------------------------------- the editor

let explainTimer = null;
$("program").addEventListener("input", () => {
  clearTimeout(explainTimer);
  explainTimer = setTimeout(explainNow, 250);
});
$("program").addEventListener("scroll", () => { $("underlay").scrollTop = $("program").scrollTop; });

async function explainNow() {
  const text = $("program").value;
  const answer = await post("/api/explain", { program: text }).catch((e) => ({ errors: [{ line: 0, text: e.message }] }));
  if (text !== $("program").value) return; // typed on meanwhile
  state.problems = answer.errors || [];
  $("explain").textContent = answer.explain || "";
  $("problems").replaceChildren(...state.problems.map((e) => {
    const d = document.createElement("div");
    d.className = "problem"; d.textContent = e.text;
    return d;
  }));
  underline(text, state.problems);
}

function underline(text, problems) {
  const lines = text.split("\n");
  const html = lines.map((line, i) => {
    const here = problems.filter((p) => p.line === i + 1);
    if (!here.length) return escape(line);
    const col = Math.max(here[0].column - 1, 0);
    const word = (line.slice(col).match(/^\S+/) || [" "])[0];
    return `<mark class="line">${escape(line.slice(0, col))}<mark data-line="${i + 1}" data-column="${col + 1}">${escape(word)}</mark>${escape(line.slice(col + word.length))}</mark>`;
  });
  $("underlay").innerHTML = html.join("\n") + "\n";
}
const escape = (s) => s.replace(/[&<>]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;" }[c]));

// ---------------------------------------------------------------------------------- controls

function playButton() { $("play").textContent = state.playing ? "❚❚" : "▶"; }
$("play").addEventListener("click", () => { state.playing = !state.playing; state.time = state.frame; playButton(); });
$("scrub").addEventListener("input", () => { state.playing = false; state.frame = state.time = Number($("scrub").value); playButton(); });
$("speed").addEventListener("change", () => { state.speed = Number($("speed").value); });
$("compare-mode").addEventListener("change", () => { state.mode = $("compare-mode").value; compare(state.compared || state.viewed); });
$("stop-compare").addEventListener("click", () => compare(state.viewed));
document.addEventListener("keydown", (ev) => {
  if (ev.key === " " && !["INPUT", "TEXTAREA"].includes(document.activeElement.tagName)) {
    ev.preventDefault(); $("play").click();
  }
});

$("upload").addEventListener("change", async () => {
  const file = $("upload").files[0];
  if (!file) return;
  status(`opening ${file.name} …`, "busy");
  try {
    await api(`/api/upload?filename=${encodeURIComponent(file.name)}`, { method: "POST", headers: { "X-Meojax": "1" }, body: file });
    state.motions = {}; state.viewed = state.compared = null;
    await refresh();
    log(`opened ${file.name}: a new session`);
    status("ready");
  } catch (error) {
    status("failed", "failed");
    log(error.message, "err");
  }
  $("upload").value = "";
});

// ---------------------------------------------------------------------------------- start

function setTemplate() { // an example program for the newest motion, until the user types their own
  state.template = `load ${state.session.latest}\n# one or more edits, e.g.\nrotate right_knee flex at middle\nsave motion_${state.session.names.length}\n`;
  $("program").value = state.template;
  explainNow();
}

async function start() {
  state.skeleton = await api("/api/skeleton");
  figure = new Figure(state.skeleton, false);
  ghost = new Figure(state.skeleton, true);
  await refresh();
  const latest = entry(state.session.latest);
  setTemplate();
  resize();
  status(latest ? "ready" : "");
  state.ready = true;
  requestAnimationFrame(tick);
}
start().catch((error) => { status("failed", "failed"); log(error.message, "err"); });
