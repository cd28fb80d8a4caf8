/*
 * MAT recording writer (SPEC §11): plain v5 and, with zlib, compressed v5
 * directly (mat5.c, each channel from the recording's array), v7.3 and the
 * rest through matio (mat_io.c reads). Layout written: one double column
 * vector per channel, scalar double `fs`, `units` = char row vector of
 * `channel = unit` lines, `metadata` = char row vector of `key = value`
 * lines (MATLAB shows them as text; a struct cannot hold keys that are not
 * identifiers, such as "params.k_t_fr"; a cell of strings trips a matio bug,
 * see write_pairs). Text is UTF-8 bytes.
 */
#include <errno.h>
#include <matio.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/statvfs.h>

#include "io_internal.h"
#include "mat5.h"
#include "matio_lazy.h"
#include "mrsusp/core.h"
#include "mrsusp/alloc.h"

static int valid_identifier(const char *s)
{
    size_t n = strlen(s);
    if (n == 0 || n > 63)
        return 0;
    if (!((s[0] >= 'a' && s[0] <= 'z') || (s[0] >= 'A' && s[0] <= 'Z')))
        return 0;
    for (size_t i = 1; i < n; i++) {
        char c = s[i];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '_'))
            return 0;
    }
    return 1;
}

/* `a[i] = b[i]` lines joined by line breaks into *text (mrs_malloc; NULL and
 * *len = 0 when n = 0). MRS_ENOMEM naming the path. */
static mrs_status pairs_text(const char *path, size_t n, const char *const *a,
                             const char *const *b, char **text, size_t *len, mrs_error *err)
{
    size_t cap = 0;
    for (size_t i = 0; i < n; i++)
        cap += strlen(a[i]) + strlen(b[i]) + 4;
    *text = NULL;
    *len = 0;
    if (cap == 0)
        return MRS_OK;
    char *t = mrs_malloc(cap + 1);
    if (!t)
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
    size_t w = 0;
    for (size_t i = 0; i < n; i++)
        w += (size_t)snprintf(t + w, cap + 1 - w, "%s%s = %s", i ? "\n" : "", a[i], b[i]);
    *text = t;
    *len = w;
    return MRS_OK;
}

/* `a[i] = b[i]` lines as one char row vector (skipped when n = 0). Why not a
 * cell of strings: matio 1.5.23 mis-reads cells holding an empty string after
 * a multi-byte UTF-8 one (returns NULL or crashes); plain text is robust. */
static mrs_status write_pairs(const mrs_matio_api *mx, mat_t *mat, const char *path,
                              const char *name, size_t n,
                              const char *const *a, const char *const *b,
                              enum matio_compression comp, mrs_error *err)
{
    char *text;
    size_t w;
    mrs_status st = pairs_text(path, n, a, b, &text, &w, err);
    if (st || !text)
        return st;
    size_t dims[2] = {1, w};
    matvar_t *v = mx->VarCreate(name, MAT_C_CHAR, MAT_T_UTF8, 2, dims, text,
                                MAT_F_DONT_COPY_DATA);
    int rc = v ? mx->VarWrite(mat, v, comp) : -1;
    if (v)
        mx->VarFree(v);
    mrs_free(text);
    if (rc != 0)
        return mrs_error_set(err, v ? MRS_EIO : MRS_ENOMEM, "%s: writing variable '%s' failed",
                             path, name);
    return MRS_OK;
}

/* matio does not report failed writes (a full disk gave a truncated file and
 * success, issue 6): read the written file's structure back before the
 * rename: every variable present, none cut short. A v5 file's top-level
 * elements are its variables (counted by mrs_mat5_check_complete); a v7.3 file's
 * are counted by matio (@p mx; NULL for a v5 file). */
