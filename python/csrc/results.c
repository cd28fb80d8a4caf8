/* The library's results as Python dictionaries of numpy arrays (each array
 * copied once from the result, which is freed after). */
#include "pymrs.h"

#include <complex.h>
#include <string.h>

/* A complex array of @p dims from the library's layout: element (i, j, k)
 * of the result is src[index(i, j, k)]. */
static PyObject *complex_3d(const double complex *src, size_t d0, size_t d1, size_t d2,
                            size_t s0, size_t s1, size_t s2)
{
    npy_intp dims[3] = {(npy_intp)d0, (npy_intp)d1, (npy_intp)d2};
    PyObject *a = PyArray_SimpleNew(3, dims, NPY_CDOUBLE);
    if (!a)
        return NULL;
    double complex *dst = PyArray_DATA((PyArrayObject *)a);
    for (size_t i = 0; i < d0; i++)
        for (size_t j = 0; j < d1; j++)
            for (size_t k = 0; k < d2; k++)
                dst[(i * d1 + j) * d2 + k] = src[i * s0 + j * s1 + k * s2];
    return a;
}

/* A (rows × cols) array whose column c is src[c·stride .. c·stride+rows). */
static PyObject *columns(const double *src, size_t rows, size_t cols, size_t stride)
{
    npy_intp dims[2] = {(npy_intp)rows, (npy_intp)cols};
    PyObject *a = PyArray_SimpleNew(2, dims, NPY_DOUBLE);
    if (!a)
        return NULL;
    double *dst = PyArray_DATA((PyArrayObject *)a);
    for (size_t r = 0; r < rows; r++)
        for (size_t c = 0; c < cols; c++)
            dst[r * cols + c] = src[c * stride + r];
    return a;
}

static PyObject *names(char *const *v, size_t n)
{
    PyObject *l = PyList_New((Py_ssize_t)n);
    for (size_t i = 0; l && i < n; i++)
        PyList_SET_ITEM(l, (Py_ssize_t)i, mrs_py_str(v[i]));
    return l;
}

/* Units: None where the recording states none. */
static PyObject *units(char *const *v, size_t n)
{
    PyObject *l = PyList_New((Py_ssize_t)n);
    for (size_t i = 0; l && i < n; i++)
        PyList_SET_ITEM(l, (Py_ssize_t)i, mrs_py_str(v[i][0] ? v[i] : NULL));
    return l;
}

static PyObject *bands(const mrs_harmonic_band *b, size_t n)
{
    size_t k = 0;
    double v[2 * 256];
    for (size_t j = 0; j < n && k < 256; j++)
        if (b[j].k > 0) {
            v[2 * k] = b[j].f_lo;
            v[2 * k + 1] = b[j].f_hi;
            k++;
        }
    return mrs_py_doubles_2d(v, k, 2);
}

PyObject *mrs_py_ident_result(const mrs_ident_result *r, const char *summary)
{
    const mrs_h1_result *h = r->h1;
    const size_t m = r->m, p = r->p, nf = h->nf;
    PyObject *d = PyDict_New();
    unsigned char *removed = PyMem_Malloc(nf ? nf : 1);
    if (!d || !removed) {
        Py_XDECREF(d);
        PyMem_Free(removed);
        return PyErr_NoMemory();
    }
    for (size_t k = 0; k < nf; k++)
        removed[k] = (unsigned char)mrs_ident_bin_removed(r, k);
    /* H[(b·p + o)·nf + k] → H[k, o, b]: frequency × output × input. */
    int bad = mrs_py_put(d, "f_hz", mrs_py_doubles(h->f, nf)) ||
              mrs_py_put(d, "H", complex_3d(h->H, nf, p, m, 1, nf, p * nf)) ||
              mrs_py_put(d, "coherence", columns(h->coherence, nf, p, nf)) ||
              mrs_py_put(d, "valid", mrs_py_bools(h->valid, nf)) ||
              mrs_py_put(d, "removed", mrs_py_bools(removed, nf)) ||
              mrs_py_put(d, "cond", mrs_py_doubles(h->cond, nf)) ||
              mrs_py_put(d, "psd_inputs", columns(h->psd_in, nf, m, nf)) ||
              mrs_py_put(d, "psd_outputs", columns(h->psd_out, nf, p, nf)) ||
              mrs_py_put(d, "psd_inputs_before", columns(r->psd_before, nf, m, nf)) ||
              mrs_py_put(d, "psd_outputs_before", columns(r->psd_before + m * nf, nf, p, nf)) ||
              mrs_py_put(d, "inputs", names(r->input_names, m)) ||
              mrs_py_put(d, "outputs", names(r->output_names, p)) ||
              mrs_py_put(d, "input_units", units(r->input_units, m)) ||
              mrs_py_put(d, "output_units", units(r->output_units, p)) ||
              mrs_py_put(d, "fs", PyFloat_FromDouble(r->fs)) ||
              mrs_py_put(d, "decimation", PyLong_FromUnsignedLong(r->q)) ||
              mrs_py_put(d, "window", Py_BuildValue("(dd)", r->window_start, r->window_length)) ||
              mrs_py_put(d, "f0_hz", PyFloat_FromDouble(r->f0)) ||
              mrs_py_put(d, "removed_bands_hz", bands(r->bands, r->n_bands)) ||
              mrs_py_put(d, "signals", mrs_py_doubles_2d(r->signal, m + p, r->n)) ||
              mrs_py_put(d, "summary", mrs_py_str(summary));
    PyMem_Free(removed);
    if (bad) {
        Py_DECREF(d);
        return NULL;
    }
    return d;
}

