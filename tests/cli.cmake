mrs_cli_test(cli_basic SCRIPT tests/cli_basic.sh TIMEOUT 300)
# The option engine and every command's table (help complete, under 80
# columns, options exact), and the result-folder and figure contract end to end.
file(GLOB _mrs_cli_test_srcs CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}
     ${PROJECT_SOURCE_DIR}/src/cli/*.c)
list(REMOVE_ITEM _mrs_cli_test_srcs src/cli/main.c) # every command but the dispatch
mrs_test(test_cli_options SOURCES tests/test_cli_options.c ${_mrs_cli_test_srcs}
         MODULES report control sweep)
mrs_cli_test(cli_output SCRIPT tests/cli_output.sh TIMEOUT 300)
# Figures when gnuplot goes wrong: no half-written image is kept (a gnuplot
# failing half way, an image cut short with exit 0, a full disk), and a
# gnuplot that never returns is killed at the 60 s limit (the test waits it).
mrs_cli_test(cli_figures SCRIPT tests/cli_figures.sh TIMEOUT 300)
# Lab-style variants of one recording (issue 15): units, delimiters, decimal
# commas, time columns, missing samples, --map mistakes and the plausibility
# warnings of identify.
mrs_cli_test(cli_lab SCRIPT tests/cli_lab.sh TIMEOUT 300)
# Every example of the README's "Using mrsusp" block as written (2-3 min:
# the control study and the full reproduce): label slow.
mrs_cli_test(cli_readme SCRIPT tests/cli_readme.sh LABELS slow TIMEOUT 900)
