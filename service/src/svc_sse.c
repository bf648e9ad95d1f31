/* GET /v1/jobs/{id}/events: a JSON array, or with Accept: text/event-stream a
 * Server-Sent Events stream. The stream's content reader sends what the event log
 * holds, then suspends the connection until the job's next notify or the keep-alive
 * deadline; it ends after a terminal state. */
#include "svc_events_stored.h"
#include "svc_internal.h"
#include "svc_log.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define KEEPALIVE_MS 15000

struct svc_sse {
    svc_request *req;
    size_t next;   /* the next event index of the log */
    char *pending; /* formatted text not yet sent */
    size_t pending_len, pending_off;
    bool done;
    long long keepalive_ms;
};

void svc_sse_free(svc_sse *sse) {
    if (sse == NULL) {
        return;
    }
    free(sse->pending);
    free(sse);
}

/* Appends "event: T\ndata: JSON\n\n" for every event of arr to the pending text. The
 * room for all of arr is made first, in one realloc: growing it event by event copied the
 * text once per event, quadratic in a stream opened on a job with thousands of samples
 * (for minutes under AddressSanitizer, whose realloc always copies). */
static bool format_events(svc_sse *sse, json_t *arr) {
    const size_t flags = JSON_COMPACT | JSON_REAL_PRECISION(12);
    size_t i, room = 0;
    json_t *ev;
    json_array_foreach(arr, i, ev) {
        const char *type = json_string_value(json_object_get(ev, "type"));
        /* 16: "event: ", "\ndata: ", "\n\n" around the type and the data */
        room += json_dumpb(ev, NULL, 0, flags) + strlen(type ? type : "message") + 16;
    }
    char *p = realloc(sse->pending, sse->pending_len + room + 1);
    if (p == NULL) {
        return false;
    }
    sse->pending = p;
    size_t left = room + 1;
    json_array_foreach(arr, i, ev) {
        const char *type = json_string_value(json_object_get(ev, "type"));
        char *end = p + sse->pending_len;
        int n = snprintf(end, left, "event: %s\ndata: ", type ? type : "message");
        if (n < 0 || (size_t)n >= left) {
            return false;
        }
        size_t d = json_dumpb(ev, end + n, left - (size_t)n, flags);
        if (d == 0 || (size_t)n + d + 2 >= left) {
            return false;
        }
        memcpy(end + n + d, "\n\n", 2);
        sse->pending_len += (size_t)n + d + 2;
        left -= (size_t)n + d + 2;
    }
    return true;
}

static void set_pending_text(svc_sse *sse, const char *text) {
    free(sse->pending);
    sse->pending = strdup(text);
    sse->pending_len = sse->pending ? strlen(text) : 0;
    sse->pending_off = 0;
}

/* Reads the job's stored state: a synthesized event when its log is not here. False
 * when the job is gone (or the store failed): the stream ends. */
static bool refill_from_store(svc_sse *sse, bool *terminal) {
    svc_server *srv = sse->req->srv;
    job_store *store = svc_dbpool_acquire(srv->db);
    job_record *rec = NULL;
    bool ok = job_store_get(store, sse->req->route.job_id, &rec, NULL) == BO_OK;
    *terminal = ok && job_state_is_terminal(rec->state);
    if (*terminal) {
        json_t *arr = svc_events_from_store(store, rec);
        ok = arr != NULL && format_events(sse, arr);
        json_decref(arr);
    }
    svc_dbpool_release(srv->db, store);
    job_record_free(rec);
    return ok;
}

/* Fills sse->pending with whatever is new. True when something is pending or the
 * stream is done; false when the caller should wait. */
