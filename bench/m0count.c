/* SPDX-License-Identifier: MIT */
/*
 * Instructions per call on a Cortex-M0+, counted on unicorn's Cortex-M0 (the
 * M0+ runs the same ARMv6-M Thumb instructions), for each kernel of
 * bench/m0plus/kernels.c: the M0+ firmware (build/cortex-m0plus/bench/m0plus/
 * m0plus_bench.elf) is loaded, its setup called once, then each kernel on
 * each of M0_CALLS inputs from a fresh stack. Every smamid kernel's result on
 * the M0+ must be the host's (the same source compiled here): a difference is
 * an error, not a figure. Counts are exact and repeatable: no clock.
 *   smamid-m0count FIRMWARE.elf
 * prints "m0plus_<kernel>_instructions: min mean max" and its deepest stack
 * "m0plus_<kernel>_stack_bytes: N" per kernel, and
 * "m0plus_<work>_float_over_smamid: R" for each pair.
 * With SMAMID_M0_PROFILE=KERNEL (e.g. sample_triaxial_smamid) it also prints,
 * to stderr, that kernel's instructions per call in each function of the
 * firmware (from its symbol table), the busiest first: where to look.
 */
#define _POSIX_C_SOURCE 200809L
#include <elf.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unicorn/unicorn.h>

#include "m0plus/kernels.h"

#define FLASH_BASE 0x00000000u
#define FLASH_SIZE (256u << 10)
#define RAM_BASE   0x20000000u
#define RAM_SIZE   (64u << 10)
/* a return address no code lives at: the run stops when it gets there */
#define RETURN_TO (FLASH_BASE + FLASH_SIZE - 16u)

static uint64_t executed;
static uint32_t lowest_sp;
/* instructions per halfword address of flash, while the profiled kernel runs */
static uint32_t *profile;

static void count(uc_engine *uc, uint64_t address, uint32_t size, void *user)
{
    uint32_t sp;

    (void)address;
    (void)size;
    (void)user;
    executed++;
    if (profile != NULL && address < FLASH_SIZE)
        profile[address >> 1]++;
    uc_reg_read(uc, UC_ARM_REG_SP, &sp);
    if (sp < lowest_sp)
        lowest_sp = sp;
}

static int load(uc_engine *uc, const char *path)
{
    FILE *f = fopen(path, "rb");
    Elf32_Ehdr eh;
    int i;

    if (f == NULL || fread(&eh, sizeof(eh), 1, f) != 1 ||
        memcmp(eh.e_ident, ELFMAG, SELFMAG) != 0 || eh.e_ident[EI_CLASS] != ELFCLASS32 ||
        eh.e_machine != EM_ARM) {
        fprintf(stderr, "m0count: %s: not a 32-bit ARM ELF\n", path);
        if (f != NULL)
            fclose(f);
        return -1;
    }
    for (i = 0; i < eh.e_phnum; i++) {
        Elf32_Phdr ph;
        void *buf;

        if (fseek(f, (long)(eh.e_phoff + (Elf32_Off)i * eh.e_phentsize), SEEK_SET) != 0 ||
            fread(&ph, sizeof(ph), 1, f) != 1) {
            fclose(f);
            return -1;
        }
        if (ph.p_type != PT_LOAD || ph.p_filesz == 0)
            continue;
        buf = malloc(ph.p_filesz);
        if (buf == NULL || fseek(f, (long)ph.p_offset, SEEK_SET) != 0 ||
            fread(buf, ph.p_filesz, 1, f) != 1 ||
            uc_mem_write(uc, ph.p_vaddr, buf, ph.p_filesz) != UC_ERR_OK) {
            fprintf(stderr, "m0count: %s: segment at 0x%08x does not load\n", path,
                    (unsigned)ph.p_vaddr);
            free(buf);
            fclose(f);
            return -1;
        }
        free(buf);
    }
    fclose(f);
    return 0;
}

struct fsym {
    uint32_t start, end;
    char name[48];
};

/* The firmware's functions from its .symtab: malloc'd, *ret_n of them. */
static struct fsym *load_functions(const char *path, int *ret_n)
{
    FILE *f = fopen(path, "rb");
    Elf32_Ehdr eh;
    Elf32_Shdr *sh = NULL;
    struct fsym *out = NULL;
    int i, n = 0;

