/* mrsusp._mrsusp: errors, progress and Ctrl-C, keyword arguments, recordings,
 * and the functions that run the CLI's commands (bind.h). */
#define MRS_PY_MAIN
#include "pymrs.h"

#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"
#include "mrsusp/version.h"

PyObject *mrs_py_error = NULL;

/* ---- errors ------------------------------------------------------------------- */

static const char *status_name(mrs_status s)
{
    static const char *const names[MRS_STATUS_COUNT] = {
        "OK",      "EINVAL",    "ENOMEM",       "EIO",      "EFORMAT",
        "ERANGE",  "ENOTFOUND", "ENUMERIC",     "ESINGULAR", "ESHORT",
        "EINTERRUPTED", "ENOCONV", "EUNSUPPORTED", "EEXIST"};
    return (unsigned)s < MRS_STATUS_COUNT ? names[s] : "EUNKNOWN";
}

PyObject *mrs_py_raise(const mrs_error *err, const mb_call *c, mrs_py_hooks *hooks)
{
    if (hooks && hooks->exc_type) { /* the callback's own exception (KeyboardInterrupt...) */
        PyErr_Restore(hooks->exc_type, hooks->exc_value, hooks->exc_tb);
        hooks->exc_type = hooks->exc_value = hooks->exc_tb = NULL;
        return NULL;
    }
    /* MRS_EINTERRUPTED without an exception: progress answered true; an
     * mrsusp.Error like any other stop (Ctrl-C raised KeyboardInterrupt
     * above). */
    char msg[2 * MRS_ERROR_MSG_SIZE];
    mb_names(c, "out", err->msg[0] ? err->msg : mrs_strerror(err->code), msg, sizeof msg);
    PyObject *e = PyObject_CallFunction(mrs_py_error, "s", msg);
    PyObject *st = e ? PyUnicode_FromString(status_name(err->code)) : NULL;
    if (st && PyObject_SetAttrString(e, "status", st) == 0)
        PyErr_SetObject(mrs_py_error, e);
    Py_XDECREF(st);
    Py_XDECREF(e);
    return NULL;
}

/* ---- progress and Ctrl-C --------------------------------------------------------- */

static int on_progress(const mrs_progress_info *info, void *user)
{
    mrs_py_hooks *h = user;
    PyGILState_STATE g = PyGILState_Ensure();
    int stop = h->exc_type != NULL;
    if (!stop && PyErr_CheckSignals() < 0)
        stop = 1;
    if (!stop && h->callable) {
        PyObject *r = PyObject_CallFunction(h->callable, "ds", info->fraction, info->stage);
        if (!r)
            stop = 1;
        else if (PyObject_IsTrue(r) == 1)
            stop = 1; /* a true answer stops, as in the C API */
        Py_XDECREF(r);
    }
    if (stop && PyErr_Occurred() && !h->exc_type)
        PyErr_Fetch(&h->exc_type, &h->exc_value, &h->exc_tb);
    PyGILState_Release(g);
    return stop;
}

void mrs_py_hooks_init(mrs_py_hooks *h, PyObject *callable)
{
    memset(h, 0, sizeof *h);
    h->hooks.progress.fn = on_progress;
    h->hooks.progress.user = h;
    h->callable = callable && callable != Py_None ? callable : NULL;
}

void mrs_py_hooks_clear(mrs_py_hooks *h)
{
    Py_CLEAR(h->exc_type);
    Py_CLEAR(h->exc_value);
    Py_CLEAR(h->exc_tb);
}

/* ---- keyword arguments as options ------------------------------------------------ */

/* A number or a word as an option argument (numbers with every digit:
 * repr of a float reads back as the same double). New reference or NULL. */
static PyObject *arg_text(PyObject *v)
{
    if (PyUnicode_Check(v)) {
        Py_INCREF(v);
        return v;
    }
    if (PyObject_HasAttrString(v, "__fspath__")) { /* pathlib paths */
        PyObject *s = PyOS_FSPath(v);
        if (s && PyBytes_Check(s)) {
            PyObject *u = PyUnicode_DecodeFSDefaultAndSize(PyBytes_AS_STRING(s),
                                                           PyBytes_GET_SIZE(s));
            Py_DECREF(s);
            return u;
        }
        return s;
    }
    if (PyBool_Check(v))
        return PyErr_Format(PyExc_TypeError, "a value, not %R", v), NULL;
    if (PyFloat_Check(v) || PyLong_Check(v) || PyNumber_Check(v)) {
        if (PyLong_Check(v) || PyIndex_Check(v))
            return PyObject_Str(v);
        double x = PyFloat_AsDouble(v);
        if (x == -1.0 && PyErr_Occurred())
            return NULL;
        char *s = PyOS_double_to_string(x, 'r', 0, 0, NULL);
        if (!s)
            return PyErr_NoMemory();
        PyObject *r = PyUnicode_FromString(s);
        PyMem_Free(s);
        return r;
    }
    return PyErr_Format(PyExc_TypeError, "%R is not a number or a string", v), NULL;
}

