# CSV reader benchmark (not a test): ./bench_csv [rows]
add_executable(bench_csv bench/bench_csv.c $<TARGET_OBJECTS:mrs_io> $<TARGET_OBJECTS:mrs_core>)
target_include_directories(bench_csv PRIVATE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(bench_csv PRIVATE ${MRS_EXTERNAL})
# Reading and writing recordings (issue 11 target 3, not a test): ./bench_io [repeats [dir]]
add_executable(bench_io bench/bench_io.c)
target_link_libraries(bench_io PRIVATE mrsusp ${MRS_EXTERNAL})
