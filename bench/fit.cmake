# Fit speed against the v0.1 path in the same run (issue 11 target 5; not a
# ctest test, see bench/README.md):  ./bench_fit [repeats [dir]]
add_executable(bench_fit bench/bench_fit.c)
target_compile_definitions(bench_fit PRIVATE MRS_BENCH_CLI="$<TARGET_FILE:mrsusp_cli>")
target_link_libraries(bench_fit PRIVATE PkgConfig::CJSON)
add_dependencies(bench_fit mrsusp_cli)
