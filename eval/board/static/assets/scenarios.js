// The scenario table: every episode on the board, filterable by run, planner, mode, type, network, score and
// event or failed check, sortable by any column, each row with a thumbnail of the ego's path on the map.
"use strict";

(function () {
  Board.nav("Scenarios");
  const index = Board.index();
  if (!index) return Board.missing("No board data (data/index.js) next to this page: build it with sumo-drive board.");
  const { el, fmt } = Board;
  const params = Board.params();
  const entries = index.entries;
  const eventKinds = [...new Set(entries.flatMap((e) => Object.keys(e.events)))].sort();

  const columns = [
    { key: "thumb", label: "", sort: null },
    { key: "scenario", label: "scenario", sort: (e) => e.scenario },
    { key: "type", label: "type", sort: (e) => e.type },
    { key: "network", label: "network", sort: (e) => e.network },
    { key: "run", label: "run", sort: (e) => e.run },
    { key: "planner", label: "planner", sort: (e) => e.planner },
    { key: "mode", label: "mode", sort: (e) => e.mode },
    { key: "score", label: "score", sort: (e) => e.score },
    { key: "score_tl", label: "score (TL)", sort: (e) => e.score_tl },
    { key: "fails", label: "fails", sort: (e) => e.fails.length + (e.status !== "ok" ? 10 : 0) },
    { key: "events", label: "events", sort: (e) => Object.values(e.events).reduce((a, b) => a + b, 0) },
    { key: "llm_driven", label: "model driven %", sort: (e) => e.llm_driven },
  ];

  // ---- filters
  const form = document.getElementById("filters");
  const choices = (key) => [...new Set(entries.map((e) => e[key]))].sort();
  const select = (name, label, options) => {
    const node = el("select", { name, id: "f-" + name },
      el("option", { value: "" }, "all"), options.map(([v, text]) => el("option", { value: v }, text)));
    node.value = params.get(name) || "";
    form.append(el("label", {}, label, " ", node));
  };
  for (const key of ["run", "planner", "mode", "type", "network"]) select(key, key, choices(key).map((v) => [v, v]));
  select("fail", "fails", [["any", "any check"], ["error", "job error"],
    ...Object.entries(index.checks).map(([k, label]) => [k, label])]);
  select("event", "event", eventKinds.map((k) => [k, k.replace(/_/g, " ")]));
  form.append(el("label", {}, "score ", el("input", { name: "min", id: "f-min", type: "number", placeholder: "min",
    step: "any", value: params.get("min") || "" }), " – ", el("input", { name: "max", id: "f-max", type: "number",
    placeholder: "max", step: "any", value: params.get("max") || "" })));
  form.append(el("label", {}, "search ", el("input", { name: "q", id: "f-q", type: "search", value: params.get("q") || "" })));
  form.addEventListener("input", apply);
  form.addEventListener("submit", (e) => e.preventDefault());

  // ---- table: the filtered episodes, sorted, PAGE rows at a time (more on request)
  const PAGE = 100;
  let limit = PAGE;
  const table = document.getElementById("table");
  const head = el("tr", {}, columns.map((c) => el("th", {
    "data-key": c.key, class: c.sort ? "sortable" : null, onclick: c.sort ? () => sortBy(c.key) : null,
  }, c.label)));
  table.tHead.append(head);
  const body = table.tBodies[0];
  const more = el("button", { id: "more", type: "button", hidden: true,
                             onclick: () => { limit += PAGE; render(); } }, `show ${PAGE} more`);
  table.after(more);
  const rows = new Map();
  let sort = { key: params.get("sort") || "score", dir: params.get("dir") === "desc" ? -1 : 1 };
  let thumbnails = null;  // the observer that draws thumbnails as they scroll into view

  function rowOf(e) {
    if (rows.has(e.id)) return rows.get(e.id);
    const href = Board.link("scenario.html", { id: e.id });
    const thumb = el("canvas", { class: "thumb", width: 128, height: 72, "data-id": e.id });
    const events = Object.entries(e.events).map(([k, n]) => el("span", {
      class: "badge " + (Board.style().alert_kinds.includes(k) ? "fail" : "warn"), title: `${n} steps` },
      k.replace(/_/g, " ")));
    const fails = e.fails.map((f) => el("span", { class: "badge fail" }, index.checks[f]));
    if (e.status !== "ok") fails.unshift(el("span", { class: "badge fail", title: e.reason }, "job " + e.status));
    const tr = el("tr", { "data-id": e.id },
      el("td", {}, el("a", { href }, thumb)),
      el("td", {}, el("a", { href }, e.scenario)),
      el("td", {}, e.type.replace(/_/g, " ")), el("td", {}, e.network), el("td", { class: "nowrap" }, e.run),
      el("td", {}, e.planner),
      el("td", {}, e.mode),
      el("td", { class: "num" }, el("span", { class: Board.scoreClass(e.score) }, fmt(e.score))),
      el("td", { class: "num" }, fmt(e.score_tl)),
      el("td", {}, fails), el("td", {}, events),
      el("td", { class: "num" }, fmt(e.llm_driven, 1)));
    rows.set(e.id, tr);
    if (thumbnails) thumbnails.observe(thumb);
    return tr;
  }

  function sortBy(key) {
    sort = { key, dir: sort.key === key ? -sort.dir : 1 };
    render();
  }

  function matches(e, f) {
    for (const key of ["run", "planner", "mode", "type", "network"]) if (f[key] && e[key] !== f[key]) return false;
    if (f.fail === "any" && !e.fails.length && e.status === "ok") return false;
    if (f.fail === "error" && e.status === "ok") return false;
    if (f.fail && f.fail !== "any" && f.fail !== "error" && !e.fails.includes(f.fail)) return false;
    if (f.event && !e.events[f.event]) return false;
    if (f.min !== "" && !(e.score >= Number(f.min))) return false;
    if (f.max !== "" && !(e.score <= Number(f.max))) return false;
    if (f.q && !(`${e.scenario} ${e.type} ${e.planner} ${e.run}`.toLowerCase().includes(f.q.toLowerCase()))) return false;
    return true;
  }

  function filters() {
    return Object.fromEntries([...new FormData(form).entries()].map(([k, v]) => [k, String(v)]));
  }

  function apply() {
    limit = PAGE;
    render();
  }

  function render() {
    const f = filters();
    const column = columns.find((c) => c.key === sort.key) || columns[7];
    const value = column.sort;
    const shown = entries.filter((e) => matches(e, f)).sort((a, b) => {
      const va = value(a), vb = value(b);
      if (va === vb) return a.scenario < b.scenario ? -1 : a.scenario > b.scenario ? 1 : 0;
      if (va === null || va === undefined) return 1;  // missing values last, whatever the direction
      if (vb === null || vb === undefined) return -1;
      return (va < vb ? -1 : 1) * sort.dir;
    });
    body.replaceChildren(...shown.slice(0, limit).map(rowOf));
    more.hidden = shown.length <= limit;
    document.getElementById("count").textContent = `${shown.length} of ${entries.length} episodes` +
      (shown.length > limit ? ` · the first ${limit} shown` : "");
    head.querySelectorAll("th").forEach((th) => {
      th.classList.toggle("asc", th.dataset.key === column.key && sort.dir > 0);
      th.classList.toggle("desc", th.dataset.key === column.key && sort.dir < 0);
    });
    const q = new URLSearchParams(Object.entries(f).filter(([, v]) => v !== ""));
    if (sort.key !== "score") q.set("sort", sort.key);
    if (sort.dir < 0) q.set("dir", "desc");
    history.replaceState(null, "", "?" + q.toString());
  }

  // ---- thumbnails, drawn when they scroll into view
  const maps = {};
  const byId = new Map(entries.map((e) => [e.id, e]));
  Promise.all(index.maps.map((k) => Board.load("map", k).then((m) => { maps[k] = m; }))).then(() => {
    thumbnails = new IntersectionObserver((items) => items.forEach((item) => {
      if (!item.isIntersecting) return;
      thumbnails.unobserve(item.target);
      thumbnail(item.target, byId.get(item.target.dataset.id));
    }), { rootMargin: "200px" });
    rows.forEach((tr) => thumbnails.observe(tr.querySelector("canvas.thumb")));
  });

  function thumbnail(canvas, e) {
    const s = Board.style();
    const ctx = Board.fitCanvas(canvas);
    const w = canvas.clientWidth, h = canvas.clientHeight;
    ctx.fillStyle = s.ground;
    ctx.fillRect(0, 0, w, h);
    const pts = [];
    for (let k = 0; k < e.thumb.length; k += 2) pts.push([e.thumb[k] / 10, e.thumb[k + 1] / 10]);
    if (!pts.length) return;
    const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
    const cx = (Math.min(...xs) + Math.max(...xs)) / 2, cy = (Math.min(...ys) + Math.max(...ys)) / 2;
    const span = Math.max(40, (Math.max(...xs) - Math.min(...xs)) * 1.3, (Math.max(...ys) - Math.min(...ys)) * 1.3 * w / h);
    const scale = w / span;
    ctx.save();
    ctx.translate(w / 2, h / 2);
    ctx.scale(scale, -scale);
    ctx.translate(-cx, -cy);
    Board.drawMap(ctx, maps[e.map], 1 / scale, false);
    ctx.strokeStyle = e.fails.includes("collision") ? s.alert : s.ego;
    ctx.lineWidth = 3 / scale;
    ctx.lineJoin = "round";
    ctx.beginPath();
    pts.forEach(([x, y], k) => (k ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
    ctx.stroke();
    ctx.fillStyle = ctx.strokeStyle;
    const [ex, ey] = pts[pts.length - 1];
    ctx.beginPath();
    ctx.arc(ex, ey, 4 / scale, 0, 2 * Math.PI);
    ctx.fill();
    ctx.restore();
    canvas.dataset.drawn = "1";
  }

  render();
})();
