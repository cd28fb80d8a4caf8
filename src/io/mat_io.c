/*
 * MAT recording reader (matio; SPEC §11; the writer is mat_write.c). v5
 * (compressed or not) and v7.3: this Debian matio (1.5.23) is built with
 * HDF5, so both are read. Reader: the variables judged from their headers first (judge_all: what
 * is a channel, what is skipped and noted, the channels' length), then
 * read through mat5.c (plain v5) or matio, then scaled (NAME_scale,
 * NAME_offset) and noted (MRS_READ_NOTE_PREFIX keys).
 */
#include <errno.h>
#include <math.h>
#include <matio.h>
#include <stdarg.h>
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
    enum matio_classes cls; /* the variable's class in the file */
    int logical;            /* a logical array (0/1, never counts) */
    double scale, offset;   /* NAME_scale, NAME_offset (1 and 0 when absent) */
    const char *scale_var, *offset_var; /* their names, NULL when absent */
} pending;

typedef struct rd {
    pending *p;
    size_t np, cap;
} rd;

/* A channel's samples: owned (freed on error) or, with @p view, in the
 * file's mapping; @p cls and @p logical: the variable's class in the file. */
static mrs_status push_data(rd *r, const char *path, const char *name, double *data, size_t n,
                            int view, enum matio_classes cls, int logical, mrs_error *err)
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
    r->p[r->np++] = (pending){nm, data, n, view, cls, logical, 1.0, 0.0, NULL, NULL};
    return MRS_OK;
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
mrs_status mrs_mat5_check_complete(FILE *f, const char *path, size_t *count, mrs_error *err)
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

/* What the reader makes of a variable, judged from its header alone (its
 * class, shape and name) the same way for both paths (matio's and the
 * direct one), before anything is read. */
enum var_kind {
    VK_SKIP,   /* not a channel: noted in the recording, never read */
    VK_RATE,   /* fs or Fs */
    VK_TEXT,   /* units or metadata */
    VK_SCALE,  /* a scalar NAME_scale or NAME_offset */
    VK_VECTOR, /* a real numeric vector of two or more samples */
    VK_MATRIX  /* a real numeric matrix, split into channels (split_matrix) */
};

typedef struct var_desc {
    char name[64];
    enum matio_classes cls;
    int rank;
    size_t rows, cols, claim; /* claim: elements the header claims (saturated) */
    int complex, logical;
    enum matio_compression comp;
    enum var_kind kind;
    size_t len;         /* VK_VECTOR, VK_MATRIX: samples per channel */
    int read;           /* to be read */
    int unread_channel; /* a channel of the file left unread (not asked for) */
    char why[320];      /* VK_SKIP, VK_SCALE: what it is, after "variable 'NAME' " */
} var_desc;

/* A NAME_scale or NAME_offset scalar, read. */
typedef struct scale_var {
    size_t desc;   /* its var_desc */
    size_t base;   /* length of NAME */
    int is_offset; /* NAME_offset */
    double value;
} scale_var;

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
    var_desc *dv;         /* every variable of the file, in the file's order */
    size_t ndv, capdv;
    size_t len;           /* the channels' length (choose_length), 0 if none */
    scale_var *sc;        /* the NAME_scale, NAME_offset scalars read */
    size_t nsc, capsc;
    int any_unread;       /* a var_desc has unread_channel */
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
    mrs_free(m->dv);
    mrs_free(m->sc);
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
    mrs_status trunc = mrs_mat5_check_complete(probe, path, NULL, err);
    fclose(probe);
    return trunc;
}

/* matio allocates what the header claims before reading: refuse a claim
 * over the reader's limits first (a 2 kB file claimed 2^49 elements;
 * issue 6). @p claim: the elements the header claims; @p comp how they
 * are stored. */
static mrs_status check_claim(const mat_rd *m, const char *name, size_t claim,
                              enum matio_compression comp)
{
    size_t limit = m->o.max_samples;
    if (m->o.split_matrix)
        limit = m->o.max_channels > SIZE_MAX / limit ? SIZE_MAX : limit * m->o.max_channels;
    if (claim > limit)
        return mrs_error_set(m->err, MRS_ERANGE,
                             "%s: variable '%s' claims %zu elements, over the reader's limit %zu "
                             "(corrupt header?)",
                             m->path, name, claim, limit);
    /* Nor more than the file can hold: an element takes at least a byte
     * stored plainly, and zlib (v5 compressed; HDF5's deflate) packs at most
     * 1032 bytes into one. A 700-byte file claiming 10^8 doubles otherwise
     * makes matio clear a gigabyte before it finds the data missing. */
    const size_t ratio = comp == MAT_COMPRESSION_NONE ? 1 : 1032;
    if (m->file_size && claim / ratio > m->file_size)
        return mrs_error_set(m->err, MRS_EFORMAT,
                             "%s: variable '%s' claims %zu elements, more than the file's %zu "
                             "bytes can hold (truncated or corrupt file)",
                             m->path, name, claim, m->file_size);
    return MRS_OK;
}

