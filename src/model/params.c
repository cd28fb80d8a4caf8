/* Parameter set: defaults (SPEC §3.9), keyed access, validation, files. */
#include "mrsusp/params.h"

#include <ctype.h>
#include <errno.h>
#include <libconfig.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/bouc_wen.h"

void mrs_params_default(mrs_params *p)
{
    /* Table 2 (SPEC §3.9). */
    p->A_rf = 0.002;
    p->m_ef[0] = p->m_ef[1] = 85.0;
    p->k_re = 160000.0;
    p->c_re = 50.0;
    p->k_ge = 80000.0;
    p->c_ge = 50.0;
    const double m_u[4] = {10.0, 10.0, 15.0, 15.0};
    const double k_t[4] = {75000.0, 110000.0, 70000.0, 70000.0};
    const double c_t[4] = {87.0, 126.0, 102.0, 102.0};
    const double k_sa[4] = {22208.0, 22208.0, 34857.0, 34857.0};
    for (int k = 0; k < 4; k++) {
        p->m_u[k] = m_u[k];
        p->k_t[k] = k_t[k];
        p->c_t[k] = c_t[k];
        p->c_us[k] = 300.0;
        p->k_sa[k] = k_sa[k];
    }
    p->m_s = 300.0;
    p->I_sp = 75.0;
    p->I_sr = 33.0;
    p->l_f = 0.543;
    p->l_r = 0.607;
    p->w = 0.135;
    p->g_z[0] = 0.515;
    p->g_z[1] = 0.428;
    p->g_F[0] = 0.549;
    p->g_F[1] = 0.501;
    p->alpha[0] = 67.0;
    p->alpha[1] = 60.0;
    /* Table 1 (SPEC §3.6, §3.9). */
    const double gam[4] = {12.490, 440.717, 1153.052, -564.019};
    const double lam[4] = {10.898, -1.076, -4.102, 2.100};
    const double c[4] = {885.609, 130.047, 2009.233, -1342.062};
    memcpy(p->bw_gamma, gam, sizeof gam);
    memcpy(p->bw_lambda, lam, sizeof lam);
    memcpy(p->bw_c, c, sizeof c);
    p->bw_n = 2.0;
    p->bw_eps = 4.8;
    p->bw_s = 1000.0; /* SPEC §3.6: v_h in mm/s */
    p->i_max = 1.4;
    /* Eq. 16 oscillator. */
    p->f_res = 5.5;
    p->zeta_res = 0.04;
    p->g_res = 8.42e-4;
    p->g = 9.81;
}

/* ---- key table ----------------------------------------------------------- */

typedef enum { SUF_NONE, SUF_CORNER, SUF_AXLE, SUF_EXC, SUF_POLY } suffix_kind;

/* Range check kinds. */
typedef enum { R_ANY, R_POS, R_NONNEG, R_ANGLE, R_N, R_IMAX } range_kind;

typedef struct key_def {
    const char *name;
    suffix_kind suf;
    size_t offset;
    range_kind range;
    const char *doc;
} key_def;

