/* Figures through gnuplot (plot.h): the figure object, the CSV of its data
 * and the gnuplot script reading it; rendering runs that script. */
#define _XOPEN_SOURCE 700 /* realpath */
#include "mrsusp/plot.h"

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"
#include "plot_internal.h"

#define PLOT_DEFAULT_WIDTH 1000u
#define PLOT_PANEL_HEIGHT 340u
#define PLOT_EXTRA_HEIGHT 60u
#define PLOT_SIZE_MIN 200u
#define PLOT_SIZE_MAX 8000u

typedef struct plot_series {
    double *x, *y;
    size_t n;
    char *label;
    unsigned style;
} plot_series;

typedef struct plot_dvec {
    double *v;
    size_t n, cap;
} plot_dvec;

typedef struct plot_panel {
    char *xlabel, *ylabel, *band_label;
    bool log_x, log_y;
    double xlo, xhi, ylo, yhi; /* NaN = automatic */
    plot_series *series;
    size_t n_series, cap_series;
    plot_dvec bands; /* pairs f_lo, f_hi */
    plot_dvec hlines, vlines;
} plot_panel;

struct mrs_plot {
    char *title;
    plot_panel panels[MRS_PLOT_MAX_PANELS];
    size_t n_panels;
    bool shared_x, render;
    unsigned width, height; /* 0 = default */
    char *gnuplot;
    size_t skipped_nonfinite, skipped_nonpos;
};

/* Line colours, cycled per panel: distinguishable and colour-blind friendly. */
static const char *const plot_colors[] = {"#0072b2", "#d55e00", "#009e73", "#cc79a7",
                                          "#e69f00", "#56b4e9", "#000000", "#999999"};
#define PLOT_N_COLORS (sizeof plot_colors / sizeof plot_colors[0])

/* ------------------------------------------------------------------------ */

/* Replace *dst by a copy of src (NULL or "" -> NULL). */
static mrs_status set_string(char **dst, const char *src, const char *what, mrs_error *err)
{
    char *c = NULL;
    if (src && src[0]) {
        c = mrs_strdup(src);
        if (!c)
            return mrs_error_set(err, MRS_ENOMEM, "out of memory for the %s", what);
    }
    mrs_free(*dst);
    *dst = c;
    return MRS_OK;
}

static mrs_status dvec_push(plot_dvec *d, double a, double b, size_t k, mrs_error *err)
{
    if (d->n + k > d->cap) {
        size_t cap = d->cap ? 2 * d->cap : 8;
        double *v = mrs_realloc(d->v, cap * sizeof *v);
        if (!v)
            return mrs_error_set(err, MRS_ENOMEM, "out of memory for a band or reference line");
        d->v = v;
        d->cap = cap;
    }
    d->v[d->n++] = a;
    if (k == 2)
        d->v[d->n++] = b;
    return MRS_OK;
}

static void panel_init(plot_panel *p)
{
    memset(p, 0, sizeof *p);
    p->xlo = p->xhi = p->ylo = p->yhi = NAN;
}

static void panel_free(plot_panel *p)
{
    mrs_free(p->xlabel);
    mrs_free(p->ylabel);
    mrs_free(p->band_label);
    for (size_t i = 0; i < p->n_series; i++) {
        mrs_free(p->series[i].x);
        mrs_free(p->series[i].y);
        mrs_free(p->series[i].label);
    }
    mrs_free(p->series);
    mrs_free(p->bands.v);
    mrs_free(p->hlines.v);
    mrs_free(p->vlines.v);
    panel_init(p);
}

mrs_plot *mrs_plot_create(const char *title, mrs_error *err)
{
    mrs_plot *p = mrs_calloc(1, sizeof *p);
    if (!p) {
        mrs_error_set(err, MRS_ENOMEM, "out of memory for a figure");
        return NULL;
    }
    for (size_t i = 0; i < MRS_PLOT_MAX_PANELS; i++)
        panel_init(&p->panels[i]);
    p->render = true;
    if (set_string(&p->title, title, "figure title", err) != MRS_OK) {
        mrs_free(p);
        return NULL;
    }
    return p;
}

void mrs_plot_reset(mrs_plot *plot)
{
    if (!plot)
        return;
    for (size_t i = 0; i < MRS_PLOT_MAX_PANELS; i++)
        panel_free(&plot->panels[i]);
    plot->n_panels = 0;
    plot->shared_x = false;
    plot->render = true;
    plot->width = plot->height = 0;
    mrs_free(plot->gnuplot);
    plot->gnuplot = NULL;
    plot->skipped_nonfinite = plot->skipped_nonpos = 0;
}

