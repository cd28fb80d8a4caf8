/* The option engine (options.h): one table per command gives the getopt_long
 * array, the parsing and the --help text. */
#include "options.h"

#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"

/* Help layout: option column, help column, and the width every line stays
 * under (80 columns). */
#define HELP_INDENT 2
#define HELP_COLUMN 24
#define HELP_WIDTH 79

/* -h, --help: added to every command, last. */
static const cli_opt HELP_ROW = {
    .kind = CLI_FLAG, .name = "help", .short_name = 'h', .help = "this help"};

/* Rows a command's parser needs: base 256 keeps getopt's values clear of the
 * short option characters. */
enum { LONG_BASE = 256 };

const char *cli_opt_label(const cli_opt *o, char *buf, size_t cap)
{
    if (o->name)
        snprintf(buf, cap, "--%s", o->name);
    else
        snprintf(buf, cap, "-%c", o->short_name);
    return buf;
}

static int takes_value(const cli_opt *o)
{
    return o->kind != CLI_FLAG;
}

/* ---- the rows of a command ------------------------------------------------ */

static const cli_opt *find_row(const cli_opt *rows, const char *name, size_t len)
{
    for (const cli_opt *o = rows; o->kind != CLI_END; o++) {
        if (o->name && strlen(o->name) == len && strncmp(o->name, name, len) == 0)
            return o;
        if (!o->name && len == 1 && name[0] == o->short_name)
            return o;
    }
    return NULL;
}

static mrs_status push_entry(cli_entry **v, size_t *n, size_t *cap, const cli_opt *o,
                             size_t base, const cli_section *sec, mrs_error *err)
{
    if (*n == *cap) {
        size_t nc = *cap ? 2 * *cap : 32;
        cli_entry *p = mrs_realloc(*v, nc * sizeof *p);
        if (!p)
            return mrs_error_set(err, MRS_ENOMEM, "out of memory");
        *v = p;
        *cap = nc;
    }
    (*v)[(*n)++] = (cli_entry){o, base, sec};
    return MRS_OK;
}

static mrs_status check_unique(const cli_command *c, const cli_entry *v, size_t n,
                               mrs_error *err)
{
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < i; j++) {
            const cli_opt *a = v[i].opt, *b = v[j].opt;
            if ((a->name && b->name && strcmp(a->name, b->name) == 0) ||
                (a->short_name && a->short_name == b->short_name)) {
                char l[64];
                return mrs_error_set(err, MRS_EINVAL, "%s: option table: %s is defined twice",
                                     c->name, cli_opt_label(a, l, sizeof l));
            }
        }
    return MRS_OK;
}

mrs_status cli_entries(const cli_command *c, cli_entry **out, size_t *n, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    cli_entry *v = NULL;
    size_t cap = 0;
    *n = 0;
    mrs_status st = MRS_OK;
    for (const cli_section *s = c->sections; !st && s->rows; s++) {
        if (!s->only) {
            for (const cli_opt *o = s->rows; !st && o->kind != CLI_END; o++)
                st = push_entry(&v, n, &cap, o, s->base, s, err);
            continue;
        }
        for (const char *t = s->only; !st && *t;) {
            while (*t == ' ')
                t++;
            size_t len = strcspn(t, " ");
            if (!len)
                break;
            const cli_opt *o = find_row(s->rows, t, len);
            if (!o)
                st = mrs_error_set(err, MRS_EINVAL,
                                   "%s: option table: section '%s' picks '%.*s', which its group "
                                   "does not have",
                                   c->name, s->title ? s->title : "(continued)", (int)len, t);
            else
                st = push_entry(&v, n, &cap, o, s->base, s, err);
            t += len;
        }
    }
    if (!st)
        st = push_entry(&v, n, &cap, &HELP_ROW, 0, NULL, err);
    if (!st)
        st = check_unique(c, v, *n, err);
    if (st) {
        mrs_free(v);
        *n = 0;
        v = NULL;
    }
    *out = v;
    return st;
}