#define F(field) offsetof(mrs_params, field)
static const key_def KEYS[] = {
    {"A_rf", SUF_NONE, F(A_rf), R_POS, "m; > 0; exciter amplitude (both exciters)"},
    {"m_ef", SUF_EXC, F(m_ef), R_POS, "kg; > 0; exciter plate mass (_r, _l)"},
    {"k_re", SUF_NONE, F(k_re), R_NONNEG, "N/m; >= 0; plate-eccentric stiffness"},
    {"c_re", SUF_NONE, F(c_re), R_NONNEG, "N s/m; >= 0; plate-eccentric damping"},
    {"k_ge", SUF_NONE, F(k_ge), R_NONNEG, "N/m; >= 0; plate-ground stiffness"},
    {"c_ge", SUF_NONE, F(c_ge), R_NONNEG, "N s/m; >= 0; plate-ground damping"},
    {"m_u", SUF_CORNER, F(m_u), R_POS, "kg; > 0; wheel mass (_fr _fl _rr _rl)"},
    {"k_t", SUF_CORNER, F(k_t), R_POS, "N/m; > 0; tire stiffness"},
    {"c_t", SUF_CORNER, F(c_t), R_NONNEG, "N s/m; >= 0; tire damping"},
    {"m_s", SUF_NONE, F(m_s), R_POS, "kg; > 0; body mass"},
    {"I_sp", SUF_NONE, F(I_sp), R_POS, "kg m^2; > 0; body pitch inertia"},
    {"I_sr", SUF_NONE, F(I_sr), R_POS, "kg m^2; > 0; body roll inertia"},
    {"l_f", SUF_NONE, F(l_f), R_POS, "m; > 0; CG to front suspension"},
    {"l_r", SUF_NONE, F(l_r), R_POS, "m; > 0; CG to rear suspension"},
    {"w", SUF_NONE, F(w), R_POS, "m; > 0; CG to suspension, lateral"},
    {"c_us", SUF_CORNER, F(c_us), R_NONNEG, "N s/m; >= 0; vertical suspension damping"},
    {"k_sa", SUF_CORNER, F(k_sa), R_NONNEG, "N/m; >= 0; shock-absorber spring stiffness"},
    {"g_z", SUF_AXLE, F(g_z), R_POS, "-; > 0; displacement lever ratio (_f, _r)"},
    {"g_F", SUF_AXLE, F(g_F), R_POS, "-; > 0; force lever ratio (_f, _r)"},
    {"alpha", SUF_AXLE, F(alpha), R_ANGLE, "deg; (0, 90]; shock-absorber inclination"},
    {"bw_gamma", SUF_POLY, F(bw_gamma), R_ANY, "N; 4 coefficients of i^0..i^3; gamma(i)"},
    {"bw_lambda", SUF_POLY, F(bw_lambda), R_ANY, "-; 4 coefficients; lambda(i) > 0 on [0, i_max]"},
    {"bw_c", SUF_POLY, F(bw_c), R_ANY, "N s/m; 4 coefficients; c(i) >= 0 on [0, i_max]"},
    {"bw_n", SUF_NONE, F(bw_n), R_N, "-; [1, 10]; Bouc-Wen exponent n"},
    {"bw_eps", SUF_NONE, F(bw_eps), R_ANY, "-; finite; epsilon of eq. 8"},
    {"bw_s", SUF_NONE, F(bw_s), R_POS, "-; > 0; velocity scale s_bw (1000: mm/s)"},
    {"i_max", SUF_NONE, F(i_max), R_IMAX, "A; (0, 5]; current clamp"},
    {"f_res", SUF_NONE, F(f_res), R_POS, "Hz; > 0; oscillator frequency"},
    {"zeta_res", SUF_NONE, F(zeta_res), R_NONNEG, "-; >= 0; oscillator damping ratio"},
    {"g_res", SUF_NONE, F(g_res), R_NONNEG, "1/kg; >= 0; oscillator gain (0 = off)"},
    {"g", SUF_NONE, F(g), R_NONNEG, "m/s^2; >= 0; gravity"},
};
#undef F
#define NKEYS (sizeof KEYS / sizeof KEYS[0])

static const char *const SUF_CORNER_NAMES[4] = {"fr", "fl", "rr", "rl"}; /* core.h order */
static const char *const SUF_AXLE_NAMES[2] = {"f", "r"};
static const char *const SUF_EXC_NAMES[2] = {"r", "l"};
static const char *const SUF_POLY_NAMES[4] = {"0", "1", "2", "3"};

static size_t suffix_count(suffix_kind s)
{
    switch (s) {
    case SUF_NONE: return 1;
    case SUF_CORNER: case SUF_POLY: return 4;
    case SUF_AXLE: case SUF_EXC: return 2;
    }
    return 1;
}

static const char *const *suffix_names(suffix_kind s)
{
    switch (s) {
    case SUF_CORNER: return SUF_CORNER_NAMES;
    case SUF_AXLE: return SUF_AXLE_NAMES;
    case SUF_EXC: return SUF_EXC_NAMES;
    case SUF_POLY: return SUF_POLY_NAMES;
    case SUF_NONE: break;
    }
    return NULL;
}

