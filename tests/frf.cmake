# FRF tables and frf.csv (frf.h): round trips, files of the previous
# version, malformed files, the table of an identification, summary.json.
mrs_test(test_frf SOURCES tests/test_frf.c MODULES frf)
