/* The MEX functions' common part (mrs_mex.h). Only the classic MEX API
 * (separate real and imaginary parts), which Octave and MATLAB both have. */
#include "mrs_mex.h"

#include <stdio.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"

const char *const MRS_MEX_READ_EXTRAS[] = {"split_matrix", "missing", "units", "keep_units",
                                           NULL};

static const char *status_id(mrs_status s)
{
    static const char *const ids[MRS_STATUS_COUNT] = {
        "mrsusp:OK",        "mrsusp:EINVAL",   "mrsusp:ENOMEM",      "mrsusp:EIO",
        "mrsusp:EFORMAT",   "mrsusp:ERANGE",   "mrsusp:ENOTFOUND",   "mrsusp:ENUMERIC",
        "mrsusp:ESINGULAR", "mrsusp:ESHORT",   "mrsusp:EINTERRUPTED", "mrsusp:ENOCONV",
        "mrsusp:EUNSUPPORTED", "mrsusp:EEXIST"};
    return (unsigned)s < MRS_STATUS_COUNT ? ids[s] : "mrsusp:EUNKNOWN";
}

void mrs_mex_fail(const mrs_error *err)
{
    char msg[MRS_ERROR_MSG_SIZE + 8];
    snprintf(msg, sizeof msg, "%s", err->msg[0] ? err->msg : mrs_strerror(err->code));
    mexErrMsgIdAndTxt(status_id(err->code), "%s", msg);
}

void mrs_mex_names(const mb_call *c, mrs_error *err)
{
    mb_error_names(c, "o", err);
}

/* ---- values as option arguments ---------------------------------------------- */

/* "1x2 double", "2x3 cell": what a value is, for messages. */
static void describe(const mxArray *v, char *buf, size_t cap)
{
    const mwSize nd = mxGetNumberOfDimensions(v);
    const mwSize *d = mxGetDimensions(v);
    size_t k = 0;
    buf[0] = '\0';
    for (mwSize i = 0; i < nd && k + 24 < cap; i++)
        k += (size_t)snprintf(buf + k, cap - k, "%s%lu", i ? "x" : "", (unsigned long)d[i]);
    snprintf(buf + k, cap - k, " %s", mxGetClassName(v));
}

/* One value: a char row, a real number, true or false (not a cell, a
 * struct, a vector or a matrix). */
static int is_one_value(const mxArray *v)
{
    if (mxIsChar(v))
        return mxGetM(v) <= 1;
    return (mxIsLogical(v) || (mxIsDouble(v) && !mxIsComplex(v))) && mxGetNumberOfElements(v) == 1;
}

/* Element @p i of a numeric or logical array as text (every digit). */
static void number_text(const mxArray *v, size_t i, char *buf, size_t cap)
{
    double x = mxIsLogical(v) ? (double)mxGetLogicals(v)[i] : ((const double *)mxGetData(v))[i];
    snprintf(buf, cap, "%.17g", x);
}

/* A value as one argument: char as it is, numbers joined with ','. */
static char *one_text(const mxArray *v, mrs_error *err)
{
    if (mxIsChar(v)) {
        char *s = mxGetM(v) <= 1 ? mxArrayToString(v) : NULL;
        return s ? s : (mrs_error_set(err, MRS_EINVAL, "a char row"), NULL);
    }
    if (mxIsCell(v)) {
        size_t n = mxGetNumberOfElements(v), cap = 1;
        for (size_t i = 0; i < n; i++) {
            const mxArray *e = mxGetCell(v, (mwIndex)i);
            if (!e || !mxIsChar(e) || mxGetM(e) > 1)
                return mrs_error_set(err, MRS_EINVAL, "a cell array of char rows"), NULL;
            cap += mxGetNumberOfElements(e) + 1;
        }
        char *s = mxCalloc(cap, 1);
        for (size_t i = 0; i < n; i++) {
            char *e = mxArrayToString(mxGetCell(v, (mwIndex)i));
            strcat(s, i ? "," : "");
            strcat(s, e);
            mxFree(e);
        }
        return s;
    }
    if (!(mxIsDouble(v) && !mxIsComplex(v)) && !mxIsLogical(v))
        return mrs_error_set(err, MRS_EINVAL, "a number, a char row or a cell of char"), NULL;
    size_t n = mxGetNumberOfElements(v);
    char *s = mxCalloc(n * 26 + 1, 1);
    for (size_t i = 0; i < n; i++) {
        char num[32];
        number_text(v, i, num, sizeof num);
        strcat(s, i ? "," : "");
        strcat(s, num);
    }
    return s;
}

