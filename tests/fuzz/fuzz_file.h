/* SPDX-License-Identifier: MIT */
/* The readers under fuzzing take a path: each input is written to one
 * temporary file (made once per process) and read back through it. */
#ifndef SMAMID_FUZZ_FILE_H
#define SMAMID_FUZZ_FILE_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

static char fuzz_path[64];

static void fuzz_file_remove(void)
{
    unlink(fuzz_path);
}

static const char *fuzz_file(const uint8_t *data, size_t size)
{
    char *path = fuzz_path;
    FILE *f;

    if (path[0] == '\0') {
        int fd;

        snprintf(path, sizeof(fuzz_path), "/tmp/smamid-fuzz.XXXXXX");
        fd = mkstemp(path);
        if (fd < 0)
            abort();
        close(fd);
        atexit(fuzz_file_remove);
    }
    f = fopen(path, "wb");
    if (f == NULL || fwrite(data, 1, size, f) != size || fclose(f) != 0)
        abort();
    return path;
}

#endif
