// qlearn's page: plain JavaScript against /api (no build step, no library).
"use strict";

const $ = (sel) => document.querySelector(sel);
const $$ = (sel) => Array.from(document.querySelectorAll(sel));

async function api(method, path, body) {
  const res = await fetch(path, {
    method,
    headers: body ? { "Content-Type": "application/json" } : {},
    body: body ? JSON.stringify(body) : undefined,
    credentials: "same-origin",
  });
  const data = await res.json();
  if (!res.ok) {
    const detail = Array.isArray(data.detail) ? data.detail.map((d) => d.msg).join("; ") : data.detail;
    throw new Error(detail || res.statusText);
  }
  return data;
}

// ------------------------------------------------------------------ tabs
$$("nav button[data-tab]").forEach((b) =>
  b.addEventListener("click", () => {
    $$("nav button[data-tab]").forEach((x) => x.classList.toggle("active", x === b));
    $$(".tab").forEach((t) => t.classList.toggle("active", t.id === b.dataset.tab));
  })
);

// ------------------------------------------------------------------ play
let game = null;
let side = "x";

function showGame(g) {
  game = g;
  $$("[data-cell]").forEach((cell) => {
    const i = Number(cell.dataset.cell);
    cell.textContent = g.board[i];
    const q = $("#show-q").checked && g.agent_q && g.agent_q[i] !== null && g.board[i] === "";
    if (q) {
      const tag = document.createElement("span");
      tag.className = "q";
      tag.textContent = g.agent_q[i].toFixed(2);
      cell.appendChild(tag);
    }
    cell.disabled = g.status !== "your-turn" || g.board[i] !== "";
  });
  $("[data-status]").dataset.status = g.status;
  $("[data-status]").textContent = g.status;
  const s = g.score;
  $("#score").textContent = `wins ${s.wins}, losses ${s.losses}, draws ${s.draws}`;
}

async function startGame(newSide) {
  $("#play-error").textContent = "";
  try {
    if (game && newSide === side) {
      showGame(await api("POST", `/api/games/${game.id}/new`));
    } else {
      side = newSide;
      showGame(await api("POST", "/api/games", { side, model: $("#model").value || "shipped" }));
    }
  } catch (e) {
    $("#play-error").textContent = e.message;
  }
}

$$("[data-side]").forEach((b) => b.addEventListener("click", () => startGame(b.dataset.side)));
$("[data-action=new-game]").addEventListener("click", () => startGame(side));
$("#show-q").addEventListener("change", () => game && showGame(game));
$$("[data-cell]").forEach((cell) =>
  cell.addEventListener("click", async () => {
    if (!game) return;
    try {
      showGame(await api("POST", `/api/games/${game.id}/move`, { cell: Number(cell.dataset.cell) }));
    } catch (e) {
      $("#play-error").textContent = e.message;
    }
  })
);

// ------------------------------------------------------------------ learn
let run = null;
let source = null;
const PIECES = [1, 10, 100, 1000, 10000];
const ARROWS = { "0,-1": "\u2190", "1,0": "\u2193", "0,1": "\u2192", "-1,0": "\u2191" };

function colour(v, lo, hi) {
  if (v === null) return "#000";
  const t = hi > lo ? (v - lo) / (hi - lo) : 0.5;
  const r = Math.round(255 * Math.min(1, 2 * t));
  const b = Math.round(255 * Math.min(1, 2 * (1 - t)));
  return `rgb(${r},${Math.round(120 + 60 * (1 - Math.abs(2 * t - 1)))},${b})`;
}

function drawPolicy(canvas, state, policy, marked) {
  const ctx = canvas.getContext("2d");
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const grid = state.grid;
  const values = state.q.map((row) => Math.max(...row.map((v) => (v === null ? -Infinity : v))));
  const finite = values.filter((v) => Number.isFinite(v));
  const lo = Math.min(...finite), hi = Math.max(...finite);
  if (grid) {
    const rows = grid.cells.length, cols = grid.cells[0].length;
    const w = canvas.width / cols, h = Math.min(canvas.height / rows, w);
    ctx.font = `${Math.round(h * 0.45)}px sans-serif`;
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    for (let s = 0; s < rows * cols; s++) {
      const r = Math.floor(s / cols), c = s % cols, letter = grid.cells[r][c];
      const acted = !"GHPC#".includes(letter);
      ctx.fillStyle = acted ? colour(values[s], lo, hi) : "#eee";
      ctx.fillRect(c * w, r * h, w - 1, h - 1);
      ctx.fillStyle = acted ? "#fff" : "#666";
      const move = grid.moves[policy[s]];
      ctx.fillText(acted ? ARROWS[move.join(",")] : letter, c * w + w / 2, r * h + h / 2);
      if (acted && marked.has(s)) {
        ctx.strokeStyle = "red";
        ctx.lineWidth = 3;
        ctx.strokeRect(c * w + 2, r * h + 2, w - 5, h - 5);
      }
    }
  } else {
    // not a grid: one strip per state, its greedy action written, red where not optimal
    const n = policy.length, per = Math.ceil(Math.sqrt(n)), w = canvas.width / per;
    ctx.font = `${Math.max(7, Math.round(w * 0.5))}px sans-serif`;
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    for (let s = 0; s < n; s++) {
      const r = Math.floor(s / per), c = s % per;
      ctx.fillStyle = marked.has(s) ? "#d33" : colour(values[s], lo, hi);
      ctx.fillRect(c * w, r * w, w - 1, w - 1);
      if (w > 12) {
        ctx.fillStyle = "#fff";
        ctx.fillText(String(policy[s]), c * w + w / 2, r * w + w / 2);
      }
    }
  }
}

