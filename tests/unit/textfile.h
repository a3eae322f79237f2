/* SPDX-License-Identifier: MIT */
/* A text written to a new file, for the file readers under test (a
 * recording, a configuration, a calibration): mkstemp's PREFIX.XXXXXX into
 * path (the readers' errors start with it). Test code only: cmocka asserts
 * (include after cmocka.h). */
#ifndef SMAMID_TEST_TEXTFILE_H
#define SMAMID_TEST_TEXTFILE_H

#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#define TEXTFILE_PATH_MAX 64

static inline const char *textfile_write(char path[TEXTFILE_PATH_MAX], const char *prefix,
                                         const char *text)
{
    int fd;
    FILE *f;

    snprintf(path, TEXTFILE_PATH_MAX, "%s.XXXXXX", prefix);
    fd = mkstemp(path);
    assert_true(fd >= 0);
    f = fdopen(fd, "w");
    assert_non_null(f);
    fputs(text, f);
    assert_int_equal(fclose(f), 0);
    return path;
}

#endif
