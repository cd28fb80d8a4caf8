/* Atomic output: write to PATH.XXXXXX.tmp in the destination's folder, then
 * fsync + rename, so readers never see a half-written file. */
/* fopencookie: the stream's write hook keeps the errno of a failed write
 * (ENOSPC, EFBIG, EIO), which stdio would otherwise forget before commit. */
#define _GNU_SOURCE 1
#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"
#include "io_internal.h"

struct mrs_atomic_file {
    char *path;
    char *tmp;
    FILE *f;
    int fd;
    int werr; /* errno of the first failed write */
    int done; /* committed or aborted */
    char *vbuf; /* the stream's buffer when mrs_atomic_file_big_buffer gave one */
};

static ssize_t cookie_write(void *c, const char *buf, size_t n)
{
    mrs_atomic_file *af = c;
    size_t off = 0;
    while (off < n) {
        ssize_t w = write(af->fd, buf + off, n - off);
        if (w < 0) {
            if (errno == EINTR)
                continue;
            if (!af->werr)
                af->werr = errno;
            return -1;
        }
        off += (size_t)w;
    }
    return (ssize_t)n;
}

static int cookie_close(void *c)
{
    mrs_atomic_file *af = c;
    int rc = close(af->fd);
    if (rc != 0 && !af->werr)
        af->werr = errno;
    af->fd = -1;
    return rc;
}

static char *dir_of(const char *path)
{
    const char *sl = strrchr(path, '/');
    if (!sl)
        return mrs_strdup(".");
    size_t n = sl == path ? 1 : (size_t)(sl - path);
    char *d = mrs_malloc(n + 1);
    if (d) {
        memcpy(d, path, n);
        d[n] = '\0';
    }
    return d;
}

mrs_atomic_file *mrs_atomic_file_create(const char *path, mrs_error *err)
{
    if (!path || !path[0]) {
        mrs_error_set(err, MRS_EINVAL, "atomic file: empty output path");
        return NULL;
    }
    mrs_atomic_file *af = mrs_calloc(1, sizeof *af);
    size_t n = strlen(path);
    char *tmp = mrs_malloc(n + 12);
    char *path_copy = mrs_strdup(path);
    if (!af || !tmp || !path_copy) {
        mrs_free(af);
        mrs_free(tmp);
        mrs_free(path_copy);
        mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
        return NULL;
    }
    /* Own mkstemp-like loop with O_EXCL, so the file gets 0666 & ~umask (mkstemp
     * would give 0600, and fixing that needs the process-wide umask). */
    int fd = -1, e = 0;
    for (int attempt = 0; attempt < 100 && fd < 0; attempt++) {
        memcpy(tmp, path, n);
        tmp[n] = '.';
        mrs_io_random_letters(tmp + n + 1, 7, af);
        memcpy(tmp + n + 7, ".tmp", 5);
        fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        e = errno;
        if (fd < 0 && e != EEXIST)
            break;
    }
    if (fd < 0) {
        char *dir = dir_of(path);
        mrs_error_set(err, MRS_EIO, "%s: cannot create a file in folder '%s': %s", path,
                      dir ? dir : "?", strerror(e));
        mrs_free(dir);
        mrs_free(tmp);
        mrs_free(path_copy);
        mrs_free(af);
        return NULL;
    }
    af->fd = fd;
    cookie_io_functions_t io = {NULL, cookie_write, NULL, cookie_close};
    af->f = fopencookie(af, "wb", io);
    if (!af->f) {
        e = errno;
        close(fd);
        unlink(tmp);
        mrs_error_set(err, MRS_EIO, "%s: cannot open a stream: %s", tmp, strerror(e));
        mrs_free(tmp);
        mrs_free(path_copy);
        mrs_free(af);
        return NULL;
    }
    af->path = path_copy;
    af->tmp = tmp;
    return af;
}

/* A large file written through a 2 MiB stream buffer reaches the kernel in
 * writes of 2 MiB at 2 MiB offsets (stdio fills its buffer before it writes,
 * and writes a large block in whole buffers), so the page cache keeps it in
 * 2 MiB pages, which a later reader maps 2 MiB at a time (mat5.c explains
 * why that matters). Before any output; 0, or -1 when out of memory (the
 * stream keeps its small buffer then: the file is the same). */
int mrs_atomic_file_big_buffer(mrs_atomic_file *af)
{
    const size_t size = (size_t)2 << 20;
    if (!af || af->vbuf || !(af->vbuf = mrs_malloc(size)))
        return -1;
    if (setvbuf(af->f, af->vbuf, _IOFBF, size) != 0) {
        mrs_free(af->vbuf);
        af->vbuf = NULL;
        return -1;
    }
    return 0;
}

FILE *mrs_atomic_file_stream(mrs_atomic_file *af) { return af ? af->f : NULL; }
const char *mrs_atomic_file_temp_path(const mrs_atomic_file *af) { return af ? af->tmp : NULL; }
const char *mrs_atomic_file_path(const mrs_atomic_file *af) { return af ? af->path : NULL; }

mrs_status mrs_atomic_file_commit(mrs_atomic_file *af, mrs_error *err)
{
    if (!af)
        return mrs_error_set(err, MRS_EINVAL, "atomic file: NULL");
    if (af->done)
        return mrs_error_set(err, MRS_EINVAL, "%s: already committed or aborted", af->path);
    const char *what = NULL;
    int e = 0;
    /* in an output folder being staged, its commit syncs everything (folder.c) */
    char *dir = dir_of(af->path);
    const int staged = dir && mrs_io_in_staging(dir);
    if (fflush(af->f) != 0 || ferror(af->f) || af->werr) {
        what = "write";
        e = af->werr ? af->werr : EIO;
    } else if (!staged && fsync(af->fd) != 0 && errno != EINVAL && errno != EROFS) {
        what = "fsync";
        e = errno;
    }
    /* ENOSPC and EIO often show only at close (delayed allocation, NFS). */
    int ce = fclose(af->f);
    if (ce != 0 && !what) {
        what = "close";
        e = af->werr ? af->werr : EIO;
    }
    af->f = NULL;
    af->done = 1;
    if (!what && rename(af->tmp, af->path) != 0) {
        what = "rename";
        e = errno;
    }
    if (what) {
        unlink(af->tmp);
        mrs_free(dir);
        return mrs_error_set(err, MRS_EIO, "%s: %s failed: %s", af->path,
                             what, strerror(e));
    }
    /* Make the rename durable; failure here is not worth failing the write. */
    if (dir && !staged)
        mrs_io_sync_dir(dir);
    mrs_free(dir);
    return MRS_OK;
}

void mrs_atomic_file_abort(mrs_atomic_file *af)
{
    if (!af || af->done)
        return;
    if (af->f)
        fclose(af->f);
    af->f = NULL;
    unlink(af->tmp);
    af->done = 1;
}

void mrs_atomic_file_destroy(mrs_atomic_file *af)
{
    if (!af)
        return;
    mrs_atomic_file_abort(af);
    mrs_free(af->path);
    mrs_free(af->tmp);
    mrs_free(af->vbuf); /* the stream is closed: its buffer is ours again */
    mrs_free(af);
}
