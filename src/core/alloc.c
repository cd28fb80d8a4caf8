/* MADV_HUGEPAGE is a Linux extension outside POSIX. */
#if defined(__linux__) && !defined(_DEFAULT_SOURCE)
#define _DEFAULT_SOURCE 1
#endif
#include "mrsusp/alloc.h"
#include "alloc_internal.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#if defined(__linux__)
#include <sys/mman.h>
#endif

/* The one piece of process-wide state in the library, by design (see alloc.h):
 * written once at start-up, read-only afterwards. */
static mrs_allocator g_alloc = {malloc, realloc, free};

void mrs_set_allocator(const mrs_allocator *a)
{
    if (a && a->malloc_fn && a->realloc_fn && a->free_fn)
        g_alloc = *a;
    else
        g_alloc = (mrs_allocator){malloc, realloc, free};
}

void *mrs_malloc(size_t size)
{
    return g_alloc.malloc_fn(size ? size : 1);
}

void *mrs_calloc(size_t n, size_t size)
{
    if (size && n > SIZE_MAX / size)
        return NULL;
    size_t bytes = n * size;
    void *p = mrs_malloc(bytes);
    if (p)
        memset(p, 0, bytes ? bytes : 1);
    return p;
}

void *mrs_realloc(void *ptr, size_t size)
{
    return g_alloc.realloc_fn(ptr, size ? size : 1);
}

void mrs_free(void *ptr)
{
    if (ptr)
        g_alloc.free_fn(ptr);
}

char *mrs_strdup(const char *s)
{
    if (!s)
        return NULL;
    size_t n = strlen(s) + 1;
    char *d = mrs_malloc(n);
    if (d)
        memcpy(d, s, n);
    return d;
}

void mrs_advise_hugepages(void *p, size_t bytes)
{
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    const uintptr_t huge = (uintptr_t)2 << 20;
    const uintptr_t a = ((uintptr_t)p + huge - 1) & ~(huge - 1);
    const uintptr_t b = ((uintptr_t)p + bytes) & ~(huge - 1);
    if (p && b > a)
        (void)madvise((void *)a, (size_t)(b - a), MADV_HUGEPAGE);
#else
    (void)p;
    (void)bytes;
#endif
}
