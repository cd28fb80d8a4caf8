/**
 * @file io.h
 * @brief Recording files (CSV, MAT), atomic output, summary JSON, channel mapping.
 *
 * SPEC §11. Readers fill an ::mrs_recording; writers write one through
 * ::mrs_atomic_file so that a failed or interrupted write never leaves a
 * half-written file under the destination name. Every error message names the
 * file and, where it applies, the line:column (1-based, bytes), the channel,
 * the variable or the key at fault.
 */
#ifndef MRSUSP_IO_H
#define MRSUSP_IO_H

#include <stddef.h>
#include <stdio.h>

#include "mrsusp/core.h"
#include "mrsusp/recording.h"
#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** MAT file flavours for the writer. */
typedef enum mrs_mat_version {
    MRS_MAT_V5 = 0,          /**< MATLAB 5, zlib-compressed */
    MRS_MAT_V5_UNCOMPRESSED, /**< MATLAB 5, uncompressed (mrs_io_options_default) */
    MRS_MAT_V73              /**< MATLAB 7.3 (HDF5) */
} mrs_mat_version;

/** Reader/writer options. Initialise with mrs_io_options_default(); NULL means defaults. */
/**
 * Metadata keys that start with this are a reader's notes on the file: what
 * it accepted, but a user should know (a last line without its line end, a
 * variable skipped, integer counts without a scale). The value is one
 * sentence; the CLI prints each note as a warning naming the file.
 */
#define MRS_READ_NOTE_PREFIX "read_note_"

