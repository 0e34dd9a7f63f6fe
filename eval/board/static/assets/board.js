// Shared by every page: the data registry (data files are scripts calling Board.put, so the site also opens from
// disk), URL parameters, formatting, the navigation bar, the map and the small drawing helpers.
"use strict";

const Board = (() => {
  const store = {};
  const waiting = {};
  const folders = { map: "maps", expert: "experts", episode: "episodes" };

  function put(kind, key, data) {
    store[kind + "/" + key] = data;
    (waiting[kind + "/" + key] || []).forEach((resolve) => resolve(data));
    delete waiting[kind + "/" + key];
  }

  function get(kind, key) {
    return store[kind + "/" + key];
  }

  // The data of kind/key, loading data/<kind>s/<key>.js once; resolves to null when the file is missing.
  function load(kind, key) {
    const id = kind + "/" + key;
    if (id in store) return Promise.resolve(store[id]);
    return new Promise((resolve) => {
      const first = !waiting[id];
      (waiting[id] = waiting[id] || []).push(resolve);
      if (!first) return;
      const script = document.createElement("script");
      script.src = "data/" + folders[kind] + "/" + encodeURIComponent(key) + ".js";
      script.onerror = () => put(kind, key, null);
      document.head.appendChild(script);
    });
  }

  function params() {
    return new URLSearchParams(window.location.search);
  }

  function link(page, values) {
    const q = new URLSearchParams();
    Object.entries(values).forEach(([k, v]) => { if (v !== null && v !== undefined && v !== "") q.set(k, v); });
    const s = q.toString();
    return page + (s ? "?" + s : "");
  }

  function fmt(value, digits = 2) {
    if (value === null || value === undefined) return "–";
    if (typeof value === "number") return Number.isInteger(value) ? String(value) : value.toFixed(digits);
    if (typeof value === "boolean") return value ? "yes" : "no";
    return String(value);
  }

  // el("td", {class: "x", onclick: f}, child, "text", ...)
  function el(tag, attrs, ...children) {
    const node = document.createElement(tag);
    Object.entries(attrs || {}).forEach(([k, v]) => {
      if (v === null || v === undefined || v === false) return;
      if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
      else if (k === "text") node.textContent = v;
      else node.setAttribute(k, v === true ? "" : v);
    });
    children.flat().forEach((c) => {
      if (c === null || c === undefined) return;
      node.appendChild(typeof c === "string" || typeof c === "number" ? document.createTextNode(String(c)) : c);
    });
    return node;
  }

  function nav(active) {
    const pages = [["index.html", "Overview"], ["scenarios.html", "Scenarios"], ["compare.html", "Compare"]];
    const bar = el("nav", { class: "nav" }, el("span", { class: "brand" }, "sumo-drive board"),
      pages.map(([href, name]) => el("a", { href, class: name === active ? "active" : null }, name)));
    document.body.prepend(bar);
  }

  function index() {
    return get("index", "index");
  }

  function style() {
    return index().style;
  }

  function scoreClass(score) {
    if (score === null || score === undefined) return "score none";
    return "score " + (score >= 80 ? "good" : score >= 50 ? "fair" : "bad");
  }

  function undelta(values, stride = 1) {
    const out = values.slice();
    for (let k = stride; k < out.length; k++) out[k] += out[k - stride];
    return out;
  }

  // A network's layers as Path2D objects in world metres (built once per map).
  const mapPaths = new Map();
  function mapLayers(map) {
    if (!map) return null;
    if (mapPaths.has(map)) return mapPaths.get(map);
    const layers = {};
    for (const name of ["road", "sidewalk", "bike", "stripes", "dividers", "edges", "stop_lines"]) {
      const path = new Path2D();
      for (const shape of map[name] || []) {
        path.moveTo(shape[0] / 10, shape[1] / 10);
        for (let k = 2; k < shape.length; k += 2) path.lineTo(shape[k] / 10, shape[k + 1] / 10);
        if (name !== "dividers" && name !== "edges" && name !== "stop_lines") path.closePath();
      }
      layers[name] = path;
    }
    mapPaths.set(map, layers);
    return layers;
  }

  // Draws the map with the context already in world coordinates; `px` is one screen pixel in metres.
  function drawMap(ctx, map, px, detail = true) {
    const s = style();
    const layers = mapLayers(map);
    if (!layers) return;
    ctx.fillStyle = s.sidewalk; ctx.fill(layers.sidewalk);
    ctx.fillStyle = s.bike; ctx.fill(layers.bike);
    ctx.fillStyle = s.road; ctx.strokeStyle = s.road; ctx.lineWidth = px;
    ctx.fill(layers.road); ctx.stroke(layers.road);
    if (!detail) return;
    ctx.fillStyle = s.marking; ctx.fill(layers.stripes);
    ctx.strokeStyle = s.marking;
    ctx.lineWidth = Math.max(0.15, px); ctx.stroke(layers.edges);
    ctx.lineWidth = Math.max(0.12, px); ctx.setLineDash([3, 6]); ctx.stroke(layers.dividers); ctx.setLineDash([]);
    ctx.lineWidth = Math.max(0.4, px); ctx.stroke(layers.stop_lines);
  }

  // The corners of an oriented box around its centre.
  function box(x, y, yaw, length, width) {
    const c = Math.cos(yaw), s = Math.sin(yaw), hl = length / 2, hw = width / 2;
    return [[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]].map(([dx, dy]) => [x + c * dx - s * dy, y + s * dx + c * dy]);
  }

  function polygon(ctx, points) {
    ctx.beginPath();
    points.forEach(([x, y], k) => (k ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
    ctx.closePath();
  }

  // A canvas sized to its CSS box in device pixels; returns its 2D context with CSS-pixel units.
  function fitCanvas(canvas) {
    const ratio = window.devicePixelRatio || 1;
    const w = canvas.clientWidth, h = canvas.clientHeight;
    if (canvas.width !== Math.round(w * ratio) || canvas.height !== Math.round(h * ratio)) {
      canvas.width = Math.round(w * ratio);
      canvas.height = Math.round(h * ratio);
    }
    const ctx = canvas.getContext("2d");
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    return ctx;
  }

  function missing(message) {
    document.querySelector("main").prepend(el("p", { class: "problem" }, message));
  }

  return { put, get, load, params, link, fmt, el, nav, index, style, scoreClass, undelta, mapLayers, drawMap, box,
           polygon, fitCanvas, missing };
})();
