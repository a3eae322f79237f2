/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "ct_journal.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "smamid/crc.h"

static const char magic[8] = {'S', 'M', 'J', 'O', 'U', 'R', 'N', '1'};

static void put_u32(unsigned char *p, uint32_t v)
{
    int i;

    for (i = 0; i < 4; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static void put_u64(unsigned char *p, uint64_t v)
{
    int i;

    for (i = 0; i < 8; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static uint32_t get_u32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t get_u64(const unsigned char *p)
{
    return (uint64_t)get_u32(p) | (uint64_t)get_u32(p + 4) << 32;
}

/* all of len at off, or -1 (errno; 0 at the end of the file) */
static int pread_all(int fd, void *buf, size_t len, uint64_t off)
{
    size_t got = 0;

    while (got < len) {
        ssize_t r = pread(fd, (char *)buf + got, len - got, (off_t)(off + got));

        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0) {
            if (r == 0)
                errno = 0;
            return -1;
        }
        got += (size_t)r;
    }
    return 0;
}

/* Reads through a window of the file: a record is one copy, not two system
 * calls. */
#define WINDOW (256u << 10)
struct window {
    unsigned char *buf;
    size_t cap, len;
    uint64_t off;
};

/* len bytes at off, or NULL (errno set; 0 at the end of the file) */
static const unsigned char *window_at(int fd, struct window *w, uint64_t off, size_t len)
{
    size_t want = len > WINDOW ? len : WINDOW, got = 0;

    if (w->buf != NULL && off >= w->off && off + len <= w->off + w->len)
        return w->buf + (off - w->off);
    if (want > w->cap) {
        unsigned char *b = realloc(w->buf, want);

        if (b == NULL) {
            errno = ENOMEM;
            return NULL;
        }
        w->buf = b;
        w->cap = want;
    }
    w->off = off;
    w->len = 0;
    while (got < want) {
        ssize_t r = pread(fd, w->buf + got, want - got, (off_t)(off + got));

        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0)
            return NULL;
        if (r == 0)
            break;
        got += (size_t)r;
    }
    w->len = got;
    if (got < len) {
        errno = 0;
        return NULL;
    }
    return w->buf;
}

static int pwrite_all(int fd, const void *buf, size_t len, uint64_t off)
{
    size_t done = 0;

    while (done < len) {
        ssize_t r = pwrite(fd, (const char *)buf + done, len - done, (off_t)(off + done));

        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0)
            return -1;
        done += (size_t)r;
    }
    return 0;
}

static const unsigned char zeros[64 << 10];

/* Zeros from the file's end to at least need, in CT_JOURNAL_AHEAD steps */
static int extend(struct ct_journal *j, uint64_t need)
{
    uint64_t to = j->alloc;

    while (to < need)
        to += CT_JOURNAL_AHEAD;
    while (j->alloc < to) {
        size_t k = to - j->alloc < sizeof(zeros) ? (size_t)(to - j->alloc) : sizeof(zeros);

        if (pwrite_all(j->fd, zeros, k, j->alloc) != 0)
            return -1;
        j->alloc += k;
    }
    return 0;
}

static int write_header(struct ct_journal *j, char *err, size_t n)
{
    unsigned char h[CT_JOURNAL_HEADER];

    memcpy(h, magic, sizeof(magic));
    put_u64(h + 8, j->gen);
    if (pwrite_all(j->fd, h, sizeof(h), 0) != 0 || fdatasync(j->fd) != 0) {
        snprintf(err, n, "journal %s: %s", j->path, strerror(errno));
        return -1;
    }
    j->end = CT_JOURNAL_HEADER;
    if (j->alloc < CT_JOURNAL_HEADER)
        j->alloc = CT_JOURNAL_HEADER;
    return 0;
}

int ct_journal_open(struct ct_journal *j, const char *path, uint64_t first_gen, char *err,
                    size_t n)
{
    unsigned char h[CT_JOURNAL_HEADER];
    struct stat st;

    memset(j, 0, sizeof(*j));
    snprintf(j->path, sizeof(j->path), "%s", path);
    j->fd = open(path, O_RDWR | O_CREAT | O_CLOEXEC, 0600);
    if (j->fd < 0 || fstat(j->fd, &st) != 0) {
        snprintf(err, n, "journal %s: %s", path, strerror(errno));
        if (j->fd >= 0)
            close(j->fd);
        j->fd = -1;
        return -1;
    }
    if (st.st_size < CT_JOURNAL_HEADER) {
        /* new, or cut in its header by a crash as it was started: nothing in
         * it was ever acknowledged */
        j->gen = first_gen;
        if (ftruncate(j->fd, 0) != 0 || write_header(j, err, n) != 0) {
            if (err[0] == '\0')
                snprintf(err, n, "journal %s: %s", path, strerror(errno));
            ct_journal_close(j);
            return -1;
        }
        return 0;
    }
    if (pread_all(j->fd, h, sizeof(h), 0) != 0 || memcmp(h, magic, sizeof(magic)) != 0) {
        snprintf(err, n, "journal %s: not a smamid-centre journal (move it away to start a new one)",
                 path);
        ct_journal_close(j);
        return -1;
    }
    j->gen = get_u64(h + 8);
    /* until ct_journal_read finds the last whole record */
    j->end = j->alloc = (uint64_t)st.st_size;
    return 0;
}

void ct_journal_close(struct ct_journal *j)
{
    if (j->fd >= 0)
        close(j->fd);
    j->fd = -1;
}

int ct_journal_append(struct ct_journal *j, int64_t arrival_ms, const char *topic,
                      const char *payload, size_t len, uint64_t *ret_end, char *err, size_t n)
{
    size_t tlen = strlen(topic), body = 8 + 2 + tlen + 1 + len;
    unsigned char *buf;
    int rc = -1;

    if (tlen > 65535 || body > CT_JOURNAL_MAX_BODY) {
        snprintf(err, n, "journal: a message of %zu bytes on a topic of %zu: too large", len, tlen);
        return -1;
    }
    buf = malloc(8 + body);
    if (buf == NULL) {
        snprintf(err, n, "journal: out of memory");
        return -1;
    }
    put_u64(buf + 8, (uint64_t)arrival_ms);
    buf[16] = (unsigned char)tlen;
    buf[17] = (unsigned char)(tlen >> 8);
    memcpy(buf + 18, topic, tlen + 1);
    memcpy(buf + 18 + tlen + 1, payload, len);
    put_u32(buf, (uint32_t)body);
    put_u32(buf + 4, smamid_crc32(buf + 8, body));
    /* Records are written over zeros laid ahead of them: an fdatasync of a
     * write within the file's size flushes the data alone, where one that
     * grows the file flushes its size too (150 against 91 µs here). */
    if (j->end + 8 + body > j->alloc && extend(j, j->end + 8 + body) != 0) {
        snprintf(err, n, "journal %s: %s", j->path, strerror(errno));
    } else if (pwrite_all(j->fd, buf, 8 + body, j->end) == 0 && fdatasync(j->fd) == 0) {
        j->end += 8 + body;
        *ret_end = j->end;
        rc = 0;
    } else {
        snprintf(err, n, "journal %s: %s", j->path, strerror(errno));
        /* what was written of it must not be read back as a record after
         * the next one */
        if (pwrite_all(j->fd, zeros, 8, j->end) != 0)
            rc = -1;
    }
    free(buf);
    return rc;
}

enum { REC_READ, REC_END, REC_TORN, REC_ERROR };

/* The record at off, before limit: REC_READ (r filled, its payload copied
 * NUL-terminated into *buf for its reader, libpq or cJSON), REC_END (the
 * zeros ahead of the records, ct_journal_append), REC_TORN (a record cut
 * or corrupt) or REC_ERROR (errno). */
static int read_record(struct ct_journal *j, struct window *w, uint64_t off, uint64_t limit,
                       char **buf, size_t *cap, struct ct_journal_rec *r)
{
    const unsigned char *p = window_at(j->fd, w, off, 8);
    uint32_t blen;
    size_t tlen;

    if (p == NULL)
        return errno == 0 ? REC_TORN : REC_ERROR;
    blen = get_u32(p);
    if (blen == 0 && get_u32(p + 4) == 0)
        return REC_END;
    if (blen < 11 || blen > CT_JOURNAL_MAX_BODY || off + 8 + blen > limit)
        return REC_TORN;
    p = window_at(j->fd, w, off, 8 + (size_t)blen);
    if (p == NULL)
        return errno == 0 ? REC_TORN : REC_ERROR;
    tlen = (size_t)p[16] | (size_t)p[17] << 8;
    if (smamid_crc32(p + 8, blen) != get_u32(p + 4) || 10 + tlen + 1 > blen ||
        p[18 + tlen] != '\0')
        return REC_TORN;
    r->payload_len = blen - 10 - tlen - 1;
    if (*cap < r->payload_len + 1) {
        char *b = realloc(*buf, r->payload_len + 1);

        if (b == NULL) {
            errno = ENOMEM;
            return REC_ERROR;
        }
        *buf = b;
        *cap = r->payload_len + 1;
    }
    memcpy(*buf, p + 18 + tlen + 1, r->payload_len);
    (*buf)[r->payload_len] = '\0';
    r->arrival_ms = (int64_t)get_u64(p + 8);
    r->topic = (const char *)p + 18;
    r->payload = *buf;
    r->end = off + 8 + blen;
    return REC_READ;
}

/* Where a read that was not stopped by its callback ended, at off (torn:
 * at a record cut or corrupt). With cut, that is the journal's end, a torn
 * tail cut off: 1 (said in err); without, a torn record is the disk's
 * fault, -1. */
static int read_end(struct ct_journal *j, uint64_t off, int torn, int cut, off_t size, char *err,
                    size_t n)
{
    if (!torn) {
        if (cut) {
            j->end = off;
            j->alloc = (uint64_t)size;
        }
        return 0;
    }
    if (!cut) {
        /* within what was appended and synced: the disk, not a crash */
        snprintf(err, n, "journal %s: a corrupt record at %llu", j->path,
                 (unsigned long long)off);
        return -1;
    }
    snprintf(err, n, "journal %s: cut back from %lld to %llu bytes (a record a crash cut before "
             "it was acknowledged)", j->path, (long long)size, (unsigned long long)off);
    if (ftruncate(j->fd, (off_t)off) != 0 || fdatasync(j->fd) != 0) {
        snprintf(err, n, "journal %s: %s", j->path, strerror(errno));
        return -1;
    }
    j->end = j->alloc = off;
    return 1;
}

int ct_journal_read(struct ct_journal *j, uint64_t from, uint64_t limit, int cut,
                    int (*fn)(void *ctx, const struct ct_journal_rec *r), void *ctx, char *err,
                    size_t n)
{
    struct window w = {NULL, 0, 0, 0};
    struct stat st;
    uint64_t off = from < CT_JOURNAL_HEADER ? CT_JOURNAL_HEADER : from;
    char *payload = NULL;
    size_t payload_cap = 0;
    int got = REC_END;

    if (fstat(j->fd, &st) != 0) {
        snprintf(err, n, "journal %s: %s", j->path, strerror(errno));
        return -1;
    }
    if (limit > (uint64_t)st.st_size)
        limit = (uint64_t)st.st_size;
    while (off < limit) {
        struct ct_journal_rec r;

        got = read_record(j, &w, off, limit, &payload, &payload_cap, &r);
        if (got != REC_READ)
            break;
        off = r.end;
        if (fn != NULL && fn(ctx, &r) != 0) {
            free(w.buf);
            free(payload);
            return 0;
        }
    }
    free(w.buf);
    free(payload);
    if (got == REC_ERROR) {
        snprintf(err, n, "journal %s: %s", j->path, strerror(errno));
        return -1;
    }
    return read_end(j, off, got == REC_TORN, cut, st.st_size, err, n);
}

int ct_journal_restart(struct ct_journal *j, char *err, size_t n)
{
    uint64_t was = j->gen;

    if (ftruncate(j->fd, CT_JOURNAL_HEADER) != 0) {
        snprintf(err, n, "journal %s: %s", j->path, strerror(errno));
        return -1;
    }
    /* the file is its header alone now, whatever comes next */
    j->end = j->alloc = CT_JOURNAL_HEADER;
    j->gen = was + 1;
    if (write_header(j, err, n) != 0) {
        /* its header may still say the old generation: nothing is written
         * after it until a restart succeeds (the caller waits), so neither
         * reading of it loses a record */
        j->gen = was;
        return -1;
    }
    return 0;
}