/* The elements of @p v joined with @p sep (a string stays as it is). */
static PyObject *joined(PyObject *v, const char *sep)
{
    if (PyUnicode_Check(v) || !PySequence_Check(v))
        return arg_text(v);
    PyObject *seq = PySequence_Fast(v, "a sequence");
    if (!seq)
        return NULL;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(seq);
    PyObject *parts = PyList_New(n);
    for (Py_ssize_t i = 0; parts && i < n; i++) {
        PyObject *t = arg_text(PySequence_Fast_GET_ITEM(seq, i));
        if (!t)
            Py_CLEAR(parts);
        else
            PyList_SET_ITEM(parts, i, t);
    }
    Py_DECREF(seq);
    if (!parts)
        return NULL;
    PyObject *s = PyUnicode_FromString(sep);
    PyObject *r = s ? PyUnicode_Join(s, parts) : NULL;
    Py_XDECREF(s);
    Py_DECREF(parts);
    return r;
}

static int give_text(mb_call *c, const char *name, PyObject *text)
{
    if (!text)
        return -1;
    const char *a = PyUnicode_AsUTF8(text);
    mrs_error e;
    mrs_error_clear(&e);
    int rc = 0;
    if (!a || mb_give(c, name, a, &e)) {
        if (a)
            mrs_py_raise(&e, c, NULL);
        rc = -1;
    }
    Py_DECREF(text);
    return rc;
}

/* One option per element (REPEATED). A mapping
 * gives "key=value" each, its values joined with ','. */
static int give_each(mb_call *c, const char *name, PyObject *v)
{
    if (PyDict_Check(v)) {
        PyObject *k, *x;
        Py_ssize_t pos = 0;
        while (PyDict_Next(v, &pos, &k, &x)) {
            PyObject *val = joined(x, ",");
            PyObject *t = val ? PyUnicode_FromFormat("%S=%U", k, val) : NULL;
            Py_XDECREF(val);
            if (give_text(c, name, t))
                return -1;
        }
        return 0;
    }
    if (PyUnicode_Check(v) || !PySequence_Check(v))
        return give_text(c, name, arg_text(v));
    PyObject *seq = PySequence_Fast(v, "a sequence");
    if (!seq)
        return -1;
    int rc = 0;
    for (Py_ssize_t i = 0; !rc && i < PySequence_Fast_GET_SIZE(seq); i++)
        rc = give_text(c, name, arg_text(PySequence_Fast_GET_ITEM(seq, i)));
    Py_DECREF(seq);
    return rc;
}

/* Several values (a list, a tuple, an array of one or more dimensions), not
 * one: what only list and repeatable options take. */
static int is_several(PyObject *v)
{
    if (PyUnicode_Check(v) || PyBytes_Check(v))
        return 0;
    if (PyArray_Check(v))
        return PyArray_NDIM((PyArrayObject *)v) > 0;
    return PySequence_Check(v) || PyAnySet_Check(v) || PyDict_Check(v);
}

/* A flag's value: True or False (a number, a numpy bool), not a string or a
 * list. 1, 0, or -1 with the TypeError set (naming @p name). */
static int flag_value(PyObject *v, const char *name)
{
    if (is_several(v) || PyUnicode_Check(v) || PyBytes_Check(v))
        return PyErr_Format(PyExc_TypeError, "%s: a flag takes True or False, not %R", name, v),
               -1;
    return PyObject_IsTrue(v);
}

