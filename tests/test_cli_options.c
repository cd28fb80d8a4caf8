/* Tests of the CLI's option engine (src/cli/options.c): every kind of row
 * parsed into its field, the errors (one usage line naming the option),
 * exact names (no prefix abbreviations), command-line order, rebuilding with
 * other defaults, the library's refusals turned into usage errors naming the
 * option(s) at fault, broken tables refused, and the tables of the commands:
 * every option in --help and accepted by the parser, every help line under
 * 80 columns. */
#define _GNU_SOURCE /* open_memstream */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli/options.h"

/* ---------------------------------------------------------------- helpers */

/* stderr into a file while a parser runs; its text afterwards. */
static int saved_stderr = -1;
static FILE *capture_file;

static void capture_begin(void)
{
    fflush(stderr);
    capture_file = tmpfile();
    assert_non_null(capture_file);
    saved_stderr = dup(STDERR_FILENO);
    assert_true(saved_stderr >= 0);
    assert_true(dup2(fileno(capture_file), STDERR_FILENO) >= 0);
}

static char *capture_end(void)
{
    fflush(stderr);
    assert_true(dup2(saved_stderr, STDERR_FILENO) >= 0);
    close(saved_stderr);
    long n = ftell(capture_file);
    char *s = calloc(1, (size_t)(n > 0 ? n : 0) + 1);
    rewind(capture_file);
    if (n > 0)
        assert_int_equal(fread(s, 1, (size_t)n, capture_file), (size_t)n);
    fclose(capture_file);
    return s;
}

static int count_lines(const char *s)
{
    int n = 0;
    for (; *s; s++)
        n += *s == '\n';
    return n;
}

/* ------------------------------------------------------- a test command */

typedef struct tctx {
    int flag;
    double num, pair_lo, pair_hi, list[4], called;
    int whole, choice;
    unsigned u;
    unsigned long ul;
    size_t sz, n_list, n_names, n_rep;
    long l;
    const char *str, *names[3], *rep[2], *out;
    cli_model_opts mo;
    int finished;
} tctx;

static void tinit(void *ctx, const void *user)
{
    tctx *x = ctx;
    x->num = user ? *(const double *)user : 7.0;
    x->whole = 2;
    x->str = "default";
}

static mrs_status tfinish(void *ctx, const cli_parsed *p, size_t skip, mrs_error *err)
{
    tctx *x = ctx;
    x->finished = 1 + cli_was_given(p, skip, "flag");
    if (x->choice == 2 && x->flag)
        return mrs_error_set(err, MRS_EINVAL, "--pick b: not with --flag");
    return MRS_OK;
}

static mrs_status tcall(const cli_opt *o, const char *arg, void *base, mrs_error *err)
{
    tctx *x = base;
    if (strcmp(arg, "half") == 0) {
        x->called = 0.5;
        return MRS_OK;
    }
    return cli_opt_number(o, arg, &x->called, err);
}

#define T(f) offsetof(tctx, f)

static const cli_word AUTO[] = {{"auto", -1.0}, {NULL, 0}};
static const cli_word PICK[] = {{"a", 1}, {"b", 2}, {NULL, 0}};

static const cli_opt TROWS[] = {
    {.kind = CLI_FLAG, .name = "flag", .short_name = 'f', .offset = T(flag), .ival = 1,
     .help = "a flag"},
    {.kind = CLI_DOUBLE, .name = "num", .offset = T(num), .arg = "X|auto", .words = AUTO,
     .check = CLI_MIN, .lo = 0, .help = "a number"},
    {.kind = CLI_INT, .name = "whole", .offset = T(whole), .arg = "N",
     .check = CLI_MIN | CLI_MAX, .lo = 1, .hi = 5, .help = "a whole number"},
    {.kind = CLI_UINT, .name = "uint", .offset = T(u), .arg = "N", .help = "unsigned"},
    {.kind = CLI_ULONG, .name = "ulong", .offset = T(ul), .arg = "N", .help = "unsigned long"},
    {.kind = CLI_SIZE, .name = "size", .offset = T(sz), .arg = "N", .help = "size_t"},
    {.kind = CLI_LONG, .name = "long", .offset = T(l), .arg = "N", .help = "long"},
    {.kind = CLI_STRING, .name = "str", .offset = T(str), .arg = "S", .help = "text"},
    {.kind = CLI_CHOICE, .name = "pick", .offset = T(choice), .arg = "a|b", .words = PICK,
     .help = "a choice"},
    {.kind = CLI_PAIR, .name = "pair", .offset = T(pair_lo), .offset2 = T(pair_hi),
     .arg = "LO,HI", .help = "two numbers"},
    {.kind = CLI_LIST, .name = "list", .offset = T(list), .offset2 = T(n_list), .max = 4,
     .arg = "X,...", .help = "numbers"},
    {.kind = CLI_NAMES, .name = "names", .offset = T(names), .offset2 = T(n_names), .max = 3,
     .arg = "A,...", .help = "names"},
    {.kind = CLI_REPEAT, .name = "rep", .offset = T(rep), .offset2 = T(n_rep), .max = 2,
     .arg = "S", .help = "repeatable"},
    {.kind = CLI_CALL, .name = "call", .arg = "X|half", .call = tcall, .help = "a parser"},
    {.kind = CLI_STRING, .short_name = 'o', .offset = T(out), .arg = "DIR", .required = 1,
     .help = "output"},
    {0}};