/* ---- values --------------------------------------------------------------- */

static void *field(void *ctx, size_t base, size_t offset)
{
    return (char *)ctx + base + offset;
}

static mrs_status parse_number(const char *label, const char *s, double *out, mrs_error *err)
{
    char *end;
    errno = 0;
    double x = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(x))
        return mrs_error_set(err, MRS_EINVAL, "%s: '%s' is not a number", label, s);
    *out = x;
    return MRS_OK;
}

/* The CLI's own range (cli_opt.check) and, for whole numbers, the type's. */
static mrs_status check_range(const cli_opt *o, const char *label, double x, double tlo,
                              double thi, mrs_error *err)
{
    double lo = (o->check & CLI_MIN) ? fmax(o->lo, tlo) : tlo;
    double hi = (o->check & CLI_MAX) ? fmin(o->hi, thi) : thi;
    if (x >= lo && x <= hi)
        return MRS_OK;
    if (isfinite(lo) && isfinite(hi) && (o->check & (CLI_MIN | CLI_MAX)) == (CLI_MIN | CLI_MAX))
        return mrs_error_set(err, MRS_EINVAL, "%s: %.15g is outside [%.15g, %.15g]", label, x,
                             lo, hi);
    if (x < lo)
        return mrs_error_set(err, MRS_EINVAL, "%s: %.15g must be >= %.15g", label, x, lo);
    return mrs_error_set(err, MRS_EINVAL, "%s: %.15g is too large (at most %.15g)", label, x, hi);
}

static const cli_word *find_word(const cli_word *w, const char *s)
{
    for (; w && w->word; w++)
        if (strcmp(w->word, s) == 0)
            return w;
    return NULL;
}

static mrs_status apply_double(const cli_opt *o, const char *label, const char *arg, double *dst,
                               mrs_error *err)
{
    const cli_word *w = find_word(o->words, arg);
    if (w) {
        *dst = w->value;
        return MRS_OK;
    }
    double x = 0.0;
    mrs_status st = parse_number(label, arg, &x, err);
    if (!st)
        st = check_range(o, label, x, -HUGE_VAL, HUGE_VAL, err);
    if (!st)
        *dst = x;
    return st;
}

static mrs_status apply_whole(const cli_opt *o, const char *label, const char *arg, void *dst,
                              mrs_error *err)
{
    char *end;
    errno = 0;
    long x = strtol(arg, &end, 10);
    if (end == arg || *end != '\0' || errno == ERANGE)
        return mrs_error_set(err, MRS_EINVAL, "%s: '%s' is not a whole number", label, arg);
    double tlo = (double)LONG_MIN, thi = (double)LONG_MAX;
    switch (o->kind) {
    case CLI_INT: tlo = (double)INT_MIN; thi = (double)INT_MAX; break;
    case CLI_UINT: tlo = 0.0; thi = (double)UINT_MAX; break;
    case CLI_ULONG:
    case CLI_SIZE: tlo = 0.0; break;
    default: break;
    }
    mrs_status st = check_range(o, label, (double)x, tlo, thi, err);
    if (st)
        return st;
    switch (o->kind) {
    case CLI_INT: *(int *)dst = (int)x; break;
    case CLI_UINT: *(unsigned *)dst = (unsigned)x; break;
    case CLI_ULONG: *(unsigned long *)dst = (unsigned long)x; break;
    case CLI_SIZE: *(size_t *)dst = (size_t)x; break;
    default: *(long *)dst = x; break;
    }
    return MRS_OK;
}

static mrs_status apply_choice(const cli_opt *o, const char *label, const char *arg, int *dst,
                               mrs_error *err)
{
    const cli_word *w = find_word(o->words, arg);
    if (w) {
        *dst = (int)w->value;
        return MRS_OK;
    }
    char list[256] = "";
    for (const cli_word *k = o->words; k && k->word; k++) {
        size_t n = strlen(list);
        snprintf(list + n, sizeof list - n, "%s%s", n ? ", " : "", k->word);
    }
    return mrs_error_set(err, MRS_EINVAL, "%s: '%s' is not one of %s", label, arg, list);
}

