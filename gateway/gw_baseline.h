/* SPDX-License-Identifier: MIT */
/* A unit's baseline: the acceleration its changes are measured from, with
 * each axis's σ and flat part, as the pipeline takes it (gw_pipeline.h) and
 * the store keeps it across restarts (gw_store.h, unit_state). */
#ifndef GW_BASELINE_H
#define GW_BASELINE_H

#include "smamid/smamid.h"

struct gw_baseline {
    int have;
    struct smamid_acc3 acc; /* calibrated, µg */
};

#endif