function drawHeatmap(canvas, q) {
  const ctx = canvas.getContext("2d");
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const flat = q.flat().filter((v) => v !== null);
  const lo = Math.min(...flat), hi = Math.max(...flat);
  const h = canvas.height / q.length, w = canvas.width / q[0].length;
  q.forEach((row, s) =>
    row.forEach((v, a) => {
      ctx.fillStyle = colour(v, lo, hi);
      ctx.fillRect(a * w, s * h, Math.max(1, w - 1), Math.max(1, h));
    })
  );
}

function drawCurve(canvas, curve) {
  const ctx = canvas.getContext("2d");
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const pts = curve.filter((p) => p[1] !== null);
  if (pts.length < 1) return;
  const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
  const x0 = 0, x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys);
  const X = (x) => 30 + ((x - x0) / Math.max(1, x1 - x0)) * (canvas.width - 40);
  const Y = (y) => canvas.height - 20 - ((y - y0) / Math.max(1e-9, y1 - y0)) * (canvas.height - 40);
  ctx.strokeStyle = "#2b6cb0";
  ctx.lineWidth = 1.5;
  ctx.beginPath();
  pts.forEach((p, i) => (i ? ctx.lineTo(X(p[0]), Y(p[1])) : ctx.moveTo(X(p[0]), Y(p[1]))));
  ctx.stroke();
  ctx.fillStyle = "#555";
  ctx.font = "10px sans-serif";
  ctx.fillText(y1.toFixed(2), 2, 14);
  ctx.fillText(y0.toFixed(2), 2, canvas.height - 22);
  ctx.fillText(`${x1} episodes`, canvas.width - 90, canvas.height - 5);
}

function showRun(state) {
  run = state;
  $("#learn").dataset.run = state.id; // a hook for tests: which run the panels show
  const marked = new Set(state.disagreements);
  drawPolicy($("#learned"), state, state.greedy, marked);
  drawPolicy($("#planned"), { ...state, q: state.planned_q }, state.planned, new Set());
  drawHeatmap($("#heatmap"), state.q);
  drawCurve($("#curve"), state.curve);
  $("[data-field=episodes]").textContent = state.episodes;
  const u = state.last_update;
  $("#last-update").textContent = u
    ? `last update: s ${u.s}, ${u.action}, r ${u.r}, s' ${u.s_next}` +
      (u.terminated ? " (episode over)" : u.truncated ? " (cut at the time limit)" : "")
    : "";
  $("[data-field=gap]").textContent = state.gap === null ? "-" : state.gap.toPrecision(4);
  $("[data-field=agreement]").textContent =
    state.agreement === null ? "-" : `${(100 * state.agreement).toFixed(1)}%`;
  const dyna = state.model_gap !== undefined;  // a Dyna learner: its learned model
  document.querySelectorAll("[data-dyna]").forEach((el) => (el.hidden = !dyna));
  if (dyna) {
    const greedy = state.model_greedy || state.greedy;
    const wrong = new Set(
      greedy.map((a, s) => (state.optimal_actions[s][a] ? -1 : s)).filter((s) => s >= 0)
    );
    drawPolicy($("#model-planned"), state, greedy, state.model_greedy ? wrong : new Set());
    $("[data-field=model-gap]").textContent =
      state.model_gap === null ? "-" : state.model_gap.toPrecision(4);
  }
}

// The learners the server offers (/api/learners, from qlearn's registry), each with
// the options it reads: only those options are shown, and only those are sent.
let learners = {};

function showPlanning() {
  const reads = learners[$("#rule").value] || [];
  document.querySelectorAll("[data-option]").forEach((el) => {
    el.hidden = !reads.includes(el.dataset.option);
  });
  $("#planning-label").textContent = $("#planning").value;
}
$("#rule").addEventListener("change", showPlanning);
$("#planning").addEventListener("input", showPlanning);

