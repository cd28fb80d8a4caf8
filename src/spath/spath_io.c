/* Files of the secondary-path models (SPEC §10, §11): spath.json (written and
 * read back), spath_errors.csv and the figure spath_fit. */
#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"
#include "mrsusp/plot.h"
#include "spath_internal.h"

/* ---- spath.json ---------------------------------------------------------------- */

/* A number printed with 17 significant digits, so that it reads back
 * exactly: cJSON's own printer accepts a 15-digit form that is only within
 * one ulp (its compare_double tolerance). Non-finite: null. */
static cJSON *exact_number(double x)
{
    if (!isfinite(x))
        return cJSON_CreateNull();
    char buf[40];
    snprintf(buf, sizeof buf, "%.17g", x);
    return cJSON_CreateRaw(buf);
}

static void num17(mrs_json_builder *b, cJSON *obj, const char *name, double x)
{
    if (b->status || !obj)
        return;
    mrs_json_item(b, obj, name, exact_number(x));
}

static void nums17(mrs_json_builder *b, cJSON *obj, const char *name, const double *x, size_t n)
{
    cJSON *arr = mrs_json_arr(b, obj, name);
    for (size_t i = 0; i < n && arr; i++)
        num17(b, arr, NULL, x[i]);
}

static void roots17(mrs_json_builder *b, cJSON *obj, const char *name, const double complex *r,
                    size_t n)
{
    cJSON *arr = mrs_json_arr(b, obj, name);
    for (size_t i = 0; i < n && arr; i++) {
        double v[2] = {creal(r[i]), cimag(r[i])};
        nums17(b, arr, NULL, v, 2);
    }
}

static void add_trials(mrs_json_builder *b, cJSON *fit, const mrs_spath_fit_report *r)
{
    cJSON *arr = mrs_json_arr(b, fit, "trials");
    for (size_t i = 0; i < r->n_trials && arr; i++) {
        const mrs_spath_trial *t = &r->trials[i];
        cJSON *o = mrs_json_obj(b, arr, NULL);
        mrs_json_num(b, o, "na", (double)t->na);
        mrs_json_num(b, o, "nb", (double)t->nb);
        mrs_json_num(b, o, "delay_samples", (double)t->delay);
        mrs_json_str(b, o, "status", t->status ? mrs_strerror(t->status) : "ok");
        mrs_json_num(b, o, "max_phase_error_deg", t->max_phase_error_deg);
        mrs_json_num(b, o, "max_magnitude_error_db", t->max_magnitude_error_db);
        mrs_json_num(b, o, "score", t->score);
        mrs_json_bool(b, o, "criterion_met", t->criterion_met);
        mrs_json_num(b, o, "iterations", (double)t->iterations);
        mrs_json_num(b, o, "n_stabilised", (double)t->n_stabilised);
    }
}

static void add_fit(mrs_json_builder *b, cJSON *p, const mrs_spath_fit_report *r)
{
    cJSON *fit = mrs_json_obj(b, p, "fit");
    const mrs_spath_errors *e = &r->errors;
    mrs_json_num(b, fit, "n_fit_bins", (double)r->n_fit_bins);
    mrs_json_num(b, fit, "n_criterion_bins", (double)e->n_criterion);
    mrs_json_num(b, fit, "max_phase_error_at_hz", e->max_phase_error_at_hz);
    mrs_json_num(b, fit, "max_magnitude_error_at_hz", e->max_magnitude_error_at_hz);
    mrs_json_num(b, fit, "max_phase_error_all_at_hz", e->max_phase_error_all_at_hz);
    mrs_json_num(b, fit, "max_magnitude_error_all_db", e->max_magnitude_error_all_db);
    mrs_json_num(b, fit, "relative_rms_error", r->relative_rms_error);
    mrs_json_num(b, fit, "iterations", (double)r->iterations);
    mrs_json_bool(b, fit, "converged", r->converged);
    mrs_json_num(b, fit, "cond", r->cond);
    mrs_json_num(b, fit, "cond_monomial", r->cond_monomial);
    add_trials(b, fit, r);
}