static double *field(mrs_params *p, const key_def *k)
{
    return (double *)(void *)((char *)p + k->offset);
}

/* Resolve a key: the definition, the member index (or -1 for the whole
 * group / a scalar). */
static const key_def *lookup(const char *key, int *member)
{
    *member = -1;
    for (size_t i = 0; i < NKEYS; i++)
        if (strcmp(KEYS[i].name, key) == 0)
            return &KEYS[i];
    const char *us = strrchr(key, '_');
    if (!us)
        return NULL;
    size_t glen = (size_t)(us - key);
    for (size_t i = 0; i < NKEYS; i++) {
        const key_def *k = &KEYS[i];
        if (k->suf == SUF_NONE || strlen(k->name) != glen || strncmp(k->name, key, glen) != 0)
            continue;
        const char *const *names = suffix_names(k->suf);
        for (size_t m = 0; m < suffix_count(k->suf); m++) {
            if (strcmp(names[m], us + 1) == 0) {
                *member = (int)m;
                return k;
            }
        }
    }
    return NULL;
}

static mrs_status unknown_key(const char *key, mrs_error *err)
{
    return mrs_error_set(err, MRS_ENOTFOUND,
                         "unknown parameter '%s' (see 'mrsusp params' for the keys)", key);
}

mrs_status mrs_params_set(mrs_params *p, const char *key, double value, mrs_error *err)
{
    if (!p || !key)
        return mrs_error_set(err, MRS_EINVAL, "NULL parameter set or key");
    int member;
    const key_def *k = lookup(key, &member);
    if (!k)
        return unknown_key(key, err);
    if (!isfinite(value))
        return mrs_error_set(err, MRS_ERANGE, "parameter '%s': value must be finite", key);
    double *f = field(p, k);
    if (member >= 0) {
        f[member] = value;
    } else if (k->suf == SUF_POLY) {
        return mrs_error_set(err, MRS_EINVAL,
                             "parameter '%s' takes 4 coefficients (e.g. '%s=[a,b,c,d]') or "
                             "one as '%s_0'..'%s_3'",
                             key, key, key, key);
    } else {
        for (size_t m = 0; m < suffix_count(k->suf); m++)
            f[m] = value;
    }
    return MRS_OK;
}

mrs_status mrs_params_set_list(mrs_params *p, const char *key, const double *v, size_t n,
                               mrs_error *err)
{
    if (!p || !key || (!v && n))
        return mrs_error_set(err, MRS_EINVAL, "NULL argument");
    int member;
    const key_def *k = lookup(key, &member);
    if (!k)
        return unknown_key(key, err);
    size_t cnt = member >= 0 ? 1 : suffix_count(k->suf);
    if (n == 1 && k->suf != SUF_POLY)
        return mrs_params_set(p, key, v[0], err);
    if (n != cnt)
        return mrs_error_set(err, MRS_EINVAL, "parameter '%s' takes %zu value%s, got %zu", key,
                             cnt, cnt == 1 ? "" : "s", n);
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return mrs_error_set(err, MRS_ERANGE, "parameter '%s': value %zu must be finite", key,
                                 i + 1);
    double *f = field(p, k) + (member >= 0 ? member : 0);
    for (size_t i = 0; i < n; i++)
        f[i] = v[i];
    return MRS_OK;
}

double *mrs_params_ref(mrs_params *p, const char *key)
{
    int member;
    const key_def *k = lookup(key, &member);
    if (!k)
        return NULL;
    if (member < 0 && k->suf != SUF_NONE)
        return NULL;
    return field(p, k) + (member >= 0 ? member : 0);
}

