// Compare: two runs (a run folder and one of its planners each) scenario by scenario, the largest regressions
// from A to B first; a row opens both replays side by side, played in step.
"use strict";

(function () {
  Board.nav("Compare");
  const index = Board.index();
  if (!index) return Board.missing("No board data (data/index.js) next to this page: build it with sumo-drive board.");
  const { el, fmt, link } = Board;
  const params = Board.params();
  const sideOf = (e) => `${e.run} · ${e.planner}`;
  const sides = [...new Set(index.entries.map(sideOf))];
  if (sides.length < 2) {
    return Board.missing("Comparing needs two runs (or two planners in one run); this board has " +
      (sides.length ? `only ${sides[0]}.` : "none."));
  }
  const a = sides.includes(params.get("a")) ? params.get("a") : sides[0];
  const b = sides.includes(params.get("b")) ? params.get("b") : sides.find((x) => x !== a);

  const form = document.getElementById("pick");
  const pick = (name, value) => {
    const node = el("select", { name, id: "side-" + name }, sides.map((x) => el("option", { value: x }, x)));
    node.value = value;
    node.addEventListener("change", () => { window.location.search = "?" + new URLSearchParams(
      { a: form.elements.a.value, b: form.elements.b.value, mode: form.elements.mode.value }).toString(); });
    form.append(el("label", {}, `${name.toUpperCase()} `, node));
  };
  pick("a", a);
  pick("b", b);
  const modes = [...new Set(index.entries.map((e) => e.mode))].sort();
  const modeSelect = el("select", { name: "mode", id: "side-mode" }, el("option", { value: "" }, "all"),
    modes.map((m) => el("option", { value: m }, m)));
  modeSelect.value = params.get("mode") || "";
  modeSelect.addEventListener("change", () => form.elements.a.dispatchEvent(new Event("change")));
  form.append(el("label", {}, "mode ", modeSelect));

  // pairs of episodes of the same scenario and mode
  const key = (e) => `${e.scenario}|${e.mode}`;
  const ofB = new Map(index.entries.filter((e) => sideOf(e) === b).map((e) => [key(e), e]));
  const pairs = index.entries.filter((e) => sideOf(e) === a && ofB.has(key(e)) && (!modeSelect.value || e.mode === modeSelect.value))
    .map((ea) => {
      const eb = ofB.get(key(ea));
      const delta = ea.score === null || eb.score === null ? null : eb.score - ea.score;
      return { a: ea, b: eb, delta };
    })
    .sort((p, q) => (p.delta === null) - (q.delta === null) || (p.delta - q.delta) ||
      (p.a.scenario < q.a.scenario ? -1 : 1));

  const scored = pairs.filter((p) => p.delta !== null);
  const mean = (xs) => (xs.length ? xs.reduce((x, y) => x + y, 0) / xs.length : null);
  document.getElementById("summary").textContent = `${pairs.length} scenarios in both · mean score A ` +
    `${fmt(mean(scored.map((p) => p.a.score)))}, B ${fmt(mean(scored.map((p) => p.b.score)))} · ` +
    `${scored.filter((p) => p.delta < -0.005).length} worse in B, ${scored.filter((p) => p.delta > 0.005).length} better`;

  const table = document.getElementById("table");
  table.tHead.append(el("tr", {}, ["scenario", "type", "mode", "A score", "B score", "B − A", "A fails", "B fails", ""]
    .map((c) => el("th", {}, c))));
  const badges = (e) => [e.status !== "ok" ? el("span", { class: "badge fail" }, "job " + e.status) : null,
    ...e.fails.map((f) => el("span", { class: "badge fail" }, index.checks[f]))];
  const row = (p) => el("tr", { class: p.delta < -0.005 ? "worse" : p.delta > 0.005 ? "better" : null },
    el("td", {}, el("a", { href: link("scenario.html", { id: p.a.id }) }, p.a.scenario)),
    el("td", {}, p.a.type), el("td", {}, p.a.mode),
    el("td", { class: "num" }, el("a", { href: link("scenario.html", { id: p.a.id }), class: Board.scoreClass(p.a.score) }, fmt(p.a.score))),
    el("td", { class: "num" }, el("a", { href: link("scenario.html", { id: p.b.id }), class: Board.scoreClass(p.b.score) }, fmt(p.b.score))),
    el("td", { class: "num delta" }, p.delta === null ? "–" : (p.delta > 0 ? "+" : "") + p.delta.toFixed(2)),
    el("td", {}, badges(p.a)), el("td", {}, badges(p.b)),
    el("td", {}, el("a", { href: link("compare.html", { a, b, mode: modeSelect.value, s: p.a.scenario, m: p.a.mode }) },
      "side by side")));
  const PAGE = 100;
  let shown = 0;
  const more = el("button", { id: "more", type: "button", onclick: () => showMore() }, `show ${PAGE} more`);
  table.after(more);
  function showMore() {
    table.tBodies[0].append(...pairs.slice(shown, shown + PAGE).map(row));
    shown = Math.min(pairs.length, shown + PAGE);
    more.hidden = shown >= pairs.length;
  }
  showMore();

  const chosen = pairs.find((p) => p.a.scenario === params.get("s") && p.a.mode === params.get("m"));
  if (chosen) detail(chosen);

  function detail(pair) {
    const box = document.getElementById("detail");
    const panel = (e, label) => el("div", { class: "half" },
      el("h3", {}, `${label}: ${sideOf(e)} · `, el("span", { class: Board.scoreClass(e.score) }, fmt(e.score))),
      el("canvas", { class: "replay", id: "replay-" + label }),
      el("pre", { class: "chain", id: "chain-" + label }, ""));
    box.append(el("h2", {}, `${pair.a.scenario} · ${pair.a.mode}`),
      el("div", { class: "controls" },
        el("button", { id: "play" }, "Play"),
        el("input", { id: "scrub", type: "range", min: 0, max: 150, value: 0, "aria-label": "time" }),
        el("select", { id: "rate", "aria-label": "speed" }, [1, 2, 4, 8].map((r) => el("option", { value: r }, r + "x"))),
        el("span", { id: "clock", class: "clock" })),
      el("div", { class: "pair" }, panel(pair.a, "A"), panel(pair.b, "B")));
    const load = (e) => Promise.all([e.replay ? Board.load("episode", e.id) : null, e.map ? Board.load("map", e.map) : null])
      .then(([data, map]) => (data ? (data.expert ? Board.load("expert", data.expert) : Promise.resolve(null))
        .then((track) => ({ episode: decodeEpisode(data), map, expert: track ? decodeTrack(track) : null })) : null));
    Promise.all([load(pair.a), load(pair.b)]).then((both) => {
      const replays = [];
      both.forEach((loaded, k) => {
        const label = k ? "B" : "A";
        if (!loaded) {
          document.getElementById("chain-" + label).textContent = "(no replay for this episode)";
          return;
        }
        const r = new Replay(document.getElementById("replay-" + label), loaded.episode, loaded.map, loaded.expert);
        r.onframe.push((frame) => {
          const i = loaded.episode.inForce[frame];
          document.getElementById("chain-" + label).textContent = i < 0 ? "(no plan yet)" :
            loaded.episode.replans[i].chain || "(this planner gives no chain)";
        });
        replays.push(r);
      });
      if (replays.length) {
        const ids = ["play", "scrub", "rate", "clock"];
        window.boardPlayer = new Player(replays, Object.fromEntries(ids.map((k) => [k, document.getElementById(k)])));
      }
    });
  }
})();
