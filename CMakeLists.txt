cmake_minimum_required(VERSION 3.20)
# The version lives in include/mrsusp/version.h (compile time and run time
# see the same numbers); the project, the soname and the packages take it
# from there.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/include/mrsusp/version.h _mrs_version_lines
     REGEX "^#define MRS_VERSION_(MAJOR|MINOR|PATCH) [0-9]+$")
foreach(_l ${_mrs_version_lines})
  string(REGEX MATCH "MRS_VERSION_([A-Z]+) ([0-9]+)" _m "${_l}")
  set(_mrs_v_${CMAKE_MATCH_1} ${CMAKE_MATCH_2})
endforeach()
project(mrsusp VERSION ${_mrs_v_MAJOR}.${_mrs_v_MINOR}.${_mrs_v_PATCH} LANGUAGES C)
include(GNUInstallDirs)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MRS_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(MRS_WERROR "Treat warnings as errors" ON)
option(MRS_COVERAGE "Build with gcov instrumentation" OFF)
option(MRS_STRICT_TESTS "A declared test whose source is missing is an error" ON)

# Warnings: the full set the brief asks for. Zero warnings is enforced with -Werror.
set(MRS_WARN -Wall -Wextra -Wshadow -Wconversion -Wpedantic -Wstrict-prototypes
    -Wmissing-prototypes -Wformat=2 -Wundef)
if(MRS_WERROR)
  list(APPEND MRS_WARN -Werror)
endif()
add_compile_options(${MRS_WARN})
string(REPLACE ";" " " MRS_WARN_FLAGS "${MRS_WARN}") # for tools given flags as text (mkoctfile)
add_compile_definitions(_POSIX_C_SOURCE=200809L MRS_VERSION="${PROJECT_VERSION}")

if(MRS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # The simulator's inner loop (the dynamics F_X and the fixed-step
  # integrators: arithmetic on the state's fixed-size arrays, no memory of
  # its callers) keeps UBSan but not ASan: it is two thirds of the
  # sanitizer suite's time (perf of test_fit), and its memory is checked by
  # valgrind (scripts/reliability.sh) and by ASan in every caller.
  set_source_files_properties(src/sim/fast.c src/sim/integrators.c src/model/vehicle.c
                              PROPERTIES COMPILE_OPTIONS "-fno-sanitize=address")
endif()
if(MRS_COVERAGE)
  add_compile_options(--coverage -O0)
  add_link_options(--coverage)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(GSL REQUIRED IMPORTED_TARGET gsl)
pkg_check_modules(FFTW REQUIRED IMPORTED_TARGET fftw3)
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt)
pkg_check_modules(LIBCONFIG REQUIRED IMPORTED_TARGET libconfig)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
# zlib for `--compress` (MAT v5 miCOMPRESSED, channels compressed two at a
# time, src/io/mat5.c); without it matio compresses, one variable after the
# other, with its creation date in the header.
pkg_check_modules(ZLIB IMPORTED_TARGET zlib)
find_library(CSV_LIB csv REQUIRED)
find_library(FFTW_THREADS_LIB fftw3_threads REQUIRED)
find_library(M_LIB m REQUIRED)
find_package(OpenMP COMPONENTS C)
find_package(Threads REQUIRED)
# MPI for `mrsusp sweep` under mpirun/srun (issue 13): optional; without it
# everything but the sweep's MPI mode builds and works.
find_package(MPI COMPONENTS C)

# The library links everything but matio, which it loads when a file needs
# it (src/io/matio_lazy.h: linked, matio and HDF5's 35 libraries cost every
# process 25 ms at start-up). Its soname, for dlopen, from the library file.
set(MRS_EXTERNAL_LIB PkgConfig::GSL ${FFTW_THREADS_LIB} PkgConfig::FFTW PkgConfig::NLOPT
    PkgConfig::LIBCONFIG PkgConfig::CJSON ${CSV_LIB} Threads::Threads ${M_LIB} ${CMAKE_DL_LIBS})
if(OpenMP_C_FOUND)
  list(APPEND MRS_EXTERNAL_LIB OpenMP::OpenMP_C)
endif()
if(ZLIB_FOUND)
  list(APPEND MRS_EXTERNAL_LIB PkgConfig::ZLIB)
