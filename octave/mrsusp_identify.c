/* res = mrsusp_identify(rec_or_path, name, value, ...)
 *
 * Its usage, options and result are documented once, in mrsusp_identify.m
 * beside this file, installed beside the MEX file (`help mrsusp_identify`). */
#include <string.h>

#include "mrs_mex.h"
#include "mrsusp/alloc.h"

static mxArray *column(const double *x, size_t rows, size_t cols)
{
    mxArray *a = mxCreateDoubleMatrix((mwSize)rows, (mwSize)cols, mxREAL);
    if (rows * cols != 0)
        memcpy(mxGetPr(a), x, rows * cols * sizeof *x);
    return a;
}

static mxArray *logical(const unsigned char *x, size_t n)
{
    mxArray *a = mxCreateLogicalMatrix((mwSize)n, 1);
    mxLogical *d = mxGetLogicals(a);
    for (size_t i = 0; i < n; i++)
        d[i] = x[i] != 0;
    return a;
}

static mxArray *strings(char *const *v, size_t n)
{
    mxArray *c = mxCreateCellMatrix(1, (mwSize)n);
    for (size_t i = 0; i < n; i++)
        mxSetCell(c, (mwIndex)i, mxCreateString(v[i]));
    return c;
}

static void put(mxArray *s, const char *name, mxArray *v)
{
    mxAddField(s, name);
    mxSetField(s, 0, name, v);
}

/* H[(b·p + o)·nf + k] is H(k, o, b) in column-major order: copied as it is. */
static mxArray *transfer(const mrs_h1_result *h, size_t m, size_t p)
{
    mwSize dims[3] = {(mwSize)h->nf, (mwSize)p, (mwSize)m};
    mxArray *a = mxCreateNumericArray(3, dims, mxDOUBLE_CLASS, mxCOMPLEX);
    double *re = mxGetPr(a), *im = mxGetPi(a);
    for (size_t i = 0; i < h->nf * p * m; i++) {
        re[i] = creal(h->H[i]);
        im[i] = cimag(h->H[i]);
    }
    return a;
}

/* summary.json as a struct when jsondecode exists (Octave 7, MATLAB R2016b),
 * else its text. */
static mxArray *summary(const char *json)
{
    mxArray *text = mxCreateString(json ? json : "{}"), *out = NULL;
    mxArray *err = mexCallMATLABWithTrap(1, &out, 1, &text, "jsondecode");
    if (err) {
        mxDestroyArray(err);
        return text;
    }
    mxDestroyArray(text);
    return out;
}

static mxArray *result(const mrs_ident_result *r, const char *json)
{
    const mrs_h1_result *h = r->h1;
    mxArray *s = mxCreateStructMatrix(1, 1, 0, NULL);
    unsigned char *removed = mxMalloc(h->nf ? h->nf : 1);
    for (size_t k = 0; k < h->nf; k++)
        removed[k] = (unsigned char)mrs_ident_bin_removed(r, k);
    double bands[2 * 256], win[2] = {r->window_start, r->window_length};
    size_t nb = 0;
    for (size_t j = 0; j < r->n_bands && nb < 256; j++)
        if (r->bands[j].k > 0) {
            bands[nb] = r->bands[j].f_lo;
            bands[256 + nb] = r->bands[j].f_hi;
            nb++;
        }
    mxArray *b = mxCreateDoubleMatrix((mwSize)nb, 2, mxREAL);
    for (size_t j = 0; j < nb; j++) {
        mxGetPr(b)[j] = bands[j];
        mxGetPr(b)[nb + j] = bands[256 + j];
    }
    put(s, "f_hz", column(h->f, h->nf, 1));
    put(s, "H", transfer(h, r->m, r->p));
    put(s, "coherence", column(h->coherence, h->nf, r->p));
    put(s, "valid", logical(h->valid, h->nf));
    put(s, "removed", logical(removed, h->nf));
    put(s, "cond", column(h->cond, h->nf, 1));
    put(s, "psd_inputs", column(h->psd_in, h->nf, r->m));
    put(s, "psd_outputs", column(h->psd_out, h->nf, r->p));
    put(s, "inputs", strings(r->input_names, r->m));
    put(s, "outputs", strings(r->output_names, r->p));
    put(s, "input_units", strings(r->input_units, r->m));
    put(s, "output_units", strings(r->output_units, r->p));
    put(s, "fs", mxCreateDoubleScalar(r->fs));
    put(s, "window", column(win, 1, 2));
    put(s, "f0_hz", mxCreateDoubleScalar(r->f0));
    put(s, "removed_bands_hz", b);
    put(s, "summary", summary(json));
    mxFree(removed);
    return s;
}

void mexFunction(int nlhs, mxArray *plhs[], int nrhs, const mxArray *prhs[])
{
    (void)nlhs;
    mrs_error e;
    mrs_error_clear(&e);
    if (nrhs < 1) {
        mrs_error_set(&e, MRS_EINVAL, "usage: res = mrsusp_identify(rec_or_path, name, value, ...)");
        mrs_mex_fail(&e);
    }
    char *path = mxIsChar(prhs[0]) ? mxArrayToString(prhs[0]) : NULL;
    mb_call c;
    mrs_recording *rec = NULL, *read = NULL;
    mrs_ident_result *res = NULL;
    mb_folder f = {0};
    int rc = mb_start(&c, &CLI_IDENTIFY, &e) ? -1 : 0;
    if (!rc)
        rc = mrs_mex_options(&c, nrhs, prhs, 1, path ? MRS_MEX_READ_EXTRAS : NULL, &e);
    if (!rc && !path && !(rec = mrs_mex_to_recording(prhs[0], &c, &e)))
        rc = -1;
    if (!rc && rec)
        rc = mb_map(&c, rec, &e) ? -1 : 0;
    if (!rc)
        rc = mb_identify(&c, path, rec, &read, &res, &f, &e) ? -1 : 0;
    if (rc)
        mrs_mex_names(&c, &e);
    mb_end(&c);
    mrs_recording_destroy(rec);
    mrs_recording_destroy(read);
    if (path)
        mxFree(path);
    if (rc) {
        mb_folder_free(&f);
        mrs_mex_fail(&e);
    }
    plhs[0] = result(res, f.summary);
    if (f.warning[0])
        mexWarnMsgIdAndTxt("mrsusp:figures", "%s", f.warning);
    mb_folder_free(&f);
    mrs_ident_result_free(res);
}
