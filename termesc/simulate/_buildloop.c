/* The build phase's step loop, compiled: the same states, step for step, as the Python loop in
 * termesc/simulate/build.py, which is the specification (tests compare the two).
 *
 * Everything lives in int64/float64 buffers that Python owns (numpy arrays, passed through the
 * buffer protocol, so no numpy headers are needed to build this). `advance` runs whole steps
 * until the target is complete, a stop condition holds, the step `until` has been run, or the
 * buffer of random numbers might run short within the next step; then it returns and Python
 * records a frame, reports progress or refills the randoms, and calls again. Events (broken
 * rules, stuck robots) are written as rows of numbers; Python words them.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef int64_t i64;

enum { AWAY = 0, REJOIN = 1, RING = 2, ON = 3, DOWN = 4 };
enum { GROUND = -1, SPLIT = -2 };
/* Why advance returned. */
enum { RUNNING = 0, FINISHED = 1, DEADLOCK = 2, STALLED = 3, STEP_LIMIT = 4, NEED_RANDOM = 5 };
/* Event kinds (rows of EVENT_WIDTH numbers: kind, step, robot, site a, site b, site c, v1, v2). */
enum { EV_OVER_TARGET = 1, EV_SANDWICH = 2, EV_STEP_OF_TWO = 3, EV_DEADLOCK = 4,
       EV_STALLED = 5 };
#define EVENT_WIDTH 8
/* Stuck rows: robot, step, is_on_structure, site or ring position, next site, h here, h next. */
#define STUCK_WIDTH 7

/* Scalars, one int64 each, in this order (build.py's SCALARS names them). */
enum {
    S_STEP, S_BLOCKS_PLACED, S_LAST_ATTACH, S_LAST_STALL_CHECK, S_STOP, S_HEAP_SIZE,
    S_REJOIN_N, S_N_STRUCT, S_N_RING, S_RAND_IDX, S_RAND_LEN, S_EVENTS_TOTAL, S_EVENTS_STORED,
    S_STUCK_TOTAL, S_STUCK_STORED, S_COUNT
};
/* Parameters, one int64 each, in this order (build.py's PARAMETERS names them). */
enum {
    P_SITES, P_ROBOTS, P_CACHE, P_LIMIT, P_STUCK_AFTER, P_STALL_AFTER, P_BLOCKS_EXPECTED,
    P_ENTRY, P_ENTRY_POS, P_TOUR_LEN, P_HAS_MERGES, P_EVENTS_CAP, P_STUCK_CAP, P_COUNT
};

typedef struct {
    /* world */
    const i64 *target, *succ_start, *succ, *pred_start, *pred, *pred_edge, *topo, *opposite;
    const i64 *exit_pos, *only_next, *tour_cell, *has_cum;
    const double *cum, *randoms;
    /* state */
    i64 *sc, *h, *occ, *reserved, *ground_occ, *reported;
    i64 *state, *site, *nxt, *pos, *carrying, *pending, *rejoin, *wait, *trips, *placed;
    i64 *waited, *walked, *order_key, *struct_list, *struct_at, *ring_list, *ring_at;
    i64 *heap_t, *heap_r, *rejoin_q, *events, *stuck;
    /* scratch */
    i64 *order, *loser, *best_at, *touched;
    /* parameters */
    i64 n, k, cache, limit, stuck_after, stall_after, blocks_expected, entry, entry_pos;
    i64 tour_len, has_merges, events_cap, stuck_cap;
} Sim;

/* -- small helpers ------------------------------------------------------------------------ */

static inline i64 iabs(i64 v) { return v < 0 ? -v : v; }

static void event(Sim *s, i64 kind, i64 robot, i64 a, i64 b, i64 c, i64 v1, i64 v2) {
    i64 stored = s->sc[S_EVENTS_STORED];
    s->sc[S_EVENTS_TOTAL] += 1;
    if (stored < s->events_cap) {
        i64 *row = s->events + stored * EVENT_WIDTH;
        row[0] = kind; row[1] = s->sc[S_STEP]; row[2] = robot;
        row[3] = a; row[4] = b; row[5] = c; row[6] = v1; row[7] = v2;
        s->sc[S_EVENTS_STORED] = stored + 1;
    }
}