static int give(mb_call *c, const char *name, const char *arg, mrs_error *err)
{
    return mb_give(c, name, arg, err) ? -1 : 0;
}

/* One option per element: a struct gives "field=value" each, a cell array
 * or a numeric vector each element. */
static int give_each(mb_call *c, const char *name, const mxArray *v, mrs_error *err)
{
    if (mxIsStruct(v) && mxGetNumberOfElements(v) != 1) {
        char what[64];
        describe(v, what, sizeof what);
        return mrs_error_set(err, MRS_EINVAL,
                             "%s: one struct of KEY = value fields, not a %s array", name, what),
               -1;
    }
    if (mxIsStruct(v)) {
        for (int f = 0; f < mxGetNumberOfFields(v); f++) {
            char *val = one_text(mxGetFieldByNumber(v, 0, f), err);
            if (!val)
                return mrs_error_prefix(err, "%s: %s: ", name, mxGetFieldNameByNumber(v, f)), -1;
            const char *key = mxGetFieldNameByNumber(v, f);
            char *kv = mxCalloc(strlen(key) + strlen(val) + 2, 1);
            sprintf(kv, "%s=%s", key, val);
            int rc = give(c, name, kv, err);
            mxFree(kv);
            mxFree(val);
            if (rc)
                return -1;
        }
        return 0;
    }
    if (mxIsChar(v)) {
        char *s = one_text(v, err);
        int rc = s ? give(c, name, s, err) : -1;
        mxFree(s);
        return rc;
    }
    size_t n = mxGetNumberOfElements(v);
    for (size_t i = 0; i < n; i++) {
        char num[32], *s = NULL;
        if (mxIsCell(v))
            s = one_text(mxGetCell(v, (mwIndex)i), err);
        else if (mxIsDouble(v) || mxIsLogical(v))
            number_text(v, i, num, sizeof num);
        else
            return mrs_error_set(err, MRS_EINVAL, "%s: values of a kind it cannot take", name),
                   -1;
        if (mxIsCell(v) && !s)
            return mrs_error_prefix(err, "%s: ", name), -1;
        int rc = give(c, name, s ? s : num, err);
        mxFree(s);
        if (rc)
            return -1;
    }
    return 0;
}

static int give_value(mb_call *c, const char *name, const mxArray *v, mrs_error *err)
{
    const cli_opt *o = mb_find(c, name);
    if (!o)
        return give(c, name, "", err); /* its message names the option */
    switch (mb_form_of(o)) {
    case MB_FLAG:
        if (!(mxIsLogical(v) || mxIsDouble(v)) || mxGetNumberOfElements(v) != 1)
            return mrs_error_set(err, MRS_EINVAL, "%s: a flag takes true or false", name), -1;
        return (mxIsLogical(v) ? mxGetLogicals(v)[0] : mxGetScalar(v) != 0.0)
                   ? give(c, name, NULL, err)
                   : 0;
    case MB_REPEATED: return give_each(c, name, v, err);
    case MB_VALUE: /* one value: the CLI would take a vector's last element */
        if (!is_one_value(v)) {
            char what[64];
            describe(v, what, sizeof what);
            return mrs_error_set(err, MRS_EINVAL,
                                 "%s: takes one value (a number or a char row), not a %s", name,
                                 what),
                   -1;
        }
        /* fall through */
    case MB_JOINED: {
        char *s = one_text(v, err);
        int rc = s ? give(c, name, s, err) : -1;
        if (!s)
            mrs_error_prefix(err, "%s: ", name);
        mxFree(s);
        return rc;
    }
    }
    return -1;
}