static const cli_section TSECTIONS[] = {
    {"Test:", TROWS, 0, NULL, "A note after the rows."},
    {"Model:", CLI_MODEL_ROWS, T(mo), NULL, NULL},
    {0}};

static const cli_command TCMD = {
    .name = "test",
    .usage = "test [options] ARG",
    .about = "A test command.\n",
    .sections = TSECTIONS,
    .ctx_size = sizeof(tctx),
    .init = tinit,
    .finish = tfinish,
    .min_operands = 0,
    .max_operands = 1,
};

/* Parse a NULL-terminated list of arguments; the exit code, stderr in *msg. */
static int parse(tctx *x, cli_parsed *p, char **msg, ...)
{
    char *argv[64];
    int argc = 0;
    argv[argc++] = (char *)"test";
    va_list ap;
    va_start(ap, msg);
    for (char *a; (a = va_arg(ap, char *)) != NULL;)
        argv[argc++] = a;
    va_end(ap);
    argv[argc] = NULL;
    memset(x, 0, sizeof *x);
    capture_begin();
    int rc = cli_parse(&TCMD, argc, argv, x, p);
    char *m = capture_end();
    if (msg)
        *msg = m;
    else
        free(m);
    return rc;
}

/* ------------------------------------------------------------------ tests */

static void test_every_kind(void **state)
{
    (void)state;
    tctx x;
    cli_parsed p;
    char *msg;
    int rc = parse(&x, &p, &msg, "-f", "--num", "auto", "--whole=4", "--uint", "7", "--ulong",
                   "2147483648", "--size", "12", "--long", "-3", "--str", "hello", "--pick", "a",
                   "--pair", "1.5,2.5", "--list", "1,2,3", "--names", "a,,b", "--rep", "r1",
                   "--rep", "r2", "--call", "half", "--set", "k=1", "--params", "f.cfg", "-o",
                   "out", "operand", (char *)NULL);
    assert_string_equal(msg, "");
    free(msg);
    assert_int_equal(rc, 0);
    assert_int_equal(x.flag, 1);
    assert_true(x.num == -1.0);
    assert_int_equal(x.whole, 4);
    assert_int_equal(x.u, 7);
    assert_true(x.ul == 2147483648UL);
    assert_int_equal(x.sz, 12);
    assert_int_equal(x.l, -3);
    assert_string_equal(x.str, "hello");
    assert_int_equal(x.choice, 1);
    assert_true(x.pair_lo == 1.5 && x.pair_hi == 2.5);
    assert_int_equal(x.n_list, 3);
    assert_true(x.list[0] == 1.0 && x.list[2] == 3.0);
    assert_int_equal(x.n_names, 2); /* the empty name is skipped */
    assert_string_equal(x.names[0], "a");
    assert_string_equal(x.names[1], "b");
    assert_int_equal(x.n_rep, 2);
    assert_string_equal(x.rep[1], "r2");
    assert_true(x.called == 0.5);
    /* --params and --set in command-line order */
    assert_int_equal(x.mo.n, 2);
    assert_string_equal(x.mo.items[0], "k=1");
    assert_int_equal(x.mo.is_file[0], 0);
    assert_string_equal(x.mo.items[1], "f.cfg");
    assert_int_equal(x.mo.is_file[1], 1);
    assert_string_equal(x.out, "out");
    assert_int_equal(p.n_operands, 1);
    assert_string_equal(p.operands[0], "operand");
    assert_int_equal(x.finished, 2); /* finish ran, saw --flag */
    cli_parsed_free(&p);

    /* Defaults stay where nothing is given; a repeated scalar: the last wins. */
    rc = parse(&x, &p, NULL, "--num", "1", "--num", "3", "-o", "d", (char *)NULL);
    assert_int_equal(rc, 0);
    assert_true(x.num == 3.0);
    assert_int_equal(x.whole, 2);
    assert_string_equal(x.str, "default");
    assert_int_equal(x.finished, 1);
    cli_parsed_free(&p);
}

