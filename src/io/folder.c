/* Folders: creation with parents, path joining, and output folders that
 * appear all at once (a temporary folder renamed into place on commit), so a
 * failed, interrupted or half-drawn run never leaves a partial result folder. */
#define _GNU_SOURCE 1 /* nftw's FTW_PHYS */
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <dirent.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"
#include "io_internal.h"

/* The file every mrsusp output folder holds (the command that made it): a
 * folder without it was not written by mrsusp and is never replaced. */
#define MRS_OUTPUT_MARKER "command.txt"

/* The list of what the folder held when mrsusp committed it, one relative
 * path a line ("f NAME" or "d NAME"): --force replaces a folder only when it
 * holds nothing else. command.txt alone was no proof: a user's project
 * folder with a command.txt, or notes added to an earlier result folder,
 * were deleted by --force. */
#define MRS_OUTPUT_LIST ".mrsusp-files"
#define MRS_STAGING_MARKER_NAME ".mrsusp-staging"

void mrs_output_options_default(mrs_output_options *o)
{
    o->figures = 1;
    o->render = 1;
    o->details = 1;
    o->f_max_plot = 0.0;
    o->command = NULL;
}

mrs_status mrs_path_join(char *out, size_t cap, const char *dir, const char *name,
                         mrs_error *err)
{
    if (!out || cap == 0 || !dir || !name)
        return mrs_error_set(err, MRS_EINVAL, "path: NULL argument");
    size_t nd = strlen(dir);
    while (nd > 1 && dir[nd - 1] == '/')
        nd--;
    while (name[0] == '/')
        name++;
    int slash = nd > 0 && dir[nd - 1] != '/' && name[0];
    size_t nn = strlen(name);
    if (nd + (size_t)slash + nn + 1 > cap)
        return mrs_error_set(err, MRS_EINVAL, "path too long: '%.*s/%s'", (int)nd, dir, name);
    memmove(out, dir, nd);
    if (slash)
        out[nd] = '/';
    memcpy(out + nd + (size_t)slash, name, nn + 1);
    return MRS_OK;
}

mrs_status mrs_make_dir(const char *path, mrs_error *err)
{
    char buf[4096];
    size_t len = path ? strlen(path) : 0;
    if (len == 0 || len >= sizeof buf)
        return mrs_error_set(err, MRS_EINVAL, "bad folder name '%s'", path ? path : "");
    memcpy(buf, path, len + 1);
    for (size_t i = 1; i <= len; i++) {
        if (buf[i] != '/' && buf[i] != '\0')
            continue;
        char c = buf[i];
        buf[i] = '\0';
        if (mkdir(buf, 0777) != 0 && errno != EEXIST) {
            int e = errno;
            return mrs_error_set(err, MRS_EIO, "cannot create folder '%s': %s", buf,
                                 strerror(e));
        }
        buf[i] = c;
    }
    struct stat sb;
    if (stat(path, &sb) != 0 || !S_ISDIR(sb.st_mode))
        return mrs_error_set(err, MRS_EIO, "'%s' exists and is not a folder", path);
    if (access(path, W_OK) != 0) {
        int e = errno;
        return mrs_error_set(err, MRS_EIO, "cannot write into folder '%s': %s", path,
                             strerror(e));
    }
    return MRS_OK;
}

/* 1: exists and holds something; 0: missing or empty; -1: cannot tell (errno). */
static int dir_nonempty(const char *path)
{
    DIR *d = opendir(path);
    if (!d)
        return errno == ENOENT ? 0 : -1;
    int any = 0;
    struct dirent *e;
    while (!any && (e = readdir(d)) != NULL)
        any = strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0;
    closedir(d);
    return any;
}

/* ---- the folder's list of files ---- */

