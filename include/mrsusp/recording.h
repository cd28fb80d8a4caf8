/**
 * @file recording.h
 * @brief A recording: named channels sampled at one rate, plus metadata.
 *
 * What `simulate` produces and `identify` consumes, whatever file it came
 * from (CSV, MAT). Channel names follow SPEC §11 (`t`, `i_fr`, `F_sa_fr`,
 * `a_sf`, ...); units are SI strings ("N", "m/s^2"). Metadata is an ordered
 * list of key/value strings (fs, seed, parameters, version, command line).
 */
#ifndef MRSUSP_RECORDING_H
#define MRSUSP_RECORDING_H

#include <stddef.h>

#include "mrsusp/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Metadata key a reader sets when it skipped channels of the file unread
 *  (mrs_io_options.channels): their names, comma-separated.
 *  mrs_recording_require() lists them beside the channels present. */
#define MRS_META_SKIPPED "read_skipped_channels"

typedef struct mrs_recording mrs_recording;

/** New empty recording of @p n samples per channel at @p fs [Hz] (> 0, finite).
 *  n may be 0 for a recording whose channels are added with their length. */
mrs_recording *mrs_recording_create(double fs, size_t n, mrs_error *err);
/** NULL-safe. */
void mrs_recording_destroy(mrs_recording *rec);

double mrs_recording_fs(const mrs_recording *rec);
/** Declare the sample rate [Hz] (> 0, finite; nothing is resampled): for
 *  readers that learn it after the samples. */
mrs_status mrs_recording_set_fs(mrs_recording *rec, double fs, mrs_error *err);
size_t mrs_recording_length(const mrs_recording *rec);
size_t mrs_recording_channel_count(const mrs_recording *rec);
const char *mrs_recording_channel_name(const mrs_recording *rec, size_t k);
const char *mrs_recording_channel_unit(const mrs_recording *rec, size_t k);
double *mrs_recording_channel_data(mrs_recording *rec, size_t k);
const double *mrs_recording_channel_data_const(const mrs_recording *rec, size_t k);

/**
 * Add a channel of mrs_recording_length() samples, copied from @p data (or
 * zeros when NULL). @p unit may be NULL (""). A duplicate name is MRS_EINVAL.
 * Returns a pointer to the channel's storage in *out (if non-NULL).
 */
mrs_status mrs_recording_add_channel(mrs_recording *rec, const char *name, const char *unit,
                                     const double *data, double **out, mrs_error *err);

/** Same, but takes ownership of @p data (allocated with mrs_malloc). On error
 *  @p data is freed. */
mrs_status mrs_recording_adopt_channel(mrs_recording *rec, const char *name, const char *unit,
                                       double *data, mrs_error *err);

/**
 * Add a channel over @p data (mrs_recording_length() samples) that the
 * recording does not own: a view into memory it holds (mrs_recording_hold(),
 * e.g. a file mapped copy-on-write by a reader), valid and writable until
 * the recording is destroyed. Never freed by the recording, not even on
 * error. A duplicate name is MRS_EINVAL.
 */
mrs_status mrs_recording_view_channel(mrs_recording *rec, const char *name, const char *unit,
                                      double *data, mrs_error *err);

/**
 * Make the recording release @p held with @p release(held) when it is
 * destroyed, after its channels: the memory its views live in. One holder
 * per recording (a second is MRS_EINVAL).
 */
mrs_status mrs_recording_hold(mrs_recording *rec, void *held, void (*release)(void *held),
                              mrs_error *err);

/** Index of channel @p name, or -1. */
long mrs_recording_find(const mrs_recording *rec, const char *name);

/** Data of channel @p name, or NULL if absent. */
const double *mrs_recording_get(const mrs_recording *rec, const char *name);

/** Data of channel @p name; MRS_ENOTFOUND with a message naming the channel,
 *  the source file and the channels present, when absent. */
mrs_status mrs_recording_require(const mrs_recording *rec, const char *name, const double **data,
                                 mrs_error *err);

/** Rename channel @p from to @p to (channel mapping, `--map to=from`). */
mrs_status mrs_recording_rename(mrs_recording *rec, const char *from, const char *to,
                                mrs_error *err);

/** Remove channel @p name (no-op if absent). */
void mrs_recording_remove(mrs_recording *rec, const char *name);

/** Metadata: set (replace if present), get (NULL if absent), iterate. */
mrs_status mrs_recording_set_meta(mrs_recording *rec, const char *key, const char *value,
                                  mrs_error *err);
const char *mrs_recording_meta(const mrs_recording *rec, const char *key);
size_t mrs_recording_meta_count(const mrs_recording *rec);
const char *mrs_recording_meta_key(const mrs_recording *rec, size_t k);
const char *mrs_recording_meta_value(const mrs_recording *rec, size_t k);

/** Time of the first sample [s] in the file's own time axis (its `t` column;
 *  0 when it has none). Times the user gives (an analysis window) count in it. */
double mrs_recording_t0(const mrs_recording *rec);
void mrs_recording_set_t0(mrs_recording *rec, double t0);

/**
 * A new recording of samples [i0, i0 + n) of @p rec: every channel (the `t`
 * column too, its values as they were), units, metadata and source, t0
 * advanced by i0/fs, and the metadata `slice_from_s` = i0/fs. NULL on error:
 * MRS_EINVAL (NULL, n = 0, the span past the end), MRS_ENOMEM.
 */
