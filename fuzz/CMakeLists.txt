# libFuzzer targets (clang only; the top-level CMakeLists.txt compiles every target with the
# coverage instrumentation and ASan + UBSan when LENSBAKE_FUZZ is ON). fuzz/README.md has the
# commands: build, replay the seeds (what scripts/test does), run.
#
# Each target links the library targets everything else links, so that a new source file in the
# library never breaks the fuzz build; only the fuzz executables link libFuzzer (its main()).

# lens_parser_fuzz: lens files (pbrt .dat and native .lens) through optics::parse_lens()
add_executable(lens_parser_fuzz lens_parser_fuzz.cpp)
target_link_libraries(lens_parser_fuzz PRIVATE lensbake_common)
target_link_options(lens_parser_fuzz PRIVATE -fsanitize=fuzzer)

# scene_file_fuzz: scene files (JSON) through render::parse_scene()
add_executable(scene_file_fuzz scene_file_fuzz.cpp)
target_link_libraries(scene_file_fuzz PRIVATE lensbake_render)
target_link_options(scene_file_fuzz PRIVATE -fsanitize=fuzzer)

# ply_mesh_fuzz: PLY meshes through render::parse_ply()
add_executable(ply_mesh_fuzz ply_mesh_fuzz.cpp)
target_link_libraries(ply_mesh_fuzz PRIVATE lensbake_render)
target_link_options(ply_mesh_fuzz PRIVATE -fsanitize=fuzzer)

# pbrt_import_fuzz: pbrt scene files through render::import_pbrt_text(), the result through
# render::parse_scene()
add_executable(pbrt_import_fuzz pbrt_import_fuzz.cpp)
target_link_libraries(pbrt_import_fuzz PRIVATE lensbake_render)
target_link_options(pbrt_import_fuzz PRIVATE -fsanitize=fuzzer)

# gltf_import_fuzz: glTF 2.0 files (.gltf JSON and .glb) through render::parse_gltf() and the
# importer, every primitive and image it names loaded
add_executable(gltf_import_fuzz gltf_import_fuzz.cpp)
target_link_libraries(gltf_import_fuzz PRIVATE lensbake_render)
target_link_options(gltf_import_fuzz PRIVATE -fsanitize=fuzzer)

# where the long runs keep the inputs they find (fuzz/README.md); libFuzzer wants them to exist
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/corpus-lens ${CMAKE_BINARY_DIR}/corpus-scene
     ${CMAKE_BINARY_DIR}/corpus-ply ${CMAKE_BINARY_DIR}/corpus-pbrt
     ${CMAKE_BINARY_DIR}/corpus-gltf)

# The scene fuzzer's seeds, scenes/*.json and its past findings (tests/data/fuzz-crashes/), as a
# list for -seed_inputs=@build-fuzz/seeds-scene.txt (comma-separated, no newline): the scenes
# folder itself would also seed it with the .vdb files the build writes into scenes/volumes/
# (libFuzzer reads folders recursively).
file(GLOB LENSBAKE_SCENE_SEEDS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/scenes/*.json
     ${CMAKE_SOURCE_DIR}/tests/data/fuzz-crashes/scene_file_fuzz/*)
list(JOIN LENSBAKE_SCENE_SEEDS "," LENSBAKE_SCENE_SEED_LIST)
file(WRITE ${CMAKE_BINARY_DIR}/seeds-scene.txt "${LENSBAKE_SCENE_SEED_LIST}")