static void add_path(mrs_json_builder *b, cJSON *paths, const mrs_spath_model *m,
                     const mrs_spath_fit_report *r)
{
    cJSON *p = mrs_json_obj(b, paths, m->name);
    int fir = m->kind == MRS_SPATH_FIR;
    mrs_json_str(b, p, "kind", fir ? "fir" : "iir");
    num17(b, p, "fs_hz", m->fs);
    mrs_json_num(b, p, "delay_samples", (double)m->delay);
    cJSON *ord = mrs_json_obj(b, p, "order");
    if (fir) {
        mrs_json_num(b, ord, "taps", (double)(m->nb + 1));
        nums17(b, p, "h", m->b, m->nb + 1);
    } else {
        mrs_json_num(b, ord, "na", (double)m->na);
        mrs_json_num(b, ord, "nb", (double)m->nb);
        nums17(b, p, "b", m->b, m->nb + 1);
        nums17(b, p, "a", m->a, m->na + 1);
        cJSON *sos = mrs_json_arr(b, p, "sos");
        for (size_t s = 0; s < m->nsos; s++)
            nums17(b, sos, NULL, m->sos[s], 6);
        num17(b, p, "gain", m->gain);
        roots17(b, p, "poles", m->poles, m->n_poles);
        roots17(b, p, "zeros", m->zeros, m->n_zeros);
    }
    double band[2] = {m->band_lo, m->band_hi};
    nums17(b, p, "band_hz", band, 2);
    num17(b, p, "max_phase_error_deg", m->max_phase_error_deg);
    num17(b, p, "max_magnitude_error_db", m->max_magnitude_error_db);
    num17(b, p, "rms_phase_error_deg", m->rms_phase_error_deg);
    num17(b, p, "rms_magnitude_error_db", m->rms_magnitude_error_db);
    num17(b, p, "max_phase_error_all_deg", m->max_phase_error_all_deg);
    mrs_json_bool(b, p, "criterion_met", m->criterion_met);
    mrs_json_bool(b, p, "fxlms_condition_met", m->fxlms_condition_met);
    mrs_json_num(b, p, "n_stabilised", (double)m->n_stabilised);
    cJSON *modes = mrs_json_arr(b, p, "modes");
    for (size_t i = 0; i < m->n_modes; i++) {
        cJSON *o = mrs_json_obj(b, modes, NULL);
        num17(b, o, "f_n_hz", m->modes[i].f_n);
        num17(b, o, "zeta", m->modes[i].zeta);
    }
    num17(b, p, "first_resonance_hz", m->first_resonance_hz);
    num17(b, p, "first_resonance_zeta", m->first_resonance_zeta);
    if (r)
        add_fit(b, p, r);
}

static mrs_status write_json(const char *path, const mrs_spath_model *const *models,
                             const mrs_spath_fit_report *const *reports, size_t np,
                             const mrs_output_options *o, mrs_error *err)
{
    mrs_json_builder b;
    if (mrs_json_builder_init(&b) != MRS_OK)
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
    cJSON *root = b.root;
    mrs_json_str(&b, root, "mrsusp_version", mrs_version());
    if (o->command)
        mrs_json_str(&b, root, "command", o->command);
    mrs_json_str(&b, root, "model",
                 "H(u) = u^delay B(u)/A(u), u = exp(-j 2 pi f / fs_hz), B = b[0] + b[1] u + ..., "
                 "A = a[0] + a[1] u + ..., a[0] = 1 (FIR: B = h, A = 1); sos rows [b0 b1 b2 1 a1 "
                 "a2] in u are the factored form (gain in the first row) that the filter runs; "
                 "poles and zeros [re, im] in the z plane");
    mrs_json_str(&b, root, "error_definition",
                 "magnitude error 20 log10(|H_model|/|H|) dB and phase error arg H_model - arg H "
                 "wrapped to (-180, 180] deg, per bin in spath_errors.csv; max/rms over the "
                 "criterion bins (fit bins with coherence >= the threshold), "
                 "max_phase_error_all_deg over every fit bin; FxLMS condition (paper sec. 4.4): "
                 "|phase error| < 90 deg at every fit bin");
    cJSON *paths = mrs_json_obj(&b, root, "paths");
    for (size_t i = 0; i < np; i++)
        add_path(&b, paths, models[i], reports ? reports[i] : NULL);
    mrs_status st = mrs_json_builder_write(&b, path, err);
    mrs_json_builder_free(&b);
    return st;
}