/* ---- judging the variables ----
 *
 * Every variable is judged from its header before anything is read, the
 * same way whichever path reads the file. Channels are the real numeric
 * vectors (any class; logical too) of the channels' length, and with
 * split_matrix the columns or rows of real numeric matrices; `fs`/`Fs`,
 * `units` and `metadata` are what io.h says; a scalar NAME_scale or
 * NAME_offset scales channel NAME. Everything else cannot be a
 * channel and is skipped unread, named in the recording's note
 * read_note_skipped: other scalars, char arrays, structs, cells, objects,
 * sparse, complex, empty and N-D arrays, matrices (without split_matrix)
 * and vectors of another length. A channel asked for (io.channels, or an
 * explicit time_channel) that is one of these is refused naming it and why.
 *
 * The channels' length (choose_length) is the most common length among the
 * candidate vectors, each variable counting once (a split matrix too); when
 * io.channels names candidates in the file, only those and the time vector
 * count. A tie is decided by the time vector (time_channel or `t`) when its
 * length is one of the tied, and refused otherwise: a recording is the
 * several signals of one length, which short extras (gains = [1 2 3], a
 * calibration table, a frequency list) are not, and a lone signal beside
 * one extra cannot be told from it without the time vector.
 */

static int is_integer_class(enum matio_classes c) { return c >= MAT_C_INT8 && c <= MAT_C_UINT64; }

/* The time vector's name. */
static const char *time_name(const mat_rd *m)
{
    return m->o.time_channel && m->o.time_channel[0] ? m->o.time_channel : "t";
}

/* Length of NAME in a NAME_scale or NAME_offset name (0: not one). */
static size_t scale_base(const char *name, int *is_offset)
{
    const size_t n = strlen(name);
    *is_offset = 0;
    if (n > 6 && strcmp(name + n - 6, "_scale") == 0)
        return n - 6;
    if (n > 7 && strcmp(name + n - 7, "_offset") == 0) {
        *is_offset = 1;
        return n - 7;
    }
    return 0;
}

/* @p entry (of @p n bytes) is NAME_k, k digits, for the matrix @p name. */
static int split_name_of(const char *entry, size_t n, const char *name)
{
    const size_t nl = strlen(name);
    if (n < nl + 2 || strncmp(entry, name, nl) != 0 || entry[nl] != '_')
        return 0;
    for (size_t i = nl + 1; i < n; i++)
        if (entry[i] < '0' || entry[i] > '9')
            return 0;
    return 1;
}

/* The caller asked for variable @p d (io.channels names it, or one of its
 * split channels). */
static int desc_wanted(const mat_rd *m, const var_desc *d)
{
    const char *list = m->o.channels;
    if (!list)
        return 0;
    if (mrs_io_listed(list, d->name, strlen(d->name)))
        return 1;
    if (d->rows <= 1 || d->cols <= 1)
        return 0;
    for (const char *p = list; *p;) {
        const char *c = strchr(p, ',');
        const size_t len = c ? (size_t)(c - p) : strlen(p);
        if (split_name_of(p, len, d->name))
            return 1;
        if (!c)
            break;
        p = c + 1;
    }
    return 0;
}

static int is_candidate(const var_desc *d) { return d->kind == VK_VECTOR || d->kind == VK_MATRIX; }

/* A file's variable name as printable text in a note (a corrupt name may
 * hold control bytes, which a metadata value cannot). */
static const char *printable(const char *name, char *buf, size_t size)
{
    size_t i = 0;
    for (; name[i] && i + 1 < size; i++)
        buf[i] = (unsigned char)name[i] < 0x20 || name[i] == 0x7f ? '?' : name[i];
    buf[i] = '\0';
    return buf;
}

/* The kind of @p d from its header. */
static void judge(const mat_rd *m, var_desc *d)
{
    const char *nm = d->name;
    d->kind = VK_SKIP;
    d->why[0] = '\0';
    int off;
    if (!strcmp(nm, "fs") || !strcmp(nm, "Fs")) {
        d->kind = VK_RATE;
    } else if (!strcmp(nm, "metadata") || !strcmp(nm, "units")) {
        d->kind = VK_TEXT;
    } else if (d->cls == MAT_C_EMPTY || (is_numeric(d->cls) && d->claim == 0)) {
        snprintf(d->why, sizeof d->why, "is empty");
    } else if (!is_numeric(d->cls)) {
        const int an = d->cls == MAT_C_OBJECT || d->cls == MAT_C_OPAQUE;
        snprintf(d->why, sizeof d->why, "is a%s %s array", an ? "n" : "", class_name(d->cls));
    } else if (d->complex) {
        snprintf(d->why, sizeof d->why, "is complex");
    } else if (d->rank > 2) {
        snprintf(d->why, sizeof d->why, "has %d dimensions", d->rank);
    } else if (d->claim == 1) {
        snprintf(d->why, sizeof d->why, "is a scalar");
        if (scale_base(nm, &off))
            d->kind = VK_SCALE;
    } else if (d->rows == 1 || d->cols == 1) {
        d->kind = VK_VECTOR;
        d->len = d->claim;
    } else if (m->o.split_matrix) {
        d->kind = VK_MATRIX;
        d->len = d->rows >= d->cols ? d->rows : d->cols;
    } else {
        char pn[64];
        printable(nm, pn, sizeof pn);
        snprintf(d->why, sizeof d->why,
                 "is a %zux%zu matrix, not a vector (--split-matrix makes it channels %s_1, "
                 "%s_2, ...)",
                 d->rows, d->cols, pn, pn);
    }
}