void mrs_plot_destroy(mrs_plot *plot)
{
    if (!plot)
        return;
    mrs_plot_reset(plot);
    mrs_free(plot->title);
    mrs_free(plot);
}

mrs_status mrs_plot_add_panel(mrs_plot *plot, size_t *panel, mrs_error *err)
{
    if (!plot)
        return mrs_error_set(err, MRS_EINVAL, "plot: NULL figure");
    if (plot->n_panels >= MRS_PLOT_MAX_PANELS)
        return mrs_error_set(err, MRS_EINVAL, "plot: a figure has at most %d panels",
                             MRS_PLOT_MAX_PANELS);
    if (panel)
        *panel = plot->n_panels;
    plot->n_panels++;
    return MRS_OK;
}

void mrs_plot_set_shared_x(mrs_plot *plot, bool shared)
{
    if (plot)
        plot->shared_x = shared;
}

void mrs_plot_set_render(mrs_plot *plot, bool render)
{
    if (plot)
        plot->render = render;
}

static plot_panel *get_panel(mrs_plot *plot, size_t panel, mrs_error *err)
{
    if (!plot) {
        mrs_error_set(err, MRS_EINVAL, "plot: NULL figure");
        return NULL;
    }
    if (panel >= plot->n_panels) {
        mrs_error_set(err, MRS_EINVAL, "plot: panel %zu does not exist (the figure has %zu)",
                      panel, plot->n_panels);
        return NULL;
    }
    return &plot->panels[panel];
}

mrs_status mrs_plot_set_labels(mrs_plot *plot, size_t panel, const char *xlabel,
                               const char *ylabel, mrs_error *err)
{
    plot_panel *p = get_panel(plot, panel, err);
    if (!p)
        return MRS_EINVAL;
    /* Copy both first so that a failure leaves the panel unchanged. */
    char *x = NULL, *y = NULL;
    if (set_string(&x, xlabel, "x label", err) != MRS_OK)
        return MRS_ENOMEM;
    if (set_string(&y, ylabel, "y label", err) != MRS_OK) {
        mrs_free(x);
        return MRS_ENOMEM;
    }
    mrs_free(p->xlabel);
    mrs_free(p->ylabel);
    p->xlabel = x;
    p->ylabel = y;
    return MRS_OK;
}

mrs_status mrs_plot_set_log(mrs_plot *plot, size_t panel, bool log_x, bool log_y,
                            mrs_error *err)
{
    plot_panel *p = get_panel(plot, panel, err);
    if (!p)
        return MRS_EINVAL;
    p->log_x = log_x;
    p->log_y = log_y;
    return MRS_OK;
}

static mrs_status set_range(mrs_plot *plot, size_t panel, double lo, double hi, char axis,
                            mrs_error *err)
{
    plot_panel *p = get_panel(plot, panel, err);
    if (!p)
        return MRS_EINVAL;
    if (isinf(lo) || isinf(hi))
        return mrs_error_set(err, MRS_EINVAL,
                             "plot: panel %zu: %c range [%g, %g] has an infinite end (use NaN "
                             "for automatic)",
                             panel, axis, lo, hi);
    if (!isnan(lo) && !isnan(hi) && !(lo < hi))
        return mrs_error_set(err, MRS_EINVAL, "plot: panel %zu: %c range [%g, %g] is empty",
                             panel, axis, lo, hi);
    if (axis == 'x') {
        p->xlo = lo;
        p->xhi = hi;
    } else {
        p->ylo = lo;
        p->yhi = hi;
    }
    return MRS_OK;
}

mrs_status mrs_plot_set_xrange(mrs_plot *plot, size_t panel, double lo, double hi,
                               mrs_error *err)
{
    return set_range(plot, panel, lo, hi, 'x', err);
}

mrs_status mrs_plot_set_yrange(mrs_plot *plot, size_t panel, double lo, double hi,
                               mrs_error *err)
{
    return set_range(plot, panel, lo, hi, 'y', err);
}