mrs_status mrs_params_members(const char *key, char members[][MRS_PARAMS_KEY_SIZE], size_t *n,
                              mrs_error *err)
{
    *n = 0;
    int member;
    const key_def *k = key ? lookup(key, &member) : NULL;
    if (!k || strlen(key) + 3 >= MRS_PARAMS_KEY_SIZE)
        return unknown_key(key ? key : "", err);
    if (member >= 0 || k->suf == SUF_NONE) {
        snprintf(members[0], MRS_PARAMS_KEY_SIZE, "%s", key);
        *n = 1;
        return MRS_OK;
    }
    const char *const *names = suffix_names(k->suf);
    for (size_t m = 0; m < suffix_count(k->suf); m++)
        snprintf(members[m], MRS_PARAMS_KEY_SIZE, "%s_%s", key, names[m]);
    *n = suffix_count(k->suf);
    return MRS_OK;
}

mrs_status mrs_params_get(const mrs_params *p, const char *key, double *value, mrs_error *err)
{
    int member;
    const key_def *k = lookup(key, &member);
    if (!k)
        return unknown_key(key, err);
    if (member < 0 && k->suf != SUF_NONE)
        return mrs_error_set(err, MRS_EINVAL, "parameter '%s' is a group: name one member (%s_%s)",
                             key, key, suffix_names(k->suf)[0]);
    *value = field((mrs_params *)(void *)(uintptr_t)p, k)[member >= 0 ? member : 0];
    return MRS_OK;
}

/* Parse a number list "a,b,c" or "[a, b, c]"; returns the count or -1. */
static long parse_numbers(const char *s, double *out, size_t max, const char **bad)
{
    while (isspace((unsigned char)*s))
        s++;
    int bracket = (*s == '[' || *s == '(');
    if (bracket)
        s++;
    size_t n = 0;
    for (;;) {
        while (isspace((unsigned char)*s))
            s++;
        char *end;
        errno = 0;
        double x = strtod(s, &end);
        if (end == s || errno == ERANGE) {
            *bad = s;
            return -1;
        }
        if (n < max)
            out[n] = x;
        n++;
        s = end;
        while (isspace((unsigned char)*s))
            s++;
        if (*s == ',' || *s == ';') {
            s++;
            continue;
        }
        if (bracket && (*s == ']' || *s == ')')) {
            s++;
            while (isspace((unsigned char)*s))
                s++;
        }
        if (*s != '\0') {
            *bad = s;
            return -1;
        }
        return (long)n;
    }
}

mrs_status mrs_params_assign(mrs_params *p, const char *assignment, mrs_error *err)
{
    if (!p || !assignment)
        return mrs_error_set(err, MRS_EINVAL, "NULL argument");
    const char *eq = strchr(assignment, '=');
    if (!eq || eq == assignment)
        return mrs_error_set(err, MRS_EINVAL, "expected KEY=VALUE, got '%s'", assignment);
    char key[64];
    size_t klen = (size_t)(eq - assignment);
    while (klen && isspace((unsigned char)assignment[klen - 1]))
        klen--;
    if (klen >= sizeof key)
        return mrs_error_set(err, MRS_ENOTFOUND, "unknown parameter '%.*s'", (int)klen, assignment);
    memcpy(key, assignment, klen);
    key[klen] = '\0';
    int member;
    if (!lookup(key, &member))
        return unknown_key(key, err);
    double v[8];
    const char *bad = NULL;
    long n = parse_numbers(eq + 1, v, 8, &bad);
    if (n < 0)
        return mrs_error_set(err, MRS_EINVAL, "parameter '%s': cannot read a number at '%s'", key,
                             bad);
    if (n > 8)
        return mrs_error_set(err, MRS_EINVAL, "parameter '%s': too many values (%ld)", key, n);
    return mrs_params_set_list(p, key, v, (size_t)n, err);
}

/* ---- validation ---------------------------------------------------------- */

