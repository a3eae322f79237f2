/* SPDX-License-Identifier: MIT */
/*
 * RTU framing (host/host_rtu.c), shared by the master and the simulated
 * unit, against Modbus over Serial Line V1.02: the 3.5-character silence
 * (11-bit characters; 1.75 ms fixed above 19200 baud, 2.5.1.1), frame
 * lengths of the functions served, and the CRC of frames as published: the
 * read request 01 03 00 00 00 0A is sealed C5 CD and 01 04 00 00 00 0A 70 0D
 * (both common textbook frames); the spec's write-multiple example
 * (10 00 01 00 02 04 00 0A 01 02, slave 1) ends 92 30 and its reply
 * 01 10 00 01 00 02 10 08 (CRCs from the spec's bitwise algorithm, 6.2.2,
 * run apart from the code: python3, not the library's table).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "host_rtu.h"

static void test_silence_and_character_times(void **state)
{
    (void)state;
    /* 3.5 × 11 bits / 9600 baud = 4.0104 ms; / 19200 = 2.0052 ms */
    assert_true(host_rtu_silence_s(9600) > 4.0104e-3 && host_rtu_silence_s(9600) < 4.0105e-3);
    assert_true(host_rtu_silence_s(19200) > 2.0052e-3 && host_rtu_silence_s(19200) < 2.0053e-3);
    /* above 19200 baud, 1.75 ms whatever the rate */
    assert_true(host_rtu_silence_s(38400) == 1.75e-3);
    assert_true(host_rtu_silence_s(115200) == 1.75e-3);
    /* 8 characters at 9600 baud: 88 bits, 9.1667 ms */
    assert_true(host_rtu_chars_s(9600, 8) > 9.1666e-3 && host_rtu_chars_s(9600, 8) < 9.1667e-3);
}

static void test_request_lengths(void **state)
{
    static const uint8_t read_input[] = {0x01, 0x04, 0x00, 0x00, 0x00, 0x0A, 0x70, 0x0D};
    static const uint8_t write_multiple[] = {0x01, 0x10, 0x00, 0x01, 0x00, 0x02, 0x04,
                                             0x00, 0x0A, 0x01, 0x02, 0x92, 0x30};
    static const uint8_t other[] = {0x01, 0x2B, 0x0E, 0x01, 0x00};

    (void)state;
    assert_int_equal(host_rtu_request_length(read_input, 1), 0); /* not known yet */
    assert_int_equal(host_rtu_request_length(read_input, 2), 8);
    assert_int_equal(host_rtu_request_length(write_multiple, 6), 0); /* no byte count yet */
    assert_int_equal(host_rtu_request_length(write_multiple, 7), (int)sizeof(write_multiple));
    assert_int_equal(host_rtu_request_length(other, 5), -1); /* not served: to the silence */
    assert_true(host_rtu_crc_ok(read_input, sizeof(read_input)));
    assert_true(host_rtu_crc_ok(write_multiple, sizeof(write_multiple)));
}

static void test_reply_lengths(void **state)
{
    /* a read of 10 registers: 20 bytes of data; an exception to function 4 */
    static const uint8_t read_reply[] = {0x01, 0x04, 0x14};
    static const uint8_t exception[] = {0x01, 0x84, 0x02};
    static const uint8_t write_reply[] = {0x01, 0x10, 0x00, 0x01, 0x00, 0x02, 0x10, 0x08};

    (void)state;
    assert_int_equal(host_rtu_reply_length(read_reply, 2, 4), 0);
    assert_int_equal(host_rtu_reply_length(read_reply, 3, 4), 25);
    assert_int_equal(host_rtu_reply_length(exception, 2, 4), 5);
    assert_int_equal(host_rtu_reply_length(read_reply, 3, 3), -1); /* not a reply to 3 */
    assert_int_equal(host_rtu_reply_length(write_reply, 2, 16), 8);
    assert_true(host_rtu_crc_ok(write_reply, sizeof(write_reply)));
}

static void test_seal_and_check(void **state)
{
    uint8_t f[8] = {0x01, 0x03, 0x00, 0x00, 0x00, 0x0A};

    (void)state;
    assert_int_equal(host_rtu_seal(f, 6), 8);
    assert_int_equal(f[6], 0xC5); /* the CRC's low byte first */
    assert_int_equal(f[7], 0xCD);
    assert_true(host_rtu_crc_ok(f, 8));
    f[3] ^= 0x01; /* one bit on the line */
    assert_false(host_rtu_crc_ok(f, 8));
    assert_false(host_rtu_crc_ok(f, 3)); /* shorter than any frame */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_silence_and_character_times),
        cmocka_unit_test(test_request_lengths),
        cmocka_unit_test(test_reply_lengths),
        cmocka_unit_test(test_seal_and_check),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
