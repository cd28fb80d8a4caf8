# Semi-active control in closed loop (issue 10, SPEC §10).
mrs_test(test_control SOURCES tests/test_control.c MODULES control TIMEOUT 300)
# mrsusp spath and mrsusp control end to end.
mrs_cli_test(cli_control SCRIPT tests/cli_control.sh TIMEOUT 300)