static void heap_push(Sim *s, i64 t, i64 r) {
    i64 i = s->sc[S_HEAP_SIZE]++;
    while (i > 0) {
        i64 parent = (i - 1) / 2;
        if (s->heap_t[parent] < t || (s->heap_t[parent] == t && s->heap_r[parent] < r)) break;
        s->heap_t[i] = s->heap_t[parent];
        s->heap_r[i] = s->heap_r[parent];
        i = parent;
    }
    s->heap_t[i] = t;
    s->heap_r[i] = r;
}

static i64 heap_pop(Sim *s) {
    i64 top = s->heap_r[0];
    i64 n = --s->sc[S_HEAP_SIZE];
    i64 t = s->heap_t[n], r = s->heap_r[n], i = 0;
    for (;;) {
        i64 child = 2 * i + 1;
        if (child >= n) break;
        if (child + 1 < n && (s->heap_t[child + 1] < s->heap_t[child]
                              || (s->heap_t[child + 1] == s->heap_t[child]
                                  && s->heap_r[child + 1] < s->heap_r[child])))
            child += 1;
        if (t < s->heap_t[child] || (t == s->heap_t[child] && r < s->heap_r[child])) break;
        s->heap_t[i] = s->heap_t[child];
        s->heap_r[i] = s->heap_r[child];
        i = child;
    }
    if (n > 0) { s->heap_t[i] = t; s->heap_r[i] = r; }
    return top;
}

static void list_add(i64 *list, i64 *at, i64 *count, i64 r) {
    at[r] = *count;
    list[(*count)++] = r;
}

static void list_remove(i64 *list, i64 *at, i64 *count, i64 r) {
    i64 i = at[r], last = list[--(*count)];
    list[i] = last;
    at[last] = i;
    at[r] = -1;
}

static int cmp_i64(const void *a, const void *b) {
    i64 x = *(const i64 *)a, y = *(const i64 *)b;
    return (x > y) - (x < y);
}

/* `order` := the robots of `list` by (order_key, robot id). */
static void sorted_snapshot(Sim *s, const i64 *list, i64 count) {
    i64 offset = s->n + 2, k = s->k;
    for (i64 i = 0; i < count; i++) {
        i64 r = list[i];
        s->order[i] = (s->order_key[r] + offset) * k + r;
    }
    qsort(s->order, (size_t)count, sizeof(i64), cmp_i64);
    for (i64 i = 0; i < count; i++) s->order[i] %= k;
}

static i64 choose(Sim *s, i64 site) {
    i64 start = s->succ_start[site], count = s->succ_start[site + 1] - start;
    if (count < 2) return count ? s->succ[start] : GROUND;
    double u = s->randoms[s->sc[S_RAND_IDX]++];
    if (!s->has_cum[site]) return s->succ[start + (i64)(u * (double)count)];
    i64 j = 0;
    while (u >= s->cum[start + j]) j++;
    return s->succ[start + j];
}

/* -- the rule and attachments --------------------------------------------------------------- */

static int rule_holds(Sim *s, i64 x) {
    i64 hx = s->h[x];
    i64 ss = s->succ_start[x], se = s->succ_start[x + 1];
    if (hx >= s->target[x] || (ss == se && hx != 0)) return 0;
    for (i64 j = ss; j < se; j++) {
        i64 y = s->succ[j];
        if (s->h[y] + s->reserved[y] != hx) return 0;
    }
    for (i64 j = s->pred_start[x]; j < s->pred_start[x + 1]; j++) {
        i64 p = s->pred[j];
        i64 hp = s->h[p] + s->reserved[p];
        if (hp != hx + 1 && !(hp == hx && hp == s->target[p])) return 0;
    }
    return 1;
}

static void step_check(Sim *s, i64 robot, i64 site, i64 other, i64 edge, i64 level) {
    i64 hn = s->h[other] + s->reserved[other];
    if (iabs(hn - level) >= 2 && !s->reported[edge]) {
        s->reported[edge] = 1;
        event(s, EV_STEP_OF_TWO, robot, site, other, -1, level, hn);
    }
}

