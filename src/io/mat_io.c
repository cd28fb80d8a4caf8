/*
 * MAT recording reader/writer (matio; SPEC §11). v5 (compressed or not) and
 * v7.3: this Debian matio (1.5.23) is built with HDF5, so both are read and
 * written (MRS_MAT_V73 writes v7.3).
 * Layout written: one double column vector per channel, scalar double `fs`,
 * `units` = char row vector of `channel = unit` lines, `metadata` = char row
 * vector of `key = value` lines (MATLAB shows them as text; a struct cannot
 * hold keys that are not identifiers, such as "params.k_t_fr"; a cell of
 * strings trips a matio bug, see write_pairs). Text is UTF-8 bytes.
 */
#include <errno.h>
#include <math.h>
#include <matio.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io_internal.h"
#include "core/alloc_internal.h"
#include "mat5.h"
#include "matio_lazy.h"
#include "par2.h"
#include "mrsusp/core.h"
#include "mrsusp/alloc.h"

static const char *class_name(enum matio_classes c)
{
    switch (c) {
    case MAT_C_EMPTY: return "empty";
    case MAT_C_CELL: return "cell";
    case MAT_C_STRUCT: return "struct";
    case MAT_C_OBJECT: return "object";
    case MAT_C_CHAR: return "char";
    case MAT_C_SPARSE: return "sparse";
    case MAT_C_FUNCTION: return "function handle";
    case MAT_C_OPAQUE: return "opaque";
    default: return "numeric";
    }
}

static int is_numeric(enum matio_classes c) { return c >= MAT_C_DOUBLE && c <= MAT_C_UINT64; }

/* Bytes per element of a numeric class (Mat_SizeOfClass, without matio:
 * the direct reader judges its variables with this code too). */
static size_t class_bytes(enum matio_classes c)
{
    switch (c) {
    case MAT_C_DOUBLE:
    case MAT_C_INT64:
    case MAT_C_UINT64: return 8;
    case MAT_C_SINGLE:
    case MAT_C_INT32:
    case MAT_C_UINT32: return 4;
    case MAT_C_INT16:
    case MAT_C_UINT16: return 2;
    default: return 1;
    }
}

/* element i of a real numeric variable, as double */
static double elem(const matvar_t *v, size_t i)
{
    switch (v->class_type) {
    case MAT_C_DOUBLE: return ((const double *)v->data)[i];
    case MAT_C_SINGLE: return (double)((const float *)v->data)[i];
    case MAT_C_INT8: return (double)((const int8_t *)v->data)[i];
    case MAT_C_UINT8: return (double)((const uint8_t *)v->data)[i];
    case MAT_C_INT16: return (double)((const int16_t *)v->data)[i];
    case MAT_C_UINT16: return (double)((const uint16_t *)v->data)[i];
    case MAT_C_INT32: return (double)((const int32_t *)v->data)[i];
    case MAT_C_UINT32: return (double)((const uint32_t *)v->data)[i];
    case MAT_C_INT64: return (double)((const int64_t *)v->data)[i];
    case MAT_C_UINT64: return (double)((const uint64_t *)v->data)[i];
    default: return NAN;
    }
}

/* Text of a char variable as UTF-8: 8-bit data is taken as UTF-8 bytes,
 * 16-bit data as UTF-16 (matio's v7.3 reader gives that) and encoded. */
static char *char_text(const matvar_t *v)
{
    if (!v || v->class_type != MAT_C_CHAR || v->rank != 2 || (v->dims[0] > 1 && v->dims[1] > 1))
        return NULL;
    size_t n = v->dims[0] * v->dims[1];
    int wide = v->data_type == MAT_T_UINT16 || v->data_type == MAT_T_UTF16 ||
               v->data_type == MAT_T_INT16;
    char *s = mrs_malloc(3 * n + 1);
    if (!s)
        return NULL;
    size_t w = 0;
    for (size_t i = 0; i < n; i++) {
        if (!wide) {
            s[w++] = (char)((const uint8_t *)v->data)[i];
            continue;
        }
        const uint16_t *u = v->data;
        uint32_t c = u[i];
        if (c >= 0xD800 && c < 0xDC00 && i + 1 < n && u[i + 1] >= 0xDC00 && u[i + 1] < 0xE000) {
            c = 0x10000 + ((c - 0xD800) << 10) + (uint32_t)(u[i + 1] - 0xDC00);
            i++;
        }
        if (c < 0x80) {
            s[w++] = (char)c;
        } else if (c < 0x800) {
            s[w++] = (char)(0xC0 | (c >> 6));
            s[w++] = (char)(0x80 | (c & 0x3F));
        } else if (c < 0x10000) {
            s[w++] = (char)(0xE0 | (c >> 12));
            s[w++] = (char)(0x80 | ((c >> 6) & 0x3F));
            s[w++] = (char)(0x80 | (c & 0x3F));
        } else { /* 4 bytes from 2 units: fits the 6 reserved */
            s[w++] = (char)(0xF0 | (c >> 18));
            s[w++] = (char)(0x80 | ((c >> 12) & 0x3F));
            s[w++] = (char)(0x80 | ((c >> 6) & 0x3F));
            s[w++] = (char)(0x80 | (c & 0x3F));
        }
    }
    s[w] = '\0';
    return s;
}

