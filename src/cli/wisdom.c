/* FFTW's wisdom kept between runs (dsp.h, "FFTW wisdom kept between
 * processes"): a fresh `identify` spent a quarter of its time planning the
 * same transforms as the run before. The cache is a convenience, never a
 * source of errors: a missing, unreadable, foreign or corrupt file is
 * planned around (and replaced), a cache that cannot be written is skipped,
 * and nothing is said about either. The results are the same to the bit
 * with or without it (cli_basic checks). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "mrsusp/alloc.h"
#include "mrsusp/dsp.h"
#include "mrsusp/io.h"

/* Larger is not wisdom this program wrote (it holds a few kB per size). */
enum { WISDOM_MAX = 4 << 20 };


static int switched_off(void)
{
    const char *v = getenv("MRSUSP_FFTW_WISDOM");
    return v && (!strcmp(v, "0") || !strcmp(v, "off") || !strcmp(v, "no"));
}

/* MRSUSP_CACHE_DIR, else $XDG_CACHE_HOME/mrsusp, else ~/.cache/mrsusp. */
static int cache_dir(char *out, size_t cap)
{
    const char *d = getenv("MRSUSP_CACHE_DIR");
    if (d && d[0])
        return snprintf(out, cap, "%s", d) < (int)cap ? 0 : -1;
    const char *x = getenv("XDG_CACHE_HOME");
    if (x && x[0] == '/') /* the XDG rule: a relative value is ignored */
        return snprintf(out, cap, "%s/mrsusp", x) < (int)cap ? 0 : -1;
    const char *h = getenv("HOME");
    if (h && h[0])
        return snprintf(out, cap, "%s/.cache/mrsusp", h) < (int)cap ? 0 : -1;
    return -1;
}

static char *read_small(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    struct stat sb;
    char *text = NULL;
    if (fstat(fileno(f), &sb) == 0 && S_ISREG(sb.st_mode) && sb.st_size > 0 &&
        sb.st_size <= WISDOM_MAX && (text = mrs_malloc((size_t)sb.st_size + 1))) {
        const size_t got = fread(text, 1, (size_t)sb.st_size, f);
        text[got] = '\0';
        if (got != (size_t)sb.st_size || memchr(text, '\0', got)) {
            mrs_free(text);
            text = NULL;
        }
    }
    fclose(f);
    return text;
}

void cli_wisdom_load(cli_wisdom *wis)
{
    if (wis->on || switched_off() || cache_dir(wis->dir, sizeof wis->dir))
        return;
    char key[MRS_DSP_WISDOM_KEY_SIZE];
    mrs_dsp_wisdom_key(key);
    if (snprintf(wis->path, sizeof wis->path, "%s/fftw-wisdom-%s", wis->dir, key) >=
        (int)sizeof wis->path)
        return;
    wis->on = 1;
    char *text = read_small(wis->path);
    if (text && mrs_dsp_wisdom_import(text, NULL) == MRS_OK)
        wis->loaded = text;
    else
        mrs_free(text); /* refused: planned anew, and the file replaced at the end */
}

/* FFTW writes its wisdom as a header line "(fftw-VERSION fftw_wisdom #x..
 * #x..)", one line per entry "  (...)" and a closing ")". The entries come in
 * the order of its hash table, which differs from run to run, and a run
 * keeps only some of the entries it imported: compared as text, the wisdom
 * would be rewritten by every run. So the file holds the union of what was
 * loaded and what FFTW now knows, sorted, and is written only when that
 * union grew. */
typedef struct wis_text {
    char *header;
    char **entry;
    size_t n;
} wis_text;

/* Split text (changed in place) into header and entries; 0 when it has
 * FFTW's layout. */
static int wis_split(char *text, wis_text *w, char **room, size_t cap)
{
    w->header = text;
    w->entry = room;
    w->n = 0;
    char *nl = strchr(text, '\n');
    if (strncmp(text, "(fftw-", 6) != 0 || !nl)
        return -1;
    *nl = '\0';
    for (char *line = nl + 1; *line;) {
        char *end = strchr(line, '\n');
        if (!end)
            return -1;
        *end = '\0';
        if (strcmp(line, ")") == 0)
            return end[1] ? -1 : 0;
        if (strncmp(line, "  (", 3) != 0 || w->n == cap)
            return -1;
        w->entry[w->n++] = line;
        line = end + 1;
    }
    return -1;
}

static size_t lines(const char *t)
{
    size_t n = 0;
    for (; t && *t; t++)
        n += *t == '\n';
    return n;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Sorted, each once. */
static size_t sort_unique(char **e, size_t n)
{
    qsort(e, n, sizeof *e, cmp_str);
    size_t k = 0;
    for (size_t i = 0; i < n; i++)
        if (k == 0 || strcmp(e[k - 1], e[i]) != 0)
            e[k++] = e[i];
    return k;
}

static void wis_write(const cli_wisdom *wis, const char *header, char *const *entry, size_t n,
                      const char *raw)
{
    if (mrs_make_dir(wis->dir, NULL))
        return;
    mrs_atomic_file *af = mrs_atomic_file_create(wis->path, NULL);
    if (!af)
        return;
    FILE *f = mrs_atomic_file_stream(af);
    if (raw)
        fputs(raw, f);
    else {
        fprintf(f, "%s\n", header);
        for (size_t i = 0; i < n; i++)
            fprintf(f, "%s\n", entry[i]);
        fputs(")\n", f);
    }
    (void)mrs_atomic_file_commit(af, NULL); /* a cache: a failure leaves the old one */
    mrs_atomic_file_destroy(af);
}

void cli_wisdom_save(cli_wisdom *wis)
{
    if (!wis->on)
        return;
    wis->on = 0;
    char *now = mrs_dsp_wisdom_export(NULL);
    char *raw = now ? mrs_strdup(now) : NULL;
    const size_t cap = lines(wis->loaded) + lines(now) + 1; /* entries of both at most */
    char **room = mrs_malloc(2 * cap * sizeof *room);
    wis_text old = {NULL, NULL, 0}, cur = {NULL, NULL, 0};
    const int have_old = wis->loaded && room && wis_split(wis->loaded, &old, room, cap) == 0;
    const int have_cur = now && room && wis_split(now, &cur, room + cap, cap) == 0;
    if (have_cur && have_old && strcmp(old.header, cur.header) == 0) {
        const size_t n_old = sort_unique(old.entry, old.n);
        memmove(room + n_old, cur.entry, cur.n * sizeof *room); /* old, then new */
        const size_t n_all = sort_unique(room, n_old + cur.n);
        if (n_all != n_old)
            wis_write(wis, cur.header, room, n_all, NULL);
    } else if (have_cur) {
        wis_write(wis, cur.header, cur.entry, sort_unique(cur.entry, cur.n), NULL);
    } else if (raw) {
        wis_write(wis, NULL, NULL, 0, raw); /* not the layout expected: as FFTW wrote it */
    }
    mrs_free(room);
    mrs_free(raw);
    mrs_free(now);
    mrs_free(wis->loaded);
    wis->loaded = NULL;
}
