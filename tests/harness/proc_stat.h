/* Reading /proc/PID/stat in tests that follow child processes (POV-Ray's group, the
 * orphan sweep): written here once, apart from the code under test. Linux only. */
#ifndef TESTS_HARNESS_PROC_STAT_H
#define TESTS_HARNESS_PROC_STAT_H

#include <stdbool.h>
#include <stdio.h>
#include <string.h>

/* State letter, process group and start time (field 22, clock ticks since boot; start
 * may be NULL) of pid; false when it is gone. */
static inline bool bo_proc_state(long pid, char *state, long *pgrp, unsigned long long *start) {
    char path[64], buf[1024];
    snprintf(path, sizeof path, "/proc/%ld/stat", pid);
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        return false;
    }
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    (void)fclose(f);
    buf[n] = '\0';
    /* The command name may hold spaces and parentheses: the fields start after the last ')'. */
    const char *p = strrchr(buf, ')');
    long ppid = 0;
    unsigned long long st = 0;
    if (p == NULL || sscanf(p + 1,
                            " %c %ld %ld %*d %*d %*d %*u %*u %*u %*u %*u %*u %*u %*d %*d %*d "
                            "%*d %*d %*d %llu",
                            state, &ppid, pgrp, &st) != 4) {
        return false;
    }
    if (start != NULL) {
        *start = st;
    }
    return true;
}

#endif
