// Shared helpers of the bvhoptd dashboard: API calls, DOM building, formatting.
// Plain scripts, no build step; every page loads this first. Requests go to the same
// origin, so the browser sends the dashboard's cookie (bvhopt_ui) on fetch, <img> and
// EventSource alike; see /v1/openapi.yaml, path /ui/.
"use strict";

const BO = (() => {
  const TERMINAL = ["succeeded", "failed", "canceled"];
  const STATES = ["queued", "running", "cancel_requested", ...TERMINAL];

  class ApiError extends Error {
    constructor(status, problem, path) {
      super((problem && (problem.detail || problem.title)) || `HTTP ${status}`);
      this.status = status;
      this.problem = problem;
      this.path = path;
    }
  }

  async function api(path) {
    const r = await fetch(path, { credentials: "same-origin", headers: { Accept: "application/json" } });
    let body = null;
    try {
      body = await r.json();
    } catch (e) {
      body = null;
    }
    if (!r.ok) {
      throw new ApiError(r.status, body, path);
    }
    return body;
  }

  // el("td", {class: "num", text: "3"}, child...)
  function el(tag, attrs, ...children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v === undefined || v === null || v === false) {
        continue;
      }
      if (k === "text") {
        e.textContent = String(v);
      } else if (k === "class") {
        e.className = v;
      } else if (k.startsWith("data-") || k === "href" || k === "src" || k === "alt" ||
                 k === "id" || k === "title" || k === "type" || k === "min" || k === "max" ||
                 k === "value" || k === "width" || k === "height" || k === "for") {
        e.setAttribute(k, String(v));
      } else {
        e[k] = v;
      }
    }
    for (const c of children.flat()) {
      if (c === null || c === undefined) {
        continue;
      }
      e.appendChild(typeof c === "string" || typeof c === "number" ? document.createTextNode(String(c)) : c);
    }
    return e;
  }

  function param(name) {
    return new URLSearchParams(location.search).get(name);
  }

  function badge(state) {
    return el("span", { class: `badge st-${state}`, text: state, "data-state": state });
  }

  function verdictBadge(v) {
    return el("span", { class: `badge v-${v}`, text: v, "data-verdict": v });
  }

  function num(v, digits = 4) {
    if (v === null || v === undefined || Number.isNaN(v)) {
      return "–";
    }
    if (typeof v !== "number") {
      return String(v);
    }
    if (Number.isInteger(v) && Math.abs(v) < 1e15) {
      return v.toLocaleString("en-US");
    }
    return Math.abs(v) >= 1e5 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(digits - 1) : v.toPrecision(digits);
  }

  function seconds(s) {
    if (s === null || s === undefined) {
      return "–";
    }
    if (s < 1e-3) {
      return `${Number((s * 1e6).toPrecision(3))} µs`;
    }
    if (s < 1) {
      return `${Number((s * 1e3).toPrecision(3))} ms`;
    }
    return s < 120 ? `${s.toFixed(2)} s` : `${(s / 60).toFixed(1)} min`;
  }

  function time(ms) {
    if (!ms) {
      return "–";
    }
    const d = new Date(ms);
    return d.toISOString().replace("T", " ").replace(/\.\d+Z$/, "Z");
  }

  function jobLink(id, text) {
    return el("a", { href: `job.html?id=${encodeURIComponent(id)}`, class: "mono", text: text || id });
  }

  function batchLink(id) {
    return id ? el("a", { href: `batch.html?id=${encodeURIComponent(id)}`, class: "mono", text: id }) : el("span", { class: "muted", text: "–" });
  }

  // A notice at the top of main (kind: "" or "error"). A 401 says how to sign in.
  function notice(text, kind = "error") {
    const main = document.querySelector("main");
    const n = el("div", { class: `notice ${kind}`, text });
    main.insertBefore(n, main.firstChild);
    return n;
  }

  function showError(e) {
    if (e instanceof ApiError && e.status === 401) {
      notice("This daemon needs a token: open /ui/?token=YOUR_TOKEN once (the token is " +
             "traded for a session cookie and removed from the address).");
    } else {
      notice(`${e.path ? e.path + ": " : ""}${e.message}`);
    }
  }

  // Marks an <img> data-loaded="1" once decoded, data-error="1" when it fails, so that a
  // test (and the page's CSS) can tell.
  function watchImage(img) {
    img.addEventListener("load", () => {
      img.dataset.loaded = "1";
      img.removeAttribute("data-error");
    });
    img.addEventListener("error", () => {
      img.dataset.error = "1";
    });
    return img;
  }

  // Follows a job's events (SSE). handlers: {phase, sample, state}. Closes itself after a
  // terminal state (EventSource would otherwise reconnect to an ended stream for ever).
  function followEvents(jobId, handlers) {
    const es = new EventSource(`/v1/jobs/${encodeURIComponent(jobId)}/events`);
    for (const type of ["phase", "sample", "state"]) {
      es.addEventListener(type, (m) => {
        let ev;
        try {
          ev = JSON.parse(m.data);
        } catch (e) {
          return;
        }
        if (handlers[type]) {
          handlers[type](ev);
        }
        if (type === "state" && TERMINAL.includes(ev.state)) {
          es.close();
          if (handlers.end) {
            handlers.end(ev);
          }
        }
      });
    }
    es.addEventListener("error", () => {
      if (es.readyState === EventSource.CLOSED && handlers.end) {
        handlers.end(null);
      }
    });
    return es;
  }

  function dygraphsReady() {
    if (typeof Dygraph === "undefined") {
      notice("The charting library is missing (/ui/lib/dygraph.min.js did not load): install " +
             "Debian's libjs-dygraphs on the daemon's machine. Plots are not shown.", "");
      return false;
    }
    return true;
  }

  return { TERMINAL, STATES, ApiError, api, el, param, badge, verdictBadge, num, seconds, time,
           jobLink, batchLink, notice, showError, watchImage, followEvents, dygraphsReady };
})();