mrs_recording *mrs_recording_slice(const mrs_recording *rec, size_t i0, size_t n,
                                   mrs_error *err);

/** What to do with missing samples (NaN; empty cells in a CSV file). */
typedef enum mrs_missing_policy {
    MRS_MISSING_REFUSE = 0,  /**< an error naming the first one (default) */
    MRS_MISSING_DROP,        /**< drop the rows at the start and the end that have one;
                                  one inside the record is an error */
    MRS_MISSING_INTERPOLATE  /**< as DROP at the ends; inside, linear interpolation
                                  between the neighbouring samples of the channel */
} mrs_missing_policy;

/** "refuse", "drop", "interpolate" ↔ enum (MRS_EINVAL naming the text). */
mrs_status mrs_missing_policy_parse(const char *name, mrs_missing_policy *out, mrs_error *err);

/** What mrs_recording_fill_missing() did. */
typedef struct mrs_missing_report {
    size_t dropped_start, dropped_end; /**< rows dropped at the start and the end */
    size_t interpolated;               /**< samples interpolated (all channels) */
    size_t longest_run;                /**< longest run of interpolated samples in a channel */
    char longest_channel[64];          /**< where ("" if none) */
} mrs_missing_report;

/**
 * Apply @p policy to the NaN samples of every channel. DROP and
 * INTERPOLATE remove the leading and trailing rows where any channel is NaN
 * (t0 moves with them); INTERPOLATE fills runs inside the record linearly
 * between the samples around them; DROP (and REFUSE for any NaN) refuses a
 * NaN inside the record with MRS_EFORMAT naming the channel, the sample and
 * its time. Inf is always refused. Records what was done as metadata
 * (`missing_dropped_start`, `missing_dropped_end`, `missing_interpolated`,
 * `missing_longest_run`) when anything was; @p report may be NULL. A
 * recording left with fewer than 2 samples is MRS_ESHORT.
 */
mrs_status mrs_recording_fill_missing(mrs_recording *rec, mrs_missing_policy policy,
                                      mrs_missing_report *report, mrs_error *err);

/** Where the recording came from (a file path), for error messages. */
mrs_status mrs_recording_set_source(mrs_recording *rec, const char *source, mrs_error *err);
const char *mrs_recording_source(const mrs_recording *rec);

/** Set the unit of channel @p k ("" for none). */
mrs_status mrs_recording_set_unit(mrs_recording *rec, size_t k, const char *unit,
                                  mrs_error *err);

/* ---- Units (SPEC §2: SI in the library; conversions at the file edge) ---- */

/**
 * The SI equivalent of a unit as lab files write it: value_SI = *scale ·
 * value, *si the SI spelling. Known: N, kN, daN; m, cm, mm, um/µm; m/s^2
 * (also m/s2, m/s², m s^-2), g and G (standard gravity 9.80665 m/s^2), mg;
 * A, mA; s, ms; Hz, kHz; m/s, mm/s; "" and "-" (no unit: scale 1, si "").
 * Blanks around the unit are ignored; otherwise case-sensitive (mm is not
 * Mm). MRS_ENOTFOUND for anything else (nothing is set).
 */
mrs_status mrs_unit_to_si(const char *unit, double *scale, const char **si);

/** The SI unit of a SPEC §11 channel name: t s; i_* A; f_exc_* Hz; z_r_*,
 *  z_sa_* m; F_sa_*, F_mr_*, F_t_* N; a_sf m/s^2. NULL for other names. */
const char *mrs_channel_si_unit(const char *name);

/**
 * Convert every channel whose unit is known (mrs_unit_to_si) but not SI to
 * SI in place and set its unit to the SI spelling; each conversion is
 * recorded as metadata `unit_conversion_<channel> = "<from> -> <si> x
 * <scale>"`. Channels without a unit or with one mrsusp does not know are
 * left as they are (mrs_recording_check_unit() refuses them where used).
 */
mrs_status mrs_recording_units_to_si(mrs_recording *rec, mrs_error *err);

/**
 * Set the units of named channels from "CH=UNIT[,CH=UNIT...]" (the CLI's
 * `--units`, for files whose header states none or a wrong one). Each unit
 * must be known (MRS_EINVAL naming it and the channel), each channel present
 * (MRS_ENOTFOUND listing the channels). Call before
 * mrs_recording_units_to_si().
 */
mrs_status mrs_recording_set_units(mrs_recording *rec, const char *spec, mrs_error *err);

/**
 * Channel @p name is usable as the SI quantity its SPEC §11 name implies:
 * no unit (SI assumed, as SPEC §11 says), or an SI unit of the right
 * quantity. MRS_EFORMAT naming the channel and its unit for a unit mrsusp
 * cannot convert, a unit of another quantity ("F_sa_fr" in m: a wrong
 * mapping) or one not yet converted; MRS_ENOTFOUND when absent. Channels
 * with other names always pass.
 */
mrs_status mrs_recording_check_unit(const mrs_recording *rec, const char *name,
                                    mrs_error *err);
/** mrs_recording_check_unit() for every channel with a SPEC §11 name. */
mrs_status mrs_recording_check_units(const mrs_recording *rec, mrs_error *err);

/**
 * Check every channel for NaN/Inf: MRS_EFORMAT naming the channel and the
 * first bad sample (index and time).
 */
mrs_status mrs_recording_check_finite(const mrs_recording *rec, mrs_error *err);

#ifdef __cplusplus
}
#endif
#endif
