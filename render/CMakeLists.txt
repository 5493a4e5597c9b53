# The `render` executable; its code (everything but main.cpp) is the library lensbake_render,
# which the tests link (tests/render_*_test.cpp).
find_package(embree 3 REQUIRED)
find_package(tinyobjloader REQUIRED)

file(GLOB LENSBAKE_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM LENSBAKE_RENDER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(lensbake_render STATIC ${LENSBAKE_RENDER_SOURCES})
target_link_libraries(lensbake_render PUBLIC lensbake_common embree tinyobjloader::tinyobjloader
                      PRIVATE CLI11::CLI11 PkgConfig::XXHASH)  # render bench

add_executable(render main.cpp)
target_link_libraries(render PRIVATE lensbake_render CLI11::CLI11)
