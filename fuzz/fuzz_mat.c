/* libFuzzer harness: MAT recordings (mrs_mat_read through matio, v5 and
 * v7.3). matio reads from a path, so the input goes to a temporary file. */
#include <math.h>
#include <stdlib.h>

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

/* matio trusts sizes in a corrupt header and asks for 2^64-ish bytes: let
 * that fail with NULL as in production (matio and mrsusp must cope), rather
 * than end in ASan's allocation-size-too-big report or libFuzzer's
 * malloc limit (an 8 GB request from a 600-byte file). */
const char *__asan_default_options(void)
{
    return "allocator_may_return_null=1:max_allocation_size_mb=1024";
}

/* v7.3 (HDF5) files: header version 0x0200 in either byte order. */
static int is_v73(const uint8_t *d, size_t n)
{
    return n >= 128 && ((d[126] == 'I' && d[127] == 'M' && d[124] == 0x00 && d[125] == 0x02) ||
                        (d[126] == 'M' && d[127] == 'I' && d[124] == 0x02 && d[125] == 0x00));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* HDF5 1.10 has memory-safety bugs on corrupt files (fuzz/known_upstream/):
     * fuzz them only on request. */
    static int hdf5 = -1;
    if (hdf5 < 0)
        hdf5 = getenv("MRS_FUZZ_HDF5") != NULL;
    if (!hdf5 && is_v73(data, size))
        return 0;
    const char *path = mrs_fuzz_temp_file(data, size, ".mat");
    if (!path)
        return 0;
    mrs_io_options o;
    mrs_io_options_default(&o);
    o.max_samples = 1u << 20;
    o.split_matrix = size > 0 && (data[size - 1] & 1); /* both matrix policies */
    mrs_recording *rec = NULL;
    mrs_error err = {0};
    mrs_status st = mrs_mat_read(path, &o, &rec, &err);
    if ((st == MRS_OK) != (rec != NULL) || (st != MRS_OK && err.msg[0] == '\0'))
        abort();
    if (rec) {
        for (size_t k = 0; k < mrs_recording_channel_count(rec); k++) {
            const double *x = mrs_recording_channel_data_const(rec, k);
            for (size_t i = 0; i < mrs_recording_length(rec); i++)
                if (!isfinite(x[i]))
                    abort(); /* the reader refuses NaN/Inf */
        }
        if (!(mrs_recording_fs(rec) > 0.0))
            abort();
    }
    mrs_recording_destroy(rec);
    return 0;
}
