/* mrsusp: command-line front end. A thin shell over the library: each
 * subcommand parses its options, calls library functions, and turns a failed
 * status into one line on stderr and a non-zero exit. */
#if defined(__linux__) && !defined(_DEFAULT_SOURCE)
#define _DEFAULT_SOURCE 1 /* madvise's MADV_HUGEPAGE */
#endif
#include <stdint.h>
#include <stdio.h>
#include <unistd.h>
#include <stdlib.h>
#include <string.h>
#if defined(__GLIBC__) || defined(__linux__)
#include <malloc.h>
#endif
#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/status.h"

typedef struct command {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *summary;
} command;


static const command COMMANDS[] = {
    {"simulate", mrs_cmd_simulate,
     "simulate the identification experiment (24-state vehicle on the diagnostic station)"},
    {"identify", mrs_cmd_identify,
     "identify the control-related paths H_r, H_l and the coherence from a recording"},
    {"damper", mrs_cmd_damper,
     "MR damper characteristics: loops, modulation, Bouc-Wen benchmark, fit to test data"},
    {"fit", mrs_cmd_fit,
     "fit vehicle-model parameters so simulated |H| matches measured |H| (SPEC §6)"},
    {"load-study", mrs_cmd_load_study,
     "effect of the vehicle load on the paths and the FxLMS 90-degree condition (SPEC §7)"},
    {"spath", mrs_cmd_spath,
     "IIR/FIR models of identified paths for FxLMS, their errors and modes (SPEC §10)"},
    {"control", mrs_cmd_control,
     "semi-active control in closed loop: FxLMS, Skyhook, ... on the simulator (SPEC §10)"},
    {"reproduce", mrs_cmd_reproduce,
     "the paper's whole chain with built-in defaults, and its reproduction report"},
    {"params", mrs_cmd_params, "print the effective parameter set as an editable file"},
    {"sweep", mrs_cmd_sweep, "parameter studies and Monte Carlo runs on all cores or under MPI"},
};
#define NCOMMANDS (sizeof COMMANDS / sizeof COMMANDS[0])

static void usage(FILE *f)
{
    fprintf(f,
            "usage: mrsusp COMMAND [options]\n"
            "       mrsusp COMMAND --help\n"
            "       mrsusp --version\n\n"
            "Identification of control-related signal paths of a semi-active suspension with\n"
            "magnetorheological dampers (Krauze 2023), and the vehicle simulator behind it.\n\n"
            "Commands:\n");
    for (size_t i = 0; i < NCOMMANDS; i++)
        fprintf(f, "  %-10s %s\n", COMMANDS[i].name, COMMANDS[i].summary);
    fprintf(f,
            "\nCommon options (where a model is involved):\n"
            "  --params FILE     load a parameter file (libconfig syntax; see 'mrsusp params')\n"
            "  --set KEY=VALUE   override one parameter (repeatable; applied in order)\n"
            "  --seed N          seed of every random signal\n"
            "  -o PATH           output file or folder\n"
            "  --force           replace a folder holding the results of an earlier run\n\n"
            "Exit status: 0 success, 1 failure (message on stderr), 2 usage error,\n"
            "130 interrupted. Results are written atomically: an interrupted run leaves none.\n"
            "Figures are drawn last; a missing or failing gnuplot is one warning (exit 0).\n\n"
            "Environment:\n"
            "  MRSUSP_NO_MMAP=1     read files into memory instead of mapping them (for a\n"
            "                       file another program may truncate while mrsusp runs)\n"
            "  MRSUSP_MALLOC=system glibc's own memory settings (no block reuse, no huge\n"
            "                       pages; slower on virtual machines)\n"
            "  MRSUSP_CACHE_DIR=DIR where FFTW's plans are remembered between runs (the\n"
            "                       same results, less planning; default\n"
            "                       $XDG_CACHE_HOME/mrsusp or ~/.cache/mrsusp)\n"
            "  MRSUSP_FFTW_WISDOM=0 plan every transform anew (no cache file)\n");
}

/* The commands free and allocate recordings of tens of MB over and over
 * (fit: one simulated window per evaluation; reproduce, sweep: one per
 * case). glibc hands such blocks back to the kernel and then faults the
 * pages in again, a third of fit's time on a virtual machine: keep what
 * was freed for reuse instead (the peak memory is unchanged). Process-wide
 * allocator settings belong to the program, not the library.
 * MRSUSP_MALLOC=system keeps glibc's defaults (bench_fit compares). */
