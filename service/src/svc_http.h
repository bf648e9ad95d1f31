/* svc_http: the MHD daemon of bvhoptd (svc_http.c). Internal to the service. */
#ifndef SERVICE_SVC_HTTP_H
#define SERVICE_SVC_HTTP_H

#include "svc_files.h"
#include "svc_internal.h"

/* Binds cfg.host:cfg.port (srv->port is then the real port) and starts MHD. */
bo_status svc_http__start(svc_server *srv, bo_error *err);
/* Stops MHD (all suspended connections must have been resumed) and its socket. */
void svc_http__stop(svc_server *srv);
/* Runs the handler of a request whose headers and body are in. */
enum MHD_Result svc_http__dispatch(svc_request *req);

#endif