static void where_sample(void *ctx, size_t sample, char *buf, size_t size)
{
    (void)ctx;
    snprintf(buf, size, ": variable 't', sample %zu", sample + 1);
}

typedef struct pending {
    char *name;
    double *data;
    size_t n;
    int view; /* data is in the file's mapping (not owned) */
} pending;

typedef struct rd {
    pending *p;
    size_t np, cap;
} rd;

/* A channel's samples: owned (freed on error) or, with @p view, in the
 * file's mapping. */
static mrs_status push_data(rd *r, const char *path, const char *name, double *data, size_t n,
                            int view, mrs_error *err)
{
    if (r->np == r->cap) {
        size_t nc = r->cap ? 2 * r->cap : 16;
        pending *q = mrs_realloc(r->p, nc * sizeof *q);
        if (!q) {
            if (!view)
                mrs_free(data);
            return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
        }
        r->p = q;
        r->cap = nc;
    }
    char *nm = mrs_strdup(name);
    if (!nm) {
        if (!view)
            mrs_free(data);
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
    }
    r->p[r->np++] = (pending){nm, data, n, view};
    return MRS_OK;
}

static mrs_status push(rd *r, const char *path, const char *name, double *data, size_t n,
                       mrs_error *err)
{
    return push_data(r, path, name, data, n, 0, err);
}

static void free_pairs(char **s, size_t n)
{
    for (size_t i = 0; s && i < 2 * n; i++)
        mrs_free(s[i]);
    mrs_free(s);
}

/* Read a `key = value` line text (char row vector) into 2*N strings: keys
 * s[0..N-1], values s[N..2N-1]. */
static mrs_status read_pairs(const char *path, matvar_t *v, char ***pairs, size_t *np,
                             mrs_error *err)
{
    *pairs = NULL;
    *np = 0;
    size_t ne = v->rank == 2 ? v->dims[0] * v->dims[1] : 0;
    if (v->class_type != MAT_C_CHAR || v->rank != 2 || (v->dims[0] > 1 && v->dims[1] > 1))
        return mrs_error_set(err, MRS_EFORMAT,
                             "%s: variable '%s' must be a char row vector of 'key = value' "
                             "lines (as mrsusp writes it)",
                             path, v->name);
    /* A corrupt file can give fewer data bytes than its dimensions claim
     * (found by fuzz_mat: fuzz/corpus/mat/regress_char_overread.mat). */
    int wide = v->data_type == MAT_T_UINT16 || v->data_type == MAT_T_UTF16 ||
               v->data_type == MAT_T_INT16;
    if (ne && (!v->data || v->nbytes / (wide ? 2 : 1) < ne))
        return mrs_error_set(err, MRS_EFORMAT,
                             "%s: variable '%s' holds less text than its dimensions claim "
                             "(corrupt file)",
                             path, v->name);
    char *text = ne ? char_text(v) : mrs_strdup("");
    if (!text)
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
    size_t lines = 0;
    for (char *q = text; *q; q++)
        lines += *q == '\n';
    lines++;
    char **out = mrs_calloc(2 * lines + 1, sizeof *out);
    if (!out) {
        mrs_free(text);
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
    }
    size_t n = 0, lineno = 0;
    mrs_status st = MRS_OK;
    char *line = text;
    while (line && !st) {
        char *nl = strchr(line, '\n');
        if (nl)
            *nl = '\0';
        lineno++;
        if (*line) {
            char *eq = strstr(line, " = ");
            if (!eq) {
                st = mrs_error_set(err, MRS_EFORMAT,
                                   "%s: variable '%s' line %zu is not 'key = value'", path,
                                   v->name, lineno);
                break;
            }
            *eq = '\0';
            out[n] = mrs_strdup(line);
            out[lines + n] = mrs_strdup(eq + 3);
            n++;
            if (!out[n - 1] || !out[lines + n - 1])
                st = mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
        }
        line = nl ? nl + 1 : NULL;
    }
    mrs_free(text);
    if (st) {
        for (size_t i = 0; i < 2 * lines; i++)
            mrs_free(out[i]);
        mrs_free(out);
        return st;
    }
    /* compact: values right after the N keys */
    for (size_t i = 0; i < n; i++)
        out[n + i] = out[lines + i];
    for (size_t i = 2 * n; i < 2 * lines; i++)
        out[i] = NULL;
    *pairs = out;
    *np = n;
    return MRS_OK;
}

/* matio stops without an error at a v5 variable cut short by the end of the
 * file, so a truncated file would read as a valid recording with fewer
 * variables (issue 6). Walk the top-level data elements (8-byte tags: type,
 * byte count; next element after 8 + count bytes) and refuse a file whose
 * last element runs past its end. Only for v5 headers (version 0x0100). */
