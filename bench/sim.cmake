# Not a ctest test: run ./bench_sim by hand (issue 11 targets 1 and 2, see bench/README.md).
# The private sim header for mrs_sim_output_step (the recording loop); the CLI for the
# whole simulate command.
add_executable(bench_sim bench/bench_sim.c $<TARGET_OBJECTS:mrs_sim> $<TARGET_OBJECTS:mrs_model>
               $<TARGET_OBJECTS:mrs_io> $<TARGET_OBJECTS:mrs_core>)
target_include_directories(bench_sim PRIVATE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(bench_sim PRIVATE MRS_BENCH_CLI="$<TARGET_FILE:mrsusp_cli>")
target_link_libraries(bench_sim PRIVATE ${MRS_EXTERNAL})
add_dependencies(bench_sim mrsusp_cli)
