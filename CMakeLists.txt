cmake_minimum_required(VERSION 3.25)
project(lensbake VERSION 0.1.0 LANGUAGES CXX)
include(GNUInstallDirs)

# --- options -------------------------------------------------------------------------------
option(LENSBAKE_NATIVE "Compile for this machine's CPU (-march=native)" ON)
option(LENSBAKE_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(LENSBAKE_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(LENSBAKE_TESTS "Build the Catch2 tests" ON)
option(LENSBAKE_BENCH "Build the Google Benchmark programs" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# Floating point: no -ffast-math. -fno-math-errno lets sqrt vectorise; -ffp-contract=off keeps
# the scalar and batched lens tracers (and live vs cached rendering) bit-identical.
set(LENSBAKE_FLAGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
    -fno-math-errno -ffp-contract=off)
if(LENSBAKE_NATIVE)
    list(APPEND LENSBAKE_FLAGS -march=native)
endif()
# clang (the fuzz build): the batched tracer (common/optics/trace.cpp) joins lane conditions with
# `&` on bools on purpose (no branch per lane); gcc has no such warning.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    list(APPEND LENSBAKE_FLAGS -Wno-bitwise-instead-of-logical)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O3 -g -DNDEBUG")

if(LENSBAKE_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                        -fno-sanitize-recover=undefined)
    add_link_options(-fsanitize=address,undefined)
endif()

# libFuzzer (fuzz/CMakeLists.txt): every target is compiled with the fuzzer's coverage
# instrumentation and ASan + UBSan, so that the search is steered by the library code the fuzz
# targets link; only the fuzz targets link libFuzzer itself (-fsanitize=fuzzer, which brings its
# main()), everything else links the sanitizer runtimes alone.
if(LENSBAKE_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
        message(FATAL_ERROR "LENSBAKE_FUZZ needs clang for libFuzzer (the `fuzz` preset uses "
                            "clang++)")
    endif()
    add_compile_options(-fsanitize=fuzzer-no-link,address,undefined
                        -fno-sanitize-recover=undefined -fno-omit-frame-pointer
                        -fsanitize-ignorelist=${CMAKE_SOURCE_DIR}/fuzz/sanitizer-ignorelist.txt)
    add_link_options(-fsanitize=address,undefined)
endif()

# --- dependencies (Debian packages; scripts/setup-deps installs them) ----------------------
find_package(glm REQUIRED)
find_package(fmt REQUIRED)
find_package(tl-expected REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenEXR REQUIRED)  # 3.x config; linked PRIVATE: no public header includes it
find_package(PNG REQUIRED)      # linked PUBLIC: tests read written PNGs back with libpng
find_package(zstd REQUIRED)     # lens cache chunks (Debian's libzstd-dev ships the config)
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)  # cache keys and checksums

# --- the shared library --------------------------------------------------------------------
file(GLOB LENSBAKE_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/common/*/*.cpp)
add_library(lensbake_common STATIC ${LENSBAKE_COMMON_SOURCES})
target_include_directories(lensbake_common PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_options(lensbake_common PUBLIC ${LENSBAKE_FLAGS})
target_link_libraries(lensbake_common PUBLIC glm::glm fmt::fmt tl::expected nlohmann_json::nlohmann_json TBB::tbb PNG::PNG CLI11::CLI11 PRIVATE OpenEXR::OpenEXR zstd::libzstd_shared PkgConfig::XXHASH)
target_compile_definitions(lensbake_common PUBLIC LENSBAKE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                           LENSBAKE_VERSION="${PROJECT_VERSION}")

# --- executables ---------------------------------------------------------------------------
file(GLOB BAKE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bake/*.cpp)
add_executable(bake ${BAKE_SOURCES})
target_link_libraries(bake PRIVATE lensbake_common CLI11::CLI11)

if(EXISTS ${CMAKE_SOURCE_DIR}/render/CMakeLists.txt)
    add_subdirectory(render)
endif()

# --- install: cmake --install build [--prefix P] (docs/search-path.md) --------------------------
install(TARGETS bake RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY lenses scenes DESTINATION ${CMAKE_INSTALL_DATADIR}/lensbake
        PATTERN "*.tmp*" EXCLUDE)
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

# --- tests ---------------------------------------------------------------------------------
if(LENSBAKE_TESTS)
    enable_testing()
    add_subdirectory(tests)
endif()

if(LENSBAKE_BENCH)
    add_subdirectory(bench)
endif()

if(LENSBAKE_FUZZ)
    add_subdirectory(fuzz)
endif()