static mrs_status check_v5_complete(FILE *f, const char *path, size_t *count, mrs_error *err)
{
    if (count)
        *count = 0;
    unsigned char h[128];
    if (fread(h, 1, sizeof h, f) != sizeof h)
        return MRS_OK; /* too short for v5: matio decides */
    int le = h[126] == 'I' && h[127] == 'M', be = h[126] == 'M' && h[127] == 'I';
    unsigned ver = le ? (unsigned)(h[124] | h[125] << 8) : (unsigned)(h[124] << 8 | h[125]);
    if ((!le && !be) || ver != 0x0100 || fseek(f, 0, SEEK_END) != 0)
        return MRS_OK;
    long size = ftell(f);
    long at = 128;
    for (int k = 1; size >= 0 && at + 8 <= size; k++) {
        unsigned char t[8];
        if (fseek(f, at, SEEK_SET) != 0 || fread(t, 1, 8, f) != 8)
            break;
        uint32_t type = le ? (uint32_t)t[0] | (uint32_t)t[1] << 8 | (uint32_t)t[2] << 16 |
                                 (uint32_t)t[3] << 24
                           : (uint32_t)t[3] | (uint32_t)t[2] << 8 | (uint32_t)t[1] << 16 |
                                 (uint32_t)t[0] << 24;
        uint32_t nb = le ? (uint32_t)t[4] | (uint32_t)t[5] << 8 | (uint32_t)t[6] << 16 |
                               (uint32_t)t[7] << 24
                         : (uint32_t)t[7] | (uint32_t)t[6] << 8 | (uint32_t)t[5] << 16 |
                               (uint32_t)t[4] << 24;
        /* At the top level a v5 file holds only variables: miMATRIX (14) or
         * miCOMPRESSED (15). Anything else is damage, which matio may take
         * for a huge variable and clear memory for before failing. */
        if (type != 14 && type != 15)
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s: corrupt MAT file: element %d (at byte %ld) is not a "
                                 "variable (data type %lu)",
                                 path, k, at, (unsigned long)type);
        if ((long long)at + 8 + nb > (long long)size)
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s: truncated MAT file: variable %d (at byte %ld) needs %lu "
                                 "bytes, only %ld remain",
                                 path, k, at, (unsigned long)nb, size - at - 8);
        at += 8 + (long)nb;
        if (count)
            (*count)++;
    }
    return MRS_OK;
}

/* The reader's state between its steps. */
typedef struct mat_rd {
    const char *path;
    mrs_io_options o;
    rd r;                 /* channels read so far */
    char **meta, **units; /* `metadata` and `units` pairs */
    size_t nmeta, nunits;
    double fs_file;       /* the file's sample-rate variable, 0 if none */
    const char *fs_name;  /* "variable 'fs'", for the sample-rate choice */
    const char *fs_var;   /* "fs" or "Fs" */
    size_t nvars;
    size_t file_size; /* bytes (0: unknown) */
    int all_finite; /* every channel seen finite while read (the direct reader) */
    struct file_map *map; /* the file mapped (the direct reader), until the recording holds it */
    mrs_error *err;
} mat_rd;

/* A plain file mapped copy-on-write (issue 11): its double vectors become
 * the recording's channels where they lie, without a copy. On a virtual
 * machine the first touch of fresh memory costs more than the copy into it
 * (a page fault per 4 KiB, 350 MB/s here), while pages of the page cache
 * are mapped many at a time (3-4 GB/s). Private and writable, so a caller
 * that changes samples (unit conversion, interpolation) changes its own
 * copy of those pages, never the file. */
typedef struct file_map {
    void *p;
    size_t len;
} file_map;

static void file_unmap(void *held)
{
    file_map *fm = held;
    if (fm) {
        munmap(fm->p, fm->len);
        mrs_free(fm);
    }
}

static void mat_rd_free(mat_rd *m)
{
    for (size_t k = 0; k < m->r.np; k++) {
        mrs_free(m->r.p[k].name);
        if (!m->r.p[k].view)
            mrs_free(m->r.p[k].data);
    }
    file_unmap(m->map);
    mrs_free(m->r.p);
    free_pairs(m->meta, m->nmeta);
    free_pairs(m->units, m->nunits);
}

/* Before matio: the path is a readable file, not a folder, and a v5 file
 * is not cut short (matio would read it as a shorter recording). Read from
 * the file's mapping when there is one: through stdio, its element walk
 * started the kernel's readahead (8 MiB windows here) into small pages,
 * which then kept the mapping's huge-page advice from taking effect. */
static mrs_status probe(const char *path, const file_map *fm, mrs_error *err)
{
    FILE *probe = fm ? fmemopen(fm->p, fm->len, "rb") : NULL;
    if (!probe)
        probe = fopen(path, "rb");
    if (!probe)
        return mrs_error_set(err, errno == ENOENT ? MRS_ENOTFOUND : MRS_EIO,
                             "%s: cannot open: %s", path, strerror(errno));
    struct stat sb;
    if (fstat(fileno(probe), &sb) == 0 && S_ISDIR(sb.st_mode)) {
        fclose(probe);
        return mrs_error_set(err, MRS_EIO, "%s: is a folder, not a MAT file", path);
    }
    mrs_status trunc = check_v5_complete(probe, path, NULL, err);
    fclose(probe);
    return trunc;
}