typedef struct mrs_io_options {
    /** Sample rate given by the caller (`--fs`) [Hz]; 0 = not given. If the file
     *  also states one (metadata, fs column/variable, t column) they must agree. */
    double fs;
    /** CSV writer: significant digits, 0 = round-trip exact (17), else 1..17.
     *  A time column `t` is always written exactly (rounded, its samples
     *  repeat or drift and the file no longer reads back). */
    int significant_digits;
    /** MAT reader: split a 2-D matrix into channels NAME_1..NAME_k (one per
     *  row or column: the longer dimension is time). 0 = matrices are skipped
     *  (noted; refused when asked for). */
    int split_matrix;
    /** MAT writer flavour. */
    mrs_mat_version mat_version;
    /** Readers: maximum samples per channel accepted (0 = 2^31). */
    size_t max_samples;
    /** Readers: maximum channels accepted (0 = 4096). */
    size_t max_channels;
    /** CSV reader, for the benchmark and tests: 1 = always use the libcsv path,
     *  never the fast path for plain numeric rows. */
    int csv_force_libcsv;
    /** CSV reader: 0 (default) = a file with over 1 MB of data is mapped
     *  and its rows parsed in two halves at once, one on each core
     *  (identical results: at any line that is not a plain row of numbers
     *  the line reader itself goes on from there; not with no_map, nor for
     *  a stream that is no regular file); 1 = one thread, line by line;
     *  2 = halves even for a small file (tests). */
    int csv_threads;
    /** CSV reader: 1 = the file is a table, not a recording (an FRF table,
     *  frf.h): rows are not samples in time, so `# fs =`, an `fs` column and
     *  a `t` column are ordinary metadata and columns, the recording's fs is
     *  1 Hz, and an empty cell reads as NaN (a missing value, which the
     *  table's reader judges). 0 (default): a recording. */
    int csv_table;
    /** CSV reader: field delimiter ',', ';' or '\t'; 0 (default): detected on the
     *  header line — the one of the three that occurs most often outside quotes
     *  (',' when none does). */
    char delimiter;
    /** CSV reader: decimal mark '.' or ','; 0 (default): '.', or ',' when the
     *  delimiter is ';' or tab and the first data row writes a number with a
     *  comma and none with a point. A comma with the comma delimiter is
     *  MRS_EINVAL. */
    char decimal;
    /** Readers: name of the time column (`--map t=Time` in the CLI); NULL: "t".
     *  Given but absent: MRS_ENOTFOUND naming it. */
    const char *time_channel;
    /** Missing samples (empty cells, nan): MRS_MISSING_REFUSE (default) names the
     *  first one; DROP and INTERPOLATE as mrs_recording_fill_missing(). */
    mrs_missing_policy missing;
    /** Readers: channel units "CH=UNIT[,CH=UNIT...]" set before the conversion
     *  (for files that state none or a wrong one); NULL: none. */
    const char *units;
    /** Readers: 1 keeps the file's units; 0 (default) converts every known unit
     *  to SI (mrs_recording_units_to_si()) and records each conversion. */
    int keep_units;
    /** Readers: the channels wanted, "A,B,..." (names as in the file). In
     *  a plain uncompressed v5 file (read directly) vectors of other names
     *  are skipped unread; the sample-rate, units, metadata,
     *  NAME_scale/NAME_offset variables, the time channel and (with
     *  split_matrix) matrices are always read, and so is everything when
     *  none of the wanted vectors is there. CSV: columns of other names
     *  (not the time column) are read past whatever they hold, when the
     *  header has a wanted one. The names skipped are in the metadata
     *  (MRS_META_SKIPPED). Other MAT files (compressed, v7.3, ...) are read
     *  whole. NULL (default): every channel. */
    const char *channels;
    /** Readers: 1 = never map the file. 0 (default): a plain uncompressed
     *  MAT v5 file is mapped (copy-on-write) and its double vectors are the
     *  channels where they lie, several times faster than reading; a large
     *  CSV file is mapped while its halves are parsed (csv_threads). A
     *  mapped file that another program truncates meanwhile ends the
     *  process with SIGBUS when a lost page is touched (MAT: as long as the
     *  recording lives; CSV: during the read): set this for files that may
     *  change under the reader. */
    int no_map;
    /** Writers: progress of the file being written (stage "write"); a
     *  non-zero answer stops the write with MRS_EINTERRUPTED and leaves no
     *  file (CSV: every 2 x 4096 rows; MAT through matio: every variable;
     *  the direct MAT writer: before and after its single pass). */
    mrs_progress progress;
    /** Readers: 1 = take no column as the time base (`--map t=none`): the
     *  sample rate must come from the file (`# fs =`, an fs column or
     *  variable) or from @ref fs, and a time column stays an ordinary
     *  channel, unchecked; t0 = 0. For files whose time stamps are printed
     *  with too few digits, or come from a clock that drifts against the
     *  sample clock, while the rate they state is right. 0 (default): a
     *  time column is checked and gives the rate (see the CSV and MAT
     *  notes below). */
    int ignore_time;
} mrs_io_options;

void mrs_io_options_default(mrs_io_options *opt);

/**
 * Write @p v as the shortest of 15, 16 or 17 significant digits that reads
 * back to it exactly (the writers' number format: "0.1" stays "0.1"), in a
 * %g-like layout, "nan"/"inf"/"-inf" when not finite, into @p buf of at
 * least 32 bytes; returns the length. The digits are printf's, correctly
 * rounded (ties to even); for 1e-12 <= |v| < 1e17 they are found in exact
 * 128-bit integer arithmetic (GCC and clang on 64-bit hosts), about three
 * times faster than printf("%.17g"); other values take printf's path.
 */
int mrs_io_format_exact(char *buf, double v);

/* ---- Recordings: dispatch by extension (.csv, .mat; case-insensitive) ---- */

/** Read @p path into a new recording (*out; NULL on error). Sets the source. */
mrs_status mrs_recording_read(const char *path, const mrs_io_options *opt, mrs_recording **out,
                              mrs_error *err);
/** Write @p rec to @p path (atomically). */
mrs_status mrs_recording_write(const mrs_recording *rec, const char *path,
                               const mrs_io_options *opt, mrs_error *err);

