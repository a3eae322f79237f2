/* A program outside the project: links the installed library and checks one result. */
#include <smamid/smamid.h>
#include <stdio.h>

int main(void)
{
    struct smamid_conv conv;
    int32_t ug, ugon;

    if (smamid_conv_init(&conv, 1024) != 0 || smamid_counts_to_ug(&conv, 512, &ug) != 0)
        return 1;
    /* 512 counts at 1024 LSb/g is exactly 0.5 g, and asin(0.5) = 100/3 gon. */
    if (ug != 500000 || smamid_asin_ugon(ug, 1000000, &ugon) != 0 || ugon != 33333333)
        return 2;
    printf("smamid %s: 512 counts = %ld ug, asin = %ld ugon\n", SMAMID_VERSION_STRING,
           (long)ug, (long)ugon);
    return 0;
}
