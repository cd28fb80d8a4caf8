/* The one table between the simulator configuration and a recording's
 * metadata: mrs_sim_run writes every key through it, and whoever repeats a
 * simulation (the fit, a replay) reads the keys back through it, so nothing
 * written is lost on the way back. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrsusp/core.h"
#include "mrsusp/sim.h"

typedef enum { K_DOUBLE, K_ULONG, K_UNSIGNED, K_BOOL, K_INTEGRATOR, K_PROTOCOL } key_type;

typedef struct meta_key {
    const char *name;
    key_type type;
    size_t offset;
    unsigned group;
} meta_key;

#define F(field) offsetof(mrs_sim_config, field)
static const meta_key KEYS[] = {
    {"seed", K_ULONG, F(seed), MRS_SIM_META_CURRENTS},
    {"protocol", K_PROTOCOL, F(protocol), MRS_SIM_META_PROTOCOL},
    {"integrator", K_INTEGRATOR, F(integrator), MRS_SIM_META_NUMERICS},
    {"rtol", K_DOUBLE, F(rtol), MRS_SIM_META_NUMERICS},
    {"atol", K_DOUBLE, F(atol), MRS_SIM_META_NUMERICS},
    {"h_min", K_DOUBLE, F(h_min), MRS_SIM_META_NUMERICS},
    {"max_steps", K_ULONG, F(max_steps), MRS_SIM_META_NUMERICS},
    {"substeps", K_UNSIGNED, F(substeps), MRS_SIM_META_NUMERICS},
    {"fast_max_step", K_DOUBLE, F(fast_max_step), MRS_SIM_META_NUMERICS},
    {"f_high", K_DOUBLE, F(f_high), MRS_SIM_META_PROTOCOL},
    {"t_ramp_up", K_DOUBLE, F(t_ramp_up), MRS_SIM_META_PROTOCOL},
    {"t_high", K_DOUBLE, F(t_high), MRS_SIM_META_PROTOCOL},
    {"t_ramp_down", K_DOUBLE, F(t_ramp_down), MRS_SIM_META_PROTOCOL},
    {"f_hold", K_DOUBLE, F(f_hold), MRS_SIM_META_PROTOCOL},
    {"t_hold", K_DOUBLE, F(t_hold), MRS_SIM_META_PROTOCOL},
    {"t_stop", K_DOUBLE, F(t_stop), MRS_SIM_META_PROTOCOL},
    {"t_idle", K_DOUBLE, F(t_idle), MRS_SIM_META_PROTOCOL},
    {"t_hold_ramp", K_DOUBLE, F(t_hold_ramp), MRS_SIM_META_PROTOCOL},
    {"phase_offset", K_DOUBLE, F(phase_offset), MRS_SIM_META_PROTOCOL},
    {"sync_dip", K_DOUBLE, F(sync_dip), MRS_SIM_META_PROTOCOL},
    {"sync_duration", K_DOUBLE, F(sync_duration), MRS_SIM_META_PROTOCOL},
    {"sync_period", K_DOUBLE, F(sync_period), MRS_SIM_META_PROTOCOL},
    {"current_mean", K_DOUBLE, F(current_mean), MRS_SIM_META_CURRENTS},
    {"current_std", K_DOUBLE, F(current_std), MRS_SIM_META_CURRENTS},
    {"current_bandwidth", K_DOUBLE, F(current_bandwidth), MRS_SIM_META_CURRENTS},
    {"i_rear_rr", K_DOUBLE, F(i_rear[0]), MRS_SIM_META_CURRENTS},
    {"i_rear_rl", K_DOUBLE, F(i_rear[1]), MRS_SIM_META_CURRENTS},
    {"settle_time", K_DOUBLE, F(settle_time), MRS_SIM_META_NUMERICS},
    {"sensor_clip", K_BOOL, F(sensor_clip), MRS_SIM_META_NUMERICS},
    {"noise_current", K_DOUBLE, F(noise_current), MRS_SIM_META_SENSORS},
    {"noise_force", K_DOUBLE, F(noise_force), MRS_SIM_META_SENSORS},
    {"noise_lvdt", K_DOUBLE, F(noise_lvdt), MRS_SIM_META_SENSORS},
    {"noise_accel", K_DOUBLE, F(noise_accel), MRS_SIM_META_SENSORS},
    {"quant_bits", K_UNSIGNED, F(quant_bits), MRS_SIM_META_SENSORS},
    {"record_truth", K_BOOL, F(record_truth), MRS_SIM_META_SENSORS},
    {"record_tires", K_BOOL, F(record_tires), MRS_SIM_META_SENSORS},
};
#undef F
#define NKEYS (sizeof KEYS / sizeof KEYS[0])

static void *field(mrs_sim_config *c, const meta_key *k) { return (char *)c + k->offset; }
static const void *cfield(const mrs_sim_config *c, const meta_key *k)
{
    return (const char *)c + k->offset;
}

static void format_value(const mrs_sim_config *c, const meta_key *k, char *buf, size_t cap)
{
    const void *f = cfield(c, k);
    switch (k->type) {
    case K_DOUBLE: snprintf(buf, cap, "%.17g", *(const double *)f); break;
    case K_ULONG: snprintf(buf, cap, "%lu", *(const unsigned long *)f); break;
    case K_UNSIGNED: snprintf(buf, cap, "%u", *(const unsigned *)f); break;
    case K_BOOL: snprintf(buf, cap, "%d", *(const int *)f != 0); break;
    case K_INTEGRATOR: {
        const mrs_integrator_type *t = *(const mrs_integrator_type *const *)f;
        snprintf(buf, cap, "%s", mrs_integrator_name(t ? t : mrs_integrator_fast));
        break;
    }
    case K_PROTOCOL: snprintf(buf, cap, "%s", mrs_protocol_name(*(const mrs_protocol *)f)); break;
    }
}

mrs_status mrs_sim_config_to_meta(const mrs_sim_config *cfg, mrs_recording *rec, mrs_error *err)
{
    if (!cfg || !rec)
        return mrs_error_set(err, MRS_EINVAL, "simulator metadata: NULL argument");
    char buf[64];
    for (size_t i = 0; i < NKEYS; i++) {
        format_value(cfg, &KEYS[i], buf, sizeof buf);
        mrs_status st = mrs_recording_set_meta(rec, KEYS[i].name, buf, err);
        if (st)
            return st;
    }
    return MRS_OK;
}

/* A whole-string number (strtod; metadata is written with %.17g). */
static int parse_double(const char *s, double *out)
{
    char *end;
    double x = strtod(s, &end);
    while (*end == ' ' || *end == '\t')
        end++;
    if (end == s || *end != '\0' || !isfinite(x))
        return -1;
    *out = x;
    return 0;
}

