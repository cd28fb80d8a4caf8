/**
 * @file plot.h
 * @brief Figures through gnuplot: Bode magnitude/phase, coherence, PSDs with
 *        removed bands shaded, force–velocity loops, time series, overlays.
 *
 * A figure (::mrs_plot) is 1..4 panels stacked vertically. Each panel has axis
 * labels, optional log x / log y, optional fixed ranges (auto by default),
 * a list of series (copied at add time), vertical shaded bands [f_lo, f_hi]
 * (light red, like the removed harmonic bands of the paper's Fig. 9) and
 * horizontal / vertical reference lines (e.g. ±90° for the FxLMS condition).
 *
 * mrs_plot_write() produces in DIR:
 *  - basename.csv: every series as two columns (x, y), header row named
 *    "p<panel>:<series label>:x|y"; full-precision values (%.17g, so they read
 *    back exactly); shorter series are padded with empty cells; points that
 *    cannot be drawn (NaN/Inf in x or y, or x ≤ 0 / y ≤ 0 on a log axis) are
 *    written as NaN, where gnuplot breaks the line (gaps such as removed
 *    harmonic bands stay gaps);
 *  - basename.gp: a self-contained gnuplot script reading basename.csv. Run it
 *    from DIR (`cd DIR && gnuplot basename.gp`) to get basename.png and
 *    basename.svg again after restyling; the variables `datafile`, `out_png`
 *    and `out_svg` may be preset with `gnuplot -e` to change the file names;
 *  - basename.png (pngcairo if gnuplot has it, else png) and basename.svg,
 *    rendered by running gnuplot as a subprocess (no shell; its output is
 *    captured, never printed; it leads its own process group), unless
 *    rendering is turned off.
 * Every file is written atomically (temporary file in DIR, then rename), so
 * a failure never leaves a partial output or a temporary file behind. The
 * images are moved into place only together and only when gnuplot exited 0
 * within its time limit and both are complete: the PNG from its signature
 * to its IEND chunk, the SVG ending with `</svg>` (gnuplot exits 0 even when
 * a full disk cut an image short).
 *
 * Figures can also be drawn later, many at a time: write them with rendering
 * off (mrs_plot_set_render(plot, false)), then mrs_plot_render_dir() runs
 * every script of a folder tree in parallel gnuplot processes. The CSV and
 * the script are the same bytes either way, and so is the way gnuplot is run
 * (one code path), so the images are too.
 *
 * User text (title, labels, legend entries) is shown literally: quotes,
 * backslashes, backquotes, `@`, `_`, `^`, braces are all safe (the script
 * uses gnuplot single-quoted strings, which interpret nothing, and
 * `noenhanced` text); control characters such as newlines become spaces.
 *
 * Panel indices are 0-based (0 = top) in the API and in error messages; the
 * CSV header numbers panels from 1 ("p1" = top). The legend of each panel
 * sits to the right of the plot area, so it never covers data. A panel with
 * no drawable point gets a nominal range ([0,1], or [1,10] on a log axis)
 * for its automatic ends.
 */
#ifndef MRSUSP_PLOT_H
#define MRSUSP_PLOT_H

#include <stdbool.h>
#include <stddef.h>

#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Opaque figure. */
typedef struct mrs_plot mrs_plot;

/** Largest number of panels in one figure. */
#define MRS_PLOT_MAX_PANELS 4

/** Series style flags for mrs_plot_add_series() (OR them). */
enum {
    MRS_PLOT_LINES = 0u,        /**< solid line (default) */
    MRS_PLOT_POINTS = 1u << 0,  /**< markers instead of a line */
    MRS_PLOT_DASHED = 1u << 1,  /**< dashed line (ignored with points) */
};

/**
 * New empty figure (no panels yet).
 * @param title figure title shown above the panels; NULL or "" for none.
 * @return the figure, or NULL with @p err set (MRS_ENOMEM).
 */
mrs_plot *mrs_plot_create(const char *title, mrs_error *err);

/** Free a figure. NULL-safe. */
void mrs_plot_destroy(mrs_plot *plot);

/** Remove all panels, series, bands, lines and settings except the title. */
void mrs_plot_reset(mrs_plot *plot);

/**
 * Append a panel below the existing ones.
 * @param panel receives the panel index (0 = top); may be NULL.
 * @return MRS_EINVAL if the figure already has ::MRS_PLOT_MAX_PANELS panels.
 */
mrs_status mrs_plot_add_panel(mrs_plot *plot, size_t *panel, mrs_error *err);

/**
 * Shared x axis (default off): all panels use the x range of panel 0 (its
 * fixed range, or else the range of all panels' drawable data), panel 0's log
 * x setting, and only the bottom panel shows x tic labels and its x label
 * (or, if that panel has none, the first non-empty x label).
 */
void mrs_plot_set_shared_x(mrs_plot *plot, bool shared);

