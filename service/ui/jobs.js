// The job list (index.html): every job from GET /v1/jobs (keyset pages), filtered here by
// state and batch (?state=...&batch=... in the address, so links can filter). Running
// jobs are followed live through their event streams (a few at a time: a browser opens
// about six connections to one host); the list itself is re-read every few seconds for
// new jobs and the states of the others.
"use strict";

(() => {
  const MAX_PAGES = 20; // of 1000 jobs
  const MAX_STREAMS = 4;
  const REFRESH_MS = 4000;
  const jobs = new Map(); // id -> summary, in list order
  const streams = new Map(); // id -> EventSource
  const $ = (s) => document.querySelector(s);
  const stateSel = $("#f-state");
  const batchSel = $("#f-batch");

  for (const s of BO.STATES) {
    stateSel.appendChild(BO.el("option", { value: s, text: s }));
  }
  stateSel.value = BO.param("state") || "";

  function setFilterInAddress() {
    const q = new URLSearchParams();
    if (stateSel.value) {
      q.set("state", stateSel.value);
    }
    if (batchSel.value) {
      q.set("batch", batchSel.value);
    }
    const s = q.toString();
    history.replaceState(null, "", s ? `?${s}` : location.pathname);
  }

  async function loadAll() {
    const list = [];
    let cursor = null;
    for (let page = 0; page < MAX_PAGES; page++) {
      const q = new URLSearchParams({ limit: "1000" });
      if (cursor) {
        q.set("cursor", cursor);
      }
      const body = await BO.api(`/v1/jobs?${q}`);
      list.push(...body.jobs);
      cursor = body.next_cursor;
      if (!cursor) {
        return { list, complete: true };
      }
    }
    return { list, complete: false };
  }

  function batchOptions() {
    const want = batchSel.value || BO.param("batch") || "";
    const ids = [...new Set([...jobs.values()].map((j) => j.batch_id).filter(Boolean))];
    if (want && !ids.includes(want)) {
      ids.push(want);
    }
    const have = [...batchSel.options].map((o) => o.value);
    for (const id of ids) {
      if (!have.includes(id)) {
        batchSel.appendChild(BO.el("option", { value: id, text: id }));
      }
    }
    batchSel.value = want;
  }

  function progressCell(j) {
    const bar = BO.el("div");
    const p = typeof j.progress === "number" ? j.progress : (j.state === "succeeded" ? 1 : 0);
    bar.style.width = `${Math.round(100 * p)}%`;
    return BO.el("td", { title: `${Math.round(100 * p)}%` }, BO.el("div", { class: "progress" }, bar));
  }

  function row(j) {
    return BO.el("tr", { class: "job", "data-id": j.id, "data-state": j.state, "data-batch": j.batch_id || "" },
      BO.el("td", {}, BO.jobLink(j.id)),
      BO.el("td", { class: "state" }, BO.badge(j.state), j.reason ? BO.el("span", { class: "muted", text: ` ${j.reason}` }) : null),
      BO.el("td", { class: "phase", text: j.phase || "–" }),
      progressCell(j),
      BO.el("td", {}, BO.batchLink(j.batch_id)),
      BO.el("td", { class: "num", text: j.priority ?? "–" }),
      BO.el("td", { class: "mono", text: BO.time(j.created_at) }),
      BO.el("td", { class: "mono", text: BO.time(j.updated_at) }),
      BO.el("td", { class: "mono", text: j.ran_on || "–" }));
  }

  function render() {
    const tbody = $("#jobs tbody");
    const rows = [];
    for (const j of jobs.values()) {
      if (stateSel.value && j.state !== stateSel.value) {
        continue;
      }
      if (batchSel.value && j.batch_id !== batchSel.value) {
        continue;
      }
      rows.push(row(j));
    }
    tbody.replaceChildren(...rows);
    $("#empty").classList.toggle("hidden", rows.length > 0);
    $("#count").textContent = `${rows.length} of ${jobs.size} jobs`;
  }

  function follow() {
    for (const [id, es] of streams) {
      const j = jobs.get(id);
      if (!j || BO.TERMINAL.includes(j.state)) {
        es.close();
        streams.delete(id);
      }
    }
    for (const j of jobs.values()) {
      if (streams.size >= MAX_STREAMS) {
        break;
      }
      if (j.state !== "running" && j.state !== "cancel_requested") {
        continue;
      }
      if (streams.has(j.id)) {
        continue;
      }
      const update = (patch) => {
        const cur = jobs.get(j.id);
        if (cur) {
          Object.assign(cur, patch);
          render();
        }
      };
      streams.set(j.id, BO.followEvents(j.id, {
        phase: (ev) => update({ phase: ev.phase, progress: ev.progress }),
        state: (ev) => update({ state: ev.state, reason: ev.reason, updated_at: Date.now() }),
        end: () => streams.delete(j.id),
      }));
    }
    const live = $("#live");
    live.classList.toggle("on", streams.size > 0);
    live.textContent = streams.size > 0 ? `following ${streams.size} running job(s)` : "polling";
  }

  async function refresh() {
    try {
      const { list, complete } = await loadAll();
      jobs.clear();
      for (const j of list) {
        jobs.set(j.id, j);
      }
      batchOptions();
      render();
      follow();
      if (!complete) {
        $("#count").textContent += ` (the first ${MAX_PAGES * 1000} only)`;
      }
      document.body.dataset.ready = "1";
      return true;
    } catch (e) {
      BO.showError(e);
      document.body.dataset.ready = "error";
      return false;
    }
  }

  stateSel.addEventListener("change", () => { setFilterInAddress(); render(); });
  batchSel.addEventListener("change", () => { setFilterInAddress(); render(); });

  refresh().then((ok) => {
    if (ok) {
      setInterval(refresh, REFRESH_MS);
    }
  });
})();
