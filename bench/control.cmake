# Not a ctest test: run ./bench_control by hand (ns per controller step, issue 10).
mrs_module_closure(_bench_control_mods control)
set(_bench_control_objs "")
foreach(m ${_bench_control_mods})
  list(APPEND _bench_control_objs $<TARGET_OBJECTS:mrs_${m}>)
endforeach()
add_executable(bench_control bench/bench_control.c ${_bench_control_objs})
target_include_directories(bench_control PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(bench_control PRIVATE ${MRS_EXTERNAL})