/* The name of @p d's first channel, for messages: NAME, or NAME_1 of a
 * split matrix. */
static void first_channel(const var_desc *d, char *buf, size_t size)
{
    snprintf(buf, size, d->kind == VK_MATRIX ? "%s_1" : "%s", d->name);
}

/* Whether candidate @p d counts for the channels' length. */
static int votes(const mat_rd *m, const var_desc *d, int any_wanted)
{
    return is_candidate(d) &&
           (!any_wanted || strcmp(d->name, time_name(m)) == 0 || desc_wanted(m, d));
}

/* A counting candidate's length and place, sorted by length, then place. */
typedef struct vote {
    size_t len, k;
} vote;

static int vote_cmp(const void *pa, const void *pb)
{
    const vote *a = pa, *b = pb;
    if (a->len != b->len)
        return a->len < b->len ? -1 : 1;
    return a->k < b->k ? -1 : a->k > b->k;
}

/* The channels' length (see above) into m->len; 0 when there is no
 * candidate. The counting candidates sorted by length: each run of one
 * length is its count (a corrupt file may hold thousands of variables). */
static mrs_status choose_length(mat_rd *m)
{
    const char *tn = time_name(m);
    int any_wanted = 0;
    long t_k = -1;
    for (size_t k = 0; k < m->ndv; k++) {
        const var_desc *d = &m->dv[k];
        if (is_candidate(d) && strcmp(d->name, tn) == 0)
            t_k = t_k < 0 ? (long)k : t_k;
        any_wanted |= is_candidate(d) && strcmp(d->name, tn) != 0 && desc_wanted(m, d);
    }
    size_t nv = 0;
    for (size_t k = 0; k < m->ndv; k++)
        nv += (size_t)votes(m, &m->dv[k], any_wanted);
    m->len = 0;
    if (nv == 0)
        return MRS_OK;
    vote *v = mrs_malloc(nv * sizeof *v);
    if (!v)
        return mrs_error_set(m->err, MRS_ENOMEM, "%s: out of memory", m->path);
    for (size_t k = 0, i = 0; k < m->ndv; k++)
        if (votes(m, &m->dv[k], any_wanted))
            v[i++] = (vote){m->dv[k].len, k};
    qsort(v, nv, sizeof *v, vote_cmp);
    /* a, b: the first variables (file order) of the two earliest lengths
     * with the most votes; t_n: the time vector's length's votes */
    size_t best_n = 0, n_best = 0, a = 0, b = SIZE_MAX, t_n = 0;
    for (size_t i = 0, j; i < nv; i = j) {
        for (j = i; j < nv && v[j].len == v[i].len; j++)
            ;
        const size_t run = j - i, first = v[i].k;
        if (t_k >= 0 && v[i].len == m->dv[t_k].len && votes(m, &m->dv[t_k], any_wanted))
            t_n = run;
        if (run > best_n) {
            best_n = run;
            n_best = 1;
            a = first;
            b = SIZE_MAX;
        } else if (run == best_n) {
            n_best++;
            if (first < a) {
                b = a;
                a = first;
            } else if (first < b) {
                b = first;
            }
        }
    }
    mrs_free(v);
    m->len = m->dv[a].len;
    if (n_best > 1 && t_n == best_n) {
        m->len = m->dv[t_k].len; /* the time vector decides the tie */
    } else if (n_best > 1) {
        char na[80], nb[80];
        first_channel(&m->dv[a], na, sizeof na);
        first_channel(&m->dv[b], nb, sizeof nb);
        return mrs_error_set(m->err, MRS_EFORMAT,
                             "%s: vectors of different lengths: '%s' has %zu samples, '%s' has "
                             "%zu, as many variables of each length (the channels' length is "
                             "the most common one, a tie decided by the time vector '%s')",
                             m->path, na, m->dv[a].len, nb, m->dv[b].len, tn);
    }
    for (size_t k = 0; k < m->ndv; k++) {
        var_desc *d = &m->dv[k];
        if (!is_candidate(d) || d->len == m->len)
            continue;
        if (d->kind == VK_MATRIX)
            snprintf(d->why, sizeof d->why, "is a %zux%zu matrix of %zu samples, the channels %zu",
                     d->rows, d->cols, d->len, m->len);
        else
            snprintf(d->why, sizeof d->why, "has %zu samples, the channels %zu", d->len, m->len);
        d->kind = VK_SKIP;
    }
    return MRS_OK;
}

/* Channel @p e (@p len bytes), asked for: refused when it names a
 * variable (or a split channel of a matrix) that is not a channel. */