mrs_status mrs_plot_add_series(mrs_plot *plot, size_t panel, const double *x,
                               const double *y, size_t n, const char *label,
                               unsigned style, mrs_error *err)
{
    plot_panel *p = get_panel(plot, panel, err);
    if (!p)
        return MRS_EINVAL;
    if (!x || !y)
        return mrs_error_set(err, MRS_EINVAL, "plot: panel %zu: series '%s': NULL data", panel,
                             label ? label : "");
    if (n == 0)
        return mrs_error_set(err, MRS_EINVAL, "plot: panel %zu: series '%s' has no points",
                             panel, label ? label : "");
    if (style & ~(unsigned)(MRS_PLOT_POINTS | MRS_PLOT_DASHED))
        return mrs_error_set(err, MRS_EINVAL, "plot: panel %zu: series '%s': unknown style 0x%x",
                             panel, label ? label : "", style);
    if (p->n_series == p->cap_series) {
        size_t cap = p->cap_series ? 2 * p->cap_series : 4;
        plot_series *s = mrs_realloc(p->series, cap * sizeof *s);
        if (!s)
            return mrs_error_set(err, MRS_ENOMEM, "out of memory for a series");
        p->series = s;
        p->cap_series = cap;
    }
    plot_series s = {0};
    s.n = n;
    s.style = style;
    s.x = mrs_calloc(n, sizeof *s.x);
    s.y = mrs_calloc(n, sizeof *s.y);
    if (!s.x || !s.y || set_string(&s.label, label, "series label", err) != MRS_OK) {
        mrs_free(s.x);
        mrs_free(s.y);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory for the %zu points of series '%s'",
                             n, label ? label : "");
    }
    memcpy(s.x, x, n * sizeof *s.x);
    memcpy(s.y, y, n * sizeof *s.y);
    p->series[p->n_series++] = s;
    return MRS_OK;
}

mrs_status mrs_plot_add_band(mrs_plot *plot, size_t panel, double f_lo, double f_hi,
                             mrs_error *err)
{
    plot_panel *p = get_panel(plot, panel, err);
    if (!p)
        return MRS_EINVAL;
    if (!isfinite(f_lo) || !isfinite(f_hi) || !(f_lo < f_hi))
        return mrs_error_set(err, MRS_EINVAL,
                             "plot: panel %zu: band [%g, %g] must be finite with f_lo < f_hi",
                             panel, f_lo, f_hi);
    return dvec_push(&p->bands, f_lo, f_hi, 2, err);
}

mrs_status mrs_plot_set_band_label(mrs_plot *plot, size_t panel, const char *label,
                                   mrs_error *err)
{
    plot_panel *p = get_panel(plot, panel, err);
    if (!p)
        return MRS_EINVAL;
    return set_string(&p->band_label, label, "band label", err);
}

mrs_status mrs_plot_add_hline(mrs_plot *plot, size_t panel, double y, mrs_error *err)
{
    plot_panel *p = get_panel(plot, panel, err);
    if (!p)
        return MRS_EINVAL;
    if (!isfinite(y))
        return mrs_error_set(err, MRS_EINVAL, "plot: panel %zu: reference line y = %g", panel, y);
    return dvec_push(&p->hlines, y, 0.0, 1, err);
}

mrs_status mrs_plot_add_vline(mrs_plot *plot, size_t panel, double x, mrs_error *err)
{
    plot_panel *p = get_panel(plot, panel, err);
    if (!p)
        return MRS_EINVAL;
    if (!isfinite(x))
        return mrs_error_set(err, MRS_EINVAL, "plot: panel %zu: reference line x = %g", panel, x);
    return dvec_push(&p->vlines, x, 0.0, 1, err);
}

mrs_status mrs_plot_set_size(mrs_plot *plot, unsigned width_px, unsigned height_px,
                             mrs_error *err)
{
    if (!plot)
        return mrs_error_set(err, MRS_EINVAL, "plot: NULL figure");
    if ((width_px && (width_px < PLOT_SIZE_MIN || width_px > PLOT_SIZE_MAX)) ||
        (height_px && (height_px < PLOT_SIZE_MIN || height_px > PLOT_SIZE_MAX)))
        return mrs_error_set(err, MRS_EINVAL, "plot: size %ux%u px outside %u..%u", width_px,
                             height_px, PLOT_SIZE_MIN, PLOT_SIZE_MAX);
    plot->width = width_px;
    plot->height = height_px;
    return MRS_OK;
}

mrs_status mrs_plot_set_gnuplot(mrs_plot *plot, const char *program, mrs_error *err)
{
    if (!plot)
        return mrs_error_set(err, MRS_EINVAL, "plot: NULL figure");
    if (!program || !program[0])
        return mrs_error_set(err, MRS_EINVAL, "plot: empty gnuplot program name");
    return set_string(&plot->gnuplot, program, "gnuplot program name", err);
}

void mrs_plot_skipped(const mrs_plot *plot, size_t *nonfinite, size_t *nonpositive_log)
{
    if (nonfinite)
        *nonfinite = plot ? plot->skipped_nonfinite : 0;
    if (nonpositive_log)
        *nonpositive_log = plot ? plot->skipped_nonpos : 0;
}

/* ------------------------------------------------------------------------ */
/* Writing. */

