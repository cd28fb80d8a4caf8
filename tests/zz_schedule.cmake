# Scheduling hints for `ctest -j`: start the longest tests first, so that a
# fresh build (no cost data yet) does not end with one long test running alone.
# Included last (file name sorts last). Numbers are rough seconds under ASan.
foreach(pair cli_reproduce:140 test_fit:35 test_io_csv:32 cli_load_study:30 cli_fit:26
             cli_reliability:60 cli_sweep:30 cli_control:25 test_load_study:20 test_damper:19 cli_basic:16 test_damper_cli:15)
  string(REPLACE ":" ";" kv ${pair})
  list(GET kv 0 name)
  list(GET kv 1 cost)
  if(TEST ${name})
    set_tests_properties(${name} PROPERTIES COST ${cost})
  endif()
endforeach()
