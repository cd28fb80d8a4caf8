/* Allocation-failure injection through the main entry points (issue 6).
 *
 * The failing allocator of tests/fail_alloc.h fails the N-th allocation, for
 * every N until a run needs fewer than N allocations, in two modes: fail that
 * one allocation only, and fail it and every later one. Each run must return
 * (no crash), report an error with a message or succeed with a valid result,
 * and leave no allocation live after its objects are destroyed: the allocator
 * tracks live blocks itself, so a leak fails the test in every build (the
 * ASan build adds LeakSanitizer for the libraries' own allocations). */
#include <dirent.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "mrsusp/alloc.h"
#include "mrsusp/ident.h"
#include "mrsusp/fit.h"
#include "mrsusp/frf.h"
#include "mrsusp/io.h"
#include "mrsusp/load_study.h"
#include "mrsusp/params.h"
#include "mrsusp/sim.h"

#include "fail_alloc.h"

typedef struct scenario {
    const char *name;
    /* Run once; return the status; free everything it made. */
    mrs_status (*run)(void *ctx, mrs_error *err);
    void *ctx;
} scenario;

/* The failing run again without an error record: the status must not
 * depend on it (status.h, mrs_error_or) — a _create that fails reports only
 * through the record, which the caller then reads back. */
static void check_without_record(const scenario *sc, size_t n, int persist, mrs_status st)
{
    fail_alloc_begin((long)n - 1, persist ? FAIL_FROM : FAIL_ONCE);
    mrs_status st0 = sc->run(sc->ctx, NULL);
    const long leaked = fail_alloc_live();
    fail_alloc_end();
    if (leaked != 0)
        fail_msg("%s: failing allocation %zu without an error record: %ld blocks leaked",
                 sc->name, n, leaked);
    if (st0 != st)
        fail_msg("%s: failing allocation %zu (%s): status %d with an error record, %d without",
                 sc->name, n, persist ? "and all later" : "once", (int)st, (int)st0);
}

/* Every N in both modes (tests/fail_alloc.h), with and without an error
 * record. Returns the allocations of a clean run. fail_alloc_live counts the
 * blocks itself, so a leak fails the test in every build, and a free of a
 * block the window did not allocate drives the count negative. A failed
 * allocation gives MRS_ENOMEM (or nothing, where the code can do without). */
static size_t inject(const scenario *sc)
{
    fail_alloc_begin(-1, FAIL_ONCE); /* never fails: count the clean run */
    mrs_error err = {0};
    mrs_status st = sc->run(sc->ctx, &err);
    const size_t total = (size_t)fail_alloc_calls();
    const long live = fail_alloc_live();
    fail_alloc_end();
    if (st != MRS_OK)
        fail_msg("%s: the clean run failed: %s", sc->name, err.msg);
    if (live != 0)
        fail_msg("%s: clean run leaves %ld blocks", sc->name, live);
    size_t errors = 0;
    for (int persist = 0; persist <= 1; persist++) {
        for (size_t n = 1; n <= total; n++) { /* the n-th allocation fails */
            fail_alloc_begin((long)n - 1, persist ? FAIL_FROM : FAIL_ONCE);
            mrs_error e = {0};
            st = sc->run(sc->ctx, &e);
            const long leaked = fail_alloc_live();
            fail_alloc_end();
            if (leaked != 0)
                fail_msg("%s: failing allocation %zu (%s): %ld blocks leaked (status %d: %s)",
                         sc->name, n, persist ? "and all later" : "once", leaked, (int)st,
                         e.msg);
            if (st != MRS_OK && e.msg[0] == '\0')
                fail_msg("%s: failing allocation %zu: error %d without a message", sc->name, n,
                         (int)st);
            if (st != MRS_OK && st != MRS_ENOMEM)
                fail_msg("%s: failing allocation %zu (%s): status %d, not MRS_ENOMEM (%s)",
                         sc->name, n, persist ? "and all later" : "once", (int)st, e.msg);
            check_without_record(sc, n, persist, st);
            if (st != MRS_OK)
                errors++;
        }
    }
    printf("%-28s %5zu allocations, %5zu injected runs, %5zu failed cleanly\n", sc->name, total,
           2 * total, errors);
    assert_true(errors > 0); /* a scenario that never fails tests nothing */
    return total;
}

/* ---- scenarios ---------------------------------------------------------------- */

static mrs_status run_read(void *ctx, mrs_error *err)
{
    mrs_recording *rec = NULL;
    mrs_status st = mrs_recording_read(ctx, NULL, &rec, err);
    if ((st == MRS_OK) != (rec != NULL))
        fail_msg("%s: status %d with recording %p", (const char *)ctx, (int)st, (void *)rec);
    mrs_recording_destroy(rec);
    return st;
}