/* The reader's own options into the call's mrs_io_options. */
static int read_extra(mb_call *c, const char *name, const mxArray *v, mrs_error *err)
{
    cli_recording *r = mb_group(c, CLI_RECORDING);
    if (!r)
        return mrs_error_set(err, MRS_EINVAL, "%s: not an option here", name), -1;
    if (strcmp(name, "split_matrix") == 0 || strcmp(name, "keep_units") == 0) {
        if (!(mxIsLogical(v) || mxIsDouble(v)) || mxGetNumberOfElements(v) != 1)
            return mrs_error_set(err, MRS_EINVAL, "%s: a flag takes true or false", name), -1;
        int t = (mxIsLogical(v) ? mxGetLogicals(v)[0] : mxGetScalar(v) != 0.0) ? 1 : 0;
        *(name[0] == 's' ? &r->io.split_matrix : &r->io.keep_units) = t;
        return 0;
    }
    char *s = one_text(v, err);
    if (!s)
        return mrs_error_prefix(err, "%s: ", name), -1;
    char *kept = mrs_strdup(s);
    mxFree(s);
    if (!kept || mb_keep(c, kept))
        return mrs_error_set(err, MRS_ENOMEM, "out of memory"), -1;
    if (strcmp(name, "units") == 0) {
        r->io.units = kept;
        return 0;
    }
    return mrs_missing_policy_parse(kept, &r->io.missing, err) ? -1 : 0;
}

static int is_extra(const char *name, const char *const *extra)
{
    for (size_t i = 0; extra && extra[i]; i++)
        if (strcmp(extra[i], name) == 0)
            return 1;
    return 0;
}

/* The name/value pairs (or the struct's fields) of prhs[first..), each
 * through @p fn; extras only when @p extras_pass. */
static int each_option(mb_call *c, int nrhs, const mxArray *prhs[], int first,
                       const char *const *extra, int extras_pass, mrs_error *err)
{
    if (nrhs - first == 1 && mxIsStruct(prhs[first])) {
        const mxArray *s = prhs[first];
        if (mxGetNumberOfElements(s) != 1) {
            char what[64];
            describe(s, what, sizeof what);
            return mrs_error_set(err, MRS_EINVAL, "options: one struct, not a %s array", what),
                   -1;
        }
        for (int f = 0; f < mxGetNumberOfFields(s); f++) {
            const char *name = mxGetFieldNameByNumber(s, f);
            const mxArray *v = mxGetFieldByNumber(s, 0, f);
            if (is_extra(name, extra) != extras_pass || !v || mxIsEmpty(v))
                continue;
            if (extras_pass ? read_extra(c, name, v, err) : give_value(c, name, v, err))
                return -1;
        }
        return 0;
    }
    if ((nrhs - first) % 2)
        return mrs_error_set(err, MRS_EINVAL, "options come as name, value pairs (or a struct)"),
               -1;
    for (int i = first; i < nrhs; i += 2) {
        if (!mxIsChar(prhs[i]))
            return mrs_error_set(err, MRS_EINVAL, "argument %d: an option name", i + 1), -1;
        char *name = mxArrayToString(prhs[i]);
        int rc = 0;
        if (is_extra(name, extra) == extras_pass && !mxIsEmpty(prhs[i + 1]))
            rc = extras_pass ? read_extra(c, name, prhs[i + 1], err)
                             : give_value(c, name, prhs[i + 1], err);
        mxFree(name);
        if (rc)
            return -1;
    }
    return 0;
}

int mrs_mex_options(mb_call *c, int nrhs, const mxArray *prhs[], int first,
                    const char *const *extra, mrs_error *err)
{
    if (each_option(c, nrhs, prhs, first, extra, 0, err) || mb_apply(c, NULL, err))
        return -1;
    return each_option(c, nrhs, prhs, first, extra, 1, err);
}

