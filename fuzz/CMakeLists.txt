# libFuzzer targets (clang only; the top-level CMakeLists.txt compiles every target with the
# coverage instrumentation and ASan + UBSan when LENSBAKE_FUZZ is ON):
#   cmake --preset fuzz && cmake --build build-fuzz -j2 --target lens_parser_fuzz
#
# Each target links the library targets everything else links, so that a new source file in the
# library never breaks the fuzz build; only the fuzz executables link libFuzzer (its main()).

# lens_parser_fuzz: lens files (pbrt .dat and native .lens) through optics::parse_lens()
add_executable(lens_parser_fuzz lens_parser_fuzz.cpp)
target_link_libraries(lens_parser_fuzz PRIVATE lensbake_common)
target_link_options(lens_parser_fuzz PRIVATE -fsanitize=fuzzer)