/**
 * CSV (SPEC §11). Layout read and written:
 *   `# key = value` metadata lines (before the header; `#` lines without `=`
 *   are comments), a header of channel names, optionally `name [unit]`
 *   (also `name (unit)`, `name {unit}`, `name / unit` for a unit mrsusp
 *   converts; Latin-1 µ and ² too) and quoted, optionally a row of units
 *   under it (`s,kN,mm`, `[s];[kN]`: every cell empty or a unit mrsusp
 *   converts; it gives the channels the header left without one, and must
 *   agree with the header's), then one numeric row per sample. Accepted quirks: UTF-8 BOM, CRLF,
 *   quoted header/cells, a trailing comma on every line (empty last column),
 *   a sample-rate column `fs`/`Fs` filled on the first data row only (becomes
 *   the recording's fs and is dropped), blank lines at the end.
 *   Sample rate sources: `# fs =` metadata, fs column, the caller's option, or a
 *   `t` column (kept as a channel; it must be strictly increasing and lie on a
 *   uniform grid t0 + i·dt within 0.25·dt — coarser than floating-point noise on
 *   purpose: real files print t with few decimals, e.g. Dyke's t has a 1e-4 s
 *   quantum at dt = 3.3e-4 s; a missing or doubled sample still shows as a
 *   deviation of >= 0.5·dt). Sources must agree to 1e-9 relative (t: to the
 *   precision the grid test allows, 0.5/(n-1) relative). None → MRS_ENOTFOUND.
 */
mrs_status mrs_csv_read(const char *path, const mrs_io_options *opt, mrs_recording **out,
                        mrs_error *err);
/** Same from a stream; @p name is used in messages. */
mrs_status mrs_csv_read_stream(FILE *f, const char *name, const mrs_io_options *opt,
                               mrs_recording **out, mrs_error *err);
/** Metadata lines, `name [unit]` header (a `t` column is written as it is), rows. */
mrs_status mrs_csv_write(const mrs_recording *rec, const char *path, const mrs_io_options *opt,
                         mrs_error *err);
mrs_status mrs_csv_write_stream(const mrs_recording *rec, FILE *f, const char *name,
                                const mrs_io_options *opt, mrs_error *err);

/**
 * MAT. Reader: every real numeric vector (any class, converted to double) of
 * the channels' length is a channel (with split_matrix, the rows or columns
 * of a matrix too); a scalar `fs` or `Fs` is the sample rate; `metadata` and
 * `units` (char row vectors of `key = value` / `channel = unit` lines, as
 * written by mrs_mat_write) are applied. The channels' length is the most
 * common length among the candidate vectors, each variable counting once
 * (only the wanted ones and the time vector when @ref mrs_io_options
 * channels names some in the file); a tie is broken by the time vector,
 * else refused. Anything else (other scalars and texts, structs, cells,
 * sparse, complex, empty or N-D arrays, matrices without split_matrix,
 * vectors of another length) is skipped unread, listed with why in the note
 * `read_note_skipped` (MRS_READ_NOTE_PREFIX), and refused when asked for
 * (channels, time_channel), naming the variable. A scalar `NAME_scale`
 * multiplies and `NAME_offset` adds to channel NAME (a DAQ's integer
 * counts; recorded as metadata `mat_scale_NAME`); an integer channel without
 * a scale is read as counts, in the unit `counts` unless `units` gives one
 * (note `read_note_counts`), so a command that needs a physical unit refuses
 * it until --units names one. Octave's text, binary, zip and plain HDF5
 * files are MRS_EUNSUPPORTED, named. Notes and MRS_META_SKIPPED found in a
 * file's own metadata (an earlier read) are dropped.
 * Writer: one double column vector per channel, scalar double `fs`, and the
 * two texts above (UTF-8 bytes; `units` lists every channel, in order, which
 * also keeps the channel order through v7.3 files). Channel
 * names must be valid MATLAB identifiers; fs, Fs, metadata, units are reserved.
 */
mrs_status mrs_mat_read(const char *path, const mrs_io_options *opt, mrs_recording **out,
                        mrs_error *err);
mrs_status mrs_mat_write(const mrs_recording *rec, const char *path, const mrs_io_options *opt,
                         mrs_error *err);

