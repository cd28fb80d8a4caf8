/* Private helpers of the plot module: running gnuplot (files go through io.h). */
#ifndef MRS_PLOT_INTERNAL_H
#define MRS_PLOT_INTERNAL_H

#include <stddef.h>
#include <sys/types.h>

#include "mrsusp/io.h"
#include "mrsusp/status.h"

/* First bytes of every script mrs_plot_write() makes: mrs_plot_render_dir()
 * draws only the scripts that start with it. */
#define MRS_PLOTP_SCRIPT_MARK "# Figure written by mrsusp "

/* Bytes of a program's output kept for the error message; the rest is
 * drained and dropped. */
#define MRS_PLOTP_OUTPUT_KEEP 8192

/* A program running with stdin from /dev/null and stdout+stderr into a pipe
 * that we drain, so nothing reaches the caller's terminal; it leads its own
 * process group (the terminal's Ctrl-C reaches only the caller, whose cancel
 * callback kills it). */
typedef struct plotp_proc {
    pid_t pid;                       /* -1 once reaped (or never started) */
    int fd;                          /* read end of its output; -1 after EOF */
    int status;                      /* waitpid status, once reaped */
    size_t len;                      /* bytes kept in out */
    char out[MRS_PLOTP_OUTPUT_KEEP]; /* the first bytes of its output */
} plotp_proc;

/* Start @p argv (argv[0] looked up in PATH unless it contains '/') with
 * working directory @p dir. MRS_EIO naming argv[0] when it cannot start. */
mrs_status mrs_plotp_spawn(plotp_proc *pr, char *const argv[], const char *dir, mrs_error *err);
/* One read of the output pipe (call when poll() says it is readable); closes
 * it at end of file. */
void mrs_plotp_read(plotp_proc *pr);
/* Collect the exit status: 1 when reaped (waiting for it when @p block). */
int mrs_plotp_reap(plotp_proc *pr, int block);
/* SIGKILL to its process group, then reap; the pipe is closed. */
void mrs_plotp_kill(plotp_proc *pr);
/* The reaped status: MRS_OK for exit 0, else MRS_EIO naming @p prog and
 * quoting the most telling line of its output. */
mrs_status mrs_plotp_result(const plotp_proc *pr, const char *prog, mrs_error *err);

/* Run @p argv to completion (mrs_plotp_spawn, drain, reap, result). */
mrs_status mrs_plotp_run_program(char *const argv[], const char *dir, mrs_error *err);

/* How often a wait checks the time limit and the cancel callback [ms]. */
#define MRS_PLOTP_POLL_MS 20

/* One figure being drawn: gnuplot runs DIR/NAME.gp with out_png and out_svg
 * preset to temporary files beside NAME.png and NAME.svg, which are renamed
 * onto them only when gnuplot succeeded in time and both are complete
 * images. */
typedef struct plotp_render {
    mrs_atomic_file *png, *svg;
    char *assign; /* "out_png='...'; out_svg='...'" for gnuplot -e */
    char *label;  /* how messages name the script */
    char prog[4096];
    unsigned timeout_s; /* time limit [s], 0 = none */
    int drop_old;       /* on failure also remove NAME.png and NAME.svg */
    int timed_out;      /* killed at the time limit */
    double t_start;     /* monotonic clock at the start [s] */
    plotp_proc proc;
} plotp_render;

/* Start gnuplot (@p prog, NULL: "gnuplot") on @p dir/@p gp_name (a name
 * ending in ".gp"); @p label names the script in messages. @p timeout_s: time
 * limit in seconds (0 = none). @p drop_old: a figure that gnuplot fails to
 * draw loses its NAME.png and NAME.svg too (mrs_plot_render_dir), else they
 * are left as they were (mrs_plot_write). On failure nothing is left (no
 * temporary file) and @p r needs no finish. */
mrs_status mrs_plotp_render_start(plotp_render *r, const char *dir, const char *gp_name,
                                  const char *label, const char *prog, unsigned timeout_s,
                                  int drop_old, mrs_error *err);
/* 1 when gnuplot is finished: exited and reaped, or past the time limit and
 * then killed (with its process group) and reaped. Never blocks; call after
 * draining the output that poll() reported. */
int mrs_plotp_render_done(plotp_render *r);
/* Drain the output and wait until mrs_plotp_render_done(). */
void mrs_plotp_render_wait(plotp_render *r);
/* After mrs_plotp_render_done(): move the images into place, or remove them
 * and report "<label>: <reason>". Frees what start allocated. */
mrs_status mrs_plotp_render_finish(plotp_render *r, mrs_error *err);
/* Kill gnuplot, remove the temporary images, free. */
void mrs_plotp_render_cancel(plotp_render *r);

#endif