    *ret_n = 0;
    if (f == NULL || fread(&eh, sizeof(eh), 1, f) != 1)
        goto done;
    sh = calloc(eh.e_shnum, sizeof(*sh));
    if (sh == NULL || fseek(f, (long)eh.e_shoff, SEEK_SET) != 0 ||
        fread(sh, sizeof(*sh), eh.e_shnum, f) != eh.e_shnum)
        goto done;
    for (i = 0; i < eh.e_shnum; i++) {
        Elf32_Shdr *strs = &sh[sh[i].sh_link];
        size_t k, count = sh[i].sh_size / sizeof(Elf32_Sym);

        if (sh[i].sh_type != SHT_SYMTAB)
            continue;
        out = calloc(count, sizeof(*out));
        for (k = 0; out != NULL && k < count; k++) {
            Elf32_Sym sym;

            if (fseek(f, (long)(sh[i].sh_offset + k * sizeof(sym)), SEEK_SET) != 0 ||
                fread(&sym, sizeof(sym), 1, f) != 1)
                break;
            if (ELF32_ST_TYPE(sym.st_info) != STT_FUNC || sym.st_size == 0)
                continue;
            out[n].start = sym.st_value & ~1u;
            out[n].end = out[n].start + sym.st_size;
            if (fseek(f, (long)(strs->sh_offset + sym.st_name), SEEK_SET) != 0 ||
                fgets(out[n].name, sizeof(out[n].name), f) == NULL)
                strcpy(out[n].name, "?");
            n++;
        }
        break;
    }
done:
    free(sh);
    if (f != NULL)
        fclose(f);
    *ret_n = n;
    return out;
}

/* Instructions per call in each function, the busiest first, to stderr. */
static void print_profile(const char *path, const char *kernel, int calls)
{
    int n, i, j;
    struct fsym *fs = load_functions(path, &n);
    uint64_t *in = calloc((size_t)(n > 0 ? n : 1), sizeof(*in));

    for (i = 0; fs != NULL && in != NULL && i < n; i++)
        for (j = (int)(fs[i].start >> 1); j < (int)(fs[i].end >> 1) && j < (int)(FLASH_SIZE >> 1);
             j++)
            in[i] += profile[j]; /* a function outside flash (none here) counts nothing */
    for (;;) {
        int best = -1;

        for (i = 0; fs != NULL && in != NULL && i < n; i++)
            if (in[i] != 0 && (best < 0 || in[i] > in[best]))
                best = i;
        if (best < 0)
            break;
        fprintf(stderr, "m0profile %s: %8.1f %s\n", kernel, (double)in[best] / calls,
                fs[best].name);
        in[best] = 0;
    }
    free(in);
    free(fs);
}

static uint32_t word(uc_engine *uc, uint32_t address)
{
    uint32_t v = 0;

    uc_mem_read(uc, address, &v, sizeof(v));
    return v;
}

/* Call fn(arg) on the M0+ from a fresh stack; its r0, or -1 on a fault. */
static int call(uc_engine *uc, uint32_t fn, uint32_t arg, uint32_t sp, uint32_t *ret)
{
    uint32_t lr = RETURN_TO | 1u, r0 = arg;
    uc_err e;

    uc_reg_write(uc, UC_ARM_REG_SP, &sp);
    uc_reg_write(uc, UC_ARM_REG_LR, &lr);
    uc_reg_write(uc, UC_ARM_REG_R0, &r0);
    e = uc_emu_start(uc, fn | 1u, RETURN_TO, 0, 0);
    if (e != UC_ERR_OK) {
        uint32_t pc = 0;

        uc_reg_read(uc, UC_ARM_REG_PC, &pc);
        fprintf(stderr, "m0count: fault at 0x%08x: %s\n", (unsigned)pc, uc_strerror(e));
        return -1;
    }
    uc_reg_read(uc, UC_ARM_REG_R0, ret);
    return 0;
}

