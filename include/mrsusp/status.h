/**
 * @file status.h
 * @brief Status codes and the error record every fallible mrsusp call fills.
 *
 * The library never prints and never ends the process. A function that can
 * fail returns an ::mrs_status and, when given a non-NULL ::mrs_error, writes
 * a message there that names what is at fault: the file and line/column, the
 * channel, the parameter key, or the simulation time and state component.
 * The CLI prints that message as one line on stderr.
 */
#ifndef MRSUSP_STATUS_H
#define MRSUSP_STATUS_H

#include <stddef.h>

#include "mrsusp/version.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Status codes. MRS_OK is 0; every failure is non-zero. */
typedef enum mrs_status {
    MRS_OK = 0,
    MRS_EINVAL,       /**< invalid argument or option value */
    MRS_ENOMEM,       /**< allocation failed */
    MRS_EIO,          /**< file could not be opened, read or written */
    MRS_EFORMAT,      /**< malformed input file (location in the message) */
    MRS_ERANGE,       /**< value outside its allowed range */
    MRS_ENOTFOUND,    /**< missing channel, key or file */
    MRS_ENUMERIC,     /**< numerical failure: NaN/Inf, step-size collapse, max steps */
    MRS_ESINGULAR,    /**< singular or ill-conditioned system */
    MRS_ESHORT,       /**< record too short for the requested processing */
    MRS_EINTERRUPTED, /**< stopped on request (e.g. SIGINT) */
    MRS_ENOCONV,      /**< an iterative method did not converge */
    MRS_EUNSUPPORTED, /**< valid input that this version cannot handle */
    MRS_EEXIST,       /**< an output would replace results that must be kept */
    MRS_STATUS_COUNT
} mrs_status;

/** Size of the message buffer in ::mrs_error, including the terminating NUL. */
#define MRS_ERROR_MSG_SIZE 512

/** Error record: a code and a human-readable message (never NULL-terminated
 *  beyond the buffer; always terminated). */
typedef struct mrs_error {
    mrs_status code;
    char msg[MRS_ERROR_MSG_SIZE];
} mrs_error;

/** Short, constant description of a status code ("invalid argument", ...). */
const char *mrs_strerror(mrs_status code);

/**
 * Fill @p err (if non-NULL) with @p code and a printf-style message and return
 * @p code, so that callers can write `return mrs_error_set(err, MRS_EINVAL, ...)`.
 */
mrs_status mrs_error_set(mrs_error *err, mrs_status code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/**
 * Put a context prefix in front of an existing message ("file.csv: " + msg).
 * Keeps the code; returns it. With a NULL @p err it does nothing and returns
 * MRS_OK: a function that returns `mrs_error_prefix(err, ...)` after a
 * callee failed must have made @p err non-NULL first (mrs_error_or()).
 */
mrs_status mrs_error_prefix(mrs_error *err, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/** Reset @p err to MRS_OK with an empty message. NULL-safe. */
void mrs_error_clear(mrs_error *err);

/**
 * @p err, or @p local (cleared) when @p err is NULL. Library functions start
 * with `err = mrs_error_or(err, &local);` when they must read a callee's
 * status back from err->code (a failed _create returns NULL and reports only
 * there), so the status they return never depends on whether the caller
 * asked for a message.
 */
mrs_error *mrs_error_or(mrs_error *err, mrs_error *local);

/**
 * One-time process set-up: turns off GSL's aborting error handler, routes
 * matio's log output into mrsusp's error path instead of stderr, and makes
 * FFTW's planner thread-safe. Runs once (pthread_once) however many threads
 * call it; every mrsusp entry point that uses GSL, matio or FFTW calls it, so
 * calling it yourself is optional. Thread safety of the library: objects and
 * results are used by one thread at a time; distinct ones may be used from
 * different threads concurrently.
 */
void mrs_library_init(void);

/* mrs_version() and mrs_version_number() are declared in version.h
 * (included above). */

#ifdef __cplusplus
}
#endif
#endif