static mrs_status check_value(const key_def *k, const char *name, double x, mrs_error *err)
{
    if (!isfinite(x))
        return mrs_error_set(err, MRS_ERANGE, "parameter '%s' = %g must be finite", name, x);
    switch (k->range) {
    case R_ANY: break;
    case R_POS:
        if (!(x > 0.0))
            return mrs_error_set(err, MRS_ERANGE, "parameter '%s' = %g must be > 0", name, x);
        break;
    case R_NONNEG:
        if (!(x >= 0.0))
            return mrs_error_set(err, MRS_ERANGE, "parameter '%s' = %g must be >= 0", name, x);
        break;
    case R_ANGLE:
        if (!(x > 0.0 && x <= 90.0))
            return mrs_error_set(err, MRS_ERANGE, "parameter '%s' = %g deg must be in (0, 90]",
                                 name, x);
        break;
    case R_N:
        if (!(x >= 1.0 && x <= 10.0))
            return mrs_error_set(err, MRS_ERANGE, "parameter '%s' = %g must be in [1, 10]", name,
                                 x);
        break;
    case R_IMAX:
        if (!(x > 0.0 && x <= 5.0))
            return mrs_error_set(err, MRS_ERANGE, "parameter '%s' = %g A must be in (0, 5]", name,
                                 x);
        break;
    }
    return MRS_OK;
}

mrs_status mrs_params_validate(const mrs_params *p, mrs_error *err)
{
    if (!p)
        return mrs_error_set(err, MRS_EINVAL, "NULL parameter set");
    for (size_t i = 0; i < NKEYS; i++) {
        const key_def *k = &KEYS[i];
        const double *f = field((mrs_params *)(void *)(uintptr_t)p, k);
        size_t cnt = suffix_count(k->suf);
        for (size_t m = 0; m < cnt; m++) {
            char name[64];
            if (k->suf == SUF_NONE)
                snprintf(name, sizeof name, "%s", k->name);
            else
                snprintf(name, sizeof name, "%s_%s", k->name, suffix_names(k->suf)[m]);
            mrs_status st = check_value(k, name, f[m], err);
            if (st)
                return st;
        }
    }
    /* The damper polynomials must stay physical over the usable current range
     * (SPEC §3.6: c(i) turns negative above ~1.8 A with Table 1). */
    for (int j = 0; j <= 1000; j++) {
        double i = p->i_max * j / 1000.0;
        if (!(mrs_poly3(p->bw_c, i) >= 0.0))
            return mrs_error_set(err, MRS_ERANGE,
                                 "bw_c gives a negative viscous coefficient c(%.3g A) = %g N s/m; "
                                 "lower i_max (now %g A) or fix bw_c",
                                 i, mrs_poly3(p->bw_c, i), p->i_max);
        if (!(mrs_poly3(p->bw_lambda, i) > 0.0))
            return mrs_error_set(err, MRS_ERANGE,
                                 "bw_lambda gives lambda(%.3g A) = %g <= 0; lower i_max (now %g A) "
                                 "or fix bw_lambda",
                                 i, mrs_poly3(p->bw_lambda, i), p->i_max);
    }
    return MRS_OK;
}

/* ---- files (libconfig) ---------------------------------------------------- */

static mrs_status setting_numbers(const config_setting_t *s, double *v, size_t max, size_t *n)
{
    int type = config_setting_type(s);
    if (type == CONFIG_TYPE_INT || type == CONFIG_TYPE_INT64 || type == CONFIG_TYPE_FLOAT) {
        v[0] = config_setting_get_float(s);
        if (type != CONFIG_TYPE_FLOAT)
            v[0] = (double)config_setting_get_int64(s);
        *n = 1;
        return MRS_OK;
    }
    if (type == CONFIG_TYPE_ARRAY || type == CONFIG_TYPE_LIST) {
        int len = config_setting_length(s);
        if (len < 0 || (size_t)len > max)
            return MRS_EINVAL;
        for (int i = 0; i < len; i++) {
            const config_setting_t *e = config_setting_get_elem(s, (unsigned)i);
            int et = config_setting_type(e);
            if (et == CONFIG_TYPE_FLOAT)
                v[i] = config_setting_get_float(e);
            else if (et == CONFIG_TYPE_INT || et == CONFIG_TYPE_INT64)
                v[i] = (double)config_setting_get_int64(e);
            else
                return MRS_EINVAL;
        }
        *n = (size_t)len;
        return MRS_OK;
    }
    return MRS_EINVAL;
}

