/* Channel mapping (SPEC §11): `--map to=from[,to2=from2]` and mapping files. */
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"

typedef struct pair {
    char *to, *from;
} pair;

struct mrs_channel_map {
    pair *p;
    size_t n, cap;
};

mrs_channel_map *mrs_channel_map_create(mrs_error *err)
{
    mrs_channel_map *m = mrs_calloc(1, sizeof *m);
    if (!m)
        mrs_error_set(err, MRS_ENOMEM, "out of memory creating a channel map");
    return m;
}

void mrs_channel_map_destroy(mrs_channel_map *m)
{
    if (!m)
        return;
    for (size_t k = 0; k < m->n; k++) {
        mrs_free(m->p[k].to);
        mrs_free(m->p[k].from);
    }
    mrs_free(m->p);
    mrs_free(m);
}

size_t mrs_channel_map_count(const mrs_channel_map *m) { return m ? m->n : 0; }

static int blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

static char *dup_trim(const char *s, size_t n)
{
    while (n && blank(*s)) {
        s++;
        n--;
    }
    while (n && blank(s[n - 1]))
        n--;
    char *d = mrs_malloc(n + 1);
    if (d) {
        memcpy(d, s, n);
        d[n] = '\0';
    }
    return d;
}

/* One `to=from` item; where = "--map item 2" or "file:line" for messages. */
static mrs_status add_item(mrs_channel_map *m, const char *s, size_t n, const char *where,
                           mrs_error *err)
{
    const char *eq = memchr(s, '=', n);
    if (!eq)
        return mrs_error_set(err, MRS_EINVAL, "%s: expected 'to=from', got '%.*s'", where,
                             (int)(n > 60 ? 60 : n), s);
    char *to = dup_trim(s, (size_t)(eq - s));
    char *from = dup_trim(eq + 1, n - (size_t)(eq - s) - 1);
    mrs_status st = MRS_OK;
    if (!to || !from)
        st = mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", where);
    else if (!to[0] || !from[0])
        st = mrs_error_set(err, MRS_EINVAL, "%s: empty channel name in '%.*s'", where,
                           (int)(n > 60 ? 60 : n), s);
    else if (strchr(from, '='))
        st = mrs_error_set(err, MRS_EINVAL, "%s: more than one '=' in '%.*s'", where,
                           (int)(n > 60 ? 60 : n), s);
    if (!st && !strcmp(to, "t") && !strcmp(from, "none")) { /* no time column: the reader's */
        mrs_free(to);
        mrs_free(from);
        return MRS_OK;
    }
    for (size_t k = 0; k < m->n && !st; k++) {
        if (strcmp(m->p[k].to, to) == 0)
            st = mrs_error_set(err, MRS_EINVAL, "%s: '%s' is mapped twice (from '%s' and '%s')",
                               where, to, m->p[k].from, from);
        else if (strcmp(m->p[k].from, from) == 0)
            st = mrs_error_set(err, MRS_EINVAL, "%s: '%s' is mapped onto both '%s' and '%s'",
                               where, from, m->p[k].to, to);
    }
    if (!st && m->n == m->cap) {
        size_t nc = m->cap ? 2 * m->cap : 8;
        pair *np = mrs_realloc(m->p, nc * sizeof *np);
        if (!np)
            st = mrs_error_set(err, MRS_ENOMEM, "%s: out of memory", where);
        else {
            m->p = np;
            m->cap = nc;
        }
    }
    if (st) {
        mrs_free(to);
        mrs_free(from);
        return st;
    }
    m->p[m->n++] = (pair){to, from};
    return MRS_OK;
}

mrs_status mrs_channel_map_parse(mrs_channel_map *m, const char *spec, mrs_error *err)
{
    if (!m || !spec)
        return mrs_error_set(err, MRS_EINVAL, "mrs_channel_map_parse: NULL argument");
    size_t item = 0;
    const char *p = spec;
    for (;;) {
        const char *c = strchr(p, ',');
        size_t n = c ? (size_t)(c - p) : strlen(p);
        char where[64];
        snprintf(where, sizeof where, "--map item %zu", ++item);
        mrs_status st = add_item(m, p, n, where, err);
        if (st)
            return st;
        if (!c)
            break;
        p = c + 1;
    }
    return MRS_OK;
}

mrs_status mrs_channel_map_load(mrs_channel_map *m, const char *path, mrs_error *err)
{
    if (!m || !path)
        return mrs_error_set(err, MRS_EINVAL, "mrs_channel_map_load: NULL argument");
    FILE *f = fopen(path, "r");
    if (!f)
        return mrs_error_set(err, errno == ENOENT ? MRS_ENOTFOUND : MRS_EIO,
                             "%s: cannot open: %s", path, strerror(errno));
    char line[1024];
    size_t lineno = 0;
    mrs_status st = MRS_OK;
    while (!st && fgets(line, sizeof line, f)) {
        lineno++;
        size_t n = strlen(line);
        char where[600];
        snprintf(where, sizeof where, "%s:%zu", path, lineno);
        if (n == sizeof line - 1 && line[n - 1] != '\n') {
            st = mrs_error_set(err, MRS_EFORMAT, "%s: line too long", where);
            break;
        }
        char *hash = strchr(line, '#');
        if (hash)
            *hash = '\0';
        const char *s = line;
        while (*s && blank(*s))
            s++;
        size_t sl = strlen(s);
        while (sl && blank(s[sl - 1]))
            line[(size_t)(s - line) + --sl] = '\0';
        if (!*s)
            continue;
        st = add_item(m, s, strlen(s), where, err);
        if (st == MRS_EINVAL) { /* a bad line in a file is a format error */
            st = MRS_EFORMAT;
            if (err)
                err->code = st;
        }
    }
    if (!st && ferror(f))
        st = mrs_error_set(err, MRS_EIO, "%s: read error", path);
    fclose(f);
    return st;
}

mrs_status mrs_channel_map_apply(const mrs_channel_map *m, mrs_recording *rec, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local); /* the status comes back through err->code */
    if (!m || !rec)
        return mrs_error_set(err, MRS_EINVAL, "mrs_channel_map_apply: NULL argument");
    /* Check first, so a bad map leaves the recording as it was. */
    for (size_t k = 0; k < m->n; k++) {
        mrs_status st = mrs_recording_require(rec, m->p[k].from, NULL, err);
        if (st)
            return mrs_error_prefix(err, "--map %s=%s: ", m->p[k].to, m->p[k].from);
        if (mrs_recording_find(rec, m->p[k].to) >= 0) {
            int moved = 0;
            for (size_t j = 0; j < m->n; j++)
                moved |= strcmp(m->p[j].from, m->p[k].to) == 0;
            if (!moved)
                return mrs_error_set(err, MRS_EINVAL,
                                     "--map %s=%s: the recording already has a channel '%s'",
                                     m->p[k].to, m->p[k].from, m->p[k].to);
        }
    }
    /* Two phases through temporary names, so that a=b,b=a swaps. */
    char tmp[48];
    for (size_t k = 0; k < m->n; k++) {
        snprintf(tmp, sizeof tmp, "\x01mrs_map_%zu", k);
        mrs_status st = mrs_recording_rename(rec, m->p[k].from, tmp, err);
        if (st)
            return st;
    }
    for (size_t k = 0; k < m->n; k++) {
        snprintf(tmp, sizeof tmp, "\x01mrs_map_%zu", k);
        mrs_status st = mrs_recording_rename(rec, tmp, m->p[k].to, err);
        if (st)
            return st;
    }
    return MRS_OK;
}
