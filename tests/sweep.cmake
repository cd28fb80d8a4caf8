# The sweep (issue 13): the library (study files, cases, each kind's declared
# summary.json numbers, failures, stopping and resuming, folders) and the
# CLI end to end (serial, --jobs 2 and mpirun -np 3 give the same
# results.csv; a sweep interrupted and run again; refused study files; the
# FRF band against numpy).
mrs_test(test_sweep SOURCES tests/test_sweep.c MODULES sweep TIMEOUT 300)
mrs_cli_test(cli_sweep SCRIPT tests/cli_sweep.sh TIMEOUT 300)
# The MPI part of the build is the sweep module's: what links its objects
# links MPI, and the CLI test then runs the MPI mode too.
if(MPI_C_FOUND)
  if(TEST cli_sweep)
    set_tests_properties(cli_sweep PROPERTIES ENVIRONMENT
      "MRS_SWEEP_MPI=1;MRS_SWEEP_MPIRUN=${MPIEXEC_EXECUTABLE}")
  endif()
endif()
