// The monitor's page: a Foxglove WebSocket client (foxglove.websocket.v1,
// JSON channels) drawing the fleet on a map, the slot metrics as charts and
// the actors' health as a table.  No library, no build step.
"use strict";

const CHART_POINTS = 400;  // slots kept per chart
const CHARTS = [
  ["coverage", "coverage", 0, 1],
  ["jain", "Jain's index", 0, 1],
  ["handoffs", "handoffs per slot", 0, null],
  ["reward", "reward", null, null],
  ["energy_efficiency_bps_per_w", "energy efficiency (bit/s/W)", 0, null],
];
const NODE_COLOURS = ["#7f7f7f", "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                      "#8c564b", "#e377c2", "#bcbd22", "#17becf"];
const nodeColour = (id) => NODE_COLOURS[id % NODE_COLOURS.length];

const state = {
  channels: new Map(),       // subscription id -> topic
  fleet: null, users: null,
  series: Object.fromEntries(CHARTS.map(([key]) => [key, []])),
  frames: 0, allowFaults: false, drawPending: false,
};

const $ = (id) => document.getElementById(id);

function connect() {
  const ws = new WebSocket(`ws://${location.host}/`, ["foxglove.websocket.v1"]);
  ws.binaryType = "arraybuffer";
  ws.onopen = () => { $("connection").textContent = "connected"; $("connection").className = "ok"; };
  ws.onclose = () => {
    $("connection").textContent = "disconnected, retrying";
    $("connection").className = "bad";
    state.channels.clear();
    setTimeout(connect, 1000);
  };
  ws.onmessage = (ev) => {
    if (typeof ev.data === "string") onText(ws, JSON.parse(ev.data));
    else onBinary(new DataView(ev.data));
  };
}

function onText(ws, msg) {
  if (msg.op === "serverInfo") {
    state.allowFaults = msg.metadata && msg.metadata.allow_faults === "true";
    $("fault-head").textContent = state.allowFaults ? "fault" : "";
  } else if (msg.op === "advertise") {
    const subscriptions = msg.channels.map((c) => {
      state.channels.set(c.id, c.topic);  // subscription id = channel id
      return { id: c.id, channelId: c.id };
    });
    ws.send(JSON.stringify({ op: "subscribe", subscriptions }));
  } else if (msg.op === "status") {
    const line = document.createElement("div");
    line.textContent = `server: ${msg.message}`;
    $("status-log").prepend(line);
  }
}

function onBinary(view) {
  if (view.getUint8(0) !== 0x01) return;  // message data only
  const topic = state.channels.get(view.getUint32(1, true));
  const payload = new Uint8Array(view.buffer, view.byteOffset + 13, view.byteLength - 13);
  const msg = JSON.parse(new TextDecoder().decode(payload));
  if (topic === "/fleet") { state.fleet = msg; state.frames += 1; scheduleDraw(); }
  else if (topic === "/users") { state.users = msg; scheduleDraw(); }
  else if (topic === "/metrics") addMetrics(msg);
  else if (topic === "/health") showHealth(msg);
  else if (topic === "/learner") showLearner(msg);
}

function scheduleDraw() {
  if (state.drawPending) return;
  state.drawPending = true;
  requestAnimationFrame(() => { state.drawPending = false; drawMap(); drawCharts(); });
}

function drawMap() {
  const f = state.fleet;
  if (!f) return;
  const canvas = $("map"), g = canvas.getContext("2d");
  const s = canvas.width / f.area_size_m;   // pixels per metre
  const px = (x) => x * s, py = (y) => canvas.height - y * s;  // y up
  g.clearRect(0, 0, canvas.width, canvas.height);
  g.strokeStyle = "#ddd";
  for (let m = 0; m <= f.area_size_m; m += 100) {
    g.beginPath(); g.moveTo(px(m), 0); g.lineTo(px(m), canvas.height); g.stroke();
    g.beginPath(); g.moveTo(0, py(m)); g.lineTo(canvas.width, py(m)); g.stroke();
  }
  for (const n of f.nodes) {  // footprints below everything
    if (n.kind !== "uav" || !n.alive) continue;
    g.fillStyle = nodeColour(n.id) + "22";
    g.beginPath(); g.arc(px(n.x_m), py(n.y_m), n.footprint_radius_m * s, 0, 2 * Math.PI); g.fill();
  }
  const u = state.users;
  if (u) {
    for (let i = 0; i < u.x_m.length; ++i) {
      g.fillStyle = u.node[i] >= 0 ? nodeColour(u.node[i]) : "#000";
      g.fillRect(px(u.x_m[i]) - 2, py(u.y_m[i]) - 2, 4, 4);
    }
  }
  for (const n of f.nodes) {
    const x = px(n.x_m), y = py(n.y_m);
    g.lineWidth = 2;
    if (n.kind === "gbs") {
      g.fillStyle = nodeColour(0); g.fillRect(x - 8, y - 8, 16, 16);
      g.fillStyle = "#000"; g.fillText(`GBS (${n.serving_users})`, x + 10, y + 4);
      continue;
    }
    if (n.alive) {
      g.fillStyle = nodeColour(n.id);
      g.beginPath(); g.arc(x, y, 8, 0, 2 * Math.PI); g.fill();
      g.fillStyle = "#000";
      g.fillText(`UAV ${n.uav} ${Math.round(n.z_m)} m (${n.serving_users})`, x + 10, y + 4);
    } else {  // a failed UAV: a red cross where it went down
      g.strokeStyle = "#b71c1c";
      g.beginPath(); g.moveTo(x - 8, y - 8); g.lineTo(x + 8, y + 8);
      g.moveTo(x + 8, y - 8); g.lineTo(x - 8, y + 8); g.stroke();
      g.fillStyle = "#b71c1c"; g.fillText(`UAV ${n.uav} failed`, x + 10, y + 4);
    }
  }
  $("episode").textContent = f.episode;
  $("slot").textContent = `${f.slot + 1}/${f.episode_slots}`;
  $("phase").textContent = f.phase;
  $("scenario").textContent = f.scenario;
  $("alive-uavs").textContent = f.alive_uavs;
  $("frames").textContent = state.frames;
  $("legend").innerHTML = f.nodes.map((n) =>
    `<span style="color:${nodeColour(n.id)}">&#9632; ${n.kind === "gbs" ? "GBS" : "UAV " + n.uav}</span>`).join("");
}

function buildCharts() {
  for (const [key, label] of CHARTS) {
    const box = document.createElement("div");
    box.innerHTML = `<div class="chart-label">${label}: <b id="value-${key}">-</b></div>` +
      `<canvas class="chart" id="chart-${key}" width="480" height="64"></canvas>`;
    $("charts").appendChild(box);
  }
}

// Metrics are stored as they come and drawn with the map, once per frame
// the browser paints: a page that redraws per message costs the machine
// that trains (both share its cores in the local deployment).
function addMetrics(m) {
  for (const [key] of CHARTS) {
    const series = state.series[key];
    series.push(m[key]);
    if (series.length > CHART_POINTS) series.shift();
    $(`value-${key}`).textContent = m[key];
  }
  $("charts").dataset.points = state.series.coverage.length;
  scheduleDraw();
}

function drawCharts() {
  for (const [key, , lo, hi] of CHARTS) drawChart($(`chart-${key}`), state.series[key], lo, hi);
}

function drawChart(canvas, series, lo, hi) {
  const g = canvas.getContext("2d");
  g.clearRect(0, 0, canvas.width, canvas.height);
  if (series.length < 2) return;
  const min = lo !== null ? lo : Math.min(...series);
  let max = hi !== null ? hi : Math.max(...series);
  if (max <= min) max = min + 1;
  g.strokeStyle = "#1f77b4";
  g.beginPath();
  series.forEach((v, i) => {
    const x = (i / (CHART_POINTS - 1)) * canvas.width;
    const y = canvas.height - ((v - min) / (max - min)) * (canvas.height - 4) - 2;
    if (i === 0) g.moveTo(x, y); else g.lineTo(x, y);
  });
  g.stroke();
}

function showHealth(h) {
  // Rows are made once and then updated in place, so that a button stays
  // the same element (a click is never lost to a redraw).
  const body = $("health").querySelector("tbody");
  while (body.rows.length > h.actors.length) body.deleteRow(-1);
  while (body.rows.length < h.actors.length) {
    const row = body.insertRow();
    for (let c = 0; c < 7; ++c) row.insertCell();
    const agent = body.rows.length - 1;
    if (state.allowFaults) {
      const b = document.createElement("button");
      b.onclick = () => fetch(`/fault/${b.textContent}/${agent}`, { method: "POST" });
      row.cells[6].appendChild(b);
    }
  }
  h.actors.forEach((a, k) => {
    const cells = body.rows[k].cells;
    const values = [a.agent, a.present ? "yes" : "no", a.policy_version, a.missed_slots,
                    a.round_trip_p50_us, a.round_trip_p99_us];
    values.forEach((v, c) => { if (cells[c].textContent !== String(v)) cells[c].textContent = v; });
    cells[1].className = a.present ? "" : "dead";
    const b = cells[6].querySelector("button");
    if (b) b.textContent = a.present ? "kill" : "restart";
  });
}

function showLearner(p) {
  $("learner").textContent =
    `${p.method}: update ${p.update}, policy v${p.policy_version}, episode ` +
    `${p.episodes_done}/${p.episodes_total}, mean coverage ${p.mean_coverage}, ` +
    `mean reward ${p.mean_reward}, ${p.seconds_per_episode} s/episode ` +
    `(rollout ${p.rollout_s} s, update ${p.update_s} s)`;
}

buildCharts();
connect();
