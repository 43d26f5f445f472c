// Fleet: every measurement point with its latest diagnosis, worst first, filtered, paged.
"use strict";
(async function () {
  const { api, el, header, status, verdict, pct, when, size, flags } = BCM;
  await header("fleet");
  const params = new URLSearchParams(window.location.search);
  const form = document.getElementById("filters");
  const verdictSelect = document.getElementById("verdict");
  const assetSelect = document.getElementById("asset");
  verdictSelect.value = params.get("verdict") || "";
  let page = Math.max(1, parseInt(params.get("page") || "1", 10) || 1);

  async function load() {
    const query = new URLSearchParams({ page: String(page) });
    if (verdictSelect.value) query.set("verdict", verdictSelect.value);
    const asset = assetSelect.value || params.get("asset_id");
    if (asset) query.set("asset_id", asset);
    status("Loading…");
    const data = await api(`/ui/api/fleet?${query}`);
    if (assetSelect.options.length === 1) {
      for (const a of data.assets) assetSelect.append(el("option", { value: a.id, text: a.name }));
      if (asset) assetSelect.value = asset;
    }
    const tbody = document.querySelector("#fleet tbody");
    tbody.replaceChildren();
    for (const item of data.items) {
      const d = item.diagnosis;
      tbody.append(el("tr", { "data-point": item.point_id },
        el("td", { text: item.asset }),
        el("th", { scope: "row" }, el("a", { href: `/ui/points/${item.point_id}`, text: item.point })),
        el("td", { text: item.bearing }),
        el("td", {}, d ? el("a", { href: `/ui/records/${d.record_id}` }, verdict(d.verdict)) : verdict(null)),
        el("td", { class: "num", text: d ? pct(d.confidence) : "—" }),
        el("td", { text: size(d) }),
        el("td", {}, d ? flags(d.quality_flags) : "—"),
        el("td", { text: d ? when(d.measured_at) : "—" })));
    }
    if (!data.items.length) tbody.append(el("tr", {}, el("td", { colSpan: 8, text: "No point matches." })));
    document.getElementById("page-info").textContent = `Page ${data.page} of ${data.pages} (${data.total} points)`;
    document.getElementById("prev").disabled = data.page <= 1;
    document.getElementById("next").disabled = data.page >= data.pages;
    status("");
    const url = new URL(window.location.href);
    url.search = query.toString();
    window.history.replaceState(null, "", url);
  }

  form.addEventListener("submit", (event) => { event.preventDefault(); page = 1; load().catch((e) => status(e.message, true)); });
  document.getElementById("prev").addEventListener("click", () => { page -= 1; load().catch((e) => status(e.message, true)); });
  document.getElementById("next").addEventListener("click", () => { page += 1; load().catch((e) => status(e.message, true)); });
  load().catch((e) => status(e.message, true));
})();
