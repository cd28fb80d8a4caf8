# mrs_module_closure(OUT mod...) : the modules plus everything they depend on.
function(mrs_module_closure out)
  set(todo ${ARGN})
  set(done "")
  while(todo)
    list(POP_FRONT todo m)
    if(NOT m IN_LIST done)
      list(APPEND done ${m})
      list(APPEND todo ${MRS_DEPS_${m}})
    endif()
  endwhile()
  set(${out} ${done} PARENT_SCOPE)
endfunction()

# mrs_link_modules(TARGET mod...) : link what the modules' own code needs beyond
# MRS_EXTERNAL (the sweep module's MPI, when the build has it).
function(mrs_link_modules target)
  if(MPI_C_FOUND AND "sweep" IN_LIST ARGN)
    target_link_libraries(${target} PRIVATE MPI::MPI_C)
  endif()
endfunction()

# mrs_test(NAME SOURCES f.c... MODULES m... [LABELS l...] [TIMEOUT s])
# Builds a cmocka executable linked with the object code of the named modules
# (and their dependencies) only, and registers it with ctest. Tests run with the
# project root as working directory so fixtures and ../shared/data resolve.
function(mrs_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;MODULES;LABELS;ARGS" ${ARGN})
  # During parallel development a declared test may not exist yet.
  # MRS_STRICT_TESTS (default ON in CI via scripts/test.sh) makes that an error.
  foreach(src ${T_SOURCES})
    if(NOT EXISTS ${PROJECT_SOURCE_DIR}/${src})
      if(MRS_STRICT_TESTS)
        message(FATAL_ERROR "test ${name}: missing source ${src}")
      endif()
      message(WARNING "test ${name}: missing source ${src}; test skipped")
      return()
    endif()
  endforeach()
  mrs_module_closure(mods ${T_MODULES})
  set(objs "")
  foreach(m ${mods})
    if(TARGET mrs_${m})
      list(APPEND objs $<TARGET_OBJECTS:mrs_${m}>)
    endif()
  endforeach()
  add_executable(${name} ${T_SOURCES} ${objs})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/include
                             ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(${name} PRIVATE PkgConfig::CMOCKA ${MRS_EXTERNAL})
  mrs_link_modules(${name} ${mods})
  add_test(NAME ${name} COMMAND ${name} ${T_ARGS} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT}
                       ENVIRONMENT "MRS_BUILD_DIR=${PROJECT_BINARY_DIR};CMOCKA_MESSAGE_OUTPUT=stdout")
  if(T_LABELS)
    set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}")
  endif()
endfunction()

# mrs_cli_test(NAME SCRIPT file.sh [LABELS ...]) : an end-to-end test of the
# installed-style CLI, a shell script run with the mrsusp binary path as $1.
function(mrs_cli_test name)
  cmake_parse_arguments(T "" "SCRIPT;TIMEOUT" "LABELS" ${ARGN})
  add_test(NAME ${name} COMMAND bash ${PROJECT_SOURCE_DIR}/${T_SCRIPT} $<TARGET_FILE:mrsusp_cli>
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT})
  if(T_LABELS)
    set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}")
  endif()
endfunction()