/* ---- spath_errors.csv ------------------------------------------------------------- */

static void put_num(FILE *f, double x)
{
    if (isfinite(x))
        fprintf(f, ",%.17g", x);
    else
        fputs(",", f);
}

static mrs_status write_csv(const char *path, const mrs_spath_model *const *models,
                            const mrs_spath_fit_report *const *reports, size_t np,
                            const mrs_output_options *o, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    if (!af)
        return err->code;
    FILE *f = mrs_atomic_file_stream(af);
    fprintf(f, "# mrsusp_version = %s\n", mrs_version());
    if (o->command)
        fprintf(f, "# command = %s\n", o->command);
    fprintf(f, "# one row per bin and path; magnitude_error_db = 20 log10(|H_model|/|H|), "
               "phase_error_deg = arg H_model - arg H in (-180, 180]; empty: bin not used\n");
    fprintf(f, "path,f_Hz,absH,argH_deg,absH_model,argH_model_deg,magnitude_error_db,"
               "phase_error_deg,used,criterion\n");
    for (size_t i = 0; i < np; i++) {
        const mrs_spath_fit_report *r = reports ? reports[i] : NULL;
        if (!r)
            continue;
        const mrs_spath_errors *e = &r->errors;
        for (size_t k = 0; k < e->n; k++) {
            fputs(models[i]->name, f);
            fprintf(f, ",%.17g", e->f[k]);
            put_num(f, cabs(e->H_ref[k]));
            put_num(f, carg(e->H_ref[k]) * MRS_DEG_PER_RAD);
            put_num(f, cabs(e->H_model[k]));
            put_num(f, carg(e->H_model[k]) * MRS_DEG_PER_RAD);
            put_num(f, e->magnitude_error_db[k]);
            put_num(f, e->phase_error_deg[k]);
            fprintf(f, ",%d,%d\n", e->used[k], e->criterion[k]);
        }
    }
    mrs_status st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

/* ---- the figure ----------------------------------------------------------------------- */

enum { Q_MAG, Q_PHASE, Q_PERR };

/* Series of quantity q of one path: the FRF (used bins), the model (all bins). */
static mrs_status add_path_series(mrs_plot *pl, size_t panel, int q, const mrs_spath_model *m,
                                  const mrs_spath_errors *e, size_t n, double *y, mrs_error *err)
{
    char label[96];
    mrs_status st = MRS_OK;
    if (q == Q_PERR) {
        for (size_t k = 0; k < n; k++)
            y[k] = e->used[k] ? e->phase_error_deg[k] : NAN;
        snprintf(label, sizeof label, "path %s: model - FRF", m->name);
        return mrs_plot_add_series(pl, panel, e->f, y, n, label, MRS_PLOT_LINES, err);
    }
    for (int src = 0; src < 2 && !st; src++) {
        const double complex *H = src == 0 ? e->H_ref : e->H_model;
        for (size_t k = 0; k < n; k++) {
            double v = q == Q_MAG ? cabs(H[k]) : carg(H[k]) * MRS_DEG_PER_RAD;
            y[k] = (src == 1 || e->used[k]) ? v : NAN;
        }
        if (src == 0)
            snprintf(label, sizeof label, "path %s: FRF", m->name);
        else
            snprintf(label, sizeof label, "path %s: %s model (na %zu, nb %zu)", m->name,
                     m->kind == MRS_SPATH_FIR ? "FIR" : "IIR", m->na, m->nb);
        st = mrs_plot_add_series(pl, panel, e->f, y, n, label,
                                 src == 0 ? MRS_PLOT_LINES : MRS_PLOT_DASHED, err);
    }
    return st;
}

static mrs_status write_figure(const char *dir, const mrs_spath_model *const *models,
                               const mrs_spath_fit_report *const *reports, size_t np,
                               const mrs_output_options *o, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    size_t nmax = 1;
    for (size_t i = 0; i < np; i++)
        if (reports && reports[i] && reports[i]->errors.n > nmax)
            nmax = reports[i]->errors.n;
    double *y = mrs_malloc(nmax * sizeof *y);
    mrs_plot *pl = y ? mrs_plot_create("Secondary-path models vs FRF (FxLMS limit +-90 deg)", err)
                     : NULL;
    if (!pl) {
        mrs_free(y);
        return y ? err->code : mrs_error_set(err, MRS_ENOMEM, "spath figure: out of memory");
    }
    static const char *const ylab[3] = {"|H| [m s^-2 N^-1]", "arg H [deg]", "phase error [deg]"};
    double f_max = o->f_max_plot;
    mrs_status st = MRS_OK;
    for (int q = Q_MAG; q <= Q_PERR && !st; q++) {
        size_t panel = 0;
        st = mrs_plot_add_panel(pl, &panel, err);
        if (!st) st = mrs_plot_set_labels(pl, panel, "frequency [Hz]", ylab[q], err);
        if (!st && q == Q_MAG) st = mrs_plot_set_log(pl, panel, false, true, err);
        if (!st) st = mrs_plot_set_xrange(pl, panel, 0.0, f_max, err);
        if (!st && q == Q_PHASE) st = mrs_plot_set_yrange(pl, panel, -180.0, 180.0, err);
        if (!st && q == Q_PERR) st = mrs_plot_add_hline(pl, panel, 90.0, err);
        if (!st && q == Q_PERR) st = mrs_plot_add_hline(pl, panel, -90.0, err);
        for (size_t i = 0; i < np && !st; i++) {
            const mrs_spath_fit_report *r = reports ? reports[i] : NULL;
            if (!r || !r->errors.n)
                continue;
            size_t n = 0;
            while (n < r->errors.n && r->errors.f[n] <= f_max)
                n++;
            if (n > 0)
                st = add_path_series(pl, panel, q, models[i], &r->errors, n, y, err);
        }
    }
    if (!st) mrs_plot_set_shared_x(pl, true);
    if (!st) mrs_plot_set_render(pl, o->render != 0);
    if (!st) st = mrs_plot_write(pl, dir, "spath_fit", err);
    mrs_plot_destroy(pl);
    mrs_free(y);
    return st;
}

mrs_status mrs_spath_write(const char *dir, const mrs_spath_model *const *models,
                           const mrs_spath_fit_report *const *reports, size_t n_paths,
                           const mrs_output_options *o, mrs_error *err)
{
    if (!dir || !models || n_paths == 0)
        return mrs_error_set(err, MRS_EINVAL, "spath output: NULL folder or no models");
    for (size_t i = 0; i < n_paths; i++) {
        if (!models[i] || !models[i]->name[0])
            return mrs_error_set(err, MRS_EINVAL, "spath output: model %zu is NULL or has no "
                                 "name", i);
        for (const char *c = models[i]->name; *c; c++)
            if (*c == ',' || *c == '"' || (unsigned char)*c < 0x20)
                return mrs_error_set(err, MRS_EINVAL, "spath output: model name '%s' holds a "
                                     "comma, quote or control character", models[i]->name);
        for (size_t j = 0; j < i; j++)
            if (strcmp(models[i]->name, models[j]->name) == 0)
                return mrs_error_set(err, MRS_EINVAL, "spath output: two models named '%s'",
                                     models[i]->name);
    }
    mrs_output_options def;
    if (o)
        def = *o;
    else
        mrs_output_options_default(&def);
    if (def.f_max_plot == 0.0)
        def.f_max_plot = isfinite(models[0]->band_hi) ? models[0]->band_hi : models[0]->fs / 2.0;
    if (!(def.f_max_plot > 0.0) || !isfinite(def.f_max_plot))
        return mrs_error_set(err, MRS_EINVAL, "spath output: f_max_plot = %g must be > 0",
                             def.f_max_plot);
    char path[4096];
    mrs_status st = mrs_path_join(path, sizeof path, dir, "spath.json", err);
    if (!st) st = write_json(path, models, reports, n_paths, &def, err);
    if (!st) st = mrs_path_join(path, sizeof path, dir, "spath_errors.csv", err);
    if (!st) st = write_csv(path, models, reports, n_paths, &def, err);
    if (!st && def.figures)
        st = write_figure(dir, models, reports, n_paths, &def, err);
    return st;
}

/* ---- reading spath.json back --------------------------------------------------------- */

typedef struct reader {
    const char *file, *path_name;
    mrs_error *err;
} reader;

static mrs_status bad(const reader *r, const char *key, const char *what)
{
    return mrs_error_set(r->err, MRS_EFORMAT, "%s: paths.%s.%s: %s", r->file, r->path_name, key,
                         what);
}

/* A number (null: NaN); @p required: absent is an error. */
static mrs_status get_num(const reader *r, const cJSON *o, const char *key, int required,
                          double *x)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (!v) {
        *x = NAN;
        return required ? bad(r, key, "missing") : MRS_OK;
    }
    if (cJSON_IsNull(v)) {
        *x = NAN;
        return MRS_OK;
    }
    if (!cJSON_IsNumber(v))
        return bad(r, key, "expected a number");
    *x = v->valuedouble;
    return MRS_OK;
}

