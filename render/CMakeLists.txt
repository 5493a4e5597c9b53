# The `render` executable. Its parts, one folder each:
#   scene/       scene files, meshes, the Embree scene
#   camera/      the scene's camera: pinhole, thin lens, a real lens live or from a cache
#   frame/       the frame loop: tiles, adaptive sampling, progress
#   integrator/  surface light transport and light sampling
#   texture/     image textures (PNG, EXR), the texture cache, environment maps
#   volume/      media, grids (OpenVDB in a module of its own), the volume integrator
#   import/      scene files of other programs (pbrt-v4, glTF 2.0) read into native scenes
#   bench/       `render bench`: run time against error (library lensbake_render_bench)
# The core library lensbake_render is every folder but bench/; the tests link it
# (tests/render_*_test.cpp), and only the benchmark's test links lensbake_render_bench.
find_package(embree 3 REQUIRED)
# glTF 2.0 (render/import/gltf.cpp): Debian's libtinygltf-dev, a compiled library (its images
# decoded by stb_image); its header is included without TINYGLTF_IMPLEMENTATION.
find_package(TinyGLTF REQUIRED)
# OpenVDB for volumes (Debian's libopenvdb-dev). Its FindOpenVDB module also pulls in Boost and
# an Imath config that warns on Debian; the library and its headers are all the renderer needs.
# GLOBAL: tests/CMakeLists.txt links it into the volume test, which writes its own grids.
find_path(OPENVDB_INCLUDE_DIR openvdb/openvdb.h REQUIRED)
find_library(OPENVDB_LIBRARY openvdb REQUIRED)
find_library(OPENVDB_IMATH_LIBRARY NAMES Imath-3_1 Imath REQUIRED)  # its half type, in headers
add_library(OpenVDB::openvdb UNKNOWN IMPORTED GLOBAL)
set_target_properties(OpenVDB::openvdb PROPERTIES IMPORTED_LOCATION ${OPENVDB_LIBRARY}
                      INTERFACE_INCLUDE_DIRECTORIES ${OPENVDB_INCLUDE_DIR})
target_link_libraries(OpenVDB::openvdb INTERFACE TBB::tbb ${OPENVDB_IMATH_LIBRARY})

file(GLOB LENSBAKE_RENDER_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/scene/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/camera/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/frame/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/integrator/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/volume/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/texture/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/import/*.cpp)
list(REMOVE_ITEM LENSBAKE_RENDER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/volume/grid_openvdb.cpp)
add_library(lensbake_render STATIC ${LENSBAKE_RENDER_SOURCES})
target_link_libraries(lensbake_render PUBLIC lensbake_common embree
                      PRIVATE TinyGLTF::TinyGLTF ${CMAKE_DL_LIBS})  # dl: the OpenVDB module

# `render bench` (render/bench/): outside the core library, linked by the executable and its test.
file(GLOB LENSBAKE_RENDER_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
add_library(lensbake_render_bench STATIC ${LENSBAKE_RENDER_BENCH_SOURCES})
target_link_libraries(lensbake_render_bench PUBLIC lensbake_render
                      PRIVATE CLI11::CLI11 PkgConfig::XXHASH)

# The OpenVDB module (render/volume/grid_module.h): the renderer's only code that links OpenVDB,
# loaded (dlopen) when a scene reads its first VDB grid, never otherwise. Beside the executables.
add_library(lensbake_vdb MODULE volume/grid_openvdb.cpp volume/majorant.cpp)
target_include_directories(lensbake_vdb PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_options(lensbake_vdb PRIVATE ${LENSBAKE_FLAGS})
target_link_libraries(lensbake_vdb PRIVATE OpenVDB::openvdb fmt::fmt glm::glm tl::expected)
# default symbol visibility: OpenVDB's templates keep per-type statics that must be the library's
set_target_properties(lensbake_vdb PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
target_compile_definitions(lensbake_render PRIVATE
                           LENSBAKE_VDB_MODULE="$<TARGET_FILE:lensbake_vdb>")
add_dependencies(lensbake_render lensbake_vdb)  # whatever links the renderer finds the module

add_executable(render main.cpp)
target_link_libraries(render PRIVATE lensbake_render_bench CLI11::CLI11)
install(TARGETS render RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# lib/lensbake, not the multiarch libdir: render/volume/grid.cpp looks for it at ../lib/lensbake
install(TARGETS lensbake_vdb LIBRARY DESTINATION lib/lensbake)

# The scenes' generated volumes (tools/make_volumes.cpp): written into scenes/volumes/ (git-
# ignored) by the build, so that a fresh clone renders its volume scenes with nothing downloaded.
add_executable(make_volumes ${CMAKE_SOURCE_DIR}/tools/make_volumes.cpp)
target_link_libraries(make_volumes PRIVATE lensbake_common OpenVDB::openvdb)
set(LENSBAKE_VOLUME_DIR ${CMAKE_SOURCE_DIR}/scenes/volumes)
set(LENSBAKE_VOLUME_FILES ${LENSBAKE_VOLUME_DIR}/cloud.vdb ${LENSBAKE_VOLUME_DIR}/haze.vdb)
add_custom_command(OUTPUT ${LENSBAKE_VOLUME_FILES}
                   COMMAND make_volumes ${LENSBAKE_VOLUME_DIR}
                   DEPENDS make_volumes
                   COMMENT "Generating the scenes' volumes in scenes/volumes/")
add_custom_target(volumes ALL DEPENDS ${LENSBAKE_VOLUME_FILES})
add_dependencies(render volumes)

# The scenes' textures and environment maps (tools/make_textures.cpp), the same way: into
# scenes/textures/ (git-ignored).
add_executable(make_textures ${CMAKE_SOURCE_DIR}/tools/make_textures.cpp)
target_link_libraries(make_textures PRIVATE lensbake_common)
set(LENSBAKE_TEXTURE_DIR ${CMAKE_SOURCE_DIR}/scenes/textures)
set(LENSBAKE_TEXTURE_FILES ${LENSBAKE_TEXTURE_DIR}/city-night.exr ${LENSBAKE_TEXTURE_DIR}/wood.png
    ${LENSBAKE_TEXTURE_DIR}/checker.png ${LENSBAKE_TEXTURE_DIR}/tiles-normal.png)
add_custom_command(OUTPUT ${LENSBAKE_TEXTURE_FILES}
                   COMMAND make_textures ${LENSBAKE_TEXTURE_DIR}
                   DEPENDS make_textures
                   COMMENT "Generating the scenes' textures in scenes/textures/")
add_custom_target(textures ALL DEPENDS ${LENSBAKE_TEXTURE_FILES})
add_dependencies(render textures)