/* "a,b": one token at *p (copied into buf), *p moved past it and its comma. */
static int next_token(const char **p, char *buf, size_t cap, size_t *len)
{
    const char *c = strchr(*p, ',');
    *len = c ? (size_t)(c - *p) : strlen(*p);
    if (*len == 0 || *len >= cap)
        return 0;
    memcpy(buf, *p, *len);
    buf[*len] = '\0';
    *p = c ? c + 1 : NULL;
    return 1;
}

static mrs_status apply_pair(const cli_opt *o, const char *label, const char *arg, void *base,
                             mrs_error *err)
{
    double v[2];
    const char *p = arg;
    char buf[64];
    size_t len;
    for (int k = 0; k < 2; k++) {
        if (!p || !next_token(&p, buf, sizeof buf, &len) || parse_number(label, buf, &v[k], NULL))
            return mrs_error_set(err, MRS_EINVAL, "%s: '%s' is not LO,HI (two numbers)", label,
                                 arg);
    }
    if (p)
        return mrs_error_set(err, MRS_EINVAL, "%s: '%s' is not LO,HI (two numbers)", label, arg);
    *(double *)field(base, 0, o->offset) = v[0];
    *(double *)field(base, 0, o->offset2) = v[1];
    return MRS_OK;
}

static mrs_status apply_list(const cli_opt *o, const char *label, const char *arg, void *base,
                             mrs_error *err)
{
    double *out = field(base, 0, o->offset);
    size_t *n = field(base, 0, o->offset2);
    size_t k = 0;
    char buf[64];
    size_t len;
    for (const char *p = arg; p && *p;) {
        if (!next_token(&p, buf, sizeof buf, &len))
            return mrs_error_set(err, MRS_EINVAL, "%s: cannot read '%s'", label, arg);
        if (k >= o->max)
            return mrs_error_set(err, MRS_EINVAL, "%s: at most %zu values", label, o->max);
        mrs_status st = apply_double(o, label, buf, &out[k], err);
        if (st)
            return st;
        k++;
    }
    if (k == 0)
        return mrs_error_set(err, MRS_EINVAL, "%s: needs at least one value", label);
    *n = k;
    return MRS_OK;
}

/* NAMES: @p split holds the names separated by NULs (@p len bytes). */
static mrs_status apply_names(const cli_opt *o, const char *label, const char *split, size_t len,
                              void *base, mrs_error *err)
{
    const char **names = field(base, 0, o->offset);
    size_t *n = field(base, 0, o->offset2);
    size_t k = 0;
    for (const char *t = split; t < split + len; t += strlen(t) + 1) {
        if (!*t)
            continue;
        if (k >= o->max)
            return mrs_error_set(err, MRS_EINVAL, "%s: at most %zu names", label, o->max);
        names[k++] = t;
    }
    if (k == 0)
        return mrs_error_set(err, MRS_EINVAL, "%s: needs at least one name", label);
    *n = k;
    return MRS_OK;
}