/* ---- Atomic output ---- */

typedef struct mrs_atomic_file mrs_atomic_file;

/** Create a temporary file `PATH.XXXXXX.tmp` beside @p path (mode 0666 & ~umask). */
mrs_atomic_file *mrs_atomic_file_create(const char *path, mrs_error *err);
/** The stream to write to. */
FILE *mrs_atomic_file_stream(mrs_atomic_file *af);
/** The temporary file's path (for libraries that write to a path, e.g. matio). */
const char *mrs_atomic_file_temp_path(const mrs_atomic_file *af);
/** The destination path. */
const char *mrs_atomic_file_path(const mrs_atomic_file *af);
/** fflush, fsync, fclose (each checked: ENOSPC, EIO...), rename onto the
 *  destination. On failure the temporary file is removed. Once only. */
mrs_status mrs_atomic_file_commit(mrs_atomic_file *af, mrs_error *err);
/** Close and remove the temporary file (no-op after commit). */
void mrs_atomic_file_abort(mrs_atomic_file *af);
/** Abort if not committed, then free. NULL-safe. */
void mrs_atomic_file_destroy(mrs_atomic_file *af);

/* ---- Options of every result writer ---- */

/** What the writers of a result folder take (identification, fit, load
 *  study, damper, reproduction): one struct for all of them. */
typedef struct mrs_output_options {
    int figures;         /**< 1 (default): write the figures (data, script, and images
                              when rendering) */
    int render;          /**< 1 (default): run gnuplot for PNG/SVG; 0: data + script only */
    int details;         /**< 1 (default): also the intermediate steps' own outputs (load
                              study: each experiment's frf.csv and summary.json) */
    double f_max_plot;   /**< upper frequency of frequency-axis figures [Hz]; 0 (default):
                              the writer's own (30 Hz identification and fit, 25 Hz load
                              study) */
    const char *command; /**< command line recorded in the files; NULL: none */
} mrs_output_options;

/** Fill @p o with the defaults above. */
void mrs_output_options_default(mrs_output_options *o);

/* ---- Folders ---- */

/** "dir/name" into @p out (@p cap bytes) without a doubled slash; MRS_EINVAL
 *  naming the path when it does not fit. */
mrs_status mrs_path_join(char *out, size_t cap, const char *dir, const char *name,
                         mrs_error *err);

/** Create folder @p path and its parents (an existing folder is fine) and
 *  check that it can be written; errors name the folder. */
mrs_status mrs_make_dir(const char *path, mrs_error *err);

/**
 * An output folder that appears all at once. The results are written into a
 * temporary folder `PATH.XXXXXX.tmp` beside @p path (mrs_output_dir_path());
 * mrs_output_dir_commit() renames it onto @p path, so a run that fails, is
 * interrupted, or whose figures cannot be drawn leaves no half-written folder
 * (mrs_output_dir_abort() removes the temporary one).
 *
 * An existing @p path: an empty folder is replaced; a folder that mrsusp
 * wrote (it holds `command.txt`) is replaced only when @p replace is non-zero
 * (`--force`) and it holds nothing but what its list `.mrsusp-files` (written
 * at every commit) names, its old contents then removed after the new ones
 * are in place; anything else is refused (MRS_EEXIST naming the folder and
 * the first file not on the list, or the missing list), so a user's own
 * files are never deleted. Parents of @p path are created.
 */
typedef struct mrs_output_dir mrs_output_dir;

mrs_output_dir *mrs_output_dir_create(const char *path, int replace, mrs_error *err);
/** Where to write now (the temporary folder). */
const char *mrs_output_dir_path(const mrs_output_dir *od);
/** The folder the results will have. */
const char *mrs_output_dir_final(const mrs_output_dir *od);
/** Move the results into place (once). On failure the temporary folder is
 *  removed and an old folder kept. */
