// Shared by every console page: the header, the API calls (session cookie + CSRF token),
// formatting, and charts (uPlot) with zoom and fault-frequency cursors.
"use strict";

const BCM = (function () {
  let sessionPromise = null;

  function session() {
    if (!sessionPromise) sessionPromise = api("/ui/api/session");
    return sessionPromise;
  }

  async function api(path, options) {
    const opts = Object.assign({ credentials: "same-origin", headers: {} }, options || {});
    if (opts.method && opts.method !== "GET") {
      const s = await session();
      opts.headers["X-CSRF-Token"] = s.csrf_token;
    }
    const response = await fetch(path, opts);
    if (response.status === 401) {
      window.location.assign("/ui/login");
      throw new Error("not signed in");
    }
    const type = response.headers.get("content-type") || "";
    const body = type.includes("json") ? await response.json() : null;
    if (!response.ok) {
      const detail = body && (body.detail || body.title);
      const error = new Error(typeof detail === "string" ? detail : `HTTP ${response.status}`);
      error.status = response.status;
      throw error;
    }
    return body;
  }

  function el(tag, attrs, ...children) {
    const node = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v === null || v === undefined || v === false) continue;
      if (k === "class") node.className = v;
      else if (k === "text") node.textContent = v;
      else if (k.startsWith("data-")) node.setAttribute(k, v);
      else if (k in node) node[k] = v;
      else node.setAttribute(k, v);
    }
    for (const c of children) {
      if (c === null || c === undefined) continue;
      node.append(c instanceof Node ? c : document.createTextNode(String(c)));
    }
    return node;
  }

  async function header(current) {
    const top = document.getElementById("top");
    const links = [["fleet", "/ui/", "Fleet"], ["upload", "/ui/upload", "Upload"]];
    const ul = el("ul");
    for (const [key, href, text] of links) {
      ul.append(el("li", {}, el("a", { href, text, "aria-current": key === current ? "page" : null })));
    }
    const csrf = el("input", { type: "hidden", name: "csrf_token" });
    const role = el("span", { class: "role" });
    const form = el("form", { method: "post", action: "/ui/logout" }, role, csrf,
      el("button", { type: "submit", text: "Sign out" }));
    top.append(el("a", { class: "brand", href: "/ui/", text: "bearing-cm console" }),
      el("nav", { "aria-label": "Main" }, ul), form);
    const s = await session();
    csrf.value = s.csrf_token;
    role.textContent = s.can_write ? "write key" : "read-only key";
    return s;
  }

  function status(message, isError) {
    const node = document.getElementById("status");
    if (!node) return;
    node.textContent = message || "";
    node.className = "status" + (isError ? " error" : "");
  }

  const VERDICT_TEXT = { healthy: "healthy", outer: "outer race", inner: "inner race",
    ball: "ball", no_call: "no call" };

  function verdict(v) {
    const key = v || "none";
    return el("span", { class: `verdict verdict-${key}`, text: v ? VERDICT_TEXT[v] || v : "no diagnosis" });
  }
  const pct = (x) => (x === null || x === undefined ? "—" : `${(100 * x).toFixed(0)} %`);
  const num = (x, digits) => (x === null || x === undefined ? "—" : Number(x).toFixed(digits));
  const when = (iso) => (iso ? new Date(iso).toISOString().replace("T", " ").slice(0, 19) + " UTC" : "—");
  // a point estimate with its 80 % interval, or the bound of a size the record cannot resolve
  function size(d) {
    if (!d) return "—";
    const iv = d.size_interval_mm;
    if (d.size_mm === null || d.size_mm === undefined) {
      return iv && d.size_below_resolution ? `below ${iv[1].toFixed(2)} mm (not resolved)` : "—";
    }
    return iv ? `${d.size_mm.toFixed(2)} mm (${iv[0].toFixed(2)}–${iv[1].toFixed(2)})` : `${d.size_mm.toFixed(2)} mm`;
  }
  // the diagnosis's indicators, named for a reader, with their units
  const LEVELS = { rms_m_s2: ["RMS", "m/s²"], peak_m_s2: ["peak", "m/s²"],
    crest_factor: ["crest factor", ""], kurtosis: ["kurtosis", ""],
    rms_velocity_mm_s: ["RMS velocity", "mm/s"], envelope_rms_m_s2: ["envelope RMS", "m/s²"],
    iso20816_zone: ["ISO 20816-3 zone", ""] };
  const level = (key) => LEVELS[key] || [key, ""];
  // a chart legend's name of one indicator: "RMS (m/s²)"
  function levelLabel(key) {
    const [name, unit] = level(key);
    return unit ? `${name} (${unit})` : name;
  }
  function levels(indicators) {
    const parts = Object.entries(indicators || {}).filter(([, v]) => v !== null).map(([k, v]) => {
      const [name, unit] = level(k);
      const value = typeof v === "number" ? Number(v.toPrecision(4)).toString() : v;
      return `${name} ${value}${unit ? ` ${unit}` : ""}`;
    });
    return parts.join(", ") || "—";
  }
  function flags(list) {
    const span = el("span");
    if (!list || !list.length) span.textContent = "no flags";
    for (const f of list || []) span.append(el("span", { class: "flag", text: f.replaceAll("_", " ") }));
    return span;
  }

  // ---- charts -------------------------------------------------------------------------

  const FAMILY_COLOURS = { shaft: "#4a4a4a", ftf: "#8a5a00", bpfo: "#b3261e", bpfi: "#1f5fbf", bsf: "#2e7d32" };
  const FAMILY_NAMES = { shaft: "shaft f_r", ftf: "FTF", bpfo: "BPFO", bpfi: "BPFI", bsf: "BSF" };

  // min/max per column -> one line that goes down and up within each column
  function interleave(trace) {
    const n = trace.x.length, x = new Float64Array(2 * n), y = new Float64Array(2 * n);
    for (let i = 0; i < n; i++) {
      x[2 * i] = x[2 * i + 1] = trace.x[i];
      y[2 * i] = trace.y_min[i];
      y[2 * i + 1] = trace.y_max[i];
    }
    return [x, y];
  }

  // uPlot plugin: vertical lines at the cursors of the families switched on
  function cursorPlugin(getCursors) {
    return {
      hooks: {
        draw: [(u) => {
          const cursors = getCursors();
          if (!cursors.length) return;
          const { ctx } = u, { top, height } = u.bbox;
          const lo = u.scales.x.min, hi = u.scales.x.max;
          ctx.save();
          ctx.lineWidth = 1.5 * devicePixelRatio;
          ctx.font = `${11 * devicePixelRatio}px system-ui, sans-serif`;
          // labels on two rows, left out where they would overlap the previous one
          const lastLabel = [-Infinity, -Infinity], gap = 4 * devicePixelRatio;
          for (const c of cursors) {
            if (c.frequency_hz < lo || c.frequency_hz > hi) continue;
            const x = Math.round(u.valToPos(c.frequency_hz, "x", true));
            ctx.strokeStyle = ctx.fillStyle = FAMILY_COLOURS[c.family];
            ctx.setLineDash(c.sideband ? [3 * devicePixelRatio, 3 * devicePixelRatio] : []);
            ctx.beginPath(); ctx.moveTo(x, top); ctx.lineTo(x, top + height); ctx.stroke();
            if (c.sideband) continue;
            const row = lastLabel[0] <= lastLabel[1] ? 0 : 1;
            if (x <= lastLabel[row]) continue;
            ctx.fillText(c.label, x + 3 * devicePixelRatio, top + (12 + 13 * row) * devicePixelRatio);
            lastLabel[row] = x + ctx.measureText(c.label).width + gap;
          }
          ctx.restore();
        }],
      },
    };
  }

  // A zoomable chart of a reduced trace: drag to zoom (the server reduces the new range
  // again), or type the range in the form below it; Reset shows the first view.
  function traceChart(container, { title, xLabel, yLabel, fetchRange, cursors }) {
    const width = Math.max(320, container.clientWidth - 16);
    let plot = null;
    const opts = {
      title, width, height: 220,
      scales: { x: { time: false } },
      axes: [{ label: xLabel }, { label: yLabel, size: 70 }],
      series: [{ label: xLabel }, { label: yLabel, stroke: "#102a43", width: 1 }],
      legend: { show: false },
      cursor: { drag: { x: true, y: false, setScale: false } },
      plugins: cursors ? [cursorPlugin(cursors)] : [],
      hooks: {
        setSelect: [(u) => {
          if (u.select.width < 3) return;
          const lo = u.posToVal(u.select.left, "x"), hi = u.posToVal(u.select.left + u.select.width, "x");
          u.setSelect({ left: 0, width: 0 }, false);
          load(lo, hi);
        }],
      },
    };
    const state = { lo: null, hi: null, trace: null };
    async function load(lo, hi) {
      const trace = await fetchRange(lo, hi);
      if (!trace) return;
      state.trace = trace;
      const data = interleave(trace);
      if (!plot) plot = new uPlot(opts, [data[0], data[1]], container);
      else {
        plot.setData([data[0], data[1]], false);
        plot.setScale("x", { min: trace.lo, max: trace.hi });
      }
      plot.setScale("x", { min: trace.lo, max: trace.hi });
      container.dataset.lo = trace.lo;
      container.dataset.hi = trace.hi;
      if (state.onload) state.onload(trace);
    }
    state.load = load;
    state.redraw = () => plot && plot.redraw();
    return state;
  }

  function zoomForm(form, chart, unit) {
    const lo = form.querySelector("input[name=lo]"), hi = form.querySelector("input[name=hi]");
    chart.onload = (t) => { lo.value = +t.lo.toPrecision(6); hi.value = +t.hi.toPrecision(6); };
    form.addEventListener("submit", (event) => {
      event.preventDefault();
      const a = parseFloat(lo.value), b = parseFloat(hi.value);
      if (!(a < b)) { status(`Give a range with "from" below "to" (${unit}).`, true); return; }
      chart.load(a, b).catch((e) => status(e.message, true));
    });
    form.querySelector("button[name=reset]").addEventListener("click", () => {
      chart.load(null, null).catch((e) => status(e.message, true));
    });
  }

  return { api, session, el, header, status, verdict, pct, num, when, size, levels, levelLabel, flags,
    traceChart, zoomForm, FAMILY_COLOURS, FAMILY_NAMES, interleave };
})();