/* One usage line containing @p frag, exit 2. */
static void expect_usage(const char *frag, ...)
{
    char *argv[32];
    int argc = 0;
    argv[argc++] = (char *)"test";
    va_list ap;
    va_start(ap, frag);
    for (char *a; (a = va_arg(ap, char *)) != NULL;)
        argv[argc++] = a;
    va_end(ap);
    argv[argc] = NULL;
    tctx x;
    memset(&x, 0, sizeof x);
    cli_parsed p;
    capture_begin();
    int rc = cli_parse(&TCMD, argc, argv, &x, &p);
    char *m = capture_end();
    cli_parsed_free(&p);
    if (rc != CLI_EXIT_USAGE || count_lines(m) != 1 || !strstr(m, frag) ||
        strncmp(m, "mrsusp test: ", 13) != 0)
        fail_msg("expected one usage line with '%s', got exit %d: %s", frag, rc, m);
    free(m);
}

static void test_errors_name_the_option(void **state)
{
    (void)state;
    expect_usage("--num: 'abc' is not a number", "--num", "abc", "-o", "d", (char *)NULL);
    expect_usage("--num: 'inf' is not a number", "--num", "inf", "-o", "d", (char *)NULL);
    expect_usage("--num: -2 must be >= 0", "--num", "-2", "-o", "d", (char *)NULL);
    expect_usage("--whole: 9 is outside [1, 5]", "--whole", "9", "-o", "d", (char *)NULL);
    expect_usage("--whole: '2.5' is not a whole number", "--whole", "2.5", "-o", "d",
                 (char *)NULL);
    expect_usage("--uint: -1 must be >= 0", "--uint", "-1", "-o", "d", (char *)NULL);
    expect_usage("--uint: 4294967296 is too large", "--uint", "4294967296", "-o", "d",
                 (char *)NULL);
    expect_usage("--pick: 'c' is not one of a, b", "--pick", "c", "-o", "d", (char *)NULL);
    expect_usage("--pair: '1' is not LO,HI", "--pair", "1", "-o", "d", (char *)NULL);
    expect_usage("--pair: '1,2,3' is not LO,HI", "--pair", "1,2,3", "-o", "d", (char *)NULL);
    expect_usage("--list: at most 4 values", "--list", "1,2,3,4,5", "-o", "d", (char *)NULL);
    expect_usage("--list: cannot read '1,,2'", "--list", "1,,2", "-o", "d", (char *)NULL);
    expect_usage("--names: needs at least one name", "--names", ",", "-o", "d", (char *)NULL);
    expect_usage("--rep: at most 2", "--rep", "a", "--rep", "b", "--rep", "c", "-o", "d",
                 (char *)NULL);
    expect_usage("--call: 'x' is not a number", "--call", "x", "-o", "d", (char *)NULL);
    expect_usage("option '--num' needs a value", "-o", "d", "--num", (char *)NULL);
    expect_usage("unknown option '--bogus'", "--bogus", "-o", "d", (char *)NULL);
    expect_usage("unknown option '-z'", "-z", "-o", "d", (char *)NULL);
    expect_usage("missing -o DIR", (char *)NULL);
    expect_usage("unexpected argument 'two'", "-o", "d", "one", "two", (char *)NULL);
    /* finish's own checks */
    expect_usage("--pick b: not with --flag", "--pick", "b", "-f", "-o", "d", (char *)NULL);
}

