/**
 * @file version.h
 * @brief The version of mrsusp, at compile time (these macros) and at run
 *        time (mrs_version(), mrs_version_number()).
 *
 * The numbers below are the project's version: CMakeLists.txt reads them
 * from this file, so the shared library's soname (libmrsusp.so.MAJOR), the
 * pkg-config and CMake package versions and mrs_version() all follow them.
 * A program built against one version and run with another shared library
 * can compare MRS_VERSION_NUMBER with mrs_version_number().
 */
#ifndef MRSUSP_VERSION_H
#define MRSUSP_VERSION_H

#define MRS_VERSION_MAJOR 0
#define MRS_VERSION_MINOR 1
#define MRS_VERSION_PATCH 0

#define MRS_VERSION_STR_(x) #x
#define MRS_VERSION_STR(x) MRS_VERSION_STR_(x)
/** "MAJOR.MINOR.PATCH", e.g. "0.1.0". */
#define MRS_VERSION_STRING                                                                     \
    MRS_VERSION_STR(MRS_VERSION_MAJOR) "." MRS_VERSION_STR(MRS_VERSION_MINOR) "."              \
        MRS_VERSION_STR(MRS_VERSION_PATCH)
/** MAJOR·10000 + MINOR·100 + PATCH, for #if comparisons. */
#define MRS_VERSION_NUMBER (MRS_VERSION_MAJOR * 10000 + MRS_VERSION_MINOR * 100 + MRS_VERSION_PATCH)

#ifdef __cplusplus
extern "C" {
#endif

/** The version of the library linked at run time, "MAJOR.MINOR.PATCH"
 *  (e.g. "0.1.0"; compare MRS_VERSION_STRING, the headers' version). */
const char *mrs_version(void);

/** The version of the library linked at run time, as MRS_VERSION_NUMBER. */
long mrs_version_number(void);

#ifdef __cplusplus
}
#endif
#endif