static mrs_status run_params(void *ctx, mrs_error *err)
{
    mrs_params p, def;
    mrs_params_default(&p);
    def = p;
    mrs_status st = mrs_params_load(&p, ctx, err);
    if (st != MRS_OK && memcmp(&p, &def, sizeof p) != 0)
        fail_msg("parameters changed on a failed load");
    return st;
}

static void tiny_config(mrs_sim_config *cfg)
{
    mrs_sim_config_default(cfg);
    cfg->protocol = MRS_PROTOCOL_HOLD;
    cfg->fs = 100;
    cfg->t_hold = 0.3;
    cfg->settle_time = 0.2;
    cfg->current_bandwidth = 20;
}

static mrs_status run_sim(void *ctx, mrs_error *err)
{
    (void)ctx;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config cfg;
    tiny_config(&cfg);
    mrs_recording *rec = NULL;
    mrs_status st = mrs_sim_run(&p, &cfg, NULL, &rec, NULL, err);
    if ((st == MRS_OK) != (rec != NULL))
        fail_msg("sim: status %d with recording %p", (int)st, (void *)rec);
    mrs_recording_destroy(rec);
    return st;
}

static void tiny_settings(mrs_ident_settings *s)
{
    mrs_ident_settings_default(s);
    s->window_length = 0.0; /* the whole (short) record */
    s->welch.nperseg = 16;
    s->welch.noverlap = 8;
    s->welch.nfft = 16;
}

static mrs_status run_identify(void *ctx, mrs_error *err)
{
    const mrs_recording *rec = ctx;
    mrs_params p;
    mrs_params_default(&p);
    mrs_ident_settings s;
    tiny_settings(&s);
    mrs_ident_result *res = NULL;
    mrs_status st = mrs_identify(rec, &p, &s, &res, err);
    if ((st == MRS_OK) != (res != NULL))
        fail_msg("identify: status %d with result %p", (int)st, (void *)res);
    mrs_ident_result_free(res);
    return st;
}

typedef struct out_ctx {
    const mrs_recording *rec;
    const mrs_ident_result *res;
    const char *dir;
} out_ctx;

static size_t count_files(const char *dir, const char *suffix)
{
    DIR *d = opendir(dir);
    size_t n = 0;
    struct dirent *e;
    while (d && (e = readdir(d)) != NULL) {
        size_t l = strlen(e->d_name), sl = strlen(suffix);
        if (e->d_name[0] != '.' && l >= sl && strcmp(e->d_name + l - sl, suffix) == 0)
            n++;
    }
    if (d)
        closedir(d);
    return n;
}

static mrs_status run_outputs(void *ctx, mrs_error *err)
{
    const out_ctx *o = ctx;
    mrs_ident_settings s;
    tiny_settings(&s);
    mrs_output_options oo;
    mrs_output_options_default(&oo);
    oo.figures = 0;
    oo.command = "mrsusp identify (allocation test)";
    mrs_status st = mrs_ident_write_outputs(o->res, &s, o->rec, o->dir, &oo, err);
    if (count_files(o->dir, ".tmp") != 0)
        fail_msg("outputs: temporary files left after status %d (%s)", (int)st, err->msg);
    return st;
}

typedef struct write_ctx {
    const mrs_recording *rec;
    const char *path;
} write_ctx;

static mrs_status run_write(void *ctx, mrs_error *err)
{
    const write_ctx *w = ctx;
    mrs_status st = mrs_recording_write(w->rec, w->path, NULL, err);
    char dir[256];
    snprintf(dir, sizeof dir, "%s", w->path);
    *strrchr(dir, '/') = '\0';
    if (count_files(dir, ".tmp") != 0)
        fail_msg("write %s: temporary files left after status %d", w->path, (int)st);
    return st;
}

static mrs_recording *tiny_recording(void);

typedef struct fit_ctx {
    const mrs_recording *rec;
} fit_ctx;

/* A fit of one parameter with two evaluations after the start point, on
 * the recording's own identification (tiny settings). */
static mrs_status run_fit(void *ctx, mrs_error *err)
{
    const fit_ctx *c = ctx;
    mrs_params p;
    mrs_params_default(&p);
    mrs_fit_settings s;
    mrs_fit_settings_default(&s);
    tiny_settings(&s.ident);
    s.sim.settle_time = 0.2;
    s.maxeval = 2;
    s.threads = 1;
    mrs_status st = mrs_fit_set_params(&s, "c_us", err);
    mrs_fit_result *r = NULL;
    if (!st)
        st = mrs_fit_run(c->rec, &p, NULL, &s, &r, err);
    if ((st == MRS_OK) != (r != NULL))
        fail_msg("fit: status %d with result %p", (int)st, (void *)r);
    mrs_fit_result_free(r);
    return st;
}

