/*
 * MAT v5 without matio for the plain case (issue 11; see mat5.h): matio
 * copies every channel through its own buffer and writes or reads it in
 * small pieces, so a 90 MB recording took it longer than the simulation.
 * Here a channel goes from the recording's array to the file (and back)
 * in one system call. The elements are laid out exactly as matio lays them
 * out (MAT-file format, Level 5): an miMATRIX per variable with array flags,
 * dimensions, the name (the small-element form for 1-4 characters) and the
 * data padded to 8 bytes; compressed, the same element zlib-compressed into
 * an miCOMPRESSED element, not padded.
 */
/* MADV_POPULATE_READ is a Linux extension outside POSIX. */
#if defined(__linux__) && !defined(_DEFAULT_SOURCE)
#define _DEFAULT_SOURCE 1
#endif
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <string.h>
#include <sys/uio.h>
#include <unistd.h>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#ifdef MRS_HAVE_ZLIB
#include <zlib.h>
#endif

#include "mat5.h"
#include "mrsusp/alloc.h"
#include "par2.h"
#include "mrsusp/status.h"

enum { HEAD_MAX = 8 + 16 + 16 + 8 + 64 + 8 }; /* tag, flags, dims, name, data tag */

int mrs_mat5_native(void)
{
    const uint16_t one = 1;
    unsigned char c;
    memcpy(&c, &one, 1);
    return c == 1;
}

static void put32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)v;
    p[1] = (unsigned char)(v >> 8);
    p[2] = (unsigned char)(v >> 16);
    p[3] = (unsigned char)(v >> 24);
}

static uint32_t get32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static size_t pad8(size_t n)
{
    return (8 - n % 8) % 8;
}

/* The element's head (tag .. data tag) into h; *len its bytes, *pad the
 * zeros after the data. 0, or MRS_ERANGE when v5's 32-bit sizes cannot hold
 * it. */
static mrs_status element_head(const mrs_mat5_var *v, unsigned char h[HEAD_MAX], size_t *len,
                               size_t *pad, const char *path, mrs_error *err)
{
    const size_t nl = strlen(v->name);
    const size_t name_el = nl <= 4 ? 8 : 8 + nl + pad8(nl);
    *pad = pad8(v->nbytes);
    const size_t body = 16 + 16 + name_el + 8 + v->nbytes + *pad;
    if (nl == 0 || nl > 63 || v->rows > INT32_MAX || v->cols > INT32_MAX ||
        v->nbytes > UINT32_MAX - 64 || body > UINT32_MAX)
        return mrs_error_set(err, MRS_ERANGE,
                             "%s: variable '%s' is too large for a MAT v5 file (4 GiB per "
                             "variable; use v7.3)",
                             path, v->name);
    memset(h, 0, HEAD_MAX);
    put32(h, MRS_MI_MATRIX);
    put32(h + 4, (uint32_t)body);
    put32(h + 8, MRS_MI_UINT32);
    put32(h + 12, 8);
    put32(h + 16, (uint32_t)v->cls); /* flags byte 0: not complex, global, logical */
    put32(h + 24, MRS_MI_INT32);
    put32(h + 28, 8);
    put32(h + 32, (uint32_t)v->rows);
    put32(h + 36, (uint32_t)v->cols);
    size_t at = 40;
    if (nl <= 4) { /* small data element: byte count in the upper half */
        put32(h + at, (uint32_t)nl << 16 | MRS_MI_INT8);
        memcpy(h + at + 4, v->name, nl);
    } else {
        put32(h + at, MRS_MI_INT8);
        put32(h + at + 4, (uint32_t)nl);
        memcpy(h + at + 8, v->name, nl);
    }
    at += name_el;
    put32(h + at, v->cls == MRS_MX_DOUBLE ? MRS_MI_DOUBLE : MRS_MI_UTF8);
    put32(h + at + 4, (uint32_t)v->nbytes);
    *len = at + 8;
    return MRS_OK;
}


/* The 128-byte header: text (no date: the same recording gives the same
 * bytes), subsystem offset (spaces, as matio), version 0x0100, 'IM'. */
static void file_header(unsigned char h[128])
{
    memset(h, ' ', 128);
    char text[117];
    int n = snprintf(text, sizeof text, "MATLAB 5.0 MAT-file, Platform: %s, Created by: mrsusp %s",
#if defined(__linux__)
                     "GLNXA64",
#else
                     "unknown",
#endif
                     mrs_version());
    memcpy(h, text, n > 116 ? 116 : (size_t)n);
    h[124] = 0x00;
    h[125] = 0x01;
    h[126] = 'I';
    h[127] = 'M';
}

static const unsigned char ZEROS[8];

