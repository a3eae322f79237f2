/* SPDX-License-Identifier: MIT */
/* The simulated unit's scenario reader on any text. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_file.h"
#include "scenario.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static struct scenario sc;
    char err[512];
    int i;

    if (scenario_load(fuzz_file(data, size), &sc, err, sizeof(err)) != 0)
        return 0;
    for (i = 0; i < sc.nunits; i++) {
        double p, r, k;

        scenario_attitude(&sc.unit[i], 1e3, &p, &r, &k);
        if (p != p || r != r || scenario_temperature(&sc.unit[i], 1e3) !=
                                    scenario_temperature(&sc.unit[i], 1e3))
            abort(); /* NaN */
    }
    return 0;
}