/* The load study on the linearised model, a coarse grid. */
static mrs_status run_load_study(void *ctx, mrs_error *err)
{
    (void)ctx;
    mrs_params p;
    mrs_params_default(&p);
    mrs_load_study_options o;
    mrs_load_study_options_default(&o);
    o.experiment = 0;
    o.lin_df = 0.25;
    mrs_load_study_result *r = NULL;
    mrs_status st = mrs_load_study_run(&p, &o, NULL, &r, err);
    if ((st == MRS_OK) != (r != NULL))
        fail_msg("load study: status %d with result %p", (int)st, (void *)r);
    mrs_load_study_result_free(r);
    return st;
}

static mrs_status run_frf_read(void *ctx, mrs_error *err)
{
    mrs_frf *t = NULL;
    mrs_status st = mrs_frf_read(ctx, &t, err);
    if ((st == MRS_OK) != (t != NULL))
        fail_msg("frf read: status %d with table %p", (int)st, (void *)t);
    mrs_frf_free(t);
    return st;
}

/* ---- tests ------------------------------------------------------------------------ */

static void test_recording_read(void **state)
{
    (void)state;
    const char *files[] = {"tests/fixtures/io/quirks_all.csv", "tests/fixtures/io/meta_units.csv",
                           "fuzz/corpus/csv/dyke_head.csv", "fuzz/corpus/mat/valid_v5.mat",
                           "fuzz/corpus/mat/valid_v5z.mat", "fuzz/corpus/mat/valid_v73.mat"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        scenario sc = {files[i], run_read, (void *)(uintptr_t)files[i]};
        inject(&sc);
    }
}

static void test_params_load(void **state)
{
    (void)state;
    scenario sc = {"mrs_params_load", run_params, (void *)"fuzz/corpus/params/default.cfg"};
    inject(&sc);
}

static void test_sim_run(void **state)
{
    (void)state;
    scenario sc = {"mrs_sim_run (0.5 s at 100 Hz)", run_sim, NULL};
    inject(&sc);
}

static mrs_recording *tiny_recording(void)
{
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config cfg;
    tiny_config(&cfg);
    cfg.t_hold = 2.0;
    mrs_recording *rec = NULL;
    mrs_error err = {0};
    if (mrs_sim_run(&p, &cfg, NULL, &rec, NULL, &err) != MRS_OK)
        fail_msg("tiny simulation: %s", err.msg);
    return rec;
}

static void test_identify(void **state)
{
    (void)state;
    mrs_recording *rec = tiny_recording();
    scenario sc = {"mrs_identify", run_identify, rec};
    inject(&sc);
    mrs_recording_destroy(rec);
}

static void test_write_outputs(void **state)
{
    (void)state;
    mrs_recording *rec = tiny_recording();
    mrs_params p;
    mrs_params_default(&p);
    mrs_ident_settings s;
    tiny_settings(&s);
    mrs_ident_result *res = NULL;
    mrs_error err = {0};
    assert_int_equal(mrs_identify(rec, &p, &s, &res, &err), MRS_OK);
    char dir[] = "/tmp/mrs_rel_alloc_XXXXXX";
    assert_non_null(mkdtemp(dir));
    out_ctx o = {rec, res, dir};
    scenario sc = {"mrs_ident_write_outputs", run_outputs, &o};
    inject(&sc);
    mrs_ident_result_free(res);
    mrs_recording_destroy(rec);
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

static void test_recording_write(void **state)
{
    (void)state;
    mrs_recording *rec = NULL;
    mrs_error err = {0};
    assert_int_equal(mrs_recording_read("fuzz/corpus/mat/valid_v5.mat", NULL, &rec, &err), MRS_OK);
    char dir[] = "/tmp/mrs_rel_write_XXXXXX";
    assert_non_null(mkdtemp(dir));
    const char *names[] = {"out.csv", "out.mat"};
    for (size_t i = 0; i < 2; i++) {
        char path[128];
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        write_ctx w = {rec, path};
        scenario sc = {names[i], run_write, &w};
        inject(&sc);
    }
    mrs_recording_destroy(rec);
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

static void test_fit_run(void **state)
{
    (void)state;
    mrs_recording *rec = tiny_recording();
    fit_ctx c = {rec};
    scenario sc = {"mrs_fit_run (1 parameter)", run_fit, &c};
    inject(&sc);
    mrs_recording_destroy(rec);
}

static void test_load_study_run(void **state)
{
    (void)state;
    scenario sc = {"mrs_load_study_run (linear)", run_load_study, NULL};
    inject(&sc);
}

static void test_frf_read(void **state)
{
    (void)state;
    scenario sc = {"mrs_frf_read", run_frf_read, (void *)"tests/fixtures/frf/frf_v0.1.0.csv"};
    inject(&sc);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recording_read), cmocka_unit_test(test_params_load),
        cmocka_unit_test(test_sim_run),        cmocka_unit_test(test_identify),
        cmocka_unit_test(test_write_outputs),  cmocka_unit_test(test_recording_write),
        cmocka_unit_test(test_fit_run),        cmocka_unit_test(test_load_study_run),
        cmocka_unit_test(test_frf_read),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
