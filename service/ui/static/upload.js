// Upload: drop a file, pick the point or search the bearing catalogue, see the verdict.
"use strict";
(async function () {
  const { api, el, header, status, verdict, pct, size, flags } = BCM;
  const session = await header("upload");
  const form = document.getElementById("upload");
  const fileInput = document.getElementById("file");
  const submit = document.getElementById("submit");
  if (!session.can_write) {
    submit.disabled = true;
    status("A read-only key cannot upload records: sign in with a write key.", true);
  }
  const points = await api("/ui/api/points");
  const pointSelect = document.getElementById("point");
  for (const p of points.items) pointSelect.append(el("option", { value: p.id, text: `${p.label} (${p.bearing})` }));
  const bearing = document.getElementById("bearing");
  pointSelect.addEventListener("change", () => { bearing.disabled = !!pointSelect.value; });

  const list = document.getElementById("bearing-list");
  let pending = 0;
  bearing.addEventListener("input", async () => {
    const ticket = ++pending;
    const found = await api(`/ui/api/bearings?q=${encodeURIComponent(bearing.value)}&limit=20`);
    if (ticket !== pending) return;
    list.replaceChildren(...found.items.map((b) => el("option", { value: b.name })));
  });

  const zone = document.getElementById("dropzone");
  zone.addEventListener("dragover", (e) => { e.preventDefault(); zone.classList.add("over"); });
  zone.addEventListener("dragleave", () => zone.classList.remove("over"));
  zone.addEventListener("drop", (e) => {
    e.preventDefault();
    zone.classList.remove("over");
    if (e.dataTransfer.files.length) fileInput.files = e.dataTransfer.files;
  });

  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    const body = new FormData();
    if (!fileInput.files.length) { status("Choose a file first.", true); return; }
    body.append("file", fileInput.files[0]);
    for (const name of ["point_id", "bearing", "rpm", "fs_hz"]) {
      const input = form.elements[name];
      if (!input.disabled && input.value.trim()) body.append(name, input.value.trim());
    }
    submit.disabled = true;
    status("Uploading and diagnosing…");
    try {
      const record = await api("/ui/api/records", { method: "POST", body });
      const detail = await api(`/ui/api/records/${record.id}`);
      const d = record.diagnosis;
      const dl = document.getElementById("result-summary");
      dl.replaceChildren(
        el("dt", { text: "Verdict" }), el("dd", { id: "result-verdict" }, verdict(d ? d.verdict : null)),
        el("dt", { text: "Confidence" }), el("dd", { text: d ? pct(d.confidence) : record.diagnosis_status }),
        el("dt", { text: "Size" }), el("dd", { text: size(d) }),
        el("dt", { text: "Quality" }), el("dd", {}, flags(detail.quality_flags)));
      document.getElementById("result-link").href = `/ui/records/${record.id}`;
      document.getElementById("result").hidden = false;
      status("Stored and diagnosed.");
    } catch (e) {
      status(e.message, true);
    } finally {
      submit.disabled = !session.can_write;
    }
  });
})();