/* Calls fn(ctx, "f NAME" or "d NAME") for every entry under root (NAME
 * relative to it, symbolic links not followed: "o NAME"), parents before
 * their contents; the list and the staging marker are not entries. Stops at
 * the first non-zero return, which it returns; -1 when a folder cannot be
 * read or a path is too long. */
typedef int (*entry_fn)(void *ctx, const char *line);

static int walk_tree(const char *root, char *rel, size_t rel_len, size_t cap, entry_fn fn,
                     void *ctx)
{
    char path[4096];
    if (snprintf(path, sizeof path, "%s%s%s", root, rel_len ? "/" : "", rel) >= (int)sizeof path)
        return -1;
    DIR *d = opendir(path);
    if (!d)
        return -1;
    int rc = 0;
    struct dirent *e;
    while (!rc && (e = readdir(d)) != NULL) {
        const char *nm = e->d_name;
        if (!strcmp(nm, ".") || !strcmp(nm, "..") ||
            (!rel_len && (!strcmp(nm, MRS_OUTPUT_LIST) || !strcmp(nm, MRS_STAGING_MARKER_NAME))))
            continue;
        const size_t nl = strlen(nm);
        if (rel_len + 1 + nl + 3 > cap) {
            rc = -1;
            break;
        }
        size_t at = rel_len;
        if (at)
            rel[at++] = '/';
        memcpy(rel + at, nm, nl + 1);
        char full[4096], line[4200];
        struct stat sb;
        if (snprintf(full, sizeof full, "%s/%s", root, rel) >= (int)sizeof full ||
            lstat(full, &sb) != 0) {
            rc = -1;
        } else {
            const char kind = S_ISDIR(sb.st_mode) ? 'd' : S_ISREG(sb.st_mode) ? 'f' : 'o';
            snprintf(line, sizeof line, "%c %s", kind, rel);
            rc = strchr(rel, '\n') ? -1 : fn(ctx, line);
            if (!rc && kind == 'd')
                rc = walk_tree(root, rel, at + nl, cap, fn, ctx);
        }
        rel[rel_len] = '\0';
    }
    closedir(d);
    return rc;
}

static int list_line(void *ctx, const char *line)
{
    return fprintf((FILE *)ctx, "%s\n", line) < 0 ? -1 : 0;
}

/* DIR/.mrsusp-files listing everything under DIR; 0 or -1 (errno). */
static int write_list(const char *dir)
{
    char p[4096], rel[4096] = "";
    if (snprintf(p, sizeof p, "%s/" MRS_OUTPUT_LIST, dir) >= (int)sizeof p) {
        errno = ENAMETOOLONG;
        return -1;
    }
    FILE *f = fopen(p, "we");
    if (!f)
        return -1;
    fputs("# written by mrsusp: what this folder held when it was committed; --force\n"
          "# replaces the folder only when it holds nothing else\n",
          f);
    errno = 0;
    int rc = walk_tree(dir, rel, 0, sizeof rel, list_line, f);
    int e = errno ? errno : EIO;
    if (fclose(f) != 0 || rc != 0) {
        errno = e;
        return -1;
    }
    return 0;
}

typedef struct listed {
    const char *list; /* the list's text, every line framed by "\n" */
    char first[512];  /* the first entry not on it */
} listed;

static int check_line(void *ctx, const char *line)
{
    listed *l = ctx;
    char framed[4200];
    snprintf(framed, sizeof framed, "\n%s\n", line);
    if (strstr(l->list, framed))
        return 0;
    snprintf(l->first, sizeof l->first, "%s", line + 2);
    return 1;
}

/* 1 when everything under dir is on its list, 0 when not (*first names the
 * first entry that is not), -1 when there is no list or it cannot be read. */