static mrs_status get_count(const reader *r, const cJSON *o, const char *key, size_t max,
                            size_t *n)
{
    double x = NAN;
    mrs_status st = get_num(r, o, key, 1, &x);
    if (st)
        return st;
    if (!(x >= 0.0 && x <= (double)max && x == floor(x)))
        return mrs_error_set(r->err, MRS_ERANGE, "%s: paths.%s.%s = %g outside 0..%zu", r->file,
                             r->path_name, key, x, max);
    *n = (size_t)x;
    return MRS_OK;
}

static int get_bool(const cJSON *o, const char *key)
{
    return cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(o, key));
}

/* An array of exactly @p n numbers (null: NaN). */
static mrs_status get_array(const reader *r, const cJSON *arr, const char *key, size_t n,
                            double *x)
{
    if (!cJSON_IsArray(arr) || (size_t)cJSON_GetArraySize(arr) != n) {
        char what[64];
        snprintf(what, sizeof what, "expected an array of %zu numbers", n);
        return bad(r, key, what);
    }
    size_t i = 0;
    const cJSON *v;
    cJSON_ArrayForEach(v, arr) {
        if (cJSON_IsNull(v))
            x[i++] = NAN;
        else if (cJSON_IsNumber(v))
            x[i++] = v->valuedouble;
        else
            return bad(r, key, "expected numbers");
    }
    return MRS_OK;
}

