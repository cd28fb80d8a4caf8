/* What the MEX functions mrsusp_simulate, mrsusp_read and mrsusp_identify
 * share (Octave's `mkoctfile --mex` and MATLAB's `mex` build the same C
 * source): name/value options (or one struct of them) given to the CLI's
 * option engine (python/csrc/bind.h), recordings as structs, errors.
 *
 * A recording is a struct with one field per channel (a column vector;
 * names that are not valid field names have their other characters
 * replaced by '_'), and the fields
 *   fs        sample rate [Hz]
 *   units     struct: channel field -> unit ('' when the file states none)
 *   metadata  struct: key -> value (char)
 *   names     cell array of the channels' own names, in order
 *   source    the file it came from ('' for none)
 * A channel whose name is one of these gets a trailing '_'. */
#ifndef MRSUSP_MRS_MEX_H
#define MRSUSP_MRS_MEX_H

#include "mex.h"

#include "bind.h"

/* Raise an error "mrsusp:<status>" with the message (after freeing what the
 * caller holds: it does not return). Before mb_end(), the caller names the
 * options in it as Octave's users write them: mrs_mex_names(). */
void mrs_mex_fail(const mrs_error *err);
/* @p err's message with "--window-length" as "window_length" and "-o" as
 * "o" (mb_names()), for the options of @p c. */
void mrs_mex_names(const mb_call *c, mrs_error *err);

/* Options from prhs[first..nrhs): name/value pairs, or one struct of them,
 * into the call; then applied. Names in @p extra (NULL-terminated) are the
 * reader's own (split_matrix, missing, units, keep_units): set on the call's
 * mrs_io_options. 0, or -1 with @p err set. */
int mrs_mex_options(mb_call *c, int nrhs, const mxArray *prhs[], int first,
                    const char *const *extra, mrs_error *err);

/* The recording as a struct (the recording is destroyed). */
mxArray *mrs_mex_from_recording(mrs_recording *rec);
/* A recording from such a struct (each channel copied once): one struct,
 * real vectors of doubles; its fs, or when it has none (no field fs, or
 * empty) the option fs of @p c (mb_recording_fs()). NULL with @p err set,
 * naming the channel or fs. */
mrs_recording *mrs_mex_to_recording(const mxArray *s, const mb_call *c, mrs_error *err);

/* The reader's own options (beside the CLI's --fs, --map, --map-file). */
extern const char *const MRS_MEX_READ_EXTRAS[];

#endif