static bool eff_log_x(const mrs_plot *plot, const plot_panel *p)
{
    return plot->shared_x ? plot->panels[0].log_x : p->log_x;
}

/* 0 = drawable, 1 = NaN/Inf, 2 = non-positive on a log axis. */
static int point_class(double x, double y, bool lx, bool ly)
{
    if (!isfinite(x) || !isfinite(y))
        return 1;
    if ((lx && x <= 0.0) || (ly && y <= 0.0))
        return 2;
    return 0;
}

/* Text for a gnuplot single-quoted string: nothing is interpreted inside
 * (no backslash escapes, no backquote command substitution, no @ macros);
 * the only special character is the quote itself, doubled. Control
 * characters would end the command, so they become spaces. */
static void gp_quote(FILE *f, const char *s)
{
    fputc('\'', f);
    for (const unsigned char *c = (const unsigned char *)(s ? s : ""); *c; c++) {
        if (*c == '\'')
            fputs("''", f);
        else if (*c < 0x20 || *c == 0x7f)
            fputc(' ', f);
        else
            fputc(*c, f);
    }
    fputc('\'', f);
}

/* A file name as a gnuplot single-quoted string (names have no control
 * characters: mrs_plot_write checks). */
static void gp_quote_name(FILE *f, const char *base, const char *ext)
{
    fputc('\'', f);
    for (const char *c = base; *c; c++) {
        if (*c == '\'')
            fputc('\'', f);
        fputc(*c, f);
    }
    fputs(ext, f);
    fputc('\'', f);
}

/* A CSV header cell: always quoted, quotes doubled, control characters as
 * spaces (RFC 4180). */
static void csv_quote_cell(FILE *f, size_t panel, const plot_series *s, size_t k, char axis)
{
    fprintf(f, "\"p%zu:", panel + 1);
    if (s->label) {
        for (const unsigned char *c = (const unsigned char *)s->label; *c; c++) {
            if (*c == '"')
                fputs("\"\"", f);
            else if (*c < 0x20 || *c == 0x7f)
                fputc(' ', f);
            else
                fputc(*c, f);
        }
    } else {
        fprintf(f, "series%zu", k + 1);
    }
    fprintf(f, ":%c\"", axis);
}

/* dir/name through io's atomic writer. */
static mrs_atomic_file *open_output(const char *dir, const char *name, mrs_error *err)
{
    char path[PATH_MAX];
    if (mrs_path_join(path, sizeof path, dir, name, err) != MRS_OK)
        return NULL;
    return mrs_atomic_file_create(path, err);
}

/* Commit (or, after a failure, abort) and free. */
static mrs_status close_output(mrs_atomic_file *af, mrs_status st, mrs_error *err)
{
    if (st == MRS_OK)
        st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    return st;
}

static mrs_status write_csv(mrs_plot *plot, const char *dir, const char *name, mrs_error *err)
{
    mrs_atomic_file *af = open_output(dir, name, err);
    if (!af)
        return err->code;
    FILE *fp = mrs_atomic_file_stream(af);
    size_t rows = 0, k = 0;
    int first = 1;
    for (size_t pi = 0; pi < plot->n_panels; pi++) {
        const plot_panel *p = &plot->panels[pi];
        for (size_t si = 0; si < p->n_series; si++, k++) {
            const plot_series *s = &p->series[si];
            if (!first)
                fputc(',', fp);
            first = 0;
            csv_quote_cell(fp, pi, s, si, 'x');
            fputc(',', fp);
            csv_quote_cell(fp, pi, s, si, 'y');
            if (s->n > rows)
                rows = s->n;
        }
    }
    fputc('\n', fp);
    plot->skipped_nonfinite = plot->skipped_nonpos = 0;
    for (size_t r = 0; r < rows; r++) {
        first = 1;
        for (size_t pi = 0; pi < plot->n_panels; pi++) {
            const plot_panel *p = &plot->panels[pi];
            bool lx = eff_log_x(plot, p);
            for (size_t si = 0; si < p->n_series; si++) {
                const plot_series *s = &p->series[si];
                if (!first)
                    fputc(',', fp);
                first = 0;
                int c = r < s->n ? point_class(s->x[r], s->y[r], lx, p->log_y) : -1;
                if (c == 0)
                    fprintf(fp, "%.17g,%.17g", s->x[r], s->y[r]);
                else if (c > 0) /* NaN breaks a gnuplot line; an empty cell would not */
                    fputs("NaN,NaN", fp);
                else
                    fputc(',', fp); /* past the end of a shorter series */
                if (c == 1)
                    plot->skipped_nonfinite++;
                else if (c == 2)
                    plot->skipped_nonpos++;
            }
        }
        fputc('\n', fp);
    }
    return close_output(af, MRS_OK, err);
}

