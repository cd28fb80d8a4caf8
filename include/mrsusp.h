/**
 * @file mrsusp.h
 * @brief Every public header of mrsusp, for programs that use the library:
 *
 *     #include <mrsusp.h>
 *     cc prog.c $(pkg-config --cflags --libs mrsusp)
 *
 * or in CMake `find_package(mrsusp)` and `target_link_libraries(prog
 * mrsusp::mrsusp)`. The headers, one per topic, may also be included one by
 * one (<mrsusp/ident.h>, ...). What they declare is the library's API; the
 * shared library exports nothing else.
 */
#ifndef MRSUSP_H
#define MRSUSP_H

#include "mrsusp/version.h"
#include "mrsusp/cplx.h"

#include "mrsusp/status.h"
#include "mrsusp/alloc.h"
#include "mrsusp/core.h"
#include "mrsusp/recording.h"

#include "mrsusp/params.h"
#include "mrsusp/bouc_wen.h"
#include "mrsusp/vehicle.h"
#include "mrsusp/linearize.h"
#include "mrsusp/sim.h"

#include "mrsusp/dsp.h"
#include "mrsusp/welch.h"
#include "mrsusp/mimo_h1.h"
#include "mrsusp/ident.h"

#include "mrsusp/io.h"
#include "mrsusp/plot.h"
#include "mrsusp/frf.h"

#include "mrsusp/spath.h"
#include "mrsusp/fit.h"
#include "mrsusp/replay.h"
#include "mrsusp/damper.h"
#include "mrsusp/load_study.h"
#include "mrsusp/control.h"
#include "mrsusp/control_study.h"
#include "mrsusp/sweep.h"
#include "mrsusp/reproduce.h"

#endif