/* matio allocates what the header claims before reading: refuse a claim
 * over the reader's limits first (a 2 kB file claimed 2^49 elements;
 * issue 6). */
static mrs_status check_claim(const mat_rd *m, matvar_t *info, const char *name)
{
    size_t claim = 1, limit = m->o.max_samples;
    if (m->o.split_matrix)
        limit = m->o.max_channels > SIZE_MAX / limit ? SIZE_MAX : limit * m->o.max_channels;
    for (int k = 0; k < info->rank && info->dims; k++)
        claim = info->dims[k] && claim > SIZE_MAX / info->dims[k] ? SIZE_MAX
                                                                  : claim * info->dims[k];
    if (claim > limit)
        return mrs_error_set(m->err, MRS_ERANGE,
                             "%s: variable '%s' claims %zu elements, over the reader's limit %zu "
                             "(corrupt header?)",
                             m->path, name, claim, limit);
    /* Nor more than the file can hold: an element takes at least a byte
     * stored plainly, and zlib (v5 compressed; HDF5's deflate) packs at most
     * 1032 bytes into one. A 700-byte file claiming 10^8 doubles otherwise
     * makes matio clear a gigabyte before it finds the data missing. */
    const size_t ratio = info->compression == MAT_COMPRESSION_NONE ? 1 : 1032;
    if (m->file_size && claim / ratio > m->file_size)
        return mrs_error_set(m->err, MRS_EFORMAT,
                             "%s: variable '%s' claims %zu elements, more than the file's %zu "
                             "bytes can hold (truncated or corrupt file)",
                             m->path, name, claim, m->file_size);
    return MRS_OK;
}

/* A scalar `fs` or `Fs`: the sample rate ('fs' first whatever the file's
 * order: v7.3 sorts them). */
static mrs_status rate_variable(mat_rd *m, const matvar_t *v, const char *name, size_t total)
{
    if (total != 1 || !(elem(v, 0) > 0.0) || !isfinite(elem(v, 0)))
        return mrs_error_set(m->err, MRS_EFORMAT,
                             "%s: variable '%s' must be a positive scalar sample rate [Hz]",
                             m->path, name);
    if (m->fs_var)
        return mrs_error_set(m->err, MRS_EFORMAT, "%s: two sample-rate variables '%s' and '%s'",
                             m->path, strcmp(m->fs_var, name) == 0 ? name : "fs",
                             strcmp(m->fs_var, name) == 0 ? name : "Fs");
    m->fs_file = elem(v, 0);
    m->fs_var = strcmp(name, "fs") == 0 ? "fs" : "Fs";
    m->fs_name = strcmp(name, "fs") == 0 ? "variable 'fs'" : "variable 'Fs'";
    return MRS_OK;
}

/* A vector: one channel. */
static mrs_status vector_variable(mat_rd *m, const matvar_t *v, const char *name, size_t total)
{
    if (total > m->o.max_samples)
        return mrs_error_set(m->err, MRS_ERANGE,
                             "%s: variable '%s' has %zu samples, over the limit %zu", m->path,
                             name, total, m->o.max_samples);
    double *d = mrs_malloc(total * sizeof *d);
    if (!d)
        return mrs_error_set(m->err, MRS_ENOMEM, "%s: out of memory for '%s'", m->path, name);
    for (size_t i = 0; i < total; i++)
        d[i] = elem(v, i);
    return push(&m->r, m->path, name, d, total, m->err);
}

/* A matrix split into channels NAME_1..NAME_k: the longer dimension is
 * time; one channel per row or column. */
static mrs_status matrix_variable(mat_rd *m, const matvar_t *v, const char *name, size_t rows,
                                  size_t cols)
{
    int by_col = rows >= cols;
    size_t nchan = by_col ? cols : rows, len = by_col ? rows : cols;
    if (len > m->o.max_samples || nchan > m->o.max_channels)
        return mrs_error_set(m->err, MRS_ERANGE,
                             "%s: variable '%s' (%zux%zu) exceeds the reader's limits", m->path,
                             name, rows, cols);
    mrs_status st = MRS_OK;
    for (size_t j = 0; j < nchan && !st; j++) {
        double *d = mrs_malloc(len * sizeof *d);
        char cn[96];
        snprintf(cn, sizeof cn, "%s_%zu", name, j + 1);
        if (!d)
            return mrs_error_set(m->err, MRS_ENOMEM, "%s: out of memory for '%s'", m->path, name);
        for (size_t i = 0; i < len; i++)
            d[i] = elem(v, by_col ? j * rows + i : j + i * rows);
        st = push(&m->r, m->path, cn, d, len, m->err);
    }
    return st;
}

/* A numeric variable: the sample rate, a channel, or a matrix of them;
 * everything else refused with its name. */
