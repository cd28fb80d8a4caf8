mrs_cli_test(cli_basic SCRIPT tests/cli_basic.sh TIMEOUT 300)
# The option engine and every command's table (help complete, under 80
# columns, options exact), and the result-folder and figure contract end to end.
mrs_test(test_cli_options SOURCES tests/test_cli_options.c src/cli/cli.c src/cli/options.c
         src/cli/groups.c src/cli/output.c src/cli/cmd_simulate.c src/cli/cmd_identify.c
         src/cli/cmd_fit.c src/cli/cmd_load_study.c src/cli/cmd_params.c src/cli/cmd_damper.c
         src/cli/cmd_damper_fit.c src/cli/cmd_damper_studies.c src/cli/cmd_reproduce.c
         src/cli/cmd_spath.c src/cli/cmd_control.c src/cli/cmd_sweep.c
         MODULES report control sweep)
mrs_cli_test(cli_output SCRIPT tests/cli_output.sh TIMEOUT 300)
# Lab-style variants of one recording (issue 15): units, delimiters, decimal
# commas, time columns, missing samples, --map mistakes and the plausibility
# warnings of identify.
mrs_cli_test(cli_lab SCRIPT tests/cli_lab.sh TIMEOUT 300)
# Every example of the README's "Using mrsusp" block as written (2-3 min:
# the control study and the full reproduce): label slow.
mrs_cli_test(cli_readme SCRIPT tests/cli_readme.sh LABELS slow TIMEOUT 900)
