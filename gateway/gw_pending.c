/* SPDX-License-Identifier: MIT */
#include "gw_pending.h"

#include <stdlib.h>
#include <string.h>

#include "host_log.h"

void gw_pending_init(struct gw_pending *q, size_t max)
{
    memset(q, 0, sizeof(*q));
    q->tail = &q->head;
    q->max = max;
}

/* What a call is worth keeping: the most precious of its messages' kinds
 * (alarms first, raw last); a call with unit state only, like an alarm. */
static int rank(const struct gw_put *msgs, int n)
{
    int r = n > 0 ? GW_KIND_RAW : GW_KIND_ALARM, i;

    for (i = 0; i < n; i++)
        if (msgs[i].kind < r)
            r = msgs[i].kind;
    return r;
}

size_t gw_pending_size(const struct gw_put *msgs, int n, const char *unit,
                       const struct gw_unit_persist *state)
{
    size_t bytes = sizeof(struct gw_pending_call) + (size_t)n * sizeof(struct gw_put);
    int i;

    for (i = 0; i < n; i++)
        bytes += strlen(msgs[i].topic) + 1 + msgs[i].len;
    if (unit != NULL) {
        bytes += strlen(unit) + 1;
        if (state->noise != NULL)
            bytes += state->noise_len;
    }
    return bytes;
}

/* In place of a call dropped for room: its unit state alone, NULL when
 * memory runs out (the state then waits for the unit's next call). */
static struct gw_pending_call *state_only(const struct gw_pending_call *p)
{
    struct gw_pending_call *keep = malloc(sizeof(*keep) + strlen(p->unit) + 1);

    if (keep == NULL)
        return NULL;
    keep->n = 0;
    keep->msgs = (struct gw_put *)(keep + 1);
    keep->unit = strcpy((char *)(keep + 1), p->unit);
    keep->state = p->state;
    keep->state.noise = NULL; /* it went with p: written again later */
    keep->next = p->next;
    keep->bytes = sizeof(*keep) + strlen(p->unit) + 1;
    return keep;
}

/* Drop calls to fit `bytes` more within max: raw first, then status, then
 * results, oldest first, none worth more than the newcomer (rank r_new). */
static int make_room(struct gw_pending *q, size_t bytes, int r_new)
{
    int r;

    for (r = GW_KIND_RAW; r >= GW_KIND_RESULT && r >= r_new; r--) {
        struct gw_pending_call **pp = &q->head, *p;

        while ((p = *pp) != NULL && q->bytes + bytes > q->max) {
            struct gw_pending_call *keep = NULL;
            int i;

            if (rank(p->msgs, p->n) != r) {
                pp = &p->next;
                continue;
            }
            if (p->unit != NULL && (keep = state_only(p)) == NULL) {
                pp = &p->next; /* its state cannot be kept apart: the call stays */
                continue;
            }
            for (i = 0; i < p->n; i++)
                q->dropped[p->msgs[i].kind]++;
            q->bytes -= p->bytes;
            if (keep != NULL) {
                q->bytes += keep->bytes;
                *pp = keep;
                pp = &keep->next;
            } else {
                *pp = p->next;
            }
            free(p);
        }
        q->tail = &q->head;
        while (*q->tail != NULL)
            q->tail = &(*q->tail)->next;
        if (q->bytes + bytes <= q->max)
            return 0;
    }
    return q->bytes + bytes <= q->max ? 0 : -1;
}

int gw_pending_add(struct gw_pending *q, const struct gw_put *msgs, int n, const char *unit,
                   const struct gw_unit_persist *state)
{
    size_t bytes = gw_pending_size(msgs, n, unit, state);
    size_t noise_len = unit != NULL && state->noise != NULL ? state->noise_len : 0;
    struct gw_pending_call *p;
    char *at;
    int i;

    if (q->bytes + bytes > q->max && make_room(q, bytes, rank(msgs, n)) != 0)
        return -1;
    p = malloc(bytes);
    if (p == NULL) {
        host_log(LOG_ERR, "store: out of memory for %d message(s)", n);
        return -1;
    }
    p->next = NULL;
    p->bytes = bytes;
    p->n = n;
    p->msgs = (struct gw_put *)(p + 1);
    at = (char *)(p->msgs + n);
    for (i = 0; i < n; i++) {
        size_t tl = strlen(msgs[i].topic) + 1;

        p->msgs[i] = msgs[i];
        p->msgs[i].topic = memcpy(at, msgs[i].topic, tl);
        at += tl;
        p->msgs[i].payload = msgs[i].len > 0 ? memcpy(at, msgs[i].payload, msgs[i].len) : at;
        at += msgs[i].len;
    }
    p->unit = NULL;
    if (unit != NULL) {
        p->unit = strcpy(at, unit);
        at += strlen(unit) + 1;
        p->state = *state;
        if (noise_len > 0)
            p->state.noise = memcpy(at, state->noise, noise_len);
    }
    *q->tail = p;
    q->tail = &p->next;
    q->bytes += bytes;
    return 0;
}

void gw_pending_take(struct gw_pending *q, const struct gw_pending_call *stop)
{
    while (q->head != stop) {
        struct gw_pending_call *p = q->head;

        q->head = p->next;
        q->bytes -= p->bytes;
        free(p);
    }
    if (q->head == NULL)
        q->tail = &q->head;
}
