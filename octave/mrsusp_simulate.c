/* rec = mrsusp_simulate(name, value, ...)
 *
 * Simulate the identification experiment: the options of `mrsusp simulate`
 * (see `mrsusp simulate --help`), as name/value pairs or one struct, with '_'
 * or '-' (mrsusp_simulate('protocol', 'hold', 'hold', 12, 'f_hold', 12,
 * 'seed', 3)); 'set' takes a struct of parameter overrides
 * (struct('m_s', 460)) and 'params' a parameter file. The CLI's option
 * tables read them: the same values, ranges and messages. Returns the
 * recording as a struct (mrs_mex.h), as mrsusp_read does. */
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
    mb_end(&c);
    if (rc)
        mrs_mex_fail(&e);
    plhs[0] = mrs_mex_from_recording(rec);
}