static mrs_status numeric_variable(mat_rd *m, const matvar_t *v, const char *name)
{
    size_t rows = v->rank >= 1 ? v->dims[0] : 0, cols = v->rank >= 2 ? v->dims[1] : 1;
    size_t total = 1;
    for (int k = 0; k < v->rank; k++)
        total *= v->dims[k];
    if (!is_numeric(v->class_type))
        return mrs_error_set(m->err, MRS_EFORMAT,
                             "%s: variable '%s' is a %s array; only real numeric vectors (and "
                             "a scalar fs) are recording channels",
                             m->path, name, class_name(v->class_type));
    if (v->isComplex)
        return mrs_error_set(m->err, MRS_EFORMAT, "%s: variable '%s' is complex", m->path, name);
    if (total == 0 || !v->data)
        return mrs_error_set(m->err, MRS_EFORMAT, "%s: variable '%s' is empty", m->path, name);
    if (v->nbytes / class_bytes(v->class_type) < total)
        return mrs_error_set(m->err, MRS_EFORMAT,
                             "%s: variable '%s' holds fewer numbers than its dimensions claim "
                             "(corrupt file)",
                             m->path, name);
    if (v->rank > 2)
        return mrs_error_set(m->err, MRS_EFORMAT,
                             "%s: variable '%s' has %d dimensions; channels are vectors", m->path,
                             name, v->rank);
    if (strcmp(name, "fs") == 0 || strcmp(name, "Fs") == 0)
        return rate_variable(m, v, name, total);
    if (rows == 1 || cols == 1)
        return vector_variable(m, v, name, total);
    if (!m->o.split_matrix)
        return mrs_error_set(m->err, MRS_EFORMAT,
                             "%s: variable '%s' is a %zux%zu matrix, not a vector "
                             "(--split-matrix makes it channels %s_1, %s_2, ...)",
                             m->path, name, rows, cols, name, name);
    return matrix_variable(m, v, name, rows, cols);
}

/* One variable, read: the metadata or units text, or a numeric one. */
static mrs_status one_variable(mat_rd *m, matvar_t *v, const char *name)
{
    if (strcmp(name, "metadata") == 0 || strcmp(name, "units") == 0) {
        int is_meta = name[0] == 'm';
        if ((is_meta && m->meta) || (!is_meta && m->units))
            return mrs_error_set(m->err, MRS_EFORMAT, "%s: variable '%s' twice", m->path, name);
        return read_pairs(m->path, v, is_meta ? &m->meta : &m->units,
                          is_meta ? &m->nmeta : &m->nunits, m->err);
    }
    return numeric_variable(m, v, name);
}

/* A vector the caller did not ask for (mrs_io_options.channels). */
static int unwanted(const mat_rd *m, const char *name, size_t rows, size_t cols)
{
    const char *list = m->o.channels;
    if (!list || (rows > 1 && cols > 1) || !strcmp(name, "fs") || !strcmp(name, "Fs") ||
        !strcmp(name, "units") || !strcmp(name, "metadata") || !strcmp(name, "t") ||
        (m->o.time_channel && !strcmp(name, m->o.time_channel)))
        return 0;
    const size_t n = strlen(name);
    for (const char *p = list; *p;) {
        const char *c = strchr(p, ',');
        const size_t len = c ? (size_t)(c - p) : strlen(p);
        if (len == n && strncmp(p, name, n) == 0)
            return 0;
        if (!c)
            break;
        p = c + 1;
    }
    return 1;
}

/* Every variable of the file, in the file's order. */
static mrs_status read_variables(mat_rd *m, const mrs_matio_api *mx, mat_t *mat)
{
    mrs_status st = MRS_OK;
    matvar_t *info;
    while (!st && (info = mx->VarReadNextInfo(mat)) != NULL) {
        m->nvars++;
        char name[64];
        snprintf(name, sizeof name, "%s", info->name ? info->name : "?");
        st = check_claim(m, info, name);
        mx->VarFree(info);
        if (st)
            break;
        matvar_t *v = mx->VarRead(mat, name);
        if (!v)
            return mrs_error_set(m->err, MRS_EFORMAT,
                                 "%s: variable '%s' cannot be read (truncated or corrupt file)",
                                 m->path, name);
        st = one_variable(m, v, name);
        mx->VarFree(v);
    }
    return st;
}

/* The matvar_t matio's path would judge, for an item of a plain file. */
static void describe(const mrs_mat5_item *it, size_t dims[2], matvar_t *v)
{
    const int dbl = it->cls == MRS_MX_DOUBLE;
    memset(v, 0, sizeof *v);
    dims[0] = it->rows;
    dims[1] = it->cols;
    v->rank = 2;
    v->dims = dims;
    v->class_type = dbl ? MAT_C_DOUBLE : MAT_C_CHAR;
    v->data_type = dbl ? MAT_T_DOUBLE : MAT_T_UTF8;
    v->data_size = dbl ? 8 : 1;
    v->nbytes = it->nbytes;
    v->name = (char *)(uintptr_t)it->name;
}

