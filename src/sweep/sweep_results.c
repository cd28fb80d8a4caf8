/* The results of a study, gathered from the case folders (the same way for
 * a case run now and one complete from an earlier run, so the numbers do not
 * depend on how the sweep ran): results.csv, times.csv, summary.json, the
 * figures of merit against the varied keys, and the FRF band of seed sweeps. */
#include <cjson/cJSON.h>
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <dirent.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/frf.h"
#include "mrsusp/io.h"
#include "mrsusp/plot.h"
#include "sweep_internal.h"

/* ---- gathering ------------------------------------------------------------------ */

static cJSON *read_json(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    size_t cap = 1 << 16, n = 0;
    char *t = mrs_malloc(cap);
    while (t) {
        if (n + 1 >= cap) {
            char *nt = cap >= (64u << 20) ? NULL : mrs_realloc(t, 2 * cap);
            if (!nt) {
                mrs_free(t);
                t = NULL;
                break;
            }
            t = nt;
            cap *= 2;
        }
        size_t got = fread(t + n, 1, cap - 1 - n, f);
        n += got;
        if (got == 0)
            break;
    }
    fclose(f);
    if (!t)
        return NULL;
    t[n] = '\0';
    cJSON *j = cJSON_Parse(t);
    mrs_free(t);
    return j;
}

/* values[i·m + k]: merit k of case i (NaN: missing, or the case not ok). */
static mrs_status gather(const mrs_sweep *s, const char *dir, const mrs_sweep_outcome *out,
                         double *values, mrs_error *err)
{
    for (size_t i = 0; i < s->n_cases; i++) {
        for (size_t k = 0; k < s->n_merits; k++)
            values[i * s->n_merits + k] = NAN;
        if (out[i].status != MRS_SWEEP_OK)
            continue;
        char path[4096];
        if (snprintf(path, sizeof path, "%s/cases/%s/summary.json", dir, s->ids[i]) >=
            (int)sizeof path)
            return mrs_error_set(err, MRS_EINVAL, "%s: path too long", dir);
        cJSON *j = read_json(path);
        if (!j)
            return mrs_error_set(err, MRS_EFORMAT, "%s: missing or not JSON", path);
        for (size_t k = 0; k < s->n_merits; k++) {
            double x;
            if (sw_path_lookup(j, s->merits[k].path, &x) == 0)
                values[i * s->n_merits + k] = x;
        }
        cJSON_Delete(j);
    }
    return MRS_OK;
}

/* ---- CSV files -------------------------------------------------------------------- */

static void csv_field(FILE *f, const char *t)
{
    if (!strpbrk(t, ",\"\n\r")) {
        fputs(t, f);
        return;
    }
    fputc('"', f);
    for (; *t; t++) {
        if (*t == '"')
            fputc('"', f);
        fputc(*t == '\n' || *t == '\r' ? ' ' : *t, f);
    }
    fputc('"', f);
}

static const char *status_name(mrs_sweep_status st)
{
    return st == MRS_SWEEP_OK ? "ok" : st == MRS_SWEEP_FAILED ? "failed" : "pending";
}

typedef mrs_status (*csv_body)(const mrs_sweep *s, const mrs_sweep_outcome *out,
                               const double *values, FILE *f);

