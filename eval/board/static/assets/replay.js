// The replay of one episode drawn on a canvas from its logged steps (eval/board/replay_data.py writes the data),
// and the player that drives one or more replays in step: play, pause, scrub, 1x to 8x.
"use strict";

// One episode decoded into per-step arrays (metres, radians, m/s, seconds).
function decodeEpisode(data) {
  const t = Board.undelta(data.t).map((v) => v / 100);
  const ego = Board.undelta(data.ego, 3);
  const steps = t.map((time, i) => ({
    t: time, x: ego[3 * i] / 100, y: ego[3 * i + 1] / 100, yaw: ego[3 * i + 2] / 1000,
    agents: [], signals: [],
  }));
  Board.undelta(data.v).forEach((v, i) => { steps[i].v = v / 100; });
  Board.undelta(data.limit).forEach((v, i) => { steps[i].limit = v < 0 ? null : v / 100; });
  Board.undelta(data.progress).forEach((v, i) => { steps[i].progress = v / 100; });
  for (const track of data.tracks) {
    const [agent, first] = track;
    const values = Board.undelta(track.slice(2), 4);
    for (let k = 0; 4 * k < values.length; k++) {
      steps[first + k].agents.push({ agent, x: values[4 * k] / 100, y: values[4 * k + 1] / 100,
                                     yaw: values[4 * k + 2] / 1000, v: values[4 * k + 3] / 100 });
    }
  }
  data.signals.forEach((list, i) => {
    for (let k = 0; k < list.length; k += 2) steps[i].signals.push({ line: data.lines[list[k]], state: list[k + 1] });
  });
  const replans = data.replans.map(([step, poses, chain, meta]) => {
    const flat = Board.undelta([Math.round(steps[step].x * 100), Math.round(steps[step].y * 100),
                                Math.round(steps[step].yaw * 1000), ...poses], 3).slice(3);
    const plan = [];
    for (let k = 0; k < flat.length; k += 3) plan.push([flat[k] / 100, flat[k + 1] / 100, flat[k + 2] / 1000]);
    const m = {};
    meta.forEach((value, k) => { if (value !== null) m[data.meta_keys[k]] = value; });
    if (typeof m.llm_chain === "number") m.llm_chain = data.texts[m.llm_chain];
    return { step, plan, chain: data.texts[chain], meta: m };
  });
  const events = data.events.map(([step, kind, text, details]) => ({ step, t: t[step], kind, text, details }));
  // the replan in force at each step
  const inForce = [];
  let r = -1;
  steps.forEach((_, i) => {
    while (r + 1 < replans.length && replans[r + 1].step <= i) r++;
    inForce.push(r);
  });
  return { data, steps, replans, events, inForce, agents: data.agents };
}

function decodeTrack(data) {
  const t = Board.undelta(data.t).map((v) => v / 100);
  const ego = Board.undelta(data.ego, 3);
  return t.map((time, i) => [time, ego[3 * i] / 100, ego[3 * i + 1] / 100, ego[3 * i + 2] / 1000]);
}

class Replay {
  // canvas: where to draw; episode: decodeEpisode's result; map: the network's data (or null); expert: decoded track
  constructor(canvas, episode, map, expert) {
    this.canvas = canvas;
    this.episode = episode;
    this.map = map;
    this.expert = expert;
    this.view = Board.style().view;
    this.frame = 0;
    this.onframe = [];
  }

  get length() { return this.episode.steps.length; }