/* libconfig 1.5 accepts, without an error, things that would change values
 * silently (issue 6): integers beyond 32 bits wrap (4294967297 reads as 1),
 * beyond 64 bits with an L suffix saturate, and an unterminated block comment
 * swallows the rest of the file; a NUL byte ends the text. Refuse them here,
 * with the line, before libconfig sees the text. */
static int ident_char(char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           c == '_' || c == '*' || c == '.';
}

static mrs_status prescan(const char *path, const char *t, size_t n, mrs_error *err)
{
    int line = 1, open_line = 0;
    for (size_t i = 0; i < n; i++) {
        char ch = t[i];
        if (ch == '\0')
            return mrs_error_set(err, MRS_EFORMAT, "%s:%d: NUL byte in a parameter file", path,
                                 line);
        if (ch == '\n') {
            line++;
        } else if (ch == '"') {
            /* Values are numbers; libconfig 1.5 also leaks a string that a
             * syntax error follows. Strings only after @include. */
            size_t b = i;
            while (b > 0 && (t[b - 1] == ' ' || t[b - 1] == '\t'))
                b--;
            if (!(b >= 8 && memcmp(t + b - 8, "@include", 8) == 0)) {
                /* The key, when the line starts with `key =` or `key:`. */
                size_t ls = i, ke;
                while (ls > 0 && t[ls - 1] != '\n')
                    ls--;
                while (ls < i && (t[ls] == ' ' || t[ls] == '\t'))
                    ls++;
                for (ke = ls; ke < i && (ident_char(t[ke]) || t[ke] == '-'); ke++)
                    ;
                size_t eq = ke;
                while (eq < i && (t[eq] == ' ' || t[eq] == '\t'))
                    eq++;
                if (ke > ls && ke - ls < 64 && eq < i && (t[eq] == '=' || t[eq] == ':'))
                    return mrs_error_set(err, MRS_EFORMAT,
                                         "%s:%d: parameter '%.*s' must be a number, not a text "
                                         "string",
                                         path, line, (int)(ke - ls), t + ls);
                return mrs_error_set(err, MRS_EFORMAT,
                                     "%s:%d: a text string is not a parameter value (parameters "
                                     "are numbers)",
                                     path, line);
            }
            for (i++; i < n && t[i] != '"'; i++) {
                if (t[i] == '\\' && i + 1 < n)
                    i++;
                if (t[i] == '\n')
                    line++;
            }
        } else if (ch == '#' || (ch == '/' && i + 1 < n && t[i + 1] == '/')) {
            while (i + 1 < n && t[i + 1] != '\n')
                i++;
        } else if (ch == '/' && i + 1 < n && t[i + 1] == '*') {
            open_line = line;
            for (i += 2; i < n && !(t[i] == '*' && i + 1 < n && t[i + 1] == '/'); i++)
                line += t[i] == '\n';
            if (i >= n)
                return mrs_error_set(err, MRS_EFORMAT,
                                     "%s:%d: unterminated /* comment (it would hide the rest of "
                                     "the file)",
                                     path, open_line);
            i++;
        } else if (ch >= '0' && ch <= '9' && (i == 0 || !ident_char(t[i - 1]))) {
            size_t j = i;
            while (j < n && (ident_char(t[j]) || ((t[j] == '+' || t[j] == '-') &&
                                                  (t[j - 1] == 'e' || t[j - 1] == 'E'))))
                j++;
            int hex = j - i > 1 && (t[i + 1] == 'x' || t[i + 1] == 'X');
            int is_float = 0, is_long = j > i && (t[j - 1] == 'L' || t[j - 1] == 'l');
            for (size_t k = i; k < j && !hex; k++)
                if (t[k] == '.' || t[k] == 'e' || t[k] == 'E')
                    is_float = 1;
            if (!is_float && j - i < 64) {
                char num[64];
                memcpy(num, t + i, j - i);
                num[j - i] = '\0';
                errno = 0;
                unsigned long long v = strtoull(num, NULL, hex ? 16 : 10);
                int neg = i > 0 && t[i - 1] == '-';
                unsigned long long lim = is_long ? (neg ? 9223372036854775808ULL : 9223372036854775807ULL)
                                                 : (neg ? 2147483648ULL : 2147483647ULL);
                if (errno == ERANGE || v > lim)
                    return mrs_error_set(err, MRS_EFORMAT,
                                         "%s:%d: integer %s%s is out of range (libconfig would "
                                         "change it; write it as a float, with '.' or an "
                                         "exponent)",
                                         path, line, neg ? "-" : "", num);
            }
            i = j - 1;
        }
    }
    return MRS_OK;
}

