find_package(benchmark REQUIRED)

# One Google Benchmark program per bench/<name>_bench.cpp.
file(GLOB LENSBAKE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(src ${LENSBAKE_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE lensbake_common benchmark::benchmark)
endforeach()

# Stress run of the exact lens tracer (bench/lens_stress.h): build/bin/lens_stress --help
add_executable(lens_stress lens_stress.cpp)
target_link_libraries(lens_stress PRIVATE lensbake_common CLI11::CLI11)

# Relative illumination across the image (docs/falloff.svg): build/bin/lens_falloff --help
add_executable(lens_falloff lens_falloff.cpp)
target_link_libraries(lens_falloff PRIVATE lensbake_common CLI11::CLI11)

# Lens cache figures (docs/BENCHMARKS.md, "Lens cache"): build/bin/image_compare REF IMG...,
# build/bin/camera_rays_time SCENE [--cache ...] [--plan ...] (the camera's share of a render)
add_executable(image_compare image_compare.cpp)
target_link_libraries(image_compare PRIVATE lensbake_common CLI11::CLI11)
if(TARGET lensbake_render)
    add_executable(camera_rays_time camera_rays_time.cpp)
    target_link_libraries(camera_rays_time PRIVATE lensbake_render CLI11::CLI11)
endif()

# The live camera's set-up (docs/BENCHMARKS.md, "Live camera set-up"):
# build/bin/live_lens_setup_time SCENE [--repeat R] [--threads N]
if(TARGET lensbake_render)
    add_executable(live_lens_setup_time live_lens_setup_time.cpp)
    target_link_libraries(live_lens_setup_time PRIVATE lensbake_render CLI11::CLI11)
endif()