static void attach(Sim *s, i64 robot, i64 x) {
    s->h[x] += 1;
    s->reserved[x] = 0;
    s->carrying[robot] = 0;
    s->placed[robot] += 1;
    s->sc[S_BLOCKS_PLACED] += 1;
    s->sc[S_LAST_ATTACH] = s->sc[S_STEP];
    i64 level = s->h[x];
    if (level > s->target[x]) event(s, EV_OVER_TARGET, robot, x, -1, -1, level, s->target[x]);
    for (int axis = 0; axis < 2; axis++) {
        i64 a = s->opposite[4 * x + 2 * axis], b = s->opposite[4 * x + 2 * axis + 1];
        if (a >= 0 && b >= 0 && s->h[a] >= level && s->h[b] >= level)
            event(s, EV_SANDWICH, robot, a, x, b, level, 0);
    }
    if (s->sc[S_BLOCKS_PLACED] < s->blocks_expected) {
        for (i64 j = s->succ_start[x]; j < s->succ_start[x + 1]; j++)
            step_check(s, robot, x, s->succ[j], j, level);
        for (i64 j = s->pred_start[x]; j < s->pred_start[x + 1]; j++)
            step_check(s, robot, x, s->pred[j], s->pred_edge[j], level);
    }
}

static void wait_one(Sim *s, i64 r) {
    s->waited[r] += 1;
    s->wait[r] += 1;
    if (s->wait[r] != s->stuck_after) return;
    s->sc[S_STUCK_TOTAL] += 1;
    i64 stored = s->sc[S_STUCK_STORED];
    if (stored >= s->stuck_cap) return;
    i64 *row = s->stuck + stored * STUCK_WIDTH;
    row[0] = r;
    row[1] = s->sc[S_STEP];
    if (s->state[r] == ON) {
        i64 here = s->site[r], t = s->nxt[r];
        row[2] = 1; row[3] = here; row[4] = t; row[5] = s->h[here];
        row[6] = t >= 0 ? s->h[t] : 0;
    } else {
        row[2] = 0; row[3] = s->state[r] == RING ? s->pos[r] : s->rejoin[r];
        row[4] = -1; row[5] = 0; row[6] = 0;
    }
    s->sc[S_STUCK_STORED] = stored + 1;
}

/* -- robots ------------------------------------------------------------------------------- */

static void go_away(Sim *s, i64 r, i64 exit_site) {
    s->state[r] = AWAY;
    s->rejoin[r] = s->exit_pos[exit_site];
    heap_push(s, s->sc[S_STEP] + s->cache, r);
    list_remove(s->struct_list, s->struct_at, &s->sc[S_N_STRUCT], r);
}

static int act_structure(Sim *s, i64 r) {
    if (s->state[r] == DOWN) {
        i64 x = s->pending[r];
        attach(s, r, x);
        s->pending[r] = -1;
        go_away(s, r, x);
        s->wait[r] = 0;
        return 1;
    }
    if (s->pending[r] >= 0) {
        attach(s, r, s->pending[r]);
        s->pending[r] = -1;
        s->wait[r] = 0;
        return 1;
    }
    i64 x = s->site[r], t = s->nxt[r];
    int can_attach = s->carrying[r] && rule_holds(s, x);
    if (t == GROUND) {
        s->walked[r] += 1;
        s->wait[r] = 0;
        s->occ[x] = -1;
        if (can_attach) {
            s->state[r] = DOWN;
            s->order_key[r] = -s->n - 1;
            s->pending[r] = x;
            s->reserved[x] = 1;
            s->pos[r] = s->exit_pos[x];
        } else {
            go_away(s, r, x);
        }
        return 1;
    }
    if (s->occ[t] >= 0 || s->reserved[t] || iabs(s->h[t] - s->h[x]) >= 2 || s->loser[r]) {
        wait_one(s, r);
        return 0;
    }
    s->walked[r] += 1;
    s->wait[r] = 0;
    s->occ[x] = -1;
    if (can_attach) {
        s->reserved[x] = 1;
        s->pending[r] = x;
    }
    s->occ[t] = r;
    s->site[r] = t;
    s->order_key[r] = -s->topo[t];
    i64 o = s->only_next[t];
    s->nxt[r] = o != SPLIT ? o : choose(s, t);
    return 1;
}

