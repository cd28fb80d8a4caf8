# Issue 12: mrsusp where its users work — any number of outputs, the
# installed library (shared + static, pkg-config, CMake package), its
# exported symbols, the man pages and bash completion, and the Python and
# Octave interfaces, each against the CLI's numbers.
mrs_test(test_ident_outputs SOURCES tests/test_ident_outputs.c MODULES frf ident io)
mrs_cli_test(cli_outputs SCRIPT tests/cli_outputs.sh TIMEOUT 120)
# The bindings' common core with the CLI's option engine, here so that the
# sanitizer build checks it too (interpreters cannot load instrumented code).
file(GLOB _mrs_test_cli_srcs RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src/cli/*.c)
list(REMOVE_ITEM _mrs_test_cli_srcs src/cli/main.c)
mrs_test(test_bind SOURCES tests/test_bind.c python/csrc/bind.c ${_mrs_test_cli_srcs}
         MODULES report control sweep)
if(TARGET test_bind)
  target_include_directories(test_bind PRIVATE ${PROJECT_SOURCE_DIR}/src/cli
                             ${PROJECT_SOURCE_DIR}/python/csrc)
endif()

# The installed tree and its consumers (pkg-config, find_package shared and
# static), the interfaces loaded from it. Not in the sanitizer build: a
# consumer without the sanitizer runtime cannot load an instrumented library.
if(NOT MRS_SANITIZE)
  add_test(NAME test_install COMMAND bash ${PROJECT_SOURCE_DIR}/tests/test_install.sh
           ${PROJECT_BINARY_DIR} ${CMAKE_COMMAND} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(test_install PROPERTIES TIMEOUT 180
                       ENVIRONMENT "MRS_PYTHON_DIR=${MRS_PYTHON_INSTALL_DIR};MRS_OCTAVE_DIR=${MRS_OCTAVE_INSTALL_DIR}")
endif()

# The shared library's exports are the headers' declarations, nothing more.
add_test(NAME test_symbols COMMAND bash ${PROJECT_SOURCE_DIR}/tests/test_symbols.sh ${PROJECT_BINARY_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(test_symbols PROPERTIES TIMEOUT 60)
# Man pages and completion against --help.
if(MRS_DOCS AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME test_docs COMMAND bash ${PROJECT_SOURCE_DIR}/tests/test_docs.sh ${PROJECT_BINARY_DIR}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(test_docs PROPERTIES TIMEOUT 60)
endif()

# Python: the Debian pytest against the CLI's numbers on the same files.
if(MRS_PYTHON_BUILT)
  add_test(NAME python_mrsusp
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(python_mrsusp PROPERTIES TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;MRSUSP_CLI=$<TARGET_FILE:mrsusp_cli>;PYTHONDONTWRITEBYTECODE=1")
endif()

# Octave: the MEX functions with octave-cli against the CLI's files.
if(MRS_OCTAVE_BUILT AND MRS_OCTAVE_CLI)
  add_test(NAME octave_mrsusp
           COMMAND ${MRS_OCTAVE_CLI} --norc --no-gui ${PROJECT_SOURCE_DIR}/octave/tests/test_mrsusp.m
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(octave_mrsusp PROPERTIES TIMEOUT 300
    ENVIRONMENT "MRSUSP_CLI=$<TARGET_FILE:mrsusp_cli>;MRSUSP_MEX=${MRS_MEX_DIR}"
    DEPENDS mrsusp_octave)
endif()

# Scheduling hints for ctest -j (rough seconds): start the long ones first.
foreach(pair test_install:14 python_mrsusp:12 octave_mrsusp:10 test_docs:8 test_symbols:4
             cli_outputs:4)
  string(REPLACE ":" ";" kv ${pair})
  list(GET kv 0 name)
  list(GET kv 1 cost)
  if(TEST ${name})
    set_tests_properties(${name} PROPERTIES COST ${cost})
  endif()
endforeach()