/** Axis labels of a panel; NULL or "" for none. */
mrs_status mrs_plot_set_labels(mrs_plot *plot, size_t panel, const char *xlabel,
                               const char *ylabel, mrs_error *err);

/** Logarithmic x and/or y axis of a panel (points ≤ 0 on a log axis are skipped). */
mrs_status mrs_plot_set_log(mrs_plot *plot, size_t panel, bool log_x, bool log_y,
                            mrs_error *err);

/**
 * Fixed x range of a panel, in data units. NaN for @p lo or @p hi leaves that
 * end automatic (both NaN = fully automatic, the default). Finite ends must
 * satisfy lo < hi; ±Inf is rejected. On a log axis, finite ends must be > 0
 * (checked by mrs_plot_write(), since the log flag may be set later).
 */
mrs_status mrs_plot_set_xrange(mrs_plot *plot, size_t panel, double lo, double hi,
                               mrs_error *err);
/** Fixed y range of a panel; same rules as mrs_plot_set_xrange(). */
mrs_status mrs_plot_set_yrange(mrs_plot *plot, size_t panel, double lo, double hi,
                               mrs_error *err);

/**
 * Add a series of @p n ≥ 1 points (x[i], y[i]) to a panel; the data are copied.
 * NaN/Inf values are allowed and skipped at write time.
 * @param label legend entry; NULL or "" for none (the CSV column is then
 *              named "series<k>").
 * @param style ::MRS_PLOT_LINES, ::MRS_PLOT_POINTS, optionally | ::MRS_PLOT_DASHED.
 */
mrs_status mrs_plot_add_series(mrs_plot *plot, size_t panel, const double *x,
                               const double *y, size_t n, const char *label,
                               unsigned style, mrs_error *err);

/**
 * Shade the vertical band f_lo ≤ x ≤ f_hi of a panel (light red, behind the
 * data). Both finite, f_lo < f_hi. On a log x axis a band with f_lo ≤ 0 starts
 * at the left edge and one with f_hi ≤ 0 is not drawn.
 */
mrs_status mrs_plot_add_band(mrs_plot *plot, size_t panel, double f_lo, double f_hi,
                             mrs_error *err);

/** Legend entry for a panel's shaded bands (e.g. "removed bands"); NULL = none. */
mrs_status mrs_plot_set_band_label(mrs_plot *plot, size_t panel, const char *label,
                                   mrs_error *err);

/** Horizontal reference line y = @p y (finite; dashed grey). It is part of
 *  the automatic y range, so it is always visible. Not drawn if y ≤ 0 on a
 *  log y axis. */
mrs_status mrs_plot_add_hline(mrs_plot *plot, size_t panel, double y, mrs_error *err);
/** Vertical reference line x = @p x (finite; dashed grey). Drawn only if it
 *  lies inside the panel's x range (fixed, or the data's), and not if x ≤ 0
 *  on a log x axis. */
mrs_status mrs_plot_add_vline(mrs_plot *plot, size_t panel, double x, mrs_error *err);

/**
 * Image size in pixels (SVG uses the same size). Defaults: 1000 wide, 340 per
 * panel + 60 high. Range 200..8000 each; 0 keeps the default for that one.
 */
mrs_status mrs_plot_set_size(mrs_plot *plot, unsigned width_px, unsigned height_px,
                             mrs_error *err);

/** Render PNG and SVG in mrs_plot_write() (default true); false writes only
 *  the CSV and the script. */
void mrs_plot_set_render(mrs_plot *plot, bool render);

/**
 * gnuplot executable (default "gnuplot"): a name looked up in PATH, or a path
 * (a relative path is taken from the current working directory, although
 * gnuplot itself runs with DIR as its working directory).
 */
mrs_status mrs_plot_set_gnuplot(mrs_plot *plot, const char *program, mrs_error *err);

/**
 * Write DIR/basename.csv and DIR/basename.gp, then (if rendering) run gnuplot
 * to make DIR/basename.png and DIR/basename.svg.
 * @param dir existing, writable directory.
 * @param basename file name stem without folder: non-empty, no '/', no
 *                 control characters.
 * gnuplot gets ::MRS_PLOT_RENDER_TIMEOUT_DEFAULT seconds, as with
 * mrs_plot_render_dir()'s default; past that it is killed.
 * @return MRS_OK; MRS_EINVAL (no panels, bad name, log axis with a range end
 *         ≤ 0); MRS_EIO (a file could not be written — the message names the
 *         file and the reason —, gnuplot not found, or gnuplot failed — the
 *         message quotes gnuplot's first error line, or says it "timed out
 *         after N s", or that an image is empty or unfinished; the CSV and
 *         script are then present, and no PNG/SVG was replaced); MRS_ENOMEM.
 */
mrs_status mrs_plot_write(mrs_plot *plot, const char *dir, const char *basename,
                          mrs_error *err);

