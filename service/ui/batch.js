// The batch page (batch.html?id=...): GET /v1/batches/{id} for its jobs and their states,
// and once it has finished GET /v1/batches/{id}/report for the verdict table; each row
// links to its job's page. While the batch runs the page re-reads it every few seconds.
"use strict";

(() => {
  const $ = (s) => document.querySelector(s);
  const id = BO.param("id") || "";
  const REFRESH_MS = 3000;

  function kv(tbody, key, ...value) {
    tbody.appendChild(BO.el("tr", {}, BO.el("td", { text: key }), BO.el("td", {}, ...value)));
  }

  function reasonsCell(reasons) {
    const td = BO.el("td");
    for (const r of reasons || []) {
      td.appendChild(BO.el("div", { class: `v-${r.level}`, text: `${r.level}: ${r.text}` }));
    }
    return td;
  }

  function render(batch, report) {
    $("#batch-id").textContent = batch.id;
    document.title = `bvhoptd: batch ${batch.id}`;
    const tb = $("#summary tbody");
    tb.replaceChildren();
    kv(tb, "state", batch.state);
    kv(tb, "created", BO.el("span", { class: "mono", text: BO.time(batch.created_at) }));
    kv(tb, "jobs", Object.entries(batch.counts || {}).filter(([, v]) => v > 0).map(([k, v]) => `${v} ${k}`).join(", ") || String(batch.jobs.length));
    kv(tb, "", BO.el("a", { href: `./?batch=${encodeURIComponent(batch.id)}`, text: "these jobs in the job list" }),
       " · ", BO.el("a", { href: `/v1/batches/${encodeURIComponent(batch.id)}/report?format=markdown`, text: "report (Markdown)" }));
    const byName = new Map(batch.jobs.map((j) => [j.name, j]));
    const rows = [];
    if (report) {
      const s = report.summary || {};
      $("#batch-verdict").replaceChildren(BO.verdictBadge(s.verdict || "–"));
      kv(tb, "verdicts", `${s.pass ?? 0} pass, ${s.warn ?? 0} warn, ${s.fail ?? 0} fail` + (s.baseline ? " (against a baseline)" : ""));
      if ((report.missing || []).length) {
        kv(tb, "missing from the batch", report.missing.map((m) => m.name).join(", "));
      }
      for (const sc of report.scenes || []) {
        const job = byName.get(sc.name);
        rows.push(BO.el("tr", { class: "scene", "data-name": sc.name, "data-verdict": sc.verdict },
          BO.el("td", { text: sc.name }),
          BO.el("td", {}, job ? BO.jobLink(job.id) : "–"),
          BO.el("td", {}, job ? BO.badge(job.state) : sc.status),
          BO.el("td", {}, BO.verdictBadge(sc.verdict)),
          BO.el("td", { class: "num", text: BO.num(sc.triangles) }),
          BO.el("td", { class: "num", text: BO.num(sc.sah_cost_before) }),
          BO.el("td", { class: "num", text: BO.num(sc.sah_cost_after) }),
          BO.el("td", { class: "num", text: BO.seconds(sc.render_seconds) }),
          BO.el("td", { text: sc.compared ? (sc.pass ? "pass" : "fail") : "no" }),
          BO.el("td", { class: "num", text: sc.compared ? BO.num(sc.mean_error) : "–" }),
          reasonsCell(sc.reasons)));
      }
      $("#pending").classList.add("hidden");
    } else {
      for (const j of batch.jobs) {
        rows.push(BO.el("tr", { class: "scene", "data-name": j.name, "data-verdict": "" },
          BO.el("td", { text: j.name }), BO.el("td", {}, BO.jobLink(j.id)), BO.el("td", {}, BO.badge(j.state)),
          BO.el("td", { class: "muted", text: "pending" }), ...Array.from({ length: 7 }, () => BO.el("td"))));
      }
      const p = $("#pending");
      p.textContent = "The verdicts come when every job of the batch has finished; this page refreshes until then.";
      p.classList.remove("hidden");
    }
    $("#verdicts tbody").replaceChildren(...rows);
  }

  async function load() {
    if (!/^[0-9a-f]{16}$/.test(id)) {
      BO.notice("No batch id: open batch.html?id=BATCH_ID (16 hex digits).");
      document.body.dataset.ready = "error";
      return;
    }
    const batch = await BO.api(`/v1/batches/${id}`);
    let report = null;
    if (batch.state === "finished") {
      report = await BO.api(`/v1/batches/${id}/report`);
    }
    render(batch, report);
    document.body.dataset.ready = "1";
    if (!report) {
      setTimeout(() => load().catch(fail), REFRESH_MS);
    }
  }

  function fail(e) {
    BO.showError(e);
    document.body.dataset.ready = "error";
  }

  load().catch(fail);
})();