static void test_names_are_exact(void **state)
{
    (void)state;
    /* getopt_long would take any unique prefix: --pai for --pair, --li for --list */
    expect_usage("unknown option '--pai'", "--pai", "1,2", "-o", "d", (char *)NULL);
    expect_usage("unknown option '--li'", "--li=1", "-o", "d", (char *)NULL);
    expect_usage("unknown option '--fla'", "--fla", "-o", "d", (char *)NULL);
    expect_usage("unknown option '--nu'", "-o", "d", "--nu", "1", (char *)NULL);
    /* the whole name, in both forms, and an option value that looks like one */
    tctx x;
    cli_parsed p;
    assert_int_equal(parse(&x, &p, NULL, "--str", "--num", "--num=2", "-o", "d", (char *)NULL),
                     0);
    assert_string_equal(x.str, "--num");
    assert_true(x.num == 2.0);
    cli_parsed_free(&p);
}

static void test_help(void **state)
{
    (void)state;
    tctx x;
    cli_parsed p;
    char *msg;
    /* --help anywhere: printed (to stdout), nothing on stderr */
    assert_int_equal(parse(&x, &p, &msg, "--num", "1", "--help", (char *)NULL), CLI_SHOWN_HELP);
    assert_string_equal(msg, "");
    free(msg);
    cli_parsed_free(&p);
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    cli_help(&TCMD, f);
    fclose(f);
    assert_non_null(strstr(buf, "usage: mrsusp test [options] ARG\n\nA test command.\n"));
    assert_non_null(strstr(buf, "\nTest:\n  -f, --flag"));
    assert_non_null(strstr(buf, "  --num X|auto          a number\n"));
    assert_non_null(strstr(buf, "  -o DIR                output\n"));
    assert_non_null(strstr(buf, "\n  A note after the rows.\n"));
    assert_non_null(strstr(buf, "\nModel:\n  --params FILE"));
    /* -h, --help closes the last section */
    assert_non_null(strstr(buf, "  -h, --help            this help\n"));
    assert_true(strstr(buf, "--set") < strstr(buf, "-h, --help"));
    free(buf);
}

/* The test command's library check: num below the pair's upper end when a
 * list is given, the whole number not 3, and not 4 with pick a. */
static mrs_status tcheck(void *ctx, void *user, mrs_error *err)
{
    const tctx *x = ctx;
    if (user) /* a refusal no option causes */
        return mrs_error_set(err, *(const mrs_status *)user, "the input is bad");
    if (x->whole == 3)
        return mrs_error_set(err, MRS_EINVAL, "whole: 3 is unlucky");
    if (x->whole == 4 && x->choice == 1)
        return mrs_error_set(err, MRS_EINVAL, "whole 4 and pick a clash");
    if (x->n_list && !(x->num < x->pair_hi))
        return mrs_error_set(err, MRS_ERANGE, "num %g must be below pair_hi %g", x->num,
                             x->pair_hi);
    return MRS_OK;
}

static char *settings_error(int *rc, const mrs_status *always, ...)
{
    char *argv[32];
    int argc = 0;
    argv[argc++] = (char *)"test";
    va_list ap;
    va_start(ap, always);
    for (char *a; (a = va_arg(ap, char *)) != NULL;)
        argv[argc++] = a;
    va_end(ap);
    argv[argc] = NULL;
    tctx x;
    memset(&x, 0, sizeof x);
    cli_parsed p;
    capture_begin();
    assert_int_equal(cli_parse(&TCMD, argc, argv, &x, &p), 0);
    mrs_error e;
    mrs_error_clear(&e);
    assert_int_not_equal(tcheck(&x, (void *)always, &e), MRS_OK);
    *rc = cli_settings_error(&p, NULL, tcheck, (void *)always, &e);
    cli_parsed_free(&p);
    return capture_end();
}