/* ---- Drawing the figures of a folder, in parallel ---- */

/** Default time limit of one figure script in mrs_plot_render_dir() and
 *  mrs_plot_write() [s]: real figures take well under a second. */
#define MRS_PLOT_RENDER_TIMEOUT_DEFAULT 60u
/** Largest time limit mrs_plot_render_options::timeout_s accepts [s] (one day). */
#define MRS_PLOT_RENDER_TIMEOUT_MAX 86400u

/** Options of mrs_plot_render_dir(); mrs_plot_render_options_default() gives
 *  the defaults. */
typedef struct mrs_plot_render_options {
    /** gnuplot processes at a time, 1..64; 0 (default): the number of online
     *  CPUs, at least 2. */
    unsigned jobs;
    /** gnuplot executable as for mrs_plot_set_gnuplot(); NULL (default):
     *  "gnuplot" looked up in PATH. */
    const char *gnuplot;
    /** Polled about every 20 ms while gnuplot runs (NULL: never): non-zero
     *  stops the run — every gnuplot still running is killed (SIGKILL to its
     *  process group) and reaped, and its temporary images are removed.
     *  gnuplot runs in its own process group, so a Ctrl-C at the terminal
     *  reaches only the caller: a caller that must stop on it passes a
     *  callback that reports the signal. */
    int (*cancel)(void *user);
    void *cancel_user; /**< passed to @p cancel */
    /** Time limit of each figure script in seconds of real (monotonic) time
     *  from its start, 0..::MRS_PLOT_RENDER_TIMEOUT_MAX (else MRS_EINVAL);
     *  0: none; default ::MRS_PLOT_RENDER_TIMEOUT_DEFAULT (60 s). A gnuplot
     *  still running then is killed (SIGKILL to its process group) and
     *  reaped, and the figure counts as failed ("timed out after N s"). */
    unsigned timeout_s;
} mrs_plot_render_options;

/** Fill @p o with the defaults above. NULL-safe. */
void mrs_plot_render_options_default(mrs_plot_render_options *o);

/** What mrs_plot_render_dir() did. */
typedef struct mrs_plot_render_report {
    size_t scripts;  /**< figure scripts found */
    size_t rendered; /**< drawn: PNG and SVG moved into place */
    size_t failed;   /**< not drawn (gnuplot missing, failing, timed out, or
                          leaving an empty or unfinished image) */
} mrs_plot_render_report;

/**
 * Draw every figure script under @p dir: each regular file `NAME.gp` in
 * @p dir or its subfolders (symbolic links are not followed; names starting
 * with '.' are skipped) whose first line is the one mrs_plot_write() writes
 * ("# Figure written by mrsusp ..."); other .gp files are left alone. Each
 * runs as `gnuplot -e "out_png=...; out_svg=..." NAME.gp` inside its folder,
 * into temporary files renamed onto NAME.png and NAME.svg when gnuplot exits
 * 0 within @p opt->timeout_s and both are complete images — the same as
 * mrs_plot_write() with rendering on — with up to @p opt->jobs processes at
 * a time. A figure that fails does not stop the others. A figure whose
 * gnuplot ran and failed (non-zero exit or signal, time limit, an image
 * empty or unfinished) has no image afterwards: its temporary images, and
 * any NAME.png and NAME.svg (written by gnuplot itself under those names, or
 * left from before), are removed, so no partial or stale image stays beside
 * its data; when gnuplot could not be started the folder is left as it
 * was.
 *
 * @param opt NULL: defaults.
 * @param rep may be NULL; filled also on failure.
 * @return MRS_OK (also when there is no script); MRS_EIO when some figure
 *         was not drawn — the message is that of the first failing script in
 *         name order, "sub/NAME.gp: <reason>" (gnuplot not found, its exit
 *         status and first error line, "timed out after N s", an empty or
 *         unfinished image), relative to @p dir;
 *         the figures drawn stay, no temporary file is left; MRS_EINTERRUPTED
 *         when @p opt->cancel asked to stop (checked once more at the end);
 *         MRS_EIO when @p dir cannot be read; MRS_EINVAL (also @p
 *         opt->timeout_s out of range), MRS_ENOMEM.
 */
mrs_status mrs_plot_render_dir(const char *dir, const mrs_plot_render_options *opt,
                               mrs_plot_render_report *rep, mrs_error *err);

/**
 * Points skipped by the last mrs_plot_write(): @p nonfinite counts points with
 * NaN/Inf in x or y, @p nonpositive_log points with x ≤ 0 or y ≤ 0 on a log
 * axis. Either pointer may be NULL. Both are 0 before the first write.
 */
void mrs_plot_skipped(const mrs_plot *plot, size_t *nonfinite, size_t *nonpositive_log);

#ifdef __cplusplus
}
#endif
#endif
