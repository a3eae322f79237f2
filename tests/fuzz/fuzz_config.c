/* SPDX-License-Identifier: MIT */
/* The gateway's configuration reader on any text: an error names the file
 * and a line, never a crash. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_file.h"
#include "gw_config.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static struct gw_config cfg;
    const char *path = fuzz_file(data, size);
    char err[1024];

    err[0] = '\0';
    if (gw_config_load(path, &cfg, err, sizeof(err)) != 0 && strncmp(err, path, strlen(path)))
        abort(); /* every refusal starts with the file's name */
    return 0;
}
