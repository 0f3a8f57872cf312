# One test executable per layer; every gtest case is its own ctest test.
find_package(GTest QUIET)
if(NOT GTest_FOUND)
  # Debian's googletest package ships sources only on some releases; build them.
  set(BVHF_GTEST_SOURCE_DIR "/usr/src/googletest" CACHE PATH "GoogleTest sources")
  if(NOT EXISTS "${BVHF_GTEST_SOURCE_DIR}/CMakeLists.txt")
    message(FATAL_ERROR "GoogleTest not found: install libgtest-dev (scripts/install-deps.sh) "
                        "or set BVHF_GTEST_SOURCE_DIR")
  endif()
  set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
  set(BUILD_GMOCK OFF CACHE BOOL "" FORCE)
  add_subdirectory(${BVHF_GTEST_SOURCE_DIR} ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
  add_library(GTest::gtest ALIAS gtest)
  add_library(GTest::gtest_main ALIAS gtest_main)
endif()
include(GoogleTest)

# Tests read the shared meshes from ../shared (BVHF_SHARED_DIR at run time overrides it) and skip,
# saying so, where they are absent.
get_filename_component(BVHF_SHARED_DEFAULT "${PROJECT_SOURCE_DIR}/../shared" ABSOLUTE)

add_library(bvhf_test_support STATIC support/test_support.cpp support/synthetic.cpp support/tree_compare.cpp
  support/closed_meshes.cpp)
target_link_libraries(bvhf_test_support PUBLIC bvhforge_tools GTest::gtest)
target_include_directories(bvhf_test_support PUBLIC ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(bvhf_test_support PUBLIC
  BVHF_SHARED_DEFAULT="${BVHF_SHARED_DEFAULT}"
  BVHF_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  BVHF_CLI_PATH="$<TARGET_FILE:bvhforge_cli>")
target_compile_options(bvhf_test_support PUBLIC ${BVHF_HOST_FLAGS} ${BVHF_SANITIZE_FLAGS})

foreach(layer core cpu accel io scene render oracle cli cuda)
  file(GLOB layer_sources CONFIGURE_DEPENDS ${layer}/*.cpp)
  if(layer_sources)
    add_executable(test_${layer} ${layer_sources})
    target_link_libraries(test_${layer} PRIVATE bvhf_test_support GTest::gtest_main)
    gtest_discover_tests(test_${layer} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${layer})
  endif()
endforeach()
# The glTF tests build documents with nlohmann-json and compress them with meshoptimizer.
if(BVHF_HAVE_GLTF AND TARGET test_io)
  target_link_libraries(test_io PRIVATE nlohmann_json::nlohmann_json meshoptimizer::meshoptimizer)
  target_compile_definitions(test_io PRIVATE BVHF_HAVE_GLTF=1)
endif()
if(TARGET test_cli)
  add_dependencies(test_cli bvhforge_cli)
endif()

# The Python package's tests (pytest), one ctest test per file, against the package assembled in
# the build tree; GPU tests skip, saying so, where there is no GPU.
if(BVHF_HAVE_PYTHON)
  file(GLOB BVHF_PY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
  foreach(test_file ${BVHF_PY_TESTS})
    get_filename_component(test_name ${test_file} NAME_WE)
    add_test(NAME python.${test_name}
             COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider -rs ${test_file}
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python)
    set_tests_properties(python.${test_name} PROPERTIES LABELS python
      ENVIRONMENT "PYTHONPATH=${BVHF_PYTHON_DIR};BVHF_CLI=$<TARGET_FILE:bvhforge_cli>;PYTHONDONTWRITEBYTECODE=1")
  endforeach()
endif()