PyObject *mrs_py_params(const mrs_params *p)
{
    PyObject *d = PyDict_New();
    for (size_t i = 0; d && i < mrs_params_key_count(); i++) {
        char members[MRS_PARAMS_MAX_MEMBERS][MRS_PARAMS_KEY_SIZE];
        size_t n = 0;
        if (mrs_params_members(mrs_params_key_name(i), members, &n, NULL))
            continue;
        for (size_t j = 0; j < n; j++) {
            double v = 0;
            if (!mrs_params_get(p, members[j], &v, NULL) &&
                mrs_py_put(d, members[j], PyFloat_FromDouble(v)))
                Py_CLEAR(d);
        }
    }
    return d;
}

static PyObject *fit_var(const mrs_fit_var *v)
{
    PyObject *mem = PyList_New((Py_ssize_t)v->n_members);
    PyObject *fitted = PyDict_New(), *start = PyDict_New();
    for (size_t j = 0; mem && fitted && start && j < v->n_members; j++) {
        PyList_SET_ITEM(mem, (Py_ssize_t)j, mrs_py_str(v->member[j]));
        if (mrs_py_put(fitted, v->member[j], PyFloat_FromDouble(v->fitted[j])) ||
            mrs_py_put(start, v->member[j], PyFloat_FromDouble(v->start[j])))
            Py_CLEAR(mem);
    }
    if (!mem || !fitted || !start) {
        Py_XDECREF(mem);
        Py_XDECREF(fitted);
        Py_XDECREF(start);
        return NULL;
    }
    return Py_BuildValue("{s:s,s:N,s:N,s:N,s:d,s:d,s:d,s:i}", "key", v->key, "members", mem,
                         "start", start, "fitted", fitted, "factor", v->factor, "lo_factor",
                         v->lo_factor, "hi_factor", v->hi_factor, "at_bound", v->at_bound);
}

PyObject *mrs_py_fit_result(const mrs_fit_result *r, const char *summary)
{
    PyObject *d = PyDict_New(), *vars = PyList_New((Py_ssize_t)r->n_vars);
    for (size_t i = 0; vars && i < r->n_vars; i++) {
        PyObject *v = fit_var(&r->vars[i]);
        if (!v)
            Py_CLEAR(vars);
        else
            PyList_SET_ITEM(vars, (Py_ssize_t)i, v);
    }
    if (!d || !vars) {
        Py_XDECREF(d);
        Py_XDECREF(vars);
        return PyErr_Occurred() ? NULL : PyErr_NoMemory();
    }
    /* used as 0/1 numbers here; mrsusp.fit() makes it boolean */
    double *u = PyMem_Malloc((r->m * r->nf + 1) * sizeof *u);
    for (size_t i = 0; u && i < r->m * r->nf; i++)
        u[i] = r->used[i];
    int bad = !u || mrs_py_put(d, "vars", vars) ||
              mrs_py_put(d, "params", mrs_py_params(&r->fitted)) ||
              mrs_py_put(d, "error_before", PyFloat_FromDouble(r->error_before)) ||
              mrs_py_put(d, "error_after", PyFloat_FromDouble(r->error_after)) ||
              mrs_py_put(d, "error_before_path", mrs_py_doubles(r->error_before_path, r->m)) ||
              mrs_py_put(d, "error_after_path", mrs_py_doubles(r->error_after_path, r->m)) ||
              mrs_py_put(d, "n_bins", PyLong_FromSize_t(r->n_bins)) ||
              mrs_py_put(d, "evaluations", PyLong_FromSize_t(r->evaluations)) ||
              mrs_py_put(d, "failed_evaluations", PyLong_FromSize_t(r->failed_evaluations)) ||
              mrs_py_put(d, "time_s", PyFloat_FromDouble(r->time_s)) ||
              mrs_py_put(d, "stop_reason", mrs_py_str(r->stop_reason)) ||
              mrs_py_put(d, "phase_offset", PyFloat_FromDouble(r->phase_offset)) ||
              mrs_py_put(d, "phase_source", mrs_py_str(r->phase_source)) ||
              mrs_py_put(d, "sim_fs", PyFloat_FromDouble(r->sim_fs)) ||
              mrs_py_put(d, "window", Py_BuildValue("(dd)", r->window_start, r->window_length)) ||
              mrs_py_put(d, "f0_hz", PyFloat_FromDouble(r->f0)) ||
              mrs_py_put(d, "f_hz", mrs_py_doubles(r->f, r->nf)) ||
              mrs_py_put(d, "absH_target", columns(r->absH_target, r->nf, r->m, r->nf)) ||
              mrs_py_put(d, "absH_start", columns(r->absH_start, r->nf, r->m, r->nf)) ||
              mrs_py_put(d, "absH_fitted", columns(r->absH_fitted, r->nf, r->m, r->nf)) ||
              mrs_py_put(d, "used", columns(u, r->nf, r->m, r->nf)) ||
              mrs_py_put(d, "target_source", mrs_py_str(r->target_source)) ||
              mrs_py_put(d, "summary", mrs_py_str(summary));
    PyMem_Free(u);
    if (bad) {
        Py_DECREF(d);
        return PyErr_Occurred() ? NULL : PyErr_NoMemory();
    }
    return d;
}