static mrs_status write_csv(const char *dir, const char *name, csv_body body,
                            const mrs_sweep *s, const mrs_sweep_outcome *out,
                            const double *values, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    char path[4096];
    mrs_status st = mrs_path_join(path, sizeof path, dir, name, err);
    mrs_atomic_file *af = st ? NULL : mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    st = body(s, out, values, mrs_atomic_file_stream(af));
    if (!st)
        st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

/* Nothing in it depends on how the sweep ran: no times, no workers, no DIR. */
static mrs_status results_body(const mrs_sweep *s, const mrs_sweep_outcome *out,
                               const double *values, FILE *f)
{
    fputs("id,seed", f);
    for (size_t a = 0; a < s->n_axes; a++) {
        fputc(',', f);
        csv_field(f, s->axes[a].column);
    }
    for (size_t k = 0; k < s->n_merits; k++) {
        fputc(',', f);
        csv_field(f, s->merits[k].name);
    }
    fputs(",status,error\n", f);
    for (size_t i = 0; i < s->n_cases; i++) {
        fprintf(f, "%s,%lu", s->ids[i], mrs_sweep_case_seed_of(s, i));
        for (size_t a = 0; a < s->n_axes; a++) {
            fputc(',', f);
            csv_field(f, s->axes[a].texts[sw_case_axis_index(s, i, a)]);
        }
        for (size_t k = 0; k < s->n_merits; k++) {
            double x = values[i * s->n_merits + k];
            char num[40] = "";
            if (isfinite(x))
                sw_format_number(x, num, sizeof num);
            fprintf(f, ",%s", num);
        }
        fprintf(f, ",%s,", status_name(out[i].status));
        if (out[i].status == MRS_SWEEP_FAILED)
            csv_field(f, out[i].message);
        fputc('\n', f);
    }
    return MRS_OK;
}

static mrs_status times_body(const mrs_sweep *s, const mrs_sweep_outcome *out,
                             const double *values, FILE *f)
{
    (void)values;
    fputs("id,status,time_s,worker,run\n", f);
    for (size_t i = 0; i < s->n_cases; i++) {
        char num[40] = "";
        if (isfinite(out[i].time_s))
            snprintf(num, sizeof num, "%.6f", out[i].time_s);
        fprintf(f, "%s,%s,%s,", s->ids[i], status_name(out[i].status), num);
        csv_field(f, out[i].worker);
        fprintf(f, ",%s\n",
                out[i].status == MRS_SWEEP_PENDING ? "" : out[i].resumed ? "earlier" : "now");
    }
    return MRS_OK;
}

/* ---- statistics ------------------------------------------------------------------------ */

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Quantile @p q of sorted @p x: linear interpolation between order
 * statistics at (n − 1)·q (numpy's default, type 7 of Hyndman & Fan). */
static double quantile(const double *x, size_t n, double q)
{
    if (n == 0)
        return NAN;
    double h = (double)(n - 1) * q;
    size_t lo = (size_t)floor(h);
    if (lo + 1 >= n)
        return x[n - 1];
    return x[lo] + (h - (double)lo) * (x[lo + 1] - x[lo]);
}

static void merit_stats(mrs_json_builder *b, cJSON *o, double *x, size_t n)
{
    double sum = 0.0, ss = 0.0;
    for (size_t i = 0; i < n; i++)
        sum += x[i];
    double mean = n ? sum / (double)n : NAN;
    for (size_t i = 0; i < n; i++)
        ss += (x[i] - mean) * (x[i] - mean);
    qsort(x, n, sizeof *x, cmp_double);
    mrs_json_num(b, o, "n", (double)n);
    mrs_json_num(b, o, "mean", mean);
    mrs_json_num(b, o, "std", n > 1 ? sqrt(ss / (double)(n - 1)) : NAN);
    mrs_json_num(b, o, "min", n ? x[0] : NAN);
    mrs_json_num(b, o, "p05", quantile(x, n, 0.05));
    mrs_json_num(b, o, "median", quantile(x, n, 0.5));
    mrs_json_num(b, o, "p95", quantile(x, n, 0.95));
    mrs_json_num(b, o, "max", n ? x[n - 1] : NAN);
}

static void summary_varied(mrs_json_builder *b, cJSON *root, const mrs_sweep *s)
{
    cJSON *va = mrs_json_arr(b, root, "varied");
    for (size_t a = 0; a < s->n_axes; a++) {
        cJSON *o = mrs_json_obj(b, va, NULL);
        mrs_json_str(b, o, "column", s->axes[a].column);
        mrs_json_str(b, o, "group", sw_group_name(s->axes[a].group));
        mrs_json_str(b, o, "key", s->axes[a].key);
        mrs_json_str(b, o, "how", s->axes[a].random ? "random" : "grid");
        cJSON *vals = mrs_json_arr(b, o, "values");
        for (size_t i = 0; i < s->axes[a].n && !s->axes[a].random; i++)
            mrs_json_str(b, vals, NULL, s->axes[a].texts[i]);
    }
}

static mrs_status summary_merits(mrs_json_builder *b, cJSON *root, const mrs_sweep *s,
                                 const double *values, mrs_error *err)
{
    cJSON *ms = mrs_json_obj(b, root, "merits");
    double *x = mrs_malloc((s->n_cases ? s->n_cases : 1) * sizeof *x);
    if (!x)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    for (size_t k = 0; k < s->n_merits; k++) {
        size_t n = 0;
        for (size_t i = 0; i < s->n_cases; i++)
            if (isfinite(values[i * s->n_merits + k]))
                x[n++] = values[i * s->n_merits + k];
        cJSON *o = mrs_json_obj(b, ms, s->merits[k].name);
        mrs_json_str(b, o, "path", s->merits[k].path);
        merit_stats(b, o, x, n);
    }
    mrs_free(x);
    return MRS_OK;
}

static mrs_status write_summary(const mrs_sweep *s, const char *dir, const mrs_sweep_outcome *out,
                                const double *values, const mrs_sweep_report *rep,
                                size_t bands, mrs_error *err)
{
    char path[4096];
    mrs_status st = mrs_path_join(path, sizeof path, dir, "summary.json", err);
    mrs_json_builder b;
    if (!st && mrs_json_builder_init(&b) != MRS_OK)
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
    if (st)
        return st;
    cJSON *root = b.root;
    mrs_json_str(&b, root, "mrsusp_version", mrs_version());
    mrs_json_str(&b, root, "study", s->path);
    mrs_json_str(&b, root, "kind", s->kind->name);
    mrs_json_num(&b, root, "seed", (double)s->seed);
    mrs_json_str(&b, root, "seed_rule",
                 s->common_seeds ? "mrs_sweep_case_seed(seed, draw * replicates + replicate)"
                                 : "mrs_sweep_case_seed(seed, case number)");
    cJSON *c = mrs_json_obj(&b, root, "cases");
    mrs_json_num(&b, c, "total", (double)s->n_cases);
    mrs_json_num(&b, c, "ok", (double)rep->ok);
    mrs_json_num(&b, c, "failed", (double)rep->failed);
    mrs_json_num(&b, c, "pending", (double)rep->pending);
    mrs_json_num(&b, c, "grid_points", (double)s->grid_points);
    mrs_json_num(&b, c, "draws", (double)s->draws);
    mrs_json_num(&b, c, "replicates", (double)s->replicates);
    summary_varied(&b, root, s);
    st = summary_merits(&b, root, s, values, err);
    cJSON *fl = mrs_json_arr(&b, root, "failures");
    for (size_t i = 0; i < s->n_cases; i++) {
        if (out[i].status != MRS_SWEEP_FAILED)
            continue;
        cJSON *o = mrs_json_obj(&b, fl, NULL);
        mrs_json_str(&b, o, "id", s->ids[i]);
        mrs_json_str(&b, o, "error", out[i].message);
    }
    mrs_json_num(&b, root, "frf_bands", (double)bands);
    cJSON *t = mrs_json_obj(&b, root, "this_run");
    mrs_json_num(&b, t, "resumed", (double)rep->resumed);
    mrs_json_num(&b, t, "ran", (double)rep->ran);
    mrs_json_num(&b, t, "processes", (double)rep->processes);
    mrs_json_num(&b, t, "workers", (double)rep->workers);
    mrs_json_num(&b, t, "elapsed_s", rep->elapsed_s);
    mrs_json_num(&b, t, "run_s", rep->run_s);
    double busy = 0.0;
    for (size_t i = 0; i < s->n_cases; i++)
        if (!out[i].resumed && isfinite(out[i].time_s))
            busy += out[i].time_s;
    mrs_json_num(&b, t, "case_time_s", busy);
    mrs_json_num(&b, t, "cases_per_second",
                 rep->elapsed_s > 0 ? (double)rep->ran / rep->elapsed_s : NAN);
    if (!st)
        st = mrs_json_builder_write(&b, path, err);
    mrs_json_builder_free(&b);
    return st;
}

/* ---- figures of merit against the varied keys ------------------------------------------ */

static void safe_name(const char *in, char *out, size_t cap)
{
    size_t k = 0;
    for (; *in && k + 1 < cap; in++)
        out[k++] = ((*in >= 'a' && *in <= 'z') || (*in >= 'A' && *in <= 'Z') ||
                    (*in >= '0' && *in <= '9') || *in == '-' || *in == '_')
                       ? *in
                       : '_';
    out[k] = '\0';
}

/* x of case i on axis a: the number, or (texts, lists) the value's place. */
static double axis_x(const mrs_sweep *s, size_t i, size_t a)
{
    size_t k = sw_case_axis_index(s, i, a);
    const sw_value *v = &s->axes[a].values[k];
    return v->type == SW_NUM ? v->x : (double)k + 1.0;
}

static mrs_status merit_figure(const mrs_sweep *s, const char *fig_dir, size_t a, size_t k,
                               const double *values, double *x, double *y, mrs_error *err)
{
    size_t n = 0;
    for (size_t i = 0; i < s->n_cases; i++)
        if (isfinite(values[i * s->n_merits + k])) {
            x[n] = axis_x(s, i, a);
            y[n++] = values[i * s->n_merits + k];
        }
    if (n == 0)
        return MRS_OK;
    const sw_axis *ax = &s->axes[a];
    char title[512], xlabel[1024], base[300], m[128], c[128];
    snprintf(title, sizeof title, "%s against %s (%zu cases)", s->merits[k].name, ax->column, n);
    int numeric = ax->values[0].type == SW_NUM;
    size_t kx = (size_t)snprintf(xlabel, sizeof xlabel, "%s", ax->column);
    for (size_t v = 0; !numeric && v < ax->n && kx + 1 < sizeof xlabel; v++)
        kx += (size_t)snprintf(xlabel + kx, sizeof xlabel - kx, "%s%zu = %s", v ? ", " : " (",
                               v + 1, ax->texts[v]);
    if (!numeric && kx + 2 < sizeof xlabel)
        snprintf(xlabel + kx, sizeof xlabel - kx, ")");
    safe_name(s->merits[k].name, m, sizeof m);
    safe_name(ax->column, c, sizeof c);
    snprintf(base, sizeof base, "%s_vs_%s", m, c);
    mrs_plot *pl = mrs_plot_create(title, err);
    size_t panel = 0;
    mrs_status st = pl ? mrs_plot_add_panel(pl, &panel, err) : MRS_ENOMEM;
    if (!st)
        st = mrs_plot_set_labels(pl, panel, xlabel, s->merits[k].name, err);
    if (!st)
        st = mrs_plot_add_series(pl, panel, x, y, n, s->merits[k].name, MRS_PLOT_POINTS, err);
    /* a margin, so the points at the ends of the grid are not on the frame */
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (size_t i = 0; i < n; i++) {
        lo[0] = fmin(lo[0], x[i]);
        hi[0] = fmax(hi[0], x[i]);
        lo[1] = fmin(lo[1], y[i]);
        hi[1] = fmax(hi[1], y[i]);
    }
    for (int q = 0; q < 2; q++) {
        double pad = hi[q] > lo[q] ? 0.05 * (hi[q] - lo[q]) : fmax(fabs(lo[q]) * 0.05, 0.5);
        if (!numeric && q == 0)
            pad = 0.5;
        if (!st && q == 0)
            st = mrs_plot_set_xrange(pl, panel, lo[0] - pad, hi[0] + pad, err);
        if (!st && q == 1)
            st = mrs_plot_set_yrange(pl, panel, lo[1] - pad, hi[1] + pad, err);
    }
    if (!st) {
        mrs_plot_set_render(pl, false);
        st = mrs_plot_write(pl, fig_dir, base, err);
    }
    mrs_plot_destroy(pl);
    return st;
}

static mrs_status merit_figures(const mrs_sweep *s, const char *fig_dir, const double *values,
                                mrs_error *err)
{
    double *x = mrs_malloc((s->n_cases ? s->n_cases : 1) * sizeof *x);
    double *y = mrs_malloc((s->n_cases ? s->n_cases : 1) * sizeof *y);
    mrs_status st = x && y ? MRS_OK : mrs_error_set(err, MRS_ENOMEM, "out of memory");
    for (size_t a = 0; !st && a < s->n_axes; a++)
        for (size_t k = 0; !st && k < s->n_merits; k++)
            st = merit_figure(s, fig_dir, a, k, values, x, y, err);
    mrs_free(y);
    mrs_free(x);
    return st;
}

/* ---- the FRF band of a seed sweep ------------------------------------------------------ */

/* The band's groups: cases that differ only in their seeds. */
static int band_applies(const mrs_sweep *s)
{
    if (!s->kind->has_frf)
        return 0;
    for (size_t a = 0; a < s->n_axes; a++)
        if (s->axes[a].random)
            return 0;
    size_t per_group = s->draws * s->replicates;
    return per_group >= 2;
}

typedef struct band_acc {
    size_t m, nf, n;
    double *f;
    double *absH;     /* [n][m][nf] */
    double complex *unit; /* [n][m][nf]: H/|H| */
    double *coh;      /* [n][nf] */
    unsigned char *valid_all, *removed_any;
    char names[MRS_FRF_MAX_INPUTS][64];
} band_acc;

static void band_free(band_acc *b)
{
    mrs_free(b->f);
    mrs_free(b->absH);
    mrs_free(b->unit);
    mrs_free(b->coh);
    mrs_free(b->valid_all);
    mrs_free(b->removed_any);
}

static mrs_status band_add(band_acc *b, const mrs_frf *t, size_t cap, const char *path,
                           mrs_error *err)
{
    if (b->n == 0) {
        b->m = t->m;
        b->nf = t->nf;
        b->f = mrs_malloc(t->nf * sizeof *b->f);
        b->absH = mrs_malloc(cap * t->m * t->nf * sizeof *b->absH);
        b->unit = mrs_malloc(cap * t->m * t->nf * sizeof *b->unit);
        b->coh = mrs_malloc(cap * t->nf * sizeof *b->coh);
        b->valid_all = mrs_malloc(t->nf);
        b->removed_any = mrs_calloc(t->nf, 1);
        if (!b->f || !b->absH || !b->unit || !b->coh || !b->valid_all || !b->removed_any)
            return mrs_error_set(err, MRS_ENOMEM, "out of memory");
        memcpy(b->f, t->f, t->nf * sizeof *b->f);
        memset(b->valid_all, 1, t->nf);
        for (size_t j = 0; j < t->m; j++)
            snprintf(b->names[j], sizeof b->names[j], "%s", t->input_names[j]);
    } else if (t->m != b->m || t->nf != b->nf || memcmp(t->f, b->f, t->nf * sizeof *b->f)) {
        return mrs_error_set(err, MRS_EINVAL, "%s: another frequency grid than the first case's",
                             path);
    }
    for (size_t j = 0; j < b->m; j++)
        for (size_t k = 0; k < b->nf; k++) {
            double complex h = t->H[mrs_frf_index(t, 0, j, k)];
            double a = cabs(h);
            b->absH[(b->n * b->m + j) * b->nf + k] = a;
            b->unit[(b->n * b->m + j) * b->nf + k] = a > 0 ? h / a : 0.0;
        }
    for (size_t k = 0; k < b->nf; k++) {
        b->coh[b->n * b->nf + k] = t->coherence[k];
        b->valid_all[k] &= t->valid[k] != 0;
        b->removed_any[k] |= t->removed[k] != 0;
    }
    b->n++;
    return MRS_OK;
}

static double wrap_deg(double d)
{
    while (d > 180.0)
        d -= 360.0;
    while (d <= -180.0)
        d += 360.0;
    return d;
}

/* Per bin and input: mean and 5-95 % quantiles of |H|; the phase as the
 * circular mean arg Σ H/|H| plus the mean and quantiles of each case's
 * phase about it (wrapped to ±180°), so a band across ±180° stays whole. */
static void band_row(const band_acc *b, size_t j, size_t k, double *tmp, double out[6])
{
    double sum = 0.0;
    double complex u = 0.0;
    for (size_t c = 0; c < b->n; c++) {
        tmp[c] = b->absH[(c * b->m + j) * b->nf + k];
        sum += tmp[c];
        u += b->unit[(c * b->m + j) * b->nf + k];
    }
    qsort(tmp, b->n, sizeof *tmp, cmp_double);
    out[0] = sum / (double)b->n;
    out[1] = quantile(tmp, b->n, 0.05);
    out[2] = quantile(tmp, b->n, 0.95);
    double centre = cabs(u) > 0 ? carg(u) * MRS_DEG_PER_RAD : 0.0, dsum = 0.0;
    for (size_t c = 0; c < b->n; c++) {
        tmp[c] = wrap_deg(carg(b->unit[(c * b->m + j) * b->nf + k]) * MRS_DEG_PER_RAD - centre);
        dsum += tmp[c];
    }
    qsort(tmp, b->n, sizeof *tmp, cmp_double);
    out[3] = wrap_deg(centre + dsum / (double)b->n);
    out[4] = centre + quantile(tmp, b->n, 0.05);
    out[5] = centre + quantile(tmp, b->n, 0.95);
}

static mrs_status band_csv(const band_acc *b, const char *path, const char *ids,
                           double *rows, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    FILE *f = mrs_atomic_file_stream(af);
    fprintf(f, "# mrsusp sweep: the band of the identified paths over %zu cases (%s)\n", b->n,
            ids);
    fprintf(f, "# mean: arithmetic mean of |H| over the cases; argH mean: circular mean plus "
               "the mean phase about it\n");
    fprintf(f, "# p05, p95: 5 %% and 95 %% quantiles over the cases (linear interpolation "
               "of the order statistics, numpy's default); phases in degrees\n");
    fprintf(f, "# valid_all: 1 where every case's input spectrum was well conditioned; "
               "removed: 1 inside a removed harmonic band in some case\n");
    fputs("f_Hz", f);
    for (size_t j = 0; j < b->m; j++) {
        const char *x = b->names[j];
        fprintf(f, ",absH_%s_mean,absH_%s_p05,absH_%s_p95,argH_%s_deg_mean,argH_%s_deg_p05,"
                   "argH_%s_deg_p95",
                x, x, x, x, x, x);
    }
    fputs(",coherence_mean,valid_all,removed\n", f);
    for (size_t k = 0; k < b->nf; k++) {
        char num[40];
        sw_format_number(b->f[k], num, sizeof num);
        fputs(num, f);
        for (size_t q = 0; q < 6 * b->m; q++) {
            sw_format_number(rows[k * 6 * b->m + q], num, sizeof num);
            fprintf(f, ",%s", num);
        }
        double cs = 0.0;
        for (size_t c = 0; c < b->n; c++)
            cs += b->coh[c * b->nf + k];
        sw_format_number(cs / (double)b->n, num, sizeof num);
        fprintf(f, ",%s,%d,%d\n", num, b->valid_all[k], b->removed_any[k]);
    }
    mrs_status st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

static mrs_status band_figure(const band_acc *b, const double *rows, const char *fig_dir,
                              const char *name, double *x, double *y, mrs_error *err)
{
    char title[256];
    snprintf(title, sizeof title, "Identified paths over %zu seeds: mean and 5-95 %% band", b->n);
    mrs_plot *pl = mrs_plot_create(title, err);
    size_t p_mag = 0, p_ph = 1;
    mrs_status st = pl ? mrs_plot_add_panel(pl, &p_mag, err) : MRS_ENOMEM;
    if (!st)
        st = mrs_plot_add_panel(pl, &p_ph, err);
    if (!st)
        st = mrs_plot_set_labels(pl, p_mag, "f [Hz]", "|H|", err);
    if (!st)
        st = mrs_plot_set_labels(pl, p_ph, "f [Hz]", "arg H [deg]", err);
    if (!st)
        st = mrs_plot_set_log(pl, p_mag, false, true, err);
    size_t n = 0;
    for (size_t k = 0; k < b->nf && b->f[k] <= 30.0; k++)
        if (!b->removed_any[k] && b->valid_all[k])
            x[n++] = b->f[k];
    static const char *const WHAT[3] = {"mean", "p05", "p95"};
    for (size_t j = 0; !st && j < b->m && n; j++)
        for (int q = 0; !st && q < 6; q++) {
            size_t t = 0;
            for (size_t k = 0; k < b->nf && b->f[k] <= 30.0; k++)
                if (!b->removed_any[k] && b->valid_all[k])
                    y[t++] = rows[k * 6 * b->m + 6 * j + (size_t)q];
            char label[128];
            snprintf(label, sizeof label, "%s %s", b->names[j], WHAT[q % 3]);
            st = mrs_plot_add_series(pl, q < 3 ? p_mag : p_ph, x, y, n, label,
                                     q % 3 ? MRS_PLOT_DASHED : MRS_PLOT_LINES, err);
        }
    if (!st) {
        mrs_plot_set_render(pl, false);
        st = mrs_plot_write(pl, fig_dir, name, err);
    }
    mrs_plot_destroy(pl);
    return st;
}

static mrs_status band_group(const mrs_sweep *s, const char *dir, const char *fig_dir,
                             const mrs_sweep_outcome *out, size_t g, int many, int figures,
                             size_t *written, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    const size_t per = s->draws * s->replicates;
    band_acc b;
    memset(&b, 0, sizeof b);
    char ids[512] = "";
    size_t kid = 0;
    mrs_status st = MRS_OK;
    for (size_t c = 0; !st && c < per; c++) {
        size_t i = g * per + c;
        if (out[i].status != MRS_SWEEP_OK)
            continue;
        char path[4096];
        snprintf(path, sizeof path, "%s/cases/%s/frf.csv", dir, s->ids[i]);
        mrs_frf *t = NULL;
        st = mrs_frf_read(path, &t, err);
        if (!st)
            st = band_add(&b, t, per, path, err);
        mrs_frf_free(t);
        if (!st && kid + 8 < sizeof ids)
            kid += (size_t)snprintf(ids + kid, sizeof ids - kid, "%s%s", kid ? " " : "",
                                    s->ids[i]);
    }
    if (!st && b.n >= 2) {
        double *rows = mrs_malloc(b.nf * 6 * b.m * sizeof *rows);
        double *tmp = mrs_malloc(b.n * sizeof *tmp), *x = mrs_malloc(b.nf * sizeof *x),
               *y = mrs_malloc(b.nf * sizeof *y);
        if (!rows || !tmp || !x || !y)
            st = mrs_error_set(err, MRS_ENOMEM, "out of memory");
        for (size_t k = 0; !st && k < b.nf; k++)
            for (size_t j = 0; j < b.m; j++)
                band_row(&b, j, k, tmp, rows + k * 6 * b.m + 6 * j);
        char name[64], path[4096];
        if (many)
            snprintf(name, sizeof name, "frf_band_g%zu", g);
        else
            snprintf(name, sizeof name, "frf_band");
        snprintf(path, sizeof path, "%s/%s.csv", dir, name);
        if (!st)
            st = band_csv(&b, path, ids, rows, err);
        if (!st && figures)
            st = band_figure(&b, rows, fig_dir, name, x, y, err);
        if (!st)
            (*written)++;
        mrs_free(y);
        mrs_free(x);
        mrs_free(tmp);
        mrs_free(rows);
    }
    band_free(&b);
    return st;
}

/* ---- all of it ------------------------------------------------------------------------- */

/* The figures of an earlier run of this folder, when this run draws none
 * (--no-figures, or the study not finished): beside the new results.csv
 * they showed the old numbers. Only the figures' own files go (data,
 * scripts, images); the folder too when that empties it. */
static void clear_figures(const char *fig_dir)
{
    DIR *d = opendir(fig_dir);
    if (!d)
        return;
    for (struct dirent *e; (e = readdir(d)) != NULL;) {
        const char *nm = e->d_name;
        if (!sw_ends_with(nm, ".csv") && !sw_ends_with(nm, ".gp") && !sw_ends_with(nm, ".png") &&
            !sw_ends_with(nm, ".svg"))
            continue;
        char p[4096 + 256];
        snprintf(p, sizeof p, "%s/%s", fig_dir, nm);
        (void)unlink(p);
    }
    closedir(d);
    (void)rmdir(fig_dir);
}

mrs_status sw_write_results(const mrs_sweep *s, const char *dir, const mrs_sweep_outcome *out,
                            const mrs_sweep_options *o, const mrs_sweep_report *rep,
                            int finished, size_t *band_groups, mrs_error *err)
{
    *band_groups = 0;
    double *values = mrs_malloc((s->n_cases * s->n_merits + 1) * sizeof *values);
    if (!values)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory");
    char fig_dir[4096];
    mrs_status st = gather(s, dir, out, values, err);
    if (!st)
        st = write_csv(dir, "results.csv", results_body, s, out, values, err);
    if (!st)
        st = write_csv(dir, "times.csv", times_body, s, out, values, err);
    int figures = finished && o->output.figures;
    if (!st)
        st = mrs_path_join(fig_dir, sizeof fig_dir, dir, "figures", err);
    if (!st && !figures)
        clear_figures(fig_dir);
    if (!st && figures)
        st = mrs_make_dir(fig_dir, err);
    if (!st && figures)
        st = merit_figures(s, fig_dir, values, err);
    if (!st && finished && band_applies(s))
        for (size_t g = 0; !st && g < s->grid_points; g++)
            st = band_group(s, dir, fig_dir, out, g, s->grid_points > 1, figures, band_groups,
                            err);
    if (!st)
        st = write_summary(s, dir, out, values, rep, *band_groups, err);
    mrs_free(values);
    return st;
}