function options() {
  const out = {};
  (learners[$("#rule").value] || []).forEach((name) => {
    if (name === "planning_steps") {
      out.planning_steps = Number($("#planning").value);
      return;
    }
    const text = $(`#opt-${name}`).value;
    if (text !== "") out[name] = Number(text);
  });
  return out;
}

async function loadLearners() {
  const found = await api("GET", "/api/learners");
  const select = $("#rule");
  found.learners.forEach((x) => {
    learners[x.name] = x.options;
    select.add(new Option(x.name, x.name));
  });
  select.value = "q";
  showPlanning();
}

function fail(e) {
  $("#learn-error").textContent = e.message;
}

async function loadProblems() {
  await loadLearners();
  const problems = await api("GET", "/api/problems");
  const select = $("#problem");
  Object.keys(problems).forEach((name) => select.add(new Option(name, name)));
  const fill = () => {
    const d = problems[select.value];
    $("#alpha").value = d.alpha;
    $("#gamma").value = d.gamma;
    $("#epsilon").value = d.epsilon;
  };
  select.addEventListener("change", fill);
  select.value = "frozenlake";
  fill();
  const models = await api("GET", "/api/models");
  models.models.forEach((m) => $("#model").add(new Option(m, m)));
}

function stop() {
  if (source) source.close();
  source = null;
}

// A new run of the settings shown. Run, One update and One episode make one first
// where there is none yet, so the page answers its first click.
async function startRun() {
  stop();
  $("#learn-error").textContent = "";
  showRun(
    await api("POST", "/api/runs", {
        problem: $("#problem").value,
        rule: $("#rule").value,
        alpha: Number($("#alpha").value),
        gamma: Number($("#gamma").value),
        epsilon: Number($("#epsilon").value),
        seed: Number($("#seed").value),
        ...options(),
    })
  );
}

async function currentRun() {
  if (!run) await startRun();
  return run;
}

$("[data-action=start-run]").addEventListener("click", () => startRun().catch(fail));

$("[data-action=train-step]").addEventListener("click", async () => {
  try {
    const r = await currentRun();
    showRun(await api("POST", `/api/runs/${r.id}/step`));
  } catch (e) {
    fail(e);
  }
});

$("[data-action=train-episode]").addEventListener("click", async () => {
  try {
    const r = await currentRun();
    showRun(await api("POST", `/api/runs/${r.id}/train`, { episodes: 1 }));
  } catch (e) {
    fail(e);
  }
});

// A stream's event between whole states carries the counts and the curve only.
function showProgress(p) {
  drawCurve($("#curve"), p.curve);
  $("[data-field=episodes]").textContent = p.episodes;
}

$("#speed").addEventListener("input", () => ($("#speed-label").textContent = PIECES[$("#speed").value]));

$("[data-action=run]").addEventListener("click", async () => {
  let r;
  try {
    r = await currentRun();
  } catch (e) {
    fail(e);
    return;
  }
  stop();
  // the run's learner bounds what one request may train (most_episodes)
  const piece = Math.min(PIECES[$("#speed").value], r.most_episodes);
  const episodes = Math.min(piece * 50, r.most_episodes);
  source = new EventSource(`/api/runs/${r.id}/stream?episodes=${episodes}&piece=${piece}`);
  source.onmessage = (ev) => {
    const state = JSON.parse(ev.data);
    if (state.partial) showProgress(state);
    else showRun(state);
  };
  source.addEventListener("done", stop);
  source.onerror = () => stop();
});
$("[data-action=stop]").addEventListener("click", stop);

// ------------------------------------------------------------------ route
const NODES = ["L1", "L2", "L3", "L4", "L5", "L6", "L7", "L8", "L9"];
const AT = (i) => [(i % 3) * 170, Math.floor(i / 3) * 170];
let routeStart = null;
let routeData = null;

function svg(tag, attrs, text) {
  const el = document.createElementNS("http://www.w3.org/2000/svg", tag);
  Object.entries(attrs).forEach(([k, v]) => el.setAttribute(k, v));
  if (text !== undefined) el.textContent = text;
  return el;
}