#if defined(__linux__) && defined(MADV_HUGEPAGE)
/* Large blocks (channels, work arrays: MBs) in transparent huge pages where
 * the kernel grants them on request (Debian's default "madvise"): on a
 * virtual machine the first touch of a 4 KiB page is a fault costing ~10 µs
 * (fresh memory fills at 350 MB/s, 1.7 GB/s in 2 MiB pages). A 2 MiB page
 * must be advised before any of it is touched: tune_allocator advises the
 * heap glibc makes at start-up (M_TOP_PAD ahead); a block of 4 MiB or more
 * elsewhere (a later heap, glibc's own mappings) gets the 2 MiB pages inside
 * it (its ends hold malloc's headers, touched already). identify's faults
 * drop from 6000 to 1000, simulate's from 14500 to 1000. */
enum { HUGE_BYTES = 2 << 20, HUGE_MIN = 4 << 20 };

static void advise_huge(void *p, size_t size)
{
    const uintptr_t mask = (uintptr_t)HUGE_BYTES - 1;
    const uintptr_t a = ((uintptr_t)p + mask) & ~mask;
    const uintptr_t b = ((uintptr_t)p + size) & ~mask;
    if (p && size >= HUGE_MIN && b > a)
        (void)madvise((void *)a, (size_t)(b - a), MADV_HUGEPAGE);
}

static void *huge_malloc(size_t size)
{
    void *p = malloc(size);
    advise_huge(p, size);
    return p;
}

static void *huge_realloc(void *ptr, size_t size)
{
    void *p = realloc(ptr, size);
    advise_huge(p, size);
    return p;
}
#endif

static void tune_allocator(void)
{
    const char *m = getenv("MRSUSP_MALLOC");
    if (m && strcmp(m, "system") == 0)
        return;
#if defined(M_TRIM_THRESHOLD) && defined(M_MMAP_THRESHOLD)
    (void)mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024); /* glibc's largest */
    (void)mallopt(M_TRIM_THRESHOLD, 1024 * 1024 * 1024);
    (void)mallopt(M_TOP_PAD, 256 * 1024 * 1024); /* address space, huge-page advised below */
#endif
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    mrs_set_allocator(&(mrs_allocator){huge_malloc, huge_realloc, free});
    /* a block larger than what start-up left makes glibc grow the heap by
     * M_TOP_PAD beyond it: advise that, untouched yet, whole */
    void *probe = malloc(HUGE_BYTES);
    const uintptr_t mask = (uintptr_t)HUGE_BYTES - 1;
    const uintptr_t a = ((uintptr_t)probe + HUGE_BYTES + mask) & ~mask;
    const uintptr_t b = (uintptr_t)sbrk(0) & ~mask;
    if (probe && b > a)
        (void)madvise((void *)a, (size_t)(b - a), MADV_HUGEPAGE);
    free(probe);
#endif
}

int main(int argc, char **argv)
{
    tune_allocator();
    mrs_library_init();
    cli_install_signals();
    if (argc < 2) {
        usage(stderr);
        return CLI_EXIT_USAGE;
    }
    const char *cmd = argv[1];
    if (!strcmp(cmd, "--help") || !strcmp(cmd, "-h") || !strcmp(cmd, "help")) {
        if (argc > 2 && strcmp(cmd, "help") == 0) {
            for (size_t i = 0; i < NCOMMANDS; i++)
                if (!strcmp(argv[2], COMMANDS[i].name)) {
                    char *hargv[] = {argv[2], (char *)"--help", NULL};
                    return COMMANDS[i].run(2, hargv);
                }
            fprintf(stderr, "mrsusp: unknown command '%s' (see 'mrsusp --help')\n", argv[2]);
            return CLI_EXIT_USAGE;
        }
        usage(stdout);
        return CLI_EXIT_OK;
    }
    if (!strcmp(cmd, "--version") || !strcmp(cmd, "-V")) {
        printf("mrsusp %s\n", mrs_version());
        return CLI_EXIT_OK;
    }
    for (size_t i = 0; i < NCOMMANDS; i++)
        if (!strcmp(cmd, COMMANDS[i].name)) {
            cli_wisdom wis = {0};
            cli_wisdom_load(&wis);
            const int rc = COMMANDS[i].run(argc - 1, argv + 1);
            cli_wisdom_save(&wis);
            return rc;
        }
    fprintf(stderr, "mrsusp: unknown command '%s' (see 'mrsusp --help')\n", cmd);
    return CLI_EXIT_USAGE;
}