/* A double vector that becomes a channel as it is (no other check applies). */
static int plain_channel(const mat_rd *m, const mrs_mat5_item *it)
{
    const size_t total = it->rows * it->cols;
    return it->cls == MRS_MX_DOUBLE && (it->rows == 1 || it->cols == 1) && total >= 1 &&
           total <= m->o.max_samples && strcmp(it->name, "fs") != 0 &&
           strcmp(it->name, "Fs") != 0 && strcmp(it->name, "metadata") != 0 &&
           strcmp(it->name, "units") != 0;
}

/* The variables' reads, every other one per part (par2.h). */
typedef struct preads {
    int fd;
    const mrs_mat5_item *it;
    void **d;
    const char *view; /* per variable: d[k] lies in the file's mapping */
    int *rc;
    char *nonfinite; /* per variable: a sample is not finite */
    size_t n;
    const file_map *map; /* the file's mapping, or NULL */
} preads;


/* A double variable is read in pieces that stay in the cache, each checked
 * for finite samples right after it arrives (the readers' check would read
 * the whole recording from memory once more). */
enum { PIECE_BYTES = 256 << 10 };

/* A channel's pages in, the 2 MiB pieces of the file around it whole: a
 * file not yet in the page cache is then read ahead in 2 MiB pages (the
 * mapping is advised so, map_file), which every later process maps 2 MiB at
 * a time, instead of the small pages a piece cut at a channel's ends gets. */
static void populate_around(const file_map *fm, const char *d, size_t bytes)
{
    const size_t huge = (size_t)2 << 20;
    const char *base = fm->p;
    size_t a = (size_t)(d - base), b = a + bytes;
    a &= ~(huge - 1);
    b = (b + huge - 1) & ~(huge - 1);
    if (b > fm->len)
        b = fm->len;
    mrs_io_populate(base + a, b - a);
}

static void pread_part(void *ctx, int part)
{
    preads *p = ctx;
    for (size_t k = (size_t)part; k < p->n; k += 2) {
        const mrs_mat5_item *it = &p->it[k];
        char *d = p->d[k];
        p->rc[k] = 0;
        if (p->view[k]) { /* mapped: its pages in at once, then the check */
            populate_around(p->map, d, it->nbytes);
            p->nonfinite[k] = !mrs_all_finite((const double *)(void *)d, it->rows * it->cols);
            continue;
        }
        for (size_t at = 0; at < it->nbytes && !p->rc[k]; at += PIECE_BYTES) {
            const size_t len = it->nbytes - at < PIECE_BYTES ? it->nbytes - at : PIECE_BYTES;
            if (mrs_mat5_pread_all(p->fd, d + at, len, it->data_at + (off_t)at))
                p->rc[k] = errno ? errno : EIO;
            else if (it->cls == MRS_MX_DOUBLE && !mrs_all_finite((const double *)(void *)(d + at),
                                                               len / sizeof(double)))
                p->nonfinite[k] = 1;
        }
    }
}

/* The file mapped (file_map), or NULL: not asked for, not a native-order
 * host, or the system would not map it (the reads then copy). */
static file_map *map_file(const mat_rd *m, int fd, int *nomem)
{
    *nomem = 0;
    if (m->o.no_map || !mrs_mat5_native() || m->file_size == 0)
        return NULL;
    file_map *fm = mrs_malloc(sizeof *fm);
    if (!fm) {
        *nomem = 1; /* reported: out of memory is never survived silently */
        return NULL;
    }
    fm->len = m->file_size;
    fm->p = mmap(NULL, fm->len, PROT_READ | PROT_WRITE, MAP_PRIVATE, fd, 0);
    if (fm->p == MAP_FAILED) {
        mrs_free(fm);
        return NULL;
    }
    /* a file not in the page cache yet is read ahead in 2 MiB pages, which
     * this and every later process then map whole (mat5.c, write_plain) */
    mrs_advise_hugepages(fm->p, fm->len);
    return fm;
}

/*
 * A plain v5 file without matio (mat5.c; the same checks and messages, in
 * the same order). Mapped (file_map), a double vector (8-byte aligned, as
 * every element of a v5 file is) is viewed where it lies and checked, two
 * at a time; every other variable, or all of them when the file is not
 * mapped, is read from the file straight into its own array, two at a time
 * (on this kind of machine the new memory's page faults cost more than the
 * copy, and they overlap). Then, in file order, a double vector becomes its
 * channel as it is, everything else (fs, units, metadata, and what is
 * refused) is judged by the code of matio's path through a matvar_t
 * describing it.
 */
