/* Atomic writer, summary.json helpers and channel mapping. */
#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cjson/cJSON.h>
#include <cmocka.h>

#include "mrsusp/alloc.h"
#include "mrsusp/io.h"

static char g_dir[64];

static void path_in(char *buf, size_t size, const char *name)
{
    snprintf(buf, size, "%s/%s", g_dir, name);
}

/* number of directory entries other than . and .. ; *tmp = how many end in .tmp */
static int count_entries(const char *dir, int *tmp)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    int n = 0;
    *tmp = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
            continue;
        n++;
        size_t l = strlen(e->d_name);
        if (l > 4 && !strcmp(e->d_name + l - 4, ".tmp"))
            (*tmp)++;
    }
    closedir(d);
    return n;
}

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    static char buf[1 << 18];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    buf[n] = '\0';
    fclose(f);
    return buf;
}

static void test_commit(void **state)
{
    (void)state;
    char path[128];
    path_in(path, sizeof path, "out.txt");
    mrs_error e;
    mrs_atomic_file *af = mrs_atomic_file_create(path, &e);
    assert_non_null(af);
    const char *tmp = mrs_atomic_file_temp_path(af);
    /* PATH.XXXXXX.tmp in the same folder */
    assert_int_equal(strncmp(tmp, path, strlen(path)), 0);
    assert_int_equal(strlen(tmp), strlen(path) + 11);
    assert_string_equal(tmp + strlen(tmp) - 4, ".tmp");
    assert_string_equal(mrs_atomic_file_path(af), path);
    fputs("hello\n", mrs_atomic_file_stream(af));
    assert_null(slurp(path)); /* not visible before commit */
    assert_int_equal(mrs_atomic_file_commit(af, &e), MRS_OK);
    assert_int_equal(mrs_atomic_file_commit(af, &e), MRS_EINVAL); /* once only */
    mrs_atomic_file_destroy(af);
    assert_string_equal(slurp(path), "hello\n");
    struct stat st;
    assert_int_equal(stat(path, &st), 0);
    mode_t um = umask(022);
    umask(um);
    assert_int_equal(st.st_mode & 0777, 0666 & ~um);
    /* replacing an existing file */
    af = mrs_atomic_file_create(path, &e);
    fputs("second\n", mrs_atomic_file_stream(af));
    assert_int_equal(mrs_atomic_file_commit(af, &e), MRS_OK);
    mrs_atomic_file_destroy(af);
    assert_string_equal(slurp(path), "second\n");
    int ntmp;
    assert_int_equal(count_entries(g_dir, &ntmp), 1);
    assert_int_equal(ntmp, 0);
    unlink(path);
}

static void test_abort_destroy(void **state)
{
    (void)state;
    char path[128];
    path_in(path, sizeof path, "aborted.txt");
    mrs_error e;
    int ntmp;
    mrs_atomic_file *af = mrs_atomic_file_create(path, &e);
    assert_non_null(af);
    fputs("x", mrs_atomic_file_stream(af));
    assert_int_equal(count_entries(g_dir, &ntmp), 1);
    assert_int_equal(ntmp, 1); /* the temp file exists meanwhile */
    mrs_atomic_file_abort(af);
    assert_int_equal(count_entries(g_dir, &ntmp), 0);
    assert_int_equal(mrs_atomic_file_commit(af, &e), MRS_EINVAL);
    mrs_atomic_file_destroy(af);
    /* destroy without commit = abort */
    af = mrs_atomic_file_create(path, &e);
    fputs("y", mrs_atomic_file_stream(af));
    mrs_atomic_file_destroy(af);
    assert_int_equal(count_entries(g_dir, &ntmp), 0);
    assert_null(slurp(path));
    mrs_atomic_file_destroy(NULL);
    mrs_atomic_file_abort(NULL);
}