int main(int argc, char **argv)
{
    uc_engine *uc;
    uc_hook hook;
    uint32_t sp, setup, table, n, r;
    double mean_of[64];
    int k, i, bad = 0;
    const char *profiled = getenv("SMAMID_M0_PROFILE");

    if (argc != 2) {
        fprintf(stderr, "usage: smamid-m0count M0PLUS_BENCH.elf\n");
        return 2;
    }
    if (uc_open(UC_ARCH_ARM, UC_MODE_THUMB | UC_MODE_MCLASS, &uc) != UC_ERR_OK ||
        uc_ctl_set_cpu_model(uc, UC_CPU_ARM_CORTEX_M0) != UC_ERR_OK ||
        uc_mem_map(uc, FLASH_BASE, FLASH_SIZE, UC_PROT_READ | UC_PROT_EXEC) != UC_ERR_OK ||
        uc_mem_map(uc, RAM_BASE, RAM_SIZE, UC_PROT_ALL) != UC_ERR_OK) {
        fprintf(stderr, "m0count: unicorn has no Cortex-M0\n");
        return 1;
    }
    if (load(uc, argv[1]) != 0)
        return 1;
    sp = word(uc, FLASH_BASE);
    setup = word(uc, FLASH_BASE + 4);
    table = word(uc, FLASH_BASE + 8);
    n = word(uc, word(uc, FLASH_BASE + 12));
    if ((int)n != m0_nkernels || n > sizeof(mean_of) / sizeof(mean_of[0])) {
        fprintf(stderr, "m0count: %s has %u kernels, this counter %d: build both from one tree\n",
                argv[1], (unsigned)n, m0_nkernels);
        return 1;
    }
    m0_setup();
    /* hooked before anything runs: unicorn keeps the code it translated, and
     * code translated without the hook would never be counted */
    uc_hook_add(uc, &hook, UC_HOOK_CODE, (void *)count, NULL, 1, 0);
    if (call(uc, setup, 0, sp, &r) != 0)
        return 1;
    for (k = 0; k < m0_nkernels; k++) {
        const struct m0_kernel *kh = &m0_kernels[k];
        /* struct m0_kernel on the M0+: name, fn, exact (three words) */
        uint32_t fn = word(uc, table + 12u * (uint32_t)k + 4u);
        uint64_t lo = UINT64_MAX, hi = 0, sum = 0;

        lowest_sp = sp;
        if (profiled != NULL && strcmp(profiled, kh->name) == 0)
            profile = calloc(FLASH_SIZE >> 1, sizeof(*profile));

        /* a check-only kernel runs on a few inputs: what each covers is large */
        for (i = 0; i < (kh->exact == 2 ? M0_GOLDEN_PARTS : M0_CALLS); i++) {
            executed = 0;
            if (call(uc, fn, (uint32_t)i, sp, &r) != 0)
                return 1;
            /* from the kernel's first instruction to its return; the stop at
             * RETURN_TO is not counted (checked: the hook never sees it) */
            sum += executed;
            lo = executed < lo ? executed : lo;
            hi = executed > hi ? executed : hi;
            if (kh->exact && (int32_t)r != kh->fn(i)) {
                fprintf(stderr, "m0count: %s(%d): %ld on the M0+, %ld on this host\n", kh->name, i,
                        (long)(int32_t)r, (long)kh->fn(i));
                bad = 1;
            }
        }
        mean_of[k] = (double)sum / M0_CALLS;
        if (profile != NULL) {
            print_profile(argv[1], kh->name, M0_CALLS);
            free(profile);
            profile = NULL;
        }
        if (kh->exact == 2)
            continue;
        printf("m0plus_%s_instructions: %llu %.0f %llu (min mean max)\n", kh->name,
               (unsigned long long)lo, mean_of[k], (unsigned long long)hi);
        /* the deepest the stack went below the caller's, in any call */
        printf("m0plus_%s_stack_bytes: %u\n", kh->name, (unsigned)(sp - lowest_sp));
    }
    for (k = 0; k + 1 < m0_nkernels; k++) {
        size_t len = strlen(m0_kernels[k].name);

        if (len > 7 && strcmp(m0_kernels[k].name + len - 7, "_smamid") == 0 &&
            strncmp(m0_kernels[k + 1].name, m0_kernels[k].name, len - 6) == 0)
            printf("m0plus_%.*s_float_over_smamid: %.2f\n", (int)(len - 7), m0_kernels[k].name,
                   mean_of[k + 1] / mean_of[k]);
    }
    uc_close(uc);
    return bad;
}
