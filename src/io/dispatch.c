/* Format dispatch by file extension (case-insensitive). */
#include <string.h>
#include <strings.h>

#include "mrsusp/io.h"

static const char *ext_of(const char *path)
{
    const char *sl = strrchr(path, '/');
    const char *dot = strrchr(path, '.');
    return dot && (!sl || dot > sl) ? dot + 1 : "";
}

static mrs_status unknown(const char *path, const char *e, mrs_error *err)
{
    if (!e[0])
        return mrs_error_set(err, MRS_EUNSUPPORTED,
                             "%s: no file extension, cannot tell the format (use .csv, .tsv, .txt "
                             "or .mat)",
                             path);
    return mrs_error_set(err, MRS_EUNSUPPORTED,
                         "%s: unknown recording format '.%s' (use .csv, .tsv, .txt or .mat)", path,
                         e);
}

static int is_text(const char *e)
{
    return strcasecmp(e, "csv") == 0 || strcasecmp(e, "tsv") == 0 || strcasecmp(e, "txt") == 0;
}

mrs_status mrs_recording_read(const char *path, const mrs_io_options *opt, mrs_recording **out,
                              mrs_error *err)
{
    if (out)
        *out = NULL;
    if (!path || !out)
        return mrs_error_set(err, MRS_EINVAL, "mrs_recording_read: NULL argument");
    const char *e = ext_of(path);
    if (is_text(e))
        return mrs_csv_read(path, opt, out, err);
    if (strcasecmp(e, "mat") == 0)
        return mrs_mat_read(path, opt, out, err);
    return unknown(path, e, err);
}

mrs_status mrs_recording_write(const mrs_recording *rec, const char *path,
                               const mrs_io_options *opt, mrs_error *err)
{
    if (!path || !rec)
        return mrs_error_set(err, MRS_EINVAL, "mrs_recording_write: NULL argument");
    const char *e = ext_of(path);
    if (is_text(e))
        return mrs_csv_write(rec, path, opt, err);
    if (strcasecmp(e, "mat") == 0)
        return mrs_mat_write(rec, path, opt, err);
    return unknown(path, e, err);
}
