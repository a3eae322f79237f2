/* SPDX-License-Identifier: MIT */
/* The ingest's local journal (docs/centre.md, The journal): each message is
 * appended and fdatasync'ed before it is acknowledged to the broker, then
 * drained into PostgreSQL many to a transaction, each transaction recording
 * how far into the journal it reached (ct_db_batch_end). A message is thus
 * durable before the broker forgets it, as with a commit per message, at the
 * cost of one fdatasync instead of one commit: paho acknowledges when the
 * message callback returns, so no batching inside the callback could keep
 * that promise, and this one does.
 *
 * The file: a header (magic, generation), then records, each its length,
 * its CRC-32 and its body (arrival time, topic, payload), then zeros laid
 * ahead (a length of 0 ends the records). A record cut by a
 * crash before its fdatasync was never acknowledged (the broker sends it
 * again): its CRC fails and the file is cut back to the record before. Once
 * all of it is in the database the file starts again, empty, in the next
 * generation. */
#ifndef CT_JOURNAL_H
#define CT_JOURNAL_H

#include <stddef.h>
#include <stdint.h>

#define CT_JOURNAL_HEADER 16
/* the largest record: a topic and a payload of up to this (MQTT's own limit
 * is 256 MB; a smamid message is a few kB) */
#define CT_JOURNAL_MAX_BODY (16u << 20)
/* zeros laid ahead of the records, this much at a time */
#define CT_JOURNAL_AHEAD (4u << 20)

struct ct_journal {
    int fd;
    uint64_t gen;  /* this file's generation */
    uint64_t end;  /* the offset after the last whole record */
    uint64_t alloc; /* the file's size: zeros from end to it */
    char path[700];
};

/* One record read back */
struct ct_journal_rec {
    int64_t arrival_ms;
    const char *topic;   /* NUL-terminated, inside body */
    const char *payload; /* payload_len bytes, inside body */
    size_t payload_len;
    uint64_t end;        /* the offset after it */
};

/* Open (or create, in generation first_gen) the journal at path. 0, or -1
 * with err. */
int ct_journal_open(struct ct_journal *j, const char *path, uint64_t first_gen, char *err,
                    size_t n);
void ct_journal_close(struct ct_journal *j);

/* Append one message and fdatasync it: 0 with *ret_end the offset after it,
 * or -1 with err (nothing counted as written: the caller does not
 * acknowledge). A failed write is cut back off the file. */
int ct_journal_append(struct ct_journal *j, int64_t arrival_ms, const char *topic,
                      const char *payload, size_t len, uint64_t *ret_end, char *err, size_t n);

/* Call fn for each whole record in [from, limit) (from a record boundary:
 * the header's end, or an end a record gave); fn returning non-zero stops.
 * With cut (at start, limit UINT64_MAX), a torn or corrupt tail is cut off
 * the file, said in err and 1 returned, and end set to the last whole
 * record's; without, it is an error. 0, 1, or -1 with err. */
int ct_journal_read(struct ct_journal *j, uint64_t from, uint64_t limit, int cut,
                    int (*fn)(void *ctx, const struct ct_journal_rec *r), void *ctx, char *err,
                    size_t n);

/* Everything in the file is in the database: empty it, into the next
 * generation. 0, or -1 with err: then append nothing until a restart
 * succeeds (the file may be emptied with its old generation's header). */
int ct_journal_restart(struct ct_journal *j, char *err, size_t n);

#endif