/* Range of the drawable x data of one panel. */
static bool panel_data_x(const plot_panel *p, bool lx, double *lo, double *hi)
{
    bool any = false;
    for (size_t si = 0; si < p->n_series; si++) {
        const plot_series *s = &p->series[si];
        for (size_t i = 0; i < s->n; i++) {
            if (point_class(s->x[i], s->y[i], lx, p->log_y) != 0)
                continue;
            if (!any || s->x[i] < *lo)
                *lo = s->x[i];
            if (!any || s->x[i] > *hi)
                *hi = s->x[i];
            any = true;
        }
    }
    return any;
}

/* Range of the drawable x data of all panels (for a shared x axis). */
static bool data_x_range(const mrs_plot *plot, double *lo, double *hi)
{
    bool any = false;
    for (size_t pi = 0; pi < plot->n_panels; pi++) {
        double a = 0.0, b = 0.0;
        if (!panel_data_x(&plot->panels[pi], plot->panels[0].log_x, &a, &b))
            continue;
        *lo = any && *lo < a ? *lo : a;
        *hi = any && *hi > b ? *hi : b;
        any = true;
    }
    return any;
}

static size_t series_drawable(const mrs_plot *plot, const plot_panel *p, const plot_series *s)
{
    size_t n = 0;
    bool lx = eff_log_x(plot, p);
    for (size_t i = 0; i < s->n; i++)
        n += point_class(s->x[i], s->y[i], lx, p->log_y) == 0;
    return n;
}

static void gp_range(FILE *f, char axis, double lo, double hi)
{
    fprintf(f, "    set %crange [", axis);
    if (isnan(lo))
        fputc('*', f);
    else
        fprintf(f, "%.17g", lo);
    fputc(':', f);
    if (isnan(hi))
        fputc('*', f);
    else
        fprintf(f, "%.17g", hi);
    fputs("]\n", f);
}

static size_t label_len(const char *s)
{
    /* Characters, not bytes: UTF-8 continuation bytes do not count. */
    size_t n = 0;
    for (const unsigned char *c = (const unsigned char *)(s ? s : ""); *c; c++)
        n += (*c & 0xC0) != 0x80;
    return n;
}

