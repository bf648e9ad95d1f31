openapi: 3.1.0
info:
  title: bvhoptd
  version: 0.1.0
  summary: The bvhopt job daemon (BVH optimization and rendering jobs over HTTP).
  description: |
    bvhoptd queues jobs in a durable SQLite store (DATA/jobs.db) and runs them in its own
    worker threads. A job is one scene: parse, build, optimize under limits, render,
    encode (image.exr, preview.png), optionally compare with a POV-Ray reference, report.

    Conventions:
    - Every error is `application/problem+json` (RFC 9457) with `type`, `title`,
      `status`, `detail`, `instance`; scene parse errors add
      `errors: [{file, line, column, message}]`. `type` is `urn:bvhopt:problem:<slug>`.
    - Every response carries `X-Request-Id` (also in the daemon's JSON-lines log).
    - Auth: when the daemon was started with `--tokens FILE`, every route except
      `/healthz` and `/readyz` needs `Authorization: Bearer <token>`; otherwise 401 with
      `WWW-Authenticate: Bearer`. Without `--tokens` nothing is checked (the daemon then
      only listens on loopback addresses). A browser (the dashboard, `/ui/`) uses the
      cookie `bvhopt_ui` instead, which `/ui/...?token=<token>` sets (see `/ui/`); it
      authorizes GET and HEAD only, on every route.
    - Job ids are 16 lowercase hex characters. A malformed job id in a path is answered
      404 (`not-found`) without touching the store, exactly like an unknown id.
    - Unknown paths are 404; a known path with another method is 405 with `Allow`.
    - While draining (after SIGTERM/SIGINT) POSTs are 503 with `Retry-After`, `/readyz`
      is 503; reads are still served until the server stops. Running jobs are
      interrupted at their next cancel check and requeued (attempt unchanged); a job in a
      phase without cancel checks (rendering) is requeued after `--drain-timeout`
      seconds (default 10) and the daemon exits anyway. Waiting long-polls and SSE
      streams are answered at once. The exit status is 0.
    - `--workers 0` runs a queue-only daemon: jobs are accepted and stay queued.
    - A connection has `--header-timeout` seconds (default 10) to send its request
      headers, however steadily it trickles them, or it is closed without an answer.
      Conflicting `Content-Length` headers, or `Content-Length` with `Transfer-Encoding`,
      are 400 and close the connection; an upload the client abandons is logged as 499.
    - Timestamps (`created_at`, `updated_at`) are milliseconds since the Unix epoch.

    Job states (the only ones): `queued` (waiting for a worker), `running` (claimed),
    `cancel_requested` (running, the user asked to cancel; the worker stops at the next
    check), `succeeded` (terminal, has a report), `failed` (terminal; `reason` says why:
    `parse_error`, `limit`, `timeout`, `reference_failed`, `crash`, `internal`, ...),
    `canceled` (terminal). A job interrupted by a crash is requeued at start-up with
    `attempt` + 1 (failed with reason `crash` when attempts run out); a job interrupted
    by a graceful stop is requeued without counting an attempt.
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []
  - {}
paths:
  /healthz:
    get:
      summary: Liveness. Always 200 while the process serves HTTP. No auth.
      security: []
      responses:
        "200":
          description: Alive.
          content:
            application/json:
              schema:
                type: object
                properties:
                  status: {type: string, const: ok}
  /readyz:
    get:
      summary: Readiness. 200 when the store opens and workers run; 503 while draining. No auth.
      security: []
      responses:
        "200":
          description: Ready.
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Ready"
        "503":
          description: Draining or the store cannot be opened.
          headers:
            Retry-After: {$ref: "#/components/headers/RetryAfter"}
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
  /metrics:
    get:
      summary: Prometheus text exposition format 0.0.4.
      description: |
        Metrics (no job ids in labels):
        `bvhoptd_jobs{state="queued|running|cancel_requested|succeeded|failed|canceled"}` (gauge),
        `bvhoptd_http_requests_total{code="200"}` (counter),
        `bvhoptd_http_request_duration_seconds` (histogram: `_bucket{le=...}`, `_sum`, `_count`),
        `bvhoptd_workers` (gauge), `bvhoptd_workers_busy` (gauge),
        `bvhoptd_jobs_finished_total{state="succeeded|failed|canceled"}` (counter, this process),
        `bvhoptd_draining` (gauge, 0 or 1).
      responses:
        "200":
          description: The metrics.
          content:
            text/plain; version=0.0.4; charset=utf-8:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/openapi.yaml:
    get:
      summary: This document.
      responses:
        "200":
          description: The API description.
          content:
            application/yaml:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /ui/:
    get:
      summary: The read-only dashboard (HTML); also /ui (308 to /ui/).
      description: |
        Static pages compiled into the daemon (service/ui/), plain scripts without a build
        step: `/ui/` (`index.html`) the job list, live (states from GET /v1/jobs every few
        seconds, running jobs followed through their event streams), filtered by state and
        batch (`?state=...&batch=...`); `/ui/job.html?id=ID` a job's phases and times, its
        convergence plots (SAH cost, collapsed cost, sampled ray cost; over seconds and over
        batches, logarithmic from the first batch), image, reference, difference heat map,
        an image/reference slider and the comparison verdict with its worst pixels;
        `/ui/batch.html?id=ID` a batch's verdict table. Other files: `ui.js`, `jobs.js`,
        `job.js`, `batch.js`, `ui.css`, and `lib/dygraph.min.js`, `lib/dygraph.min.css`
        (the charting library, read at request time from
        `/usr/share/javascript/dygraphs/`, Debian's libjs-dygraphs: 404 naming the package
        when it is not installed, and the job page then says so). Any other path under
        `/ui/` is 404; only GET and HEAD (405 otherwise).

        Every file is sent with its `Content-Type` (`text/html`, `text/javascript`,
        `text/css`, charset utf-8), `Cache-Control: no-cache` (the library: `private,
        max-age=3600`), `X-Content-Type-Options: nosniff`, `X-Frame-Options: DENY`,
        `Referrer-Policy: no-referrer` and `Content-Security-Policy: default-src 'none';
        script-src 'self'; style-src 'self' 'unsafe-hashes' 'sha256-MJyOH6...'; img-src
        'self'; connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors
        'none'` (no inline script; no inline style but the one style attribute dygraphs
        sets, allowed by its hash).

        Auth: as the API. A browser cannot send a bearer token with a page load, an image
        or an EventSource, so any `/ui/` page with `?token=<token>` (a valid token) answers
        303 to the same page without the token and sets the session cookie
        `bvhopt_ui=<the token in hex>; Path=/; HttpOnly; SameSite=Strict`. The cookie
        authorizes GET and HEAD on every route (the dashboard only reads); a POST or
        DELETE with the cookie alone is 401. A wrong token is 401. Without `--tokens`,
        `?token=` is dropped by the same 303 and no cookie is set. The token is in the
        address once: give it on loopback, or behind a TLS proxy.
      parameters:
        - name: token
          in: query
          description: A bearer token, traded for the `bvhopt_ui` cookie (303).
          schema: {type: string}
      responses:
        "200":
          description: The page.
          content:
            text/html: {schema: {type: string}}
        "303":
          description: The token traded for the cookie.
          headers:
            Location: {schema: {type: string}}
            Set-Cookie: {schema: {type: string}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "405": {$ref: "#/components/responses/Problem"}
  /v1/scenes:
    post:
      summary: Upload a scene (content-addressed by the SHA-256 of the bytes sent).
      description: |
        The body is streamed to a temporary file, never held in memory. A raw `.pov`
        (`text/x-povray`) is stored as `scene.pov`; a tar (`application/x-tar`, or
        `application/gzip` / `application/x-gzip` for .tar.gz; gzip is detected from the
        bytes) is extracted safely (no absolute paths, no `..`, no links, capped entry count
        and unpacked size). The main file of a tar is its only top-level `.pov`, else
        `scene.pov` or `main.pov`. Uploading is not parsing: scene syntax errors show up in
        the job (reason `parse_error`).
      parameters:
        - $ref: "#/components/parameters/ContentLength"
      requestBody:
        required: true
        content:
          text/x-povray:
            schema: {type: string}
          application/x-tar:
            schema: {type: string, format: binary}
          application/gzip:
            schema: {type: string, format: binary}
      responses:
        "201":
          description: Stored.
          headers:
            Location:
              description: /v1/scenes/{scene_id}
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Scene"}
        "200":
          description: Already stored (same bytes uploaded before); nothing written.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Scene"}
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "413":
          description: |
            Body larger than `--max-body` (decided from Content-Length before the body is
            read, or when a chunked stream passes the cap), or a tar over its entry or
            unpacked-size caps (`limit-exceeded`).
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422":
          description: A tar that is unsafe or has no main .pov (`invalid-scene`).
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "503": {$ref: "#/components/responses/Draining"}
  /v1/scenes/{scene_id}:
    parameters:
      - name: scene_id
        in: path
        required: true
        description: 64 lowercase hex characters; anything else is 404.
        schema: {type: string, pattern: "^[0-9a-f]{64}$"}
    get:
      summary: An uploaded scene (the Location of a 201 from POST /v1/scenes).
      responses:
        "200":
          description: Stored.
          content:
            application/json:
              schema:
                type: object
                required: [scene_id, main_file]
                properties:
                  scene_id: {type: string}
                  main_file: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
  /v1/jobs:
    post:
      summary: Submit a job.
      description: |
        Two forms:
        1. `Content-Type: application/json`: a JobSpec (below). `scene` is an uploaded
           scene id (64 hex) or a bundled scene name (`a_flat_mesh2_shadows` ->
           `<scenes dir>/a_flat_mesh2_shadows.pov`). The JSON body is capped at 64 KiB.
        2. One-shot: the body is a scene (`text/x-povray`, `application/x-tar`,
           `application/gzip`) and the settings are query parameters named like the JobSpec
           leaves: `width, height, threads, intersect, builder, bins, ct, ci, optimize, select, objective, batch,
           converge, seed, collapse, max_leaf, time_limit, max_batches, target_cost,
           wall_seconds, reference, priority, bvh_bin` (booleans `true|false`). The scene is stored
           (as POST /v1/scenes would) and the job queued on it.

        `Idempotency-Key` (1-200 printable ASCII characters): the body hash is the SHA-256
        of the canonical JSON of the spec's scene and of its members that differ from their
        defaults (so for one-shot it covers the scene bytes, and a member a later version
        adds, left at its default, does not change it). The same key
        with the same spec returns the first job (200, header `Idempotent-Replayed: true`);
        the same key with another spec is 422 (`idempotency-key-reused`).

        Checked at submission: the spec (400 for malformed JSON, 422 `invalid-spec` for an
        invalid member or, one-shot, an unknown or invalid query parameter, with its name
        in `detail`; a `scene` query parameter is refused the same way), the scene's
        existence (422 `unknown-scene`), width*height against `--max-pixels` (422
        `limit-exceeded`), the scene itself (422 `invalid-scene`), queue capacity (429 +
        Retry-After when `--max-queue` queued jobs are waiting).

        The scene is parsed, includes and all, before the answer: a syntax error, a missing
        include or an include that leaves the scene's folder is 422 `invalid-scene` with
        `errors` (file, line, column, message). Scenes are confined: every `#include` must
        resolve inside the scene's own folder after symlinks (no absolute path, no `..`
        step, no link out); the refusal is placed at the include. Paths in every message
        are relative to the scene's folder. A scene that breaks after it was accepted (an
        include removed from the bundled scenes folder) fails the job with reason
        `parse_error` and the same `errors`.

        Durability: the 202 (or 200) is sent after the job is committed to disk
        (SQLite, WAL, `synchronous=FULL`).
      parameters:
        - name: Idempotency-Key
          in: header
          schema: {type: string, maxLength: 200}
        - $ref: "#/components/parameters/ContentLength"
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/JobSpec"}
          text/x-povray:
            schema: {type: string}
          application/x-tar:
            schema: {type: string, format: binary}
          application/gzip:
            schema: {type: string, format: binary}
      responses:
        "202":
          description: Queued.
          headers:
            Location:
              description: /v1/jobs/{id}
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "200":
          description: Idempotent replay; the job first submitted with this key.
          headers:
            Location:
              schema: {type: string}
            Idempotent-Replayed:
              schema: {type: string, const: "true"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "413": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
        "429":
          description: The queue is full (`queue-full`).
          headers:
            Retry-After: {$ref: "#/components/headers/RetryAfter"}
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "503": {$ref: "#/components/responses/Draining"}
    get:
      summary: List jobs in submission order, with keyset pagination.
      description: |
        Jobs come in the order they were accepted (the job's `seq`, assigned by the store
        at submission: monotonic whatever the clock does). A page's `next_cursor` is the
        last `seq` of the page; the next page starts after it.
      parameters:
        - name: state
          in: query
          schema: {$ref: "#/components/schemas/JobState"}
        - name: limit
          in: query
          description: 1-1000, default 100. Anything else is 400.
          schema: {type: integer, minimum: 1, maximum: 1000, default: 100}
        - name: cursor
          in: query
          description: The `next_cursor` of the previous page. A malformed cursor is 400.
          schema: {type: string}
      responses:
        "200":
          description: One page.
          content:
            application/json:
              schema:
                type: object
                required: [jobs, next_cursor]
                properties:
                  jobs:
                    type: array
                    items: {$ref: "#/components/schemas/JobSummary"}
                  next_cursor:
                    description: null when this page reached the end.
                    type: [string, "null"]
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/jobs/{id}:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      summary: One job.
      description: |
        `ETag` is the job's version in quotes (`"7"`); `If-None-Match` with the current
        ETag is 304. While the job is not terminal the response has `Retry-After: 1`.
        `?wait=N` (0-30 seconds; anything else is 400) long-polls: if the job is not
        terminal, the answer is delayed until its version differs from the version given
        in `If-None-Match` (or, without it, from the version at the time of the request),
        or until N seconds passed (then 304 when If-None-Match still matches, else 200).
      parameters:
        - name: wait
          in: query
          schema: {type: integer, minimum: 0, maximum: 30}
        - name: If-None-Match
          in: header
          schema: {type: string}
      responses:
        "200":
          description: The job.
          headers:
            ETag: {schema: {type: string}}
            Retry-After: {$ref: "#/components/headers/RetryAfter"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "304":
          description: Unchanged.
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
    delete:
      summary: Cancel (idempotent), or with purge=true remove an ended job's files.
      description: |
        Without `purge` (or `purge=false`) the job is canceled. With `purge=true` an ended
        job's files (images, report, every artifact) are removed now: 200 with the job,
        now `artifacts_expired: true`; its report and artifacts then answer 410. The job
        itself stays. A job that has not ended is 409 (cancel it first). Purging twice is
        200.
      parameters:
        - name: purge
          in: query
          schema: {type: string, enum: ["true", "false"]}
      responses:
        "200":
          description: Was queued, now canceled; or (purge) its files are removed.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "400": {$ref: "#/components/responses/Problem"}
        "202":
          description: Running; now (or already) cancel_requested. The worker stops at its next check.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409":
          description: |
            Already terminal (`state-conflict`; `detail` names the state); with purge, not
            ended yet.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
  /v1/jobs/{id}/report:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      summary: The final JSON report (the report.json artifact).
      responses:
        "200":
          description: |
            The report, as written by the pipeline. Its `comparison` has the raw metric
            (`nfail`, `nwarn`, `mean_error`, ..., `raw_verdict`) and `explained`: every pixel
            off by more than 0.001 classed as a POV-Ray precision artefact (it matches when
            traced as POV-Ray does), a tie (coplanar faces at the same depth) or
            unexplained, with counts, positions, class images and the 20 worst pixels'
            rays. `verdict` (and the report's top-level `verdict`) counts only the
            unexplained pixels. `rays` gives, for the initial and the optimized tree, the
            SAH cost, the sampled ray cost (a sample of the job's own camera and shadow
            rays priced on the renderer's tree: `primary`, `shadow`, `total`) and the render
            time of the tree traced; `tree_used` (`initial` or `optimized`: the one the
            sample prices lower) and `tree_used_reason` say which was traced and why.
          content:
            application/json:
              schema: {type: object}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409":
          description: |
            Not finished (`not-finished`), or finished without a report (`job-failed` for a
            failed job, with the job's error and `errors` for a parse error; `job-canceled`).
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "410":
          description: The job's files were removed by retention or a purge (`artifacts-expired`).
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
  /v1/jobs/{id}/artifacts/{name}:
    parameters:
      - $ref: "#/components/parameters/JobId"
      - name: name
        in: path
        required: true
        description: |
          An artifact name as listed in the job (`image.exr`, `preview.png`,
          `reference.exr`, `diff.exr`, `report.json`, `convergence.json`, `error.json`,
          with a reference also `reference.png` (the reference, encoded as preview.png is:
          clamped to [0, 1], sRGB, 8 bits) and `diff.png` (a heat map of the per-pixel
          difference: the largest channel difference of diff.exr, black up to 0.001, then
          a log scale over three decades to 1, dark purple, red, orange, pale yellow),
          `bvh.bin` when the spec asked for it (artifacts.bvh_bin), and
          when the comparison found such pixels `class_artefact.png`, `class_tie.png`,
          `class_unexplained.png`):
          1-63 of [A-Za-z0-9._-], not starting with '.'. Anything else, or a name not
          recorded for the job, is 404.
        schema: {type: string}
    get:
      summary: One artifact file.
      responses:
        "200":
          description: The file (`image/x-exr`, `image/png`, `application/json`, else `application/octet-stream`).
          content:
            image/x-exr: {schema: {type: string, format: binary}}
            image/png: {schema: {type: string, format: binary}}
            application/json: {schema: {type: object}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "410":
          description: The job's files were removed by retention or a purge (`artifacts-expired`).
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
  /v1/jobs/{id}/events:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      summary: Progress and convergence events.
      description: |
        Events are kept in memory for the last 128 jobs run by this daemon process;
        samples are decimated (append-only: the sampling stride doubles every 2048 kept
        samples, at most 16384 per job). For an ended job whose log is no longer in memory
        (older, or run before a restart) the events are rebuilt from its stored report and
        convergence series: a `phase` event per phase that ran (t from the phases' seconds),
        a `sample` per point of convergence.json (at most 2000), then the `state` event
        (t 0). A queued job has the `state` event alone.
        With `Accept: text/event-stream` the answer is a Server-Sent Events stream: every
        event as `event: <type>` + `data: <json>`, new ones as they happen, comments
        (`: keep-alive`) every 15 s, ending after the `state` event of a terminal state.
      responses:
        "200":
          description: The events.
          content:
            application/json:
              schema:
                type: array
                items: {$ref: "#/components/schemas/Event"}
            text/event-stream:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
  /v1/batches:
    post:
      summary: Queue a regression batch (one job per spec) with optional baseline and thresholds.
      description: |
        Every element of `jobs` is a JobSpec, or `{"name": "...", "spec": JobSpec}`; a row's
        name (for baseline matching) is `name`, else the spec's `scene`, and must be unique.
        Everything is checked before anything is queued (422 naming `jobs[i]`; every scene
        is parsed as for POST /v1/jobs). The batch and all its jobs are one transaction:
        all are queued or none (429 when they do not all fit the queue). `baseline`
        is a previous batch report (or baseline) JSON as GET /v1/batches/{id}/report
        returns it; `thresholds` overrides the defaults member by member. The JSON body
        is capped at 1 MiB. Its jobs are ordinary jobs (they show in GET /v1/jobs, in
        batch order, with `batch_id`, and can be canceled one by one).

        `Idempotency-Key` works as for POST /v1/jobs (its own name space): the same key with
        the same body (members in any order) answers the batch first made (200,
        `Idempotent-Replayed: true`); with another body 422 `idempotency-key-reused`.
      parameters:
        - name: Idempotency-Key
          in: header
          schema: {type: string, maxLength: 200}
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [jobs]
              additionalProperties: false
              properties:
                jobs:
                  type: array
                  minItems: 1
                  maxItems: 200
                  items:
                    oneOf:
                      - $ref: "#/components/schemas/JobSpec"
                      - type: object
                        required: [spec]
                        properties:
                          name: {type: string}
                          spec: {$ref: "#/components/schemas/JobSpec"}
                baseline: {type: object}
                thresholds: {$ref: "#/components/schemas/Thresholds"}
      responses:
        "202":
          description: Queued.
          headers:
            Location:
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Batch"}
        "200":
          description: Idempotent replay; the batch first made with this key.
          headers:
            Location:
              schema: {type: string}
            Idempotent-Replayed:
              schema: {type: string, const: "true"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Batch"}
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "413": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Problem"}
        "429":
          description: The queue is full (`queue-full`); nothing of the batch stays queued.
          headers:
            Retry-After: {$ref: "#/components/headers/RetryAfter"}
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "503": {$ref: "#/components/responses/Draining"}
  /v1/batches/{id}:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      summary: "A batch and the states of its jobs (header Retry-After: 1 while running)."
      responses:
        "200":
          description: The batch.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Batch"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
  /v1/batches/{id}/report:
    parameters:
      - $ref: "#/components/parameters/JobId"
      - name: format
        in: query
        schema: {type: string, enum: [json, markdown, junit], default: json}
    get:
      summary: The verdicts of a finished batch (batch_eval), against its baseline if given.
      description: |
        json: the batch report (`format: bvhopt-batch`, `scenes` with `verdict` and
        `reasons`, `missing`, `thresholds`, `summary`), readable as a baseline of a later
        batch. markdown: a table (text/markdown). junit: JUnit XML (application/xml).
        A failed or canceled job is a failed row (verdict fail). Each row of a daemon's
        batch says where its job ran (`ran_on`, as in the job resource; a "ran on" column
        in markdown): the report is the same through every daemon of a shared queue.
      responses:
        "200":
          description: The report.
          content:
            application/json: {schema: {type: object}}
            text/markdown: {schema: {type: string}}
            application/xml: {schema: {type: string}}
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409":
          description: A job of the batch has not finished (`not-finished`).
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
    dashboard_cookie:
      type: apiKey
      in: cookie
      name: bvhopt_ui
      description: The dashboard's cookie (GET and HEAD only; see /ui/).
  headers:
    RetryAfter:
      description: Seconds.
      schema: {type: integer}
  parameters:
    JobId:
      name: id
      in: path
      required: true
      schema: {type: string, pattern: "^[0-9a-f]{16}$"}
    ContentLength:
      name: Content-Length
      in: header
      schema: {type: integer}
  responses:
    Problem:
      description: An error (see `type` and `detail`).
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    Unauthorized:
      description: Missing or wrong bearer token (`unauthorized`).
      headers:
        WWW-Authenticate:
          schema: {type: string, const: Bearer}
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    Draining:
      description: The daemon is shutting down (`draining`); try again later.
      headers:
        Retry-After: {$ref: "#/components/headers/RetryAfter"}
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
  schemas:
    Problem:
      type: object
      required: [type, title, status]
      description: |
        RFC 9457. `type` slugs: invalid-request (400), unauthorized (401), not-found (404),
        method-not-allowed (405), state-conflict (409), not-finished (409), job-failed
        (409), job-canceled (409), artifacts-expired (410), too-large (413),
        limit-exceeded (413 or 422),
        unsupported-media-type (415), invalid-spec (422), invalid-scene (422),
        unknown-scene (422), idempotency-key-reused (422), queue-full (429),
        draining (503), storage-error (500), internal-error (500).
      properties:
        type: {type: string, examples: ["urn:bvhopt:problem:invalid-spec"]}
        title: {type: string}
        status: {type: integer}
        detail: {type: string}
        instance: {type: string, description: the request path}
        request_id: {type: string}
        errors:
          type: array
          items: {$ref: "#/components/schemas/SourceError"}
    SourceError:
      type: object
      required: [file, line, column, message]
      properties:
        file: {type: string}
        line: {type: integer}
        column: {type: integer}
        message: {type: string}
    Ready:
      type: object
      properties:
        status: {type: string, const: ready}
        workers: {type: integer}
        version: {type: string}
    Scene:
      type: object
      required: [scene_id, files, bytes, main_file]
      properties:
        scene_id: {type: string, pattern: "^[0-9a-f]{64}$"}
        files: {type: integer}
        bytes: {type: integer}
        main_file: {type: string}
        existed: {type: boolean}
    JobState:
      type: string
      enum: [queued, running, cancel_requested, succeeded, failed, canceled]
    JobSpec:
      type: object
      required: [scene]
      additionalProperties: false
      properties:
        scene: {type: string, description: "uploaded scene id (64 hex) or bundled name"}
        render:
          type: object
          additionalProperties: false
          properties:
            width: {type: integer, minimum: 1, maximum: 16384, default: 640}
            height: {type: integer, minimum: 1, maximum: 16384, default: 480}
            threads: {type: integer, minimum: 0, maximum: 1024, default: 0,
                      description: "0 = all cores"}
            intersect:
              type: string
              enum: [watertight, povray]
              default: watertight
              description: >-
                The triangle test: watertight (exact, no holes; the default) or POV-Ray's own
                float numerics. A comparison with a reference re-traces the pixels that
                differ with POV-Ray's test and reports them as artefacts, ties or unexplained
                (report comparison.explained); the verdict counts the unexplained ones.
        bvh:
          type: object
          additionalProperties: false
          properties:
            builder: {type: string, enum: [median, sweep, binned], default: sweep}
            bins: {type: integer, minimum: 2, maximum: 256, default: 32}
            ct: {type: number, exclusiveMinimum: 0, maximum: 1000000, default: 3}
            ci: {type: number, exclusiveMinimum: 0, maximum: 1000000, default: 2}
            optimize: {type: boolean, default: true}
            select: {type: string, enum: [combined, area, random], default: combined}
            objective: {type: string, enum: [rays, sah, sah-ep], default: rays,
                        description: "what the optimizer aims at: rays keeps the checkpoint
                          the job's ray sample prices lowest; sah the lowest SAH cost; sah-ep
                          mixes the SAH with where the sampled rays end"}
            batch: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.01}
            converge: {type: integer, minimum: 0, maximum: 1000000, default: 20}
            seed: {type: integer, minimum: 0, maximum: 9007199254740992, default: 1}
            collapse: {type: boolean, default: true}
            max_leaf: {type: integer, minimum: 1, maximum: 64, default: 8}
        limits:
          type: object
          additionalProperties: false
          properties:
            time_limit: {type: number, minimum: 0, maximum: 86400, default: 10,
                         description: seconds of optimization}
            max_batches: {type: integer, minimum: 0, maximum: 100000000, default: 0}
            target_cost: {type: number, minimum: 0, default: 0}
            wall_seconds: {type: number, minimum: 0, maximum: 604800, default: 600,
                           description: "seconds for the whole job; 0 = no limit"}
        reference: {type: string, enum: [povray, none], default: none}
        priority: {type: integer, minimum: 0, maximum: 100, default: 50}
        artifacts:
          type: object
          additionalProperties: false
          properties:
            bvh_bin:
              type: boolean
              default: false
              description: >-
                Also publish the tree the image was traced with as the artifact `bvh.bin`
                (application/octet-stream): bvhopt's tree file, version 1, little-endian,
                CRC-32 checked, with the job's builder, C_T, C_I, leaf policy, SAH cost and
                a fingerprint of the scene's flattened mesh (layout: core/bvh_file.h).
                `bvhopt render SCENE.pov --bvh bvh.bin` renders with it, and
                `bvhopt optimize SCENE.pov --start bvh.bin` continues from it when the job
                did not collapse its leaves.
    Artifact:
      type: object
      required: [name, url]
      properties:
        name: {type: string}
        url: {type: string, examples: ["/v1/jobs/0123456789abcdef/artifacts/image.exr"]}
        bytes: {type: integer}
        sha256: {type: string}
    JobSummary:
      type: object
      required: [id, state, created_at, updated_at, version]
      properties:
        id: {type: string}
        url: {type: string}
        state: {$ref: "#/components/schemas/JobState"}
        reason: {type: [string, "null"]}
        phase: {type: [string, "null"]}
        progress: {type: number, minimum: 0, maximum: 1}
        attempt: {type: integer}
        max_attempts: {type: integer}
        priority: {type: integer}
        version: {type: integer}
        created_at: {type: integer}
        updated_at: {type: integer}
        seq: {type: integer, description: "submission order (the list's order and cursor)"}
        batch_id: {type: [string, "null"]}
        artifacts_expired:
          type: boolean
          description: retention or a purge removed the job's files; the job stays
        ran_on:
          type: [string, "null"]
          description: |
            The daemon holding (or that last held) the job's claim, "NODE/INSTANCE": the
            --node name of the bvhoptd that ran it and that process's instance id. null
            while the job has not been claimed. Daemons sharing a queue (--store
            postgresql://...) each serve every job, wherever it ran.
          examples: ["render-07/3fa92c01d4e6b7a8"]
    Job:
      allOf:
        - $ref: "#/components/schemas/JobSummary"
        - type: object
          properties:
            spec: {$ref: "#/components/schemas/JobSpec"}
            eta_seconds:
              description: |
                Remaining seconds of a running job, extrapolated from its progress and the
                time since this daemon claimed it; null otherwise.
              type: [number, "null"]
            artifacts:
              type: array
              items: {$ref: "#/components/schemas/Artifact"}
            error:
              description: Present for a failed job when the daemon recorded why.
              type: object
              properties:
                status: {type: string, description: "bo_status name, e.g. PARSE"}
                message: {type: string}
                errors:
                  type: array
                  items: {$ref: "#/components/schemas/SourceError"}
            links:
              type: object
              properties:
                self: {type: string}
                report: {type: string}
                events: {type: string}
    Thresholds:
      type: object
      additionalProperties: false
      properties:
        cost_fail_pct: {type: number, default: 1}
        cost_warn_pct: {type: number, default: 0.2}
        mean_error_fail: {type: number, default: 0.0001}
        comparison_fail: {type: boolean, default: true}
        render_warn_pct: {type: number, default: 25}
        render_warn_min_seconds: {type: number, default: 0.05}
    Batch:
      type: object
      required: [id, state, jobs]
      properties:
        id: {type: string, pattern: "^[0-9a-f]{16}$"}
        url: {type: string}
        report: {type: string}
        created_at: {type: integer}
        state: {type: string, enum: [running, finished]}
        counts:
          type: object
          additionalProperties: {type: integer}
        jobs:
          type: array
          items:
            allOf:
              - $ref: "#/components/schemas/JobSummary"
              - type: object
                properties:
                  name: {type: string}
    Event:
      type: object
      required: [type, t]
      description: |
        `t` is seconds since the job was claimed by this process (0 for a synthesized
        event). phase: `{type, t, phase, progress}`; sample: `{type, t, seconds, batch,
        cost, best_cost}`; state: `{type, t, state, reason}`.
      properties:
        type: {type: string, enum: [phase, sample, state]}
        t: {type: number}
        phase: {type: string}
        progress: {type: number}
        seconds: {type: number}
        batch: {type: integer}
        cost: {type: number}
        best_cost: {type: number}
        state: {$ref: "#/components/schemas/JobState"}
        reason: {type: [string, "null"]}