static mrs_status verify_written(const mrs_matio_api *mx, const char *tmp, const char *path,
                                 size_t nvars, mrs_error *err)
{
    FILE *f = fopen(tmp, "rb");
    size_t n5 = 0;
    mrs_status st = f ? mrs_mat5_check_complete(f, path, &n5, err)
                      : mrs_error_set(err, MRS_EIO, "%s: cannot read back the written file: %s",
                                      path, strerror(errno));
    if (f)
        fclose(f);
    size_t n = n5;
    mat_t *mat = st || !mx ? NULL : mx->Open(tmp, MAT_ACC_RDONLY);
    if (mat) {
        matvar_t *v;
        for (n = 0; (v = mx->VarReadNextInfo(mat)) != NULL; n++)
            mx->VarFree(v);
        mx->Close(mat);
    }
    if (!st && n != nvars)
        st = mrs_error_set(err, MRS_EIO,
                           "%s: writing the MAT file failed: %zu of %zu variables read back "
                           "(disk full?)",
                           path, n, nvars);
    if (st && err && err->code == MRS_EFORMAT) /* a cut-short write: an I/O error */
        err->code = st = MRS_EIO;
    return st;
}

/* The recording through matio (v7.3, and v5 where the direct writer is not
 * available): every channel, fs, units, metadata. *nvars: variables written. */
/* Room for a v7.3 file of the recording where @p tmp lies (its folder),
 * before HDF5 writes it: HDF5 that runs out of space mid-file leaves its
 * file open inside the library, and closing it at exit crashed the process
 * (SIGSEGV in H5F__close_cb) after the error was printed. */
static mrs_status room_for_v73(const mrs_recording *rec, const char *tmp, const char *path,
                               mrs_error *err)
{
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", tmp);
    char *sl = strrchr(dir, '/');
    if (sl)
        *(sl == dir ? sl + 1 : sl) = '\0';
    else
        snprintf(dir, sizeof dir, ".");
    struct statvfs vf;
    if (statvfs(dir, &vf) != 0)
        return MRS_OK; /* unknown: HDF5 will tell */
    const double need = 8.0 * (double)mrs_recording_length(rec) *
                            (double)mrs_recording_channel_count(rec) +
                        (double)(1u << 20); /* the channels, and HDF5's own structures */
    const double have = (double)vf.f_bavail * (double)vf.f_frsize;
    if (have < need)
        return mrs_error_set(err, MRS_EIO,
                             "%s: not enough space for the v7.3 file: about %.1f MB needed, "
                             "%.1f MB free",
                             path, need / 1e6, have / 1e6);
    return MRS_OK;
}

