# Secondary-path models (SPEC §10): fits, filter, files, bad input, allocation failures.
mrs_test(test_spath SOURCES tests/test_spath.c MODULES spath)
