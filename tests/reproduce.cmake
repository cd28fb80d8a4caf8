# mrsusp reproduce (issue 5): the report generator against fixed numbers, and
# the command end to end (--quick) with its error contract.
mrs_test(test_reproduce SOURCES tests/test_reproduce.c MODULES report TIMEOUT 120)
mrs_cli_test(cli_reproduce SCRIPT tests/cli_reproduce.sh TIMEOUT 900)
# The full run (paper protocol, 10 kHz, 90 s runs): under 5 minutes, the fit
# recovers Table 2. Long, so not in the default suite (ctest -L slow).
add_test(NAME cli_reproduce_full
         COMMAND bash ${PROJECT_SOURCE_DIR}/tests/cli_reproduce.sh $<TARGET_FILE:mrsusp_cli> full
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_reproduce_full PROPERTIES TIMEOUT 1500 LABELS slow)