int mrs_py_give(mb_call *c, PyObject *kwargs, const char *const *skip)
{
    if (!kwargs)
        return 0;
    PyObject *k, *v;
    Py_ssize_t pos = 0;
    while (PyDict_Next(kwargs, &pos, &k, &v)) {
        const char *name = PyUnicode_AsUTF8(k);
        if (!name)
            return -1;
        int skipped = 0;
        for (size_t i = 0; skip && skip[i] && !skipped; i++)
            skipped = strcmp(skip[i], name) == 0;
        if (skipped || v == Py_None)
            continue;
        const cli_opt *o = mb_find(c, name);
        if (!o) {
            mrs_error e;
            mb_give(c, name, "", &e); /* the message naming the option */
            mrs_py_raise(&e, NULL, NULL);
            return -1;
        }
        int rc = 0;
        switch (mb_form_of(o)) {
        case MB_FLAG: {
            int t = flag_value(v, name);
            if (t < 0)
                return -1;
            if (t) {
                mrs_error e;
                if (mb_give(c, name, NULL, &e)) {
                    mrs_py_raise(&e, c, NULL);
                    return -1;
                }
            }
            break;
        }
        case MB_JOINED: rc = give_text(c, name, joined(v, ",")); break;
        case MB_REPEATED: rc = give_each(c, name, v); break;
        case MB_VALUE: /* one value: the CLI would take a list's last one */
            if (is_several(v))
                return PyErr_Format(PyExc_TypeError,
                                    "%s: takes one value (a number or a string), not %.200R",
                                    name, v),
                       -1;
            rc = give_text(c, name, arg_text(v));
            break;
        }
        if (rc) {
            if (PyErr_ExceptionMatches(PyExc_TypeError)) {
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
    return 0;
}

/* ---- numbers and strings ---------------------------------------------------------- */

PyObject *mrs_py_doubles(const double *x, size_t n)
{
    npy_intp dims[1] = {(npy_intp)n};
    PyObject *a = PyArray_SimpleNew(1, dims, NPY_DOUBLE);
    if (a && n)
        memcpy(PyArray_DATA((PyArrayObject *)a), x, n * sizeof *x);
    return a;
}

PyObject *mrs_py_doubles_2d(const double *x, size_t rows, size_t cols)
{
    npy_intp dims[2] = {(npy_intp)rows, (npy_intp)cols};
    PyObject *a = PyArray_SimpleNew(2, dims, NPY_DOUBLE);
    if (a && rows * cols != 0)
        memcpy(PyArray_DATA((PyArrayObject *)a), x, rows * cols * sizeof *x);
    return a;
}

PyObject *mrs_py_bools(const unsigned char *x, size_t n)
{
    npy_intp dims[1] = {(npy_intp)n};
    PyObject *a = PyArray_SimpleNew(1, dims, NPY_BOOL);
    if (a)
        for (size_t i = 0; i < n; i++)
            ((npy_bool *)PyArray_DATA((PyArrayObject *)a))[i] = x[i] != 0;
    return a;
}

PyObject *mrs_py_str(const char *s)
{
    if (!s)
        Py_RETURN_NONE;
    return PyUnicode_DecodeUTF8(s, (Py_ssize_t)strlen(s), "replace");
}

int mrs_py_put(PyObject *d, const char *key, PyObject *v)
{
    if (!v)
        return -1;
    int rc = PyDict_SetItemString(d, key, v);
    Py_DECREF(v);
    return rc;
}

/* ---- recordings -------------------------------------------------------------------- */

static void recording_capsule_free(PyObject *cap)
{
    mrs_recording_destroy(PyCapsule_GetPointer(cap, "mrsusp.recording"));
}

/* Channel k of the recording in @p cap as a view (no copy). */
static PyObject *channel_view(PyObject *cap, mrs_recording *rec, size_t k)
{
    npy_intp dims[1] = {(npy_intp)mrs_recording_length(rec)};
    PyObject *a = PyArray_SimpleNewFromData(1, dims, NPY_DOUBLE,
                                            mrs_recording_channel_data(rec, k));
    if (!a)
        return NULL;
    Py_INCREF(cap);
    if (PyArray_SetBaseObject((PyArrayObject *)a, cap) < 0) {
        Py_DECREF(a);
        return NULL;
    }
    return a;
}

PyObject *mrs_py_from_recording(mrs_recording *rec)
{
    PyObject *cap = PyCapsule_New(rec, "mrsusp.recording", recording_capsule_free);
    if (!cap) {
        mrs_recording_destroy(rec);
        return NULL;
    }
    const size_t nc = mrs_recording_channel_count(rec), nm = mrs_recording_meta_count(rec);
    PyObject *chans = PyList_New((Py_ssize_t)nc), *meta = PyList_New((Py_ssize_t)nm);
    PyObject *out = NULL;
    for (size_t k = 0; chans && k < nc; k++) {
        PyObject *a = channel_view(cap, rec, k);
        PyObject *t = a ? Py_BuildValue("(NNN)", mrs_py_str(mrs_recording_channel_name(rec, k)),
                                        mrs_py_str(mrs_recording_channel_unit(rec, k)), a)
                        : NULL;
        if (!t)
            Py_CLEAR(chans);
        else
            PyList_SET_ITEM(chans, (Py_ssize_t)k, t);
    }
    for (size_t k = 0; meta && k < nm; k++) {
        PyObject *t = Py_BuildValue("(NN)", mrs_py_str(mrs_recording_meta_key(rec, k)),
                                    mrs_py_str(mrs_recording_meta_value(rec, k)));
        if (!t)
            Py_CLEAR(meta);
        else
            PyList_SET_ITEM(meta, (Py_ssize_t)k, t);
    }
    if (chans && meta)
        out = Py_BuildValue("(dOONd)", mrs_recording_fs(rec), chans, meta,
                            mrs_py_str(mrs_recording_source(rec)), mrs_recording_t0(rec));
    Py_XDECREF(chans);
    Py_XDECREF(meta);
    Py_DECREF(cap);
    return out;
}

/* The string @p map holds at @p key (a channel's unit), or "". */
static const char *mapped_str(PyObject *map, PyObject *key)
{
    PyObject *v = map && PyMapping_Check(map) ? PyObject_GetItem(map, key) : NULL;
    if (!v) {
        PyErr_Clear();
        return "";
    }
    const char *s = PyUnicode_Check(v) ? PyUnicode_AsUTF8(v) : "";
    Py_DECREF(v); /* the string lives in the mapping */
    return s ? s : "";
}

/* Channel @p name's samples as a 1-D float64 array (new reference), or NULL
 * with a TypeError / ValueError naming the channel: real numbers only (a
 * complex channel would lose its imaginary part), one dimension. */
static PyArrayObject *channel_array(const char *name, PyObject *v)
{
    PyArrayObject *a = (PyArrayObject *)PyArray_FROM_O(v);
    if (!a) {
        PyObject *t, *val, *tb;
        PyErr_Fetch(&t, &val, &tb);
        PyErr_Format(PyExc_TypeError, "channel '%s': an array of numbers (%S)", name,
                     val ? val : Py_None);
        Py_XDECREF(t);
        Py_XDECREF(val);
        Py_XDECREF(tb);
        return NULL;
    }
    const char *bad = PyArray_ISCOMPLEX(a) ? "complex: a channel is real (take .real or abs())"
                      : !(PyArray_ISBOOL(a) || PyArray_ISINTEGER(a) || PyArray_ISFLOAT(a))
                          ? "not numbers"
                          : NULL;
    if (bad) {
        PyErr_Format(PyExc_TypeError, "channel '%s': %s; got an array of %S", name, bad,
                     (PyObject *)PyArray_DESCR(a));
        Py_DECREF(a);
        return NULL;
    }
    if (PyArray_NDIM(a) != 1) {
        PyObject *shape = PyObject_GetAttrString((PyObject *)a, "shape");
        PyErr_Format(PyExc_ValueError, "channel '%s': one sample after the other (a 1-D array), "
                                       "not an array of shape %S",
                     name, shape ? shape : Py_None);
        Py_XDECREF(shape);
        Py_DECREF(a);
        return NULL;
    }
    PyArrayObject *d = (PyArrayObject *)PyArray_FROMANY((PyObject *)a, NPY_DOUBLE, 1, 1,
                                                        NPY_ARRAY_IN_ARRAY | NPY_ARRAY_FORCECAST);
    Py_DECREF(a);
    return d;
}

static int add_channels(mrs_recording **rec, PyObject *obj, double fs, PyObject *units)
{
    PyObject *items = PyMapping_Items(obj);
    if (!items)
        return -1;
    int rc = 0;
    mrs_error e;
    mrs_error_clear(&e);
    for (Py_ssize_t i = 0; !rc && i < PyList_GET_SIZE(items); i++) {
        PyObject *k = PyTuple_GET_ITEM(PyList_GET_ITEM(items, i), 0);
        PyObject *v = PyTuple_GET_ITEM(PyList_GET_ITEM(items, i), 1);
        const char *name = PyUnicode_Check(k) ? PyUnicode_AsUTF8(k) : NULL;
        if (!name) {
            if (!PyErr_Occurred())
                PyErr_Format(PyExc_TypeError, "recording: channel names are strings, not %R", k);
            rc = -1;
            break;
        }
        PyArrayObject *a = channel_array(name, v);
        if (!a) {
            rc = -1;
            break;
        }
        size_t n = (size_t)PyArray_DIM(a, 0);
        if (!*rec && !(*rec = mrs_recording_create(fs, n, &e)))
            rc = -1;
        else if (n != mrs_recording_length(*rec))
            rc = (PyErr_Format(PyExc_ValueError, "channel '%s' has %zu samples, the others %zu",
                               name, n, mrs_recording_length(*rec)),
                  -2);
        else if (mrs_recording_add_channel(*rec, name, mapped_str(units, k),
                                           (const double *)PyArray_DATA(a), NULL, &e))
            rc = -1;
        Py_DECREF(a);
    }
    Py_DECREF(items);
    if (rc == -1 && !PyErr_Occurred())
        mrs_py_raise(&e, NULL, NULL);
    return rc ? -1 : 0;
}

static int add_metadata(mrs_recording *rec, PyObject *meta)
{
    if (!meta || meta == Py_None)
        return 0;
    PyObject *items = PyMapping_Items(meta);
    if (!items)
        return -1;
    mrs_error e;
    int rc = 0;
    for (Py_ssize_t i = 0; !rc && i < PyList_GET_SIZE(items); i++) {
        PyObject *kv = PyList_GET_ITEM(items, i);
        PyObject *ks = PyObject_Str(PyTuple_GET_ITEM(kv, 0));
        PyObject *vs = PyObject_Str(PyTuple_GET_ITEM(kv, 1));
        const char *k = ks ? PyUnicode_AsUTF8(ks) : NULL, *v = vs ? PyUnicode_AsUTF8(vs) : NULL;
        if (!k || !v)
            rc = -1;
        else if (mrs_recording_set_meta(rec, k, v, &e))
            rc = (mrs_py_raise(&e, NULL, NULL), -1);
        Py_XDECREF(ks);
        Py_XDECREF(vs);
    }
    Py_DECREF(items);
    return rc;
}

mrs_recording *mrs_py_to_recording(PyObject *obj, const mb_call *c)
{
    /* A dict (mrsusp.Recording is one) or a mapping with .items(); not a
     * list or an array, whose "channels" would be numbers. */
    if (!(PyDict_Check(obj) || (PyMapping_Check(obj) && !PySequence_Check(obj) &&
                                PyObject_HasAttrString(obj, "items"))))
        return PyErr_Format(PyExc_TypeError,
                            "a recording (mrsusp.Recording, or a dict of channel name -> 1-D "
                            "array with fs given) or a file name, not %.100s",
                            Py_TYPE(obj)->tp_name),
               NULL;
    PyObject *fso = PyObject_HasAttrString(obj, "fs") ? PyObject_GetAttrString(obj, "fs") : NULL;
    if (PyErr_Occurred())
        return NULL;
    double own_fs = 0.0; /* none: a plain dict, or Recording(fs=None) */
    if (fso && fso != Py_None) {
        if (PyBool_Check(fso) || !PyNumber_Check(fso) || PyUnicode_Check(fso)) {
            PyErr_Format(PyExc_TypeError, "recording: fs is the sample rate [Hz], a number, not %R",
                         fso);
            Py_DECREF(fso);
            return NULL;
        }
        own_fs = PyFloat_AsDouble(fso);
        if (own_fs == -1.0 && PyErr_Occurred()) {
            Py_DECREF(fso);
            return NULL;
        }
    }
    Py_XDECREF(fso);
    double fs = 0.0;
    mrs_error fe;
    mrs_error_clear(&fe);
    if (mb_recording_fs(c, own_fs, &fs, &fe)) {
        char msg[2 * MRS_ERROR_MSG_SIZE];
        mb_names(c, "out", fe.msg, msg, sizeof msg);
        PyErr_SetString(PyExc_ValueError, msg);
        return NULL;
    }
    PyObject *units = PyObject_GetAttrString(obj, "units");
    PyObject *meta = PyObject_GetAttrString(obj, "metadata");
    PyObject *src = PyObject_GetAttrString(obj, "source");
    PyObject *t0 = PyObject_GetAttrString(obj, "t0");
    PyErr_Clear(); /* all optional */
    mrs_recording *rec = NULL;
    int rc = add_channels(&rec, obj, fs, units);
    if (!rc && !rec) {
        PyErr_SetString(PyExc_ValueError, "the recording has no channel");
        rc = -1;
    }
    if (!rc)
        rc = add_metadata(rec, meta);
    mrs_error e;
    if (!rc && src && PyUnicode_Check(src) &&
        mrs_recording_set_source(rec, PyUnicode_AsUTF8(src), &e))
        rc = (mrs_py_raise(&e, NULL, NULL), -1);
    if (!rc && t0 && PyNumber_Check(t0))
        mrs_recording_set_t0(rec, PyFloat_AsDouble(t0));
    Py_XDECREF(units);
    Py_XDECREF(meta);
    Py_XDECREF(src);
    Py_XDECREF(t0);
    if (rc || PyErr_Occurred()) {
        mrs_recording_destroy(rec);
        return NULL;
    }
    return rec;
}

/* ---- the reader's own options (beyond the CLI's --fs and --map) ----------------------- */

/* split_matrix, missing, units, keep_units, time_channel, delimiter, decimal:
 * into the call's mrs_io_options (after mb_apply). */
static const char *const IO_EXTRAS[] = {"split_matrix", "missing", "units", "keep_units",
                                        "time_channel", "delimiter", "decimal", NULL};

static int char_option(PyObject *v, const char *name, char *out)
{
    const char *s = PyUnicode_Check(v) ? PyUnicode_AsUTF8(v) : NULL;
    if (!s || strlen(s) != 1)
        return PyErr_Format(PyExc_ValueError, "%s: one character", name), -1;
    *out = s[0];
    return 0;
}

static int io_extras(mb_call *c, PyObject *kwargs)
{
    cli_recording *r = mb_group(c, CLI_RECORDING);
    if (!r || !kwargs)
        return 0;
    mrs_io_options *io = &r->io;
    mrs_error e;
    for (size_t i = 0; IO_EXTRAS[i]; i++) {
        PyObject *v = PyDict_GetItemString(kwargs, IO_EXTRAS[i]);
        if (!v || v == Py_None)
            continue;
        const char *name = IO_EXTRAS[i];
        if (strcmp(name, "split_matrix") == 0 || strcmp(name, "keep_units") == 0) {
            int t = flag_value(v, name);
            if (t < 0)
                return -1;
            *(name[0] == 's' ? &io->split_matrix : &io->keep_units) = t;
        } else if (strcmp(name, "delimiter") == 0 || strcmp(name, "decimal") == 0) {
            if (char_option(v, name,
                            strcmp(name, "delimiter") == 0 ? &io->delimiter : &io->decimal))
                return -1;
        } else {
            PyObject *t = PyDict_Check(v) ? NULL : (Py_INCREF(v), v);
            if (PyDict_Check(v)) { /* units={"a": "g"}: "a=g" joined */
                PyObject *parts = PyList_New(0), *k, *x;
                Py_ssize_t pos = 0;
                while (parts && PyDict_Next(v, &pos, &k, &x)) {
                    PyObject *p = PyUnicode_FromFormat("%S=%S", k, x);
                    if (!p || PyList_Append(parts, p))
                        Py_CLEAR(parts);
                    Py_XDECREF(p);
                }
                PyObject *sep = PyUnicode_FromString(",");
                t = parts && sep ? PyUnicode_Join(sep, parts) : NULL;
                Py_XDECREF(sep);
                Py_XDECREF(parts);
            }
            const char *s = t && PyUnicode_Check(t) ? PyUnicode_AsUTF8(t) : NULL;
            char *own_s = s ? mrs_strdup(s) : NULL;
            Py_XDECREF(t);
            if (!own_s)
                return PyErr_Format(PyExc_TypeError, "%s: a string", name), -1;
            if (mb_keep(c, own_s)) /* the call owns it from now on */
                return PyErr_NoMemory(), -1;
            if (strcmp(name, "missing") == 0) {
                if (mrs_missing_policy_parse(own_s, &io->missing, &e))
                    return mrs_py_raise(&e, NULL, NULL), -1;
            } else if (strcmp(name, "units") == 0) {
                io->units = own_s;
            } else {
                io->time_channel = own_s;
            }
        }
    }
    return 0;
}

/* ---- the functions ------------------------------------------------------------------ */

/* A call of @p cmd with @p kwargs applied (the skipped names excepted). */
static int start(mb_call *c, const cli_command *cmd, PyObject *kwargs, const char *const *skip)
{
    mrs_error e;
    mrs_error_clear(&e);
    if (mb_start(c, cmd, &e))
        return mrs_py_raise(&e, NULL, NULL), -1;
    if (mrs_py_give(c, kwargs, skip)) {
        mb_end(c);
        return -1;
    }
    if (mb_apply(c, NULL, &e)) {
        mrs_py_raise(&e, c, NULL);
        mb_end(c);
        return -1;
    }
    /* The reader's own options, beside the CLI's. */
    if (io_extras(c, kwargs)) {
        mb_end(c);
        return -1;
    }
    return 0;
}

/* Only the options of @p allowed (NULL-terminated) of a command's table. */
static int only(PyObject *kwargs, const char *const *allowed, const char *fn)
{
    PyObject *k, *v;
    Py_ssize_t pos = 0;
    while (kwargs && PyDict_Next(kwargs, &pos, &k, &v)) {
        const char *name = PyUnicode_AsUTF8(k);
        int ok = 0;
        for (size_t i = 0; name && allowed[i] && !ok; i++)
            ok = strcmp(allowed[i], name) == 0;
        if (!ok)
            return PyErr_Format(PyExc_TypeError, "%s() got an unexpected keyword argument '%U'",
                                fn, k),
                   -1;
    }
    return 0;
}

static const char *const READ_OPTIONS[] = {"fs", "map", "map_file", "split_matrix", "missing",
                                           "units", "keep_units", "time_channel", "delimiter",
                                           "decimal", NULL};

static PyObject *py_read_recording(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    const char *path;
    if (!PyArg_ParseTuple(args, "s", &path) || only(kwargs, READ_OPTIONS, "read_recording"))
        return NULL;
    mb_call c;
    if (start(&c, &CLI_IDENTIFY, kwargs, IO_EXTRAS))
        return NULL;
    mrs_recording *rec = NULL;
    mrs_error e;
    mrs_error_clear(&e);
    mrs_status st;
    Py_BEGIN_ALLOW_THREADS
    st = mb_read(&c, path, &rec, &e);
    Py_END_ALLOW_THREADS
    PyObject *r = st ? mrs_py_raise(&e, &c, NULL) : mrs_py_from_recording(rec);
    mb_end(&c);
    return r;
}

static PyObject *py_write_recording(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    static char *kw[] = {"recording", "path", "digits", "mat73", NULL};
    PyObject *obj;
    const char *path;
    int digits = 0, mat73 = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "Os|ip", kw, &obj, &path, &digits, &mat73))
        return NULL;
    if (digits < 0 || digits > 17)
        return PyErr_Format(PyExc_ValueError, "digits: 1 to 17 (0: exact, 17)");
    mrs_recording *rec = mrs_py_to_recording(obj, NULL);
    if (!rec)
        return NULL;
    mrs_io_options io;
    mrs_io_options_default(&io);
    io.significant_digits = digits;
    io.mat_version = mat73 ? MRS_MAT_V73 : MRS_MAT_V5;
    mrs_error e;
    mrs_error_clear(&e);
    mrs_status st;
    Py_BEGIN_ALLOW_THREADS
    st = mrs_recording_write(rec, path, &io, &e);
    Py_END_ALLOW_THREADS
    mrs_recording_destroy(rec);
    if (st)
        return mrs_py_raise(&e, NULL, NULL);
    Py_RETURN_NONE;
}

static PyObject *sim_report(const mrs_sim_report *r)
{
    return Py_BuildValue(
        "{s:n,s:d,s:N,s:N,s:N,s:N,s:N,s:k,s:k}", "n_samples", (Py_ssize_t)r->n_samples,
        "settle_residual", r->settle_residual, "z_sa_static", mrs_py_doubles(r->z_sa_static, 4),
        "F_sa_static", mrs_py_doubles(r->F_sa_static, 4), "current_mean",
        mrs_py_doubles(r->current_mean, 4), "current_std", mrs_py_doubles(r->current_std, 4),
        "f_exc_mean_hold", mrs_py_doubles(r->f_exc_mean_hold, 2), "steps", r->steps,
        "rhs_evals", r->rhs_evals);
}

static const char *const HOOKS[] = {"progress", NULL};

static PyObject *py_simulate(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    (void)args;
    PyObject *progress = kwargs ? PyDict_GetItemString(kwargs, "progress") : NULL;
    mb_call c;
    if (start(&c, &CLI_SIMULATE, kwargs, HOOKS))
        return NULL;
    if (mb_given(&c, "o"))
        return mb_end(&c), PyErr_SetString(PyExc_TypeError,
                                           "simulate(): out is not taken: write the recording "
                                           "with write_recording()"),
               NULL;
    mrs_py_hooks h;
    mrs_py_hooks_init(&h, progress);
    mrs_recording *rec = NULL;
    mrs_sim_report rep;
    mrs_error e;
    mrs_error_clear(&e);
    mrs_status st;
    Py_BEGIN_ALLOW_THREADS
    st = mb_simulate(&c, &h.hooks, &rec, &rep, &e);
    Py_END_ALLOW_THREADS
    PyObject *r = NULL;
    if (st)
        mrs_py_raise(&e, &c, &h);
    else
        r = Py_BuildValue("(NN)", mrs_py_from_recording(rec), sim_report(&rep));
    mrs_py_hooks_clear(&h);
    mb_end(&c);
    return r;
}

/* The recording of an identify or fit call: a file name (*pathobj, a new
 * bytes object holding it), or a recording (*rec). */
static int recording_arg(PyObject *arg, const mb_call *c, PyObject **pathobj,
                         mrs_recording **rec)
{
    *pathobj = NULL;
    *rec = NULL;
    if (PyUnicode_Check(arg) || PyBytes_Check(arg) || PyObject_HasAttrString(arg, "__fspath__"))
        return PyUnicode_FSConverter(arg, pathobj) ? 0 : -1;
    *rec = mrs_py_to_recording(arg, c);
    return *rec ? 0 : -1;
}

static PyObject *py_identify(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    PyObject *arg, *pathobj;
    mrs_recording *rec;
    if (!PyArg_ParseTuple(args, "O", &arg))
        return NULL;
    mb_call c;
    if (start(&c, &CLI_IDENTIFY, kwargs, IO_EXTRAS))
        return NULL;
    if (recording_arg(arg, &c, &pathobj, &rec)) /* after the options: their fs */
        return mb_end(&c), NULL;
    const char *path = pathobj ? PyBytes_AS_STRING(pathobj) : NULL;
    mrs_error e;
    mrs_error_clear(&e);
    mrs_recording *read = NULL;
    mrs_ident_result *res = NULL;
    mb_folder f = {0};
    mrs_status st = rec ? mb_map(&c, rec, &e) : MRS_OK;
    if (!st) {
        Py_BEGIN_ALLOW_THREADS
        st = mb_identify(&c, path, rec, &read, &res, &f, &e);
        Py_END_ALLOW_THREADS
    }
    PyObject *r = st ? mrs_py_raise(&e, &c, NULL) : mrs_py_ident_result(res, f.summary);
    if (r && f.warning[0] && PyErr_WarnEx(PyExc_RuntimeWarning, f.warning, 1) < 0)
        Py_CLEAR(r);
    mb_folder_free(&f);
    mrs_ident_result_free(res);
    mrs_recording_destroy(read);
    mrs_recording_destroy(rec);
    Py_XDECREF(pathobj);
    mb_end(&c);
    return r;
}

static PyObject *py_fit(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    PyObject *arg, *pathobj;
    mrs_recording *rec;
    if (!PyArg_ParseTuple(args, "O", &arg))
        return NULL;
    static const char *const skip[] = {"progress", "split_matrix", "missing", "units",
                                       "keep_units", "time_channel", "delimiter", "decimal",
                                       NULL};
    PyObject *progress = kwargs ? PyDict_GetItemString(kwargs, "progress") : NULL;
    mb_call c;
    if (start(&c, &CLI_FIT, kwargs, skip))
        return NULL;
    if (recording_arg(arg, &c, &pathobj, &rec)) /* after the options: their fs */
        return mb_end(&c), NULL;
    const char *path = pathobj ? PyBytes_AS_STRING(pathobj) : NULL;
    mrs_py_hooks h;
    mrs_py_hooks_init(&h, progress);
    mrs_error e;
    mrs_error_clear(&e);
    mrs_recording *read = NULL;
    mrs_fit_result *res = NULL;
    mrs_params start_p;
    mb_folder f = {0};
    mrs_status st = rec ? mb_map(&c, rec, &e) : MRS_OK;
    if (!st) {
        Py_BEGIN_ALLOW_THREADS
        st = mb_fit(&c, path, rec, &h.hooks, &read, &res, &start_p, &f, &e);
        Py_END_ALLOW_THREADS
    }
    PyObject *r = st ? mrs_py_raise(&e, &c, &h) : mrs_py_fit_result(res, f.summary);
    if (r && PyDict_Check(r) && mrs_py_put(r, "start_params", mrs_py_params(&start_p)))
        Py_CLEAR(r);
    mrs_py_hooks_clear(&h);
    mb_folder_free(&f);
    mrs_fit_result_free(res);
    mrs_recording_destroy(read);
    mrs_recording_destroy(rec);
    Py_XDECREF(pathobj);
    mb_end(&c);
    return r;
}

static PyObject *py_load_study(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    (void)args;
    PyObject *progress = kwargs ? PyDict_GetItemString(kwargs, "progress") : NULL;
    mb_call c;
    if (start(&c, &CLI_LOAD_STUDY, kwargs, HOOKS))
        return NULL;
    mrs_py_hooks h;
    mrs_py_hooks_init(&h, progress);
    mrs_error e;
    mrs_error_clear(&e);
    mrs_load_study_result *res = NULL;
    mb_folder f = {0};
    mrs_status st;
    Py_BEGIN_ALLOW_THREADS
    st = mb_load_study(&c, &h.hooks, &res, &f, &e);
    Py_END_ALLOW_THREADS
    PyObject *r = st ? mrs_py_raise(&e, &c, &h) : mrs_py_load_study_result(res, f.summary);
    mrs_py_hooks_clear(&h);
    mb_folder_free(&f);
    mrs_load_study_result_free(res);
    mb_end(&c);
    return r;
}

/* The effective parameter set of --params and --set (as `mrsusp params`). */
static PyObject *py_parameters(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    (void)args;
    static const char *const allowed[] = {"params", "set", NULL};
    if (only(kwargs, allowed, "parameters"))
        return NULL;
    mb_call c;
    if (start(&c, &CLI_SIMULATE, kwargs, NULL))
        return NULL;
    mrs_params p;
    mrs_error e;
    mrs_error_clear(&e);
    const cli_model_opts *mo = mb_group(&c, CLI_MODEL_ROWS);
    PyObject *r = (mo && cli_model_params(mo, &p, &e)) ? mrs_py_raise(&e, &c, NULL)
                                                       : mrs_py_params(&p);
    mb_end(&c);
    return r;
}

/* The options of a command as (name, takes_value, form) for documentation
 * and tests: the keyword arguments are exactly these. */
static PyObject *py_options(PyObject *self, PyObject *args)
{
    (void)self;
    const char *name;
    if (!PyArg_ParseTuple(args, "s", &name))
        return NULL;
    static const cli_command *const cmds[] = {&CLI_SIMULATE, &CLI_IDENTIFY, &CLI_FIT,
                                              &CLI_LOAD_STUDY, &CLI_PARAMS};
    const cli_command *cmd = NULL;
    for (size_t i = 0; i < sizeof cmds / sizeof cmds[0]; i++)
        if (strcmp(cmds[i]->name, name) == 0)
            cmd = cmds[i];
    if (!cmd)
        return PyErr_Format(PyExc_ValueError, "no command '%s'", name);
    cli_entry *v = NULL;
    size_t n = 0;
    mrs_error e;
    if (cli_entries(cmd, &v, &n, &e))
        return mrs_py_raise(&e, NULL, NULL);
    static const char *const forms[] = {"flag", "value", "joined", "repeated"};
    PyObject *l = PyList_New(0);
    for (size_t i = 0; l && i < n; i++) {
        const cli_opt *o = v[i].opt;
        char label[64];
        cli_opt_label(o, label, sizeof label);
        PyObject *t = Py_BuildValue("(sss)", label, forms[mb_form_of(o)], o->help ? o->help : "");
        if (!t || PyList_Append(l, t))
            Py_CLEAR(l);
        Py_XDECREF(t);
    }
    free(v);
    return l;
}

#define KW(f) (PyCFunction)(void (*)(void))(f), METH_VARARGS | METH_KEYWORDS

static PyMethodDef METHODS[] = {
    {"read_recording", KW(py_read_recording), "read_recording(path, **options)"},
    {"write_recording", KW(py_write_recording), "write_recording(rec, path, digits, mat73)"},
    {"simulate", KW(py_simulate), "simulate(**options) -> (recording, report)"},
    {"identify", KW(py_identify), "identify(rec_or_path, **options) -> dict"},
    {"fit", KW(py_fit), "fit(rec_or_path, **options) -> dict"},
    {"load_study", KW(py_load_study), "load_study(**options) -> dict"},
    {"parameters", KW(py_parameters), "parameters(params=, set=) -> dict"},
    {"options", py_options, METH_VARARGS, "options(command) -> [(option, form, help)]"},
    {"control_run", KW(mrs_py_control_run), "control_run(controller, **options) -> dict"},
    {"controllers", mrs_py_controllers, METH_NOARGS, "controllers() -> [names]"},
    {"spath_fit", KW(mrs_py_spath_fit), "spath_fit(f_hz, H, use, coherence, **options)"},
    {"spath_read", mrs_py_spath_read, METH_VARARGS, "spath_read(path, name) -> (raw, info)"},
    {"spath_response", mrs_py_spath_response, METH_VARARGS, "spath_response(raw, f_hz) -> H"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef MODULE = {PyModuleDef_HEAD_INIT, "_mrsusp",
                                    "mrsusp's C library (see the package mrsusp)", -1, METHODS,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__mrsusp(void);

PyMODINIT_FUNC PyInit__mrsusp(void)
{
    import_array();
    mrs_library_init();
    PyObject *m = PyModule_Create(&MODULE);
    if (!m)
        return NULL;
    mrs_py_error = PyErr_NewExceptionWithDoc(
        "mrsusp.Error", "A refusal or failure of the mrsusp library: the message names the file, "
                        "line and column, channel, key or option at fault; .status is the "
                        "library's status (EINVAL, EFORMAT, ...).",
        NULL, NULL);
    if (!mrs_py_error || PyModule_AddObjectRef(m, "Error", mrs_py_error) < 0 ||
        PyModule_AddStringConstant(m, "__version__", mrs_version()) < 0 ||
        PyModule_AddStringConstant(m, "header_version", MRS_VERSION_STRING) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