static int act_ring(Sim *s, i64 r) {
    i64 p = s->pos[r];
    if (p == s->entry_pos) {
        i64 e = s->entry;
        if (s->occ[e] >= 0 || s->reserved[e]) {
            wait_one(s, r);
            return 0;
        }
        s->ground_occ[s->tour_cell[p]] = -1;
        list_remove(s->ring_list, s->ring_at, &s->sc[S_N_RING], r);
        list_add(s->struct_list, s->struct_at, &s->sc[S_N_STRUCT], r);
        s->state[r] = ON;
        s->site[r] = e;
        s->order_key[r] = -s->topo[e];
        s->occ[e] = r;
        s->nxt[r] = choose(s, e);
        s->trips[r] += 1;
    } else {
        i64 q = p + 1 < s->tour_len ? p + 1 : 0;
        i64 cell = s->tour_cell[q];
        if (s->ground_occ[cell] >= 0) {
            wait_one(s, r);
            return 0;
        }
        s->ground_occ[s->tour_cell[p]] = -1;
        s->ground_occ[cell] = r;
        s->pos[r] = q;
        s->order_key[r] -= 1;
    }
    s->walked[r] += 1;
    s->wait[r] = 0;
    return 1;
}

/* Robots that yield this step: where several want the same merge site, the one that has waited
 * longest goes (ties: the lowest id). The result does not depend on the order of the list. */
static void mark_merge_losers(Sim *s) {
    i64 touched = 0, count = s->sc[S_N_STRUCT];
    for (i64 i = 0; i < count; i++) {
        i64 r = s->struct_list[i], t = s->nxt[r];
        if (s->state[r] != ON || s->pending[r] >= 0 || t == GROUND) continue;
        if (s->pred_start[t + 1] - s->pred_start[t] < 2) continue;
        if (iabs(s->h[t] - s->h[s->site[r]]) >= 2) continue;
        i64 other = s->best_at[t];
        if (other < 0) {
            s->best_at[t] = r;
            s->touched[touched++] = t;
        } else if (s->wait[r] > s->wait[other] || (s->wait[r] == s->wait[other] && r < other)) {
            s->loser[other] = 1;
            s->best_at[t] = r;
        } else {
            s->loser[r] = 1;
        }
    }
    for (i64 i = 0; i < touched; i++) s->best_at[s->touched[i]] = -1;
}

/* One whole step (the phases of build.py's loop body, and its checks). */
static void one_step(Sim *s) {
    i64 *sc = s->sc;
    sc[S_STEP] += 1;
    int changed = 0;
    i64 n_struct = sc[S_N_STRUCT];
    if (n_struct > 1) {
        if (s->has_merges) mark_merge_losers(s);
        sorted_snapshot(s, s->struct_list, n_struct);
        for (i64 i = 0; i < n_struct; i++)
            if (act_structure(s, s->order[i])) changed = 1;
        for (i64 r = 0; r < s->k; r++) s->loser[r] = 0;
    } else if (n_struct == 1) {
        changed = act_structure(s, s->struct_list[0]);
    }
    i64 n_ring = sc[S_N_RING];
    if (n_ring > 1) {
        sorted_snapshot(s, s->ring_list, n_ring);
        for (i64 i = 0; i < n_ring; i++)
            if (act_ring(s, s->order[i])) changed = 1;
    } else if (n_ring == 1) {
        if (act_ring(s, s->ring_list[0])) changed = 1;
    }
    while (sc[S_HEAP_SIZE] > 0 && s->heap_t[0] <= sc[S_STEP])
        s->rejoin_q[sc[S_REJOIN_N]++] = heap_pop(s);
    if (sc[S_REJOIN_N] > 0) {
        i64 still = 0;
        for (i64 i = 0; i < sc[S_REJOIN_N]; i++) {
            i64 r = s->rejoin_q[i];
            i64 cell = s->tour_cell[s->rejoin[r]];
            if (s->ground_occ[cell] >= 0) {
                wait_one(s, r);
                s->rejoin_q[still++] = r;
                continue;
            }
            s->ground_occ[cell] = r;
            s->state[r] = RING;
            s->carrying[r] = 1;
            s->pos[r] = s->rejoin[r];
            s->order_key[r] = ((s->entry_pos - s->pos[r]) % s->tour_len + s->tour_len)
                              % s->tour_len;
            list_add(s->ring_list, s->ring_at, &sc[S_N_RING], r);
            s->wait[r] = 0;
            changed = 1;
        }
        sc[S_REJOIN_N] = still;
        for (i64 i = 0; i < still; i++) s->state[s->rejoin_q[i]] = REJOIN;
    }
    if (!changed && sc[S_HEAP_SIZE] == 0) {
        sc[S_STOP] = DEADLOCK;
        event(s, EV_DEADLOCK, -1, -1, -1, -1, sc[S_BLOCKS_PLACED], 0);
        return;
    }
    i64 since = sc[S_LAST_ATTACH] > sc[S_LAST_STALL_CHECK] ? sc[S_LAST_ATTACH]
                                                           : sc[S_LAST_STALL_CHECK];
    if (sc[S_STEP] - since > s->stall_after) {
        sc[S_LAST_STALL_CHECK] = sc[S_STEP];
        for (i64 i = 0; i < sc[S_N_STRUCT]; i++)
            if (s->pending[s->struct_list[i]] >= 0) return;
        for (i64 x = 0; x < s->n; x++)
            if (s->h[x] < s->target[x] && !s->reserved[x] && rule_holds(s, x)) return;
        sc[S_STOP] = STALLED;
        event(s, EV_STALLED, -1, -1, -1, -1, sc[S_BLOCKS_PLACED], 0);
    }
}