static mrs_status apply(const cli_given *g, void *ctx, mrs_error *err)
{
    const cli_opt *o = g->opt;
    void *base = field(ctx, g->base, 0);
    void *dst = field(ctx, g->base, o->offset);
    char label[64];
    cli_opt_label(o, label, sizeof label);
    switch (o->kind) {
    case CLI_FLAG: *(int *)dst = o->ival; return MRS_OK;
    case CLI_DOUBLE: return apply_double(o, label, g->arg, dst, err);
    case CLI_INT:
    case CLI_UINT:
    case CLI_ULONG:
    case CLI_SIZE:
    case CLI_LONG: return apply_whole(o, label, g->arg, dst, err);
    case CLI_STRING: *(const char **)dst = g->arg; return MRS_OK;
    case CLI_CHOICE: return apply_choice(o, label, g->arg, dst, err);
    case CLI_PAIR: return apply_pair(o, label, g->arg, base, err);
    case CLI_LIST: return apply_list(o, label, g->arg, base, err);
    case CLI_NAMES: return apply_names(o, label, g->split, strlen(g->arg), base, err);
    case CLI_REPEAT: {
        size_t *n = field(base, 0, o->offset2);
        if (*n >= o->max)
            return mrs_error_set(err, MRS_EINVAL, "%s: at most %zu of them", label, o->max);
        ((const char **)dst)[(*n)++] = g->arg;
        return MRS_OK;
    }
    case CLI_MODEL: {
        cli_model_opts *m = dst;
        if (m->n >= sizeof m->items / sizeof m->items[0])
            return mrs_error_set(err, MRS_EINVAL, "too many --params/--set options");
        m->items[m->n] = g->arg;
        m->is_file[m->n] = o->ival;
        m->n++;
        return MRS_OK;
    }
    case CLI_CALL: return o->call(o, g->arg, base, err);
    case CLI_END: break;
    }
    return mrs_error_set(err, MRS_EINVAL, "%s: bad option table", label);
}

mrs_status cli_opt_number(const cli_opt *o, const char *arg, double *out, mrs_error *err)
{
    char label[64];
    cli_opt_label(o, label, sizeof label);
    double x = 0.0;
    mrs_status st = parse_number(label, arg, &x, err);
    if (!st)
        st = check_range(o, label, x, -HUGE_VAL, HUGE_VAL, err);
    if (!st)
        *out = x;
    return st;
}

mrs_status cli_refused(const cli_opt *o, const mrs_error *e, mrs_error *err)
{
    char l[64];
    return mrs_error_set(err, MRS_EINVAL, "%s: %s", cli_opt_label(o, l, sizeof l),
                         cli_strip_key(e->msg));
}

mrs_status cli_opt_whole(const cli_opt *o, const char *arg, long *out, mrs_error *err)
{
    char label[64];
    cli_opt_label(o, label, sizeof label);
    const cli_opt as_long = {.kind = CLI_LONG, .check = o->check, .lo = o->lo, .hi = o->hi};
    return apply_whole(&as_long, label, arg, out, err);
}

/* ---- parsing -------------------------------------------------------------- */

void cli_parsed_free(cli_parsed *p)
{
    if (!p)
        return;
    for (size_t i = 0; i < p->n_given; i++)
        mrs_free(p->given[i].split);
    mrs_free(p->given);
    mrs_free(p->operands);
    memset(p, 0, sizeof *p);
}

static mrs_status record(cli_parsed *p, const cli_entry *e, const char *arg, size_t *cap,
                         mrs_error *err)
{
    if (p->n_given == *cap) {
        size_t nc = *cap ? 2 * *cap : 16;
        cli_given *g = mrs_realloc(p->given, nc * sizeof *g);
        if (!g)
            return mrs_error_set(err, MRS_ENOMEM, "out of memory");
        p->given = g;
        *cap = nc;
    }
    cli_given *g = &p->given[p->n_given];
    *g = (cli_given){e->opt, e->base, arg, NULL};
    if (e->opt->kind == CLI_NAMES) {
        g->split = mrs_strdup(arg);
        if (!g->split)
            return mrs_error_set(err, MRS_ENOMEM, "out of memory");
        for (char *c = g->split; *c; c++)
            if (*c == ',')
                *c = '\0';
    }
    p->n_given++;
    return MRS_OK;
}

/* The command-line element getopt_long just read a long option from: the
 * option itself, not its value. */
static const char *long_element(char **argv, int takes)
{
    const char *last = argv[optind - 1];
    if (!takes || (strncmp(last, "--", 2) == 0 && strchr(last, '=') &&
                   optarg == strchr(last, '=') + 1))
        return last;
    return argv[optind - 2];
}

