# Installation where the conventions say (GNUInstallDirs): headers in
# include/ (mrsusp.h and mrsusp/*.h), libmrsusp.a and libmrsusp.so* in the
# library folder, mrsusp.pc in its pkgconfig/, the CMake package in
# cmake/mrsusp/, the CLI in bin/. Man pages and bash completion:
# mrs_docs.cmake; Python and Octave: mrs_bindings.cmake.
#
# Everything installed is relocatable: `cmake --install build --prefix DIR`
# into any DIR gives a working tree (mrsusp.pc finds its prefix from its own
# place, ${pcfiledir}; the CMake package from its config file's).
include(CMakePackageConfigHelpers)

# What a program that links the static library also needs: the libraries
# libmrsusp.a calls directly, by name (theirs come with their shared
# objects; the shared libmrsusp carries its own).
# (matio is loaded at run time when a file needs it: src/io/matio_lazy.h)
set(MRS_STATIC_LINK_NAMES fftw3_threads fftw3 gsl gslcblas nlopt config cjson csv ${CMAKE_DL_LIBS})
if(ZLIB_FOUND)
  list(APPEND MRS_STATIC_LINK_NAMES z)
endif()
# OpenMP by its runtime's name (gomp), so that a consumer needs no OpenMP
# set-up of its own.
set(_mrs_static_install ${MRS_STATIC_LINK_NAMES})
if(OpenMP_C_FOUND)
  list(APPEND _mrs_static_install ${OpenMP_C_LIB_NAMES})
endif()
if(MPI_C_FOUND AND TARGET mrs_sweep)
  list(APPEND _mrs_static_install ${MPI_C_LIBRARIES})
endif()
list(APPEND _mrs_static_install Threads::Threads m)
target_link_libraries(mrsusp PUBLIC "$<INSTALL_INTERFACE:${_mrs_static_install}>")

install(TARGETS mrsusp mrsusp_shared EXPORT mrsusp-targets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS mrsusp_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/include/mrsusp.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/mrsusp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.h")

# CMake package: find_package(mrsusp) gives mrsusp::mrsusp (shared) and
# mrsusp::mrsusp_static.
set(MRS_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/mrsusp)
install(EXPORT mrsusp-targets NAMESPACE mrsusp:: DESTINATION ${MRS_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/mrsusp-config.cmake.in
                              ${PROJECT_BINARY_DIR}/mrsusp-config.cmake
                              INSTALL_DESTINATION ${MRS_CMAKE_DIR})
# 0.x: minor versions may break the API (SameMinorVersion); from 1.0 on,
# SameMajorVersion as the soname.
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(_mrs_compat SameMinorVersion)
else()
  set(_mrs_compat SameMajorVersion)
endif()
write_basic_package_version_file(${PROJECT_BINARY_DIR}/mrsusp-config-version.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY ${_mrs_compat})
install(FILES ${PROJECT_BINARY_DIR}/mrsusp-config.cmake
              ${PROJECT_BINARY_DIR}/mrsusp-config-version.cmake
        DESTINATION ${MRS_CMAKE_DIR})

# pkg-config: `pkg-config --cflags --libs mrsusp` (shared), `mrsusp-static`
# for the archive (named by its path: -lmrsusp would find the .so). The prefix is the .pc file's own place, so it holds wherever
# the tree is installed.
set(MRS_PC_DIR ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
file(RELATIVE_PATH MRS_PC_TO_PREFIX /prefix/${MRS_PC_DIR} /prefix)
string(REGEX REPLACE "/$" "" MRS_PC_TO_PREFIX "${MRS_PC_TO_PREFIX}")
set(_mrs_pc_private fftw3_threads csv)
if(ZLIB_FOUND)
  list(APPEND _mrs_pc_private z)
endif()
if(OpenMP_C_FOUND)
  list(APPEND _mrs_pc_private ${OpenMP_C_LIB_NAMES})
endif()
list(APPEND _mrs_pc_private pthread m)
list(REMOVE_DUPLICATES _mrs_pc_private)
set(MRS_PC_LIBS_PRIVATE "")
foreach(_n ${_mrs_pc_private})
  string(APPEND MRS_PC_LIBS_PRIVATE " -l${_n}")
endforeach()
# MPI (the sweep's MPI mode) by path: Debian keeps libmpi outside the
# linker's default folders.
if(MPI_C_FOUND AND TARGET mrs_sweep)
  foreach(_l ${MPI_C_LIBRARIES})
    string(APPEND MRS_PC_LIBS_PRIVATE " ${_l}")
  endforeach()
endif()
configure_file(${PROJECT_SOURCE_DIR}/cmake/mrsusp.pc.in ${PROJECT_BINARY_DIR}/mrsusp.pc @ONLY)
configure_file(${PROJECT_SOURCE_DIR}/cmake/mrsusp-static.pc.in
               ${PROJECT_BINARY_DIR}/mrsusp-static.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/mrsusp.pc ${PROJECT_BINARY_DIR}/mrsusp-static.pc
        DESTINATION ${MRS_PC_DIR})

# The README's examples: from a simulation to a plot in Python and in Octave.
install(FILES ${PROJECT_SOURCE_DIR}/python/examples/plot_paths.py
              ${PROJECT_SOURCE_DIR}/octave/examples/plot_paths.m
        DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)
# The sweep study files `mrsusp sweep --help` points to.
install(FILES ${PROJECT_SOURCE_DIR}/examples/sweep/controller.cfg
              ${PROJECT_SOURCE_DIR}/examples/sweep/load.cfg
              ${PROJECT_SOURCE_DIR}/examples/sweep/quick.cfg
              ${PROJECT_SOURCE_DIR}/examples/sweep/seeds.cfg
              ${PROJECT_SOURCE_DIR}/examples/sweep/slurm.sh
        DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples/sweep)

# A shared library installed where the loader looks (/usr/local/lib, ...) is
# found by programs only once the loader's cache knows it: ldconfig, run as
# Debian's packages run it, for a real install (no DESTDIR) by root into one
# of those folders. Any other prefix needs the run path or LD_LIBRARY_PATH
# (README).
set(MRS_INSTALL_LIBDIR ${CMAKE_INSTALL_LIBDIR})
install(CODE "set(MRS_INSTALL_LIBDIR \"${MRS_INSTALL_LIBDIR}\")")
install(CODE [[
  set(_dir "${CMAKE_INSTALL_PREFIX}/${MRS_INSTALL_LIBDIR}")
  find_program(_ldconfig ldconfig PATHS /sbin /usr/sbin NO_DEFAULT_PATH)
  execute_process(COMMAND id -u OUTPUT_VARIABLE _uid OUTPUT_STRIP_TRAILING_WHITESPACE
                  ERROR_QUIET)
  if("$ENV{DESTDIR}" STREQUAL "" AND _ldconfig AND _uid STREQUAL "0" AND
     _dir MATCHES "^/(usr/(local/)?)?lib(/[a-z0-9_]+-linux-gnu[a-z0-9_]*)?/?$")
    message(STATUS "Running ldconfig for ${_dir}")
    execute_process(COMMAND ${_ldconfig} RESULT_VARIABLE _rc)
  endif()
]])
