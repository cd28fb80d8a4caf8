/* matio loaded on first use (matio_lazy.h). */
#include "matio_lazy.h"

#include <dlfcn.h>
#include <pthread.h>
#include <string.h>

#ifndef MRS_MATIO_SONAME
#define MRS_MATIO_SONAME "libmatio.so"
#endif

/* matio reports problems through a log function; the default prints to
 * stderr and, for Mat_Critical, may abort. Swallow them: every call site
 * checks return values and produces its own message. */
static void matio_log(int log_level, char *message)
{
    (void)log_level;
    (void)message;
}

/* dlsym returns an object pointer; POSIX guarantees it converts to a
 * function pointer, C does not: copy the bits. */
static int sym(void *lib, const char *name, void *fn, size_t size)
{
    void *p = dlsym(lib, name);
    if (!p)
        return -1;
    memcpy(fn, &p, size);
    return 0;
}

#define SYM(field, name) sym(lib, name, &api->field, sizeof api->field)

mrs_status mrs_matio_load(const char *soname, const char *path, mrs_matio_api *api,
                          mrs_error *err)
{
    memset(api, 0, sizeof *api);
    /* RTLD_LOCAL: its symbols (and HDF5's) stay out of the global scope */
    void *lib = dlopen(soname, RTLD_NOW | RTLD_LOCAL);
    int (*log_init)(const char *, void (*)(int, char *)) = NULL;
    if (!lib || SYM(Open, "Mat_Open") || SYM(CreateVer, "Mat_CreateVer") ||
        SYM(Close, "Mat_Close") || SYM(VarReadNextInfo, "Mat_VarReadNextInfo") ||
        SYM(VarRead, "Mat_VarRead") || SYM(VarCreate, "Mat_VarCreate") ||
        SYM(VarWrite, "Mat_VarWrite") || SYM(VarFree, "Mat_VarFree") ||
        sym(lib, "Mat_LogInitFunc", &log_init, sizeof log_init)) {
        const char *why = dlerror();
        mrs_error_set(err, MRS_EUNSUPPORTED,
                      "%s%sthis MAT file needs matio (%s), which cannot be loaded: %s",
                      path ? path : "", path ? ": " : "", soname, why ? why : "unknown reason");
        if (lib)
            dlclose(lib);
        memset(api, 0, sizeof *api);
        return MRS_EUNSUPPORTED;
    }
    log_init("mrsusp", matio_log);
    return MRS_OK; /* kept loaded: the table points into it */
}

static pthread_once_t g_once = PTHREAD_ONCE_INIT;
static mrs_matio_api g_api; /* written once under g_once, read-only after */
static mrs_error g_err;
static mrs_status g_status;

static void load_once(void)
{
    g_status = mrs_matio_load(MRS_MATIO_SONAME, NULL, &g_api, &g_err);
}

const mrs_matio_api *mrs_matio(const char *path, mrs_error *err)
{
    pthread_once(&g_once, load_once);
    if (g_status == MRS_OK)
        return &g_api;
    mrs_error_set(err, g_status, "%s%s%s", path ? path : "", path ? ": " : "", g_err.msg);
    return NULL;
}
