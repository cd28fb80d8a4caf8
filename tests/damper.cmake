# MR damper module (issue 4): loops, modulation, Bouc-Wen benchmark, fitting.
mrs_test(test_damper SOURCES tests/test_damper.c MODULES damper TIMEOUT 120)
# The full-length benchmark sweep (run with `ctest -L slow`).
mrs_test(test_damper_slow SOURCES tests/test_damper_slow.c MODULES damper LABELS slow TIMEOUT 600)
# The command line end to end (subcommands, outputs, the error contract).
mrs_cli_test(test_damper_cli SCRIPT tests/test_damper_cli.sh TIMEOUT 300)