static mrs_status get_roots(const reader *r, const cJSON *o, const char *key, size_t max,
                            double complex *z, size_t *n)
{
    const cJSON *arr = cJSON_GetObjectItemCaseSensitive(o, key);
    if (!cJSON_IsArray(arr) || (size_t)cJSON_GetArraySize(arr) > max)
        return bad(r, key, "expected an array of [re, im] pairs");
    size_t i = 0;
    const cJSON *v;
    cJSON_ArrayForEach(v, arr) {
        double p[2];
        mrs_status st = get_array(r, v, key, 2, p);
        if (st)
            return st;
        z[i++] = p[0] + I * p[1]; /* finite (checked above); clang lacks CMPLX */
    }
    *n = i;
    return MRS_OK;
}

/* The factored form as written (sections, gain, roots). */
static mrs_status read_factored(const reader *r, const cJSON *p, const cJSON *sos,
                                mrs_spath_model *m)
{
    if (!cJSON_IsArray(sos) || cJSON_GetArraySize(sos) < 1 ||
        cJSON_GetArraySize(sos) > MRS_SPATH_MAX_SECTIONS)
        return bad(r, "sos", "expected 1..12 rows");
    size_t s = 0;
    const cJSON *row;
    cJSON_ArrayForEach(row, sos) {
        mrs_status st = get_array(r, row, "sos", 6, m->sos[s++]);
        if (st)
            return st;
    }
    m->nsos = s;
    mrs_status st = get_num(r, p, "gain", 1, &m->gain);
    if (!st) st = get_roots(r, p, "poles", MRS_SPATH_MAX_ORDER, m->poles, &m->n_poles);
    if (!st) st = get_roots(r, p, "zeros", MRS_SPATH_MAX_ORDER, m->zeros, &m->n_zeros);
    if (!st && (m->n_poles != m->na || m->n_zeros > m->nb))
        st = bad(r, "poles", "the numbers of poles and zeros do not match the order");
    return st;
}