/* getopt_long takes any unique prefix ("--out" for "--output"): refuse
 * anything but the whole name. */
static int exact(const char *elem, const char *name)
{
    size_t n = strlen(name);
    return strncmp(elem + 2, name, n) == 0 && (elem[2 + n] == '\0' || elem[2 + n] == '=');
}

static int unknown(const char *cmd, const char *elem)
{
    size_t n = strcspn(elem, "=");
    return cli_usage_error(cmd, "unknown option '%.*s'", (int)n, elem);
}

/* getopt_long's array and short-option string for @p v. */
static int build_getopt(const cli_entry *v, size_t n, struct option **lo, char **so)
{
    *lo = mrs_calloc(n + 1, sizeof **lo);
    *so = mrs_malloc(3 * n + 2);
    if (!*lo || !*so)
        return -1;
    size_t k = 0, s = 0;
    (*so)[s++] = ':'; /* a missing value is ':', not '?' */
    for (size_t i = 0; i < n; i++) {
        const cli_opt *o = v[i].opt;
        if (o->name)
            (*lo)[k++] = (struct option){o->name, takes_value(o) ? required_argument : no_argument,
                                         NULL, LONG_BASE + (int)i};
        if (o->short_name) {
            (*so)[s++] = o->short_name;
            if (takes_value(o))
                (*so)[s++] = ':';
        }
    }
    (*so)[s] = '\0';
    return 0;
}

static size_t short_entry(const cli_entry *v, size_t n, int c)
{
    for (size_t i = 0; i < n; i++)
        if (v[i].opt->short_name == c)
            return i;
    return CLI_NONE;
}

/* The getopt loop: every option recorded and applied in order. */
static int parse_options(const cli_command *c, const cli_entry *v, size_t n, int argc,
                         char **argv, void *ctx, cli_parsed *p)
{
    struct option *lo = NULL;
    char *so = NULL;
    int rc = 0;
    size_t cap = 0;
    if (build_getopt(v, n, &lo, &so)) {
        rc = cli_usage_error(c->name, "out of memory");
        goto done;
    }
    optind = 0; /* 0: a full reset of GNU getopt (each command parses afresh) */
    opterr = 0;
    int ch;
    while (!rc && (ch = getopt_long(argc, argv, so, lo, NULL)) != -1) {
        size_t k = ch >= LONG_BASE ? (size_t)(ch - LONG_BASE) : short_entry(v, n, ch);
        if (ch == ':' || ch == '?' || k == CLI_NONE) {
            rc = cli_option_error(c->name, ch, argv);
            break;
        }
        const cli_opt *o = v[k].opt;
        if (ch >= LONG_BASE) {
            const char *elem = long_element(argv, takes_value(o));
            if (!exact(elem, o->name)) {
                rc = unknown(c->name, elem);
                break;
            }
        }
        if (o == &HELP_ROW) {
            cli_help(c, stdout);
            rc = CLI_SHOWN_HELP;
            break;
        }
        mrs_error e;
        mrs_error_clear(&e);
        if (record(p, &v[k], takes_value(o) ? optarg : NULL, &cap, &e) ||
            apply(&p->given[p->n_given - 1], ctx, &e))
            rc = cli_usage_error(c->name, "%s", e.msg);
    }
done:
    mrs_free(lo);
    mrs_free(so);
    return rc;
}

static int check_operands(const cli_command *c, int argc, char **argv, cli_parsed *p)
{
    size_t n = optind < argc ? (size_t)(argc - optind) : 0;
    if (n < c->min_operands)
        return cli_usage_error(c->name, "%s", c->missing_operand ? c->missing_operand
                                                                  : "missing an argument");
    if (n > c->max_operands)
        return cli_usage_error(c->name, "unexpected argument '%s'",
                               argv[optind + (int)c->max_operands]);
    p->operands = mrs_calloc(n + 1, sizeof *p->operands);
    if (!p->operands)
        return cli_usage_error(c->name, "out of memory");
    for (size_t i = 0; i < n; i++)
        p->operands[i] = argv[optind + (int)i];
    p->n_operands = n;
    return 0;
}

