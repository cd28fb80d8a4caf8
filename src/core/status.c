#include "mrsusp/status.h"
#include "mrsusp/version.h"

#include <fftw3.h>
#include <gsl/gsl_errno.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

const char *mrs_strerror(mrs_status code)
{
    switch (code) {
    case MRS_OK: return "success";
    case MRS_EINVAL: return "invalid argument";
    case MRS_ENOMEM: return "out of memory";
    case MRS_EIO: return "input/output error";
    case MRS_EFORMAT: return "malformed input";
    case MRS_ERANGE: return "value out of range";
    case MRS_ENOTFOUND: return "not found";
    case MRS_ENUMERIC: return "numerical failure";
    case MRS_ESINGULAR: return "singular system";
    case MRS_ESHORT: return "record too short";
    case MRS_EINTERRUPTED: return "interrupted";
    case MRS_ENOCONV: return "did not converge";
    case MRS_EUNSUPPORTED: return "unsupported";
    case MRS_EEXIST: return "already exists";
    case MRS_STATUS_COUNT: break;
    }
    return "unknown status";
}

mrs_status mrs_error_set(mrs_error *err, mrs_status code, const char *fmt, ...)
{
    if (err) {
        err->code = code;
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
    }
    return code;
}

mrs_status mrs_error_prefix(mrs_error *err, const char *fmt, ...)
{
    if (!err)
        return MRS_OK;
    char prefix[MRS_ERROR_MSG_SIZE];
    char old[MRS_ERROR_MSG_SIZE];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(prefix, sizeof prefix, fmt, ap);
    va_end(ap);
    memcpy(old, err->msg, sizeof old);
    old[sizeof old - 1] = '\0';
    /* Concatenate by hand: the result is cut at the buffer size, by design. */
    size_t lp = strnlen(prefix, sizeof err->msg - 1);
    size_t lo = strnlen(old, sizeof err->msg - 1 - lp);
    memcpy(err->msg, prefix, lp);
    memcpy(err->msg + lp, old, lo);
    err->msg[lp + lo] = '\0';
    return err->code;
}

void mrs_error_clear(mrs_error *err)
{
    if (err) {
        err->code = MRS_OK;
        err->msg[0] = '\0';
    }
}

mrs_error *mrs_error_or(mrs_error *err, mrs_error *local)
{
    if (err)
        return err;
    mrs_error_clear(local);
    return local;
}

static void library_init_once(void)
{
    gsl_set_error_handler_off();
    /* matio's log function is silenced where it is loaded (io/matio_lazy.c) */
    /* FFTW's planner is global; with this, objects that own plans may be
     * created from several threads (fit and reproduce run in parallel). */
    fftw_make_planner_thread_safe();
}

void mrs_library_init(void)
{
    static pthread_once_t once = PTHREAD_ONCE_INIT;
    pthread_once(&once, library_init_once);
}

/* The numbers of version.h, compiled into the library: what a program
 * linked against another version sees at run time. */
const char *mrs_version(void)
{
    return MRS_VERSION_STRING;
}

long mrs_version_number(void)
{
    return MRS_VERSION_NUMBER;
}
