# Reliability (issue 6): corpus replay of the fuzz harnesses, malformed-file
# suite, allocation-failure injection, numerical faults, CLI end-to-end checks.
include(${PROJECT_SOURCE_DIR}/fuzz/targets.cmake)
mrs_test(test_reliability_malformed SOURCES tests/test_reliability_malformed.c MODULES io model
         LABELS reliability TIMEOUT 60)
mrs_test(test_reliability_alloc SOURCES tests/test_reliability_alloc.c
         MODULES fit loadstudy frf sim LABELS reliability TIMEOUT 240)
mrs_test(test_reliability_paths SOURCES tests/test_reliability_paths.c MODULES io model
         LABELS reliability TIMEOUT 60)
mrs_cli_test(cli_reliability SCRIPT tests/cli_reliability.sh TIMEOUT 240)
set_tests_properties(cli_reliability PROPERTIES LABELS reliability)
# Under ASan, LeakSanitizer ignores HDF5's own leaks on corrupt v7.3 files
# (third-party; fuzz/lsan.supp) — never mrsusp's.
foreach(t fuzz_replay_csv fuzz_replay_mat fuzz_replay_params fuzz_replay_cli
          test_reliability_malformed test_reliability_alloc test_reliability_paths cli_reliability)
  if(TEST ${t})
    set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT
                 "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/fuzz/lsan.supp")
  endif()
endforeach()
# matio trusts sizes in corrupt headers: a huge request must return NULL (as
# in production) for the corpus replay, not end in ASan's size report.
if(TEST fuzz_replay_mat AND MRS_SANITIZE)
  set_property(TEST fuzz_replay_mat APPEND PROPERTY ENVIRONMENT
               "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:allocator_may_return_null=1")
endif()
