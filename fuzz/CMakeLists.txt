# libFuzzer targets over everything that reads outside input: the OBJ, PLY and glTF parsers, the gzip
# reader and sniff (load_mesh on bytes in memory), the camera reader and the scene spec parsers.
# clang only. scripts/fuzz.sh configures, builds, seeds and runs them.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "BVHF_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
endif()

# The libraries get the sanitizers and libFuzzer's coverage instrumentation (fuzzer-no-link), the
# targets libFuzzer itself; the sanitizers stop at their first report.
set(BVHF_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
foreach(lib bvhforge bvhforge_tools)
  target_compile_options(${lib} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:${BVHF_FUZZ_SANITIZERS} -fsanitize=fuzzer-no-link>)
endforeach()

set(BVHF_FUZZ_TARGETS fuzz_obj fuzz_ply fuzz_gzip fuzz_camera fuzz_spec)
if(BVHF_HAVE_GLTF)
  list(APPEND BVHF_FUZZ_TARGETS fuzz_gltf)
endif()
foreach(target ${BVHF_FUZZ_TARGETS})
  add_executable(${target} ${target}.cpp)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE bvhforge_tools)
  target_compile_options(${target} PRIVATE ${BVHF_FUZZ_SANITIZERS} -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE ${BVHF_FUZZ_SANITIZERS} -fsanitize=fuzzer)
endforeach()

# The seed generator shares the malformed corpus of tests/io (header-only, gtest headers only).
find_package(ZLIB REQUIRED)
add_executable(fuzz_make_seeds make_seeds.cpp)
target_include_directories(fuzz_make_seeds PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(fuzz_make_seeds PRIVATE bvhforge ZLIB::ZLIB)
target_compile_options(fuzz_make_seeds PRIVATE ${BVHF_FUZZ_SANITIZERS})
target_link_options(fuzz_make_seeds PRIVATE ${BVHF_FUZZ_SANITIZERS})