static mrs_status read_coeffs(const reader *r, const cJSON *p, mrs_spath_model *m)
{
    char kind[8] = "";
    const cJSON *k = cJSON_GetObjectItemCaseSensitive(p, "kind");
    if (cJSON_IsString(k))
        snprintf(kind, sizeof kind, "%s", k->valuestring);
    int fir = strcmp(kind, "fir") == 0;
    if (!fir && strcmp(kind, "iir") != 0)
        return bad(r, "kind", "expected \"iir\" or \"fir\"");
    double fs, d;
    mrs_status st = get_num(r, p, "fs_hz", 1, &fs);
    if (!st) st = get_num(r, p, "delay_samples", 1, &d);
    if (st)
        return st;
    if (!(d >= 0.0 && d <= MRS_SPATH_MAX_DELAY && d == floor(d)))
        return mrs_error_set(r->err, MRS_ERANGE, "%s: paths.%s.delay_samples = %g outside 0..%d",
                             r->file, r->path_name, d, MRS_SPATH_MAX_DELAY);
    const cJSON *ord = cJSON_GetObjectItemCaseSensitive(p, "order");
    if (!cJSON_IsObject(ord))
        return bad(r, "order", "missing");
    if (fir) {
        size_t taps = 0;
        double *h = mrs_malloc(MRS_SPATH_MAX_TAPS * sizeof *h);
        if (!h)
            return mrs_error_set(r->err, MRS_ENOMEM, "%s: out of memory", r->file);
        st = get_count(r, ord, "taps", MRS_SPATH_MAX_TAPS, &taps);
        if (!st && taps == 0)
            st = bad(r, "order.taps", "must be >= 1");
        if (!st) st = get_array(r, cJSON_GetObjectItemCaseSensitive(p, "h"), "h", taps, h);
        if (!st) st = mrs_spath_model_from_fir(h, taps, fs, (unsigned)d, m, r->err);
        mrs_free(h);
        return st;
    }
    size_t na = 0, nb = 0;
    double b[MRS_SPATH_MAX_ORDER + 1], a[MRS_SPATH_MAX_ORDER + 1];
    st = get_count(r, ord, "na", MRS_SPATH_MAX_ORDER, &na);
    if (!st) st = get_count(r, ord, "nb", MRS_SPATH_MAX_ORDER, &nb);
    if (!st) st = get_array(r, cJSON_GetObjectItemCaseSensitive(p, "b"), "b", nb + 1, b);
    if (!st) st = get_array(r, cJSON_GetObjectItemCaseSensitive(p, "a"), "a", na + 1, a);
    if (st)
        return st;
    const cJSON *sos = cJSON_GetObjectItemCaseSensitive(p, "sos");
    if (!sos) /* written by hand: factor b, a */
        return mrs_spath_model_from_ba(b, nb, a, na, fs, (unsigned)d, m, r->err);
    spath_model_clear(m);
    m->kind = MRS_SPATH_IIR;
    m->fs = fs;
    m->delay = (unsigned)d;
    m->na = na;
    m->nb = nb;
    memcpy(m->b, b, (nb + 1) * sizeof *b);
    memcpy(m->a, a, (na + 1) * sizeof *a);
    if (!(fs > 0.0) || !isfinite(fs))
        return bad(r, "fs_hz", "must be finite and > 0");
    return read_factored(r, p, sos, m);
}

