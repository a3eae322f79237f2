/* SPDX-License-Identifier: MIT */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "smamid/error.h"

static void test_strerror_distinct_for_every_code(void **state)
{
    int a, b;

    (void)state;
    for (a = SMAMID_ERROR_MIN; a <= SMAMID_OK; a++) {
        assert_string_not_equal(smamid_strerror(a), "unknown error");
        for (b = a + 1; b <= SMAMID_OK; b++)
            assert_string_not_equal(smamid_strerror(a), smamid_strerror(b));
    }
    assert_string_equal(smamid_strerror(SMAMID_ERROR_MIN - 1), "unknown error");
    assert_string_equal(smamid_strerror(1), "unknown error");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_strerror_distinct_for_every_code),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