static int check_required(const cli_command *c, const cli_entry *v, size_t n,
                          const cli_parsed *p)
{
    for (size_t i = 0; i < n; i++) {
        const cli_opt *o = v[i].opt;
        int given = 0;
        for (size_t k = 0; k < p->n_given && !given; k++)
            given = p->given[k].opt == o;
        if (o->required && !given) {
            char l[64];
            return cli_usage_error(c->name, "missing %s %s", cli_opt_label(o, l, sizeof l),
                                   o->arg ? o->arg : "");
        }
    }
    return 0;
}

int cli_parse(const cli_command *c, int argc, char **argv, void *ctx, cli_parsed *p)
{
    memset(p, 0, sizeof *p);
    p->cmd = c;
    cli_entry *v = NULL;
    size_t n = 0;
    mrs_error e;
    mrs_error_clear(&e);
    if (cli_entries(c, &v, &n, &e))
        return cli_usage_error(c->name, "%s", e.msg);
    c->init(ctx, NULL);
    int rc = parse_options(c, v, n, argc, argv, ctx, p);
    if (!rc)
        rc = check_operands(c, argc, argv, p);
    if (!rc)
        rc = check_required(c, v, n, p);
    if (!rc && c->finish && c->finish(ctx, p, CLI_NONE, &e)) {
        if (e.code == MRS_EINVAL || e.code == MRS_ENOTFOUND)
            rc = cli_usage_error(c->name, "%s", e.msg);
        else
            rc = cli_fail(c->name, &e);
    }
    mrs_free(v);
    return rc;
}

mrs_status cli_rebuild(const cli_parsed *p, void *ctx, const void *user, size_t skip,
                       mrs_error *err)
{
    const cli_command *c = p->cmd;
    memset(ctx, 0, c->ctx_size);
    c->init(ctx, user);
    for (size_t k = 0; k < p->n_given; k++) {
        if (k == skip)
            continue;
        mrs_status st = apply(&p->given[k], ctx, err);
        if (st)
            return st;
    }
    return c->finish ? c->finish(ctx, p, skip, err) : MRS_OK;
}

int cli_was_given(const cli_parsed *p, size_t skip, const char *name)
{
    for (size_t k = 0; k < p->n_given; k++)
        if (k != skip && p->given[k].opt->name && strcmp(p->given[k].opt->name, name) == 0)
            return 1;
    return 0;
}

/* ---- refusals of the library, as usage errors naming the option ----------- */

static int key_start(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }

/* The message after its leading library key: "fs_target: ", "h1.cond_max: ",
 * "band_lo, band_hi: " (the option the user gave is named instead). */
const char *cli_strip_key(const char *msg)
{
    const char *c = msg;
    for (;;) {
        if (!key_start(*c))
            return msg;
        while (key_start(*c) || (*c >= '0' && *c <= '9') || (*c == '.' && key_start(c[1])))
            c++;
        if (c[0] == ':' && c[1] == ' ')
            return c + 2;
        if (c[0] != ',' || c[1] != ' ')
            return msg;
        c += 2; /* the next key of a list */
    }
}