static mrs_status read_summary(const reader *r, const cJSON *p, mrs_spath_model *m)
{
    double band[2] = {NAN, NAN}, ns = 0.0;
    const cJSON *bj = cJSON_GetObjectItemCaseSensitive(p, "band_hz");
    mrs_status st = bj ? get_array(r, bj, "band_hz", 2, band) : MRS_OK;
    m->band_lo = band[0];
    m->band_hi = band[1];
    if (!st) st = get_num(r, p, "max_phase_error_deg", 0, &m->max_phase_error_deg);
    if (!st) st = get_num(r, p, "max_magnitude_error_db", 0, &m->max_magnitude_error_db);
    if (!st) st = get_num(r, p, "rms_phase_error_deg", 0, &m->rms_phase_error_deg);
    if (!st) st = get_num(r, p, "rms_magnitude_error_db", 0, &m->rms_magnitude_error_db);
    if (!st) st = get_num(r, p, "max_phase_error_all_deg", 0, &m->max_phase_error_all_deg);
    if (!st) st = get_num(r, p, "first_resonance_hz", 0, &m->first_resonance_hz);
    if (!st) st = get_num(r, p, "first_resonance_zeta", 0, &m->first_resonance_zeta);
    if (!st) st = get_num(r, p, "n_stabilised", 0, &ns);
    if (st)
        return st;
    m->n_stabilised = ns >= 0.0 && ns <= 1e6 ? (unsigned)ns : 0;
    m->criterion_met = get_bool(p, "criterion_met");
    m->fxlms_condition_met = get_bool(p, "fxlms_condition_met");
    const cJSON *modes = cJSON_GetObjectItemCaseSensitive(p, "modes");
    if (!modes) { /* written by hand: the modes of the poles */
        m->n_modes = mrs_spath_modes(m, 0.0, m->fs / 2.0, 0.3, m->modes, NULL, NULL);
        return MRS_OK;
    }
    if (!cJSON_IsArray(modes) || cJSON_GetArraySize(modes) > MRS_SPATH_MAX_ORDER)
        return bad(r, "modes", "expected an array of at most 24 modes");
    size_t i = 0;
    const cJSON *md;
    cJSON_ArrayForEach(md, modes) {
        st = get_num(r, md, "f_n_hz", 1, &m->modes[i].f_n);
        if (!st) st = get_num(r, md, "zeta", 1, &m->modes[i].zeta);
        if (st)
            return st;
        i++;
    }
    m->n_modes = i;
    return MRS_OK;
}

static char *slurp(const char *path, mrs_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        mrs_error_set(err, MRS_EIO, "%s: cannot open: %s", path, strerror(errno));
        return NULL;
    }
    size_t cap = 4096, n = 0;
    char *buf = mrs_malloc(cap);
    while (buf) {
        n += fread(buf + n, 1, cap - n - 1, f);
        if (n < cap - 1)
            break;
        char *nb = mrs_realloc(buf, cap * 2);
        if (!nb) {
            mrs_free(buf);
            buf = NULL;
            break;
        }
        buf = nb;
        cap *= 2;
    }
    int bad_read = ferror(f);
    fclose(f);
    if (!buf) {
        mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
        return NULL;
    }
    if (bad_read) {
        mrs_free(buf);
        mrs_error_set(err, MRS_EIO, "%s: read error", path);
        return NULL;
    }
    buf[n] = '\0';
    return buf;
}

mrs_status mrs_spath_read(const char *path, const char *name, mrs_spath_model *m,
                          mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_library_init();
    if (!path || !m)
        return mrs_error_set(err, MRS_EINVAL, "spath read: NULL %s", !path ? "path" : "model");
    spath_model_clear(m);
    char *text = slurp(path, err);
    if (!text)
        return err->code;
    const char *end = NULL;
    cJSON *root = cJSON_ParseWithOpts(text, &end, 0);
    if (!root) {
        size_t at = end ? (size_t)(end - text) : 0, line = 1, col = 1;
        for (size_t i = 0; i < at; i++) {
            line += text[i] == '\n';
            col = text[i] == '\n' ? 1 : col + 1;
        }
        mrs_free(text);
        return mrs_error_set(err, MRS_EFORMAT, "%s:%zu:%zu: not valid JSON", path, line, col);
    }
    mrs_free(text);
    const cJSON *paths = cJSON_GetObjectItemCaseSensitive(root, "paths");
    const cJSON *p = NULL;
    mrs_status st = MRS_OK;
    if (!cJSON_IsObject(paths))
        st = mrs_error_set(err, MRS_EFORMAT, "%s: no \"paths\" object", path);
    else if (name)
        p = cJSON_GetObjectItemCaseSensitive(paths, name);
    else
        p = paths->child;
    if (!st && !cJSON_IsObject(p))
        st = mrs_error_set(err, MRS_ENOTFOUND, "%s: no path '%s' under \"paths\"", path,
                           name ? name : "(first)");
    if (!st) {
        reader r = {path, p->string, err};
        st = read_coeffs(&r, p, m);
        if (!st) st = read_summary(&r, p, m);
        if (!st) snprintf(m->name, sizeof m->name, "%s", p->string);
    }
    cJSON_Delete(root);
    if (st)
        spath_model_clear(m);
    return st;
}
