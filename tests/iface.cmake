# Issue 12: mrsusp where its users work — any number of outputs, the
# installed library (shared + static, pkg-config, CMake package), its
# exported symbols, the man pages and bash completion, and the Python and
# Octave interfaces, each against the CLI's numbers.
mrs_test(test_ident_outputs SOURCES tests/test_ident_outputs.c MODULES frf ident io)
mrs_cli_test(cli_outputs SCRIPT tests/cli_outputs.sh TIMEOUT 120)