int cli_settings_error(const cli_parsed *p, const void *init_user, cli_check_fn check,
                       void *check_user, const mrs_error *err)
{
    const cli_command *c = p->cmd;
    enum { MAX_BLAMED = 3 };
    size_t blamed[MAX_BLAMED], nb = 0;
    void *scratch = NULL;
    if (err->code == MRS_EINVAL || err->code == MRS_ERANGE)
        scratch = mrs_calloc(1, c->ctx_size);
    for (size_t k = 0; scratch && k < p->n_given && nb < MAX_BLAMED; k++) {
        if (p->given[k].opt->kind == CLI_MODEL)
            continue; /* the parameters are checked on their own, before */
        mrs_error e;
        mrs_error_clear(&e);
        if (cli_rebuild(p, scratch, init_user, k, &e) == MRS_OK &&
            check(scratch, check_user, &e) == MRS_OK)
            blamed[nb++] = k;
    }
    mrs_free(scratch);
    if (nb) {
        char who[512] = "";
        for (size_t i = 0; i < nb; i++) {
            const cli_given *g = &p->given[blamed[i]];
            char l[64];
            size_t n = strlen(who);
            snprintf(who + n, sizeof who - n, "%s%s%s%s", i ? ", " : "",
                     cli_opt_label(g->opt, l, sizeof l), g->arg ? " " : "", g->arg ? g->arg : "");
        }
        return cli_usage_error(c->name, "%s: %s", who, cli_strip_key(err->msg));
    }
    if (err->code == MRS_EINVAL)
        return cli_usage_error(c->name, "%s", err->msg);
    return cli_fail(c->name, err);
}

/* ---- help ----------------------------------------------------------------- */

/* Columns of @p s's first @p n bytes (UTF-8: continuation bytes take none). */
static size_t columns(const char *s, size_t n)
{
    size_t w = 0;
    for (size_t i = 0; i < n; i++)
        w += ((unsigned char)s[i] & 0xC0) != 0x80;
    return w;
}

/* @p text word-wrapped under HELP_WIDTH, continuing at column @p col; new
 * lines start at column @p indent. */
static void wrap(FILE *f, const char *text, size_t col, size_t indent)
{
    const char *t = text;
    int first = 1;
    while (*t) {
        while (*t == ' ')
            t++;
        size_t len = strcspn(t, " ");
        if (!len)
            break;
        size_t w = columns(t, len);
        if (!first && col + 1 + w > HELP_WIDTH) {
            fprintf(f, "\n%*s", (int)indent, "");
            col = indent;
            first = 1;
        }
        if (!first) {
            fputc(' ', f);
            col++;
        }
        fwrite(t, 1, len, f);
        col += w;
        first = 0;
        t += len;
    }
    fputc('\n', f);
}

static void help_row(FILE *f, const cli_opt *o)
{
    char left[128], names[64];
    if (o->name && o->short_name)
        snprintf(names, sizeof names, "-%c, --%s", o->short_name, o->name);
    else if (o->name)
        snprintf(names, sizeof names, "--%s", o->name);
    else
        snprintf(names, sizeof names, "-%c", o->short_name);
    snprintf(left, sizeof left, "%*s%s%s%s", HELP_INDENT, "", names, o->arg ? " " : "",
             o->arg ? o->arg : "");
    size_t w = columns(left, strlen(left));
    fputs(left, f);
    if (w + 2 > HELP_COLUMN) {
        fprintf(f, "\n%*s", HELP_COLUMN, "");
    } else {
        fprintf(f, "%*s", (int)(HELP_COLUMN - w), "");
    }
    wrap(f, o->help ? o->help : "", HELP_COLUMN, HELP_COLUMN);
}

static void help_note(FILE *f, const cli_section *s)
{
    if (s && s->note) {
        fprintf(f, "\n%*s", HELP_INDENT, "");
        wrap(f, s->note, HELP_INDENT, HELP_INDENT);
    }
}

void cli_help(const cli_command *c, FILE *f)
{
    fprintf(f, "usage: mrsusp %s\n\n%s", c->usage, c->about);
    cli_entry *v = NULL;
    size_t n = 0;
    if (cli_entries(c, &v, &n, NULL))
        return;
    /* Rows by section; -h, --help closes the last section, before its note. */
    const cli_section *cur = NULL;
    for (size_t i = 0; i < n; i++) {
        const cli_section *s = v[i].section;
        if (s && s != cur) {
            help_note(f, cur);
            if (s->title)
                fprintf(f, "\n%s\n", s->title);
            cur = s;
        }
        help_row(f, v[i].opt);
    }
    help_note(f, cur);
    mrs_free(v);
}