static void test_library_refusals_name_the_option(void **state)
{
    (void)state;
    int rc;
    /* one option at fault: named with its value, the field name dropped */
    char *m = settings_error(&rc, NULL, "--whole", "3", "-o", "d", (char *)NULL);
    assert_int_equal(rc, CLI_EXIT_USAGE);
    assert_non_null(strstr(m, "mrsusp test: --whole 3: 3 is unlucky"));
    assert_int_equal(count_lines(m), 1);
    free(m);
    /* two that clash: either alone would pass, so both are named, in order */
    m = settings_error(&rc, NULL, "--pick", "a", "--num", "2", "--whole", "4", "-o", "d",
                       (char *)NULL);
    assert_int_equal(rc, CLI_EXIT_USAGE);
    assert_non_null(strstr(m, "mrsusp test: --pick a, --whole 4: whole 4 and pick a clash"));
    free(m);
    /* only the option whose removal helps (the default pair_hi 0 is below
     * num's default 7, so dropping --pair does not) */
    m = settings_error(&rc, NULL, "--list", "1", "--pair", "0,0", "-o", "d", (char *)NULL);
    assert_int_equal(rc, CLI_EXIT_USAGE);
    assert_non_null(strstr(m, "mrsusp test: --list 1: num 7 must be below"));
    free(m);
    /* no option at fault: the message as it is; a usage error for EINVAL,
     * a failure (exit 1) otherwise */
    const mrs_status inval = MRS_EINVAL, range = MRS_ERANGE;
    m = settings_error(&rc, &inval, "--whole", "4", "-o", "d", (char *)NULL);
    assert_int_equal(rc, CLI_EXIT_USAGE);
    assert_non_null(strstr(m, "mrsusp test: the input is bad"));
    free(m);
    m = settings_error(&rc, &range, "--whole", "4", "-o", "d", (char *)NULL);
    assert_int_equal(rc, CLI_EXIT_FAIL);
    assert_non_null(strstr(m, "mrsusp test: the input is bad"));
    free(m);
}

static void test_rebuild_with_other_defaults(void **state)
{
    (void)state;
    tctx x;
    cli_parsed p;
    assert_int_equal(parse(&x, &p, NULL, "--whole", "4", "-f", "-o", "d", (char *)NULL), 0);
    const double def = 42.0;
    mrs_error e;
    assert_int_equal(cli_rebuild(&p, &x, &def, CLI_NONE, &e), MRS_OK);
    assert_true(x.num == 42.0); /* the new default */
    assert_int_equal(x.whole, 4); /* the options on top */
    assert_int_equal(x.flag, 1);
    assert_int_equal(x.finished, 2);
    assert_int_equal(cli_rebuild(&p, &x, NULL, 1, &e), MRS_OK); /* without -f */
    assert_int_equal(x.flag, 0);
    assert_int_equal(x.finished, 1);
    assert_true(x.num == 7.0);
    cli_parsed_free(&p);
}

static void test_broken_tables_refused(void **state)
{
    (void)state;
    static const cli_section picks_missing[] = {{"X:", TROWS, 0, "num nosuch", NULL}, {0}};
    static const cli_section twice[] = {
        {"X:", TROWS, 0, "num", NULL}, {"Y:", TROWS, 0, "whole num", NULL}, {0}};
    static const cli_opt clash[] = {
        {.kind = CLI_FLAG, .name = "other", .short_name = 'f', .help = "x"}, {0}};
    static const cli_section short_twice[] = {
        {"X:", TROWS, 0, "flag", NULL}, {NULL, clash, 0, NULL, NULL}, {0}};
    const cli_section *bad[] = {picks_missing, twice, short_twice};
    const char *frag[] = {"'nosuch'", "--num is defined twice", "--other is defined twice"};
    for (size_t k = 0; k < 3; k++) {
        cli_command c = TCMD;
        c.sections = bad[k];
        cli_entry *v = NULL;
        size_t n = 7;
        mrs_error e;
        assert_int_equal(cli_entries(&c, &v, &n, &e), MRS_EINVAL);
        assert_null(v);
        assert_int_equal(n, 0);
        if (!strstr(e.msg, frag[k]))
            fail_msg("table %zu: '%s' lacks '%s'", k, e.msg, frag[k]);
    }
}

/* ----------------------------------------------- the commands' own tables */

static const cli_command *const COMMANDS[] = {
    &CLI_SIMULATE,     &CLI_IDENTIFY,          &CLI_FIT,
    &CLI_LOAD_STUDY,   &CLI_PARAMS,            &CLI_DAMPER_LOOPS,
    &CLI_DAMPER_FIT,   &CLI_DAMPER_MODULATION, &CLI_DAMPER_BENCHMARK,
    &CLI_REPRODUCE,    &CLI_SPATH,             &CLI_CONTROL,
    &CLI_SWEEP};

/* Columns of a UTF-8 line. */
static size_t width(const char *s, size_t n)
{
    size_t w = 0;
    for (size_t i = 0; i < n; i++)
        w += ((unsigned char)s[i] & 0xC0) != 0x80;
    return w;
}

