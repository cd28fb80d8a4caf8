/* Units at the file edge (SPEC §2, §11): lab files give forces in kN,
 * deflections in mm, accelerations in g. The library computes in SI; a
 * recording's channels are converted on reading, each conversion recorded in
 * the metadata, and a channel that a step uses in a unit mrsusp cannot convert
 * is refused by name instead of giving numbers off by 1000. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/recording.h"

/* Standard gravity (ISO 80000-3): what accelerometer data sheets mean by g. */
#define G_STANDARD 9.80665

typedef struct unit_def {
    const char *spelling;
    const char *si;
    double scale; /* value_SI = scale · value */
} unit_def;

/* Spellings are compared case-sensitively except where both cases are listed
 * (mm ≠ Mm; "g" is gravity, never gram: mrsusp records no masses). */
static const unit_def UNITS[] = {
    {"N", "N", 1.0},          {"kN", "N", 1e3},        {"daN", "N", 10.0},
    {"m", "m", 1.0},          {"cm", "m", 1e-2},       {"mm", "m", 1e-3},
    {"um", "m", 1e-6},        {"\xc2\xb5m", "m", 1e-6}, {"\xce\xbcm", "m", 1e-6},
    {"m/s^2", "m/s^2", 1.0},  {"m/s2", "m/s^2", 1.0},  {"m/s\xc2\xb2", "m/s^2", 1.0},
    {"m s^-2", "m/s^2", 1.0}, {"m*s^-2", "m/s^2", 1.0}, {"ms^-2", "m/s^2", 1.0},
    {"g", "m/s^2", G_STANDARD}, {"G", "m/s^2", G_STANDARD},
    {"mg", "m/s^2", 1e-3 * G_STANDARD},
    {"A", "A", 1.0},          {"mA", "A", 1e-3},
    {"s", "s", 1.0},          {"ms", "s", 1e-3},
    {"Hz", "Hz", 1.0},        {"kHz", "Hz", 1e3},
    {"m/s", "m/s", 1.0},      {"mm/s", "m/s", 1e-3},   {"m/s/s", "m/s^2", 1.0},
};
#define NUNITS (sizeof UNITS / sizeof UNITS[0])

/* Latin-1 exports (Windows DAQ software) write µ and ² as single bytes; in
 * UTF-8 such a byte is never a character of its own, so they cannot clash.
 * Each stands for its UTF-8 spelling above (which the records then show). */
static const struct {
    const char *latin1, *utf8;
} LATIN1[] = {{"\xb5m", "\xc2\xb5m"}, {"m/s\xb2", "m/s\xc2\xb2"}};

/* The unit's definition (blanks around it ignored), or NULL; *none set when
 * the unit is empty or "-" (dimensionless). */
static const unit_def *unit_lookup(const char *unit, int *none)
{
    if (!unit)
        unit = "";
    /* blanks around the unit are not part of it */
    while (*unit == ' ' || *unit == '\t')
        unit++;
    size_t n = strlen(unit);
    while (n && (unit[n - 1] == ' ' || unit[n - 1] == '\t'))
        n--;
    *none = n == 0 || (n == 1 && unit[0] == '-');
    for (size_t i = 0; i < NUNITS && !*none; i++)
        if (strlen(UNITS[i].spelling) == n && strncmp(UNITS[i].spelling, unit, n) == 0)
            return &UNITS[i];
    for (size_t i = 0; i < sizeof LATIN1 / sizeof LATIN1[0] && !*none; i++)
        if (strlen(LATIN1[i].latin1) == n && strncmp(LATIN1[i].latin1, unit, n) == 0)
            return unit_lookup(LATIN1[i].utf8, none);
    return NULL;
}

mrs_status mrs_unit_to_si(const char *unit, double *scale, const char **si)
{
    int none = 0;
    const unit_def *d = unit_lookup(unit, &none);
    if (none) {
        *scale = 1.0;
        *si = "";
        return MRS_OK;
    }
    if (!d)
        return MRS_ENOTFOUND;
    *scale = d->scale;
    *si = d->si;
    return MRS_OK;
}

const char *mrs_channel_si_unit(const char *name)
{
    if (!name)
        return NULL;
    if (strcmp(name, "t") == 0)
        return "s";
    if (strcmp(name, "a_sf") == 0)
        return "m/s^2";
    static const struct {
        const char *prefix;
        const char *si;
    } P[] = {{"i_", "A"},     {"f_exc_", "Hz"}, {"z_r_", "m"},   {"z_sa_", "m"},
             {"F_sa_", "N"},  {"F_mr_", "N"},   {"F_t_", "N"}};
    for (size_t i = 0; i < sizeof P / sizeof P[0]; i++) {
        size_t lp = strlen(P[i].prefix);
        if (strncmp(name, P[i].prefix, lp) == 0 && name[lp])
            return P[i].si;
    }
    return NULL;
}

/* "kN → N" and the like, for messages and metadata. */
static const char *shown(const char *u) { return u && u[0] ? u : "(none)"; }