static int only_listed(const char *dir, char *first, size_t cap)
{
    char p[4096], rel[4096] = "";
    if (snprintf(p, sizeof p, "%s/" MRS_OUTPUT_LIST, dir) >= (int)sizeof p)
        return -1;
    FILE *f = fopen(p, "re");
    if (!f)
        return -1;
    size_t len = 1, size = 4096;
    char *list = mrs_malloc(size);
    int ok = list != NULL;
    if (ok)
        list[0] = '\n';
    for (size_t got; ok && (got = fread(list + len, 1, size - len - 1, f)) > 0;) {
        len += got;
        if (size - len < 2) {
            char *grown = size < ((size_t)1 << 26) ? mrs_realloc(list, 2 * size) : NULL;
            ok = grown != NULL;
            if (ok) {
                list = grown;
                size *= 2;
            }
        }
    }
    ok = ok && !ferror(f);
    fclose(f);
    if (!ok) {
        mrs_free(list);
        return -1;
    }
    list[len] = '\0';
    listed l = {.list = list};
    int rc = walk_tree(dir, rel, 0, sizeof rel, check_line, &l);
    mrs_free(list);
    if (rc == 1) {
        snprintf(first, cap, "%s", l.first);
        return 0;
    }
    return rc == 0 ? 1 : -1;
}

static int rm_entry(const char *p, const struct stat *sb, int flag, struct FTW *ftw)
{
    (void)sb;
    (void)ftw;
    return (flag == FTW_DP ? rmdir(p) : unlink(p)) != 0 && errno != ENOENT ? -1 : 0;
}

/* Remove a folder tree we made (never follows symbolic links). */
static int remove_tree(const char *path)
{
    return nftw(path, rm_entry, 16, FTW_DEPTH | FTW_PHYS);
}

struct mrs_output_dir {
    char *final;
    char *tmp;
    int replace;
    int done;
};

/* Refuse what must not be replaced; *exists = 1 when final is a non-empty folder. */
static mrs_status check_final(const char *final, int replace, int *exists, mrs_error *err)
{
    *exists = 0;
    struct stat sb;
    if (lstat(final, &sb) != 0) {
        if (errno == ENOENT)
            return MRS_OK;
        int e = errno;
        return mrs_error_set(err, MRS_EIO, "cannot use output folder '%s': %s", final,
                             strerror(e));
    }
    if (!S_ISDIR(sb.st_mode))
        return mrs_error_set(err, MRS_EIO, "output folder '%s' exists and is not a folder",
                             final);
    int ne = dir_nonempty(final);
    if (ne < 0) {
        int e = errno;
        return mrs_error_set(err, MRS_EIO, "cannot read output folder '%s': %s", final,
                             strerror(e));
    }
    if (!ne)
        return MRS_OK;
    char marker[4096];
    if (mrs_path_join(marker, sizeof marker, final, MRS_OUTPUT_MARKER, err))
        return MRS_EINVAL;
    if (access(marker, F_OK) != 0)
        return mrs_error_set(err, MRS_EEXIST,
                             "output folder '%s' already holds files that mrsusp did not write; "
                             "give a new or empty folder",
                             final);
    if (!replace)
        return mrs_error_set(err, MRS_EEXIST,
                             "output folder '%s' already holds results; give a new folder, or "
                             "--force to replace them",
                             final);
    char first[512];
    int only = only_listed(final, first, sizeof first);
    if (only < 0)
        return mrs_error_set(err, MRS_EEXIST,
                             "output folder '%s' has no list of the files mrsusp wrote in it "
                             "(" MRS_OUTPUT_LIST "; older versions kept none), so --force cannot "
                             "tell them from yours; remove the folder yourself, or give a new "
                             "one",
                             final);
    if (!only)
        return mrs_error_set(err, MRS_EEXIST,
                             "output folder '%s' holds '%s', which mrsusp did not write there; "
                             "--force replaces only a folder of mrsusp's results: move it away, "
                             "or give a new folder",
                             final, first);
    *exists = 1;
    return MRS_OK;
}

static char *parent_of(const char *path)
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

/* "PATH.XXXXXX.tmp" (or ".old") with a fresh random part, as a new folder (0777 &
 * ~umask) when @p make; returns 0 or an errno. */