static bool refill(svc_sse *sse) {
    svc_server *srv = sse->req->srv;
    free(sse->pending);
    sse->pending = NULL;
    sse->pending_len = sse->pending_off = 0;
    json_t *arr = NULL;
    size_t next = sse->next;
    bool ended = false;
    if (svc_events_read(srv->events, sse->req->route.job_id, sse->next, &arr, &next, &ended)) {
        bool ok = arr != NULL && format_events(sse, arr);
        json_decref(arr);
        sse->next = next;
        sse->done = !ok || ended;
    } else {
        bool terminal = false;
        sse->done = !refill_from_store(sse, &terminal) || terminal;
    }
    if (sse->pending_len == 0 && !sse->done && svc_mono_ms() >= sse->keepalive_ms) {
        set_pending_text(sse, ": keep-alive\n\n");
    }
    if (sse->pending_len > 0) {
        sse->keepalive_ms = svc_mono_ms() + KEEPALIVE_MS;
    }
    return sse->pending_len > 0 || sse->done;
}

static ssize_t sse_reader(void *cls, uint64_t pos, char *buf, size_t max) {
    (void)pos;
    svc_sse *sse = cls;
    svc_server *srv = sse->req->srv;
    for (;;) {
        if (sse->pending_off < sse->pending_len) {
            size_t n = sse->pending_len - sse->pending_off;
            n = n < max ? n : max;
            memcpy(buf, sse->pending + sse->pending_off, n);
            sse->pending_off += n;
            return (ssize_t)n;
        }
        if (sse->done) {
            return MHD_CONTENT_READER_END_OF_STREAM;
        }
        uint64_t seq = svc_waiters_seq(srv->waiters);
        if (refill(sse)) {
            continue;
        }
        /* A job another daemon runs sends no notify here: re-read the shared store. */
        long long until = sse->keepalive_ms;
        if (srv->store_shared && until > svc_mono_ms() + SVC_SHARED_RECHECK_MS) {
            until = svc_mono_ms() + SVC_SHARED_RECHECK_MS;
        }
        if (atomic_load(&srv->draining) ||
            svc_waiters_suspend(srv->waiters, sse->req->conn, sse->req->route.job_id, until, seq,
                                false) != SVC_WAIT_SUSPENDED) {
            sse->done = true;
            continue;
        }
        return 0; /* suspended: MHD calls again once resumed */
    }
}

static enum MHD_Result start_stream(svc_request *req) {
    svc_sse *sse = calloc(1, sizeof *sse);
    if (sse == NULL) {
        return svc_respond_problem(req, 503, "out-of-memory", "out of memory", NULL);
    }
    sse->req = req;
    sse->keepalive_ms = svc_mono_ms() + KEEPALIVE_MS;
    req->sse = sse; /* freed with the request */
    struct MHD_Response *resp =
        MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 4096, sse_reader, sse, NULL);
    if (resp == NULL) {
        return MHD_NO;
    }
    (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, "text/event-stream");
    (void)MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL, "no-cache");
    return svc_respond(req, 200, resp);
}

static enum MHD_Result respond_array(svc_request *req, job_store *store, const job_record *rec) {
    json_t *arr = NULL;
    size_t next = 0;
    bool ended = false;
    if (!svc_events_read(req->srv->events, rec->id, 0, &arr, &next, &ended)) {
        arr = svc_events_from_store(store, rec);
    }
    return svc_respond_json(req, 200, arr);
}

enum MHD_Result svc_handle_events(svc_request *req) {
    svc_server *srv = req->srv;
    job_store *store = svc_dbpool_acquire(srv->db);
    job_record *rec = NULL;
    bo_error err;
    bo_error_clear(&err);
    bo_status st = job_store_get(store, req->route.job_id, &rec, &err);
    enum MHD_Result r;
    if (st == BO_ERR_NOT_FOUND) {
        r = svc_respond_problem(req, 404, "not-found", "no job with this id", NULL);
    } else if (st != BO_OK) {
        r = svc_respond_error(req, st, &err);
    } else if (svc_accepts_event_stream(svc_header(req, MHD_HTTP_HEADER_ACCEPT))) {
        r = start_stream(req);
    } else {
        r = respond_array(req, store, rec);
    }
    svc_dbpool_release(srv->db, store);
    job_record_free(rec);
    return r;
}
