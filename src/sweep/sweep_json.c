/* Key paths into a case's summary.json ("peaks.F_mr_fr[0].f_hz"): their
 * syntax, whether a kind declares them, and the number they lead to. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sweep_internal.h"

/* One step of a path: a member name (text, len) or an index (index >= 0). */
typedef struct step {
    const char *name;
    size_t len;
    long index;
} step;

enum { MAX_STEPS = 32 };

/* Split @p path into steps; the number of steps, or -1 (with @p why) when
 * malformed. Pattern paths may hold "[#]" (index -2). */
static int split(const char *path, step *st, int max, const char **why)
{
    int n = 0;
    const char *p = path;
    *why = NULL;
    if (!*p) {
        *why = "is empty";
        return -1;
    }
    while (*p) {
        if (n >= max) {
            *why = "has too many steps";
            return -1;
        }
        if (*p == '[') {
            if (n == 0) {
                *why = "starts with an index";
                return -1;
            }
            const char *q = p + 1;
            long idx = 0;
            if (*q == '#' && q[1] == ']') {
                idx = -2;
                q++;
            } else {
                if (*q < '0' || *q > '9') {
                    *why = "has an index that is not a whole number";
                    return -1;
                }
                while (*q >= '0' && *q <= '9' && idx < 100000000)
                    idx = idx * 10 + (*q++ - '0');
            }
            if (*q != ']') {
                *why = "has an unclosed or too large index";
                return -1;
            }
            st[n++] = (step){NULL, 0, idx};
            p = q + 1;
            if (*p == '.') {
                p++;
                if (!*p) {
                    *why = "ends with '.'";
                    return -1;
                }
            } else if (*p && *p != '[') {
                *why = "has text right after an index (a '.' is missing)";
                return -1;
            }
            continue;
        }
        const char *q = p;
        while (*q && *q != '.' && *q != '[' && *q != ']' && *q != ' ' && *q != '\t')
            q++;
        if (q == p || *q == ']' || *q == ' ' || *q == '\t') {
            *why = q == p ? "has an empty name" : "has a space or a ']' in a name";
            return -1;
        }
        st[n++] = (step){p, (size_t)(q - p), -1};
        p = q;
        if (*p == '.') {
            p++;
            if (!*p) {
                *why = "ends with '.'";
                return -1;
            }
        }
    }
    return n;
}

mrs_status sw_path_check(const char *path, mrs_error *err)
{
    step st[MAX_STEPS];
    const char *why;
    if (split(path, st, MAX_STEPS, &why) < 0)
        return mrs_error_set(err, MRS_EINVAL, "the key path '%s' %s", path, why);
    for (const char *p = path; *p; p++)
        if (*p == '#' || *p == '{' || *p == '*')
            return mrs_error_set(err, MRS_EINVAL,
                                 "the key path '%s' holds '%c' (write the index or name)", path,
                                 *p);
    return MRS_OK;
}

static int name_is(const step *s, const char *name)
{
    return s->len == strlen(name) && memcmp(s->name, name, s->len) == 0;
}

static int step_matches(const step *pat, const step *got, const char *const *inputs, size_t n_in)
{
    if (pat->index != -1 || got->index != -1) /* an index on either side */
        return pat->index == -2 ? got->index >= 0 : pat->index == got->index;
    if (name_is(pat, "*"))
        return 1;
    if (name_is(pat, "{input}")) {
        for (size_t i = 0; i < n_in; i++)
            if (got->len == strlen(inputs[i]) && memcmp(got->name, inputs[i], got->len) == 0)
                return 1;
        return 0;
    }
    return pat->len == got->len && memcmp(pat->name, got->name, pat->len) == 0;
}

int sw_path_declared(const char *path, const char *const *patterns, const char *const *inputs,
                     size_t n_inputs)
{
    step got[MAX_STEPS], pat[MAX_STEPS];
    const char *why;
    int ng = split(path, got, MAX_STEPS, &why);
    if (ng < 0)
        return 0;
    for (size_t k = 0; patterns && patterns[k]; k++) {
        int np = split(patterns[k], pat, MAX_STEPS, &why);
        if (np != ng)
            continue;
        int ok = 1;
        for (int i = 0; i < np && ok; i++)
            ok = step_matches(&pat[i], &got[i], inputs, n_inputs);
        if (ok)
            return 1;
    }
    return 0;
}

int sw_path_lookup(const cJSON *root, const char *path, double *x)
{
    step st[MAX_STEPS];
    const char *why;
    int n = split(path, st, MAX_STEPS, &why);
    const cJSON *at = root;
    for (int i = 0; i < n && at; i++) {
        if (st[i].index >= 0) {
            at = cJSON_IsArray(at) && st[i].index <= 0x7fffffff
                     ? cJSON_GetArrayItem(at, (int)st[i].index)
                     : NULL;
            continue;
        }
        const cJSON *next = NULL;
        if (cJSON_IsObject(at))
            for (const cJSON *c = at->child; c && !next; c = c->next)
                if (c->string && name_is(&st[i], c->string))
                    next = c;
        at = next;
    }
    if (n < 0 || !at)
        return -1;
    if (cJSON_IsNumber(at)) {
        *x = at->valuedouble;
        return 0;
    }
    if (cJSON_IsBool(at)) {
        *x = cJSON_IsTrue(at) ? 1.0 : 0.0;
        return 0;
    }
    if (cJSON_IsNull(at)) {
        *x = NAN;
        return 0;
    }
    if (cJSON_IsString(at) && at->valuestring) {
        char *end;
        double v = strtod(at->valuestring, &end);
        if (end != at->valuestring && *end == '\0') {
            *x = v;
            return 0;
        }
    }
    return -1;
}
