# The Octave MEX functions mrsusp_simulate, mrsusp_read, mrsusp_identify
# (octave/), built with `mkoctfile --mex` on libmrsusp.so and mrsusp_bind.
# The same sources build with MATLAB's mex (octave/build_mex.m).
#
# Built into build/octave/mex/, installed into <libdir>/mrsusp/octave/:
# both two folders below the library, so one relative run path
# ($ORIGIN/../..) finds libmrsusp.so in the build tree and when installed.
if(NOT MRS_OCTAVE)
  return()
endif()
find_program(MRS_MKOCTFILE mkoctfile)
find_program(MRS_OCTAVE_CLI octave-cli)
if(NOT MRS_MKOCTFILE)
  if(MRS_OCTAVE STREQUAL "ON")
    message(FATAL_ERROR "MRS_OCTAVE=ON but mkoctfile is missing (Debian: liboctave-dev)")
  endif()
  set(MRS_OCTAVE_INSTALL_DIR "")
  return()
endif()
set(MRS_MEX_DIR ${PROJECT_BINARY_DIR}/octave/mex)
set(MRS_MEX_FILES "")
set(MRS_MEX_HELP "")
set(MRS_MEX_HELP_SRC "")
foreach(_f mrsusp_simulate mrsusp_read mrsusp_identify)
  set(_out ${MRS_MEX_DIR}/${_f}.mex)
  add_custom_command(OUTPUT ${_out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${MRS_MEX_DIR}
    COMMAND ${CMAKE_COMMAND} -E env "CFLAGS=-O2 -std=c11 -D_POSIX_C_SOURCE=200809L ${MRS_WARN_FLAGS}"
            ${MRS_MKOCTFILE} --mex -o ${_out}
            -I${PROJECT_SOURCE_DIR}/include -I${PROJECT_SOURCE_DIR}/src -I${PROJECT_SOURCE_DIR}/src/cli
            -I${PROJECT_SOURCE_DIR}/python/csrc -I${PROJECT_SOURCE_DIR}/octave
            ${PROJECT_SOURCE_DIR}/octave/${_f}.c ${PROJECT_SOURCE_DIR}/octave/mrs_mex.c
            $<TARGET_FILE:mrsusp_bind> -L$<TARGET_FILE_DIR:mrsusp_shared> -lmrsusp
            "-Wl,-rpath,\\$ORIGIN/../.."
    DEPENDS ${PROJECT_SOURCE_DIR}/octave/${_f}.c ${PROJECT_SOURCE_DIR}/octave/mrs_mex.c
            ${PROJECT_SOURCE_DIR}/octave/mrs_mex.h mrsusp_bind mrsusp_shared
    COMMENT "MEX function ${_f} (mkoctfile --mex)" VERBATIM)
  list(APPEND MRS_MEX_FILES ${_out})
  # Its help text (`help mrsusp_identify`): an M-file beside the MEX file,
  # which Octave and MATLAB call first (octave/mrsusp_identify.m says why).
  add_custom_command(OUTPUT ${MRS_MEX_DIR}/${_f}.m
    COMMAND ${CMAKE_COMMAND} -E make_directory ${MRS_MEX_DIR}
    COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/octave/${_f}.m ${MRS_MEX_DIR}/${_f}.m
    DEPENDS ${PROJECT_SOURCE_DIR}/octave/${_f}.m VERBATIM)
  list(APPEND MRS_MEX_HELP ${MRS_MEX_DIR}/${_f}.m)
  list(APPEND MRS_MEX_HELP_SRC ${PROJECT_SOURCE_DIR}/octave/${_f}.m)
endforeach()
add_custom_target(mrsusp_octave ALL DEPENDS ${MRS_MEX_FILES} ${MRS_MEX_HELP})
if(NOT MRS_OCTAVE_INSTALL_DIR)
  set(MRS_OCTAVE_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/mrsusp/octave)
endif()
install(FILES ${MRS_MEX_FILES} DESTINATION ${MRS_OCTAVE_INSTALL_DIR}
        PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ
                    WORLD_EXECUTE)
install(FILES ${MRS_MEX_HELP_SRC} DESTINATION ${MRS_OCTAVE_INSTALL_DIR})
# For MATLAB's mex: the MEX sources and build_mex.m, and in bind/ the CLI's
# option engine they use (src/cli without main.c, python/csrc/bind.*).
set(MRS_MATLAB_DIR ${CMAKE_INSTALL_DATADIR}/mrsusp/matlab)
install(FILES ${PROJECT_SOURCE_DIR}/octave/mrsusp_simulate.c ${PROJECT_SOURCE_DIR}/octave/mrsusp_read.c
              ${PROJECT_SOURCE_DIR}/octave/mrsusp_identify.c ${PROJECT_SOURCE_DIR}/octave/mrs_mex.c
              ${PROJECT_SOURCE_DIR}/octave/mrs_mex.h ${PROJECT_SOURCE_DIR}/octave/build_mex.m
              ${MRS_MEX_HELP_SRC}
        DESTINATION ${MRS_MATLAB_DIR})
file(GLOB _mrs_cli_h ${PROJECT_SOURCE_DIR}/src/cli/*.h)
install(FILES ${_mrs_cli_lib_srcs} ${_mrs_cli_h} ${PROJECT_SOURCE_DIR}/python/csrc/bind.c
              ${PROJECT_SOURCE_DIR}/python/csrc/bind.h
        DESTINATION ${MRS_MATLAB_DIR}/bind)
set(MRS_OCTAVE_BUILT ON)
