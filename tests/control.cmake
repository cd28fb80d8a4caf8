# Semi-active control in closed loop (issue 10, SPEC §10).
mrs_test(test_control SOURCES tests/test_control.c MODULES control TIMEOUT 300)