/* Steps until a stop, the step `until`, or randoms that might run short (see the header). */
static i64 run_until(Sim *s, i64 until) {
    i64 *sc = s->sc;
    for (;;) {
        if (sc[S_STOP] != RUNNING) return sc[S_STOP];
        if (sc[S_BLOCKS_PLACED] >= s->blocks_expected) {
            sc[S_STOP] = FINISHED;
            return FINISHED;
        }
        if (sc[S_STEP] >= s->limit) {
            sc[S_STOP] = STEP_LIMIT;
            return STEP_LIMIT;
        }
        if (sc[S_STEP] >= until) return RUNNING;
        if (sc[S_N_STRUCT] == 0 && sc[S_N_RING] == 0 && sc[S_REJOIN_N] == 0
                && sc[S_HEAP_SIZE] > 0) {
            /* everyone is away at the cache: jump to the step before the next arrival */
            i64 jump_to = s->heap_t[0] - 1;
            if (jump_to > s->limit) jump_to = s->limit;
            if (jump_to > until) jump_to = until;
            if (jump_to > sc[S_STEP]) sc[S_STEP] = jump_to;
            if (sc[S_STEP] >= s->limit || sc[S_STEP] >= until) continue;
        }
        if (sc[S_RAND_LEN] - sc[S_RAND_IDX] < s->k) return NEED_RANDOM;
        one_step(s);
    }
}

/* -- the Python entry point --------------------------------------------------------------- */

#define N_BUFFERS 43