static int fresh_name(char *buf, size_t cap, const char *path, const char *suffix, int make,
                      const void *salt)
{
    int e = EEXIST;
    for (int attempt = 0; attempt < 100 && e == EEXIST; attempt++) {
        char rnd[7];
        mrs_io_random_letters(rnd, sizeof rnd, salt);
        snprintf(buf, cap, "%s.%s%s", path, rnd, suffix);
        if (!make)
            return access(buf, F_OK) == 0 ? EEXIST : 0;
        e = mkdir(buf, 0777) == 0 ? 0 : errno;
    }
    return e;
}

/*
 * Durability in one go. A file written into the temporary folder needs no
 * fsync of its own, nor of the folder, at its commit (atomic.c asks
 * mrs_io_in_staging): nothing in it is visible until the folder is renamed,
 * and the folder's commit first syncs every file in it (the figures gnuplot
 * wrote too) and the folder, then renames it and syncs the parent. The first
 * of those fsyncs commits the file system's journal for all of them: one
 * commit instead of two per file (identify's four files took 5.6 ms of
 * fsyncs). The marker, an empty file, says "staging" and is removed before
 * the rename.
 */
#define MRS_STAGING_MARKER MRS_STAGING_MARKER_NAME

/* DIR/.mrsusp-staging into p; 0, or -1 when the path is too long. */
static int marker_path(char *p, size_t cap, const char *dir)
{
    return snprintf(p, cap, "%s/" MRS_STAGING_MARKER, dir) < (int)cap ? 0 : -1;
}

static void mark_staging(const char *dir)
{
    char p[4096];
    if (marker_path(p, sizeof p, dir))
        return;
    int fd = open(p, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0)
        close(fd); /* without it the files sync themselves, as anywhere */
}

int mrs_io_in_staging(const char *dir)
{
    char p[4096];
    return marker_path(p, sizeof p, dir) == 0 && access(p, F_OK) == 0;
}

static int sync_entry(const char *p, const struct stat *sb, int flag, struct FTW *ftw)
{
    (void)sb;
    (void)ftw;
    if (flag != FTW_F && flag != FTW_DP)
        return 0;
    int fd = open(p, O_RDONLY | O_CLOEXEC | (flag == FTW_DP ? O_DIRECTORY : 0));
    if (fd < 0) /* unreadable (a umask without read): it cannot be synced, not a failure */
        return errno == EACCES || errno == EPERM ? 0 : -1;
    int rc = fsync(fd) != 0 && errno != EINVAL && errno != EROFS ? -1 : 0;
    close(fd);
    return rc;
}

/* Every file and folder of the tree durable, the folders after their files. */
static int sync_tree(const char *path)
{
    return nftw(path, sync_entry, 16, FTW_DEPTH | FTW_PHYS);
}

void mrs_io_sync_dir(const char *path)
{
    int fd = open(path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
        (void)fsync(fd);
        close(fd);
    }
}

mrs_output_dir *mrs_output_dir_create(const char *path, int replace, mrs_error *err)
{
    if (!path || !path[0]) {
        mrs_error_set(err, MRS_EINVAL, "empty output folder name");
        return NULL;
    }
    size_t n = strlen(path);
    while (n > 1 && path[n - 1] == '/')
        n--;
    mrs_output_dir *od = mrs_calloc(1, sizeof *od);
    char *final = od ? mrs_malloc(n + 1) : NULL;
    char *tmp = final ? mrs_malloc(n + 16) : NULL;
    if (!tmp) {
        mrs_free(final);
        mrs_free(od);
        mrs_error_set(err, MRS_ENOMEM, "%.*s: out of memory", (int)n, path);
        return NULL;
    }
    memcpy(final, path, n);
    final[n] = '\0';
    od->final = final;
    od->tmp = tmp;
    od->replace = replace;
    od->done = 1; /* nothing to remove until the folder exists */
    int exists;
    mrs_status st = check_final(final, replace, &exists, err);
    char *parent = st ? NULL : parent_of(final);
    if (!st && !parent)
        st = mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", final);
    if (!st)
        st = mrs_make_dir(parent, err);
    mrs_free(parent);
    if (!st) {
        int e = fresh_name(tmp, n + 16, final, ".tmp", 1, od);
        if (e)
            st = mrs_error_set(err, MRS_EIO, "cannot create a folder beside '%s': %s", final,
                               strerror(e));
        else {
            od->done = 0;
            mark_staging(tmp);
        }
    }
    if (st) {
        mrs_output_dir_destroy(od);
        return NULL;
    }
    return od;
}