static mrs_status check_one_wanted(const mat_rd *m, const char *e, size_t len)
{
    for (size_t k = 0; len && k < m->ndv; k++) {
        const var_desc *d = &m->dv[k];
        if (d->kind != VK_SKIP && d->kind != VK_SCALE)
            continue;
        const int exact = strlen(d->name) == len && strncmp(d->name, e, len) == 0;
        if (!exact && !(d->rows > 1 && d->cols > 1 && split_name_of(e, len, d->name)))
            continue;
        return mrs_error_set(m->err, MRS_EFORMAT,
                             "%s: channel '%.*s' cannot be read: variable '%s' %s; channels "
                             "are real numeric vectors of the recording's length",
                             m->path, (int)len, e, d->name, d->why);
    }
    return MRS_OK;
}

/* Every channel asked for (io.channels, an explicit time_channel). */
static mrs_status check_wanted(const mat_rd *m)
{
    mrs_status st = MRS_OK;
    for (const char *p = m->o.channels; p && *p && !st;) {
        const char *c = strchr(p, ',');
        st = check_one_wanted(m, p, c ? (size_t)(c - p) : strlen(p));
        p = c ? c + 1 : NULL;
    }
    if (!st && m->o.time_channel)
        st = check_one_wanted(m, m->o.time_channel, strlen(m->o.time_channel));
    return st;
}

/* Judge every variable (m->dv), choose the channels' length, refuse a
 * channel asked for that is none, and mark what is read: with
 * @p only_wanted (the direct reader), of the vectors only those asked for
 * and the time vector when io.channels names any that are there. */
static mrs_status judge_all(mat_rd *m, int only_wanted)
{
    for (size_t k = 0; k < m->ndv; k++)
        judge(m, &m->dv[k]);
    mrs_status st = choose_length(m);
    if (!st)
        st = check_wanted(m);
    if (st)
        return st;
    /* `t` and the time channel are always read (as before io.channels) */
    const char *tn = m->o.time_channel ? m->o.time_channel : "t";
    int any_wanted = 0;
    for (size_t k = 0; only_wanted && k < m->ndv; k++)
        any_wanted |= m->dv[k].kind == VK_VECTOR && strcmp(m->dv[k].name, "t") != 0 &&
                      strcmp(m->dv[k].name, tn) != 0 && desc_wanted(m, &m->dv[k]);
    for (size_t k = 0; k < m->ndv; k++) {
        var_desc *d = &m->dv[k];
        d->read = d->kind != VK_SKIP;
        if (any_wanted && d->kind == VK_VECTOR && strcmp(d->name, "t") != 0 &&
            strcmp(d->name, tn) != 0 && !desc_wanted(m, d)) {
            d->read = 0;
            d->unread_channel = 1;
            m->any_unread = 1;
        }
    }
    return MRS_OK;
}

/* Room for one more variable in m->dv (zeroed); NULL when out of memory. */
static var_desc *new_desc(mat_rd *m)
{
    if (m->ndv == m->capdv) {
        size_t nc = m->capdv ? 2 * m->capdv : 32;
        var_desc *q = mrs_realloc(m->dv, nc * sizeof *q);
        if (!q) {
            mrs_error_set(m->err, MRS_ENOMEM, "%s: out of memory", m->path);
            return NULL;
        }
        m->dv = q;
        m->capdv = nc;
    }
    var_desc *d = &m->dv[m->ndv++];
    memset(d, 0, sizeof *d);
    return d;
}

/* ---- reading the variables ---- */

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
    return push_data(&m->r, m->path, name, d, total, 0, v->class_type, v->isLogical != 0, m->err);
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
        st = push_data(&m->r, m->path, cn, d, len, 0, v->class_type, v->isLogical != 0, m->err);
    }
    return st;
}

/* A NAME_scale or NAME_offset scalar, kept until the channels are read. */
static mrs_status scale_variable(mat_rd *m, const matvar_t *v, size_t desc)
{
    if (m->nsc == m->capsc) {
        const size_t nc = m->capsc ? 2 * m->capsc : 8;
        scale_var *q = mrs_realloc(m->sc, nc * sizeof *q);
        if (!q)
            return mrs_error_set(m->err, MRS_ENOMEM, "%s: out of memory", m->path);
        m->sc = q;
        m->capsc = nc;
    }
    scale_var *s = &m->sc[m->nsc++];
    s->desc = desc;
    s->base = scale_base(m->dv[desc].name, &s->is_offset);
    s->value = elem(v, 0);
    return MRS_OK;
}

/* A numeric variable read, of the kind its header was judged (m->dv[desc]):
 * the sample rate, a channel, a matrix of them or a scale. What the data
 * show otherwise (a corrupt file) is refused with its name. */
static mrs_status numeric_variable(mat_rd *m, const matvar_t *v, size_t desc)
{
    const char *name = m->dv[desc].name;
    const enum var_kind kind = m->dv[desc].kind;
    size_t rows = v->rank >= 1 ? v->dims[0] : 0, cols = v->rank >= 2 ? v->dims[1] : 1;
    size_t total = 1;
    for (int k = 0; k < v->rank; k++)
        total *= v->dims[k];
    if (!is_numeric(v->class_type))
        return mrs_error_set(m->err, MRS_EFORMAT,
                             "%s: variable '%s' is a %s array; %s", m->path, name,
                             class_name(v->class_type),
                             kind == VK_RATE ? "the sample rate must be a positive scalar [Hz]"
                                             : "only real numeric vectors (and a scalar fs) are "
                                               "recording channels");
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
    if (kind == VK_RATE)
        return rate_variable(m, v, name, total);
    if (kind == VK_SCALE && total == 1)
        return scale_variable(m, v, desc);
    if (kind == VK_VECTOR && (rows == 1 || cols == 1))
        return vector_variable(m, v, name, total);
    if (kind == VK_MATRIX && rows > 1 && cols > 1)
        return matrix_variable(m, v, name, rows, cols);
    return mrs_error_set(m->err, MRS_EFORMAT,
                         "%s: variable '%s' reads as %zux%zu, not as its header describes "
                         "(corrupt file)",
                         m->path, name, rows, cols);
}