/* ---- recordings ---------------------------------------------------------------- */

static const char *const RESERVED[] = {"fs", "units", "metadata", "names", "source", NULL};

/* A valid field name for @p name (a channel's: not one of RESERVED). */
static void field_name(const char *name, char *out, size_t cap, int channel)
{
    size_t k = 0;
    if (!((name[0] >= 'a' && name[0] <= 'z') || (name[0] >= 'A' && name[0] <= 'Z')))
        out[k++] = 'x';
    for (const char *s = name; *s && k + 2 < cap && k < 62; s++) {
        int ok = (*s >= 'a' && *s <= 'z') || (*s >= 'A' && *s <= 'Z') || (*s >= '0' && *s <= '9');
        out[k++] = ok ? *s : '_';
    }
    out[k] = '\0';
    for (size_t i = 0; channel && RESERVED[i]; i++)
        if (strcmp(out, RESERVED[i]) == 0 && k + 1 < cap) {
            out[k++] = '_';
            out[k] = '\0';
        }
}

static void set_string_field(mxArray *s, const char *name, const char *value)
{
    char f[64];
    field_name(name, f, sizeof f, 0);
    if (mxGetFieldNumber(s, f) < 0)
        mxAddField(s, f);
    mxSetField(s, 0, f, mxCreateString(value ? value : ""));
}

mxArray *mrs_mex_from_recording(mrs_recording *rec)
{
    const size_t nc = mrs_recording_channel_count(rec), n = mrs_recording_length(rec);
    mxArray *s = mxCreateStructMatrix(1, 1, 0, NULL);
    mxArray *units = mxCreateStructMatrix(1, 1, 0, NULL);
    mxArray *meta = mxCreateStructMatrix(1, 1, 0, NULL);
    mxArray *names = mxCreateCellMatrix(1, (mwSize)nc);
    for (size_t k = 0; k < nc; k++) {
        const char *name = mrs_recording_channel_name(rec, k);
        char f[64];
        field_name(name, f, sizeof f, 1);
        mxArray *col = mxCreateDoubleMatrix((mwSize)n, 1, mxREAL);
        memcpy(mxGetPr(col), mrs_recording_channel_data_const(rec, k), n * sizeof(double));
        mxAddField(s, f);
        mxSetField(s, 0, f, col);
        set_string_field(units, f, mrs_recording_channel_unit(rec, k));
        mxSetCell(names, (mwIndex)k, mxCreateString(name));
    }
    for (size_t k = 0; k < mrs_recording_meta_count(rec); k++)
        set_string_field(meta, mrs_recording_meta_key(rec, k), mrs_recording_meta_value(rec, k));
    mxAddField(s, "fs");
    mxSetField(s, 0, "fs", mxCreateDoubleScalar(mrs_recording_fs(rec)));
    mxAddField(s, "units");
    mxSetField(s, 0, "units", units);
    mxAddField(s, "metadata");
    mxSetField(s, 0, "metadata", meta);
    mxAddField(s, "names");
    mxSetField(s, 0, "names", names);
    const char *src = mrs_recording_source(rec);
    mxAddField(s, "source");
    mxSetField(s, 0, "source", mxCreateString(src ? src : ""));
    mrs_recording_destroy(rec);
    return s;
}

