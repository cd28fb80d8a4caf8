/* Cost of one controller step (issue 10: "measure and report ns per step"):
 * every control law of control.h at the controller rate of 500 Hz, with the
 * path models a real run uses (IIR models fitted by mrs_spath_fit to the
 * linearised car's paths, automatic order), against a baseline measured in
 * the same run: one step of a 2nd-order IIR section (the cheapest filter a
 * controller has). Reports ns per step (CPU time, best of the repeats), the
 * ratio to the baseline, and the share of the 2 ms real-time budget.
 *     ./bench_control [steps [repeats]]      (default 200000, 5)
 * Not a ctest test. */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "mrsusp/control.h"
#include "mrsusp/linearize.h"
#include "mrsusp/spath.h"

static double cpu_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The inputs a station-hold run gives: 12 Hz motion with a little noise. */
static void input_at(size_t i, mrs_control_input *in)
{
    const double t = (double)i / 500.0, w = 2.0 * MRS_PI * 12.0;
    memset(in, 0, sizeof *in);
    in->t = t;
    in->a_sf = 2.0 * sin(w * t) + 0.1 * sin(7.3 * w * t);
    in->z_sa[0] = 0.01 * sin(w * t + 0.4);
    in->z_sa[1] = 0.01 * sin(w * t + 0.5);
    in->z_r[0] = in->z_r[1] = 0.003 * sin(w * t);
    in->f_exc[0] = in->f_exc[1] = 12.0;
}

/* The fitted path models of the default car at 500 Hz. */
static int fit_models(mrs_controller_config *cc)
{
    mrs_params p;
    mrs_params_default(&p);
    mrs_linear_model lm;
    mrs_error e;
    enum { NF = 481 };
    static double f[NF], hr[2 * NF], hi[2 * NF];
    static double complex H[NF];
    for (size_t k = 0; k < NF; k++)
        f[k] = 1.0 + 0.05 * (double)k;
    if (mrs_linearize_force_paths(&p, NULL, &lm, &e) ||
        mrs_linear_model_frf(&lm, f, NF, hr, hi, &e)) {
        fprintf(stderr, "bench_control: %s\n", e.msg);
        return 1;
    }
    for (int b = 0; b < 2; b++) {
        for (size_t k = 0; k < NF; k++)
            H[k] = hr[2 * k + (size_t)b] + I * hi[2 * k + (size_t)b];
        mrs_spath_fit_report rep;
        if (mrs_spath_fit(f, H, NULL, NULL, NF, NULL, &cc->path[b], &rep, &e)) {
            fprintf(stderr, "bench_control: %s\n", e.msg);
            return 1;
        }
        mrs_spath_fit_report_free(&rep);
    }
    return 0;
}

int main(int argc, char **argv)
{
    const size_t steps = argc > 1 ? (size_t)strtoul(argv[1], NULL, 10) : 200000;
    const int reps = argc > 2 ? atoi(argv[2]) : 5;
    if (steps < 1000 || reps < 1) {
        fprintf(stderr, "usage: bench_control [steps >= 1000 [repeats >= 1]]\n");
        return 2;
    }
    mrs_controller_config cc;
    mrs_controller_config_default(&cc);
    if (fit_models(&cc))
        return 1;
    mrs_control_input *in = malloc(steps * sizeof *in);
    if (!in)
        return 1;
    for (size_t i = 0; i < steps; i++)
        input_at(i, &in[i]);

    /* baseline: one biquad (direct form II transposed) over the same a_sf */
    double best_base = INFINITY, sink = 0.0;
    const double b0 = 0.02, b1 = 0.04, b2 = 0.02, a1 = -1.56, a2 = 0.64;
    for (int r = 0; r < reps; r++) {
        double s1 = 0.0, s2 = 0.0;
        const double t0 = cpu_now();
        for (size_t i = 0; i < steps; i++) {
            const double x = in[i].a_sf, y = b0 * x + s1;
            s1 = b1 * x - a1 * y + s2;
            s2 = b2 * x - a2 * y;
            sink += y;
        }
        best_base = fmin(best_base, (cpu_now() - t0) / (double)steps);
    }
    printf("controller steps at 500 Hz, path models IIR order %zu (r) / %zu (l); %zu steps, "
           "best of %d\n", cc.path[0].na, cc.path[1].na, steps, reps);
    printf("%-18s %12s %14s %14s\n", "law", "ns/step", "x biquad", "of 2 ms budget");
    printf("%-18s %12.1f %14.1f %13.5f%%\n", "biquad (baseline)", 1e9 * best_base, 1.0,
           100.0 * best_base / 2e-3);
    for (size_t t = 0; t < mrs_controller_type_count(); t++) {
        const mrs_controller_type *type = mrs_controller_type_at(t);
        mrs_error e;
        mrs_controller *c = mrs_controller_create(type, &cc, &e);
        if (!c) {
            fprintf(stderr, "bench_control: %s: %s\n", mrs_controller_type_name(type), e.msg);
            return 1;
        }
        double best = INFINITY;
        for (int r = 0; r < reps; r++) {
            mrs_controller_reset(c);
            mrs_control_output out;
            const double t0 = cpu_now();
            for (size_t i = 0; i < steps; i++) {
                mrs_controller_step(c, &in[i], &out);
                sink += out.i_cmd[0];
            }
            best = fmin(best, (cpu_now() - t0) / (double)steps);
        }
        printf("%-18s %12.1f %14.1f %13.5f%%\n", mrs_controller_type_name(type), 1e9 * best,
               best / best_base, 100.0 * best / 2e-3);
        mrs_controller_destroy(c);
    }
    free(in);
    return sink == 12345.678 ? 3 : 0; /* keeps the loops from being optimised away */
}