mrs_status mrs_params_load(mrs_params *p, const char *path, mrs_error *err)
{
    if (!p || !path)
        return mrs_error_set(err, MRS_EINVAL, "NULL argument");
    FILE *f = fopen(path, "r");
    if (!f)
        return mrs_error_set(err, MRS_EIO, "%s: cannot open parameter file: %s", path,
                             strerror(errno));
    /* Whole text first (bounded: a device such as /dev/zero never ends). */
    enum { MAX_BYTES = 16 << 20 };
    size_t cap = 4096, len = 0;
    char *text = mrs_malloc(cap);
    while (text) {
        if (len + 1 >= cap) {
            char *nt = cap >= MAX_BYTES ? NULL : mrs_realloc(text, 2 * cap);
            if (!nt) {
                mrs_free(text);
                fclose(f);
                return cap >= MAX_BYTES
                           ? mrs_error_set(err, MRS_EFORMAT,
                                           "%s: parameter file larger than %d MB", path,
                                           MAX_BYTES >> 20)
                           : mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
            }
            text = nt;
            cap *= 2;
        }
        size_t got = fread(text + len, 1, cap - 1 - len, f);
        len += got;
        if (got == 0)
            break;
    }
    int read_failed = ferror(f), read_errno = errno;
    fclose(f);
    if (!text)
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
    text[len] = '\0';
    if (read_failed) {
        mrs_free(text);
        return mrs_error_set(err, MRS_EIO, "%s: cannot read the parameter file: %s", path,
                             strerror(read_errno));
    }
    mrs_status pst = prescan(path, text, len, err);
    if (pst) {
        mrs_free(text);
        return pst;
    }
    config_t cfg;
    config_init(&cfg);
    /* a UTF-8 byte order mark (Windows editors write one) is no syntax */
    const int bom = len >= 3 && (unsigned char)text[0] == 0xEF &&
                    (unsigned char)text[1] == 0xBB && (unsigned char)text[2] == 0xBF;
    int ok = config_read_string(&cfg, text + (bom ? 3 : 0));
    mrs_free(text);
    if (ok != CONFIG_TRUE) {
        mrs_status st = mrs_error_set(err, MRS_EFORMAT, "%s:%d: %s", path,
                                      config_error_line(&cfg),
                                      config_error_text(&cfg) ? config_error_text(&cfg)
                                                              : "syntax error");
        config_destroy(&cfg);
        return st;
    }
    mrs_params tmp = *p;
    mrs_status st = MRS_OK;
    config_setting_t *root = config_root_setting(&cfg);
    int count = config_setting_length(root);
    for (int i = 0; i < count && st == MRS_OK; i++) {
        config_setting_t *s = config_setting_get_elem(root, (unsigned)i);
        const char *name = config_setting_name(s);
        int line = (int)config_setting_source_line(s);
        int member;
        if (!name || !lookup(name, &member)) {
            st = mrs_error_set(err, MRS_ENOTFOUND, "%s:%d: unknown parameter '%s'", path, line,
                               name ? name : "?");
            break;
        }
        double v[8];
        size_t n = 0;
        if (config_setting_is_aggregate(s) && config_setting_length(s) > 8) {
            st = mrs_error_set(err, MRS_EFORMAT, "%s:%d: parameter '%s': %d values are too many",
                               path, line, name, config_setting_length(s));
            break;
        }
        if (setting_numbers(s, v, 8, &n) != MRS_OK) {
            st = mrs_error_set(err, MRS_EFORMAT,
                               "%s:%d: parameter '%s' must be a number or a list of numbers",
                               path, line, name);
            break;
        }
        st = mrs_params_set_list(&tmp, name, v, n, err);
        if (st == MRS_EINVAL) { /* a wrong number of values: a fault of the file */
            st = MRS_EFORMAT;
            if (err)
                err->code = MRS_EFORMAT;
        }
        /* Range of the values just set, so the message has the line (the
         * checks across keys, e.g. bw_c with i_max, follow the loop). */
        const key_def *k = st ? NULL : lookup(name, &member);
        for (size_t m = 0; k && m < suffix_count(k->suf) && !st; m++) {
            if (member >= 0 && (size_t)member != m)
                continue;
            char full[64];
            if (k->suf == SUF_NONE)
                snprintf(full, sizeof full, "%s", k->name);
            else
                snprintf(full, sizeof full, "%s_%s", k->name, suffix_names(k->suf)[m]);
            st = check_value(k, full, field(&tmp, k)[m], err);
        }
        if (st)
            mrs_error_prefix(err, "%s:%d: ", path, line);
    }
    config_destroy(&cfg);
    if (st == MRS_OK) {
        st = mrs_params_validate(&tmp, err);
        if (st)
            mrs_error_prefix(err, "%s: ", path);
    }
    if (st == MRS_OK)
        *p = tmp;
    return st;
}

