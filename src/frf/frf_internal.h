/* Private helpers of the FRF module. */
#ifndef MRS_FRF_INTERNAL_H
#define MRS_FRF_INTERNAL_H

/* 1 for the metadata keys the writer makes from the table's channels
 * (inputs, output, outputs, input_units, output_units, units). */
int mrs_frf_reserved_key(const char *key);

#endif
