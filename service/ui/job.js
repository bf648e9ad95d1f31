// The job page (job.html?id=...): summary, phases and their times (the report's phases),
// convergence plots over seconds and over batches (convergence.json; live samples from the
// event stream while the job runs), the image, the POV-Ray reference, the difference heat
// map, a slider between image and reference, and the comparison verdict with its worst
// pixels (the report's comparison.explained).
"use strict";

(() => {
  const $ = (s) => document.querySelector(s);
  const id = BO.param("id") || "";
  const COLORS = ["#2a62c9", "#9aa7b8", "#e07b00", "#b3261e"];
  const PNGS = ["preview.png", "reference.png", "diff.png", "class_artefact.png", "class_tie.png", "class_unexplained.png"];
  const CAPTIONS = {
    "preview.png": "our render (preview.png)",
    "reference.png": "POV-Ray reference (reference.png)",
    "diff.png": "difference heat map (diff.png)",
    "class_artefact.png": "POV-Ray precision artefacts",
    "class_tie.png": "ties (coplanar faces)",
    "class_unexplained.png": "unexplained pixels",
  };
  const plots = {};

  function artifactUrl(name) {
    return `/v1/jobs/${encodeURIComponent(id)}/artifacts/${encodeURIComponent(name)}`;
  }

  function kv(tbody, key, ...value) {
    tbody.appendChild(BO.el("tr", {}, BO.el("td", { text: key }), BO.el("td", {}, ...value)));
  }

  function renderSummary(job, report) {
    $("#job-id").textContent = job.id;
    $("#job-state").replaceChildren(BO.badge(job.state));
    document.title = `bvhoptd: job ${job.id}`;
    const tb = $("#summary tbody");
    tb.replaceChildren();
    const spec = job.spec || {};
    kv(tb, "scene", BO.el("span", { class: "mono", text: spec.scene || "–" }),
       report && report.scene ? ` (${BO.num(report.scene.triangles)} triangles)` : "");
    kv(tb, "state", `${job.state}${job.reason ? ` (${job.reason})` : ""}`, job.phase ? `, phase ${job.phase}` : "");
    kv(tb, "batch", BO.batchLink(job.batch_id));
    if (spec.render) {
      kv(tb, "render", `${spec.render.width} x ${spec.render.height}, ${spec.render.intersect}`);
    }
    if (spec.bvh) {
      kv(tb, "bvh", `${spec.bvh.builder}, optimize ${spec.bvh.optimize}, objective ${spec.bvh.objective}, collapse ${spec.bvh.collapse}`);
    }
    kv(tb, "created / updated", BO.el("span", { class: "mono", text: `${BO.time(job.created_at)} / ${BO.time(job.updated_at)}` }));
    kv(tb, "ran on", BO.el("span", { class: "mono", text: job.ran_on || "–" }));
    if (report) {
      const b = report.bvh;
      if (b && b.before && b.after) {
        kv(tb, "SAH cost", `${BO.num(b.before.sah_cost)} → ${BO.num(b.after.sah_cost)} (${Math.abs(b.reduction_pct) < 0.005 ? "0" : b.reduction_pct.toFixed(2)} % lower)`);
      }
      const rays = report.rays;
      if (rays && rays.trees) {
        const t = rays.trees;
        const part = (name) => t[name] && t[name].ray_cost ? `${name} ${BO.num(t[name].ray_cost.total)}` : null;
        kv(tb, "sampled ray cost", [part("initial"), part("optimized")].filter(Boolean).join(", "),
           ` (traced: ${rays.tree_used})`);
      }
      if (report.render) {
        kv(tb, "render", `${BO.seconds(report.render.render_seconds)}, ${BO.num(report.render.mrays_per_second, 3)} Mrays/s`);
      }
      kv(tb, "total", BO.seconds(report.total_seconds));
      kv(tb, "verdict", BO.verdictBadge(report.verdict));
    }
    kv(tb, "files", ...(job.artifacts || []).flatMap((a, i) => [i ? ", " : "", BO.el("a", { href: a.url, text: a.name })]));
    if (job.error) {
      const n = BO.notice(`The job failed: ${job.error.status || ""} ${job.error.message || ""}`);
      for (const e of job.error.errors || []) {
        n.appendChild(BO.el("div", { class: "mono", text: `${e.file}:${e.line}:${e.column}: ${e.message}` }));
      }
    }
  }

  function renderPhases(phases) {
    const tbody = $("#phases tbody");
    const bar = $("#phasebar");
    tbody.replaceChildren();
    bar.replaceChildren();
    const total = phases.reduce((s, p) => s + (p.seconds || 0), 0);
    phases.forEach((p, i) => {
      const sw = BO.el("span", { class: `swatch ph${i % 9}` });
      tbody.appendChild(BO.el("tr", { class: "phase", "data-phase": p.name, "data-status": p.status },
        BO.el("td", {}, sw, p.name),
        BO.el("td", { text: p.status }),
        BO.el("td", { class: "num", text: p.seconds !== undefined ? p.seconds.toFixed(4) : "–" }),
        BO.el("td", { class: "muted", text: p.reason || "" })));
      if (p.seconds && total > 0) {
        const seg = BO.el("div", { class: `ph${i % 9}`, title: `${p.name}: ${BO.seconds(p.seconds)}` });
        seg.style.width = `${(100 * p.seconds) / total}%`;
        bar.appendChild(seg);
      }
    });
  }

  // Dygraphs sets its legend with innerHTML; inline style attributes would be refused by
  // the page's Content-Security-Policy, so the legend uses classes (ui.css) instead.
  const SERIES = [
    { label: "SAH cost (best)", cls: "s0", color: COLORS[0], opts: {} },
    { label: "SAH cost (current)", cls: "s1", color: COLORS[1], opts: { strokeWidth: 1 } },
    { label: "collapsed cost", cls: "s2", color: COLORS[2], opts: { strokeWidth: 1.5 } },
    { label: "sampled ray cost", cls: "s3", color: COLORS[3],
      opts: { axis: "y2", connectSeparatedPoints: true, drawPoints: true, pointSize: 2.5, strokeWidth: 1 } },
  ];

  function legendFormatter(data) {
    const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);
    const parts = data.series.filter((s) => s.isVisible).map((s) => {
      const def = SERIES.find((d) => d.label === s.label);
      const y = data.x === undefined || s.yHTML === undefined ? "" : `: <b>${esc(s.yHTML)}</b>`;
      return `<span class="${def ? def.cls : ""}">&#9632; ${esc(s.label)}${y}</span>`;
    });
    const x = data.x === undefined ? "" : `<b>${esc(data.xHTML)}</b> `;
    return x + parts.join(" &nbsp; ");
  }

  // points: [seconds, batch, cost, best_cost, collapsed_cost, ray_primary, ray_shadow];
  // rows: [x, best, current, collapsed?, ray?] with the columns of `shown` (SERIES
  // indices). At most about MAX_DRAWN rows are drawn (a live stream brings up to 16384
  // samples): every k-th one, the last, and every checkpoint with a ray cost.
  const MAX_DRAWN = 2500;
  function rowsOf(points, rayRatio, xcol, shown) {
    const rows = [];
    const k = Math.max(1, Math.ceil(points.length / MAX_DRAWN));
    for (let i = 0; i < points.length; i++) {
      const p = points[i];
      const hasRay = p[5] !== null && p[5] !== undefined;
      if (i % k !== 0 && i !== points.length - 1 && !hasRay) {
        continue;
      }
      const x = p[xcol];
      if (!(x > 0) || p[1] < 1) {
        continue; // log axis: from the first batch on
      }
      const ray = hasRay ? p[5] + (rayRatio !== null ? rayRatio * (p[6] || 0) : 0) : null;
      const all = [p[3], p[2], p[4] ?? null, ray];
      rows.push([x, ...shown.map((j) => all[j])]);
    }
    return rows;
  }

  function drawPlots(points, report, live = false) {
    if (!BO.dygraphsReady()) {
      return;
    }
    const sample = report && report.rays && report.rays.sample;
    const ratio = sample && sample.primary_rays > 0 ? sample.shadow_rays / sample.primary_rays : null;
    const hasRay = points.some((p) => p[5] !== null && p[5] !== undefined);
    const hasCollapsed = points.some((p) => p[4] !== null && p[4] !== undefined);
    const shown = [0, 1, ...(hasCollapsed ? [2] : []), ...(hasRay ? [3] : [])];
    const first = points.find((p) => p[1] === 0);
    if (live) {
      $("#conv-note").textContent = `Following the job live: ${points.length} samples so far.`;
    } else {
      $("#conv-note").textContent = `${points.length} samples` +
        (first ? `; before the first batch: SAH cost ${BO.num(first[3])}` : "") +
        (hasRay ? (ratio !== null ? "; sampled ray cost per sampled pixel (primary + shadow), right axis"
                                  : "; sampled primary ray cost, right axis") : "") +
        ". Time axes are logarithmic, from the first batch.";
    }
    for (const [key, xcol, xlabel] of [["seconds", 0, "seconds"], ["batches", 1, "batch"]]) {
      const rows = rowsOf(points, ratio, xcol, shown);
      const div = $(`#plot-${key}`);
      div.dataset.points = String(rows.length);
      if (rows.length < 2) {
        if (plots[key]) {
          plots[key].destroy();
          delete plots[key];
        }
        div.replaceChildren(BO.el("p", { class: "muted", text: "Too few samples after the first batch to plot." }));
        continue;
      }
      const dateWindow = [rows[0][0], rows[rows.length - 1][0]];
      if (plots[key] && plots[key].numColumns() === shown.length + 1) {
        plots[key].updateOptions({ file: rows, dateWindow });
        continue;
      }
      if (plots[key]) {
        plots[key].destroy();
      }
      const series = {};
      for (const j of shown) {
        series[SERIES[j].label] = SERIES[j].opts;
      }
      div.replaceChildren();
      plots[key] = new Dygraph(div, rows, {
        labels: [xlabel, ...shown.map((j) => SERIES[j].label)],
        colors: shown.map((j) => SERIES[j].color),
        xlabel,
        ylabel: "SAH cost",
        y2label: hasRay ? "ray cost" : undefined,
        axes: {
          x: xcol === 0
            ? { logscale: true, axisLabelFormatter: (v) => BO.seconds(v), valueFormatter: (v) => BO.seconds(v) }
            : { logscale: true, valueFormatter: (v) => `batch ${v}` },
          y2: { drawGrid: false, independentTicks: true },
        },
        series,
        strokeWidth: 2,
        labelsDiv: $(`#legend-${key}`),
        legend: "always",
        legendFormatter,
        dateWindow,
      });
    }
  }

  function scaledImage(name, w) {
    const img = BO.watchImage(BO.el("img", { src: artifactUrl(name), alt: name, "data-artifact": name }));
    if (w) {
      const k = Math.max(1, Math.min(8, Math.floor(320 / w)));
      img.style.width = `${w * k}px`;
    }
    return img;
  }

  function renderImages(arts, job) {
    const w = job.spec && job.spec.render ? job.spec.render.width : 0;
    const box = $("#images");
    box.replaceChildren();
    for (const name of PNGS) {
      if (!arts.has(name)) {
        continue;
      }
      const fig = BO.el("figure", {}, scaledImage(name, w), BO.el("figcaption", { text: CAPTIONS[name] }));
      if (name === "diff.png") {
        fig.appendChild(BO.el("div", { class: "heatscale" },
          BO.el("span", { text: "≤ 0.001" }), BO.el("span", { class: "ramp" }), BO.el("span", { text: "1 (log scale)" })));
      }
      box.appendChild(fig);
    }
    if (!arts.has("preview.png")) {
      box.appendChild(BO.el("p", { class: "muted", text: "No image (the job did not render)." }));
    }
    if (arts.has("preview.png") && arts.has("reference.png")) {
      const ref = scaledImage("reference.png", w);
      const ours = scaledImage("preview.png", w);
      ours.classList.add("top");
      ours.id = "slider-ours";
      ref.id = "slider-ref";
      const divider = BO.el("div", { class: "divider" });
      $("#compare").replaceChildren(ref, ours, divider);
      const slider = $("#slider");
      const apply = () => {
        const v = Number(slider.value);
        ours.style.clipPath = `inset(0 0 0 ${v}%)`;
        divider.style.left = `${v}%`;
      };
      slider.addEventListener("input", apply);
      apply();
      $("#slider-card").classList.remove("hidden");
    }
  }

  function rgb(v) {
    return v ? v.map((c) => (c === null ? "–" : c.toFixed(4))).join(" ") : "–";
  }

  function renderComparison(c) {
    const sec = $("#comparison");
    if (!c) {
      return;
    }
    sec.replaceChildren();
    const ex = c.explained;
    sec.appendChild(BO.el("p", {}, "Verdict ", BO.verdictBadge(c.verdict), " (raw metric: ", BO.verdictBadge(c.raw_verdict),
      ex ? "; the verdict counts only the unexplained pixels)" : ")"));
    const t = BO.el("table", { class: "kv", id: "cmp-metrics" }, BO.el("tbody"));
    const tb = t.tBodies[0];
    kv(tb, "failing pixels (> 0.004)", `${BO.num(c.nfail)} (allowed ${BO.num(c.allowed_fail)})`);
    kv(tb, "warning pixels (> 0.001)", `${BO.num(c.nwarn)} (allowed ${BO.num(c.allowed_warn)})`);
    kv(tb, "mean / RMS error", `${BO.num(c.mean_error)} / ${BO.num(c.rms_error)}`);
    kv(tb, "PSNR", c.psnr === null ? "∞ (identical)" : `${BO.num(c.psnr)} dB`);
    kv(tb, "largest error", `${BO.num(c.max_error)} at (${c.max_x}, ${c.max_y}) channel ${c.max_c}`);
    if (ex) {
      kv(tb, "flagged pixels", `${BO.num(ex.flagged)}: ${BO.num(ex.artefacts.count)} POV-Ray artefacts, ` +
         `${BO.num(ex.ties.count)} ties, ${BO.num(ex.unexplained.count)} unexplained`);
    }
    sec.appendChild(t);
    const worst = (ex && ex.worst_pixels) || [];
    sec.appendChild(BO.el("h2", { text: `Worst pixels (${worst.length})` }));
    if (worst.length === 0) {
      sec.appendChild(BO.el("p", { class: "muted", text: "No pixel is off by more than 0.001." }));
      return;
    }
    const table = BO.el("table", { class: "grid", id: "worst" },
      BO.el("thead", {}, BO.el("tr", {}, ...["x", "y", "error", "class", "ours", "reference", "POV-Ray mode", "hit", "triangle"].map((h) => BO.el("th", { text: h })))),
      BO.el("tbody"));
    for (const w of worst) {
      const ray = w.ray || {};
      table.tBodies[0].appendChild(BO.el("tr", { class: "worst", "data-class": w.class },
        BO.el("td", { class: "num", text: w.x }), BO.el("td", { class: "num", text: w.y }),
        BO.el("td", { class: "num", text: BO.num(w.error) }), BO.el("td", { text: w.class }),
        BO.el("td", { class: "mono", text: rgb(w.ours) }), BO.el("td", { class: "mono", text: rgb(w.reference) }),
        BO.el("td", { class: "mono", text: rgb(w.povray_mode) }),
        BO.el("td", { text: ray.hit === undefined ? "–" : String(ray.hit) }),
        BO.el("td", { class: "num", text: ray.triangle ?? "–" })));
    }
    sec.appendChild(table);
  }

  // A running job: phases and samples from its event stream, then the whole page again.
  function followLive(job) {
    const phases = new Map();
    const points = [];
    let pending = false;
    $("#conv-note").textContent = "Following the job live.";
    BO.followEvents(id, {
      phase: (ev) => {
        // A phase ends where the next begins (t: seconds since the job was claimed).
        const list = [...phases.values()];
        const prev = list[list.length - 1];
        if (prev && prev.status === "running" && prev.name !== ev.phase) {
          prev.status = "run";
          prev.seconds = Math.max(0, ev.t - prev.t);
        }
        phases.set(ev.phase, { name: ev.phase, status: "running", t: ev.t,
                               reason: `job ${Math.round(100 * (ev.progress || 0))} % done` });
        renderPhases([...phases.values()]);
      },
      sample: (ev) => {
        points.push([ev.seconds, ev.batch, ev.cost, ev.best_cost, null, null, null]);
        if (!pending) {
          pending = true;
          setTimeout(() => { pending = false; drawPlots(points, null, true); }, 1000);
        }
      },
      end: () => setTimeout(() => location.reload(), 300),
    });
    renderSummary(job, null);
  }

  async function load() {
    if (!/^[0-9a-f]{16}$/.test(id)) {
      BO.notice("No job id: open job.html?id=JOB_ID (16 hex digits).");
      document.body.dataset.ready = "error";
      return;
    }
    const job = await BO.api(`/v1/jobs/${id}`);
    const arts = new Set((job.artifacts || []).map((a) => a.name));
    if (!BO.TERMINAL.includes(job.state)) {
      followLive(job);
      document.body.dataset.ready = "1";
      return;
    }
    let report = null;
    if (arts.has("report.json")) {
      report = await BO.api(`/v1/jobs/${id}/report`);
    }
    renderSummary(job, report);
    if (report) {
      renderPhases(report.phases || []);
      renderComparison(report.comparison);
    }
    if (arts.has("convergence.json")) {
      const conv = await BO.api(artifactUrl("convergence.json"));
      drawPlots(conv.points || [], report);
    } else {
      $("#conv-note").textContent = "No convergence series (the job did not optimize, or ended early).";
    }
    renderImages(arts, job);
    document.body.dataset.ready = "1";
  }

  load().catch((e) => {
    BO.showError(e);
    document.body.dataset.ready = "error";
  });
})();