/* One variable, read: the metadata or units text, or a numeric one. */
static mrs_status one_variable(mat_rd *m, matvar_t *v, size_t desc)
{
    const char *name = m->dv[desc].name;
    if (m->dv[desc].kind == VK_TEXT) {
        int is_meta = name[0] == 'm';
        if ((is_meta && m->meta) || (!is_meta && m->units))
            return mrs_error_set(m->err, MRS_EFORMAT, "%s: variable '%s' twice", m->path, name);
        return read_pairs(m->path, v, is_meta ? &m->meta : &m->units,
                          is_meta ? &m->nmeta : &m->nunits, m->err);
    }
    return numeric_variable(m, v, desc);
}

/* Every variable's header, in the file's order (matio's path). */
static mrs_status collect_infos(mat_rd *m, const mrs_matio_api *mx, mat_t *mat)
{
    matvar_t *info;
    while ((info = mx->VarReadNextInfo(mat)) != NULL) {
        var_desc *d = new_desc(m);
        if (!d) {
            mx->VarFree(info);
            return MRS_ENOMEM;
        }
        snprintf(d->name, sizeof d->name, "%s", info->name ? info->name : "?");
        d->cls = info->class_type;
        d->rank = info->rank;
        d->rows = info->rank >= 1 && info->dims ? info->dims[0] : 0;
        d->cols = info->rank >= 2 && info->dims ? info->dims[1] : 1;
        d->claim = 1;
        for (int k = 0; k < info->rank && info->dims; k++)
            d->claim = info->dims[k] && d->claim > SIZE_MAX / info->dims[k]
                           ? SIZE_MAX
                           : d->claim * info->dims[k];
        if (!info->dims || info->rank < 1)
            d->claim = 0;
        d->complex = info->isComplex != 0;
        d->logical = info->isLogical != 0;
        d->comp = info->compression;
        mx->VarFree(info);
    }
    m->nvars = m->ndv;
    return MRS_OK;
}