static mrs_status read_direct(mat_rd *m, int fd, file_map *fm, const mrs_mat5_item *it,
                              size_t n)
{
    void **d = mrs_calloc(n ? n : 1, sizeof *d);
    int *rc = mrs_calloc(n ? n : 1, sizeof *rc);
    char *bad = mrs_calloc(n ? n : 1, 1);
    char *view = mrs_calloc(n ? n : 1, 1);
    mrs_status st = d && rc && bad && view
                        ? MRS_OK
                        : mrs_error_set(m->err, MRS_ENOMEM, "%s: out of memory", m->path);
    if (st && fm) {
        file_unmap(fm);
        fm = NULL;
    }
    size_t stop = n; /* the first variable refused before reading (its status: late) */
    mrs_status late = MRS_OK;
    for (size_t k = 0; k < n && !st; k++) {
        size_t dims[2];
        matvar_t v;
        describe(&it[k], dims, &v);
        late = check_claim(m, &v, it[k].name);
        if (!late && fm && plain_channel(m, &it[k]) && it[k].data_at % 8 == 0) {
            d[k] = (char *)fm->p + it[k].data_at;
            view[k] = 1;
            continue;
        }
        if (!late && !(d[k] = mrs_malloc(it[k].nbytes ? it[k].nbytes : 1)))
            late = mrs_error_set(m->err, MRS_ENOMEM, "%s: out of memory for '%s'", m->path,
                                 it[k].name);
        if (late) {
            stop = k;
            break;
        }
        mrs_advise_hugepages(d[k], it[k].nbytes);
    }
    const size_t ns = st ? 0 : stop;
    preads pr = {fd, it, d, view, rc, bad, ns, fm};
    mrs_io_run2(pread_part, &pr);
    m->all_finite = !st && stop == n;
    for (size_t k = 0; k < ns; k++)
        m->all_finite &= !bad[k];
    for (size_t k = 0; k < ns && !st; k++) {
        m->nvars++;
        if (rc[k]) {
            st = mrs_error_set(m->err, MRS_EIO, "%s: reading variable '%s' failed: %s", m->path,
                               it[k].name, strerror(rc[k]));
            break;
        }
        if (plain_channel(m, &it[k])) { /* the array becomes the channel */
            st = push_data(&m->r, m->path, it[k].name, d[k], it[k].rows * it[k].cols, view[k],
                           m->err);
            d[k] = NULL;
            continue;
        }
        size_t dims[2];
        matvar_t v;
        describe(&it[k], dims, &v);
        v.data = d[k];
        st = one_variable(m, &v, it[k].name);
    }
    if (!st && stop < n) {
        m->nvars++;
        st = late; /* its message is still the one set: nothing before it failed */
    }
    for (size_t k = 0; d && k < n; k++)
        if (!view || !view[k])
            mrs_free(d[k]);
    m->map = fm; /* the recording takes it over if a channel lies in it */
    mrs_free(d);
    mrs_free(rc);
    mrs_free(bad);
    mrs_free(view);
    return st;
}

/* Channels of one length (the sample rate is weighed after the units and
 * missing samples, by mrs_io_finish). */
static mrs_status channel_length(const mat_rd *m, size_t *n)
{
    const rd *r = &m->r;
    *n = r->np ? r->p[0].n : 0;
    if (r->np == 0)
        return mrs_error_set(m->err, MRS_EFORMAT,
                             "%s: no channel: the file holds no numeric vector%s", m->path,
                             m->nvars ? "" : " (empty or truncated file)");
    for (size_t k = 1; k < r->np; k++)
        if (r->p[k].n != *n)
            return mrs_error_set(m->err, MRS_EFORMAT,
                                 "%s: vectors of different lengths: '%s' has %zu samples, '%s' "
                                 "has %zu",
                                 m->path, r->p[0].name, *n, r->p[k].name, r->p[k].n);
    return MRS_OK;
}

/* The recording: channels in the written order, their units, the metadata;
 * then units, missing samples (NaN/Inf refused naming channel and sample by
 * default), the time column and the sample rate (mrs_io_finish). */
static mrs_status build_recording(mat_rd *m, size_t n, mrs_recording **out)
{
    /* fs 1 until mrs_io_finish weighs the sources */
    mrs_recording *rec = *out = mrs_recording_create(1.0, n, m->err);
    if (!rec)
        return m->err->code;
    mrs_status st = mrs_recording_set_source(rec, m->path, m->err);
    int views = 0;
    for (size_t k = 0; k < m->r.np; k++)
        views |= m->r.p[k].view;
    if (!st && views) { /* the mapping lives as long as the recording */
        st = mrs_recording_hold(rec, m->map, file_unmap, m->err);
        if (!st)
            m->map = NULL;
    }
    /* v7.3 (HDF5) lists variables by name: restore the written channel order
     * from `units`, which names every channel in order. */
    rd *r = &m->r;
    for (size_t u = 0, at = 0; u < m->nunits; u++) {
        for (size_t k = at; k < r->np; k++) {
            if (strcmp(r->p[k].name, m->units[u]) == 0) {
                pending tmp = r->p[k];
                memmove(&r->p[at + 1], &r->p[at], (k - at) * sizeof tmp);
                r->p[at++] = tmp;
                break;
            }
        }
    }
    for (size_t k = 0; k < r->np && !st; k++) {
        const char *unit = "";
        for (size_t u = 0; u < m->nunits; u++)
            if (strcmp(m->units[u], r->p[k].name) == 0)
                unit = m->units[m->nunits + u];
        double *d = r->p[k].data;
        r->p[k].data = NULL;
        st = r->p[k].view ? mrs_recording_view_channel(rec, r->p[k].name, unit, d, m->err)
                          : mrs_recording_adopt_channel(rec, r->p[k].name, unit, d, m->err);
    }
    for (size_t k = 0; k < m->nmeta && !st; k++)
        st = mrs_recording_set_meta(rec, m->meta[k], m->meta[m->nmeta + k], m->err);
    const char *names[2] = {m->fs_name ? m->fs_name : "", "the --fs option"};
    double given[2] = {m->fs_file, m->o.fs};
    if (!st)
        st = mrs_io_finish(rec, &m->o, given, names, 2, where_sample, NULL, m->all_finite,
                           m->err);
    return st;
}