  // Step index at `seconds` after the first step (clamped).
  stepAt(seconds) {
    const steps = this.episode.steps;
    const t = steps[0].t + seconds;
    let lo = 0, hi = steps.length - 1;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (steps[mid].t <= t + 1e-6) lo = mid; else hi = mid - 1;
    }
    return lo;
  }

  duration() {
    const steps = this.episode.steps;
    return steps[steps.length - 1].t - steps[0].t;
  }

  draw(frame) {
    this.frame = Math.max(0, Math.min(this.length - 1, frame));
    const s = Board.style();
    const ctx = Board.fitCanvas(this.canvas);
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    const step = this.episode.steps[this.frame];
    const scale = Math.min(w, h) / this.view;  // px per metre
    const look = this.view * s.look_ahead;
    const cx = step.x + Math.cos(step.yaw) * look, cy = step.y + Math.sin(step.yaw) * look;
    ctx.fillStyle = s.ground;
    ctx.fillRect(0, 0, w, h);
    ctx.save();
    ctx.translate(w / 2, h / 2);
    ctx.scale(scale, -scale);
    ctx.translate(-cx, -cy);
    const px = 1 / scale;
    Board.drawMap(ctx, this.map, px);
    this.drawSignals(ctx, step, s);
    this.drawHistory(ctx, s);
    this.drawExpert(ctx, step, s, px);
    this.drawPlan(ctx, step, s, px);
    this.drawAgents(ctx, step, s, px);
    ctx.restore();
    this.drawScale(ctx, scale, h, s);
    this.onframe.forEach((f) => f(this.frame));
  }

  drawSignals(ctx, step, s) {
    ctx.lineWidth = 0.7;
    ctx.lineCap = "butt";
    for (const { line, state } of step.signals) {
      ctx.strokeStyle = s.signals[s.states[state]] || s.signals.off;
      ctx.beginPath();
      ctx.moveTo(line[2] / 100, line[3] / 100);
      ctx.lineTo(line[4] / 100, line[5] / 100);
      ctx.stroke();
    }
  }

  drawHistory(ctx, s) {
    const steps = this.episode.steps;
    ctx.strokeStyle = s.ego;
    ctx.globalAlpha = 0.45;
    ctx.lineWidth = 0.5;
    ctx.lineCap = "round";
    ctx.lineJoin = "round";
    ctx.beginPath();
    for (let i = 0; i <= this.frame; i++) (i ? ctx.lineTo(steps[i].x, steps[i].y) : ctx.moveTo(steps[i].x, steps[i].y));
    ctx.stroke();
    ctx.globalAlpha = 1;
  }

  drawExpert(ctx, step, s, px) {
    if (!this.expert) return;
    const future = this.expert.filter(([t]) => t >= step.t - 0.05 && t <= step.t + s.expert_horizon);
    if (!future.length) return;
    ctx.strokeStyle = s.expert;
    ctx.lineWidth = 0.3;
    ctx.setLineDash([1.2, 0.8]);
    ctx.beginPath();
    future.forEach(([, x, y], k) => (k ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
    ctx.stroke();
    ctx.lineWidth = 1.5 * px;
    Board.polygon(ctx, Board.box(future[0][1], future[0][2], future[0][3], s.ego_size[0], s.ego_size[1]));
    ctx.stroke();
    ctx.setLineDash([]);
  }

  drawPlan(ctx, step, s, px) {
    const r = this.episode.inForce[this.frame];
    if (r < 0) return;
    const plan = this.episode.replans[r].plan;
    ctx.strokeStyle = s.plan;
    ctx.lineWidth = 0.35;
    ctx.beginPath();
    ctx.moveTo(step.x, step.y);
    plan.forEach(([x, y]) => ctx.lineTo(x, y));
    ctx.stroke();
    ctx.fillStyle = s.plan;
    ctx.strokeStyle = "white";
    ctx.lineWidth = 0.8 * px;
    for (const [x, y] of plan) {
      ctx.beginPath();
      ctx.arc(x, y, 0.3, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    }
  }

  drawAgents(ctx, step, s, px) {
    const table = this.episode.agents;
    const hit = new Set(this.episode.events.filter((e) => e.kind === "collision" && e.step <= this.frame &&
      step.t - e.t < 1.0).map((e) => e.details.other_id));
    ctx.strokeStyle = s.ink;
    for (const a of step.agents) {
      const category = s.categories_order[table.cat[a.agent]];
      ctx.fillStyle = s.categories[category] || s.categories.vehicle;
      const length = table.len[a.agent] / 100, width = table.wid[a.agent] / 100;
      if (category === "pedestrian") {
        ctx.beginPath();
        ctx.arc(a.x, a.y, Math.max(s.ped_radius, Math.max(length, width) / 2), 0, 2 * Math.PI);
      } else {
        Board.polygon(ctx, Board.box(a.x, a.y, a.yaw, length, width));
      }
      ctx.lineWidth = 0.8 * px;
      ctx.strokeStyle = hit.has(table.id[a.agent]) ? s.alert : s.ink;
      if (hit.has(table.id[a.agent])) ctx.lineWidth = 2.5 * px;
      ctx.fill();
      ctx.stroke();
    }
    ctx.fillStyle = s.ego;
    ctx.strokeStyle = "white";
    ctx.lineWidth = 1.5 * px;
    Board.polygon(ctx, Board.box(step.x, step.y, step.yaw, s.ego_size[0], s.ego_size[1]));
    ctx.fill();
    ctx.stroke();
    const c = Math.cos(step.yaw), sn = Math.sin(step.yaw), L = s.ego_size[0], W = s.ego_size[1];
    ctx.fillStyle = "rgba(255,255,255,0.8)";
    Board.polygon(ctx, [[0.45 * L, 0], [0.15 * L, 0.3 * W], [0.15 * L, -0.3 * W]].map(([dx, dy]) =>
      [step.x + c * dx - sn * dy, step.y + sn * dx + c * dy]));
    ctx.fill();
  }

  drawScale(ctx, scale, h, s) {
    const metres = this.view <= 120 ? 10 : 50;
    ctx.fillStyle = "rgba(255,255,255,0.85)";
    ctx.fillRect(8, h - 34, metres * scale + 16, 26);
    ctx.fillStyle = s.ink;
    ctx.fillRect(16, h - 14, metres * scale, 3);
    ctx.font = "11px sans-serif";
    ctx.textAlign = "center";
    ctx.fillText(metres + " m", 16 + metres * scale / 2, h - 18);
  }
}

// Plays one or more replays in step (same time since their first step); `controls` holds the page's buttons.
class Player {
  constructor(replays, controls) {
    this.replays = replays;
    this.c = controls;
    this.seconds = 0;
    this.rate = 1;
    this.playing = false;
    this.duration = Math.max(...replays.map((r) => r.duration()));
    this.c.scrub.max = String(Math.round(this.duration * 10));
    this.c.scrub.addEventListener("input", () => this.seek(Number(this.c.scrub.value) / 10));
    this.c.play.addEventListener("click", () => (this.playing ? this.pause() : this.play()));
    this.c.rate.addEventListener("change", () => { this.rate = Number(this.c.rate.value); });
    if (this.c.back) this.c.back.addEventListener("click", () => this.seek(this.seconds - 0.1));
    if (this.c.forward) this.c.forward.addEventListener("click", () => this.seek(this.seconds + 0.1));
    window.addEventListener("resize", () => this.render());
    document.addEventListener("keydown", (e) => {
      if (e.target.tagName === "INPUT" || e.target.tagName === "SELECT") return;
      if (e.key === " ") { e.preventDefault(); this.playing ? this.pause() : this.play(); }
      if (e.key === "ArrowRight") this.seek(this.seconds + 0.1);
      if (e.key === "ArrowLeft") this.seek(this.seconds - 0.1);
    });
    this.render();
  }

  play() {
    if (this.seconds >= this.duration) this.seconds = 0;
    this.playing = true;
    this.c.play.textContent = "Pause";
    let last = performance.now();
    const tick = (now) => {
      if (!this.playing) return;
      this.seconds = Math.min(this.duration, this.seconds + (now - last) / 1000 * this.rate);
      last = now;
      this.render();
      if (this.seconds >= this.duration) this.pause();
      else requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }

  pause() {
    this.playing = false;
    this.c.play.textContent = "Play";
  }

  seek(seconds) {
    this.seconds = Math.max(0, Math.min(this.duration, seconds));
    this.render();
  }

  render() {
    this.replays.forEach((r) => r.draw(r.stepAt(this.seconds)));
    this.c.scrub.value = String(Math.round(this.seconds * 10));
    const first = this.replays[0];
    const step = first.episode.steps[first.frame];
    this.c.clock.textContent = `t = ${step.t.toFixed(1)} s  (+${this.seconds.toFixed(1)} s)`;
  }
}
