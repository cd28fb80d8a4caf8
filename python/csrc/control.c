/* The control module's entry points (control.h: mrs_control_run) and the
 * secondary-path models (spath.h: mrs_spath_fit, mrs_spath_read,
 * mrs_spath_response). No CLI command has them, so their keyword arguments
 * are the settings structs' own field names (a table below); the library
 * checks every value (mrs_control_run, mrs_spath_fit). */
#include "pymrs.h"

#include <complex.h>
#include <string.h>

/* ---- settings by field name ---------------------------------------------------------- */

typedef enum ftype {
    F_DOUBLE, F_SIZE, F_ULONG, F_UINT, F_BOOL, F_STRING, F_DOUBLES, F_UINTS, F_PAIR,
    F_SCENARIO, F_FREQ, F_INTEGRATOR, F_KIND, F_ORDER
} ftype;

typedef struct field {
    const char *name;
    ftype type;
    int where;          /* which struct of the call (see the callers) */
    size_t off, off2;   /* the field; DOUBLES/UINTS: the count; PAIR, ORDER: the second */
    size_t max;         /* DOUBLES, UINTS: capacity */
} field;

static int as_double(PyObject *v, double *x)
{
    *x = PyFloat_AsDouble(v);
    return (*x == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int as_size(PyObject *v, size_t *x)
{
    *x = PyLong_AsSize_t(v);
    return (*x == (size_t)-1 && PyErr_Occurred()) ? -1 : 0;
}

static int set_list(const field *f, PyObject *v, char *base)
{
    PyObject *seq = PySequence_Fast(v, "a sequence of numbers");
    if (!seq)
        return -1;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(seq);
    if ((size_t)n > f->max) {
        Py_DECREF(seq);
        return PyErr_Format(PyExc_ValueError, "%s: at most %zu values", f->name, f->max), -1;
    }
    int rc = 0;
    for (Py_ssize_t i = 0; !rc && i < n; i++) {
        PyObject *x = PySequence_Fast_GET_ITEM(seq, i);
        if (f->type == F_DOUBLES) {
            rc = as_double(x, (double *)(void *)(base + f->off) + i);
        } else {
            size_t u = 0;
            rc = as_size(x, &u);
            ((unsigned *)(void *)(base + f->off))[i] = (unsigned)u;
        }
    }
    *(size_t *)(void *)(base + f->off2) = (size_t)n;
    Py_DECREF(seq);
    return rc;
}

/* A word of the library's (scenario, frequency source, integrator, kind). */
static int set_word(const field *f, const char *w, char *base)
{
    mrs_error e;
    mrs_error_clear(&e);
    void *dst = base + f->off;
    switch (f->type) {
    case F_SCENARIO:
        return mrs_scenario_parse(w, dst, &e) ? (mrs_py_raise(&e, NULL, NULL), -1) : 0;
    case F_FREQ:
        if (strcmp(w, "exciter") && strcmp(w, "track"))
            return PyErr_Format(PyExc_ValueError, "%s: 'exciter' or 'track'", f->name), -1;
        *(mrs_fxlms_frequency *)dst = w[0] == 'e' ? MRS_FXLMS_FREQ_EXCITER : MRS_FXLMS_FREQ_TRACK;
        return 0;
    case F_INTEGRATOR: {
        const mrs_integrator_type *t = mrs_integrator_lookup(w);
        if (!t)
            return PyErr_Format(PyExc_ValueError, "%s: 'fast' or 'rkf45'", f->name), -1;
        *(const mrs_integrator_type **)dst = t;
        return 0;
    }
    case F_KIND:
        if (strcmp(w, "iir") && strcmp(w, "fir"))
            return PyErr_Format(PyExc_ValueError, "%s: 'iir' or 'fir'", f->name), -1;
        *(mrs_spath_kind *)dst = w[0] == 'i' ? MRS_SPATH_IIR : MRS_SPATH_FIR;
        return 0;
    default: return -1;
    }
}

static int set_field(const field *f, PyObject *v, char *base)
{
    void *dst = base + f->off;
    size_t u = 0;
    switch (f->type) {
    case F_DOUBLE: return as_double(v, dst);
    case F_SIZE: return as_size(v, dst);
    case F_ULONG: return as_size(v, &u) ? -1 : (*(unsigned long *)dst = (unsigned long)u, 0);
    case F_UINT: return as_size(v, &u) ? -1 : (*(unsigned *)dst = (unsigned)u, 0);
    case F_BOOL: {
        int t = PyObject_IsTrue(v);
        return t < 0 ? -1 : (*(int *)dst = t, 0);
    }
    case F_STRING: {
        const char *s = PyUnicode_AsUTF8(v);
        return s ? (*(const char **)dst = s, 0) : -1; /* lives as long as the kwargs */
    }
    case F_DOUBLES:
    case F_UINTS: return set_list(f, v, base);
    case F_PAIR:
    case F_ORDER: {
        PyObject *seq = PySequence_Fast(v, "a pair");
        if (!seq)
            return -1;
        int rc = PySequence_Fast_GET_SIZE(seq) == 2 ? 0 : -1;
        if (rc)
            PyErr_Format(PyExc_ValueError, "%s: two values", f->name);
        if (!rc && f->type == F_PAIR)
            rc = as_double(PySequence_Fast_GET_ITEM(seq, 0), dst) ||
                 as_double(PySequence_Fast_GET_ITEM(seq, 1), (void *)(base + f->off2));
        else if (!rc)
            rc = as_size(PySequence_Fast_GET_ITEM(seq, 0), dst) ||
                 as_size(PySequence_Fast_GET_ITEM(seq, 1), (void *)(base + f->off2));
        Py_DECREF(seq);
        return rc;
    }
    default: {
        const char *w = PyUnicode_Check(v) ? PyUnicode_AsUTF8(v) : NULL;
        return w ? set_word(f, w, base) : (PyErr_Format(PyExc_TypeError, "%s: a name", f->name), -1);
    }
    }
}

/* Every keyword of @p kwargs that @p table names (into bases[where]);
 * the names in @p others are left to the caller; anything else is a
 * TypeError naming it. */
static int set_fields(const field *table, char *const *bases, PyObject *kwargs,
                      const char *const *others, const char *fn)
{
    PyObject *k, *v;
    Py_ssize_t pos = 0;
    while (kwargs && PyDict_Next(kwargs, &pos, &k, &v)) {
        const char *name = PyUnicode_AsUTF8(k);
        if (!name)
            return -1;
        int found = 0;
        for (size_t i = 0; others && others[i] && !found; i++)
            found = strcmp(others[i], name) == 0;
        for (const field *f = table; !found && f->name; f++)
            if (strcmp(f->name, name) == 0) {
                found = 1;
                if (v != Py_None && set_field(f, v, bases[f->where])) {
                    if (!PyErr_ExceptionMatches(mrs_py_error) &&
                        PyErr_ExceptionMatches(PyExc_Exception)) {
                        PyObject *t, *val, *tb;
                        PyErr_Fetch(&t, &val, &tb);
                        PyErr_Format(PyExc_TypeError, "%s: %S", name, val ? val : Py_None);
                        Py_XDECREF(t);
                        Py_XDECREF(val);
                        Py_XDECREF(tb);
                    }
                    return -1;
                }
            }
        if (!found)
            return PyErr_Format(PyExc_TypeError, "%s() got an unexpected keyword argument '%s'",
                                fn, name),
                   -1;
    }
    return 0;
}

/* ---- models ---------------------------------------------------------------------------- */

static PyObject *complex_1d(const double complex *z, size_t n)
{
    npy_intp dims[1] = {(npy_intp)n};
    PyObject *a = PyArray_SimpleNew(1, dims, NPY_CDOUBLE);
    if (a && n)
        memcpy(PyArray_DATA((PyArrayObject *)a), z, n * sizeof *z);
    return a;
}

PyObject *mrs_py_spath_info(const mrs_spath_model *m)
{
    double modes[2 * MRS_SPATH_MAX_ORDER];
    for (size_t i = 0; i < m->n_modes; i++) {
        modes[2 * i] = m->modes[i].f_n;
        modes[2 * i + 1] = m->modes[i].zeta;
    }
    return Py_BuildValue(
        "{s:s,s:s,s:d,s:I,s:N,s:N,s:N,s:N,s:N,s:d,s:N,s:d,s:d,s:(dd),s:d,s:d,s:d,s:d,s:d,s:O,"
        "s:O,s:I}",
        "name", m->name, "kind", m->kind == MRS_SPATH_IIR ? "iir" : "fir", "fs", m->fs, "delay",
        m->delay, "b", mrs_py_doubles(m->b, m->nb + 1), "a", mrs_py_doubles(m->a, m->na + 1),
        "sos", mrs_py_doubles_2d(&m->sos[0][0], m->nsos, 6), "poles",
        complex_1d(m->poles, m->n_poles), "zeros", complex_1d(m->zeros, m->n_zeros), "gain",
        m->gain, "modes", mrs_py_doubles_2d(modes, m->n_modes, 2), "first_resonance_hz",
        m->first_resonance_hz, "first_resonance_zeta", m->first_resonance_zeta, "band",
        m->band_lo, m->band_hi, "max_phase_error_deg", m->max_phase_error_deg,
        "max_magnitude_error_db", m->max_magnitude_error_db, "rms_phase_error_deg",
        m->rms_phase_error_deg, "rms_magnitude_error_db", m->rms_magnitude_error_db,
        "max_phase_error_all_deg", m->max_phase_error_all_deg, "criterion_met",
        m->criterion_met ? Py_True : Py_False, "fxlms_condition_met",
        m->fxlms_condition_met ? Py_True : Py_False, "n_stabilised", m->n_stabilised);
}

static PyObject *model_pair(const mrs_spath_model *m)
{
    PyObject *raw = PyBytes_FromStringAndSize((const char *)m, (Py_ssize_t)sizeof *m);
    return raw ? Py_BuildValue("(NN)", raw, mrs_py_spath_info(m)) : NULL;
}

/* The model in @p raw (bytes of a model, as model_pair made them). */
static const mrs_spath_model *raw_model(PyObject *raw)
{
    if (!PyBytes_Check(raw) || PyBytes_GET_SIZE(raw) != (Py_ssize_t)sizeof(mrs_spath_model))
        return PyErr_SetString(PyExc_TypeError, "not a path model (mrsusp.SPathModel)"), NULL;
    return (const mrs_spath_model *)(const void *)PyBytes_AS_STRING(raw);
}

static PyObject *errors_dict(const mrs_spath_errors *e)
{
    return Py_BuildValue("{s:N,s:N,s:N,s:N,s:N,s:N,s:N,s:d,s:d,s:O}", "f_hz",
                         mrs_py_doubles(e->f, e->n), "H_ref", complex_1d(e->H_ref, e->n),
                         "H_model", complex_1d(e->H_model, e->n), "magnitude_error_db",
                         mrs_py_doubles(e->magnitude_error_db, e->n), "phase_error_deg",
                         mrs_py_doubles(e->phase_error_deg, e->n), "used",
                         mrs_py_bools(e->used, e->n), "criterion",
                         mrs_py_bools(e->criterion, e->n), "max_phase_error_deg",
                         e->max_phase_error_deg, "max_magnitude_error_db",
                         e->max_magnitude_error_db, "fxlms_condition_met",
                         e->fxlms_condition_met ? Py_True : Py_False);
}

static PyObject *report_dict(const mrs_spath_fit_report *r)
{
    PyObject *trials = PyList_New((Py_ssize_t)r->n_trials);
    for (size_t i = 0; trials && i < r->n_trials; i++) {
        const mrs_spath_trial *t = &r->trials[i];
        PyObject *o = Py_BuildValue("{s:n,s:n,s:I,s:i,s:d,s:d,s:d,s:O}", "na", (Py_ssize_t)t->na,
                                    "nb", (Py_ssize_t)t->nb, "delay", t->delay, "status",
                                    (int)t->status, "max_phase_error_deg", t->max_phase_error_deg,
                                    "max_magnitude_error_db", t->max_magnitude_error_db, "score",
                                    t->score, "criterion_met",
                                    t->criterion_met ? Py_True : Py_False);
        if (!o)
            Py_CLEAR(trials);
        else
            PyList_SET_ITEM(trials, (Py_ssize_t)i, o);
    }
    if (!trials)
        return NULL;
    return Py_BuildValue("{s:N,s:n,s:I,s:O,s:d,s:d,s:d,s:N}", "errors", errors_dict(&r->errors),
                         "n_fit_bins", (Py_ssize_t)r->n_fit_bins, "iterations", r->iterations,
                         "converged", r->converged ? Py_True : Py_False, "cond", r->cond,
                         "cond_monomial", r->cond_monomial, "relative_rms_error",
                         r->relative_rms_error, "trials", trials);
}

#define SP(f) offsetof(mrs_spath_options, f)
static const field SPATH_FIELDS[] = {
    {"name", F_STRING, 0, SP(name), 0, 0},
    {"kind", F_KIND, 0, SP(kind), 0, 0},
    {"fs", F_DOUBLE, 0, SP(fs), 0, 0},
    {"band", F_PAIR, 0, SP(band_lo), SP(band_hi), 0},
    {"auto_order", F_BOOL, 0, SP(auto_order), 0, 0},
    {"order", F_ORDER, 0, SP(na), SP(nb), 0},
    {"n_max", F_SIZE, 0, SP(n_max), 0, 0},
    {"delay", F_UINT, 0, SP(delay), 0, 0},
    {"delay_search", F_BOOL, 0, SP(delay_search), 0, 0},
    {"delay_max", F_UINT, 0, SP(delay_max), 0, 0},
    {"max_iterations", F_UINT, 0, SP(max_iterations), 0, 0},
    {"tolerance", F_DOUBLE, 0, SP(tolerance), 0, 0},
    {"r_max", F_DOUBLE, 0, SP(r_max), 0, 0},
    {"max_phase_error_deg", F_DOUBLE, 0, SP(max_phase_error_deg), 0, 0},
    {"max_magnitude_error_db", F_DOUBLE, 0, SP(max_magnitude_error_db), 0, 0},
    {"coherence_min", F_DOUBLE, 0, SP(coherence_min), 0, 0},
    {"coherence_weighting", F_BOOL, 0, SP(coherence_weighting), 0, 0},
    {"taps", F_SIZE, 0, SP(taps), 0, 0},
    {"fir_lambda", F_DOUBLE, 0, SP(fir_lambda), 0, 0},
    {"resonance_zeta_max", F_DOUBLE, 0, SP(resonance_zeta_max), 0, 0},
    {NULL, F_DOUBLE, 0, 0, 0, 0}};

/* An optional 1-D array of @p type and length @p n (None: NULL). */
static PyArrayObject *array_arg(PyObject *o, int type, size_t n, const char *name)
{
    if (!o || o == Py_None)
        return NULL;
    PyArrayObject *a = (PyArrayObject *)PyArray_FROMANY(o, type, 1, 1,
                                                        NPY_ARRAY_IN_ARRAY | NPY_ARRAY_FORCECAST);
    if (a && n != (size_t)-1 && (size_t)PyArray_DIM(a, 0) != n) {
        PyErr_Format(PyExc_ValueError, "%s: %zu values for %zu frequencies", name,
                     (size_t)PyArray_DIM(a, 0), n);
        Py_CLEAR(a);
    }
    return a;
}

PyObject *mrs_py_spath_fit(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    PyObject *fo, *ho, *uo = Py_None, *co = Py_None, *wo = NULL;
    if (!PyArg_ParseTuple(args, "OO|OO", &fo, &ho, &uo, &co))
        return NULL;
    mrs_spath_options o;
    mrs_spath_options_default(&o);
    char *bases[1] = {(char *)&o};
    static const char *const others[] = {"weights", NULL};
    if (set_fields(SPATH_FIELDS, bases, kwargs, others, "spath_fit"))
        return NULL;
    if (kwargs && PyDict_GetItemString(kwargs, "order"))
        o.auto_order = 0;
    PyArrayObject *f = array_arg(fo, NPY_DOUBLE, (size_t)-1, "f_hz");
    size_t n = f ? (size_t)PyArray_DIM(f, 0) : 0;
    PyArrayObject *h = f ? array_arg(ho, NPY_CDOUBLE, n, "H") : NULL;
    PyArrayObject *u = h ? array_arg(uo, NPY_UBYTE, n, "use") : NULL;
    PyArrayObject *c = h && !PyErr_Occurred() ? array_arg(co, NPY_DOUBLE, n, "coherence") : NULL;
    wo = kwargs ? PyDict_GetItemString(kwargs, "weights") : NULL;
    PyArrayObject *w = h && !PyErr_Occurred() ? array_arg(wo, NPY_DOUBLE, n, "weights") : NULL;
    PyObject *r = NULL;
    if (!PyErr_Occurred() && f && h) {
        o.weights = w ? PyArray_DATA(w) : NULL;
        mrs_spath_model m;
        mrs_spath_fit_report rep;
        mrs_error e;
        mrs_error_clear(&e);
        mrs_status st;
        const double *fd = PyArray_DATA(f), *cd = c ? PyArray_DATA(c) : NULL;
        const double complex *hd = PyArray_DATA(h);
        const unsigned char *ud = u ? PyArray_DATA(u) : NULL;
        Py_BEGIN_ALLOW_THREADS
        st = mrs_spath_fit(fd, hd, ud, cd, n, &o, &m, &rep, &e);
        Py_END_ALLOW_THREADS
        if (st) {
            mrs_py_raise(&e, NULL, NULL);
        } else {
            PyObject *pair = model_pair(&m), *rd = report_dict(&rep);
            r = pair && rd ? Py_BuildValue("(OO)", pair, rd) : NULL;
            Py_XDECREF(pair);
            Py_XDECREF(rd);
        }
        mrs_spath_fit_report_free(&rep);
    }
    Py_XDECREF(f);
    Py_XDECREF(h);
    Py_XDECREF(u);
    Py_XDECREF(c);
    Py_XDECREF(w);
    return r;
}

PyObject *mrs_py_spath_read(PyObject *self, PyObject *args)
{
    (void)self;
    const char *path, *name = NULL;
    if (!PyArg_ParseTuple(args, "s|z", &path, &name))
        return NULL;
    mrs_spath_model m;
    mrs_error e;
    mrs_error_clear(&e);
    if (mrs_spath_read(path, name, &m, &e))
        return mrs_py_raise(&e, NULL, NULL);
    return model_pair(&m);
}

PyObject *mrs_py_spath_response(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *raw, *fo;
    if (!PyArg_ParseTuple(args, "OO", &raw, &fo))
        return NULL;
    const mrs_spath_model *m = raw_model(raw);
    PyArrayObject *f = m ? array_arg(fo, NPY_DOUBLE, (size_t)-1, "f_hz") : NULL;
    if (!f)
        return NULL;
    npy_intp dims[1] = {PyArray_DIM(f, 0)};
    PyObject *h = PyArray_SimpleNew(1, dims, NPY_CDOUBLE);
    if (h)
        mrs_spath_response(m, PyArray_DATA(f), (size_t)dims[0], PyArray_DATA((PyArrayObject *)h));
    Py_DECREF(f);
    return h;
}

/* ---- closed loop ---------------------------------------------------------------------- */

enum { W_SCENARIO, W_SIM, W_CONTROLLER, W_LOOP };
#define SC(f) offsetof(mrs_control_scenario, f)
#define SIM(f) offsetof(mrs_sim_config, f)
#define CC(f) offsetof(mrs_controller_config, f)
#define LO(f) offsetof(mrs_control_loop_options, f)
static const field CONTROL_FIELDS[] = {
    {"scenario", F_SCENARIO, W_SCENARIO, SC(kind), 0, 0},
    {"duration", F_DOUBLE, W_SCENARIO, SC(duration), 0, 0},
    {"sweep_f0", F_DOUBLE, W_SCENARIO, SC(sweep_f0), 0, 0},
    {"sweep_f1", F_DOUBLE, W_SCENARIO, SC(sweep_f1), 0, 0},
    {"tones", F_DOUBLES, W_SCENARIO, SC(tones), SC(n_tones), MRS_SCENARIO_MAX_TONES},
    {"road_rms", F_DOUBLE, W_SCENARIO, SC(road_rms), 0, 0},
    {"road_band", F_PAIR, W_SCENARIO, SC(road_band), SC(road_band) + sizeof(double), 0},
    {"seed", F_ULONG, W_SCENARIO, SC(seed), 0, 0},
    {"plant_fs", F_DOUBLE, W_SIM, SIM(fs), 0, 0},
    {"integrator", F_INTEGRATOR, W_SIM, SIM(integrator), 0, 0},
    {"substeps", F_UINT, W_SIM, SIM(substeps), 0, 0},
    {"f_hold", F_DOUBLE, W_SIM, SIM(f_hold), 0, 0},
    {"hold_ramp", F_DOUBLE, W_SIM, SIM(t_hold_ramp), 0, 0},
    {"sync_dip", F_DOUBLE, W_SIM, SIM(sync_dip), 0, 0},
    {"sync_duration", F_DOUBLE, W_SIM, SIM(sync_duration), 0, 0},
    {"sync_period", F_DOUBLE, W_SIM, SIM(sync_period), 0, 0},
    {"settle", F_DOUBLE, W_SIM, SIM(settle_time), 0, 0},
    {"fs", F_DOUBLE, W_CONTROLLER, CC(fs), 0, 0},
    {"i_min", F_DOUBLE, W_CONTROLLER, CC(i_min), 0, 0},
    {"i_max", F_DOUBLE, W_CONTROLLER, CC(i_max), 0, 0},
    {"ideal_states", F_BOOL, W_CONTROLLER, CC(ideal_states), 0, 0},
    {"v_body_hp_hz", F_DOUBLE, W_CONTROLLER, CC(v_body_hp_hz), 0, 0},
    {"v_sa_lp_hz", F_DOUBLE, W_CONTROLLER, CC(v_sa_lp_hz), 0, 0},
    {"i_passive", F_DOUBLE, W_CONTROLLER, CC(i_passive), 0, 0},
    {"c_sky", F_DOUBLE, W_CONTROLLER, CC(c_sky), 0, 0},
    {"c_ground", F_DOUBLE, W_CONTROLLER, CC(c_ground), 0, 0},
    {"harmonics", F_UINTS, W_CONTROLLER, CC(harmonics), CC(n_harmonics), MRS_FXLMS_MAX_HARMONICS},
    {"freq_source", F_FREQ, W_CONTROLLER, CC(freq_source), 0, 0},
    {"mu", F_DOUBLE, W_CONTROLLER, CC(mu), 0, 0},
    {"leakage", F_DOUBLE, W_CONTROLLER, CC(leakage), 0, 0},
    {"F_max", F_DOUBLE, W_CONTROLLER, CC(F_max), 0, 0},
    {"taps", F_SIZE, W_CONTROLLER, CC(taps), 0, 0},
    {"ref_gain", F_DOUBLE, W_CONTROLLER, CC(ref_gain), 0, 0},
    {"active", F_BOOL, W_CONTROLLER, CC(active), 0, 0},
    {"tau_driver", F_DOUBLE, W_LOOP, LO(tau_driver), 0, 0},
    {"i_rear", F_DOUBLE, W_LOOP, LO(i_rear), 0, 0},
    {"eval_start", F_DOUBLE, W_LOOP, LO(eval_start), 0, 0},
    {"running_window", F_DOUBLE, W_LOOP, LO(running_window), 0, 0},
    {"record", F_BOOL, W_LOOP, LO(record), 0, 0},
    {NULL, F_DOUBLE, 0, 0, 0, 0}};

/* params/set (the plant) and design_params/design_set (the controller's
 * model), each as --params/--set of `mrsusp params`. */
static int model_of(PyObject *kwargs, const char *files, const char *sets, mrs_params *p)
{
    PyObject *kw = PyDict_New();
    if (!kw)
        return -1;
    PyObject *f = kwargs ? PyDict_GetItemString(kwargs, files) : NULL;
    PyObject *s = kwargs ? PyDict_GetItemString(kwargs, sets) : NULL;
    if ((f && PyDict_SetItemString(kw, "params", f)) || (s && PyDict_SetItemString(kw, "set", s))) {
        Py_DECREF(kw);
        return -1;
    }
    mb_call c;
    mrs_error e;
    mrs_error_clear(&e);
    int rc = mb_start(&c, &CLI_SIMULATE, &e) ? (mrs_py_raise(&e, NULL, NULL), -1) : 0;
    if (!rc)
        rc = mrs_py_give(&c, kw, NULL);
    if (!rc && mb_apply(&c, NULL, &e))
        rc = (mrs_py_raise(&e, &c, NULL), -1);
    const cli_model_opts *mo = rc ? NULL : mb_group(&c, CLI_MODEL_ROWS);
    if (mo && cli_model_params(mo, p, &e)) {
        mrs_error_prefix(&e, "%s/%s: ", files, sets);
        rc = (mrs_py_raise(&e, &c, NULL), -1);
    }
    if (!rc && !f && !s)
        mrs_params_default(p);
    mb_end(&c);
    Py_DECREF(kw);
    return rc;
}

static int set_paths(PyObject *paths, mrs_controller_config *cc)
{
    if (!paths || paths == Py_None)
        return 0;
    PyObject *seq = PySequence_Fast(paths, "paths: two path models (right, left)");
    if (!seq)
        return -1;
    int rc = PySequence_Fast_GET_SIZE(seq) == 2 ? 0 : -1;
    if (rc)
        PyErr_SetString(PyExc_ValueError, "paths: two path models (right, left)");
    for (Py_ssize_t i = 0; !rc && i < 2; i++) {
        PyObject *it = PySequence_Fast_GET_ITEM(seq, i);
        PyObject *raw = PyObject_HasAttrString(it, "raw") ? PyObject_GetAttrString(it, "raw")
                                                          : (Py_INCREF(it), it);
        const mrs_spath_model *m = raw ? raw_model(raw) : NULL;
        if (m)
            cc->path[i] = *m;
        else
            rc = -1;
        Py_XDECREF(raw);
    }
    Py_DECREF(seq);
    return rc;
}

static PyObject *metrics_dict(const mrs_control_metrics *m)
{
    return Py_BuildValue(
        "{s:d,s:d,s:d,s:d,s:d,s:(dd),s:d,s:d,s:d,s:O,s:n,s:n}", "rms_a_sf", m->rms_a_sf,
        "rms_a_sf_wk", m->rms_a_sf_wk, "harmonic_a_sf", m->harmonic_a_sf, "rms_deflection_fr",
        m->rms_deflection_fr, "rms_tire_force_fr", m->rms_tire_force_fr, "i_mean", m->i_mean[0],
        m->i_mean[1], "i_min", m->i_min, "i_max", m->i_max, "convergence_time",
        m->convergence_time, "converged", m->converged ? Py_True : Py_False, "energy_requests",
        (Py_ssize_t)m->energy_requests, "energy_violations", (Py_ssize_t)m->energy_violations);
}

static PyObject *run_result(mrs_control_run_result *r)
{
    PyObject *rec = NULL;
    if (r->rec) {
        rec = mrs_py_from_recording(r->rec);
        r->rec = NULL; /* now the recording's arrays own it */
        if (!rec)
            return NULL;
    } else {
        Py_INCREF(Py_None);
        rec = Py_None;
    }
    return Py_BuildValue("{s:s,s:N,s:N,s:N,s:d,s:N}", "controller", r->name, "metrics",
                         metrics_dict(&r->metrics), "recording", rec, "running_rms",
                         mrs_py_doubles(r->running_rms, r->n_running), "running_dt",
                         r->running_dt, "weights",
                         mrs_py_doubles_2d(r->weights, r->n_snapshots, r->n_weights));
}

PyObject *mrs_py_control_run(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    const char *name;
    if (!PyArg_ParseTuple(args, "s", &name))
        return NULL;
    const mrs_controller_type *type = mrs_controller_lookup(name);
    if (!type)
        return PyErr_Format(mrs_py_error, "controller '%s': one of %S", name,
                            mrs_py_controllers(NULL, NULL));
    mrs_control_scenario sc;
    mrs_controller_config cc;
    mrs_control_loop_options lo;
    mrs_control_scenario_default(&sc);
    mrs_controller_config_default(&cc);
    mrs_control_loop_options_default(&lo);
    char *bases[4] = {(char *)&sc, (char *)&sc.sim, (char *)&cc, (char *)&lo};
    static const char *const others[] = {"params",      "set",   "design_params",
                                         "design_set",  "paths", "progress", NULL};
    mrs_params plant;
    if (set_fields(CONTROL_FIELDS, bases, kwargs, others, "control_run") ||
        model_of(kwargs, "params", "set", &plant) ||
        model_of(kwargs, "design_params", "design_set", &cc.params) ||
        set_paths(kwargs ? PyDict_GetItemString(kwargs, "paths") : NULL, &cc))
        return NULL;
    mrs_py_hooks h;
    mrs_py_hooks_init(&h, kwargs ? PyDict_GetItemString(kwargs, "progress") : NULL);
    lo.progress = h.hooks.progress;
    mrs_control_run_result res;
    memset(&res, 0, sizeof res);
    mrs_error e;
    mrs_error_clear(&e);
    mrs_status st;
    Py_BEGIN_ALLOW_THREADS
    st = mrs_control_run(&plant, &sc, type, &cc, &lo, &res, &e);
    Py_END_ALLOW_THREADS
    PyObject *r = st ? mrs_py_raise(&e, NULL, &h) : run_result(&res);
    mrs_py_hooks_clear(&h);
    mrs_control_run_result_free(&res);
    return r;
}

PyObject *mrs_py_controllers(PyObject *self, PyObject *args)
{
    (void)self;
    (void)args;
    const size_t n = mrs_controller_type_count();
    PyObject *l = PyList_New((Py_ssize_t)n);
    for (size_t i = 0; l && i < n; i++)
        PyList_SET_ITEM(l, (Py_ssize_t)i,
                        mrs_py_str(mrs_controller_type_name(mrs_controller_type_at(i))));
    return l;
}
