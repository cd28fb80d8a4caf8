/* Cases: the expansion of a study into numbered cases, each case's settings
 * (defaults, base, its values, its seed), their check before anything runs,
 * and case.cfg. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "sweep_internal.h"

/* ---- coordinates ------------------------------------------------------------ */

void sw_case_coords(const mrs_sweep *s, size_t i, size_t *grid_point, size_t *draw,
                    size_t *replicate)
{
    *replicate = i % s->replicates;
    *draw = (i / s->replicates) % s->draws;
    *grid_point = i / (s->replicates * s->draws);
}

size_t sw_case_axis_index(const mrs_sweep *s, size_t i, size_t a)
{
    size_t g, d, r;
    sw_case_coords(s, i, &g, &d, &r);
    if (s->axes[a].random)
        return d;
    /* mixed radix over the grid axes, the first one slowest */
    size_t stride = 1;
    for (size_t k = a + 1; k < s->n_grid; k++)
        stride *= s->axes[k].n;
    return (g / stride) % s->axes[a].n;
}

/* ---- expansion --------------------------------------------------------------- */

static mrs_status columns(mrs_sweep *s, mrs_error *err)
{
    for (size_t a = 0; a < s->n_axes; a++) {
        sw_axis *x = &s->axes[a];
        int clash = 0;
        for (size_t b = 0; b < s->n_axes; b++)
            clash |= b != a && strcmp(s->axes[b].key, x->key) == 0;
        size_t n = strlen(x->key) + 16;
        x->column = mrs_malloc(n);
        x->texts = mrs_calloc(x->n, sizeof *x->texts);
        if (!x->column || !x->texts)
            return mrs_error_set(err, MRS_ENOMEM, "out of memory");
        if (clash)
            snprintf(x->column, n, "%s.%s", sw_group_name(x->group), x->key);
        else
            snprintf(x->column, n, "%s", x->key);
        for (size_t i = 0; i < x->n; i++) {
            char buf[1024];
            sw_value_format(&x->values[i], buf, sizeof buf);
            if (!(x->texts[i] = mrs_strdup(buf)))
                return mrs_error_set(err, MRS_ENOMEM, "out of memory");
        }
    }
    return MRS_OK;
}

mrs_status sw_study_expand(mrs_sweep *s, mrs_error *err);

mrs_status sw_study_expand(mrs_sweep *s, mrs_error *err)
{
    double n = (double)s->replicates * (double)s->draws;
    s->n_grid = 0;
    s->grid_points = 1;
    for (size_t a = 0; a < s->n_axes; a++) {
        if (s->axes[a].random)
            continue;
        s->n_grid++;
        n *= (double)s->axes[a].n;
        if (n <= 1e6)
            s->grid_points *= s->axes[a].n;
    }
    if (n > 1e6)
        return mrs_error_set(err, MRS_ERANGE, "%s: %.0f cases (at most 1000000)", s->path, n);
    s->n_cases = (size_t)n;
    unsigned width = 1;
    for (size_t m = s->n_cases > 0 ? s->n_cases - 1 : 0; m >= 10; m /= 10)
        width++;
    s->id_width = width < 4 ? 4 : width;
    s->ids = mrs_calloc(s->n_cases, sizeof *s->ids);
    if (!s->ids)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    for (size_t i = 0; i < s->n_cases; i++) {
        char buf[32];
        snprintf(buf, sizeof buf, "%0*zu", (int)s->id_width, i);
        if (!(s->ids[i] = mrs_strdup(buf)))
            return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    }
    for (size_t b = 0; b < s->n_base; b++)
        if (s->base[b].group == SW_IDENT && s->base[b].key &&
            (!strcmp(s->base[b].key, "window_length") || !strcmp(s->base[b].key, "window_start")))
            s->window_given = 1;
    for (size_t a = 0; a < s->n_axes; a++)
        if (s->axes[a].group == SW_IDENT &&
            (!strcmp(s->axes[a].key, "window_length") || !strcmp(s->axes[a].key, "window_start")))
            s->window_given = 1;
    return columns(s, err);
}

/* ---- a case's settings ------------------------------------------------------------ */

static unsigned long seed_of(const mrs_sweep *s, size_t i)
{
    size_t g, d, r;
    sw_case_coords(s, i, &g, &d, &r);
    return mrs_sweep_case_seed(s->seed, s->common_seeds ? d * s->replicates + r : i);
}

