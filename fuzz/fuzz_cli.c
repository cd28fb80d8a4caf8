/* libFuzzer harness: command-line option parsing of the subcommands.
 *
 * Input: NUL-separated arguments; the first names the subcommand (an unknown
 * name picks one by its first byte). The harness appends `-o` with a path
 * under /dev/null, which no command can create: parsing, validation, the
 * parameter files and recordings named by the input all run, but no command
 * reaches its long computation or writes a result (simulate, identify, fit,
 * load-study, reproduce and damper check the output path before computing;
 * params fails when it writes). damper takes its subcommand as the next
 * argument (loops, modulation, benchmark, fit).
 * Arguments naming /dev or /proc are skipped (a device is not a parser test),
 * and so are inputs that could take the output path out of the harness's
 * hands: a "--" (the appended -o would be an operand, and damper fit takes
 * operands) or a short-option cluster holding an 'o' ("-oDIR", "-No"). If the
 * appended "-o" is eaten as the value of the input's last option, its path
 * becomes an operand, which every command refuses (or has no -o at all).
 * stdout is /dev/null; run libFuzzer with -close_fd_mask=2 to silence stderr.
 *
 * Commands covered: simulate (and its --replay), identify, params, fit,
 * load-study, reproduce, damper, spath, control, sweep (their sources:
 * MRS_FUZZ_CLI_SRCS in fuzz/targets.cmake). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "fuzz.h"

typedef struct fuzz_command {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *out; /* appended -o value */
} fuzz_command;

static const fuzz_command COMMANDS[] = {
    {"simulate", mrs_cmd_simulate, "/dev/null/mrsusp-fuzz.csv"},
    {"identify", mrs_cmd_identify, "/dev/null/mrsusp-fuzz"},
    {"params", mrs_cmd_params, "/dev/null/mrsusp-fuzz.cfg"},
    {"fit", mrs_cmd_fit, "/dev/null/mrsusp-fuzz"},
    {"load-study", mrs_cmd_load_study, "/dev/null/mrsusp-fuzz"},
    {"reproduce", mrs_cmd_reproduce, "/dev/null/mrsusp-fuzz"},
    {"damper", mrs_cmd_damper, "/dev/null/mrsusp-fuzz"},
    {"spath", mrs_cmd_spath, "/dev/null/mrsusp-fuzz"},
    {"control", mrs_cmd_control, "/dev/null/mrsusp-fuzz"},
    {"sweep", mrs_cmd_sweep, "/dev/null/mrsusp-fuzz"},
};
#define NCOMMANDS (sizeof COMMANDS / sizeof COMMANDS[0])
#define MAX_ARGS 64

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    mrs_library_init();
    if (!freopen("/dev/null", "w", stdout))
        return 0;
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0 || size > 4096)
        return 0;
    char *buf = malloc(size + 1);
    if (!buf)
        return 0;
    memcpy(buf, data, size);
    buf[size] = '\0';
    char *args[MAX_ARGS + 4];
    int n = 0;
    for (size_t i = 0; i <= size && n < MAX_ARGS;) {
        char *a = buf + i;
        size_t len = strlen(a);
        const int own_output =
            n > 0 && (strcmp(a, "--") == 0 || (a[0] == '-' && a[1] != '-' && strchr(a, 'o')));
        if (own_output || strstr(a, "/dev") || strstr(a, "/proc") || strstr(a, "@include")) {
            free(buf);
            return 0;
        }
        args[n++] = a;
        i += len + 1;
    }
    const fuzz_command *c = NULL;
    for (size_t k = 0; k < NCOMMANDS; k++)
        if (strcmp(args[0], COMMANDS[k].name) == 0)
            c = &COMMANDS[k];
    if (!c)
        c = &COMMANDS[(unsigned char)args[0][0] % NCOMMANDS];
    args[0] = (char *)(uintptr_t)c->name;
    args[n++] = (char *)"-o";
    args[n++] = (char *)(uintptr_t)c->out;
    args[n] = NULL;
    int rc = c->run(n, args);
    if (rc != CLI_EXIT_OK && rc != CLI_EXIT_FAIL && rc != CLI_EXIT_USAGE)
        abort(); /* 130 needs a signal; anything else is a bug */
    free(buf);
    return 0;
}