static PyObject *advance(PyObject *self, PyObject *args) {
    PyObject *buffers, *params_obj;
    long long until;
    if (!PyArg_ParseTuple(args, "OOL", &buffers, &params_obj, &until)) return NULL;
    if (!PyTuple_Check(buffers) || PyTuple_GET_SIZE(buffers) != N_BUFFERS) {
        PyErr_Format(PyExc_ValueError, "expected a tuple of %d buffers", N_BUFFERS);
        return NULL;
    }
    Py_buffer views[N_BUFFERS + 1];
    int got = 0;
    void *ptr[N_BUFFERS + 1];
    PyObject *result = NULL;
    for (int i = 0; i <= N_BUFFERS; i++) {
        PyObject *item = i < N_BUFFERS ? PyTuple_GET_ITEM(buffers, i) : params_obj;
        if (PyObject_GetBuffer(item, &views[i], PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) < 0)
            goto done;
        got = i + 1;
        if (views[i].itemsize != 8) {
            PyErr_Format(PyExc_ValueError, "buffer %d: items of 8 bytes expected", i);
            goto done;
        }
        ptr[i] = views[i].buf;
    }
    {
        const i64 *prm = (const i64 *)ptr[N_BUFFERS];
        if (views[N_BUFFERS].len < (Py_ssize_t)(P_COUNT * sizeof(i64))) {
            PyErr_SetString(PyExc_ValueError, "too few parameters");
            goto done;
        }
        Sim s;
        int b = 0;
        s.target = ptr[b++]; s.succ_start = ptr[b++]; s.succ = ptr[b++];
        s.pred_start = ptr[b++]; s.pred = ptr[b++]; s.pred_edge = ptr[b++];
        s.topo = ptr[b++]; s.opposite = ptr[b++]; s.exit_pos = ptr[b++];
        s.only_next = ptr[b++]; s.tour_cell = ptr[b++]; s.has_cum = ptr[b++];
        s.cum = ptr[b++]; s.randoms = ptr[b++];
        s.sc = ptr[b++]; s.h = ptr[b++]; s.occ = ptr[b++]; s.reserved = ptr[b++];
        s.ground_occ = ptr[b++]; s.reported = ptr[b++];
        s.state = ptr[b++]; s.site = ptr[b++]; s.nxt = ptr[b++]; s.pos = ptr[b++];
        s.carrying = ptr[b++]; s.pending = ptr[b++]; s.rejoin = ptr[b++]; s.wait = ptr[b++];
        s.trips = ptr[b++]; s.placed = ptr[b++]; s.waited = ptr[b++]; s.walked = ptr[b++];
        s.order_key = ptr[b++]; s.struct_list = ptr[b++]; s.struct_at = ptr[b++];
        s.ring_list = ptr[b++]; s.ring_at = ptr[b++];
        s.heap_t = ptr[b++]; s.heap_r = ptr[b++]; s.rejoin_q = ptr[b++];
        s.events = ptr[b++]; s.stuck = ptr[b++];
        /* scratch, one buffer of 3 k + n: order, loser, touched, best_at */
        i64 *scratch = ptr[b++];
        s.n = prm[P_SITES]; s.k = prm[P_ROBOTS]; s.cache = prm[P_CACHE];
        s.limit = prm[P_LIMIT]; s.stuck_after = prm[P_STUCK_AFTER];
        s.stall_after = prm[P_STALL_AFTER]; s.blocks_expected = prm[P_BLOCKS_EXPECTED];
        s.entry = prm[P_ENTRY]; s.entry_pos = prm[P_ENTRY_POS]; s.tour_len = prm[P_TOUR_LEN];
        s.has_merges = prm[P_HAS_MERGES]; s.events_cap = prm[P_EVENTS_CAP];
        s.stuck_cap = prm[P_STUCK_CAP];
        if (views[b - 1].len < (Py_ssize_t)((3 * s.k + s.n) * sizeof(i64))
                || views[14].len < (Py_ssize_t)(S_COUNT * sizeof(i64))) {
            PyErr_SetString(PyExc_ValueError, "scratch or scalar buffer too small");
            goto done;
        }
        s.order = scratch;
        s.loser = scratch + s.k;
        s.touched = scratch + 2 * s.k;
        s.best_at = scratch + 3 * s.k;
        i64 status;
        Py_BEGIN_ALLOW_THREADS
        status = run_until(&s, (i64)until);
        Py_END_ALLOW_THREADS
        result = PyLong_FromLongLong((long long)status);
    }
done:
    for (int i = 0; i < got; i++) PyBuffer_Release(&views[i]);
    return result;
}

/* Three int64 buffers from the arguments (offsets, targets, output): 0, or -1 with an
 * exception set and nothing held. */
static int three_buffers(PyObject *args, Py_buffer vs[3]) {
    PyObject *items[3];
    if (!PyArg_ParseTuple(args, "OOO", &items[0], &items[1], &items[2])) return -1;
    for (int i = 0; i < 3; i++) {
        int held = i;
        if (PyObject_GetBuffer(items[i], &vs[i], PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) == 0) {
            held = i + 1;
            if (vs[i].itemsize == 8) continue;
            PyErr_SetString(PyExc_ValueError, "items of 8 bytes expected");
        }
        for (int j = 0; j < held; j++) PyBuffer_Release(&vs[j]);
        return -1;
    }
    return 0;
}

/* Shortest distances with unit steps from sources that start at distances of their own:
 * dist[v] >= 0 marks a source at that distance, -1 a node still to reach. Sources are taken in
 * order of their distance and merged with the breadth-first queue, which keeps its distances
 * in order, so each node is settled once: O(nodes + edges) after sorting the sources. */