/* Write the drawing of one panel (inside the script's per-terminal loop). */
static void gp_panel(FILE *f, const mrs_plot *plot, size_t pi, size_t *col,
                     const double *shared_lo, const double *shared_hi)
{
    const plot_panel *p = &plot->panels[pi];
    bool lx = eff_log_x(plot, p), ly = p->log_y;
    bool bottom = pi + 1 == plot->n_panels;
    fprintf(f, "    # ---- panel %zu ----\n", pi + 1);
    fputs("    unset object; unset arrow; unset label; unset logscale; set autoscale\n"
          "    set autoscale xfix\n",
          f);
    if (lx)
        fputs("    set logscale x; set format x '%g'\n", f);
    else
        fputs("    set format x '% h'\n", f);
    if (ly)
        fputs("    set logscale y; set format y '10^{%L}'\n", f);
    else
        fputs("    set format y '% h'\n", f);

    const char *xl = p->xlabel;
    if (plot->shared_x) {
        if (!bottom) {
            xl = NULL;
            fputs("    set format x ''\n", f);
        } else if (!xl) {
            for (size_t i = 0; i < plot->n_panels && !xl; i++)
                xl = plot->panels[i].xlabel;
        }
    }
    fputs("    set xlabel ", f);
    gp_quote(f, xl);
    fputs(" noenhanced\n    set ylabel ", f);
    gp_quote(f, p->ylabel);
    fputs(" noenhanced\n", f);

    /* Ranges. */
    double xlo = plot->shared_x ? plot->panels[0].xlo : p->xlo;
    double xhi = plot->shared_x ? plot->panels[0].xhi : p->xhi;
    if (plot->shared_x && shared_lo) {
        if (isnan(xlo))
            xlo = *shared_lo;
        if (isnan(xhi))
            xhi = *shared_hi;
        if (!(xlo < xhi)) { /* one distinct x value: widen, as gnuplot would */
            double w = xlo != 0.0 ? fabs(xlo) * 0.01 : 1.0;
            xhi = lx ? xlo * 1.01 : xlo + w;
            xlo = lx ? xlo / 1.01 : xlo - w;
        }
    }
    size_t drawable_series = 0;
    for (size_t si = 0; si < p->n_series; si++)
        drawable_series += series_drawable(plot, p, &p->series[si]) > 0;
    double ylo = p->ylo, yhi = p->yhi;
    if (drawable_series == 0) {
        /* Nothing to autoscale on: gnuplot would stop with "all points
         * undefined", so give the empty panel a nominal range. */
        if (isnan(xlo) || isnan(xhi)) {
            xlo = isnan(xlo) ? (isnan(xhi) ? (lx ? 1.0 : 0.0) : (lx ? xhi / 10 : xhi - 1)) : xlo;
            xhi = isnan(xhi) ? (lx ? xlo * 10 : xlo + 1) : xhi;
        }
        if (isnan(ylo) || isnan(yhi)) {
            ylo = isnan(ylo) ? (isnan(yhi) ? (ly ? 1.0 : 0.0) : (ly ? yhi / 10 : yhi - 1)) : ylo;
            yhi = isnan(yhi) ? (ly ? ylo * 10 : ylo + 1) : yhi;
        }
    }
    if (!isnan(xlo) || !isnan(xhi))
        gp_range(f, 'x', xlo, xhi);
    if (!isnan(ylo) || !isnan(yhi))
        gp_range(f, 'y', ylo, yhi);

    /* Shaded bands behind the data; clipped to the graph by gnuplot. */
    for (size_t b = 0; b + 1 < p->bands.n; b += 2) {
        double lo = p->bands.v[b], hi = p->bands.v[b + 1];
        if (lx && hi <= 0.0)
            continue;
        fputs("    set object rectangle from ", f);
        if (lx && lo <= 0.0)
            fputs("graph 0", f);
        else
            fprintf(f, "first %.17g", lo);
        fprintf(f, ", graph 0 to first %.17g, graph 1 fc rgb '#ffc0c0' fs solid 1.0 noborder "
                   "behind\n",
                hi);
    }
    /* Vertical reference lines as arrows in graph y units: gnuplot does not
     * clip arrows, so only those inside the x range are drawn. That range is
     * known here: fixed ends, or the data range (autoscale xfix). */
    double vlo = xlo, vhi = xhi;
    if (isnan(vlo) || isnan(vhi)) {
        double dlo = 0.0, dhi = 0.0;
        (void)panel_data_x(p, lx, &dlo, &dhi); /* drawable data exist here */
        vlo = isnan(vlo) ? dlo : vlo;
        vhi = isnan(vhi) ? dhi : vhi;
    }
    for (size_t i = 0; i < p->vlines.n; i++) {
        double v = p->vlines.v[i];
        if ((lx && v <= 0.0) || v < vlo || v > vhi)
            continue;
        fprintf(f,
                "    set arrow from first %.17g, graph 0 to first %.17g, graph 1 nohead dt 2 "
                "lw 1.2 lc rgb '#505050' front\n",
                v, v);
    }

    /* The plot command: series in order, each reading its two columns. */
    fputs("    plot ", f);
    int first = 1;
    /* Horizontal reference lines as constant functions: clipped to the graph
     * and part of the automatic y range, so they are always visible. */
    for (size_t i = 0; i < p->hlines.n; i++) {
        if (ly && p->hlines.v[i] <= 0.0)
            continue;
        if (!first)
            fputs(", \\\n         ", f);
        first = 0;
        fprintf(f, "(%.17g) with lines dt 2 lw 1.2 lc rgb '#505050' notitle", p->hlines.v[i]);
    }
    for (size_t si = 0; si < p->n_series; si++, *col += 2) {
        const plot_series *s = &p->series[si];
        if (series_drawable(plot, p, s) == 0)
            continue; /* gnuplot rejects a curve without a single point */
        if (!first)
            fputs(", \\\n         ", f);
        first = 0;
        const char *color = plot_colors[si % PLOT_N_COLORS];
        fprintf(f, "datafile using %zu:%zu skip 1 ", *col + 1, *col + 2);
        if (s->style & MRS_PLOT_POINTS)
            fprintf(f, "with points pt 7 ps 0.6 lc rgb '%s'", color);
        else
            fprintf(f, "with lines lw 1.6 %slc rgb '%s'",
                    (s->style & MRS_PLOT_DASHED) ? "dt (8,5) " : "", color);
        if (s->label) {
            fputs(" title ", f);
            gp_quote(f, s->label);
            fputs(" noenhanced", f);
        } else {
            fputs(" notitle", f);
        }
    }
    if (p->band_label && p->bands.n > 0) {
        if (!first)
            fputs(", \\\n         ", f);
        first = 0;
        fputs("keyentry with boxes fc rgb '#ffc0c0' fs solid 1.0 noborder title ", f);
        gp_quote(f, p->band_label);
        fputs(" noenhanced", f);
    }
    if (first)
        fputs("NaN notitle", f);
    fputc('\n', f);
}