/* Shortest "%.*g" that reads back to the same double, always with a '.' or
 * exponent so libconfig sees a float. */
static void format_double(double x, char *buf, size_t size)
{
    for (int prec = 6; prec <= 17; prec++) {
        snprintf(buf, size, "%.*g", prec, x);
        if (strtod(buf, NULL) == x)
            break;
    }
    if (!strpbrk(buf, ".eEn")) {
        size_t l = strlen(buf);
        if (l + 3 < size)
            memcpy(buf + l, ".0", 3);
    }
}

mrs_status mrs_params_write(const mrs_params *p, FILE *f, const char *header, mrs_error *err)
{
    if (!p || !f)
        return mrs_error_set(err, MRS_EINVAL, "NULL argument");
    if (header) {
        const char *s = header;
        while (*s) {
            const char *nl = strchr(s, '\n');
            size_t len = nl ? (size_t)(nl - s) : strlen(s);
            fprintf(f, "# %.*s\n", (int)len, s);
            s += len + (nl ? 1 : 0);
        }
    }
    fprintf(f, "# mrsusp parameter file (libconfig syntax). Units: SI, angles in degrees.\n");
    for (size_t i = 0; i < NKEYS; i++) {
        const key_def *k = &KEYS[i];
        const double *v = field((mrs_params *)(void *)(uintptr_t)p, k);
        char buf[40];
        fprintf(f, "\n# %s: %s\n", k->name, k->doc);
        if (k->suf == SUF_NONE) {
            format_double(v[0], buf, sizeof buf);
            fprintf(f, "%s = %s;\n", k->name, buf);
        } else if (k->suf == SUF_POLY) {
            fprintf(f, "%s = [", k->name);
            for (int m = 0; m < 4; m++) {
                format_double(v[m], buf, sizeof buf);
                fprintf(f, "%s%s", m ? ", " : "", buf);
            }
            fprintf(f, "];\n");
        } else {
            for (size_t m = 0; m < suffix_count(k->suf); m++) {
                format_double(v[m], buf, sizeof buf);
                fprintf(f, "%s_%s = %s;\n", k->name, suffix_names(k->suf)[m], buf);
            }
        }
    }
    if (ferror(f))
        return mrs_error_set(err, MRS_EIO, "error writing the parameter file");
    return MRS_OK;
}

size_t mrs_params_key_count(void) { return NKEYS; }
const char *mrs_params_key_name(size_t i) { return i < NKEYS ? KEYS[i].name : NULL; }
const char *mrs_params_key_doc(size_t i) { return i < NKEYS ? KEYS[i].doc : NULL; }