static PyObject *distances(PyObject *self, PyObject *args) {
    Py_buffer vs[3];
    PyObject *result = NULL;
    if (three_buffers(args, vs) < 0) return NULL;
    {
        const i64 *start = vs[0].buf, *adj = vs[1].buf;
        i64 *dist = vs[2].buf;
        i64 n = (i64)(vs[2].len / 8);
        if ((i64)(vs[0].len / 8) != n + 1) {
            PyErr_SetString(PyExc_ValueError, "offsets must have one entry more than nodes");
            goto out;
        }
        i64 *sources = malloc((size_t)(n > 0 ? n : 1) * sizeof(i64));
        i64 *queue = malloc((size_t)(n > 0 ? n : 1) * sizeof(i64));
        if (!sources || !queue) {
            free(sources); free(queue);
            PyErr_NoMemory();
            goto out;
        }
        i64 ns = 0, head = 0, tail = 0, next_source = 0;
        for (i64 v = 0; v < n; v++)
            if (dist[v] >= 0) sources[ns++] = dist[v] * (n + 1) + v;
        qsort(sources, (size_t)ns, sizeof(i64), cmp_i64);
        for (i64 i = 0; i < ns; i++) sources[i] %= (n + 1);
        /* a source's own distance may be improved by the queue: settle by value on pop */
        i64 *best = dist;
        char *done = calloc((size_t)(n > 0 ? n : 1), 1);
        if (!done) { free(sources); free(queue); PyErr_NoMemory(); goto out; }
        Py_BEGIN_ALLOW_THREADS
        for (;;) {
            i64 v;
            if (head < tail && (next_source >= ns
                                || best[queue[head]] <= best[sources[next_source]])) {
                v = queue[head++];
            } else if (next_source < ns) {
                v = sources[next_source++];
            } else {
                break;
            }
            if (done[v]) continue;
            done[v] = 1;
            for (i64 j = start[v]; j < start[v + 1]; j++) {
                i64 w = adj[j];
                if (done[w]) continue;
                if (best[w] < 0 || best[v] + 1 < best[w]) {
                    best[w] = best[v] + 1;
                    /* pops come in order of distance, so a node is improved (and queued) at
                     * most once: the queue never holds more than n nodes */
                    queue[tail++] = w;
                }
            }
        }
        Py_END_ALLOW_THREADS
        free(done); free(sources); free(queue);
        Py_INCREF(Py_None);
        result = Py_None;
    }
out:
    for (int i = 0; i < 3; i++) PyBuffer_Release(&vs[i]);
    return result;
}

/* Kahn's topological order, exactly as the Python loop in world.py takes it: the sources in
 * index order, then each site when its last predecessor is taken (first in, first out).
 * Writes the order and returns how many sites it holds (fewer than n: a cycle). */
static PyObject *topological_order(PyObject *self, PyObject *args) {
    Py_buffer vs[3];
    PyObject *result = NULL;
    if (three_buffers(args, vs) < 0) return NULL;
    {
        const i64 *start = vs[0].buf, *succ = vs[1].buf;
        i64 *order = vs[2].buf;
        i64 n = (i64)(vs[2].len / 8), edges = (i64)(vs[1].len / 8);
        if ((i64)(vs[0].len / 8) != n + 1) {
            PyErr_SetString(PyExc_ValueError, "offsets must have one entry more than sites");
            goto fail;
        }
        i64 *indegree = calloc((size_t)(n > 0 ? n : 1), sizeof(i64));
        if (!indegree) { PyErr_NoMemory(); goto fail; }
        i64 head = 0, tail = 0;
        Py_BEGIN_ALLOW_THREADS
        for (i64 j = 0; j < edges; j++) indegree[succ[j]] += 1;
        for (i64 v = 0; v < n; v++)
            if (indegree[v] == 0) order[tail++] = v;
        while (head < tail) {
            i64 v = order[head++];
            for (i64 j = start[v]; j < start[v + 1]; j++)
                if (--indegree[succ[j]] == 0) order[tail++] = succ[j];
        }
        Py_END_ALLOW_THREADS
        free(indegree);
        result = PyLong_FromLongLong((long long)tail);
    }
fail:
    for (int i = 0; i < 3; i++) PyBuffer_Release(&vs[i]);
    return result;
}

static PyMethodDef methods[] = {
    {"advance", advance, METH_VARARGS,
     "advance(buffers, parameters, until) -> status: run build steps (see build.py)."},
    {"distances", distances, METH_VARARGS,
     "distances(offsets, targets, dist): shortest unit-step distances, in place."},
    {"topological_order", topological_order, METH_VARARGS,
     "topological_order(offsets, successors, order) -> count: Kahn's order, first in first out."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_buildloop",
    "The build phase's step loop, compiled (termesc.simulate.build is its specification).",
    -1, methods,
};

PyMODINIT_FUNC PyInit__buildloop(void) { return PyModule_Create(&module); }
