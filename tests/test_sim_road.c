/* The simulator driven by a given road (SPEC §10: a measured or generated
 * exciter displacement in place of eq. 1): the same motion given as samples
 * reproduces the harmonic road's run; the Hermite interpolation is exact at
 * the samples; misuse is refused. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "mrsusp/core.h"
#include "mrsusp/sim.h"

/* Run @p n samples at a constant 12 Hz: harmonic (eq. 1) when @p given is 0,
 * else the same road handed over sample by sample; a_sf into @p a. */
static void run(const mrs_integrator_type *integ, int given, size_t n, double *a, double *zr)
{
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    mrs_sim_config_default(&c);
    c.integrator = integ;
    c.rtol = 1e-10;
    c.atol = 1e-12;
    mrs_error e;
    mrs_sim *s = mrs_sim_create(&p, &c, &e);
    assert_non_null(s);
    const double f = 12.0, w = 2.0 * MRS_PI * f, A = p.A_rf, fs = c.fs;
    const double i[4] = {0.36, 0.36, 0.0, 0.0};
    const double f0[2] = {f, f};
    /* the harmonic road of the simulator: Θ(t) = −π/2 + ω t on both sides */
    double road[4];
    for (size_t k = 0; k < n; k++) {
        const double t = (double)k / fs, th = -0.5 * MRS_PI + w * t;
        road[0] = road[1] = A * cos(th);
        road[2] = road[3] = -A * w * sin(th);
        if (k == 0) {
            if (given)
                assert_int_equal(mrs_sim_reset_road(s, NULL, i, road, &e), MRS_OK);
            else
                assert_int_equal(mrs_sim_reset(s, NULL, i, f0, &e), MRS_OK);
            assert_int_equal(mrs_sim_settle(s, 2.0, &e), MRS_OK);
            continue;
        }
        mrs_vehicle_outputs o;
        mrs_sim_outputs(s, &o);
        double U[MRS_NU];
        mrs_sim_input(s, U);
        a[k - 1] = o.a_sf_hat;
        zr[k - 1] = U[MRS_U_ZR_R];
        mrs_status st = given ? mrs_sim_step_road(s, i, road, &e) : mrs_sim_step(s, i, f0, &e);
        if (st)
            fail_msg("step %zu: %s", k, e.msg);
    }
    mrs_sim_destroy(s);
}

static double rel_rms(const double *a, const double *b, size_t n)
{
    double e = 0, r = 0;
    for (size_t i = 0; i < n; i++) {
        e += (a[i] - b[i]) * (a[i] - b[i]);
        r += b[i] * b[i];
    }
    return sqrt(e / r);
}

static void test_given_road_equals_harmonic(void **state)
{
    (void)state;
    enum { N = 8001 }; /* 0.8 s at 10 kHz */
    static double a1[N], a2[N], z1[N], z2[N];
    const mrs_integrator_type *types[2] = {mrs_integrator_fast, mrs_integrator_rkf45};
    for (int t = 0; t < 2; t++) {
        run(types[t], 0, N, a1, z1);
        run(types[t], 1, N, a2, z2);
        /* the inputs at the samples agree to rounding, the responses to the
         * Hermite interpolation error (h⁴ω⁴A/384 ≈ 2e-17 m: far below the
         * integrator's own error) */
        assert_true(rel_rms(z2, z1, N - 1) < 1e-12);
        double r = rel_rms(a2, a1, N - 1);
        print_message("%s: relative RMS %.3g (a_sf), %.3g (z_r)\n", mrs_integrator_name(types[t]), r, rel_rms(z2, z1, N - 1));
        if (!(r < 1e-8))
            fail_msg("%s: given road vs harmonic: relative RMS of a_sf %.3g",
                     mrs_integrator_name(types[t]), r);
    }
}

static void test_misuse_refused(void **state)
{
    (void)state;
    mrs_params p;
    mrs_params_default(&p);
    mrs_sim_config c;
    mrs_sim_config_default(&c);
    mrs_error e;
    mrs_sim *s = mrs_sim_create(&p, &c, &e);
    assert_non_null(s);
    const double i[4] = {0};
    const double road[4] = {0.001, 0, 0, 0};
    /* a given road needs mrs_sim_reset_road first */
    assert_int_equal(mrs_sim_step_road(s, i, road, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "mrs_sim_reset_road"));
    const double bad[4] = {0, NAN, 0, 0};
    assert_int_equal(mrs_sim_reset_road(s, NULL, i, bad, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "z_r_fl"));
    assert_int_equal(mrs_sim_reset_road(s, NULL, i, road, &e), MRS_OK);
    /* the harmonic step is refused in road mode; a non-finite road too */
    assert_int_equal(mrs_sim_step(s, i, NULL, &e), MRS_EINVAL);
    const double inf[4] = {0, 0, INFINITY, 0};
    assert_int_equal(mrs_sim_step_road(s, i, inf, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "dz_r_fr"));
    /* the present road is what the model sees */
    double U[MRS_NU];
    mrs_sim_input(s, U);
    assert_true(U[MRS_U_ZR_R] == 0.001 && U[MRS_U_VR_R] == 0.0);
    assert_int_equal(mrs_sim_step_road(s, i, road, &e), MRS_OK);
    /* settling holds the road: a held 1 mm displacement lifts the right wheel's
     * equilibrium, velocities stay at rest */
    assert_int_equal(mrs_sim_settle(s, 3.0, &e), MRS_OK);
    mrs_sim_input(s, U);
    assert_true(U[MRS_U_ZR_R] == 0.001);
    /* back to the harmonic road with a reset */
    assert_int_equal(mrs_sim_reset(s, NULL, i, NULL, &e), MRS_OK);
    assert_int_equal(mrs_sim_step(s, i, NULL, &e), MRS_OK);
    assert_int_equal(mrs_sim_step_road(s, i, road, &e), MRS_EINVAL);
    assert_int_equal(mrs_sim_step_road(NULL, i, road, &e), MRS_EINVAL);
    mrs_sim_destroy(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_given_road_equals_harmonic),
        cmocka_unit_test(test_misuse_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
