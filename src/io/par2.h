/* Private to the io module: two tasks at once on the machine's two cores
 * (issue 11: formatting, compression and the page faults of freshly read
 * arrays cost more than the I/O itself). */
#ifndef MRS_IO_PAR2_H
#define MRS_IO_PAR2_H

/* Runs task(ctx, 0) in the calling thread and task(ctx, 1) in a second one
 * (after the first when no thread can be made), and returns when both are
 * done. The thread is created and joined in the call: no pool outlives it,
 * so the process may fork afterwards and the child use the library (an
 * OpenMP pool left behind would deadlock that child). */
void mrs_io_run2(void (*task)(void *ctx, int part), void *ctx);

#endif
