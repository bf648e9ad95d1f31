/* The builders' thread team: threads started once per build that run one function
 * together and meet at barriers (a fork-join of one level, as the parallel parts of a
 * build are a few passes in a fixed order).
 *
 * Every wait (a barrier, a run's start and end) spins briefly, then blocks on a
 * condition variable: a futex sleep and wake-up costs tens of microseconds on the
 * (virtual) build machines, and a build waits dozens of times, mostly for a partner
 * only moments behind; but the machines are shared, so a partner that is late
 * (descheduled) is waited for asleep. */
#include "build_internal.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdlib.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#define SPIN_PAUSE() _mm_pause()
#else
#define SPIN_PAUSE() ((void)0)
#endif

/* Polls before sleeping: about 10 us where a pause takes 40 ns (AMD Zen), less where it
 * is cheaper. Long enough for a partner that is only behind; short enough that threads
 * outnumbering the cores (a team of 8 on 2) lose little to spinning. */
#define BARRIER_SPINS 256

typedef struct team_thread {
    struct bvh__team *team;
    uint32_t idx;
    pthread_t thread;
} team_thread;

struct bvh__team {
    uint32_t n_threads; /* the caller included */
    team_thread *threads;
    /* The hand-off of a run: fn and arg are written before run_gen is bumped, and
     * n_busy counts the threads still in it. The waits spin first, as barriers do. */
    pthread_mutex_t lock;
    pthread_cond_t wake, done;
    atomic_uint_fast64_t run_gen;
    void (*fn)(void *arg, uint32_t thread);
    void *arg;
    atomic_uint n_busy;
    bool quit; /* under lock */
    /* The barrier: arrivals of the current generation; bar_gen changes (under
     * bar_lock, for the sleepers) when the last one arrives. */
    pthread_mutex_t bar_lock;
    pthread_cond_t bar_cond;
    atomic_uint_fast64_t bar_gen;
    atomic_uint bar_arrived;
};

/* Spins until *v differs from `from`; false when it did not within the spins. */
static bool spin_until_changed(atomic_uint_fast64_t *v, uint64_t from) {
    for (int i = 0; i < BARRIER_SPINS; ++i) {
        if (atomic_load_explicit(v, memory_order_acquire) != from) {
            return true;
        }
        SPIN_PAUSE();
    }
    return false;
}

static void *team_main(void *p) {
    team_thread *self = p;
    bvh__team *team = self->team;
    uint64_t seen = 0;
    for (;;) {
        if (!spin_until_changed(&team->run_gen, seen)) {
            pthread_mutex_lock(&team->lock);
            while (!team->quit &&
                   atomic_load_explicit(&team->run_gen, memory_order_acquire) == seen) {
                pthread_cond_wait(&team->wake, &team->lock);
            }
            bool quit = team->quit;
            pthread_mutex_unlock(&team->lock);
            if (quit) {
                break;
            }
        }
        seen = atomic_load_explicit(&team->run_gen, memory_order_acquire);
        team->fn(team->arg, self->idx);
        if (atomic_fetch_sub_explicit(&team->n_busy, 1, memory_order_acq_rel) == 1) {
            pthread_mutex_lock(&team->lock);
            pthread_cond_signal(&team->done);
            pthread_mutex_unlock(&team->lock);
        }
    }
    return NULL;
}

/* Initializes the mutexes and conditions; false (nothing left to destroy) on failure. */
static bool init_sync(bvh__team *team) {
    if (pthread_mutex_init(&team->lock, NULL) != 0) {
        return false;
    }
    if (pthread_cond_init(&team->wake, NULL) != 0) {
        goto no_wake;
    }
    if (pthread_cond_init(&team->done, NULL) != 0) {
        goto no_done;
    }
    if (pthread_mutex_init(&team->bar_lock, NULL) != 0) {
        goto no_bar_lock;
    }
    if (pthread_cond_init(&team->bar_cond, NULL) != 0) {
        goto no_bar_cond;
    }
    return true;
no_bar_cond:
    pthread_mutex_destroy(&team->bar_lock);
no_bar_lock:
    pthread_cond_destroy(&team->done);
no_done:
    pthread_cond_destroy(&team->wake);
no_wake:
    pthread_mutex_destroy(&team->lock);
    return false;
}

static void destroy_sync(bvh__team *team) {
    pthread_cond_destroy(&team->bar_cond);
    pthread_mutex_destroy(&team->bar_lock);
    pthread_cond_destroy(&team->done);
    pthread_cond_destroy(&team->wake);
    pthread_mutex_destroy(&team->lock);
}

