/* SPDX-License-Identifier: MIT */
#include "smamid/error.h"

const char *smamid_strerror(int err)
{
    switch (err) {
    case SMAMID_OK:
        return "success";
    case SMAMID_ENULL:
        return "a required pointer is NULL";
    case SMAMID_EINVAL:
        return "argument out of its documented domain";
    case SMAMID_ESENSITIVITY:
        return "sensitivity out of range";
    case SMAMID_ETOOFEW:
        return "too few samples, positions or points";
    case SMAMID_EDEGENERATE:
        return "data do not constrain the model";
    case SMAMID_EBLOB_LENGTH:
        return "calibration blob has the wrong length";
    case SMAMID_EBLOB_VERSION:
        return "calibration blob has an unknown version";
    case SMAMID_EBLOB_CRC:
        return "calibration blob CRC mismatch";
    case SMAMID_ENOSPACE:
        return "buffer too small";
    case SMAMID_EOVERFLOW:
        return "accumulator full";
    case SMAMID_EDOMAIN:
        return "ratio outside [-1, 1] or atan2(0, 0)";
    case SMAMID_EMOVING:
        return "unit was moving";
    case SMAMID_EWRONGFACE:
        return "unit is on the wrong face";
    case SMAMID_EMAGIC:
        return "not a smamid unit (wrong magic word)";
    case SMAMID_EMAPVERSION:
        return "unsupported register map version";
    default:
        return "unknown error";
    }
}