/* One case of the load study: paths, coherence, validity, resonances. */
static PyObject *load_paths(const mrs_load_paths *pa)
{
    PyObject *d = PyDict_New();
    if (!d)
        return NULL;
    const size_t nf = pa->nf;
    int bad = mrs_py_put(d, "m_s", PyFloat_FromDouble(pa->m_s)) ||
              mrs_py_put(d, "I_sp", PyFloat_FromDouble(pa->I_sp)) ||
              mrs_py_put(d, "I_sr", PyFloat_FromDouble(pa->I_sr)) ||
              mrs_py_put(d, "f_hz", mrs_py_doubles(pa->f, nf)) ||
              mrs_py_put(d, "H", complex_3d(pa->H, nf, 1, 2, 1, 0, nf)) ||
              mrs_py_put(d, "valid", mrs_py_bools(pa->valid, nf)) ||
              mrs_py_put(d, "first_resonance_hz", mrs_py_doubles(pa->first_resonance_hz, 2));
    if (!bad)
        bad = pa->coherence ? mrs_py_put(d, "coherence", mrs_py_doubles(pa->coherence, nf))
                            : PyDict_SetItemString(d, "coherence", Py_None);
    if (bad) {
        Py_DECREF(d);
        return NULL;
    }
    return d;
}

static PyObject *load_compare(const mrs_load_compare *c)
{
    return Py_BuildValue(
        "{s:d,s:d,s:d,s:n,s:N,s:N,s:N,s:N,s:N,s:(ii)}", "m_unloaded", c->m_unloaded, "m_loaded",
        c->m_loaded, "mass_ratio", c->mass_ratio, "n_analysed", (Py_ssize_t)c->n_analysed,
        "magnitude_ratio", mrs_py_doubles(c->magnitude_ratio, 2), "max_abs_phase_change_deg",
        mrs_py_doubles(c->max_abs_phase_change_deg, 2), "max_abs_phase_change_at_hz",
        mrs_py_doubles(c->max_abs_phase_change_at_hz, 2), "loaded_resonance_hz",
        mrs_py_doubles(c->loaded_resonance_hz, 2), "phase_change_at_loaded_resonance_deg",
        mrs_py_doubles(c->phase_change_at_loaded_resonance_deg, 2), "fxlms_condition_met",
        c->fxlms_condition_met[0], c->fxlms_condition_met[1]);
}

/* "experiment" / "linear": [unloaded, loaded...] and the comparisons. */
static int load_source(PyObject *d, const mrs_load_study_result *r, int exp)
{
    PyObject *cases = PyList_New(0), *cmp = PyList_New(0);
    int bad = !cases || !cmp;
    for (size_t c = 0; !bad && c <= r->n_masses; c++) {
        const mrs_load_paths *pa = exp ? (c ? &r->exp_loaded[c - 1] : &r->exp_unloaded)
                                       : (c ? &r->lin_loaded[c - 1] : &r->lin_unloaded);
        PyObject *o = load_paths(pa);
        bad = !o || PyList_Append(cases, o);
        Py_XDECREF(o);
        if (!bad && c) {
            o = load_compare(exp ? &r->exp_cmp[c - 1] : &r->lin_cmp[c - 1]);
            bad = !o || PyList_Append(cmp, o);
            Py_XDECREF(o);
        }
    }
    if (bad) {
        Py_XDECREF(cases);
        Py_XDECREF(cmp);
        return -1;
    }
    return mrs_py_put(d, exp ? "experiment" : "linear", cases) ||
           mrs_py_put(d, exp ? "compare_experiment" : "compare_linear", cmp);
}

PyObject *mrs_py_load_study_result(const mrs_load_study_result *r, const char *summary)
{
    PyObject *d = PyDict_New();
    if (!d)
        return NULL;
    int bad = mrs_py_put(d, "masses", mrs_py_doubles(r->options.masses, r->n_masses)) ||
              load_source(d, r, 0) ||
              mrs_py_put(d, "removed_bands_hz", bands(r->bands, r->n_bands)) ||
              mrs_py_put(d, "f0_hz", PyFloat_FromDouble(r->f0)) ||
              mrs_py_put(d, "summary", mrs_py_str(summary));
    if (!bad && r->has_experiment)
        bad = load_source(d, r, 1);
    if (bad) {
        Py_DECREF(d);
        return NULL;
    }
    return d;
}
