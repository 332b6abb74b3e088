// The hump-tower page: keeps the state the server pushes over /ws and draws it.
// The server sends a "snapshot" on (re)connecting and after a seek, then patches:
// "cut" (one cut, whole), "yard" (wind, tracks, diagnostics, metrics, calibration),
// "clock" and "player" (bag mode).  Units: m, m/s, s, kg, as the keys say.
"use strict";
(() => {
  const $ = (id) => document.getElementById(id);
  const S = {
    mode: null, layout: null, cuts: new Map(), yard: null, player: null, nowS: null,
    nowAt: 0, focus: null, sort: { key: "released_s", dir: -1 }, filter: "",
    flaggedOnly: false, seen: {}, snapshots: 0, patches: 0, perf: [], connected: false,
  };
  const api = { state: S, chart: null, chartData: () => (api.chart ? api.chart.data : null) };
  window.humpDashboard = api;

  const fmt = (v, digits) => (v === null || v === undefined ? "-" : v.toFixed(digits));
  const esc = (s) => String(s).replace(/[&<>"']/g, (c) => `&#${c.charCodeAt(0)};`);
  const last = (a) => a[a.length - 1];

  // ---------------------------------------------------------------- connection
  let retryMs = 250;
  function connect() {
    const proto = location.protocol === "https:" ? "wss" : "ws";
    const ws = new WebSocket(`${proto}://${location.host}/ws`);
    api.socket = ws;
    ws.onopen = () => { retryMs = 250; setConn(true); };
    ws.onclose = () => {
      setConn(false);
      setTimeout(connect, retryMs);
      retryMs = Math.min(retryMs * 2, 2000);
    };
    ws.onmessage = (ev) => {
      const t0 = performance.now();
      const msg = JSON.parse(ev.data);
      handle(msg);
      S.perf.push({ type: msg.type, ms: performance.now() - t0, cuts: S.cuts.size });
      if (S.perf.length > 5000) S.perf.splice(0, 1000);
    };
  }
  function setConn(ok) {
    S.connected = ok;
    const el = $("conn");
    el.dataset.state = ok ? "connected" : "reconnecting";
    el.textContent = ok ? "connected" : "reconnecting";
  }
  function send(command) {
    if (api.socket && api.socket.readyState === WebSocket.OPEN) api.socket.send(JSON.stringify(command));
  }

  // ---------------------------------------------------------------- state
  function setNow(nowS) {
    if (nowS !== null && nowS !== undefined) { S.nowS = nowS; S.nowAt = performance.now(); }
  }
  function handle(msg) {
    setNow(msg.now_s);
    if (msg.type === "snapshot") {
      S.snapshots += 1;
      S.mode = msg.mode;
      S.cuts = new Map();
      for (const c of msg.cuts) upsert(c);
      S.player = msg.player;
      if (!S.layout || JSON.stringify(S.layout) !== JSON.stringify(msg.layout)) {
        S.layout = msg.layout;
        drawTree();
      }
      S.yard = msg.yard;
      renderHeader(); renderYardState(); renderTable(); renderFocus(); renderYard();
      return;
    }
    S.patches += 1;
    if (msg.type === "cut") {
      upsert(msg.cut);
      dirty.table = true;
      if (!S.focus || S.focus === msg.cut.cut_id) dirty.focus = true;
      schedule();
    } else if (msg.type === "yard") {
      S.yard = msg;
      renderYardState();
    } else if (msg.type === "player") {
      S.player = msg.player;
      renderHeader();
    }
  }
  // Tables and charts are redrawn once per animation frame, however many patches came.
  const dirty = { table: false, focus: false };
  let frame = 0;
  function schedule() {
    if (!frame) frame = requestAnimationFrame(flush);
  }
  function flush() {
    frame = 0;
    const t0 = performance.now();
    if (dirty.table) renderTable();
    if (dirty.focus) renderFocus();
    dirty.table = dirty.focus = false;
    S.perf.push({ type: "render", ms: performance.now() - t0, cuts: S.cuts.size });
  }
  function upsert(cut) {
    if (cut.envelope && !(cut.cut_id in S.seen)) S.seen[cut.cut_id] = Date.now();
    S.cuts.delete(cut.cut_id);  // keep insertion order = order of the latest change
    S.cuts.set(cut.cut_id, cut);
  }
  function focusCut() {
    if (S.focus && S.cuts.has(S.focus)) return S.cuts.get(S.focus);
    let latest = null;
    for (const c of S.cuts.values()) {
      if (c.envelope && (!latest || c.released_s >= latest.released_s)) latest = c;
    }
    return latest;
  }
  // yard time now [s since epoch]: the wall clock live; the player's clock in bag mode
  function yardNow() {
    if (S.mode === "bag") {
      if (S.nowS === null) return null;
      const rate = S.player && S.player.playing ? S.player.rate : 0;
      return S.nowS + ((performance.now() - S.nowAt) / 1000) * rate;
    }
    return Date.now() / 1000;
  }

  // ---------------------------------------------------------------- header and controls
  function hms(s) { return new Date(s * 1000).toISOString().substring(11, 19); }
  function renderHeader() {
    $("mode").textContent = S.mode === "bag" ? "recorded day" : "live";
    $("yard-name").textContent = S.layout ? `yard ${S.layout.name}` : "";
    const p = S.player;
    $("player").hidden = !p;
    if (!p) return;
    $("play").textContent = p.playing ? "pause" : "play";
    $("play").dataset.playing = p.playing;
    const rate = $("rate");
    if (rate.options.length !== p.rates.length) {
      rate.innerHTML = p.rates.map((r) => `<option value="${r}">${r}x</option>`).join("");
    }
    rate.value = String(p.rate);
    const seek = $("seek");
    seek.max = String(Math.ceil(p.duration_s));
    if (document.activeElement !== seek) seek.value = String(Math.round(p.position_s));
    $("position").textContent = `${fmt(p.position_s, 0)} / ${fmt(p.duration_s, 0)} s`;
    $("position").dataset.position = p.position_s;
  }
  $("play").onclick = () => send({ control: S.player && S.player.playing ? "pause" : "play" });
  $("rate").onchange = (ev) => send({ control: "rate", value: Number(ev.target.value) });
  $("seek").onchange = (ev) => send({ control: "seek", value: Number(ev.target.value) });
  $("filter").oninput = (ev) => { S.filter = ev.target.value.toLowerCase(); renderTable(); };
  $("flagged").onchange = (ev) => { S.flaggedOnly = ev.target.checked; renderTable(); };
  $("follow").onclick = () => { S.focus = null; renderTable(); renderFocus(); };
  for (const th of document.querySelectorAll("#cuts th")) {
    th.onclick = () => {
      const key = th.dataset.key;
      S.sort = { key, dir: S.sort.key === key ? -S.sort.dir : 1 };
      renderTable();
    };
  }
  $("cuts").querySelector("tbody").onclick = (ev) => {
    const tr = ev.target.closest("tr");
    if (tr) { S.focus = tr.dataset.cut; renderTable(); renderFocus(); }
  };
  setInterval(() => {
    const now = yardNow();
    if (now !== null) $("clock").textContent = hms(now);
    renderYard();
  }, 500);

  // ---------------------------------------------------------------- recent-cuts table
  function coupling(cut) {
    const e = cut.envelope;
    if (!e) return [null, null, null];
    return [last(e.speed_p05_mps), last(e.speed_p50_mps), last(e.speed_p95_mps)];
  }
  function sortValue(cut, key) {
    if (key === "p05" || key === "p50" || key === "p95") return coupling(cut)[{ p05: 0, p50: 1, p95: 2 }[key]];
    if (key === "flags") return cut.envelope ? cut.envelope.flags.join(", ") : "";
    return cut[key];
  }
  const rowCache = new Map();  // cut id -> its row, rebuilt only when what it shows changed
  function renderTable() {
    let rows = [...S.cuts.values()];
    const f = S.filter;
    if (f) {
      rows = rows.filter((c) => [c.cut_id, c.track, c.loading || "", ...(c.envelope ? c.envelope.flags : [])]
        .some((s) => String(s).toLowerCase().includes(f)));
    }
    if (S.flaggedOnly) rows = rows.filter((c) => c.envelope && c.envelope.warning);
    const { key, dir } = S.sort;
    rows.sort((a, b) => {
      const x = sortValue(a, key), y = sortValue(b, key);
      if (x === y) return 0;
      if (x === null || x === undefined) return 1;
      if (y === null || y === undefined) return -1;
      return (x < y ? -1 : 1) * dir;
    });
    const focus = focusCut();
    const tbody = $("cuts").querySelector("tbody");
    const order = [];
    for (const c of rows) {
      const [p05, p50, p95] = coupling(c);
      const flags = c.envelope ? c.envelope.flags.join(", ") : "waiting for envelope";
      const cls = [c.envelope && c.envelope.warning ? "warn" : "", focus && focus.cut_id === c.cut_id ? "focus" : ""].join(" ");
      const html =
        `<td data-col="cut_id">${esc(c.cut_id)}</td><td data-col="track">${esc(c.track)}</td>` +
        `<td data-col="loading" class="text">${esc(c.loading || "-")}</td>` +
        `<td data-col="mass_t">${c.mass_kg === null ? "-" : fmt(c.mass_kg / 1000, 1)}</td>` +
        `<td data-col="release_speed_mps">${fmt(c.release_speed_mps, 2)}</td>` +
        `<td data-col="p05">${fmt(p05, 2)}</td><td data-col="p50">${fmt(p50, 2)}</td>` +
        `<td data-col="p95">${fmt(p95, 2)}</td><td data-col="outcome_mps">${fmt(c.outcome_mps, 2)}</td>` +
        `<td data-col="flags" class="flags" title="${esc(flags || "OK")}">${esc(flags || "OK")}</td>`;
      let tr = rowCache.get(c.cut_id);
      if (!tr) {
        tr = document.createElement("tr");
        tr.dataset.cut = c.cut_id;
        rowCache.set(c.cut_id, tr);
      }
      if (tr._html !== html) { tr.innerHTML = html; tr._html = html; }
      if (tr.className !== cls) tr.className = cls;
      order.push(tr);
    }
    // move only the rows that changed place (a new cut: one insertion), so the browser lays
    // out the few rows that moved, not all of them
    let at = tbody.firstElementChild;
    for (const tr of order) {
      if (tr === at) { at = at.nextElementSibling; continue; }
      tbody.insertBefore(tr, at);
    }
    while (at) { const next = at.nextElementSibling; at.remove(); at = next; }
    for (const id of rowCache.keys()) if (!S.cuts.has(id)) rowCache.delete(id);
    for (const th of document.querySelectorAll("#cuts th")) {
      th.dataset.sort = th.dataset.key === key ? String(dir) : "";
    }
    $("cut-count").textContent = `${rows.length} of ${S.cuts.size} shown`;
  }

  // ---------------------------------------------------------------- the cut in focus
  function renderFocus() {
    const cut = focusCut();
    if (!cut || !cut.envelope) return;
    const e = cut.envelope, u = cut.update;
    const j = e.chainage_m.length - 1;
    $("focus-title").innerHTML = `Cut <span id="focus-cut">${esc(cut.cut_id)}</span> to track ` +
      `${esc(e.track)} <small>${S.focus ? "(chosen)" : "(latest)"}, ${esc(e.season)}, ` +
      `${e.samples} samples</small>`;
    const gap = e.catch_up_switch
      ? (e.catch_up_blocked ? "the cut ahead may block the way" : `${fmt(e.catch_up_gap_p05_s, 1)} s`)
      : "no cut ahead";
    const items = [
      ["release speed", "f-release", `${fmt(cut.release_speed_mps, 2)} m/s`],
      ["mass", "f-mass", cut.mass_kg === null ? "-" : `${fmt(cut.mass_kg / 1000, 1)} t`],
      ["couples at", "f-coupling-m", `${fmt(e.coupling_chainage_m, 0)} m`],
      ["coupling speed P5/P50/P95", "f-coupling",
        `${fmt(e.speed_p05_mps[j], 2)} / ${fmt(e.speed_p50_mps[j], 2)} / ${fmt(e.speed_p95_mps[j], 2)} m/s`],
      ["P(arrives)", "f-arrival", fmt(e.arrival_probability[j], 2)],
      [`P(> ${fmt(e.coupling_speed_limit_mps, 1)} m/s)`, "f-overspeed", fmt(e.coupling_overspeed_probability, 2)],
      [`catch-up P5 gap${e.catch_up_switch ? " at " + esc(e.catch_up_switch) : ""}`, "f-gap", gap],
      ["wind along track", "f-wind", `${fmt(e.wind_along_track_mps, 1)} m/s`],
    ];
    if (u) {
      const k = u.chainage_m.length - 1;
      items.push(["after the last reading, P50 at coupling", "f-updated", `${fmt(u.speed_p50_mps[k], 2)} m/s`]);
    }
    $("focus-values").innerHTML = items.map(([k, id, v]) =>
      `<span><span class="kv">${k}</span> <b id="${id}">${v}</b></span>`).join("");
    const a = e.advice;
    $("advice").innerHTML = a.name.length === 0 ? "" :
      "<table><thead><tr><th>retarder</th><th>at [m]</th><th>exit window [m/s]</th>" +
      "<th>advised exit [m/s]</th><th>energy P95 [kJ]</th></tr></thead><tbody>" +
      a.name.map((n, i) => `<tr data-retarder="${esc(n)}"><td>${esc(n)}</td><td>${fmt(a.chainage_m[i], 0)}</td>` +
        `<td>${a.low_mps[i] === null ? "none feasible" : fmt(a.low_mps[i], 2) + " - " + fmt(a.high_mps[i], 2)}</td>` +
        `<td>${fmt(a.advice_mps[i], 2)}</td>` +
        `<td>${a.energy_p95_j[i] === null ? "-" : fmt(a.energy_p95_j[i] / 1000, 1)}</td></tr>`).join("") +
      "</tbody></table>";
    const words = (u || e).flags;
    $("flags").innerHTML = words.length ? words.map((w) => `<li>${esc(w)}</li>`).join("") : "<li>OK: no flag</li>";
    renderChart(cut);
  }

  function renderChart(cut) {
    const e = cut.envelope, u = cut.update;
    const xs = [...new Set([...e.chainage_m, ...cut.readings.map((r) => r.chainage_m)])].sort((a, b) => a - b);
    const at = (chain, values) => {
      const m = new Map(chain.map((c, i) => [c, values[i]]));
      return xs.map((x) => (m.has(x) ? m.get(x) : null));
    };
    const readings = new Map(cut.readings.map((r) => [r.chainage_m, r.speed_mps]));
    const data = [
      xs,
      at(e.chainage_m, e.speed_p05_mps),
      at(e.chainage_m, e.speed_p95_mps),
      at(e.chainage_m, e.speed_p50_mps),
      u ? at(u.chainage_m, u.speed_p50_mps) : xs.map(() => null),
      xs.map((x) => (readings.has(x) ? readings.get(x) : null)),
    ];
    if (!api.chart) {
      const el = $("chart");
      api.chart = new uPlot({
        width: Math.max(300, el.clientWidth), height: 260,
        scales: { x: { time: false } },
        legend: { live: false },  // the labels only: the values are in the panel above
        axes: [
          { label: "chainage [m from the release point]", stroke: "#1a1a1a" },
          { label: "speed [m/s]", stroke: "#1a1a1a" },
        ],
        series: [
          { label: "chainage [m from the release point]" },
          { label: "P5 [m/s]", stroke: "#56B4E9", width: 1, spanGaps: true },
          { label: "P95 [m/s]", stroke: "#56B4E9", width: 1, spanGaps: true },
          { label: "P50 at release [m/s]", stroke: "#0072B2", width: 2, spanGaps: true },
          { label: "P50 after last reading [m/s]", stroke: "#E69F00", width: 2, dash: [6, 4], spanGaps: true },
          { label: "detector reading [m/s]", stroke: "#D55E00", width: 0, paths: () => null,
            points: { show: true, size: 9, fill: "#D55E00" } },
        ],
        bands: [{ series: [2, 1], fill: "rgba(86, 180, 233, 0.25)" }],
      }, data, el);
      new ResizeObserver(() => api.chart.setSize({ width: Math.max(300, el.clientWidth), height: 260 })).observe(el);
    } else {
      api.chart.setData(data);
    }
  }

  // ---------------------------------------------------------------- yard state panel
  function badge(el, level) { el.dataset.level = level; el.textContent = level; }
  function renderYardState() {
    const y = S.yard;
    if (!y) return;
    const w = y.wind;
    badge($("wind-level"), w.level);
    const s = w.sample;
    $("wind-values").innerHTML =
      `<div>along track <b id="wind-along">${fmt(w.along_track_mps, 2)}</b> m/s` +
      ` (+ = tailwind), &sigma; <b id="wind-sigma">${fmt(w.sigma_mps, 2)}</b> m/s</div>` +
      `<div>status <b id="wind-status">${esc(w.status)}</b>, age <b id="wind-age">${fmt(w.age_s, 1)}</b> s` +
      ` <span class="kv">(${esc(w.source)})</span></div>` +
      (s ? `<div class="kv">anemometer ${esc(s.anemometer_id)}: ${fmt(s.speed_mps, 1)} m/s from ` +
        `${fmt(s.direction_from_deg, 0)}&deg;, gust ${fmt(s.gust_mps, 1)} m/s</div>` : "");
    const c = y.calibration;
    $("calibration").innerHTML = `season <b id="season">${esc(c.season || "-")}</b>, calibration ` +
      `<b id="calibration-id">${esc(c.calibration_id || "-")}</b> <span class="kv">(${esc(c.source)})</span>`;
    const v = y.verification, refused = Object.entries(v.refused);
    $("verification").innerHTML = `${esc(v.mode)}; refused: <b id="refused">` +
      `${refused.length ? refused.map(([k, n]) => `${n} ${esc(k)}`).join(", ") : "none"}</b>`;
    const parts = Object.entries(y.diagnostics);
    $("diagnostics").innerHTML = parts.length === 0 ? "<li class='kv'>no diagnostics received</li>" :
      parts.map(([k, d]) => `<li data-part="${esc(k)}"><span class="badge" data-level="${esc(d.level)}">` +
        `${esc(d.level)}</span> ${esc(k)}: ${esc(d.message)}</li>`).join("");
    $("metrics").querySelector("tbody").innerHTML = y.metrics.map((m) =>
      `<tr data-class="${esc(m.class)}"><td>${esc(m.class)}</td><td>${m.n}</td><td>${fmt(m.coverage, 3)}</td>` +
      `<td>${fmt(m.bias_mps, 3)}</td><td>${fmt(m.mae_mps, 3)}</td></tr>`).join("");
  }

  // ---------------------------------------------------------------- the yard drawing
  const W = 1000, H = 260, PAD = 24;
  const sx = (m) => PAD + (m / S.layout.length_m) * (W - 2 * PAD - 60);
  const sy = (lane) => PAD + (S.layout.lanes > 1 ? lane / (S.layout.lanes - 1) : 0.5) * (H - 2 * PAD);
  const NS = "http://www.w3.org/2000/svg";
  function drawTree() {
    const svg = $("yard");
    const L = S.layout;
    let html = "";
    for (const s of L.sections) {
      const pts = s.polyline.map(([x, y]) => `${sx(x).toFixed(1)},${sy(y).toFixed(1)}`).join(" ");
      html += `<polyline points="${pts}" fill="none" stroke="#888" stroke-width="2"/>`;
      if (s.track) html += `<text x="${sx(s.end_m) + 4}" y="${sy(last(s.polyline)[1]) + 4}">track ${esc(s.track)}</text>`;
    }
    for (const p of L.points) {
      const [x, y] = pointXY(p.section, p.chainage_m);
      if (p.kind === "retarder") html += `<rect x="${x - 4}" y="${y - 5}" width="8" height="10" fill="#333"><title>${esc(p.name)}</title></rect>`;
      else if (p.kind === "detector") html += `<circle cx="${x}" cy="${y}" r="2.5" fill="#fff" stroke="#333"><title>${esc(p.name)}</title></circle>`;
    }
    html += `<text x="${PAD}" y="${H - 4}">0 m</text><text x="${sx(L.length_m) - 30}" y="${H - 4}">${fmt(L.length_m, 0)} m</text>`;
    svg.innerHTML = `<g id="tree">${html}</g><g id="fill"></g><g id="moving"></g>`;
    markers.clear();
  }
  function sectionXY(s, m) {
    const pl = s.polyline;
    for (let i = 1; i < pl.length; i++) {
      if (m <= pl[i][0] || i === pl.length - 1) {
        const [x0, y0] = pl[i - 1], [x1, y1] = pl[i];
        const f = x1 > x0 ? Math.min(Math.max((m - x0) / (x1 - x0), 0), 1) : 0;
        return [sx(m), sy(y0 + f * (y1 - y0))];
      }
    }
    return [sx(m), sy(pl[0][1])];
  }
  function pointXY(sectionName, m) {
    return sectionXY(S.layout.sections.find((s) => s.name === sectionName), m);
  }
  function routeXY(track, m) {
    const names = S.layout.routes[track];
    if (!names) return null;
    const secs = names.map((n) => S.layout.sections.find((s) => s.name === n));
    const s = secs.find((x) => m <= x.end_m) || last(secs);
    return sectionXY(s, Math.min(m, s.end_m));
  }
  // chainage [m] reached t [s] after release, from a time percentile along the route
  function chainageAt(chain, times, t) {
    let c0 = 0, t0 = 0;
    for (let i = 0; i < chain.length; i++) {
      const ti = times[i];
      if (ti === null) return c0;  // fewer than p % get further: it stops before
      if (t <= ti) return c0 + (ti > t0 ? (t - t0) / (ti - t0) : 1) * (chain[i] - c0);
      c0 = chain[i]; t0 = ti;
    }
    return c0;
  }
  function renderYard() {
    if (!S.layout || !S.yard) return;
    const now = yardNow();
    let fill = "";
    for (const [track, t] of Object.entries(S.yard.tracks)) {
      const geo = S.layout.tracks[track];
      if (!geo) continue;
      const y = sy(geo.lane);
      if (t.free_length_m === null) {
        fill += `<text x="${sx(geo.clearance_m) + 10}" y="${y - 4}" class="kv" data-track="${esc(track)}">fill unknown</text>`;
        continue;
      }
      const from = geo.clearance_m + t.free_length_m;
      fill += `<line x1="${sx(from)}" y1="${y}" x2="${sx(geo.end_m)}" y2="${y}" stroke="#333" stroke-width="6" stroke-dasharray="${t.status === "ok" ? "none" : "4 3"}"/>`;
      fill += `<text x="${sx(geo.clearance_m) + 10}" y="${y - 4}" data-track="${esc(track)}">${fmt(t.free_length_m, 0)} m free${t.status !== "ok" ? " (" + esc(t.status) + ")" : ""}${t.pending_cuts ? ", +" + t.pending_cuts + " coming" : ""}</text>`;
    }
    const svg = $("yard");
    const g1 = svg.querySelector("#fill");
    if (g1 && g1._html !== fill) { g1.innerHTML = fill; g1._html = fill; }
    const layer = svg.querySelector("#moving");
    if (!layer) return;
    const shown = new Set();
    const focus = focusCut();
    if (now !== null) {
      for (const c of S.cuts.values()) {
        const e = c.update || c.envelope;
        if (!e || c.released_s === null) continue;
        const t = now - c.released_s;
        const end = last(e.time_p95_s) !== null ? last(e.time_p95_s) : (last(e.time_p50_s) || 0) + 60;
        if (t < 0 || t > end || c.outcome_mps !== null) continue;
        const mid = routeXY(e.track, chainageAt(e.chainage_m, e.time_p50_s, t));
        if (!mid) continue;
        const ahead = routeXY(e.track, chainageAt(e.chainage_m, e.time_p05_s, t));
        const behind = routeXY(e.track, chainageAt(e.chainage_m, e.time_p95_s, t));
        const isFocus = focus && focus.cut_id === c.cut_id;
        const colour = isFocus ? "#D55E00" : e.warning ? "#E69F00" : "#0072B2";
        let g = markers.get(c.cut_id);
        if (!g) {
          g = document.createElementNS(NS, "g");
          g.dataset.moving = c.cut_id;
          g.innerHTML = `<line stroke-width="4" opacity="0.6"/><circle/><path/><text>${esc(c.cut_id)}</text>`;
          layer.appendChild(g);
          markers.set(c.cut_id, g);
        }
        const [line, circle, path, text] = g.children;
        set(line, { x1: behind[0], y1: behind[1], x2: ahead[0], y2: ahead[1], stroke: colour });
        // a warning is a triangle, not only another colour
        // the cut in focus has a black outline too, not only its own colour
        const outline = { stroke: isFocus ? "#000" : "none", "stroke-width": 1.5 };
        set(circle, { cx: mid[0], cy: mid[1], r: e.warning ? 0 : isFocus ? 6 : 4.5, fill: colour, ...outline });
        set(path, { d: e.warning ? `M${mid[0]},${mid[1] - 7} l6,11 h-12 z` : "", fill: colour, ...outline });
        set(text, { x: mid[0] + 6, y: mid[1] - 6 });
        shown.add(c.cut_id);
      }
    }
    for (const [id, g] of markers) {
      if (!shown.has(id)) { g.remove(); markers.delete(id); }
    }
  }
  const markers = new Map();
  function set(el, attrs) {
    for (const [k, v] of Object.entries(attrs)) {
      const text = typeof v === "number" ? v.toFixed(1) : String(v);
      if (el.getAttribute(k) !== text) el.setAttribute(k, text);
    }
  }

  connect();
})();
