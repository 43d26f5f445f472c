// Record: waveform, amplitude spectrum and squared envelope spectrum, reduced by the server
// to the chart's width and again on every zoom; fault-frequency cursors; the diagnosis.
"use strict";
(async function () {
  const { api, el, header, status, verdict, pct, num, when, size, levels, flags,
    traceChart, zoomForm, FAMILY_COLOURS, FAMILY_NAMES } = BCM;
  const session = await header(null);
  const recordId = window.location.pathname.split("/").filter(Boolean).pop();
  let detail;
  try {
    detail = await api(`/ui/api/records/${recordId}`);
  } catch (e) {
    document.getElementById("title").textContent = e.status === 404 ? "Record not found" : "Record";
    status(e.message, true);
    return;
  }
  const record = detail.record, d = record.diagnosis;
  document.getElementById("title").textContent = `Record of ${when(record.measured_at)}`;
  if (detail.point) {
    document.getElementById("crumbs").append(" · ",
      el("a", { href: `/ui/points/${detail.point.id}`, text: `${detail.point.asset} / ${detail.point.name}` }));
  }

  function summary() {
    const dl = document.getElementById("summary");
    dl.replaceChildren();
    const row = (term, value) => dl.append(el("dt", { text: term }), el("dd", {}, value));
    row("Verdict", d ? verdict(d.verdict) : verdict(null));
    row("Confidence", d ? pct(d.confidence) : "—");
    row("Size", size(d));
    row("Size basis", d && d.size_basis ? d.size_basis : "—");
    row("Quality", flags(detail.quality_flags));
    row("Notes", d && d.notes && d.notes.length ? el("ul", {}, ...d.notes.map((n) => el("li", { text: n }))) : "—");
    if (d && d.indicators) row("Levels", levels(d.indicators));
    row("Shaft speed", `${num(detail.shaft_speed_hz, 3)} Hz (${num(detail.shaft_speed_hz * 60, 1)} rpm, ${detail.speed_source})`);
    row("Bearing", record.bearing);
    row("Demodulation band", d && d.band_hz ? `${num(d.band_hz[0], 0)}–${num(d.band_hz[1], 0)} Hz` : "—");
    row("Record", `${record.n_samples} ${record.dtype} samples at ${record.fs_hz} Hz (${record.duration_s.toFixed(2)} s), ${record.units}`);
    row("Diagnosis", d ? `${d.algorithm_version}, ${when(d.created_at)}` : record.diagnosis_status);
  }
  summary();

  document.getElementById("download").href = `/ui/records/${recordId}/samples`;
  const rerun = document.getElementById("rerun");
  if (!session.can_write) {
    rerun.disabled = true;
    document.getElementById("rerun-note").textContent = "A read-only key cannot re-run the diagnosis.";
  }
  rerun.addEventListener("click", async () => {
    rerun.disabled = true;
    status("Diagnosing again…");
    try {
      await api(`/ui/api/records/${recordId}/diagnoses`, { method: "POST" });
      status("Diagnosed again: reloading.");
      window.location.reload();
    } catch (e) {
      status(e.message, true);
      rerun.disabled = false;
    }
  });

  // cursors: families switched on and off with checkboxes, listed in a table; first on:
  // the family of a fault verdict (with its sidebands), else the three defect families
  const charts = [];
  const FAULT_FAMILY = { outer: "bpfo", inner: "bpfi", ball: "bsf" };
  const called = d ? FAULT_FAMILY[d.verdict] : undefined;
  const on = new Set(called ? [called] : ["bpfo", "bpfi", "bsf"]);
  let sidebands = called === "bpfi" || called === "bsf";
  const families = document.getElementById("families");
  const redraw = () => charts.forEach((c) => c.redraw());
  function toggle(id, text, checked, onChange, colour) {
    const box = el("input", { type: "checkbox", id, checked });
    box.addEventListener("change", () => { onChange(box.checked); redraw(); });
    const swatch = el("span", { class: "swatch" });
    if (colour) swatch.style.background = colour;
    families.append(el("span", {}, box, " ", el("label", { htmlFor: id }, swatch, text)));
  }
  for (const f of Object.keys(FAMILY_NAMES)) {
    toggle(`family-${f}`, FAMILY_NAMES[f], on.has(f), (v) => (v ? on.add(f) : on.delete(f)), FAMILY_COLOURS[f]);
  }
  toggle("family-sidebands", "sidebands (dashed)", sidebands, (v) => { sidebands = v; }, null);
  document.getElementById("cursor-basis").textContent =
    `At ${num(detail.shaft_speed_hz, 3)} Hz shaft speed (${detail.speed_source}); ` +
    "sidebands: ± f_r around BPFI, ± FTF around BSF.";
  const cursorBody = document.querySelector("#cursors tbody");
  for (const c of detail.cursors) {
    cursorBody.append(el("tr", { "data-family": c.family, "data-harmonic": c.harmonic, "data-sideband": c.sideband,
      "data-hz": c.frequency_hz, "data-order": c.order },
    el("th", { scope: "row", text: c.label }),
    el("td", { class: "num hz", text: c.frequency_hz.toFixed(2) }),
    el("td", { class: "num order", text: c.order.toFixed(3) })));
  }
  const visibleCursors = () => detail.cursors.filter((c) => on.has(c.family) && (sidebands || !c.sideband));

  const evidence = document.querySelector("#evidence tbody");
  for (const e of d ? d.evidence : []) {
    evidence.append(el("tr", {}, el("td", { text: e.family }), el("td", { class: "num", text: e.harmonic }),
      el("td", { class: "num", text: num(e.expected_hz, 2) }), el("td", { class: "num", text: num(e.found_hz, 2) }),
      el("td", { class: "num", text: num(e.snr_db, 1) })));
  }
  if (!d || !d.evidence.length) evidence.append(el("tr", {}, el("td", { colSpan: 5, text: "No significant fault family." })));

  // charts: one request for the first view of all three, one per zoom
  const columns = Math.min(2000, Math.max(320, document.getElementById("chart-envelope").clientWidth));
  const first = await api(`/ui/api/records/${recordId}/traces?columns=${columns}`);
  function fetcher(kind) {
    let initial = first[kind];
    return async (lo, hi) => {
      if (lo === null && hi === null && initial) { const t = initial; initial = null; return t; }
      const q = new URLSearchParams({ kind, columns: String(columns) });
      if (lo !== null) q.set("lo", String(Math.max(0, lo)));
      if (hi !== null) q.set("hi", String(hi));
      status("");
      return (await api(`/ui/api/records/${recordId}/traces?${q}`))[kind];
    };
  }
  const unit = record.units;
  const specs = [
    ["envelope", "frequency (Hz)", `(${unit})²`, visibleCursors, "Hz"],
    ["spectrum", "frequency (Hz)", unit, visibleCursors, "Hz"],
    ["waveform", "time (s)", unit, null, "s"],
  ];
  // the range form under a chart: the keyboard's way to zoom
  function zoomFormFor(kind, xUnit, container) {
    const field = (name, text) => el("div", {},
      el("label", { htmlFor: `${kind}-${name}`, text: `${text} (${xUnit})` }),
      el("input", { id: `${kind}-${name}`, name, type: "number", step: "any", min: "0" }));
    const form = el("form", { id: `zoom-${kind}`, class: "zoom", "aria-label": `Range of the ${kind} chart` },
      field("lo", "From"), field("hi", "To"),
      el("div", {}, el("button", { type: "submit", text: "Zoom" })),
      el("div", {}, el("button", { type: "button", name: "reset", class: "secondary", text: "Reset" })));
    container.after(form);
    return form;
  }
  for (const [kind, xLabel, yLabel, cursors, xUnit] of specs) {
    const container = document.getElementById(`chart-${kind}`);
    if (kind === "envelope" && !first.envelope) {
      document.getElementById("envelope-note").textContent = "No diagnosis yet: no demodulation band to show.";
      continue;
    }
    if (kind === "envelope") {
      document.getElementById("envelope-note").textContent =
        `Demodulated in ${num(first.band_hz[0], 0)}–${num(first.band_hz[1], 0)} Hz (the diagnosis's band).`;
    }
    const chart = traceChart(container, { xLabel, yLabel, fetchRange: fetcher(kind), cursors });
    zoomForm(zoomFormFor(kind, xUnit, container), chart, xUnit);
    await chart.load(null, null);
    charts.push(chart);
  }
  document.body.dataset.ready = "true";
})();
