/* FFTW's wisdom kept between runs (dsp.h, "FFTW wisdom kept between
 * processes"): a fresh `identify` spent a quarter of its time planning the
 * same transforms as the run before. The cache is a convenience, never a
 * source of errors: a missing, unreadable, foreign or corrupt file is
 * planned around (and replaced), a cache that cannot be written is skipped,
 * and nothing is said about either. The results are the same to the bit
 * with or without it (cli_basic checks). */
#include <errno.h>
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

static struct {
    int on;
    char path[4096];
    char dir[4096];
    char *loaded; /* the text imported, or NULL */
} wis;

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

void cli_wisdom_load(void)
{
    if (wis.on || switched_off() || cache_dir(wis.dir, sizeof wis.dir))
        return;
    char key[MRS_DSP_WISDOM_KEY_SIZE];
    mrs_dsp_wisdom_key(key);
    if (snprintf(wis.path, sizeof wis.path, "%s/fftw-wisdom-%s", wis.dir, key) >=
        (int)sizeof wis.path)
        return;
    wis.on = 1;
    char *text = read_small(wis.path);
    if (text && mrs_dsp_wisdom_import(text, NULL) == MRS_OK)
        wis.loaded = text;
    else
        mrs_free(text); /* refused: planned anew, and the file replaced at the end */
}

void cli_wisdom_save(void)
{
    if (!wis.on)
        return;
    wis.on = 0;
    char *now = mrs_dsp_wisdom_export(NULL);
    const int same = now && wis.loaded && strcmp(now, wis.loaded) == 0;
    mrs_free(wis.loaded);
    wis.loaded = NULL;
    if (!now || same || mrs_make_dir(wis.dir, NULL)) {
        mrs_free(now);
        return;
    }
    mrs_atomic_file *af = mrs_atomic_file_create(wis.path, NULL);
    if (af) {
        fputs(now, mrs_atomic_file_stream(af));
        (void)mrs_atomic_file_commit(af, NULL); /* a cache: a failure leaves the old one */
        mrs_atomic_file_destroy(af);
    }
    mrs_free(now);
}
