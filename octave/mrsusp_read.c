/* rec = mrsusp_read(path, name, value, ...)
 *
 * Read a recording (CSV, MAT v5/v7.3) as `mrsusp identify` reads it. Options
 * (name/value pairs or one struct): fs (when the file states none), map
 * (struct TO -> FROM, or 'TO=FROM' text; renames channels), map_file, and the
 * reader's own split_matrix (MAT: a matrix NAME becomes NAME_1..NAME_k),
 * missing ('refuse', 'drop', 'interpolate'), units ('CH=UNIT,...'),
 * keep_units. Returns the recording as a struct (mrs_mex.h): one field per
 * channel, fs, units, metadata, names, source. Errors: "mrsusp:<status>"
 * with the library's message (file, line and column, channel at fault). */
#include "mrs_mex.h"

void mexFunction(int nlhs, mxArray *plhs[], int nrhs, const mxArray *prhs[])
{
    (void)nlhs;
    mrs_error e;
    mrs_error_clear(&e);
    if (nrhs < 1 || !mxIsChar(prhs[0])) {
        mrs_error_set(&e, MRS_EINVAL, "usage: rec = mrsusp_read(path, name, value, ...)");
        mrs_mex_fail(&e);
    }
    char *path = mxArrayToString(prhs[0]);
    mb_call c;
    mrs_recording *rec = NULL;
    int rc = mb_start(&c, &CLI_IDENTIFY, &e) ? -1 : 0;
    if (!rc)
        rc = mrs_mex_options(&c, nrhs, prhs, 1, MRS_MEX_READ_EXTRAS, &e);
    if (!rc)
        rc = mb_read(&c, path, &rec, &e) ? -1 : 0;
    mb_end(&c);
    mxFree(path);
    if (rc)
        mrs_mex_fail(&e);
    plhs[0] = mrs_mex_from_recording(rec);
}