static void test_unwritable(void **state)
{
    (void)state;
    mrs_error e;
    mrs_atomic_file *af = mrs_atomic_file_create("/nonexistent-dir/x/out.csv", &e);
    assert_null(af);
    assert_int_equal(e.code, MRS_EIO);
    assert_non_null(strstr(e.msg, "/nonexistent-dir/x/out.csv: cannot create a file in folder "
                                  "'/nonexistent-dir/x': No such file or directory"));
    af = mrs_atomic_file_create("", &e);
    assert_null(af);
    assert_int_equal(e.code, MRS_EINVAL);
    /* a read-only folder (root ignores permissions: /proc refuses everyone) */
    char ro[128];
    path_in(ro, sizeof ro, "ro");
    assert_int_equal(mkdir(ro, 0555), 0);
    char p[160];
    snprintf(p, sizeof p, "%s/out.csv", geteuid() == 0 ? "/proc" : ro);
    af = mrs_atomic_file_create(p, &e);
    assert_null(af);
    assert_int_equal(e.code, MRS_EIO);
    assert_non_null(strstr(e.msg, "cannot create a file in folder"));
    assert_true(strstr(e.msg, "Permission denied") || strstr(e.msg, "No such file"));
    rmdir(ro);
    /* the writers report it too */
    mrs_recording *r = mrs_recording_create(1.0, 1, &e);
    assert_int_equal(mrs_recording_add_channel(r, "x", NULL, NULL, NULL, &e), MRS_OK);
    assert_int_equal(mrs_recording_write(r, "/nonexistent-dir/a.csv", NULL, &e), MRS_EIO);
    assert_non_null(strstr(e.msg, "folder '/nonexistent-dir'"));
    assert_int_equal(mrs_recording_write(r, "/nonexistent-dir/a.mat", NULL, &e), MRS_EIO);
    assert_non_null(strstr(e.msg, "folder '/nonexistent-dir'"));
    mrs_recording_destroy(r);
}

static void test_write_error_at_commit(void **state)
{
    (void)state;
    /* A file-size limit makes the write fail (EFBIG), like a full disk (ENOSPC). */
    char path[128];
    path_in(path, sizeof path, "big.txt");
    struct rlimit old, lim;
    assert_int_equal(getrlimit(RLIMIT_FSIZE, &old), 0);
    void (*prev)(int) = signal(SIGXFSZ, SIG_IGN);
    mrs_error e;
    mrs_atomic_file *af = mrs_atomic_file_create(path, &e);
    assert_non_null(af);
    lim = old;
    lim.rlim_cur = 1000;
    assert_int_equal(setrlimit(RLIMIT_FSIZE, &lim), 0);
    FILE *f = mrs_atomic_file_stream(af);
    for (int i = 0; i < 100; i++)
        fputs("0123456789012345678901234567890123456789\n", f);
    mrs_status st = mrs_atomic_file_commit(af, &e);
    assert_int_equal(setrlimit(RLIMIT_FSIZE, &old), 0);
    signal(SIGXFSZ, prev);
    assert_int_equal(st, MRS_EIO);
    if (!strstr(e.msg, "big.txt: write failed: File too large"))
        fail_msg("%s", e.msg);
    mrs_atomic_file_destroy(af);
    int ntmp;
    assert_int_equal(count_entries(g_dir, &ntmp), 0);
}

/* ---------------- JSON ---------------- */

static void test_json(void **state)
{
    (void)state;
    char path[128];
    path_in(path, sizeof path, "summary.json");
    mrs_error e;
    cJSON *root = cJSON_CreateObject();
    double x[4] = {1.5, NAN, INFINITY, -2e-300};
    assert_int_equal(mrs_json_add_number(root, "rho", 0.25, &e), MRS_OK);
    assert_int_equal(mrs_json_add_number(root, "bad", NAN, &e), MRS_OK);
    assert_int_equal(mrs_json_add_number_array(root, "peaks", x, 4, &e), MRS_OK);
    assert_int_equal(mrs_json_add_number_array(root, "none", NULL, 0, &e), MRS_OK);
    assert_int_equal(mrs_json_write(root, path, &e), MRS_OK);
    cJSON_Delete(root);
    const char *text = slurp(path);
    cJSON *back = cJSON_Parse(text);
    assert_non_null(back); /* valid JSON: no NaN/Infinity tokens */
    assert_true(cJSON_GetObjectItem(back, "rho")->valuedouble == 0.25);
    assert_true(cJSON_IsNull(cJSON_GetObjectItem(back, "bad")));
    cJSON *p = cJSON_GetObjectItem(back, "peaks");
    assert_int_equal(cJSON_GetArraySize(p), 4);
    assert_true(cJSON_GetArrayItem(p, 0)->valuedouble == 1.5);
    assert_true(cJSON_IsNull(cJSON_GetArrayItem(p, 1)));
    assert_true(cJSON_IsNull(cJSON_GetArrayItem(p, 2)));
    assert_true(cJSON_GetArrayItem(p, 3)->valuedouble == -2e-300);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(back, "none")), 0);
    cJSON_Delete(back);
    /* what this cJSON does by itself with NaN (the helpers do not rely on it) */
    cJSON *raw = cJSON_CreateArray();
    cJSON_AddItemToArray(raw, cJSON_CreateNumber(NAN));
    char *rt = cJSON_PrintUnformatted(raw);
    printf("cJSON %s prints NaN as: %s\n", cJSON_Version(), rt);
    cJSON_free(rt);
    cJSON_Delete(raw);
    assert_int_equal(mrs_json_write(NULL, path, &e), MRS_EINVAL);
    root = cJSON_CreateObject();
    assert_int_equal(mrs_json_write(root, "/nonexistent-dir/s.json", &e), MRS_EIO);
    cJSON_Delete(root);
    unlink(path);
}

