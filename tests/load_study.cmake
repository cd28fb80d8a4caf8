# Load study (SPEC §7): library tests (default suite: constructed paths, the
# linearised model, a 50 s hold-protocol experiment) and the full paper-length
# experiment (LABELS slow), and the CLI end to end.
mrs_test(test_load_study SOURCES tests/test_load_study.c MODULES loadstudy TIMEOUT 180)
mrs_test(test_load_study_slow SOURCES tests/test_load_study.c MODULES loadstudy ARGS --slow
         LABELS slow TIMEOUT 900)
mrs_cli_test(cli_load_study SCRIPT tests/cli_load_study.sh TIMEOUT 300)