static mrs_status apply_base(const mrs_sweep *s, sw_inputs *in, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    memset(in, 0, sizeof *in);
    mrs_params_default(&in->params);
    s->kind->defaults(in);
    for (size_t b = 0; b < s->n_base; b++) {
        const sw_setting *t = &s->base[b];
        mrs_status st = t->key ? sw_key_apply(s->kind, in, t->group, t->key, &t->value, err)
                               : mrs_params_load(&in->params, t->value.s, err);
        if (st)
            return mrs_error_prefix(err, "%s:%d: %s%s%s: ", s->path, t->line,
                                    t->key ? sw_group_name(t->group) : "params_file",
                                    t->key ? "." : "", t->key ? t->key : "");
    }
    /* the controller's model of the car: the base (the plant is the case's) */
    in->control.params = in->params;
    return MRS_OK;
}

static mrs_status apply_axis(const mrs_sweep *s, size_t i, size_t a, sw_inputs *in,
                             mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    const sw_axis *x = &s->axes[a];
    size_t k = sw_case_axis_index(s, i, a);
    mrs_status st = sw_key_apply(s->kind, in, x->group, x->key, &x->values[k], err);
    if (st)
        return mrs_error_prefix(err, "%s:%d: %s %s.%s = %s (case %s): ", s->path, x->line,
                                x->random ? "random" : "grid", sw_group_name(x->group), x->key,
                                x->texts ? x->texts[k] : "?", s->ids ? s->ids[i] : "?");
    return MRS_OK;
}

/* The seed and what follows from the other settings. */
static void finish_inputs(const mrs_sweep *s, size_t i, sw_inputs *in)
{
    in->seed = i == SW_BASE ? s->seed : seed_of(s, i);
    mrs_sim_config *sim = s->kind->sim_of ? s->kind->sim_of(in) : NULL;
    if (sim)
        sim->seed = in->seed;
    in->scenario.seed = in->seed;
    /* as `mrsusp load-study`: a short hold gets a window that fits it */
    mrs_ident_settings *id = s->kind->ident_of ? s->kind->ident_of(in) : NULL;
    if (id && sim && !s->window_given && sim->protocol == MRS_PROTOCOL_HOLD &&
        sim->t_hold < 50.0 && sim->t_hold > 2.0)
        id->window_length = sim->t_hold - 2.0;
}

mrs_status sw_case_inputs(const mrs_sweep *s, size_t i, sw_inputs **out, mrs_error *err)
{
    *out = NULL;
    sw_inputs *in = mrs_malloc(sizeof *in);
    if (!in)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    mrs_status st = MRS_OK;
    if (s->base_in) /* the base is built once (a parameter file is read once) */
        *in = *s->base_in;
    else
        st = apply_base(s, in, err);
    for (size_t a = 0; !st && i != SW_BASE && a < s->n_axes; a++)
        st = apply_axis(s, i, a, in, err);
    if (st) {
        mrs_free(in);
        return st;
    }
    finish_inputs(s, i, in);
    *out = in;
    return MRS_OK;
}

/* ---- the check before anything runs ---------------------------------------------- */

/* The line of the base setting whose key the message names. */
static int line_of(const mrs_sweep *s, const char *msg)
{
    for (size_t b = s->n_base; b-- > 0;) {
        const char *k = s->base[b].key;
        size_t n = k ? strlen(k) : 0;
        for (const char *p = n ? strstr(msg, k) : NULL; p; p = strstr(p + 1, k)) {
            int left = p == msg || !(p[-1] == '_' || (p[-1] >= 'a' && p[-1] <= 'z'));
            int right = !(p[n] == '_' || (p[n] >= 'a' && p[n] <= 'z'));
            if (left && right)
                return s->base[b].line;
        }
    }
    return 0;
}

static mrs_status check_base(const mrs_sweep *s, sw_inputs *base, mrs_error *err)
{
    mrs_error e;
    mrs_error_clear(&e);
    mrs_status st = s->kind->check(base, &e);
    if (!st)
        return MRS_OK;
    int line = line_of(s, e.msg);
    if (line)
        return mrs_error_set(err, st, "%s:%d: %s", s->path, line, e.msg);
    return mrs_error_set(err, st, "%s: the base settings: %s", s->path, e.msg);
}

/* Case @p i failed its check with @p e: name the varied key at fault, the
 * first one that fails on its own. */
static mrs_status blame(const mrs_sweep *s, size_t i, const sw_inputs *base, sw_inputs *work,
                        const mrs_error *e, mrs_error *err)
{
    for (size_t a = 0; a < s->n_axes; a++) {
        *work = *base;
        mrs_error e2;
        mrs_error_clear(&e2);
        if (apply_axis(s, i, a, work, &e2))
            continue;
        finish_inputs(s, i, work);
        if (s->kind->check(work, &e2) == MRS_OK)
            continue;
        const sw_axis *x = &s->axes[a];
        return mrs_error_set(err, e->code, "%s:%d: %s %s.%s = %s (case %s): %s", s->path,
                             x->line, x->random ? "random" : "grid", sw_group_name(x->group),
                             x->key, x->texts[sw_case_axis_index(s, i, a)], s->ids[i], e2.msg);
    }
    int line = s->n_axes ? s->axes[0].line : 0;
    return mrs_error_set(err, e->code, "%s:%d: case %s (the varied values together): %s",
                         s->path, line, s->ids[i], e->msg);
}