endif()
# Tests, benchmarks and fuzz targets also build MAT files with matio itself.
set(MRS_EXTERNAL ${MRS_EXTERNAL_LIB} PkgConfig::MATIO)
set(MRS_MATIO_SONAME "")
find_program(MRS_OBJDUMP NAMES objdump ${CMAKE_OBJDUMP})
foreach(_lib ${MATIO_LINK_LIBRARIES})
  if(MRS_OBJDUMP AND _lib MATCHES "matio" AND NOT MRS_MATIO_SONAME)
    execute_process(COMMAND ${MRS_OBJDUMP} -p ${_lib} OUTPUT_VARIABLE _dump ERROR_QUIET)
    if(_dump MATCHES "SONAME +([^ \n]+)")
      set(MRS_MATIO_SONAME ${CMAKE_MATCH_1})
    endif()
  endif()
endforeach()
if(NOT MRS_MATIO_SONAME)
  message(FATAL_ERROR "cannot find the soname of matio (${MATIO_LINK_LIBRARIES}): objdump -p "
                      "shows none; install binutils and libmatio-dev")
endif()
message(STATUS "matio is loaded when needed: ${MRS_MATIO_SONAME}")

# ---------------------------------------------------------------------------
# Library modules follow the data flow (docs/ARCHITECTURE.md). Each is an OBJECT
# library built from src/<module>/*.c; the public libmrsusp is all of them.
# MRS_DEPS_<m> lists the modules a module calls into (used to link tests of
# one module without the others, so a module can be tested in isolation).
set(MRS_MODULES core model sim dsp ident io plot frf spath fit damper loadstudy control sweep report)
set(MRS_DEPS_core "")
set(MRS_DEPS_model core)
set(MRS_DEPS_sim model core)
set(MRS_DEPS_dsp core)
set(MRS_DEPS_ident dsp model core)
set(MRS_DEPS_io core)
set(MRS_DEPS_plot io core)
set(MRS_DEPS_frf ident io plot dsp model core)
set(MRS_DEPS_spath frf ident io plot dsp model core)
set(MRS_DEPS_fit frf ident sim io plot dsp model core)
set(MRS_DEPS_damper ident sim io plot dsp model core)
set(MRS_DEPS_loadstudy spath frf ident sim io plot dsp model core)
set(MRS_DEPS_control spath frf ident sim io plot dsp model core)
set(MRS_DEPS_sweep control loadstudy frf spath ident sim io plot dsp model core)
set(MRS_DEPS_report control spath fit damper loadstudy frf ident sim io plot dsp model core)

