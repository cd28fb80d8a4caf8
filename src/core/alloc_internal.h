/* Private to the library (core, used by sim and io): memory advice that is
 * not part of the allocator interface of mrsusp/alloc.h. */
#ifndef MRSUSP_ALLOC_INTERNAL_H
#define MRSUSP_ALLOC_INTERNAL_H

#include <stddef.h>

/*
 * Transparent huge pages for the 2 MiB-aligned interior of a large fresh
 * buffer about to be filled, or of a file mapping (Linux MADV_HUGEPAGE;
 * advice only: failure is harmless and ignored, nothing elsewhere). A 10 kHz,
 * 90 s run records 20 channels of 7.2 MB: with 4 KiB pages that is 35 000
 * first-touch faults, which on a virtual machine cost more than the whole
 * integration (or than copying a channel read from a file).
 */
void mrs_advise_hugepages(void *p, size_t bytes);

#endif
