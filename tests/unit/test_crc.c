/* SPDX-License-Identifier: MIT */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "smamid/crc.h"

/* Check values from the catalogue of parametrised CRC algorithms
 * (CRC-32/ISO-HDLC and CRC-16/MODBUS, input "123456789"). */
static void test_crc32_check_value(void **state)
{
    (void)state;
    assert_int_equal(smamid_crc32("123456789", 9), 0xCBF43926u);
    assert_int_equal(smamid_crc32(NULL, 0), 0u);
}

static void test_crc16_modbus_check_value(void **state)
{
    /* A real Modbus RTU request, read 2 input registers from 0 of unit 1:
     * 01 04 00 00 00 02, whose CRC on the wire is 71 CB (low byte first). */
    static const uint8_t frame[] = {0x01, 0x04, 0x00, 0x00, 0x00, 0x02};

    (void)state;
    assert_int_equal(smamid_crc16_modbus("123456789", 9), 0x4B37u);
    assert_int_equal(smamid_crc16_modbus(frame, sizeof(frame)), 0xCB71u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc32_check_value),
        cmocka_unit_test(test_crc16_modbus_check_value),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