const char *mrs_output_dir_path(const mrs_output_dir *od) { return od ? od->tmp : NULL; }
const char *mrs_output_dir_final(const mrs_output_dir *od) { return od ? od->final : NULL; }

mrs_status mrs_output_dir_commit(mrs_output_dir *od, mrs_error *err)
{
    if (!od)
        return mrs_error_set(err, MRS_EINVAL, "output folder: NULL");
    if (od->done)
        return mrs_error_set(err, MRS_EINVAL, "%s: already committed or aborted", od->final);
    int exists;
    mrs_status st = check_final(od->final, od->replace, &exists, err);
    if (st) {
        mrs_output_dir_abort(od);
        return st;
    }
    char marker[4096];
    if (marker_path(marker, sizeof marker, od->tmp) == 0)
        (void)unlink(marker);
    if (write_list(od->tmp) != 0) {
        int e = errno;
        mrs_output_dir_abort(od);
        return mrs_error_set(err, MRS_EIO, "%s: writing the list of its files failed: %s",
                             od->final, strerror(e));
    }
    if (sync_tree(od->tmp) != 0) {
        int e = errno;
        mrs_output_dir_abort(od);
        return mrs_error_set(err, MRS_EIO, "%s: syncing the results failed: %s", od->final,
                             strerror(e));
    }
    char *old = NULL;
    if (exists) {
        /* Move the old results aside first, so that a failing rename leaves
         * them where they were. */
        size_t n = strlen(od->final);
        old = mrs_malloc(n + 16);
        if (!old) {
            mrs_output_dir_abort(od);
            return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", od->final);
        }
        int e = fresh_name(old, n + 16, od->final, ".old", 0, od);
        if (e || rename(od->final, old) != 0) {
            e = e ? e : errno;
            mrs_free(old);
            mrs_output_dir_abort(od);
            return mrs_error_set(err, MRS_EIO, "cannot replace output folder '%s': %s",
                                 od->final, strerror(e));
        }
    } else {
        (void)rmdir(od->final); /* an empty folder given by the user */
    }
    if (rename(od->tmp, od->final) != 0) {
        int e = errno;
        if (old)
            (void)rename(old, od->final);
        mrs_free(old);
        mrs_output_dir_abort(od);
        return mrs_error_set(err, MRS_EIO, "cannot move the results into '%s': %s", od->final,
                             strerror(e));
    }
    od->done = 1;
    char *parent = parent_of(od->final);
    if (parent) { /* the rename durable (not worth failing the results over) */
        mrs_io_sync_dir(parent);
        mrs_free(parent);
    }
    if (old) {
        (void)remove_tree(old);
        mrs_free(old);
    }
    return MRS_OK;
}

void mrs_output_dir_abort(mrs_output_dir *od)
{
    if (!od || od->done)
        return;
    (void)remove_tree(od->tmp);
    od->done = 1;
}

void mrs_output_dir_destroy(mrs_output_dir *od)
{
    if (!od)
        return;
    mrs_output_dir_abort(od);
    mrs_free(od->final);
    mrs_free(od->tmp);
    mrs_free(od);
}
