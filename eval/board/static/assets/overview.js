// The overview: for each run its planners x OLS / NR-CLS / R-CLS and per-type tables, and how many scenarios fail
// each closed-loop check, every count a link to those scenarios.
"use strict";

(function () {
  Board.nav("Overview");
  const index = Board.index();
  if (!index) return Board.missing("No board data (data/index.js) next to this page: build it with sumo-drive board.");
  const { el, fmt, link } = Board;
  const checks = Object.keys(index.checks);

  const failures = document.getElementById("failures");
  failures.append(el("h2", {}, "Closed-loop checks failed"),
    el("p", { class: "muted" }, "Scenarios whose closed-loop score loses a factor to each check " +
      "(open-loop episodes are not driven by the planner and fail none). Click a count to list them."));
  const head = el("tr", {}, ["run", "planner", "mode", "episodes", "job errors"].map((c) => el("th", {}, c)),
    checks.map((c) => el("th", {}, index.checks[c])));
  const body = index.failures.map((row) => el("tr", {},
    el("td", {}, row.run), el("td", {}, row.planner), el("td", {}, row.mode),
    el("td", {}, el("a", { href: link("scenarios.html", { run: row.run, planner: row.planner, mode: row.mode }) },
                    String(row.episodes))),
    el("td", {}, row.errors ? el("a", { href: link("scenarios.html", { run: row.run, planner: row.planner,
                                                                        mode: row.mode, fail: "error" }) },
                                    String(row.errors)) : "0"),
    checks.map((c) => el("td", { class: row[c] ? "count fail" : "count" }, row[c] ?
      el("a", { href: link("scenarios.html", { run: row.run, planner: row.planner, mode: row.mode, fail: c }) },
         String(row[c])) : "0"))));
  failures.append(el("table", { class: "grid", id: "failure-counts" }, el("thead", {}, head), el("tbody", {}, body)));

  const runs = document.getElementById("runs");
  for (const run of index.runs) {
    runs.append(el("h2", {}, `Run ${run.label}`),
      el("p", { class: "muted" }, `${run.path} · ${run.kind === "eval" ? "sumo-drive eval" : "sumo-drive run"} · ` +
        `${run.episodes} episodes · planners ${run.planners.join(", ")} · modes ${run.modes.join(", ")}`));
    if (run.kind !== "eval") {
      runs.append(el("p", {}, el("a", { href: link("scenarios.html", { run: run.label }) }, "its episodes")));
      continue;
    }
    runs.append(el("h3", {}, "Planners x OLS / NR-CLS / R-CLS"), table(run.tables.report, run));
    runs.append(el("h3", {}, "Per scenario type"), table(run.tables.types, run));
  }

  function table(rows, run) {
    if (!rows.length) return el("p", { class: "muted" }, "(no episodes)");
    const cols = Object.keys(rows[0]);
    return el("table", { class: "grid" },
      el("thead", {}, el("tr", {}, cols.map((c) => el("th", {}, c)))),
      el("tbody", {}, rows.map((r) => el("tr", {}, cols.map((c) => {
        if (c === "planner" || c === "type") {
          const q = { run: run.label, planner: r.planner, type: r.type };
          return el("td", {}, el("a", { href: link("scenarios.html", q) }, String(r[c])));
        }
        return el("td", { class: typeof r[c] === "number" ? "num" : null }, fmt(r[c]));
      })))));
  }
})();
