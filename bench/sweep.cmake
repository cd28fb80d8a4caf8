# Sweep throughput against the serial loop (issue 13; not a ctest test, see
# bench/README.md):  ./bench_sweep [CASES [TMPDIR]]
add_executable(bench_sweep bench/bench_sweep.c)
target_compile_definitions(bench_sweep PRIVATE MRS_CLI_PATH="$<TARGET_FILE:mrsusp_cli>"
                           MRS_MPIEXEC="${MPIEXEC_EXECUTABLE}")
target_link_libraries(bench_sweep PRIVATE mrsusp ${MRS_EXTERNAL})
add_dependencies(bench_sweep mrsusp_cli)