/* Whether @p help has a line starting with "  LABEL" followed by a blank,
 * a comma or the end of the line. */
static int help_lists(const char *help, const char *label)
{
    size_t n = strlen(label);
    for (const char *l = help; l && *l; l = strchr(l, '\n') ? strchr(l, '\n') + 1 : NULL) {
        const char *t = l;
        if (strncmp(t, "  ", 2) != 0)
            continue;
        t += 2;
        if (t[0] == '-' && t[1] != '-' && t[1] && t[2] == ',' && t[3] == ' ' &&
            strncmp(label, "--", 2) == 0)
            t += 4; /* "-h, --help" */
        if (strncmp(t, label, n) == 0 && (t[n] == ' ' || t[n] == ',' || t[n] == '\n'))
            return 1;
    }
    return 0;
}

static void test_command_tables(void **state)
{
    (void)state;
    for (size_t c = 0; c < sizeof COMMANDS / sizeof COMMANDS[0]; c++) {
        const cli_command *cmd = COMMANDS[c];
        cli_entry *v = NULL;
        size_t n = 0;
        mrs_error e;
        if (cli_entries(cmd, &v, &n, &e))
            fail_msg("%s: %s", cmd->name, e.msg);
        char *help = NULL;
        size_t len = 0;
        FILE *f = open_memstream(&help, &len);
        cli_help(cmd, f);
        fclose(f);
        /* every line under 80 columns */
        for (const char *l = help; *l;) {
            size_t k = strcspn(l, "\n");
            if (width(l, k) >= 80)
                fail_msg("%s --help: a line of %zu columns: %.*s", cmd->name, width(l, k), (int)k,
                         l);
            l += k + (l[k] == '\n');
        }
        for (size_t i = 0; i < n; i++) {
            const cli_opt *o = v[i].opt;
            char label[64];
            cli_opt_label(o, label, sizeof label);
            /* in the help, with its placeholder and a help line */
            if (!help_lists(help, label))
                fail_msg("%s: %s is not in --help", cmd->name, label);
            if (!o->help || !o->help[0])
                fail_msg("%s: %s has no help line", cmd->name, label);
            if (o->kind != CLI_FLAG && !o->arg)
                fail_msg("%s: %s takes a value but has no placeholder", cmd->name, label);
            /* accepted by the parser (the getopt array): whatever else it
             * says, never "unknown option" */
            if (strcmp(label, "--help") == 0)
                continue;
            char *argv[] = {(char *)cmd->name, label, (char *)"1", NULL};
            void *ctx = calloc(1, cmd->ctx_size);
            cli_parsed p;
            capture_begin();
            int rc = cli_parse(cmd, 3, argv, ctx, &p);
            char *m = capture_end();
            if (strstr(m, "unknown option"))
                fail_msg("%s: %s is refused as unknown: %s", cmd->name, label, m);
            (void)rc;
            free(m);
            cli_parsed_free(&p);
            free(ctx);
        }
        /* and nothing in the help that the parser does not know */
        for (const char *l = help; *l;) {
            size_t k = strcspn(l, "\n");
            if (k > 3 && l[0] == ' ' && l[1] == ' ' && l[2] == '-') {
                char label[64];
                size_t m = strcspn(l + 2, " ,\n");
                snprintf(label, sizeof label, "%.*s", (int)m, l + 2);
                int known = 0;
                for (size_t i = 0; i < n && !known; i++) {
                    char lb[64];
                    known = strcmp(cli_opt_label(v[i].opt, lb, sizeof lb), label) == 0 ||
                            (v[i].opt->short_name && label[1] == v[i].opt->short_name &&
                             label[2] == '\0');
                }
                if (!known)
                    fail_msg("%s --help lists %s, which is not an option", cmd->name, label);
            }
            l += k + (l[k] == '\n');
        }
        print_message("%s: %zu options\n", cmd->name, n);
        free(help);
        free(v);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_kind),
        cmocka_unit_test(test_errors_name_the_option),
        cmocka_unit_test(test_names_are_exact),
        cmocka_unit_test(test_help),
        cmocka_unit_test(test_library_refusals_name_the_option),
        cmocka_unit_test(test_rebuild_with_other_defaults),
        cmocka_unit_test(test_broken_tables_refused),
        cmocka_unit_test(test_command_tables),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
