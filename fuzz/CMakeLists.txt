# libFuzzer targets (clang only):
#   cmake --preset fuzz && cmake --build build-fuzz -j2 --target lens_parser_fuzz
#   build-fuzz/bin/lens_parser_fuzz build-fuzz/corpus fuzz/corpus -max_total_time=600
# (new inputs go to the first directory; fuzz/corpus holds the checked-in seeds).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "LENSBAKE_FUZZ needs clang for libFuzzer (the `fuzz` preset uses clang++)")
endif()

set(LENSBAKE_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)

# The parser's sources are compiled into the target instead of linking lensbake_common: that way
# libFuzzer's coverage instrumentation reaches them (it steers the search), and the target does
# not depend on the rest of the library building under clang.
add_executable(lens_parser_fuzz lens_parser_fuzz.cpp
    ${CMAKE_SOURCE_DIR}/common/optics/lens_file.cpp
    ${CMAKE_SOURCE_DIR}/common/optics/prescription.cpp)
target_include_directories(lens_parser_fuzz PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_options(lens_parser_fuzz PRIVATE ${LENSBAKE_FLAGS} ${LENSBAKE_FUZZ_FLAGS})
target_link_options(lens_parser_fuzz PRIVATE ${LENSBAKE_FUZZ_FLAGS})
target_link_libraries(lens_parser_fuzz PRIVATE fmt::fmt tl::expected)
