/* libFuzzer harness: CSV recordings (mrs_csv_read_stream, SPEC §11).
 *
 * Reads the input through both code paths (the fast numeric-row path and the
 * libcsv path) and checks they agree: the same status, and on success the
 * same channels, samples and sample rate; then from a file (a memfd, which
 * the reader can map) with the second half on a second core (csv_threads 2)
 * and checks that agrees with the fast path to the message. A disagreement
 * is reported as a crash (abort in the harness, never in the library). */
#define _GNU_SOURCE /* memfd_create */
#include <math.h>
#include <sys/mman.h>
#include <unistd.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz.h"
#include "mrsusp/io.h"
#include "mrsusp/recording.h"

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    mrs_library_init();
    return 0;
}

static void same_or_die(const mrs_recording *a, const mrs_recording *b)
{
    size_t nc = mrs_recording_channel_count(a), n = mrs_recording_length(a);
    if (nc != mrs_recording_channel_count(b) || n != mrs_recording_length(b) ||
        mrs_recording_fs(a) != mrs_recording_fs(b))
        abort();
    for (size_t k = 0; k < nc; k++) {
        if (strcmp(mrs_recording_channel_name(a, k), mrs_recording_channel_name(b, k)) != 0 ||
            strcmp(mrs_recording_channel_unit(a, k), mrs_recording_channel_unit(b, k)) != 0)
            abort();
        const double *x = mrs_recording_channel_data_const(a, k);
        const double *y = mrs_recording_channel_data_const(b, k);
        for (size_t i = 0; i < n; i++)
            if (!(x[i] == y[i]) || !isfinite(x[i])) /* the reader refuses NaN/Inf */
                abort();
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    mrs_recording *rec[2] = {NULL, NULL};
    mrs_status st[2];
    char msg0[MRS_ERROR_MSG_SIZE] = "";
    for (int pass = 0; pass < 2; pass++) {
        FILE *f = fmemopen(size ? (void *)(uintptr_t)data : (void *)"", size ? size : 1, "rb");
        if (!f)
            return 0;
        if (size == 0)
            fgetc(f); /* fmemopen needs a size > 0: consume the placeholder */
        mrs_io_options o;
        mrs_io_options_default(&o);
        o.csv_force_libcsv = pass;
        /* Keep memory bounded under the fuzzer: rows grow by 4096 per channel. */
        o.max_samples = 1u << 20;
        o.max_channels = 64;
        mrs_error err = {0};
        st[pass] = mrs_csv_read_stream(f, "fuzz.csv", &o, &rec[pass], &err);
        fclose(f);
        if ((st[pass] == MRS_OK) != (rec[pass] != NULL))
            abort();
        if (st[pass] != MRS_OK && err.msg[0] == '\0')
            abort(); /* every failure has a message */
        if (pass == 0)
            memcpy(msg0, err.msg, sizeof msg0);
    }
    /* a split needs a header, a first data row and more: below three line
     * ends it cannot happen (and a thread per input slows the fuzzer) */
    size_t lines = 0;
    for (size_t i = 0; i < size && lines < 3; i++)
        lines += data[i] == '\n';
    int fd = lines >= 3 ? memfd_create("fuzz.csv", 0) : -1;
    FILE *f = fd >= 0 && (size == 0 || write(fd, data, size) == (ssize_t)size) ? fdopen(fd, "rb")
                                                                              : NULL;
    if (f) {
        mrs_io_options o;
        mrs_io_options_default(&o);
        o.csv_threads = 2;
        o.max_samples = 1u << 20;
        o.max_channels = 64;
        mrs_error err = {0};
        mrs_recording *split = NULL;
        rewind(f);
        mrs_status ss = mrs_csv_read_stream(f, "fuzz.csv", &o, &split, &err);
        fclose(f);
        if (ss != st[0] || (ss != MRS_OK && strcmp(err.msg, msg0) != 0))
            abort();
        if (split)
            same_or_die(rec[0], split);
        mrs_recording_destroy(split);
    } else if (fd >= 0) {
        close(fd);
    }
    if (st[0] != st[1])
        abort();
    if (rec[0])
        same_or_die(rec[0], rec[1]);
    mrs_recording_destroy(rec[0]);
    mrs_recording_destroy(rec[1]);
    return 0;
}