/* All of iov[0..cnt) to fd, in as few calls as the system allows. */
static int writev_all(int fd, struct iovec *iov, size_t cnt)
{
    const long sys = sysconf(_SC_IOV_MAX);
    const size_t most = sys >= 16 && sys <= 1024 ? (size_t)sys : 16;
    while (cnt) {
        const size_t c = cnt < most ? cnt : most;
        ssize_t w = writev(fd, iov, (int)c);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0) {
            if (w == 0)
                errno = EIO;
            return -1;
        }
        size_t left = (size_t)w; /* skip what was written, mid-vector too */
        while (cnt && left >= iov->iov_len) {
            left -= iov->iov_len;
            iov++;
            cnt--;
        }
        if (cnt && left) {
            iov->iov_base = (char *)iov->iov_base + left;
            iov->iov_len -= left;
        }
    }
    return 0;
}

#ifdef MRS_HAVE_ZLIB
/* All of [p, p + n) to fd. */
static int write_all(int fd, const void *p, size_t n)
{
    struct iovec v = {(void *)(uintptr_t)p, n};
    return writev_all(fd, &v, n ? 1 : 0);
}
#endif

/*
 * The header and every element in one writev: the kernel then fills the
 * page cache in 2 MiB pieces at 2 MiB offsets, which it keeps as huge
 * pages where it can (ext4, Linux 6.16+), so a later process maps the file
 * in 2 MiB at a time. Written variable by variable, the pieces around each
 * element's boundaries stayed small pages, half of a recording's; on a
 * virtual machine each small page costs ~1 µs at a reader's first touch
 * (identify read its channels 3x slower). The bytes are the same.
 */
static mrs_status write_plain(int fd, const char *path, const unsigned char head[128],
                              const mrs_mat5_var *vars, size_t n, mrs_error *err)
{
    unsigned char(*h)[HEAD_MAX] = mrs_malloc((n ? n : 1) * sizeof *h);
    struct iovec *iov = mrs_malloc((1 + 3 * n) * sizeof *iov);
    mrs_status st = h && iov ? MRS_OK
                             : mrs_error_set(err, MRS_ENOMEM, "%s: out of memory for %zu variables",
                                             path, n);
    size_t cnt = 0;
    if (!st)
        iov[cnt++] = (struct iovec){(void *)(uintptr_t)head, 128};
    for (size_t k = 0; k < n && !st; k++) {
        size_t len = 0, pad = 0;
        st = element_head(&vars[k], h[k], &len, &pad, path, err);
        iov[cnt++] = (struct iovec){h[k], len};
        if (vars[k].nbytes)
            iov[cnt++] = (struct iovec){(void *)(uintptr_t)vars[k].data, vars[k].nbytes};
        if (pad)
            iov[cnt++] = (struct iovec){(void *)(uintptr_t)ZEROS, pad};
    }
    if (!st && writev_all(fd, iov, cnt))
        st = mrs_error_set(err, MRS_EIO, "%s: writing the file failed: %s", path,
                           strerror(errno));
    mrs_free(h);
    mrs_free(iov);
    return st;
}

#ifdef MRS_HAVE_ZLIB
int mrs_mat5_can_compress(void)
{
    return 1;
}

/* One variable's element (head, data, padding) and its compressed form. */
typedef struct zvar {
    unsigned char h[HEAD_MAX];
    size_t len, pad;
    unsigned char *z; /* miCOMPRESSED tag + zlib stream */
    size_t zlen;      /* stream bytes */
    int rc;           /* 0, or 1: out of memory, 2: larger than v5 allows */
} zvar;

/* zlib at its default level, as matio: the same bytes as its output. */
static void compress_one(const mrs_mat5_var *v, zvar *o)
{
    z_stream zs;
    memset(&zs, 0, sizeof zs);
    o->rc = 1;
    if (deflateInit(&zs, Z_DEFAULT_COMPRESSION) != Z_OK)
        return;
    const uLong cap = deflateBound(&zs, (uLong)(o->len + v->nbytes + o->pad));
    o->z = mrs_malloc(cap + 8);
    if (!o->z) {
        deflateEnd(&zs);
        return;
    }
    zs.next_out = o->z + 8;
    zs.avail_out = (uInt)cap;
    const unsigned char *parts[3] = {o->h, v->data, ZEROS};
    const size_t sizes[3] = {o->len, v->nbytes, o->pad};
    int rc = Z_OK;
    for (int p = 0; p < 3 && rc == Z_OK; p++) {
        const unsigned char *c = parts[p];
        size_t left = sizes[p];
        do { /* avail_in is 32 bits: large data in pieces */
            const size_t piece = left > ((size_t)1 << 30) ? (size_t)1 << 30 : left;
            zs.next_in = (unsigned char *)(uintptr_t)c;
            zs.avail_in = (uInt)piece;
            rc = deflate(&zs, p == 2 && piece == left ? Z_FINISH : Z_NO_FLUSH);
            c += piece;
            left -= piece;
        } while (left && rc == Z_OK);
    }
    o->zlen = zs.total_out;
    deflateEnd(&zs);
    if (rc != Z_STREAM_END || o->zlen > UINT32_MAX) {
        o->rc = 2;
        return;
    }
    put32(o->z, MRS_MI_COMPRESSED);
    put32(o->z + 4, (uint32_t)o->zlen);
    o->rc = 0;
}

