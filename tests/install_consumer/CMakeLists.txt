# A user's project on the installed mrsusp (tests/test_install.sh):
#   cmake -S . -B b -DCMAKE_PREFIX_PATH=<prefix> [-DMRS_CONSUMER_STATIC=ON]
cmake_minimum_required(VERSION 3.20)
project(mrsusp_consumer LANGUAGES C)
option(MRS_CONSUMER_STATIC "Link mrsusp::mrsusp_static instead of mrsusp::mrsusp" OFF)
find_package(mrsusp 0.1 REQUIRED)
add_executable(consumer consumer.c)
set_target_properties(consumer PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(consumer PRIVATE -Wall -Wextra -Wpedantic -Werror)
if(MRS_CONSUMER_STATIC)
  target_link_libraries(consumer PRIVATE mrsusp::mrsusp_static)
else()
  target_link_libraries(consumer PRIVATE mrsusp::mrsusp)
endif()
