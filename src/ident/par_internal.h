/* Two independent pieces of work on both cores (private to ident). */
#ifndef MRSUSP_PAR_INTERNAL_H
#define MRSUSP_PAR_INTERNAL_H

/* Run a(arg_a) on this thread and b(arg_b) on a second one, and return when
 * both are done. When no thread can be created, b runs here after a: the
 * same results, since a and b must share nothing they write. */
void mrs_par2(void (*a)(void *), void *arg_a, void (*b)(void *), void *arg_b);

/* on != 0: mrs_par2 runs b after a on the calling thread, as when no thread
 * can be made (the tests compare both ways; not for use during a run). */
void mrs_par_set_serial(int on);

#endif
