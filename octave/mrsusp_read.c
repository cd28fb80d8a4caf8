/* rec = mrsusp_read(path, name, value, ...)
 *
 * Its usage, options and result are documented once, in mrsusp_read.m
 * beside this file, installed beside the MEX file (`help mrsusp_read`). */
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
    if (rc)
        mrs_mex_names(&c, &e);
    mb_end(&c);
    mxFree(path);
    if (rc)
        mrs_mex_fail(&e);
    plhs[0] = mrs_mex_from_recording(rec);
}