/* The builder: nested objects and arrays, every value type, non-finite as
 * null, and a sticky failure that writes nothing. */
static void test_json_builder(void **state)
{
    (void)state;
    char path[128];
    path_in(path, sizeof path, "built.json");
    mrs_error e;
    mrs_json_builder b;
    assert_int_equal(mrs_json_builder_init(&b), MRS_OK);
    mrs_json_str(&b, b.root, "command", "damper loops");
    mrs_json_str(&b, b.root, "none", NULL);
    mrs_json_num(&b, b.root, "x", -0.125);
    mrs_json_num(&b, b.root, "inf", -INFINITY);
    mrs_json_bool(&b, b.root, "flag", 7);
    const double v[3] = {2.0, NAN, 1e300};
    mrs_json_nums(&b, b.root, "v", v, 3);
    cJSON *o = mrs_json_obj(&b, b.root, "options");
    mrs_json_num(&b, o, "fs_hz", 1000.0);
    cJSON *a = mrs_json_arr(&b, b.root, "cases");
    for (int k = 0; k < 2; k++) {
        cJSON *c = mrs_json_obj(&b, a, NULL);
        mrs_json_num(&b, c, "k", k);
        mrs_json_bool(&b, a, NULL, k);
    }
    mrs_json_nums(&b, a, NULL, v, 2);
    mrs_json_item(&b, b.root, "copy", cJSON_Duplicate(o, 1));
    assert_int_equal(b.status, MRS_OK);
    assert_int_equal(mrs_json_builder_write(&b, path, &e), MRS_OK);
    mrs_json_builder_free(&b);
    assert_null(b.root);
    mrs_json_builder_free(&b); /* twice is harmless */

    cJSON *back = cJSON_Parse(slurp(path));
    assert_non_null(back);
    assert_string_equal(cJSON_GetObjectItem(back, "command")->valuestring, "damper loops");
    assert_string_equal(cJSON_GetObjectItem(back, "none")->valuestring, "");
    assert_true(cJSON_GetObjectItem(back, "x")->valuedouble == -0.125);
    assert_true(cJSON_IsNull(cJSON_GetObjectItem(back, "inf")));
    assert_true(cJSON_IsTrue(cJSON_GetObjectItem(back, "flag")));
    cJSON *bv = cJSON_GetObjectItem(back, "v");
    assert_int_equal(cJSON_GetArraySize(bv), 3);
    assert_true(cJSON_GetArrayItem(bv, 0)->valuedouble == 2.0);
    assert_true(cJSON_IsNull(cJSON_GetArrayItem(bv, 1)));
    assert_true(cJSON_GetArrayItem(bv, 2)->valuedouble == 1e300);
    assert_true(cJSON_GetObjectItem(cJSON_GetObjectItem(back, "options"), "fs_hz")->valuedouble ==
                1000.0);
    assert_true(cJSON_GetObjectItem(cJSON_GetObjectItem(back, "copy"), "fs_hz")->valuedouble ==
                1000.0);
    cJSON *bc = cJSON_GetObjectItem(back, "cases");
    assert_int_equal(cJSON_GetArraySize(bc), 5); /* {k:0}, false, {k:1}, true, [2, null] */
    assert_true(cJSON_GetObjectItem(cJSON_GetArrayItem(bc, 2), "k")->valuedouble == 1.0);
    assert_true(cJSON_IsFalse(cJSON_GetArrayItem(bc, 1)));
    assert_true(cJSON_IsTrue(cJSON_GetArrayItem(bc, 3)));
    cJSON *last = cJSON_GetArrayItem(bc, 4);
    assert_int_equal(cJSON_GetArraySize(last), 2);
    assert_true(cJSON_IsNull(cJSON_GetArrayItem(last, 1)));
    cJSON_Delete(back);
    unlink(path);

    /* The first failure sticks: later adds do nothing, the write reports it
     * (naming the value and the file) and creates no file. */
    assert_int_equal(mrs_json_builder_init(&b), MRS_OK);
    mrs_json_num(&b, NULL, "orphan", 1.0);
    assert_int_equal(b.status, MRS_EINVAL);
    mrs_json_num(&b, b.root, "after", 2.0);
    assert_null(mrs_json_obj(&b, b.root, "obj"));
    assert_null(mrs_json_arr(&b, b.root, "arr"));
    mrs_json_item(&b, b.root, "item", cJSON_CreateObject()); /* freed, not leaked */
    assert_null(cJSON_GetObjectItem(b.root, "after"));
    assert_int_equal(mrs_json_builder_write(&b, path, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "orphan"));
    assert_non_null(strstr(e.msg, "built.json"));
    assert_int_equal(access(path, F_OK), -1);
    mrs_json_builder_free(&b);
    /* a NULL item counts as out of memory */
    assert_int_equal(mrs_json_builder_init(&b), MRS_OK);
    mrs_json_item(&b, b.root, "dup", NULL);
    assert_int_equal(b.status, MRS_ENOMEM);
    assert_non_null(strstr(b.err.msg, "dup"));
    mrs_json_builder_free(&b);
}

