mrs_test(test_io_csv SOURCES tests/test_io_csv.c MODULES io)
mrs_test(test_io_mat SOURCES tests/test_io_mat.c MODULES io)
mrs_test(test_io_atomic SOURCES tests/test_io_atomic.c MODULES io)
mrs_test(test_io_lab SOURCES tests/test_io_lab.c MODULES io)