static mrs_status bad_value(const mrs_recording *rec, const char *key, const char *v,
                            const char *why, mrs_error *err)
{
    const char *src = mrs_recording_source(rec);
    return mrs_error_set(err, MRS_EFORMAT, "%s: metadata '%s' = '%s' %s", src ? src : "recording",
                         key, v, why);
}

static mrs_status read_value(const mrs_recording *rec, const meta_key *k, const char *v,
                             mrs_sim_config *c, mrs_error *err)
{
    void *f = field(c, k);
    double x = 0.0;
    switch (k->type) {
    case K_DOUBLE:
        if (parse_double(v, &x))
            return bad_value(rec, k->name, v, "is not a number", err);
        *(double *)f = x;
        return MRS_OK;
    case K_ULONG:
    case K_UNSIGNED:
    case K_BOOL: {
        double hi = k->type == K_ULONG ? 1.8e19 : k->type == K_UNSIGNED ? 4294967295.0 : 1.0;
        if (parse_double(v, &x) || x < 0 || x > hi || x != floor(x))
            return bad_value(rec, k->name, v,
                             k->type == K_BOOL ? "is not 0 or 1" : "is not a whole number >= 0",
                             err);
        if (k->type == K_ULONG)
            *(unsigned long *)f = (unsigned long)x;
        else if (k->type == K_UNSIGNED)
            *(unsigned *)f = (unsigned)x;
        else
            *(int *)f = x != 0.0;
        return MRS_OK;
    }
    case K_INTEGRATOR: {
        const mrs_integrator_type *t = mrs_integrator_lookup(v);
        if (!t)
            return bad_value(rec, k->name, v, "is not an integrator (rkf45, fast)", err);
        *(const mrs_integrator_type **)f = t;
        return MRS_OK;
    }
    case K_PROTOCOL: {
        mrs_protocol p;
        if (mrs_protocol_parse(v, &p, NULL))
            return bad_value(rec, k->name, v, "is not a protocol (paper, hold)", err);
        *(mrs_protocol *)f = p;
        return MRS_OK;
    }
    }
    return MRS_OK;
}

mrs_status mrs_sim_config_from_meta(mrs_sim_config *cfg, const mrs_recording *rec,
                                    unsigned groups, mrs_error *err)
{
    if (!cfg || !rec)
        return mrs_error_set(err, MRS_EINVAL, "simulator metadata: NULL argument");
    mrs_sim_config c = *cfg;
    for (size_t i = 0; i < NKEYS; i++) {
        if (!(KEYS[i].group & groups))
            continue;
        const char *v = mrs_recording_meta(rec, KEYS[i].name);
        if (!v)
            continue;
        mrs_status st = read_value(rec, &KEYS[i], v, &c, err);
        if (st)
            return st;
    }
    *cfg = c;
    return MRS_OK;
}

size_t mrs_sim_meta_key_count(void) { return NKEYS; }

const char *mrs_sim_meta_key_name(size_t i) { return i < NKEYS ? KEYS[i].name : NULL; }

mrs_status mrs_params_to_meta(const mrs_params *p, mrs_recording *rec, mrs_error *err)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (!f)
        return mrs_error_set(err, MRS_ENOMEM, "parameters into metadata: out of memory");
    mrs_status st = mrs_params_write(p, f, NULL, err);
    if (fclose(f) != 0 && !st)
        st = mrs_error_set(err, MRS_ENOMEM, "parameters into metadata: out of memory");
    char *save = NULL;
    for (char *line = st ? NULL : strtok_r(buf, "\n", &save); line && !st;
         line = strtok_r(NULL, "\n", &save)) {
        char *eq = strstr(line, " = ");
        if (line[0] == '#' || !eq)
            continue;
        *eq = '\0';
        char *val = eq + 3;
        size_t vl = strlen(val);
        if (vl && val[vl - 1] == ';')
            val[vl - 1] = '\0';
        char key[128];
        snprintf(key, sizeof key, "param.%s", line);
        st = mrs_recording_set_meta(rec, key, val, err);
    }
    free(buf);
    return st;
}