/* The channel of field @p f (its name: names{i} when given). */
static int add_channel(mrs_recording **rec, const mxArray *s, const char *field, const char *name,
                       double fs, mrs_error *err)
{
    const mxArray *v = mxGetField(s, 0, field);
    if (!v)
        return mrs_error_set(err, MRS_EINVAL, "channel '%s': names has it, the struct not", name),
               -1;
    if (!mxIsDouble(v) || mxIsComplex(v) || mxGetNumberOfDimensions(v) != 2 ||
        (mxGetM(v) != 1 && mxGetN(v) != 1)) {
        char what[64];
        describe(v, what, sizeof what);
        return mrs_error_set(err, MRS_EINVAL, "channel '%s': a real vector of doubles, not a %s%s",
                             name, mxIsComplex(v) ? "complex " : "", what),
               -1;
    }
    size_t n = mxGetNumberOfElements(v);
    if (!*rec && !(*rec = mrs_recording_create(fs, n, err)))
        return -1;
    if (n != mrs_recording_length(*rec))
        return mrs_error_set(err, MRS_EINVAL, "channel '%s' has %zu samples, the others %zu",
                             name, n, mrs_recording_length(*rec)),
               -1;
    const mxArray *units = mxGetField(s, 0, "units");
    const mxArray *u = units && mxIsStruct(units) ? mxGetField(units, 0, field) : NULL;
    char unit[64] = "";
    if (u && mxIsChar(u))
        mxGetString(u, unit, sizeof unit);
    return mrs_recording_add_channel(*rec, name, unit, mxGetPr(v), NULL, err) ? -1 : 0;
}

mrs_recording *mrs_mex_to_recording(const mxArray *s, const mb_call *c, mrs_error *err)
{
    char what[64];
    if (!mxIsStruct(s)) {
        describe(s, what, sizeof what);
        return mrs_error_set(err, MRS_EINVAL,
                             "a recording: a struct of channel vectors with the field fs, or a "
                             "file name, not a %s",
                             what),
               NULL;
    }
    if (mxGetNumberOfElements(s) != 1) {
        describe(s, what, sizeof what);
        return mrs_error_set(err, MRS_EINVAL, "a recording: one struct, not a %s array", what),
               NULL;
    }
    const mxArray *fsv = mxGetField(s, 0, "fs");
    double own_fs = 0.0; /* none (no field, or empty): the option fs */
    if (fsv && !mxIsEmpty(fsv)) {
        if (!mxIsDouble(fsv) || mxIsComplex(fsv) || mxGetNumberOfElements(fsv) != 1) {
            describe(fsv, what, sizeof what);
            return mrs_error_set(err, MRS_EINVAL,
                                 "recording: fs is the sample rate [Hz], one number, not a %s",
                                 what),
                   NULL;
        }
        own_fs = mxGetScalar(fsv);
    }
    double fs = 0.0;
    if (mb_recording_fs(c, own_fs, &fs, err))
        return NULL;
    mrs_recording *rec = NULL;
    const mxArray *names = mxGetField(s, 0, "names");
    int rc = 0;
    if (names && mxIsCell(names)) {
        for (size_t i = 0; !rc && i < mxGetNumberOfElements(names); i++) {
            char name[256], f[64];
            mxGetString(mxGetCell(names, (mwIndex)i), name, sizeof name);
            field_name(name, f, sizeof f, 1);
            rc = add_channel(&rec, s, f, name, fs, err);
        }
    } else {
        for (int i = 0; !rc && i < mxGetNumberOfFields(s); i++) {
            const char *f = mxGetFieldNameByNumber(s, i);
            int reserved = 0;
            for (size_t j = 0; RESERVED[j]; j++)
                reserved |= strcmp(f, RESERVED[j]) == 0;
            if (!reserved)
                rc = add_channel(&rec, s, f, f, fs, err);
        }
    }
    const mxArray *meta = mxGetField(s, 0, "metadata");
    for (int i = 0; !rc && rec && meta && mxIsStruct(meta) && i < mxGetNumberOfFields(meta); i++) {
        const mxArray *v = mxGetFieldByNumber(meta, 0, i);
        char *val = v && mxIsChar(v) ? mxArrayToString(v) : NULL;
        if (val)
            rc = mrs_recording_set_meta(rec, mxGetFieldNameByNumber(meta, i), val, err) ? -1 : 0;
        mxFree(val);
    }
    if (!rc && !rec)
        rc = (mrs_error_set(err, MRS_EINVAL, "the recording has no channel"), -1);
    if (rc) {
        mrs_recording_destroy(rec);
        return NULL;
    }
    return rec;
}
