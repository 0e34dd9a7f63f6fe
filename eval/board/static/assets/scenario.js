// The scenario page: one episode's replay, the chain and planner metadata of the replan in force, its events on a
// time line and its metrics.
"use strict";

(function () {
  Board.nav("Scenarios");
  const index = Board.index();
  if (!index) return Board.missing("No board data (data/index.js) next to this page: build it with sumo-drive board.");
  const id = Board.params().get("id");
  const entry = index.entries.find((e) => e.id === id);
  if (!entry) return Board.missing(`No episode '${id}' on this board.`);
  const { el, fmt } = Board;
  const s = Board.style();
  document.title = `${entry.scenario} · ${entry.planner} · ${entry.mode} · sumo-drive board`;
  header(entry);
  legend();
  if (!entry.replay) {
    return Board.missing(`No replay for this episode: ${entry.problem || entry.reason || "its job left no log"}.`);
  }
  Promise.all([Board.load("episode", entry.id), entry.map ? Board.load("map", entry.map) : null])
    .then(([data, map]) => {
      if (!data) return Board.missing(`The replay file of episode ${entry.id} is missing.`);
      const episode = decodeEpisode(data);
      const expertLoad = data.expert ? Board.load("expert", data.expert) : Promise.resolve(null);
      return expertLoad.then((track) => start(episode, map, track ? decodeTrack(track) : null));
    });

  function header(e) {
    const head = document.getElementById("head");
    const siblings = index.entries.filter((o) => o.scenario === e.scenario && o.id !== e.id);
    head.append(
      el("h1", {}, e.scenario),
      el("div", { class: "facts" },
        el("span", { class: Board.scoreClass(e.score) }, e.mode === "open" ? "OLS " : "CLS ", fmt(e.score)),
        e.score_tl !== null && e.score_tl !== undefined ? el("span", { class: "muted" }, ` (TL ${fmt(e.score_tl)})`) : null,
        el("span", {}, ` · ${e.type} · planner `, el("b", {}, e.planner), ` · mode `, el("b", {}, e.mode),
           ` · run `, el("b", {}, e.run)),
        e.llm_driven !== null && e.llm_driven !== undefined ? el("span", {}, ` · model plans driven ${fmt(e.llm_driven, 1)} %`) : null,
        e.status !== "ok" ? el("span", { class: "badge fail" }, `job ${e.status}: ${e.reason}`) : null,
        e.fails.map((f) => el("span", { class: "badge fail" }, index.checks[f]))),
      el("div", { class: "siblings" }, siblings.length ? "Same scenario: " : "", siblings.map((o) =>
        el("a", { href: Board.link("scenario.html", { id: o.id }), class: Board.scoreClass(o.score) },
           `${o.run} · ${o.planner} · ${o.mode} ${fmt(o.score, 1)}`))));
  }

  function legend() {
    const items = [["ego", s.ego], ...Object.entries(s.categories), ["plan", s.plan], ["expert (8 s)", s.expert],
                   ...["red", "yellow", "green"].map((k) => ["signal " + k, s.signals[k]])];
    document.getElementById("legend").append(...items.map(([name, color]) =>
      el("span", {}, el("i", { style: `background:${color}` }), name)));
  }

  function start(episode, map, expert) {
    const canvas = document.getElementById("replay");
    const replay = new Replay(canvas, episode, map, expert);
    const ids = ["play", "scrub", "rate", "clock", "back", "forward"];
    const controls = Object.fromEntries(ids.map((k) => [k, document.getElementById(k)]));
    const timeline = document.getElementById("timeline");
    let player = null;
    replay.onframe.push((frame) => { side(episode, frame); drawTimeline(timeline, episode, frame); });
    const events = document.getElementById("events");
    if (!episode.events.length) events.append(el("li", { class: "muted" }, "none"));
    episode.events.forEach((ev, k) => events.append(el("li", {
      class: s.alert_kinds.includes(ev.kind) ? "alert" : "warn", "data-k": k,
      onclick: () => player.seek(ev.t - episode.steps[0].t),
    }, el("span", { class: "time" }, `${ev.t.toFixed(1)} s`), " ", ev.text)));
    metrics(episode.data);
    player = new Player([replay], controls);
    timeline.addEventListener("click", (ev) => {
      const r = timeline.getBoundingClientRect();
      player.seek((ev.clientX - r.left) / r.width * replay.duration());
    });
    document.getElementById("zoom-in").addEventListener("click", () => { replay.view = Math.max(15, replay.view / 1.5); player.render(); });
    document.getElementById("zoom-out").addEventListener("click", () => { replay.view = Math.min(600, replay.view * 1.5); player.render(); });
    const t0 = Number(Board.params().get("t"));
    if (t0) player.seek(t0 - episode.steps[0].t);
    window.boardPlayer = player;  // for scripted checks
  }

  let shownReplan = null;
  function side(episode, frame) {
    const step = episode.steps[frame];
    const r = episode.inForce[frame];
    const signal = signalAhead(step);
    const limit = step.limit === null ? "" : ` / limit ${step.limit.toFixed(1)} m/s`;
    const status = document.getElementById("status");
    status.textContent = `speed ${step.v.toFixed(1)} m/s${limit} · progress ${step.progress.toFixed(0)} m` +
      (signal ? ` · signal ahead ${signal}` : "") + ` · ${step.agents.length} road users in view`;
    document.querySelectorAll("#events li[data-k]").forEach((li) => {
      li.classList.toggle("past", episode.events[Number(li.dataset.k)].step <= frame);
    });
    if (r === shownReplan) return;
    shownReplan = r;
    const chain = document.getElementById("chain");
    const meta = document.getElementById("meta");
    const model = document.getElementById("model-chain");
    meta.replaceChildren();
    model.replaceChildren();
    if (r < 0) {
      chain.textContent = "(no plan yet)";
      document.getElementById("chain-time").textContent = "";
      return;
    }
    const replan = episode.replans[r];
    chain.textContent = replan.chain || "(this planner gives no chain)";
    document.getElementById("chain-time").textContent = `replan at ${episode.steps[replan.step].t.toFixed(1)} s`;
    const m = replan.meta;
    const rows = [];
    if ("driven" in m) {
      rows.push(["model plan driven", m.driven === "llm" ? "yes" : "no (rule planner's)"]);
      rows.push(["shield", m.llm_reason === "ok" ? "model plan passes" : m.llm_reason]);
    }
    if ("llm_latency_ms" in m) rows.push(["model latency", `${fmt(m.llm_latency_ms, 1)} ms`]);
    const timing = episode.data.timing || {};
    if (timing.planner_ms_median !== undefined && timing.planner_ms_median !== null) {
      rows.push(["planner latency (episode)", `median ${fmt(timing.planner_ms_median, 1)} ms, p95 ${fmt(timing.planner_ms_p95, 1)} ms`]);
    }
    const shown = new Set(["driven", "llm_reason", "llm_latency_ms", "llm_chain"]);
    Object.entries(m).forEach(([k, v]) => { if (!shown.has(k)) rows.push([k.replace(/_/g, " "), fmt(v, 3)]); });
    meta.append(...rows.map(([k, v]) => el("tr", {}, el("th", {}, k), el("td", {}, v))));
    if (m.llm_chain && m.driven !== "llm") {
      model.append(el("details", {}, el("summary", {}, "the model's chain (not driven)"),
        el("pre", { class: "chain" }, m.llm_chain)));
    }
  }

  function signalAhead(step) {
    if (!step.signals.length) return null;
    const L = s.ego_size[0] / 2, c = Math.cos(step.yaw), sn = Math.sin(step.yaw);
    const fx = step.x + c * L, fy = step.y + sn * L;
    let best = null;
    for (const { line, state } of step.signals) {
      const mx = (line[2] + line[4]) / 200, my = (line[3] + line[5]) / 200;
      const ahead = (mx - fx) * c + (my - fy) * sn;
      if (best === null || Math.abs(ahead) < Math.abs(best[0])) best = [ahead, s.states[state]];
    }
    return best[0] >= 0 ? `${best[1]}, stop line ${best[0].toFixed(0)} m` : best[1];
  }

  function drawTimeline(canvas, episode, frame) {
    const ctx = Board.fitCanvas(canvas);
    const w = canvas.clientWidth, h = canvas.clientHeight;
    const steps = episode.steps, t0 = steps[0].t, span = Math.max(0.1, steps[steps.length - 1].t - t0);
    const x = (t) => (t - t0) / span * (w - 2) + 1;
    ctx.fillStyle = "#f8f9fa";
    ctx.fillRect(0, 0, w, h);
    const top = Math.max(1, ...steps.map((st) => Math.max(st.v, st.limit || 0))) * 1.1;
    const y = (v) => h - 4 - v / top * (h - 22);
    ctx.strokeStyle = s.muted; ctx.lineWidth = 1; ctx.setLineDash([4, 3]);
    ctx.beginPath();
    steps.forEach((st, i) => { if (st.limit !== null) (i ? ctx.lineTo(x(st.t), y(st.limit)) : ctx.moveTo(x(st.t), y(st.limit))); });
    ctx.stroke(); ctx.setLineDash([]);
    ctx.strokeStyle = s.ego; ctx.lineWidth = 1.5;
    ctx.beginPath();
    steps.forEach((st, i) => (i ? ctx.lineTo(x(st.t), y(st.v)) : ctx.moveTo(x(st.t), y(st.v))));
    ctx.stroke();
    ctx.fillStyle = s.muted;
    episode.replans.forEach((r) => ctx.fillRect(x(steps[r.step].t), 0, 1, 4));
    for (const ev of episode.events) {
      ctx.fillStyle = s.alert_kinds.includes(ev.kind) ? s.alert : s.warn;
      ctx.fillRect(x(ev.t) - 1.5, 6, 3, 10);
    }
    ctx.fillStyle = s.ink;
    ctx.fillRect(x(steps[frame].t) - 1, 0, 2, h);
    ctx.font = "10px sans-serif";
    ctx.textAlign = "left";
    ctx.fillText(`speed (m/s, dashed: limit) · events · replans`, 6, h - 6);
  }

  function metrics(data) {
    const table = document.getElementById("metrics");
    const rows = [];
    Object.entries(data.scores || {}).forEach(([k, v]) => rows.push([k, v]));
    const m = data.metrics || {};
    const keys = ["status", "reason", "route_progress", "mean_speed", "collisions", "at_fault_collisions",
                  "red_light_crossings", "yellow_light_crossings", "speeding_seconds", "offroad_seconds",
                  "max_offroad_distance", "wrong_way_distance", "driving_direction_compliance", "min_ttc",
                  "low_ttc_steps", "comfortable", "max_abs_lon_accel", "max_abs_lat_accel", "max_abs_jerk"];
    keys.filter((k) => k in m).forEach((k) => rows.push([k, m[k]]));
    const t = data.timing || {};
    ["planner_calls", "planner_ms_median", "planner_ms_p95", "wall_seconds"].filter((k) => k in t)
      .forEach((k) => rows.push([k, t[k]]));
    Object.entries(data.planner_stats || {}).forEach(([k, v]) => rows.push(["planner " + k, v]));
    table.append(...rows.map(([k, v]) => el("tr", {}, el("th", {}, k.replace(/_/g, " ")), el("td", {}, fmt(v, 3)))));
  }
})();
