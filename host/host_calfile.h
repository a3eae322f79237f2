/* SPDX-License-Identifier: MIT */
/* The calibration text file (docs/calibration-file.md): what the field tool
 * writes and the gateway reads. */
#ifndef HOST_CALFILE_H
#define HOST_CALFILE_H

#include <stddef.h>

#include "smamid/smamid.h"

#define HOST_PATH_MAX 256 /* a file path in a config or on a command line */

/* Load and check path into cal; 0, or -1 with "FILE:LINE: what" in err. */
int host_calfile_load(const char *path, struct smamid_cal *cal, char *err, size_t errlen);
/* ... and back (checked; written aside, fsynced and renamed into place). unit
 * and method are informative, may be NULL. */
int host_calfile_write(const char *path, const struct smamid_cal *cal, const char *unit,
                       const char *method, char *err, size_t errlen);

#endif
