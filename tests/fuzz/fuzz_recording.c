/* SPDX-License-Identifier: MIT */
/* The recording reader (docs/recording-csv.md) and what analyze and
 * calibrate do with what it reads: the still detector, on any text. */
#include <stdint.h>
#include <stdlib.h>

#include "fuzz_file.h"
#include "tool.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static struct smamid_static_interval iv[64];
    struct tool_still_cfg cfg = {TOOL_STILL_K_DEFAULT, 1};
    struct tool_still_info info;
    struct tool_series s;
    char err[512];
    size_t n, k;

    if (tool_series_read(fuzz_file(data, size), &s, err, sizeof(err)) != 0)
        return 0;
    if (s.n == 0 || !(s.rate_hz > 0))
        abort();
    if (tool_still_find(&s, &cfg, iv, 64, &n, &info) == 0)
        for (k = 0; k < n; k++)
            if (iv[k].end > s.n || iv[k].start >= iv[k].end)
                abort();
    tool_series_free(&s);
    return 0;
}