/* ---------------- channel mapping ---------------- */

static mrs_recording *rec3(void)
{
    mrs_error e;
    mrs_recording *r = mrs_recording_create(100.0, 2, &e);
    const char *n[] = {"ForceRight", "ForceLeft", "acc"};
    for (int k = 0; k < 3; k++) {
        double d[2] = {k, 10 + k};
        assert_int_equal(mrs_recording_add_channel(r, n[k], "", d, NULL, &e), MRS_OK);
    }
    return r;
}

/* Every finite double comes back from summary.json bit for bit (cJSON's own
 * printer loses the last digit of about one in eight). */
static void test_json_exact_numbers(void **state)
{
    (void)state;
    enum { N = 3000 };
    static double x[N];
    unsigned long long r = 88172645463325252ull;
    for (int i = 0; i < N; i++) {
        r ^= r << 13;
        r ^= r >> 7;
        r ^= r << 17;
        double u;
        memcpy(&u, &r, sizeof u);
        x[i] = isfinite(u) ? u : (double)i * 0.1;
    }
    x[0] = 0.1;
    x[1] = 1.0 / 3.0;
    x[2] = 5e-324;
    x[3] = -0.0;
    mrs_json_builder b;
    assert_int_equal(mrs_json_builder_init(&b), MRS_OK);
    mrs_json_nums(&b, b.root, "x", x, N);
    char path[512];
    snprintf(path, sizeof path, "%s/exact.json", g_dir);
    mrs_error e;
    assert_int_equal(mrs_json_builder_write(&b, path, &e), MRS_OK);
    mrs_json_builder_free(&b);
    cJSON *back = cJSON_Parse(slurp(path));
    assert_non_null(back);
    cJSON *a = cJSON_GetObjectItem(back, "x");
    assert_int_equal(cJSON_GetArraySize(a), N);
    for (int i = 0; i < N; i++)
        if (cJSON_GetArrayItem(a, i)->valuedouble != x[i])
            fail_msg("%.17g came back as %.17g", x[i], cJSON_GetArrayItem(a, i)->valuedouble);
    cJSON_Delete(back);
}