static mrs_status write_matio(const mrs_matio_api *mx, const mrs_recording *rec,
                              const char *tmp, const char *path,
                              mrs_mat_version version, const char **a, const char **b,
                              const mrs_progress *pg, size_t *nvars, mrs_error *err)
{
    const size_t nch = mrs_recording_channel_count(rec), n = mrs_recording_length(rec);
    const size_t nmd = mrs_recording_meta_count(rec);
    enum mat_ft ft = version == MRS_MAT_V73 ? MAT_FT_MAT73 : MAT_FT_MAT5;
    if (ft == MAT_FT_MAT73) {
        mrs_status room = room_for_v73(rec, tmp, path, err);
        if (room)
            return room;
    }
    enum matio_compression comp =
        version == MRS_MAT_V5_UNCOMPRESSED ? MAT_COMPRESSION_NONE : MAT_COMPRESSION_ZLIB;
    mrs_status st = MRS_OK;
    mat_t *mat = mx->CreateVer(tmp, NULL, ft);
    if (!mat)
        st = mrs_error_set(err, ft == MAT_FT_MAT73 ? MRS_EUNSUPPORTED : MRS_EIO,
                           "%s: matio cannot create the file%s", path,
                           ft == MAT_FT_MAT73 ? " (this matio may lack v7.3/HDF5 support)" : "");
    for (size_t k = 0; k < nch && !st; k++) {
        if (mrs_progress_report(pg, (double)k / (double)nch, "write")) {
            st = mrs_error_set(err, MRS_EINTERRUPTED, "%s: interrupted while writing", path);
            break;
        }
        size_t dims[2] = {n, 1};
        matvar_t *v = mx->VarCreate(mrs_recording_channel_name(rec, k), MAT_C_DOUBLE,
                                    MAT_T_DOUBLE, 2, dims,
                                    (void *)(uintptr_t)mrs_recording_channel_data_const(rec, k),
                                    MAT_F_DONT_COPY_DATA);
        if (!v) {
            st = mrs_error_set(err, MRS_ENOMEM, "%s: cannot build variable '%s'", path,
                               mrs_recording_channel_name(rec, k));
            break;
        }
        if (mx->VarWrite(mat, v, comp) != 0)
            st = mrs_error_set(err, MRS_EIO, "%s: writing variable '%s' failed (disk full?)",
                               path, mrs_recording_channel_name(rec, k));
        mx->VarFree(v);
    }
    if (!st) {
        double fs = mrs_recording_fs(rec);
        size_t dims[2] = {1, 1};
        matvar_t *v = mx->VarCreate("fs", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, &fs,
                                    MAT_F_DONT_COPY_DATA);
        if (!v || mx->VarWrite(mat, v, comp) != 0)
            st = mrs_error_set(err, MRS_EIO, "%s: writing variable 'fs' failed", path);
        if (v)
            mx->VarFree(v);
    }
    if (!st) {
        for (size_t k = 0; k < nch; k++) {
            a[k] = mrs_recording_channel_name(rec, k);
            b[k] = mrs_recording_channel_unit(rec, k);
        }
        st = write_pairs(mx, mat, path, "units", nch, a, b, comp, err);
    }
    if (!st) {
        for (size_t k = 0; k < nmd; k++) {
            a[k] = mrs_recording_meta_key(rec, k);
            b[k] = mrs_recording_meta_value(rec, k);
        }
        st = write_pairs(mx, mat, path, "metadata", nmd, a, b, comp, err);
    }
    if (mat && mx->Close(mat) != 0 && !st)
        st = mrs_error_set(err, MRS_EIO, "%s: closing the MAT file failed", path);
    *nvars = nch + 2 + (nmd ? 1 : 0);
    return st;
}

/* The same variables in the same layout without matio (mat5.c): each channel
 * written from the recording's array in one call; compressed, two channels
 * at a time. */
static mrs_status write_direct(const mrs_recording *rec, const char *tmp, const char *path,
                               int compress, const char **a, const char **b, size_t *nvars,
                               mrs_error *err)
{
    const size_t nch = mrs_recording_channel_count(rec), n = mrs_recording_length(rec);
    const size_t nmd = mrs_recording_meta_count(rec);
    const double fs = mrs_recording_fs(rec);
    char *units = NULL, *meta = NULL;
    size_t lu = 0, lm = 0, nv = 0;
    mrs_mat5_var *v = mrs_calloc(nch + 3, sizeof *v);
    if (!v)
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
    for (size_t k = 0; k < nch; k++) {
        a[k] = mrs_recording_channel_name(rec, k);
        b[k] = mrs_recording_channel_unit(rec, k);
        v[nv++] = (mrs_mat5_var){a[k], MRS_MX_DOUBLE, n, 1,
                                 mrs_recording_channel_data_const(rec, k), n * sizeof(double)};
    }
    v[nv++] = (mrs_mat5_var){"fs", MRS_MX_DOUBLE, 1, 1, &fs, sizeof fs};
    mrs_status st = pairs_text(path, nch, a, b, &units, &lu, err);
    if (!st && units)
        v[nv++] = (mrs_mat5_var){"units", MRS_MX_CHAR, 1, lu, units, lu};
    const char **ka = a + nch, **kb = b + nch; /* the keys after the channel names */
    for (size_t k = 0; k < nmd; k++) {
        ka[k] = mrs_recording_meta_key(rec, k);
        kb[k] = mrs_recording_meta_value(rec, k);
    }
    if (!st)
        st = pairs_text(path, nmd, ka, kb, &meta, &lm, err);
    if (!st && meta)
        v[nv++] = (mrs_mat5_var){"metadata", MRS_MX_CHAR, 1, lm, meta, lm};
    if (!st)
        st = mrs_mat5_write(tmp, path, v, nv, compress, err);
    mrs_free(units);
    mrs_free(meta);
    mrs_free(v);
    *nvars = nv;
    return st;
}