bvh__team *bvh__team_create(uint32_t n_threads) {
    if (n_threads > BVH__BUILD_MAX_THREADS) {
        n_threads = BVH__BUILD_MAX_THREADS;
    }
    if (n_threads <= 1) {
        return NULL;
    }
    bvh__team *team = calloc(1, sizeof *team);
    if (!team) {
        return NULL;
    }
    atomic_init(&team->bar_gen, 0);
    atomic_init(&team->bar_arrived, 0);
    atomic_init(&team->run_gen, 0);
    atomic_init(&team->n_busy, 0);
    team->threads = calloc(n_threads, sizeof *team->threads);
    if (!team->threads || !init_sync(team)) {
        free(team->threads);
        free(team);
        return NULL;
    }
    /* The started threads read n_threads only in barriers, inside a run (after the
     * hand-off's mutex). */
    uint32_t started = 1;
    for (uint32_t i = 1; i < n_threads; ++i) {
        team_thread *t = &team->threads[i];
        t->team = team;
        t->idx = i;
        if (pthread_create(&t->thread, NULL, team_main, t) != 0) {
            break;
        }
        ++started;
    }
    team->n_threads = started;
    if (started == 1) {
        bvh__team_destroy(team);
        return NULL;
    }
    return team;
}

void bvh__team_destroy(bvh__team *team) {
    if (!team) {
        return;
    }
    pthread_mutex_lock(&team->lock);
    team->quit = true;
    pthread_cond_broadcast(&team->wake);
    pthread_mutex_unlock(&team->lock);
    for (uint32_t i = 1; i < team->n_threads; ++i) {
        pthread_join(team->threads[i].thread, NULL);
    }
    destroy_sync(team);
    free(team->threads);
    free(team);
}

uint32_t bvh__team_size(const bvh__team *team) {
    return team ? team->n_threads : 1u;
}

void bvh__team_run(bvh__team *team, void (*fn)(void *arg, uint32_t thread), void *arg) {
    if (!team) {
        fn(arg, 0);
        return;
    }
    /* The threads are all past the previous run: n_busy reached 0. */
    team->fn = fn;
    team->arg = arg;
    atomic_store_explicit(&team->n_busy, team->n_threads - 1, memory_order_relaxed);
    pthread_mutex_lock(&team->lock);
    atomic_fetch_add_explicit(&team->run_gen, 1, memory_order_release);
    pthread_cond_broadcast(&team->wake);
    pthread_mutex_unlock(&team->lock);
    fn(arg, 0);
    for (int i = 0; i < BARRIER_SPINS; ++i) {
        if (atomic_load_explicit(&team->n_busy, memory_order_acquire) == 0) {
            return;
        }
        SPIN_PAUSE();
    }
    pthread_mutex_lock(&team->lock);
    while (atomic_load_explicit(&team->n_busy, memory_order_acquire) != 0) {
        pthread_cond_wait(&team->done, &team->lock);
    }
    pthread_mutex_unlock(&team->lock);
}

void bvh__team_barrier(bvh__team *team) {
    if (!team) {
        return;
    }
    /* No thread passes this generation before this thread arrives, so it is the
     * current one. */
    uint64_t gen = atomic_load_explicit(&team->bar_gen, memory_order_acquire);
    if (atomic_fetch_add_explicit(&team->bar_arrived, 1, memory_order_acq_rel) + 1 ==
        team->n_threads) {
        /* Reset before the release below, which the others acquire before arriving
         * at the next barrier. */
        atomic_store_explicit(&team->bar_arrived, 0, memory_order_relaxed);
        pthread_mutex_lock(&team->bar_lock);
        atomic_store_explicit(&team->bar_gen, gen + 1, memory_order_release);
        pthread_cond_broadcast(&team->bar_cond);
        pthread_mutex_unlock(&team->bar_lock);
        return;
    }
    for (int i = 0; i < BARRIER_SPINS; ++i) {
        if (atomic_load_explicit(&team->bar_gen, memory_order_acquire) != gen) {
            return;
        }
        SPIN_PAUSE();
    }
    pthread_mutex_lock(&team->bar_lock);
    while (atomic_load_explicit(&team->bar_gen, memory_order_acquire) == gen) {
        pthread_cond_wait(&team->bar_cond, &team->bar_lock);
    }
    pthread_mutex_unlock(&team->bar_lock);
}

void bvh__chunk(uint32_t begin, uint32_t end, uint32_t thread, uint32_t n_parts, uint32_t *cb,
                uint32_t *ce) {
    uint64_t n = end - begin;
    *cb = begin + (uint32_t)(n * thread / n_parts);
    *ce = begin + (uint32_t)(n * (thread + 1) / n_parts);
}