/* The variables judged to be read, in the file's order (matio's path). */
static mrs_status read_variables(mat_rd *m, const mrs_matio_api *mx, mat_t *mat)
{
    mrs_status st = MRS_OK;
    for (size_t k = 0; k < m->ndv && !st; k++) {
        const var_desc *d = &m->dv[k];
        if (!d->read)
            continue;
        st = check_claim(m, d->name, d->claim, d->comp);
        if (st)
            break;
        matvar_t *v = mx->VarRead(mat, d->name);
        if (!v)
            return mrs_error_set(m->err, MRS_EFORMAT,
                                 "%s: variable '%s' cannot be read (truncated or corrupt file)",
                                 m->path, d->name);
        st = one_variable(m, v, k);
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

/* The headers of a plain file's items (the direct reader's path). */
static mrs_status describe_items(mat_rd *m, const mrs_mat5_item *it, size_t n)
{
    for (size_t k = 0; k < n; k++) {
        var_desc *d = new_desc(m);
        if (!d)
            return MRS_ENOMEM;
        snprintf(d->name, sizeof d->name, "%s", it[k].name);
        d->cls = it[k].cls == MRS_MX_DOUBLE ? MAT_C_DOUBLE : MAT_C_CHAR;
        d->rank = 2;
        d->rows = it[k].rows;
        d->cols = it[k].cols;
        d->claim = it[k].rows * it[k].cols; /* each below 2^31 */
        d->comp = MAT_COMPRESSION_NONE;
    }
    m->nvars = n;
    return MRS_OK;
}

/* A double vector of a plain file that becomes a channel as it is. */
static int plain_channel(const mat_rd *m, const var_desc *d, const mrs_mat5_item *it)
{
    return d->kind == VK_VECTOR && it->cls == MRS_MX_DOUBLE && d->claim <= m->o.max_samples;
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
 * the same order). @p it: the items to read, @p idx[k] the var_desc of
 * it[k]. Mapped (file_map), a double vector (8-byte aligned, as every
 * element of a v5 file is) is viewed where it lies and checked, two at a
 * time; every other variable, or all of them when the file is not mapped,
 * is read from the file straight into its own array, two at a time (on
 * this kind of machine the new memory's page faults cost more than the
 * copy, and they overlap). Then, in file order, a double vector becomes
 * its channel as it is, everything else (fs, units, metadata, scales,
 * matrices) is judged by the code of matio's path through a matvar_t
 * describing it.
 */
static mrs_status read_direct(mat_rd *m, int fd, file_map *fm, const mrs_mat5_item *it,
                              const size_t *idx, size_t n)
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
        const var_desc *dk = &m->dv[idx[k]];
        late = check_claim(m, it[k].name, dk->claim, MAT_COMPRESSION_NONE);
        if (!late && fm && plain_channel(m, dk, &it[k]) && it[k].data_at % 8 == 0) {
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
        if (rc[k]) {
            st = mrs_error_set(m->err, MRS_EIO, "%s: reading variable '%s' failed: %s", m->path,
                               it[k].name, strerror(rc[k]));
            break;
        }
        if (plain_channel(m, &m->dv[idx[k]], &it[k])) { /* the array becomes the channel */
            st = push_data(&m->r, m->path, it[k].name, d[k], it[k].rows * it[k].cols, view[k],
                           MAT_C_DOUBLE, 0, m->err);
            d[k] = NULL;
            continue;
        }
        size_t dims[2];
        matvar_t v;
        describe(&it[k], dims, &v);
        v.data = d[k];
        st = one_variable(m, &v, idx[k]);
    }
    if (!st && stop < n)
        st = late; /* its message is still the one set: nothing before it failed */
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

/* ---- after the reads: scales, notes ---- */

/* The NAME_scale and NAME_offset scalars onto their channels:
 * value = raw · scale + offset. One whose channel is not in the file (or
 * not a channel) is skipped as any scalar; one whose channel is there but
 * not asked for is left unused. */
static mrs_status apply_scales(mat_rd *m)
{
    for (size_t s = 0; s < m->nsc; s++) {
        scale_var *sv = &m->sc[s];
        var_desc *d = &m->dv[sv->desc];
        pending *p = NULL;
        for (size_t k = 0; k < m->r.np && !p; k++)
            if (strlen(m->r.p[k].name) == sv->base &&
                strncmp(m->r.p[k].name, d->name, sv->base) == 0)
                p = &m->r.p[k];
        if (!p) {
            int unread = 0;
            for (size_t k = 0; m->any_unread && k < m->ndv; k++)
                unread |= m->dv[k].unread_channel && strlen(m->dv[k].name) == sv->base &&
                          strncmp(m->dv[k].name, d->name, sv->base) == 0;
            if (!unread) {
                d->kind = VK_SKIP;
                snprintf(d->why, sizeof d->why, "is a scalar, and no channel '%.*s' to %s",
                         (int)sv->base, d->name, sv->is_offset ? "offset" : "scale");
            }
            continue;
        }
        if (!isfinite(sv->value) || (!sv->is_offset && sv->value == 0.0))
            return mrs_error_set(m->err, MRS_EFORMAT,
                                 "%s: variable '%s' = %g cannot %s channel '%s' (a finite%s "
                                 "number is needed)",
                                 m->path, d->name, sv->value,
                                 sv->is_offset ? "offset" : "scale", p->name,
                                 sv->is_offset ? "" : ", non-zero");
        if (sv->is_offset) {
            p->offset = sv->value;
            p->offset_var = d->name;
        } else {
            p->scale = sv->value;
            p->scale_var = d->name;
        }
    }
    for (size_t k = 0; k < m->r.np; k++) {
        pending *p = &m->r.p[k];
        if (!p->scale_var && !p->offset_var)
            continue;
        for (size_t i = 0; i < p->n; i++)
            p->data[i] = p->data[i] * p->scale + p->offset;
        m->all_finite = 0; /* a large scale may overflow */
    }
    return MRS_OK;
}

/* Channels of one length (the sample rate is weighed after the units and
 * missing samples, by mrs_io_finish). Judged from the headers already;
 * the reads of a corrupt file may still disagree. */
static mrs_status channel_length(const mat_rd *m, size_t *n)
{
    const rd *r = &m->r;
    *n = r->np ? r->p[0].n : 0;
    if (r->np == 0) {
        const var_desc *s = NULL;
        size_t ns = 0;
        for (size_t k = 0; k < m->ndv; k++)
            if (m->dv[k].kind == VK_SKIP && !ns++)
                s = &m->dv[k];
        if (s)
            return mrs_error_set(m->err, MRS_EFORMAT,
                                 "%s: no channel: the file holds no numeric vector; variable "
                                 "'%s' %s%s",
                                 m->path, s->name, s->why,
                                 ns > 1 ? " (nor are the other variables channels)" : "");
        return mrs_error_set(m->err, MRS_EFORMAT,
                             "%s: no channel: the file holds no numeric vector%s", m->path,
                             m->nvars ? "" : " (empty or truncated file)");
    }
    for (size_t k = 1; k < r->np; k++)
        if (r->p[k].n != *n)
            return mrs_error_set(m->err, MRS_EFORMAT,
                                 "%s: vectors of different lengths: '%s' has %zu samples, '%s' "
                                 "has %zu",
                                 m->path, r->p[0].name, *n, r->p[k].name, r->p[k].n);
    return MRS_OK;
}

/* A growing text of at most MRS_NOTE_MAX bytes ("..." when cut). */
enum { MRS_NOTE_MAX = 1500 };
typedef struct note {
    char s[MRS_NOTE_MAX + 8];
    size_t len;
    int cut;
} note;

static void note_add(note *t, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void note_add(note *t, const char *fmt, ...)
{
    if (t->cut)
        return;
    va_list ap;
    va_start(ap, fmt);
    const int w = vsnprintf(t->s + t->len, MRS_NOTE_MAX + 1 - t->len, fmt, ap);
    va_end(ap);
    if (w < 0 || (size_t)w > MRS_NOTE_MAX - t->len) {
        t->cut = 1;
        memcpy(t->s + (t->len < MRS_NOTE_MAX - 4 ? t->len : MRS_NOTE_MAX - 4), " ...", 5);
        t->len = strlen(t->s);
        return;
    }
    t->len += (size_t)w;
}

static const char *class_word(enum matio_classes c)
{
    switch (c) {
    case MAT_C_INT8: return "int8";
    case MAT_C_UINT8: return "uint8";
    case MAT_C_INT16: return "int16";
    case MAT_C_UINT16: return "uint16";
    case MAT_C_INT32: return "int32";
    case MAT_C_UINT32: return "uint32";
    case MAT_C_INT64: return "int64";
    case MAT_C_UINT64: return "uint64";
    case MAT_C_SINGLE: return "single";
    default: return "double";
    }
}

/* The reader's notes and records on the recording: each scale applied
 * (`mat_scale_NAME`), integer counts without a scale
 * (MRS_READ_NOTE_PREFIX "counts"), the variables skipped
 * (MRS_READ_NOTE_PREFIX "skipped") and the vectors left unread
 * (io.channels; MRS_META_SKIPPED, which a missing channel's message lists). */
static mrs_status record_notes(const mat_rd *m, mrs_recording *rec)
{
    mrs_status st = MRS_OK;
    char nb[64], key[96], a[32], b[32];
    for (size_t k = 0; k < m->r.np && !st; k++) {
        const pending *p = &m->r.p[k];
        if (!p->scale_var && !p->offset_var)
            continue;
        char v[256];
        mrs_io_format_exact(a, p->scale);
        mrs_io_format_exact(b, p->offset);
        snprintf(v, sizeof v, "%s x %s + %s (variables %s%s%s)", class_word(p->cls), a, b,
                 p->scale_var ? p->scale_var : "", p->scale_var && p->offset_var ? ", " : "",
                 p->offset_var ? p->offset_var : "");
        snprintf(key, sizeof key, "mat_scale_%s", p->name);
        st = mrs_recording_set_meta(rec, key, v, m->err);
    }
    note t = {.len = 0};
    size_t n = 0;
    for (size_t k = 0; k < m->r.np; k++) {
        const pending *p = &m->r.p[k];
        if (!is_integer_class(p->cls) || p->logical || p->scale_var)
            continue;
        note_add(&t, "%s'%s' (%s)", n++ ? ", " : "", printable(p->name, nb, sizeof nb),
                 class_word(p->cls));
    }
    if (!st && n) {
        note u = {.len = 0};
        note_add(&u, "%s %s hold%s integers and the file has no scale variable (NAME_scale) "
                     "for %s: read as raw counts, unit 'counts' unless the file's units say "
                     "otherwise (refused where a physical unit is needed; --units NAME=UNIT "
                     "says what they are)",
                 n > 1 ? "channels" : "channel", t.s, n > 1 ? "" : "s", n > 1 ? "them" : "it");
        st = mrs_recording_set_meta(rec, MRS_READ_NOTE_PREFIX "counts", u.s, m->err);
    }
    t.len = 0;
    t.cut = 0;
    t.s[0] = '\0';
    n = 0;
    for (size_t k = 0; k < m->ndv; k++)
        if (m->dv[k].kind == VK_SKIP)
            note_add(&t, "%s'%s' %s", n++ ? "; " : "", printable(m->dv[k].name, nb, sizeof nb),
                     m->dv[k].why);
    if (!st && n) {
        note u = {.len = 0};
        note_add(&u, "skipped %zu variable%s that %s: %s", n, n > 1 ? "s" : "",
                 n > 1 ? "are not channels" : "is not a channel", t.s);
        st = mrs_recording_set_meta(rec, MRS_READ_NOTE_PREFIX "skipped", u.s, m->err);
    }
    /* the vectors left unread, as the CSV reader lists its columns */
    t.len = 0;
    t.cut = 0;
    t.s[0] = '\0';
    n = 0;
    for (size_t k = 0; m->any_unread && k < m->ndv; k++)
        if (m->dv[k].unread_channel)
            note_add(&t, "%s%s", n++ ? "," : "", printable(m->dv[k].name, nb, sizeof nb));
    if (!st && n)
        st = mrs_recording_set_meta(rec, MRS_META_SKIPPED, t.s, m->err);
    return st;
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
    const char *tn = time_name(m);
    for (size_t k = 0; k < r->np && !st; k++) {
        const char *unit = "";
        for (size_t u = 0; u < m->nunits; u++)
            if (strcmp(m->units[u], r->p[k].name) == 0)
                unit = m->units[m->nunits + u];
        /* integer counts without a scale are no SI quantity: a unit mrsusp
         * does not convert, which a command that uses the channel refuses
         * (mrs_recording_check_unit) until --units says what they are */
        if (!unit[0] && is_integer_class(r->p[k].cls) && !r->p[k].logical &&
            !r->p[k].scale_var && strcmp(r->p[k].name, tn) != 0)
            unit = "counts";
        double *d = r->p[k].data;
        r->p[k].data = NULL;
        st = r->p[k].view ? mrs_recording_view_channel(rec, r->p[k].name, unit, d, m->err)
                          : mrs_recording_adopt_channel(rec, r->p[k].name, unit, d, m->err);
    }
    /* the file's metadata, but not an earlier read's notes about its own
     * file (a recording written back out carries them) */
    const size_t np = strlen(MRS_READ_NOTE_PREFIX);
    for (size_t k = 0; k < m->nmeta && !st; k++)
        if (strncmp(m->meta[k], MRS_READ_NOTE_PREFIX, np) != 0 &&
            strcmp(m->meta[k], MRS_META_SKIPPED) != 0)
            st = mrs_recording_set_meta(rec, m->meta[k], m->meta[m->nmeta + k], m->err);
    if (!st)
        st = record_notes(m, rec);
    const char *names[2] = {m->fs_name ? m->fs_name : "", "the --fs option"};
    double given[2] = {m->fs_file, m->o.fs};
    if (!st)
        st = mrs_io_finish(rec, &m->o, given, names, 2, where_sample, NULL, m->all_finite,
                           m->err);
    return st;
}

/* Files that are no MAT file but often taken for one, by their first
 * bytes: Octave's own formats, and HDF5 without the 512-byte header of a
 * MAT 7.3 file. MRS_EUNSUPPORTED naming what it is and what to do. */
static mrs_status foreign_format(const char *path, const unsigned char *h, size_t n,
                                 mrs_error *err)
{
    static const char fix[] = "save it in Octave with save -v7 (or -mat7-binary), in MATLAB "
                              "with save -v7 or -v7.3";
    const char *what = NULL;
    if (n >= 19 && memcmp(h, "# Created by Octave", 19) == 0)
        what = "an Octave text file (save -text), not a MAT file";
    else if (n >= 10 && (memcmp(h, "Octave-1-L", 10) == 0 || memcmp(h, "Octave-1-B", 10) == 0))
        what = "an Octave binary file (save -binary), not a MAT file";
    else if (n >= 8 && memcmp(h, "\x89HDF\r\n\x1a\n", 8) == 0)
        what = "an HDF5 file without the MAT 7.3 header (as Octave's save -hdf5 writes), "
               "not a MAT file";
    else if (n >= 2 && h[0] == 0x1f && h[1] == 0x8b)
        what = "a gzip-compressed file (as Octave's save -zip writes), not a MAT file";
    if (!what)
        return MRS_OK;
    return mrs_error_set(err, MRS_EUNSUPPORTED, "%s: %s: %s", path, what, fix);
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
    if (!st && have && S_ISREG(sb.st_mode)) {
        unsigned char h[20];
        const size_t hn = m.file_size < sizeof h ? m.file_size : sizeof h;
        if (fm)
            memcpy(h, fm->p, hn);
        st = (fm || mrs_mat5_pread_all(fd, h, hn, 0) == 0) ? foreign_format(path, h, hn, err)
                                                           : MRS_OK;
    }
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
        const int scan_errno = errno;
        size_t *idx = NULL, kept = 0;
        if (plain == 1) {
            /* judged whole, then only what is read: kept in place, in order */
            st = describe_items(&m, items, ni);
            if (!st)
                st = judge_all(&m, 1);
            if (!st && !(idx = mrs_malloc((ni ? ni : 1) * sizeof *idx)))
                st = mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
            for (size_t k = 0; !st && k < ni; k++)
                if (m.dv[k].read) {
                    idx[kept] = k;
                    items[kept++] = items[k];
                }
        }
        if (plain != 1 || st)
            file_unmap(fm);
        errno = scan_errno;
        if (plain == 1 && !st)
            st = read_direct(&m, fd, fm, items, idx, kept); /* takes fm over */
        else if (plain < 0)
            st = mrs_error_set(err, errno == ENOMEM ? MRS_ENOMEM : MRS_EIO,
                               "%s: cannot read: %s", path, strerror(errno));
        mrs_free(idx);
        mrs_free(items);
    }
    if (fd >= 0)
        close(fd);
    if (plain == 0) {
        const mrs_matio_api *mx = mrs_matio(path, err);
        if (!mx) {
            mat_rd_free(&m);
            return err->code;
        }
        mat_t *mat = mx->Open(path, MAT_ACC_RDONLY);
        if (!mat) {
            mat_rd_free(&m);
            return mrs_error_set(err, MRS_EFORMAT,
                                 "%s: not a readable MAT file (bad or truncated header)", path);
        }
        st = collect_infos(&m, mx, mat);
        if (!st)
            st = judge_all(&m, 0);
        if (!st)
            st = read_variables(&m, mx, mat);
        mx->Close(mat);
    }
    size_t n = 0;
    mrs_recording *rec = NULL;
    if (!st)
        st = apply_scales(&m);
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