mrs_status sw_study_check(mrs_sweep *s, mrs_error *err);

mrs_status sw_study_check(mrs_sweep *s, mrs_error *err)
{
    sw_inputs *base = mrs_malloc(sizeof *base), *work = mrs_malloc(sizeof *work);
    mrs_status st = base && work ? apply_base(s, base, err)
                                 : mrs_error_set(err, MRS_ENOMEM, "out of memory");
    if (!st) {
        *work = *base;
        finish_inputs(s, SW_BASE, work);
        st = check_base(s, work, err);
    }
    for (size_t i = 0; !st && i < s->n_cases; i++) {
        *work = *base;
        for (size_t a = 0; !st && a < s->n_axes; a++)
            st = apply_axis(s, i, a, work, err);
        if (st)
            break;
        finish_inputs(s, i, work);
        mrs_error e;
        mrs_error_clear(&e);
        if (s->kind->check(work, &e))
            st = blame(s, i, base, work, &e, err);
    }
    mrs_free(work);
    if (!st)
        s->base_in = base;
    else
        mrs_free(base);
    return st;
}

/* ---- case.cfg ------------------------------------------------------------------------ */

mrs_status sw_case_text(const mrs_sweep *s, size_t i, char **text, size_t *len, mrs_error *err)
{
    *text = NULL;
    *len = 0;
    sw_inputs *in = NULL;
    mrs_status st = sw_case_inputs(s, i, &in, err);
    if (st)
        return st;
    char *buf = NULL;
    size_t n = 0;
    FILE *f = open_memstream(&buf, &n);
    if (!f) {
        mrs_free(in);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    }
    fprintf(f,
            "# mrsusp sweep: every setting of this case (a rerun of the sweep compares it\n"
            "# with the study's before it keeps the case)\n");
    fprintf(f, "id = \"%s\";\nkind = \"%s\";\nseed = %lu;\nvaried = (", s->ids[i],
            s->kind->name, in->seed);
    for (size_t a = 0; a < s->n_axes; a++) {
        const sw_value *v = &s->axes[a].values[sw_case_axis_index(s, i, a)];
        const char *t = s->axes[a].texts[sw_case_axis_index(s, i, a)];
        if (v->type == SW_NUM || v->type == SW_LIST)
            fprintf(f, "%s(\"%s\", %s)", a ? ", " : "", s->axes[a].column, t);
        else
            fprintf(f, "%s(\"%s\", \"%s\")", a ? ", " : "", s->axes[a].column, t);
    }
    fprintf(f, ");\n");
    st = sw_inputs_write(s->kind, in, f, err);
    if (fclose(f) != 0 && !st)
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    mrs_free(in);
    if (st) {
        free(buf);
        return st;
    }
    /* into the library's allocator, which the caller frees with mrs_free */
    *text = mrs_malloc(n + 1);
    if (!*text) {
        free(buf);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    }
    memcpy(*text, buf, n + 1);
    *len = n;
    free(buf);
    return MRS_OK;
}

/* ---- accessors ------------------------------------------------------------------------ */

const char *mrs_sweep_kind(const mrs_sweep *s) { return s ? s->kind->name : NULL; }
size_t mrs_sweep_case_count(const mrs_sweep *s) { return s ? s->n_cases : 0; }

const char *mrs_sweep_case_id(const mrs_sweep *s, size_t i)
{
    return s && i < s->n_cases ? s->ids[i] : NULL;
}

unsigned long mrs_sweep_case_seed_of(const mrs_sweep *s, size_t i)
{
    return s && i < s->n_cases ? seed_of(s, i) : 0;
}

size_t mrs_sweep_varied_count(const mrs_sweep *s) { return s ? s->n_axes : 0; }

const char *mrs_sweep_varied_name(const mrs_sweep *s, size_t k)
{
    return s && k < s->n_axes ? s->axes[k].column : NULL;
}

const char *mrs_sweep_case_value(const mrs_sweep *s, size_t i, size_t k)
{
    if (!s || i >= s->n_cases || k >= s->n_axes)
        return NULL;
    return s->axes[k].texts[sw_case_axis_index(s, i, k)];
}

size_t mrs_sweep_merit_count(const mrs_sweep *s) { return s ? s->n_merits : 0; }

const char *mrs_sweep_merit_name(const mrs_sweep *s, size_t k)
{
    return s && k < s->n_merits ? s->merits[k].name : NULL;
}
