# Fuzz harnesses (issue 6). Included from tests/reliability.cmake.
#
# Always: replay_fuzz_<format>, the harness linked with replay_main.c, and a
# ctest test running it over the committed corpus fuzz/corpus/<format>/ (in
# the ASan build that replay runs under ASan + UBSan + LeakSanitizer).
# With -DMRS_FUZZ=ON and clang (fuzz/build.sh): fuzz_<format>, the libFuzzer
# binaries, with the library objects instrumented for coverage feedback.
option(MRS_FUZZ "Build the libFuzzer harnesses (clang; see fuzz/build.sh)" OFF)

# Every subcommand but main.c's dispatch; the report module's closure brings
# every other module.
# (paths relative to the project: mrs_fuzz_harness prefixes them)
file(GLOB MRS_FUZZ_CLI_SRCS CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}
     ${PROJECT_SOURCE_DIR}/src/cli/*.c)
list(REMOVE_ITEM MRS_FUZZ_CLI_SRCS src/cli/main.c)

# mrs_fuzz_harness(FORMAT SOURCES f.c... MODULES m...)
function(mrs_fuzz_harness fmt)
  cmake_parse_arguments(F "" "" "SOURCES;MODULES" ${ARGN})
  mrs_module_closure(mods ${F_MODULES})
  set(objs "")
  foreach(m ${mods})
    if(TARGET mrs_${m})
      list(APPEND objs $<TARGET_OBJECTS:mrs_${m}>)
    endif()
  endforeach()
  set(srcs fuzz/fuzz_${fmt}.c fuzz/fuzz_common.c ${F_SOURCES})
  list(TRANSFORM srcs PREPEND ${PROJECT_SOURCE_DIR}/)
  # Replay driver: part of the default build and test suite.
  add_executable(replay_fuzz_${fmt} ${srcs} ${PROJECT_SOURCE_DIR}/fuzz/replay_main.c ${objs})
  target_include_directories(replay_fuzz_${fmt} PRIVATE ${PROJECT_SOURCE_DIR}/include
                             ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/src/cli
                             ${PROJECT_SOURCE_DIR}/fuzz)
  target_link_libraries(replay_fuzz_${fmt} PRIVATE ${MRS_EXTERNAL})
  mrs_link_modules(replay_fuzz_${fmt} ${mods})
  add_test(NAME fuzz_replay_${fmt} COMMAND replay_fuzz_${fmt} fuzz/corpus/${fmt}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(fuzz_replay_${fmt} PROPERTIES TIMEOUT 120 LABELS reliability)
  if(MRS_FUZZ)
    add_executable(fuzz_${fmt} ${srcs} ${objs})
    target_include_directories(fuzz_${fmt} PRIVATE ${PROJECT_SOURCE_DIR}/include
                               ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/src/cli
                               ${PROJECT_SOURCE_DIR}/fuzz)
    target_compile_options(fuzz_${fmt} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${fmt} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(fuzz_${fmt} PRIVATE ${MRS_EXTERNAL})
    mrs_link_modules(fuzz_${fmt} ${mods})
  endif()
endfunction()

if(MRS_FUZZ)
  # Coverage feedback from the library code itself, not only the harness.
  foreach(m ${MRS_PRESENT_MODULES})
    target_compile_options(mrs_${m} PRIVATE -fsanitize=fuzzer-no-link)
  endforeach()
endif()

mrs_fuzz_harness(csv MODULES io)
mrs_fuzz_harness(mat MODULES io)
mrs_fuzz_harness(params MODULES model)
mrs_fuzz_harness(cli SOURCES ${MRS_FUZZ_CLI_SRCS} MODULES report control sweep)