mrs_status mrs_recording_units_to_si(mrs_recording *rec, mrs_error *err)
{
    if (!rec)
        return mrs_error_set(err, MRS_EINVAL, "units: NULL recording");
    size_t n = mrs_recording_length(rec);
    for (size_t k = 0; k < mrs_recording_channel_count(rec); k++) {
        const char *u = mrs_recording_channel_unit(rec, k);
        double scale;
        const char *si;
        if (!u || !u[0] || mrs_unit_to_si(u, &scale, &si) != MRS_OK)
            continue; /* no unit, or one mrsusp does not know: checked where used */
        if (strcmp(u, si) == 0)
            continue;
        char from[64], key[160], val[160];
        int none = 0;
        const unit_def *d = unit_lookup(u, &none);
        snprintf(from, sizeof from, "%s", d ? d->spelling : u);
        if (scale != 1.0) {
            double *x = mrs_recording_channel_data(rec, k);
            for (size_t i = 0; i < n; i++)
                x[i] *= scale;
        }
        const char *name = mrs_recording_channel_name(rec, k);
        snprintf(key, sizeof key, "unit_conversion_%s", name);
        snprintf(val, sizeof val, "%s -> %s x %.17g", from, si, scale);
        mrs_status st = mrs_recording_set_unit(rec, k, si, err);
        if (!st)
            st = mrs_recording_set_meta(rec, key, val, err);
        if (st)
            return st;
    }
    return MRS_OK;
}

mrs_status mrs_recording_set_units(mrs_recording *rec, const char *spec, mrs_error *err)
{
    if (!rec || !spec)
        return mrs_error_set(err, MRS_EINVAL, "units: NULL argument");
    const char *p = spec;
    while (*p) {
        while (*p == ',' || *p == ' ')
            p++;
        if (!*p)
            break;
        const char *end = strchr(p, ',');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        const char *eq = memchr(p, '=', len);
        const char *src = mrs_recording_source(rec) ? mrs_recording_source(rec) : "recording";
        if (!eq || eq == p)
            return mrs_error_set(err, MRS_EINVAL, "%s: units: expected CHANNEL=UNIT, got '%.*s'",
                                 src, (int)len, p);
        char name[128], unit[64];
        size_t nl = (size_t)(eq - p), ul = len - nl - 1;
        const char *u = eq + 1;
        while (nl && p[nl - 1] == ' ')
            nl--;
        while (ul && *u == ' ') {
            u++;
            ul--;
        }
        while (ul && u[ul - 1] == ' ')
            ul--;
        if (nl >= sizeof name || ul >= sizeof unit)
            return mrs_error_set(err, MRS_EINVAL, "%s: units: '%.*s' is too long", src, (int)len,
                                 p);
        memcpy(name, p, nl);
        name[nl] = '\0';
        memcpy(unit, u, ul);
        unit[ul] = '\0';
        double scale;
        const char *si;
        if (mrs_unit_to_si(unit, &scale, &si) != MRS_OK)
            return mrs_error_set(err, MRS_EINVAL,
                                 "%s: units: unknown unit '%s' for channel '%s' (known: N kN daN, "
                                 "m cm mm um, m/s^2 g mg, A mA, s ms, Hz kHz)",
                                 src, unit, name);
        long k = mrs_recording_find(rec, name);
        if (k < 0)
            return mrs_recording_require(rec, name, NULL, err);
        mrs_status st = mrs_recording_set_unit(rec, (size_t)k, unit, err);
        if (st)
            return st;
        p += len;
    }
    return MRS_OK;
}

mrs_status mrs_recording_check_unit(const mrs_recording *rec, const char *name, mrs_error *err)
{
    long k = mrs_recording_find(rec, name);
    if (k < 0)
        return mrs_recording_require(rec, name, NULL, err);
    const char *want = mrs_channel_si_unit(name);
    const char *u = mrs_recording_channel_unit(rec, (size_t)k);
    if (!want || !u || !u[0])
        return MRS_OK; /* no unit stated: SI as SPEC §11 says */
    double scale;
    const char *si;
    const char *src = mrs_recording_source(rec);
    if (strcmp(u, "counts") == 0) /* a MAT reader's integer channel without a scale */
        return mrs_error_set(err, MRS_EFORMAT,
                             "%s%schannel '%s' holds integer counts without a scale (a "
                             "NAME_scale variable beside it in the file): give its unit with "
                             "--units NAME=UNIT (the file's name)",
                             src ? src : "", src ? ": " : "", name);
    if (mrs_unit_to_si(u, &scale, &si) != MRS_OK)
        return mrs_error_set(err, MRS_EFORMAT,
                             "%s%schannel '%s' is in '%s', a unit mrsusp cannot convert to %s "
                             "(if the header is wrong: --units NAME=UNIT, the file's name)",
                             src ? src : "", src ? ": " : "", name, u, want);
    if (strcmp(si, want) != 0)
        return mrs_error_set(err, MRS_EFORMAT,
                             "%s%schannel '%s' is in '%s' (%s), but it must be a %s quantity "
                             "(wrong channel mapped?)",
                             src ? src : "", src ? ": " : "", name, u, shown(si), want);
    if (scale != 1.0)
        return mrs_error_set(err, MRS_EFORMAT,
                             "%s%schannel '%s' is still in '%s': read it without --keep-units "
                             "(keep_units), or convert it to SI first "
                             "(mrs_recording_units_to_si())",
                             src ? src : "", src ? ": " : "", name, u);
    return MRS_OK;
}

mrs_status mrs_recording_check_units(const mrs_recording *rec, mrs_error *err)
{
    if (!rec)
        return mrs_error_set(err, MRS_EINVAL, "units: NULL recording");
    for (size_t k = 0; k < mrs_recording_channel_count(rec); k++) {
        const char *name = mrs_recording_channel_name(rec, k);
        if (!mrs_channel_si_unit(name))
            continue;
        mrs_status st = mrs_recording_check_unit(rec, name, err);
        if (st)
            return st;
    }
    return MRS_OK;
}