function drawFactory() {
  const root = $("#factory");
  root.innerHTML = "";
  const route = routeData ? routeData.route : [];
  if (routeData) {
    routeData.corridors.forEach(([a, b]) => {
      const [x1, y1] = AT(NODES.indexOf(a)), [x2, y2] = AT(NODES.indexOf(b));
      root.appendChild(svg("line", { x1, y1, x2, y2, stroke: "#ccc", "stroke-width": 8 }));
      const q = routeData.q;
      const i = NODES.indexOf(a), j = NODES.indexOf(b);
      root.appendChild(svg("text", { x: x1 + (x2 - x1) * 0.3 + 4, y: y1 + (y2 - y1) * 0.3 - 4 }, q[i][j].toFixed(0)));
      root.appendChild(svg("text", { x: x1 + (x2 - x1) * 0.7 + 4, y: y1 + (y2 - y1) * 0.7 - 4 }, q[j][i].toFixed(0)));
    });
    for (let k = 0; k + 1 < route.length; k++) {
      const [x1, y1] = AT(NODES.indexOf(route[k])), [x2, y2] = AT(NODES.indexOf(route[k + 1]));
      root.appendChild(svg("line", { x1, y1, x2, y2, stroke: "#d33", "stroke-width": 4, "data-route": "1" }));
    }
  }
  NODES.forEach((name, i) => {
    const [x, y] = AT(i);
    const g = svg("g", { "data-location": name, style: "cursor:pointer" });
    const fill = route.includes(name) ? "#d33" : name === routeStart ? "#e90" : "#2b6cb0";
    g.appendChild(svg("circle", { cx: x, cy: y, r: 24, fill }));
    g.appendChild(svg("text", { x, y: y + 4, "text-anchor": "middle", fill: "white" }, name));
    g.addEventListener("click", () => pick(name));
    root.appendChild(g);
  });
}

async function pick(name) {
  if (routeStart === null) {
    routeStart = name;
    routeData = null;
    $("#route-text").textContent = `from ${name} to ...`;
  } else {
    try {
      routeData = await api("GET", `/api/route?start=${routeStart}&end=${name}`);
      $("#route-text").textContent = routeData.route.join(" -> ");
    } catch (e) {
      $("#route-text").textContent = e.message;
    }
    routeStart = null;
  }
  drawFactory();
}

// ------------------------------------------------------------------ taxi
const TAXI_WALLS = [[0, 1], [1, 1], [3, 0], [4, 0], [3, 2], [4, 2]]; // a wall east of (row, col)

function drawTaxi(canvas, frame, locations) {
  const ctx = canvas.getContext("2d"), w = canvas.width / 5;
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  ctx.strokeStyle = "#ddd";
  for (let i = 0; i <= 5; i++) {
    ctx.strokeRect(0, 0, i * w, canvas.height);
    ctx.strokeRect(0, 0, canvas.width, i * w);
  }
  ctx.font = `${w * 0.35}px sans-serif`;
  locations.forEach(([r, c], i) => {
    ctx.fillStyle = "#999";
    ctx.fillText("RGYB"[i], c * w + 4, r * w + w * 0.35);
  });
  const [dr, dc] = locations[frame.destination];
  ctx.strokeStyle = "#d33";
  ctx.lineWidth = 3;
  ctx.strokeRect(dc * w + 3, dr * w + 3, w - 6, w - 6);
  ctx.strokeStyle = "#000";
  ctx.lineWidth = 4;
  TAXI_WALLS.forEach(([r, c]) => {
    ctx.beginPath();
    ctx.moveTo((c + 1) * w, r * w);
    ctx.lineTo((c + 1) * w, (r + 1) * w);
    ctx.stroke();
  });
  const [tr, tc] = frame.taxi;
  ctx.fillStyle = frame.passenger === 4 ? "#3a3" : "#ec0";
  ctx.fillRect(tc * w + w * 0.2, tr * w + w * 0.2, w * 0.6, w * 0.6);
  if (frame.passenger < 4) {
    const [pr, pc] = locations[frame.passenger];
    ctx.fillStyle = "#2b6cb0";
    ctx.beginPath();
    ctx.arc(pc * w + w / 2, pr * w + w / 2, w * 0.15, 0, 2 * Math.PI);
    ctx.fill();
  }
}

let taxiTimer = null;
$("[data-action=taxi-play]").addEventListener("click", async () => {
  if (taxiTimer) clearInterval(taxiTimer);
  const data = await api("GET", `/api/taxi/episodes?seed=${Number($("#taxi-seed").value)}`);
  let t = 0;
  const count = { trained: [0, 0], random: [0, 0] };
  taxiTimer = setInterval(() => {
    let moving = false;
    ["trained", "random"].forEach((who) => {
      const ep = data[who];
      const frame = ep.frames[Math.min(t, ep.frames.length - 1)];
      drawTaxi($(`#taxi-${who}`), frame, data.locations);
      if (t < ep.frames.length - 1) {
        moving = true;
        count[who][0] = t + 1;
        if (frame.reward !== null && frame.reward <= -10) count[who][1] += 1;
      }
      $(`[data-field=${who}-steps]`).textContent = count[who][0];
      $(`[data-field=${who}-penalties]`).textContent = count[who][1];
    });
    t += 1;
    if (!moving) clearInterval(taxiTimer);
  }, 60);
});

loadProblems().catch(fail);
drawFactory();