static mrs_status write_script(mrs_plot *plot, const char *dir, const char *base,
                               const char *gp_name, mrs_error *err)
{
    mrs_atomic_file *af = open_output(dir, gp_name, err);
    if (!af)
        return err->code;
    FILE *f = mrs_atomic_file_stream(af);
    unsigned w = plot->width ? plot->width : PLOT_DEFAULT_WIDTH;
    unsigned h = plot->height ? plot->height
                              : PLOT_PANEL_HEIGHT * (unsigned)plot->n_panels + PLOT_EXTRA_HEIGHT;

    /* Layout in screen fractions so that stacked panels line up exactly; the
     * legend sits in the right margin (outside the data), whose width follows
     * the longest legend entry (~8 px per character at 11 pt, plus sample). */
    size_t longest = 0;
    bool any_key = false;
    for (size_t pi = 0; pi < plot->n_panels; pi++) {
        const plot_panel *p = &plot->panels[pi];
        for (size_t si = 0; si < p->n_series; si++)
            if (p->series[si].label) {
                any_key = true;
                size_t n = label_len(p->series[si].label);
                longest = n > longest ? n : longest;
            }
        if (p->band_label && p->bands.n) {
            any_key = true;
            size_t n = label_len(p->band_label);
            longest = n > longest ? n : longest;
        }
    }
    double key_px = any_key ? 8.0 * (double)longest + 80.0 : 25.0;
    if (key_px > 0.45 * w)
        key_px = 0.45 * w;
    double left = 95.0 / w, right = 1.0 - key_px / w;
    double top = 1.0 - (plot->title ? 50.0 : 20.0) / h, bottom = 60.0 / h;
    double spacing = (plot->shared_x ? 12.0 : 70.0) / h;
    if (plot->n_panels > 1) {
        /* Small images: gaps may take at most 30 % of the height. */
        double max_sp = 0.3 * (top - bottom) / (double)(plot->n_panels - 1);
        spacing = spacing < max_sp ? spacing : max_sp;
    }

    fprintf(f, MRS_PLOTP_SCRIPT_MARK "%s: '%s'.\n", mrs_version(), base);
    fputs("# Data: one (x, y) column pair per series, header row first; NaN is a\n"
          "# point that is not drawn (the line breaks there), an empty cell is past\n"
          "# the end of a shorter series. Restyle freely and re-run from this\n"
          "# folder with:  gnuplot ",
          f);
    fputs(gp_name, f);
    fputs("\n# (preset datafile, out_png, out_svg with -e to change file names).\n", f);
    fputs("if (!exists('datafile')) datafile = ", f);
    gp_quote_name(f, base, ".csv");
    fputs("\nif (!exists('out_png')) out_png = ", f);
    gp_quote_name(f, base, ".png");
    fputs("\nif (!exists('out_svg')) out_svg = ", f);
    gp_quote_name(f, base, ".svg");
    fputc('\n', f);
    fputs("set encoding utf8\n"
          "set datafile separator ','\n",
          f);
    fputs("do for [out = 1:2] {\n"
          "  if (out == 1) {\n"
          "    if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) {\n",
          f);
    fprintf(f,
            "      set terminal pngcairo size %u,%u font 'Sans,11' enhanced background "
            "'#ffffff'\n"
            "    } else {\n"
            "      set terminal png size %u,%u enhanced background '#ffffff'\n"
            "    }\n"
            "    set output out_png\n"
            "  } else {\n"
            "    set terminal svg size %u,%u font 'Sans,11' enhanced background '#ffffff'\n"
            "    set output out_svg\n"
            "  }\n",
            w, h, w, h, w, h);
    fprintf(f, "  set multiplot layout %zu,1 margins %.4f,%.4f,%.4f,%.4f spacing 0,%.4f",
            plot->n_panels, left, right, bottom, top, spacing);
    if (plot->title) {
        fputs(" title ", f);
        gp_quote(f, plot->title);
        fputs(" noenhanced", f);
    }
    fputs("\n  set key outside right top Left reverse samplen 3 spacing 1.1\n"
          "  set grid xtics ytics lw 0.8 lc rgb '#d8d8d8'\n"
          "  set border lw 1\n",
          f);

    double slo = 0.0, shi = 0.0;
    bool have_shared = plot->shared_x && data_x_range(plot, &slo, &shi);
    size_t col = 0;
    for (size_t pi = 0; pi < plot->n_panels; pi++)
        gp_panel(f, plot, pi, &col, have_shared ? &slo : NULL, have_shared ? &shi : NULL);
    fputs("  unset multiplot\n"
          "  set output\n"
          "}\n",
          f);
    return close_output(af, MRS_OK, err);
}