static void test_map(void **state)
{
    (void)state;
    mrs_error e;
    mrs_recording *r = rec3();
    mrs_channel_map *m = mrs_channel_map_create(&e);
    assert_int_equal(mrs_channel_map_parse(m, "F_sa_fr=ForceRight, F_sa_fl = ForceLeft", &e),
                     MRS_OK);
    assert_int_equal(mrs_channel_map_count(m), 2);
    assert_int_equal(mrs_channel_map_apply(m, r, &e), MRS_OK);
    assert_true(mrs_recording_get(r, "F_sa_fr")[1] == 10.0);
    assert_true(mrs_recording_get(r, "F_sa_fl")[1] == 11.0);
    assert_null(mrs_recording_get(r, "ForceRight"));
    mrs_channel_map_destroy(m);
    /* swap */
    m = mrs_channel_map_create(&e);
    assert_int_equal(mrs_channel_map_parse(m, "F_sa_fr=F_sa_fl,F_sa_fl=F_sa_fr", &e), MRS_OK);
    assert_int_equal(mrs_channel_map_apply(m, r, &e), MRS_OK);
    assert_true(mrs_recording_get(r, "F_sa_fr")[1] == 11.0);
    mrs_channel_map_destroy(m);
    /* errors */
    static const struct {
        const char *spec;
        const char *frag;
    } bad[] = {
        {"a", "--map item 1: expected 'to=from', got 'a'"},
        {"a=b,c", "--map item 2: expected 'to=from'"},
        {"=b", "--map item 1: empty channel name"},
        {"a=", "--map item 1: empty channel name"},
        {"a=b=c", "--map item 1: more than one '='"},
        {"a=b,a=c", "--map item 2: 'a' is mapped twice"},
        {"a=b,c=b", "--map item 2: 'b' is mapped onto both 'a' and 'c'"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        m = mrs_channel_map_create(&e);
        if (mrs_channel_map_parse(m, bad[i].spec, &e) != MRS_EINVAL || !strstr(e.msg, bad[i].frag))
            fail_msg("map '%s': '%s'", bad[i].spec, e.msg);
        mrs_channel_map_destroy(m);
    }
    m = mrs_channel_map_create(&e);
    assert_int_equal(mrs_channel_map_parse(m, "x=nothere", &e), MRS_OK);
    assert_int_equal(mrs_channel_map_apply(m, r, &e), MRS_ENOTFOUND);
    assert_non_null(strstr(e.msg, "--map x=nothere: missing channel 'nothere'"));
    mrs_channel_map_destroy(m);
    m = mrs_channel_map_create(&e);
    assert_int_equal(mrs_channel_map_parse(m, "acc=F_sa_fr", &e), MRS_OK);
    assert_int_equal(mrs_channel_map_apply(m, r, &e), MRS_EINVAL);
    assert_non_null(strstr(e.msg, "already has a channel 'acc'"));
    assert_non_null(mrs_recording_get(r, "F_sa_fr")); /* unchanged */
    mrs_channel_map_destroy(m);
    mrs_recording_destroy(r);
}

static void test_map_file(void **state)
{
    (void)state;
    char path[128];
    path_in(path, sizeof path, "map.txt");
    FILE *f = fopen(path, "w");
    fputs("# channel names of the test rig\n\nF_sa_fr = ForceRight  # right\r\n"
          "  F_sa_fl=ForceLeft\n",
          f);
    fclose(f);
    mrs_error e;
    mrs_recording *r = rec3();
    mrs_channel_map *m = mrs_channel_map_create(&e);
    assert_int_equal(mrs_channel_map_load(m, path, &e), MRS_OK);
    assert_int_equal(mrs_channel_map_count(m), 2);
    assert_int_equal(mrs_channel_map_apply(m, r, &e), MRS_OK);
    assert_non_null(mrs_recording_get(r, "F_sa_fl"));
    mrs_channel_map_destroy(m);
    f = fopen(path, "w");
    fputs("a = b\n# ok\nbroken line\n", f);
    fclose(f);
    m = mrs_channel_map_create(&e);
    assert_int_equal(mrs_channel_map_load(m, path, &e), MRS_EFORMAT);
    char want[200];
    snprintf(want, sizeof want, "%s:3: expected 'to=from', got 'broken line'", path);
    if (!strstr(e.msg, want))
        fail_msg("'%s'", e.msg);
    mrs_channel_map_destroy(m);
    m = mrs_channel_map_create(&e);
    assert_int_equal(mrs_channel_map_load(m, "/nonexistent/map", &e), MRS_ENOTFOUND);
    mrs_channel_map_destroy(m);
    mrs_recording_destroy(r);
    unlink(path);
}

static int setup(void **state)
{
    (void)state;
    snprintf(g_dir, sizeof g_dir, "/tmp/mrs_io_at_XXXXXX");
    return mkdtemp(g_dir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* An output folder: files committed inside it (and one written as gnuplot
 * writes, without mrsusp) all appear at the commit, and nothing else: the
 * staging marker that lets them skip their own fsync is gone. */
static void test_output_dir_staging(void **state)
{
    (void)state;
    char final[128], p[256];
    path_in(final, sizeof final, "results");
    mrs_error err;
    for (int round = 0; round < 2; round++) { /* the second replaces the first */
        mrs_output_dir *od = mrs_output_dir_create(final, 1, &err);
        assert_non_null(od);
        const char *tmp = mrs_output_dir_path(od);
        snprintf(p, sizeof p, "%s/.mrsusp-staging", tmp);
        assert_int_equal(access(p, F_OK), 0); /* staged while being written */
        const char *names[] = {"command.txt", "frf.csv"};
        for (int k = 0; k < 2; k++) {
            snprintf(p, sizeof p, "%s/%s", tmp, names[k]);
            mrs_atomic_file *af = mrs_atomic_file_create(p, &err);
            assert_non_null(af);
            fprintf(mrs_atomic_file_stream(af), "%s %d\n", names[k], round);
            assert_int_equal(mrs_atomic_file_commit(af, &err), MRS_OK);
            mrs_atomic_file_destroy(af);
        }
        snprintf(p, sizeof p, "%s/bode.png", tmp);
        FILE *f = fopen(p, "wb");
        assert_non_null(f);
        fputs("png", f);
        fclose(f);
        assert_int_equal(mrs_output_dir_commit(od, &err), MRS_OK);
        mrs_output_dir_destroy(od);
        int ntmp = 0;
        assert_int_equal(count_entries(final, &ntmp), 4); /* and the list of them */
        assert_int_equal(ntmp, 0);
        snprintf(p, sizeof p, "%s/.mrsusp-files", final);
        const char *list = slurp(p);
        assert_non_null(strstr(list, "\nf bode.png\n"));
        assert_non_null(strstr(list, "\nf command.txt\n"));
        assert_non_null(strstr(list, "\nf frf.csv\n"));
        assert_null(strstr(list, "staging"));
        snprintf(p, sizeof p, "%s/.mrsusp-staging", final);
        assert_int_equal(access(p, F_OK), -1);
        snprintf(p, sizeof p, "%s/frf.csv", final);
        char want[32];
        snprintf(want, sizeof want, "frf.csv %d\n", round);
        assert_string_equal(slurp(p), want);
    }
    /* a file the user put beside the results: never replaced, named */
    snprintf(p, sizeof p, "%s/notes.txt", final);
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fputs("mine", f);
    fclose(f);
    assert_null(mrs_output_dir_create(final, 1, &err));
    assert_int_equal(err.code, MRS_EEXIST);
    assert_non_null(strstr(err.msg, "holds 'notes.txt', which mrsusp did not write"));
    assert_string_equal(slurp(p), "mine");
    unlink(p);
    /* a list that says less than the folder holds: the same */
    snprintf(p, sizeof p, "%s/.mrsusp-files", final);
    f = fopen(p, "w");
    assert_non_null(f);
    fputs("f command.txt\nf frf.csv\n", f);
    fclose(f);
    assert_null(mrs_output_dir_create(final, 1, &err));
    assert_non_null(strstr(err.msg, "holds 'bode.png'"));
    /* no list at all (an older mrsusp, or a command.txt of the user's own) */
    unlink(p);
    assert_null(mrs_output_dir_create(final, 1, &err));
    assert_non_null(strstr(err.msg, "no list of the files mrsusp wrote"));
    snprintf(p, sizeof p, "%s/frf.csv", final);
    assert_int_equal(access(p, F_OK), 0);
    int ntmp = 0;
    count_entries(g_dir, &ntmp);
    assert_int_equal(ntmp, 0); /* no temporary folder left beside it */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_commit),    cmocka_unit_test(test_abort_destroy),
        cmocka_unit_test(test_unwritable), cmocka_unit_test(test_write_error_at_commit),
        cmocka_unit_test(test_json),      cmocka_unit_test(test_json_builder),
        cmocka_unit_test(test_json_exact_numbers),
        cmocka_unit_test(test_map),       cmocka_unit_test(test_map_file),
        cmocka_unit_test(test_output_dir_staging),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