typedef struct zjob {
    const mrs_mat5_var *vars;
    zvar *z;
    size_t n;
} zjob;

static void compress_part(void *ctx, int part)
{
    zjob *j = ctx;
    for (size_t k = (size_t)part; k < j->n; k += 2)
        compress_one(&j->vars[k], &j->z[k]);
}

/* Each variable compressed, two at a time (the compression is what costs),
 * then written in order. */
static mrs_status write_compressed(int fd, const char *path, const mrs_mat5_var *vars, size_t n,
                                   mrs_error *err)
{
    zvar *z = mrs_calloc(n ? n : 1, sizeof *z);
    if (!z)
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", path);
    mrs_status st = MRS_OK;
    for (size_t k = 0; k < n && !st; k++)
        st = element_head(&vars[k], z[k].h, &z[k].len, &z[k].pad, path, err);
    const size_t nn = st ? 0 : n;
    zjob job = {vars, z, nn};
    mrs_io_run2(compress_part, &job);
    for (size_t k = 0; k < nn && !st; k++) {
        if (z[k].rc == 1)
            st = mrs_error_set(err, MRS_ENOMEM, "%s: out of memory compressing variable '%s'",
                               path, vars[k].name);
        else if (z[k].rc)
            st = mrs_error_set(err, MRS_ERANGE,
                               "%s: variable '%s' compresses to more than a MAT v5 file can "
                               "hold (use v7.3)",
                               path, vars[k].name);
        else if (write_all(fd, z[k].z, 8 + z[k].zlen))
            st = mrs_error_set(err, MRS_EIO, "%s: writing variable '%s' failed: %s", path,
                               vars[k].name, strerror(errno));
    }
    for (size_t k = 0; k < n; k++)
        mrs_free(z[k].z);
    mrs_free(z);
    return st;
}
#else
int mrs_mat5_can_compress(void)
{
    return 0;
}
#endif

mrs_status mrs_mat5_write(const char *file, const char *path, const mrs_mat5_var *vars, size_t n,
                          int compress, mrs_error *err)
{
    if (!mrs_mat5_native() || (compress && !mrs_mat5_can_compress()))
        return mrs_error_set(err, MRS_EUNSUPPORTED, "%s: MAT v5 writer not available here", path);
    int fd = open(file, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0)
        return mrs_error_set(err, MRS_EIO, "%s: cannot open '%s' for writing: %s", path, file,
                             strerror(errno));
    unsigned char h[128];
    file_header(h);
    mrs_status st = MRS_OK;
#ifdef MRS_HAVE_ZLIB
    if (compress) {
        st = write_all(fd, h, sizeof h)
                 ? mrs_error_set(err, MRS_EIO, "%s: writing the header failed: %s", path,
                                 strerror(errno))
                 : MRS_OK;
        if (!st)
            st = write_compressed(fd, path, vars, n, err);
    } else
#endif
        st = write_plain(fd, path, h, vars, n, err);
    /* ENOSPC and EIO may show only at close */
    if (close(fd) != 0 && !st)
        st = mrs_error_set(err, MRS_EIO, "%s: closing the file failed: %s", path,
                           strerror(errno));
    return st;
}

/* ---------------- reader ---------------- */

void mrs_io_populate(const void *p, size_t bytes)
{
#if defined(__linux__) && defined(MADV_POPULATE_READ)
    const long ps = sysconf(_SC_PAGESIZE); /* madvise wants a page-aligned start */
    const uintptr_t page = ps > 0 ? (uintptr_t)ps : 4096;
    const uintptr_t a = (uintptr_t)p & ~(page - 1);
    if (p && bytes)
        (void)madvise((void *)a, (size_t)((uintptr_t)p + bytes - a), MADV_POPULATE_READ);
#else
    (void)p;
    (void)bytes;
#endif
}

int mrs_mat5_pread_all(int fd, void *dst, size_t nbytes, off_t at)
{
    char *c = dst;
    while (nbytes) {
        ssize_t r = pread(fd, c, nbytes > ((size_t)1 << 30) ? (size_t)1 << 30 : nbytes, at);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0) {
            if (r == 0)
                errno = EIO;
            return -1;
        }
        c += r;
        at += r;
        nbytes -= (size_t)r;
    }
    return 0;
}