/* "<base><ext>" in a new string. */
static char *name_with(const char *base, const char *ext)
{
    size_t nb = strlen(base), ne = strlen(ext);
    char *s = mrs_malloc(nb + ne + 1);
    if (s) {
        memcpy(s, base, nb);
        memcpy(s + nb, ext, ne + 1);
    }
    return s;
}

static mrs_status check_write_args(const mrs_plot *plot, const char *dir, const char *basename,
                                   mrs_error *err)
{
    if (!plot)
        return mrs_error_set(err, MRS_EINVAL, "plot: NULL figure");
    if (!dir || !dir[0])
        return mrs_error_set(err, MRS_EINVAL, "plot: empty output folder");
    if (!basename || !basename[0] || strcmp(basename, ".") == 0 || strcmp(basename, "..") == 0)
        return mrs_error_set(err, MRS_EINVAL, "plot: invalid file name stem '%s'",
                             basename ? basename : "");
    for (const unsigned char *c = (const unsigned char *)basename; *c; c++)
        if (*c == '/' || *c < 0x20 || *c == 0x7f)
            return mrs_error_set(err, MRS_EINVAL,
                                 "plot: file name stem '%s' must not contain '/' or control "
                                 "characters",
                                 basename);
    if (plot->n_panels == 0)
        return mrs_error_set(err, MRS_EINVAL, "plot: figure '%s' has no panels",
                             plot->title ? plot->title : basename);
    for (size_t pi = 0; pi < plot->n_panels; pi++) {
        const plot_panel *p = &plot->panels[pi];
        bool lx = eff_log_x(plot, p);
        double xlo = plot->shared_x ? plot->panels[0].xlo : p->xlo;
        double xhi = plot->shared_x ? plot->panels[0].xhi : p->xhi;
        if (lx && ((!isnan(xlo) && xlo <= 0.0) || (!isnan(xhi) && xhi <= 0.0)))
            return mrs_error_set(err, MRS_EINVAL,
                                 "plot: panel %zu: log x axis with range [%g, %g] (ends must be "
                                 "> 0)",
                                 pi, xlo, xhi);
        if (p->log_y && ((!isnan(p->ylo) && p->ylo <= 0.0) || (!isnan(p->yhi) && p->yhi <= 0.0)))
            return mrs_error_set(err, MRS_EINVAL,
                                 "plot: panel %zu: log y axis with range [%g, %g] (ends must be "
                                 "> 0)",
                                 pi, p->ylo, p->yhi);
    }
    return MRS_OK;
}

/* Draw DIR/gp_name now, by the same code as mrs_plot_render_dir(). */
static mrs_status render(const mrs_plot *plot, const char *dir, const char *gp_name,
                         mrs_error *err)
{
    char label[PATH_MAX];
    mrs_status st = mrs_path_join(label, sizeof label, dir, gp_name, err);
    plotp_render r;
    if (st == MRS_OK)
        st = mrs_plotp_render_start(&r, dir, gp_name, label, plot->gnuplot,
                                    MRS_PLOT_RENDER_TIMEOUT_DEFAULT, 0, err);
    if (st != MRS_OK && st != MRS_EIO)
        return st;
    if (st == MRS_OK) {
        mrs_plotp_render_wait(&r);
        st = mrs_plotp_render_finish(&r, err);
    }
    if (st == MRS_EIO) {
        size_t n = strlen(err->msg);
        snprintf(err->msg + n, sizeof err->msg - n,
                 " (the data and script are written; run the script with gnuplot from that "
                 "folder)");
    }
    return st;
}

mrs_status mrs_plot_write(mrs_plot *plot, const char *dir, const char *basename,
                          mrs_error *err)
{
    mrs_error local;
    err = mrs_error_or(err, &local); /* the helpers below read err->code */
    mrs_status st = check_write_args(plot, dir, basename, err);
    if (st != MRS_OK)
        return st;
    char *csv = name_with(basename, ".csv");
    char *gp = name_with(basename, ".gp");
    if (!csv || !gp)
        st = mrs_error_set(err, MRS_ENOMEM, "out of memory for the file names of '%s'", basename);
    if (st == MRS_OK)
        st = write_csv(plot, dir, csv, err);
    if (st == MRS_OK)
        st = write_script(plot, dir, basename, gp, err);
    if (st == MRS_OK && plot->render)
        st = render(plot, dir, gp, err);
    mrs_free(csv);
    mrs_free(gp);
    return st;
}
