/* SPDX-License-Identifier: MIT */
/* The calibration-file reader on any text: a calibration that loads passes
 * the library's checks. */
#include <stdint.h>
#include <stdlib.h>

#include "fuzz_file.h"
#include "host_calfile.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct smamid_cal cal;
    char err[1024];

    if (host_calfile_load(fuzz_file(data, size), &cal, err, sizeof(err)) == 0 &&
        smamid_cal_check(&cal) != 0)
        abort();
    return 0;
}
