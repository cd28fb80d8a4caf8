# Identification speed against numpy/scipy (issues 3 and 11; not a ctest test, see bench/README.md):
#   ./bench_identify [REC.csv|REC.mat]     (no file: simulates the paper protocol)
add_executable(bench_identify bench/bench_identify.c)
target_compile_definitions(bench_identify PRIVATE MRS_BENCH_DIR="${PROJECT_SOURCE_DIR}/bench"
                           MRS_BENCH_CLI="$<TARGET_FILE:mrsusp_cli>")
target_link_libraries(bench_identify PRIVATE mrsusp ${MRS_EXTERNAL})
add_dependencies(bench_identify mrsusp_cli)