mrs_status mrs_mat_read(const char *path, const mrs_io_options *opt, mrs_recording **out,
                        mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (out)
        *out = NULL;
    if (!path || !out)
        return mrs_error_set(err, MRS_EINVAL, "mrs_mat_read: NULL argument");
    mrs_library_init();
    mat_rd m;
    memset(&m, 0, sizeof m);
    m.path = path;
    m.err = err;
    mrs_io_options_resolve(opt, &m.o);
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    struct stat sb;
    const int have = fd >= 0 && fstat(fd, &sb) == 0;
    file_map *fm = NULL; /* NULL: not mapped, the reads copy */
    if (have)
        m.file_size = sb.st_size > 0 ? (size_t)sb.st_size : 0;
    if (have && S_ISREG(sb.st_mode)) {
        int nomem = 0;
        fm = map_file(&m, fd, &nomem);
        if (nomem) {
            close(fd);
            return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
        }
    }
    mrs_status st = probe(path, fm, err);
    if (st) {
        file_unmap(fm);
        if (fd >= 0)
            close(fd);
        return st;
    }
    int plain = 0;
    if (have) {
        mrs_mat5_item *items = NULL;
        size_t ni = 0;
        plain = mrs_mat5_scan(fd, sb.st_size, fm ? fm->p : NULL, &items, &ni);
        /* Only what the caller reads, in a plain file (whose every element
         * the scan has checked): unless none of it is there, then all of it,
         * so the messages are the usual ones. */
        size_t kept = 0, wanted_vectors = 0;
        for (size_t k = 0; plain == 1 && m.o.channels && k < ni; k++)
            if (!unwanted(&m, items[k].name, items[k].rows, items[k].cols)) {
                wanted_vectors += plain_channel(&m, &items[k]) && strcmp(items[k].name, "t");
                items[kept++] = items[k];
            }
        if (plain == 1 && m.o.channels && wanted_vectors)
            ni = kept;
        else if (plain == 1 && m.o.channels) {
            mrs_free(items); /* the compaction moved them: scan again */
            items = NULL;
            plain = mrs_mat5_scan(fd, sb.st_size, fm ? fm->p : NULL, &items, &ni);
        }
        const int scan_errno = errno;
        if (plain != 1)
            file_unmap(fm);
        errno = scan_errno;
        if (plain == 1)
            st = read_direct(&m, fd, fm, items, ni); /* takes fm over */
        else if (plain < 0)
            st = mrs_error_set(err, errno == ENOMEM ? MRS_ENOMEM : MRS_EIO,
                               "%s: cannot read: %s", path, strerror(errno));
        mrs_free(items);
    }
    if (fd >= 0)
        close(fd);
    if (plain == 0) {
        const mrs_matio_api *mx = mrs_matio(path, err);
        if (!mx)
            return err->code;
        mat_t *mat = mx->Open(path, MAT_ACC_RDONLY);
        if (!mat)
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s: not a readable MAT file (bad or truncated header)", path);
        st = read_variables(&m, mx, mat);
        mx->Close(mat);
    }
    size_t n = 0;
    mrs_recording *rec = NULL;
    if (!st)
        st = channel_length(&m, &n);
    if (!st)
        st = build_recording(&m, n, &rec);
    mat_rd_free(&m);
    if (st) {
        mrs_recording_destroy(rec);
        return st;
    }
    *out = rec;
    return MRS_OK;
}

/* ---------------- writer ---------------- */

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
 * elements are its variables (counted by check_v5_complete); a v7.3 file's
 * are counted by matio (@p mx; NULL for a v5 file). */
static mrs_status verify_written(const mrs_matio_api *mx, const char *tmp, const char *path,
                                 size_t nvars, mrs_error *err)
{
    FILE *f = fopen(tmp, "rb");
    size_t n5 = 0;
    mrs_status st = f ? check_v5_complete(f, path, &n5, err)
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
static mrs_status write_matio(const mrs_matio_api *mx, const mrs_recording *rec,
                              const char *tmp, const char *path,
                              mrs_mat_version version, const char **a, const char **b,
                              const mrs_progress *pg, size_t *nvars, mrs_error *err)
{
    const size_t nch = mrs_recording_channel_count(rec), n = mrs_recording_length(rec);
    const size_t nmd = mrs_recording_meta_count(rec);
    enum mat_ft ft = version == MRS_MAT_V73 ? MAT_FT_MAT73 : MAT_FT_MAT5;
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
