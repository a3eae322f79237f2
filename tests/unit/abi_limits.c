/* SPDX-License-Identifier: MIT */
/* A program built with another SMAMID_ALARM_MAX_LEVELS than the library's
 * (tests/unit/CMakeLists.txt, abi_limits): its alarm structs have another
 * layout, and it must fail to link (smamid/alarm.h), not run. */
#include "smamid/alarm.h"

int main(void)
{
    struct smamid_alarm st;

    return smamid_alarm_init(&st) == 0 ? 0 : 1;
}