/* One element at @p at (its bytes h[0..hn) read): 1 and *it filled when
 * plain, else 0. *next is the following element's offset. */
static int parse_element(const unsigned char *h, size_t hn, off_t at, off_t size,
                         mrs_mat5_item *it, off_t *next)
{
    if (hn < 8 || get32(h) != MRS_MI_MATRIX)
        return 0;
    const uint32_t body = get32(h + 4);
    if ((uint64_t)at + 8 + body > (uint64_t)size || body % 8 != 0 || hn < 48 ||
        get32(h + 8) != MRS_MI_UINT32 || get32(h + 12) != 8 || get32(h + 24) != MRS_MI_INT32 ||
        get32(h + 28) != 8)
        return 0;
    const uint32_t flags = get32(h + 16);
    const int cls = (int)(flags & 0xffu);
    if ((flags >> 8) != 0 || (cls != MRS_MX_DOUBLE && cls != MRS_MX_CHAR))
        return 0; /* complex, global, logical or another class */
    const uint32_t rows = get32(h + 32), cols = get32(h + 36);
    if (rows > INT32_MAX || cols > INT32_MAX)
        return 0;
    size_t p = 40, nl;
    const uint32_t nt = get32(h + p);
    const unsigned char *name;
    if (nt >> 16) { /* small element */
        nl = nt >> 16;
        if ((nt & 0xffffu) != MRS_MI_INT8 || nl > 4)
            return 0;
        name = h + p + 4;
        p += 8;
    } else {
        nl = get32(h + p + 4);
        if (nt != MRS_MI_INT8 || nl > 63 || p + 8 + nl + pad8(nl) + 8 > hn)
            return 0;
        name = h + p + 8;
        p += 8 + nl + pad8(nl);
    }
    if (nl == 0 || memchr(name, '\0', nl) || p + 8 > hn)
        return 0;
    const uint32_t dt = get32(h + p), nb = get32(h + p + 4);
    const uint64_t total = (uint64_t)rows * cols;
    if (dt >> 16)
        return 0; /* small data element: matio never writes one for our variables */
    if (cls == MRS_MX_DOUBLE ? (dt != MRS_MI_DOUBLE || (uint64_t)nb != 8 * total)
                             : (dt != MRS_MI_UTF8 || (uint64_t)nb != total))
        return 0;
    if (p + 8 + (uint64_t)nb + pad8(nb) != 8 + (uint64_t)body)
        return 0;
    memset(it, 0, sizeof *it);
    memcpy(it->name, name, nl);
    it->cls = cls;
    it->rows = rows;
    it->cols = cols;
    it->data_type = (int)dt;
    it->data_at = at + (off_t)p + 8;
    it->nbytes = nb;
    *next = at + 8 + (off_t)body;
    return 1;
}

/* [at, at + n) of the file: from its mapping when there is one (map), else read. */
static int scan_read(int fd, const void *map, void *dst, size_t n, off_t at)
{
    if (map) {
        memcpy(dst, (const char *)map + at, n);
        return 0;
    }
    return mrs_mat5_pread_all(fd, dst, n, at);
}

int mrs_mat5_scan(int fd, off_t size, const void *map, mrs_mat5_item **items, size_t *n)
{
    *items = NULL;
    *n = 0;
    unsigned char h[HEAD_MAX], fh[128];
    if (!mrs_mat5_native() || size < 128)
        return 0;
    if (scan_read(fd, map, fh, sizeof fh, 0))
        return -1;
    if (fh[124] != 0x00 || fh[125] != 0x01 || fh[126] != 'I' || fh[127] != 'M')
        return 0;
    mrs_mat5_item *it = NULL;
    size_t cnt = 0, cap = 0;
    int plain = 1;
    for (off_t at = 128; at < size && plain == 1;) {
        const size_t hn = (uint64_t)(size - at) < HEAD_MAX ? (size_t)(size - at) : HEAD_MAX;
        if (scan_read(fd, map, h, hn, at)) {
            plain = -1;
            break;
        }
        if (cnt == cap) {
            size_t nc = cap ? 2 * cap : 32;
            mrs_mat5_item *q = mrs_realloc(it, nc * sizeof *q);
            if (!q) {
                errno = ENOMEM;
                plain = -1;
                break;
            }
            it = q;
            cap = nc;
        }
        off_t next = at;
        plain = parse_element(h, hn, at, size, &it[cnt], &next);
        for (size_t k = 0; plain == 1 && k < cnt; k++)
            if (strcmp(it[k].name, it[cnt].name) == 0)
                plain = 0; /* matio reads a repeated name's first variable twice */
        cnt++;
        at = next;
    }
    if (plain != 1) {
        mrs_free(it);
        return plain;
    }
    *items = it;
    *n = cnt;
    return 1;
}
