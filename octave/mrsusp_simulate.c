/* rec = mrsusp_simulate(name, value, ...)
 *
 * Its usage, options and result are documented once, in mrsusp_simulate.m
 * beside this file, installed beside the MEX file (`help mrsusp_simulate`). */
#include "mrs_mex.h"

void mexFunction(int nlhs, mxArray *plhs[], int nrhs, const mxArray *prhs[])
{
    (void)nlhs;
    mrs_error e;
    mrs_error_clear(&e);
    mb_call c;
    mrs_recording *rec = NULL;
    mrs_sim_report rep;
    int rc = mb_start(&c, &CLI_SIMULATE, &e) ? -1 : 0;
    if (!rc)
        rc = mrs_mex_options(&c, nrhs, prhs, 0, NULL, &e);
    if (!rc && mb_given(&c, "o"))
        rc = (mrs_error_set(&e, MRS_EINVAL, "-o: the recording is returned (save it yourself)"),
              -1);
    if (!rc)
        rc = mb_simulate(&c, NULL, &rec, &rep, &e) ? -1 : 0;
    if (rc)
        mrs_mex_names(&c, &e);
    mb_end(&c);
    if (rc)
        mrs_mex_fail(&e);
    plhs[0] = mrs_mex_from_recording(rec);
}
