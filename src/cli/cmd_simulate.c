/* mrsusp simulate: the identification experiment on the simulator (SPEC §4). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/io.h"
#include "mrsusp/replay.h"
#include "mrsusp/sim.h"
#include "options.h"
#include "simulate_options.h"

static mrs_status check(void *ctx, void *user, mrs_error *err)
{
    return mrs_sim_config_validate(&((simulate_ctx *)ctx)->cfg, user, err);
}

static void warn_report(const mrs_sim_report *rep, const mrs_params *p)
{
    for (int k = 0; k < 4; k++)
        if (rep->current_clamped[k])
            cli_warn("simulate",
                     "%zu samples of the %s current were clamped to [0, %g A] (the model's "
                     "range)",
                     rep->current_clamped[k], mrs_corner_name((size_t)k), p->i_max);
    for (size_t k = 0; k < MRS_SENS_COUNT; k++)
        if (rep->clipped[k])
            cli_warn("simulate", "%zu samples of sensor channel %s clipped at its range",
                     rep->clipped[k], mrs_sim_sensor_name(k));
}

/* --replay REC -o DIR */
static int run_replay(simulate_ctx *x, const cli_parsed *P, int argc, char **argv)
{
    const char *cmd = "simulate";
    int rc = cli_simulate_replay_options(P);
    if (rc)
        return rc;
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&x->mo, &p, &err))
        return cli_fail(cmd, &err);
    mrs_recording *rec = NULL;
    x->rec.strict_map = 1;
    if (cli_recording_read(&x->rec, x->replay, &rec, &err))
        return cli_fail(cmd, &err);
    x->ro.sim = x->cfg; /* the integration options (the sensors are the model's own) */
    x->ro.zoom_start = x->zoom[0];
    x->ro.zoom_length = x->zoom[1];
    x->ro.progress = (mrs_progress){cli_progress, (void *)"replay"};
    cli_output out = x->of;
    out.dir = x->out;
    mrs_output_dir *od = NULL;
    rc = cli_output_open(cmd, &out, &od, argc, argv);
    if (rc) {
        mrs_recording_destroy(rec);
        return rc;
    }
    char *cl = cli_command_line(argc, argv);
    mrs_output_options oo = cli_output_writer_options(&out, cl);
    mrs_recording *sim = NULL;
    mrs_replay_result res;
    mrs_status st = mrs_replay_run(rec, &p, &x->ro, &sim, &res, &err);
    cli_progress_done();
    char path[4096];
    if (!st)
        st = mrs_path_join(path, sizeof path, mrs_output_dir_path(od), "recording.mat", &err);
    if (!st)
        st = mrs_recording_set_meta(sim, "command", cl ? cl : "?", &err);
    x->io.progress = (mrs_progress){cli_progress, (void *)"write"};
    if (!st)
        st = mrs_recording_write(sim, path, &x->io, &err);
    cli_progress_done();
    if (!st)
        st = mrs_replay_write(rec, sim, &res, mrs_output_dir_path(od), &oo, &err);
    rc = st ? cli_output_fail(cmd, od, &err) : cli_output_close(cmd, &out, od, argc, argv, &p, 0);
    if (!rc)
        cli_recording_notes(cmd, rec);
    if (!rc && res.drive.source == MRS_DRIVE_ESTIMATE)
        cli_warn(cmd, "%s", res.drive.note);
    /* a zoom the record cannot hold was moved: say where to */
    if (!rc && x->zoom[0] >= 0.0 &&
        (fabs(res.zoom_from - (mrs_recording_t0(rec) + x->zoom[0])) > 1e-9 ||
         res.zoom_to - res.zoom_from < x->zoom[1] - 1e-9))
        cli_warn(cmd, "--zoom %g,%g lies beyond the compared record (%g to %g s): the zoomed "
                 "overlay shows %g to %g s",
                 x->zoom[0], x->zoom[1], res.t_from, res.t_to, res.zoom_from, res.zoom_to);
    mrs_free(cl);
    mrs_replay_result_free(&res);
    mrs_recording_destroy(sim);
    mrs_recording_destroy(rec);
    return rc;
}

static int run(simulate_ctx *x, const cli_parsed *P, int argc, char **argv)
{
    const char *cmd = "simulate";
    if (x->replay)
        return run_replay(x, P, argc, argv);
    const char *ext = strrchr(x->out, '.');
    if (!ext || (strcasecmp(ext, ".csv") != 0 && strcasecmp(ext, ".mat") != 0))
        return cli_usage_error(cmd, "-o %s: the output must end in .csv or .mat", x->out);
    int rc = cli_simulate_format_options(x, ext);
    if (rc)
        return rc;
    if (x->compress)
        x->io.mat_version = MRS_MAT_V5;
    mrs_error err = {0};
    mrs_params p;
    if (cli_model_params(&x->mo, &p, &err))
        return cli_fail(cmd, &err);
    if (check(x, &p, &err))
        return cli_settings_error(P, NULL, check, &p, &err);
    /* Fail on an unwritable destination before a long simulation. */
    mrs_atomic_file *probe = mrs_atomic_file_create(x->out, &err);
    if (!probe)
        return cli_fail(cmd, &err);
    mrs_atomic_file_destroy(probe);

    mrs_progress cb = {cli_progress, (void *)"simulate"};
    mrs_recording *rec = NULL;
    mrs_sim_report rep;
    mrs_status st = mrs_sim_run(&p, &x->cfg, &cb, &rec, &rep, &err);
    cli_progress_done();
    char *cl = NULL;
    if (!st)
        st = mrs_params_to_meta(&p, rec, &err);
    if (!st) {
        cl = cli_command_line(argc, argv);
        st = mrs_recording_set_meta(rec, "command", cl ? cl : "?", &err);
    }
    /* The write stops on Ctrl-C too (exit 130, no file). */
    x->io.progress = (mrs_progress){cli_progress, (void *)"write"};
    if (!st)
        st = mrs_recording_write(rec, x->out, &x->io, &err);
    cli_progress_done();
    mrs_free(cl);
    mrs_recording_destroy(rec);
    if (st)
        return cli_fail(cmd, &err);
    warn_report(&rep, &p);
    return CLI_EXIT_OK;
}

int mrs_cmd_simulate(int argc, char **argv)
{
    simulate_ctx *x = mrs_calloc(1, sizeof *x);
    if (!x) {
        fprintf(stderr, "mrsusp simulate: out of memory\n");
        return CLI_EXIT_FAIL;
    }
    cli_parsed P;
    int rc = cli_parse(&CLI_SIMULATE, argc, argv, x, &P);
    if (!rc)
        rc = run(x, &P, argc, argv);
    cli_parsed_free(&P);
    mrs_free(x);
    return rc == CLI_SHOWN_HELP ? CLI_EXIT_OK : rc;
}
