// Point: trends of the diagnosis (confidence, evidence per family, size with interval) and
// of the record levels when the diagnoses carry them, and the point's records.
"use strict";
(async function () {
  const { api, el, header, status, verdict, pct, when, size, levels, levelLabel, FAMILY_COLOURS } = BCM;
  await header(null);
  const pointId = window.location.pathname.split("/").filter(Boolean).pop();
  const info = await api(`/ui/api/points/${pointId}`).catch((e) => { status(e.message, true); throw e; });
  document.getElementById("title").textContent = `${info.asset} / ${info.point.name}`;
  document.title = `${info.asset} / ${info.point.name} · bearing-cm console`;
  document.getElementById("subtitle").textContent =
    `Bearing ${info.point.bearing}, ${info.point.direction} sensor` +
    (info.point.load_n ? `, load ${info.point.load_n} N` : "");

  const FAMILY_OF = { outer: "bpfo", inner: "bpfi", ball: "bsf" };
  const plots = [];
  function timeChart(id, series, data) {
    const container = document.getElementById(id);
    container.replaceChildren();
    const opts = {
      width: Math.max(320, container.clientWidth - 16), height: 220,
      series: [{ label: "measured" }, ...series],
      axes: [{}, { size: 60 }],
      cursor: { drag: { x: true, y: false } },
      hooks: { setScale: [(u, key) => { if (key === "x") sync(u); }] },
    };
    const plot = new uPlot(opts, data, container);
    plots.push(plot);
    return plot;
  }
  let syncing = false;
  function sync(source) {
    if (syncing) return;
    syncing = true;
    for (const p of plots) if (p !== source) p.setScale("x", { min: source.scales.x.min, max: source.scales.x.max });
    syncing = false;
  }

  function draw(items) {
    plots.length = 0;
    const t = items.map((i) => Date.parse(i.measured_at) / 1000);
    timeChart("chart-confidence", [{ label: "confidence", stroke: "#102a43", width: 2,
      points: { show: true } }], [t, items.map((i) => i.confidence)]);
    const families = [...new Set(items.flatMap((i) => Object.keys(i.significance || {})))];
    timeChart("chart-evidence", families.map((f) => ({ label: f, stroke: FAMILY_COLOURS[FAMILY_OF[f]] || "#4a4a4a",
      width: 2, points: { show: true } })),
      [t, ...families.map((f) => items.map((i) => (i.significance || {})[f] ?? null))]);
    const iv = (k) => items.map((i) => (i.size_interval_mm ? i.size_interval_mm[k] : null));
    timeChart("chart-size", [
      { label: "size (mm)", stroke: "#b3261e", width: 2, points: { show: true } },
      { label: "80 % low", stroke: "#b3261e", dash: [4, 4] },
      { label: "80 % high", stroke: "#b3261e", dash: [4, 4] },
    ], [t, items.map((i) => i.size_mm), iv(0), iv(1)]);
    // levels (RMS, crest factor, ...) appear once the diagnoses report indicators
    const levelKeys = [...new Set(items.flatMap((i) => Object.entries(i.indicators || {})
      .filter(([, v]) => typeof v === "number").map(([k]) => k)))];
    const section = document.getElementById("levels");
    section.hidden = !levelKeys.length;
    if (levelKeys.length) {
      const colours = ["#102a43", "#b3261e", "#1f5fbf", "#2e7d32", "#8a5a00", "#6a1b9a", "#4a4a4a"];
      timeChart("chart-levels", levelKeys.map((k, n) => ({ label: levelLabel(k), stroke: colours[n % colours.length], width: 2 })),
        [t, ...levelKeys.map((k) => items.map((i) => (i.indicators || {})[k] ?? null))]);
    }
  }

  const sinceInput = document.getElementById("since"), untilInput = document.getElementById("until");
  async function loadTrend() {
    const query = new URLSearchParams();
    if (sinceInput.value) query.set("since", new Date(sinceInput.value + "Z").toISOString());
    if (untilInput.value) query.set("until", new Date(untilInput.value + "Z").toISOString());
    status("Loading the trend…");
    const trend = await api(`/ui/api/points/${pointId}/trend?${query}`);
    draw(trend.items);
    status(trend.truncated ? `Showing the latest ${trend.max_points} diagnoses: narrow the range to see older ones.`
      : `${trend.items.length} diagnoses.`);
  }
  document.getElementById("range").addEventListener("submit", (e) => { e.preventDefault(); loadTrend().catch((x) => status(x.message, true)); });
  document.getElementById("range-reset").addEventListener("click", () => {
    sinceInput.value = untilInput.value = ""; loadTrend().catch((x) => status(x.message, true));
  });

  let cursor = null;
  const more = document.getElementById("more");
  async function loadRecords() {
    const query = new URLSearchParams({ limit: "25" });
    if (cursor) query.set("cursor", cursor);
    const page = await api(`/ui/api/points/${pointId}/records?${query}`);
    const tbody = document.querySelector("#records tbody");
    for (const r of page.items) {
      const d = r.diagnosis;
      tbody.append(el("tr", {},
        el("th", { scope: "row" }, el("a", { href: `/ui/records/${r.id}`, text: when(r.measured_at) })),
        el("td", {}, verdict(d ? d.verdict : null)),
        el("td", { class: "num", text: d ? pct(d.confidence) : "—" }),
        el("td", { text: size(d) }),
        el("td", { text: d && d.indicators ? levels(d.indicators) : "—" }),
        el("td", { class: "num", text: `${r.duration_s.toFixed(1)} s` })));
    }
    cursor = page.next_cursor;
    more.hidden = !cursor;
  }
  more.addEventListener("click", () => loadRecords().catch((e) => status(e.message, true)));
  await Promise.all([loadTrend(), loadRecords()]).catch((e) => status(e.message, true));
})();
