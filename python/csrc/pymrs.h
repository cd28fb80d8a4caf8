/* The Python extension mrsusp._mrsusp (private header): CPython C API and
 * numpy over libmrsusp. The Python-level API (mrsusp/__init__.py) wraps
 * these functions; bind.h reads their keyword arguments with the CLI's
 * option tables. */
#ifndef MRSUSP_PYMRS_H
#define MRSUSP_PYMRS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#define PY_ARRAY_UNIQUE_SYMBOL mrsusp_ARRAY_API
#ifndef MRS_PY_MAIN
#define NO_IMPORT_ARRAY
#endif
#include <numpy/arrayobject.h>

#include "bind.h"
#include "mrsusp/control.h"
#include "mrsusp/spath.h"

/* mrsusp.Error, with the library's message and .status ("EINVAL", ...). */
extern PyObject *mrs_py_error;

/* Raise mrsusp.Error from @p err (or KeyboardInterrupt / the progress
 * callback's exception after MRS_EINTERRUPTED, when @p hooks holds one).
 * Options named as the CLI names them ("--f-hold") are named as keyword
 * arguments ("f_hold") when @p c is given. Returns NULL. */
typedef struct mrs_py_hooks mrs_py_hooks;
PyObject *mrs_py_raise(const mrs_error *err, const mb_call *c, mrs_py_hooks *hooks);

/* Progress and Ctrl-C during a call run without the GIL: the library's
 * progress reports take the GIL, check for signals (main thread) and call
 * the user's callable progress(fraction, stage) if given; an exception stops
 * the call and is raised when it returns. */
struct mrs_py_hooks {
    mb_hooks hooks;
    PyObject *callable; /* borrowed, or NULL */
    PyObject *exc_type, *exc_value, *exc_tb;
};
void mrs_py_hooks_init(mrs_py_hooks *h, PyObject *callable);
void mrs_py_hooks_clear(mrs_py_hooks *h);

/* Keyword arguments into the call, as options (bind.h, mb_form). Names in
 * @p skip (NULL-terminated) are left for the caller. 0, or -1 with the
 * exception set. */
int mrs_py_give(mb_call *c, PyObject *kwargs, const char *const *skip);

/* A recording as (fs, [(name, unit, array)], [(key, value)], source, t0):
 * the arrays are views of the recording's own memory (no copy), which lives
 * as long as any of them. Takes @p rec over (also on failure). */
PyObject *mrs_py_from_recording(mrs_recording *rec);
/* A new recording from a mapping of channel name -> 1-D array with the
 * attributes fs, units, metadata, source, t0 (mrsusp.Recording; a plain
 * dict has none), each array copied once. Its sample rate: its fs or the fs
 * option of @p c (may be NULL), as mb_recording_fs(). Bad input raises
 * TypeError (a list, a complex or non-numeric channel, a non-number fs) or
 * ValueError (a channel not 1-D, no sample rate), naming the channel or
 * fs; the library's refusals mrsusp.Error. NULL with the exception set. */
mrs_recording *mrs_py_to_recording(PyObject *obj, const mb_call *c);

/* numpy arrays of C data (copied once, owned by numpy). */
PyObject *mrs_py_doubles(const double *x, size_t n);
PyObject *mrs_py_doubles_2d(const double *x, size_t rows, size_t cols);
PyObject *mrs_py_bools(const unsigned char *x, size_t n);
/* A string, or None for NULL. */
PyObject *mrs_py_str(const char *s);
/* Set d[key] = v and drop the reference to v; 0 or -1. */
int mrs_py_put(PyObject *d, const char *key, PyObject *v);

/* The results as dictionaries (summary: summary.json's text or NULL). */
PyObject *mrs_py_ident_result(const mrs_ident_result *r, const char *summary);
PyObject *mrs_py_fit_result(const mrs_fit_result *r, const char *summary);
PyObject *mrs_py_load_study_result(const mrs_load_study_result *r, const char *summary);
/* Every scalar and suffixed key of @p p with its value. */
PyObject *mrs_py_params(const mrs_params *p);

/* The module's functions (module.c, results.c, control.c). */
PyObject *mrs_py_control_run(PyObject *self, PyObject *args, PyObject *kwargs);
PyObject *mrs_py_controllers(PyObject *self, PyObject *args);
PyObject *mrs_py_spath_fit(PyObject *self, PyObject *args, PyObject *kwargs);
PyObject *mrs_py_spath_read(PyObject *self, PyObject *args);
PyObject *mrs_py_spath_response(PyObject *self, PyObject *args);
/* The model's fields as a dict (for mrsusp.SPathModel). */
PyObject *mrs_py_spath_info(const mrs_spath_model *m);

#endif
