/* A program of a user of the installed library (tests/test_install.sh):
 * simulate a few seconds of the identification experiment, identify the
 * paths, and print the largest |H| of the first path over the band with its
 * frequency — the numbers `mrsusp identify` writes as max_abs_h in
 * summary.json for the same run, which the test compares to the bit. Also
 * checks that the headers' version is the library's. Exit status 0 when all
 * is well. */
#include <math.h>
#include <stdio.h>

#include <mrsusp.h>

int main(void)
{
    if (mrs_version_number() != MRS_VERSION_NUMBER) {
        fprintf(stderr, "headers %s, library %s\n", MRS_VERSION_STRING, mrs_version());
        return 1;
    }
    mrs_error e;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    mrs_sim_config_default(&c);
    c.protocol = MRS_PROTOCOL_HOLD;
    c.t_hold = 12.0;
    c.settle_time = 2.0;
    c.fs = 2000.0;
    c.seed = 3;
    mrs_recording *rec = NULL;
    if (mrs_sim_run(&p, &c, NULL, &rec, NULL, &e)) {
        fprintf(stderr, "simulate: %s\n", e.msg);
        return 1;
    }
    mrs_ident_settings s;
    mrs_ident_settings_default(&s);
    s.window_length = 10.0;
    mrs_ident_result *r = NULL;
    if (mrs_identify(rec, &p, &s, &r, &e)) {
        fprintf(stderr, "identify: %s\n", e.msg);
        mrs_recording_destroy(rec);
        return 1;
    }
    /* max_abs_h of summary.json: valid bins of the band off the removed ones. */
    const mrs_h1_result *h = r->h1;
    double best = NAN, f_best = NAN;
    for (size_t k = 0; k < h->nf; k++) {
        if (!(h->f[k] >= s.band_lo && h->f[k] <= s.band_hi) || !h->valid[k] ||
            mrs_ident_bin_removed(r, k))
            continue;
        double a = cabs(h->H[k]);
        if (isnan(best) || a > best) {
            best = a;
            f_best = h->f[k];
        }
    }
    int ok = isfinite(best) && best > 0 && r->m == 2 && r->p == 1;
    printf("%s %.17g %.17g\n", r->input_names[0], best, f_best);
    mrs_ident_result_free(r);
    mrs_recording_destroy(rec);
    return ok ? 0 : 1;
}