mrs_status mrs_output_dir_commit(mrs_output_dir *od, mrs_error *err);
/** Remove the temporary folder and everything in it (no-op after commit). */
void mrs_output_dir_abort(mrs_output_dir *od);
/** Abort if not committed, then free. NULL-safe. */
void mrs_output_dir_destroy(mrs_output_dir *od);

/* ---- summary.json (cJSON) ---- */

struct cJSON;

/** Print @p root (formatted) to @p path through the atomic writer. */
mrs_status mrs_json_write(const struct cJSON *root, const char *path, mrs_error *err);
/** Add @p x under @p name; a non-finite value becomes null. */
mrs_status mrs_json_add_number(struct cJSON *obj, const char *name, double x, mrs_error *err);
/** Add an array of @p n numbers under @p name (non-finite → null). */
mrs_status mrs_json_add_number_array(struct cJSON *obj, const char *name, const double *x,
                                     size_t n, mrs_error *err);

/** A summary.json under construction with a sticky status: every add after
 *  the first failure is a no-op, so a writer adds everything and checks once
 *  (mrs_json_builder_write). Each add puts its value into @p obj, an object
 *  (under @p name) or an array (@p name NULL: appended); non-finite numbers
 *  become null. The object and array adds return the new container (NULL
 *  after a failure, which later adds then ignore). */
typedef struct mrs_json_builder {
    struct cJSON *root; /**< the top-level object, owned by the builder */
    mrs_status status;  /**< MRS_OK, or the first failure */
    mrs_error err;      /**< the first failure's message */
} mrs_json_builder;

/** Start with an empty root object; returns the status (MRS_ENOMEM). */
mrs_status mrs_json_builder_init(mrs_json_builder *b);
/** Free the tree (NULL-safe; the builder can be initialised again). */
void mrs_json_builder_free(mrs_json_builder *b);
void mrs_json_num(mrs_json_builder *b, struct cJSON *obj, const char *name, double x);
/** An array of @p n numbers (non-finite → null). */
void mrs_json_nums(mrs_json_builder *b, struct cJSON *obj, const char *name, const double *x,
                   size_t n);
/** A string (@p s NULL → ""). */
void mrs_json_str(mrs_json_builder *b, struct cJSON *obj, const char *name, const char *s);
void mrs_json_bool(mrs_json_builder *b, struct cJSON *obj, const char *name, int x);
struct cJSON *mrs_json_obj(mrs_json_builder *b, struct cJSON *obj, const char *name);
struct cJSON *mrs_json_arr(mrs_json_builder *b, struct cJSON *obj, const char *name);
/** Attach a tree made elsewhere (ownership passes to the builder, also on
 *  failure; a NULL @p item counts as out of memory). */
void mrs_json_item(mrs_json_builder *b, struct cJSON *obj, const char *name, struct cJSON *item);
/** Write the root to @p path (mrs_json_write), or return the first failure
 *  with @p path in front of its message. The tree stays with the builder. */
mrs_status mrs_json_builder_write(const mrs_json_builder *b, const char *path, mrs_error *err);

/* ---- Channel mapping (`--map to=from[,to2=from2]`, mapping files) ---- */

typedef struct mrs_channel_map mrs_channel_map;

mrs_channel_map *mrs_channel_map_create(mrs_error *err);
void mrs_channel_map_destroy(mrs_channel_map *map);
/** Add the pairs of a `to=from[,to=from...]` string. `t=none` is not a pair:
 *  it says the file has no time column to use (mrs_io_options.ignore_time,
 *  which the caller sets). */
mrs_status mrs_channel_map_parse(mrs_channel_map *map, const char *spec, mrs_error *err);
/** Add the pairs of a file: lines `to = from`, `#` comments, blank lines. */
mrs_status mrs_channel_map_load(mrs_channel_map *map, const char *path, mrs_error *err);
size_t mrs_channel_map_count(const mrs_channel_map *map);
/** Rename every `from` to its `to` (all at once: a=b,b=a swaps). On error the
 *  recording is unchanged, except after an allocation failure mid-way. */
mrs_status mrs_channel_map_apply(const mrs_channel_map *map, mrs_recording *rec, mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