mrs_status mrs_mat_write(const mrs_recording *rec, const char *path, const mrs_io_options *opt,
                         mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!rec || !path)
        return mrs_error_set(err, MRS_EINVAL, "mrs_mat_write: NULL argument");
    mrs_library_init();
    mrs_io_options o;
    mrs_io_options_resolve(opt, &o);
    size_t nch = mrs_recording_channel_count(rec);
    if (nch == 0)
        return mrs_error_set(err, MRS_EINVAL, "%s: the recording has no channels", path);
    if (o.mat_version != MRS_MAT_V5 && o.mat_version != MRS_MAT_V5_UNCOMPRESSED &&
        o.mat_version != MRS_MAT_V73)
        return mrs_error_set(err, MRS_EINVAL, "%s: unknown MAT version %d", path,
                             (int)o.mat_version);
    for (size_t k = 0; k < nch; k++) {
        const char *nm = mrs_recording_channel_name(rec, k);
        if (!valid_identifier(nm))
            return mrs_error_set(err, MRS_EINVAL,
                                 "%s: channel '%s' is not a valid MATLAB variable name (letter, "
                                 "then letters, digits, '_'; at most 63)",
                                 path, nm);
        if (!strcmp(nm, "fs") || !strcmp(nm, "Fs") || !strcmp(nm, "metadata") ||
            !strcmp(nm, "units"))
            return mrs_error_set(err, MRS_EINVAL,
                                 "%s: channel name '%s' is reserved in MAT files", path, nm);
    }
    size_t nmd = mrs_recording_meta_count(rec);
    for (size_t k = 0; k < nmd; k++) {
        const char *key = mrs_recording_meta_key(rec, k), *v = mrs_recording_meta_value(rec, k);
        if (!key[0] || strchr(key, '\n') || strstr(key, " = ") || strchr(v, '\n'))
            return mrs_error_set(err, MRS_EINVAL,
                                 "%s: metadata key '%s' cannot be written as a 'key = value' "
                                 "line (empty key, ' = ' in the key or a line break)",
                                 path, key);
    }

    const char **a = mrs_calloc(2 * (nch + nmd) + 1, sizeof *a);
    const char **b = mrs_calloc(2 * (nch + nmd) + 1, sizeof *b);
    mrs_atomic_file *af = (a && b) ? mrs_atomic_file_create(path, err) : NULL;
    if (!af) {
        mrs_free(a);
        mrs_free(b);
        return (a && b) ? (err->code)
                        : mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
    }
    size_t nvars = 0;
    mrs_status st = MRS_OK;
    const int direct = o.mat_version != MRS_MAT_V73 && mrs_mat5_native() &&
                       (o.mat_version == MRS_MAT_V5_UNCOMPRESSED || mrs_mat5_can_compress());
    if (direct && mrs_progress_report(&o.progress, 0.0, "write"))
        st = mrs_error_set(err, MRS_EINTERRUPTED, "%s: interrupted while writing", path);
    else if (direct)
        st = write_direct(rec, mrs_atomic_file_temp_path(af), path,
                          o.mat_version == MRS_MAT_V5, a, b, &nvars, err);
    const mrs_matio_api *mx = direct || st ? NULL : mrs_matio(path, err);
    if (!direct && !st && !mx)
        st = err->code;
    else if (!direct && !st)
        st = write_matio(mx, rec, mrs_atomic_file_temp_path(af), path, o.mat_version, a, b,
                         &o.progress, &nvars, err);
    if (!st && mrs_progress_report(&o.progress, 1.0, "write"))
        st = mrs_error_set(err, MRS_EINTERRUPTED, "%s: interrupted while writing", path);
    if (!st) /* a v5 file counts its own variables; v7.3 needs matio */
        st = verify_written(o.mat_version == MRS_MAT_V73 ? mx : NULL,
                            mrs_atomic_file_temp_path(af), path, nvars, err);
    if (!st)
        st = mrs_atomic_file_commit(af, err);
    mrs_atomic_file_destroy(af);
    mrs_free(a);
    mrs_free(b);
    return st;
}
