# The Python package (python/: `import mrsusp`) and the Octave/MATLAB MEX
# functions (octave/: mrsusp_simulate, mrsusp_read, mrsusp_identify), both on
# libmrsusp.so and on mrsusp_bind: the CLI's option engine and tables
# (src/cli, without main.c) and python/csrc/bind.c, so that their keyword
# arguments are the CLI's options (python/csrc/bind.h says why).
#
# Built when their tools are found (Debian: python3-dev, python3-numpy;
# octave, liboctave-dev) and not in the sanitizer build (an interpreter
# without the sanitizer runtime cannot load instrumented code).
set(MRS_PYTHON AUTO CACHE STRING "Build the Python package: AUTO, ON, OFF")
set(MRS_OCTAVE AUTO CACHE STRING "Build the Octave MEX functions: AUTO, ON, OFF")
set(MRS_PYTHON_INSTALL_DIR "" CACHE STRING "Where the Python package goes (relative: to the prefix)")
set(MRS_OCTAVE_INSTALL_DIR "" CACHE STRING "Where the MEX functions go (relative: to the prefix)")
if(MRS_SANITIZE)
  set(MRS_PYTHON OFF)
  set(MRS_OCTAVE OFF)
endif()

if(MRS_PYTHON OR MRS_OCTAVE)
  file(GLOB _mrs_cli_lib_srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/cli/*.c)
  list(REMOVE_ITEM _mrs_cli_lib_srcs ${PROJECT_SOURCE_DIR}/src/cli/main.c)
  add_library(mrsusp_bind STATIC ${_mrs_cli_lib_srcs} ${PROJECT_SOURCE_DIR}/python/csrc/bind.c)
  target_include_directories(mrsusp_bind PUBLIC ${PROJECT_SOURCE_DIR}/python/csrc
                             ${PROJECT_SOURCE_DIR}/src/cli ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(mrsusp_bind PUBLIC mrsusp_shared)
  set_target_properties(mrsusp_bind PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()

# ---- Python ------------------------------------------------------------------------------
if(MRS_PYTHON)
  # The Debian interpreter, whose python3-numpy the package is built for
  # (a python3 first in PATH may be another one without numpy).
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  if(MRS_PYTHON STREQUAL "ON")
    find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
  else()
    find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
  endif()
endif()
if(MRS_PYTHON AND Python3_Development.Module_FOUND AND Python3_NumPy_FOUND)
  set(MRS_PY_BUILD_DIR ${PROJECT_BINARY_DIR}/python/mrsusp)
  Python3_add_library(mrsusp_python MODULE WITH_SOABI
                      ${PROJECT_SOURCE_DIR}/python/csrc/module.c
                      ${PROJECT_SOURCE_DIR}/python/csrc/results.c
                      ${PROJECT_SOURCE_DIR}/python/csrc/control.c)
  target_link_libraries(mrsusp_python PRIVATE mrsusp_bind mrsusp_shared Python3::NumPy)
  set_target_properties(mrsusp_python PROPERTIES OUTPUT_NAME _mrsusp
                        LIBRARY_OUTPUT_DIRECTORY ${MRS_PY_BUILD_DIR})
  # The package in the build tree (PYTHONPATH=build/python), kept in step
  # with its sources.
  add_custom_command(OUTPUT ${MRS_PY_BUILD_DIR}/__init__.py
    COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/python/mrsusp/__init__.py
            ${MRS_PY_BUILD_DIR}/__init__.py
    DEPENDS ${PROJECT_SOURCE_DIR}/python/mrsusp/__init__.py VERBATIM)
  add_custom_target(mrsusp_python_files ALL DEPENDS ${MRS_PY_BUILD_DIR}/__init__.py)
  # Installed where the interpreter looks: Debian's dist-packages of the
  # prefix (/usr: lib/python3/dist-packages; /usr/local and others:
  # lib/python3.X/dist-packages), site-packages elsewhere.
  if(NOT MRS_PYTHON_INSTALL_DIR)
    if(CMAKE_INSTALL_PREFIX STREQUAL "/usr" AND Python3_SITEARCH MATCHES "dist-packages")
      set(MRS_PYTHON_INSTALL_DIR lib/python3/dist-packages)
    elseif(Python3_SITEARCH MATCHES "dist-packages")
      set(MRS_PYTHON_INSTALL_DIR lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages)
    else()
      set(MRS_PYTHON_INSTALL_DIR lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages)
    endif()
  endif()
  # The module finds libmrsusp.so relative to itself, wherever the prefix.
  file(RELATIVE_PATH _mrs_py_to_lib /p/${MRS_PYTHON_INSTALL_DIR}/mrsusp /p/${CMAKE_INSTALL_LIBDIR})
  set_target_properties(mrsusp_python PROPERTIES INSTALL_RPATH "$ORIGIN/${_mrs_py_to_lib}")
  install(TARGETS mrsusp_python LIBRARY DESTINATION ${MRS_PYTHON_INSTALL_DIR}/mrsusp)
  install(FILES ${PROJECT_SOURCE_DIR}/python/mrsusp/__init__.py
          DESTINATION ${MRS_PYTHON_INSTALL_DIR}/mrsusp)
  set(MRS_PYTHON_BUILT ON)
else()
  set(MRS_PYTHON_INSTALL_DIR "")
endif()

# ---- Octave / MATLAB -------------------------------------------------------------------------
include(${PROJECT_SOURCE_DIR}/cmake/mrs_octave.cmake OPTIONAL)
