/* SPDX-License-Identifier: MIT */
/**
 * @file smamid.h
 * @brief Everything in libsmamid: include this one header.
 *
 * A C99 library with no malloc, no libm, no I/O and no file-scope state:
 * every struct is public and fixed in size and the caller owns it.
 * Units: acceleration int32 µg, angles int32 µgon, temperature int32 m°C.
 */
#ifndef SMAMID_SMAMID_H
#define SMAMID_SMAMID_H

#include "smamid/alarm.h"
#include "smamid/angle.h"
#include "smamid/calib.h"
#include "smamid/convert.h"
#include "smamid/crc.h"
#include "smamid/error.h"
#include "smamid/noise.h"
#include "smamid/regmap.h"
#include "smamid/static.h"
#include "smamid/stats.h"
#include "smamid/tilt.h"
#include "smamid/version.h"
#if defined(SMAMID_HAVE_MULTIPOS)
#include "smamid/multipos.h"
#endif

#endif /* SMAMID_SMAMID_H */