set(MRS_ALL_OBJECTS "")
set(MRS_PRESENT_MODULES "")
foreach(m ${MRS_MODULES})
  file(GLOB _srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${m}/*.c)
  if(_srcs)
    add_library(mrs_${m} OBJECT ${_srcs})
    target_include_directories(mrs_${m} PUBLIC ${PROJECT_SOURCE_DIR}/include
                               PRIVATE ${PROJECT_SOURCE_DIR}/src/${m} ${PROJECT_SOURCE_DIR}/src)
    target_link_libraries(mrs_${m} PUBLIC ${MRS_EXTERNAL_LIB})
    set_target_properties(mrs_${m} PROPERTIES POSITION_INDEPENDENT_CODE ON)
    list(APPEND MRS_ALL_OBJECTS $<TARGET_OBJECTS:mrs_${m}>)
    list(APPEND MRS_PRESENT_MODULES ${m})
  endif()
endforeach()

# The library, static (libmrsusp.a, target mrsusp) and shared
# (libmrsusp.so.MAJOR -> libmrsusp.so.MAJOR.MINOR.PATCH, target
# mrsusp_shared), from the same objects; exported as mrsusp::mrsusp_static
# and mrsusp::mrsusp (cmake/mrs_install.cmake).
add_library(mrsusp STATIC ${MRS_ALL_OBJECTS})
target_include_directories(mrsusp PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(mrsusp PUBLIC "$<BUILD_INTERFACE:${MRS_EXTERNAL_LIB}>")
# matio's header, for the io module's types; its library through dlopen
target_include_directories(mrs_io PRIVATE ${MATIO_INCLUDE_DIRS})
target_compile_definitions(mrs_io PRIVATE MRS_MATIO_SONAME="${MRS_MATIO_SONAME}")
if(ZLIB_FOUND)
  target_compile_definitions(mrs_io PRIVATE MRS_HAVE_ZLIB=1)
  target_include_directories(mrs_io PRIVATE ${ZLIB_INCLUDE_DIRS})
endif()
set_target_properties(mrsusp PROPERTIES EXPORT_NAME mrsusp_static)
# The MPI part: only the sweep module talks to MPI (MRS_HAVE_MPI); what links
# its objects links MPI (tests/sweep.cmake does the same for its tests; the
# installed static library names MPI's libraries by path, mrs_install.cmake).
if(MPI_C_FOUND AND TARGET mrs_sweep)
  target_compile_definitions(mrs_sweep PRIVATE MRS_HAVE_MPI=1)
  target_link_libraries(mrs_sweep PUBLIC MPI::MPI_C)
  target_link_libraries(mrsusp PUBLIC "$<BUILD_INTERFACE:MPI::MPI_C>")
endif()

# The shared library exports what the public headers declare and nothing
# else: a linker version script made from include/mrsusp/*.h at build time
# (cmake/mrs_symbols.cmake says why a version script and how). The private
# functions the modules share through their own headers stay local.
file(GLOB MRS_PUBLIC_HEADERS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/mrsusp/*.h)
set(MRS_SYMBOL_MAP ${PROJECT_BINARY_DIR}/mrsusp.map)
add_custom_command(OUTPUT ${MRS_SYMBOL_MAP}
  COMMAND ${CMAKE_COMMAND} -DHEADER_DIR=${PROJECT_SOURCE_DIR}/include/mrsusp
          -DOUTPUT=${MRS_SYMBOL_MAP} -P ${PROJECT_SOURCE_DIR}/cmake/mrs_symbols.cmake
  DEPENDS ${MRS_PUBLIC_HEADERS} ${PROJECT_SOURCE_DIR}/cmake/mrs_symbols.cmake
  COMMENT "Public symbols of libmrsusp.so from include/mrsusp/*.h" VERBATIM)
add_custom_target(mrsusp_symbol_map DEPENDS ${MRS_SYMBOL_MAP})
add_library(mrsusp_shared SHARED ${MRS_ALL_OBJECTS})
add_dependencies(mrsusp_shared mrsusp_symbol_map)
target_include_directories(mrsusp_shared PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# libm in the interface: the headers' inline functions (bouc_wen.h) call it.
target_link_libraries(mrsusp_shared PRIVATE ${MRS_EXTERNAL_LIB} INTERFACE m)
if(MPI_C_FOUND AND TARGET mrs_sweep)
  target_link_libraries(mrsusp_shared PRIVATE MPI::MPI_C)
endif()
target_link_options(mrsusp_shared PRIVATE "LINKER:--version-script=${MRS_SYMBOL_MAP}"
                    "LINKER:--no-undefined")
set_target_properties(mrsusp_shared PROPERTIES OUTPUT_NAME mrsusp EXPORT_NAME mrsusp
                      VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
                      LINK_DEPENDS ${MRS_SYMBOL_MAP})
add_library(mrsusp::mrsusp ALIAS mrsusp_shared)
add_library(mrsusp::mrsusp_static ALIAS mrsusp)

# The command-line tool (on the static library: it runs without the shared
# one in its path).
file(GLOB MRS_CLI_SRCS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/cli/*.c)
add_executable(mrsusp_cli ${MRS_CLI_SRCS})
set_target_properties(mrsusp_cli PROPERTIES OUTPUT_NAME mrsusp)
target_include_directories(mrsusp_cli PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/src/cli)
target_link_libraries(mrsusp_cli PRIVATE mrsusp)

# Installation (headers, both libraries, pkg-config, CMake package, the CLI,
# man pages, bash completion) and the Python and Octave/MATLAB interfaces.
include(cmake/mrs_install.cmake)
include(cmake/mrs_docs.cmake)
include(cmake/mrs_bindings.cmake)

# ---------------------------------------------------------------------------
# Tests: one cmocka executable per module (tests/<module>.cmake declares them).
enable_testing()
include(cmake/mrs_test.cmake)
file(GLOB MRS_TEST_DEFS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/*.cmake)
foreach(f ${MRS_TEST_DEFS})
  include(${f})
endforeach()

# Benchmarks: in the release build's `all`; a sanitizer build (whose timings
# mean nothing) builds them only on request (cmake --build --target bench_x).
file(GLOB MRS_BENCH_DEFS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/*.cmake)
foreach(f ${MRS_BENCH_DEFS})
  include(${f})
endforeach()
if(MRS_SANITIZE)
  foreach(b bench_control bench_fit bench_identify bench_csv bench_io bench_sim bench_sweep)
    if(TARGET ${b})
      set_target_properties(${b} PROPERTIES EXCLUDE_FROM_ALL ON)
    endif()
  endforeach()
endif()
