cmake_minimum_required(VERSION 3.24)
project(bvhforge VERSION 0.2.0 LANGUAGES C CXX
        DESCRIPTION "Real-time BVH construction and ray queries on CUDA GPUs and multi-core CPUs")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Position-independent code everywhere, so the static libraries link into the Python module and
# into users' shared libraries.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# CUDA: AUTO enables it when a CUDA compiler is found (CI compiles the kernels it cannot run).
set(BVHF_CUDA AUTO CACHE STRING "Build the CUDA backend: AUTO, ON or OFF")
set_property(CACHE BVHF_CUDA PROPERTY STRINGS AUTO ON OFF)
set(BVHF_PYTHON AUTO CACHE STRING "Build the Python module: AUTO (when Python and nanobind are found), ON or OFF")
set_property(CACHE BVHF_PYTHON PROPERTY STRINGS AUTO ON OFF)
set(BVHF_SANITIZE "" CACHE STRING "Sanitizers for host code, e.g. address,undefined")
option(BVHF_BUILD_TESTS "Build the test suite" ${PROJECT_IS_TOP_LEVEL})
option(BVHF_BUILD_CLI "Build the bvhforge command" ${PROJECT_IS_TOP_LEVEL})
option(BVHF_INSTALL "Install the libraries, headers and CMake package" ${PROJECT_IS_TOP_LEVEL})
option(BVHF_FUZZ "Build the libFuzzer targets (clang; see scripts/fuzz.sh)" OFF)

set(BVHF_HAVE_CUDA OFF)
if(NOT BVHF_CUDA STREQUAL "OFF")
  include(CheckLanguage)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    # Don't guess architectures for a parent project; standalone we target Hopper (sm_90).
    if(PROJECT_IS_TOP_LEVEL AND NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      set(CMAKE_CUDA_ARCHITECTURES 90)
    endif()
    enable_language(CUDA)
    # Device code is C++20 like the host code (the public headers use std::span). CMake before
    # 3.26 knows no CUDA20 dialect for nvcc (which has it since CUDA 12), so there it is taught.
    if(CMAKE_VERSION VERSION_LESS 3.26 AND NOT CMAKE_CUDA20_STANDARD_COMPILE_OPTION)
      set(CMAKE_CUDA20_STANDARD_COMPILE_OPTION "-std=c++20")
      set(CMAKE_CUDA20_EXTENSION_COMPILE_OPTION "-std=c++20")
      list(APPEND CMAKE_CUDA_COMPILE_FEATURES cuda_std_20)
      set(CMAKE_CUDA20_COMPILE_FEATURES cuda_std_20)
    endif()
    set(CMAKE_CUDA_STANDARD 20)
    set(CMAKE_CUDA_STANDARD_REQUIRED ON)
    find_package(CUDAToolkit REQUIRED)
    set(BVHF_HAVE_CUDA ON)
  elseif(BVHF_CUDA STREQUAL "ON")
    message(FATAL_ERROR "BVHF_CUDA=ON but no CUDA compiler was found")
  endif()
endif()
message(STATUS "bvhforge: CUDA backend ${BVHF_HAVE_CUDA}")

find_package(OpenMP REQUIRED COMPONENTS CXX)

# Host code never contracts a*b+c into an FMA: the shared core must give the same bits on the
# CPU and the GPU (device code uses explicitly rounded intrinsics, see src/core/math/fp.h).
set(BVHF_HOST_FLAGS -ffp-contract=off -Wall -Wextra)
set(BVHF_SANITIZE_FLAGS "")
if(BVHF_SANITIZE)
  set(BVHF_SANITIZE_FLAGS -fsanitize=${BVHF_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
endif()

# ---- bvhforge: the library (build, refit, queries on both devices; no file formats) ------------
file(GLOB BVHF_LIB_SOURCES CONFIGURE_DEPENDS src/accel/*.cpp src/cpu/*.cpp)
if(BVHF_HAVE_CUDA)
  file(GLOB BVHF_CUDA_SOURCES CONFIGURE_DEPENDS src/cuda/*.cu src/cuda/*.cpp)
else()
  set(BVHF_CUDA_SOURCES src/cuda_stub/cuda_stub.cpp)
endif()

add_library(bvhforge STATIC ${BVHF_LIB_SOURCES} ${BVHF_CUDA_SOURCES})
add_library(bvhforge::bvhforge ALIAS bvhforge)
target_include_directories(bvhforge
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
# Users of the installed package compile against the C++20 headers (the own sources get it from
# CMAKE_CXX_STANDARD; a PUBLIC feature would also ask CMake for a CUDA20 dialect it may not know).
target_compile_features(bvhforge INTERFACE cxx_std_20)
target_link_libraries(bvhforge PUBLIC OpenMP::OpenMP_CXX)
target_compile_options(bvhforge PRIVATE
  $<$<COMPILE_LANGUAGE:CXX>:${BVHF_HOST_FLAGS} ${BVHF_SANITIZE_FLAGS}>)
target_link_options(bvhforge PUBLIC $<BUILD_INTERFACE:${BVHF_SANITIZE_FLAGS}>)
# The CPU's SIMD layout (simd8, src/cpu/simd8_traverse.cpp) through Google Highway, which picks
# the widest instruction set the CPU has at run time. Without it the CPU traces bvh2.
set(BVHF_SIMD AUTO CACHE STRING "Trace the CPU's SIMD wide BVH: AUTO (where Highway is found), ON, OFF")
set(BVHF_HAVE_HWY OFF)
if(NOT BVHF_SIMD STREQUAL "OFF")
  find_package(hwy CONFIG QUIET)
  if(hwy_FOUND)
    set(BVHF_HAVE_HWY ON)
  elseif(BVHF_SIMD STREQUAL "ON")
    message(FATAL_ERROR "BVHF_SIMD=ON but Google Highway is missing (scripts/install-deps.sh installs libhwy-dev)")
  endif()
endif()
message(STATUS "bvhforge: SIMD CPU traversal (Highway) ${BVHF_HAVE_HWY}")
if(BVHF_HAVE_HWY)
  target_link_libraries(bvhforge PRIVATE hwy::hwy)
  target_compile_definitions(bvhforge PRIVATE BVHF_HAVE_HWY=1)
endif()
if(BVHF_HAVE_CUDA)
  target_compile_definitions(bvhforge PUBLIC BVHF_HAVE_CUDA=1)
  target_link_libraries(bvhforge PUBLIC CUDA::cudart_static)
  set_target_properties(bvhforge PROPERTIES CUDA_SEPARABLE_COMPILATION OFF)
  target_compile_options(bvhforge PRIVATE
    $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr --extended-lambda -Xcompiler=-ffp-contract=off,-fopenmp -lineinfo>)
endif()

# ---- bvhforge_tools: mesh files, cameras, procedural scenes, images, reports --------------------
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
file(GLOB BVHF_TOOLS_SOURCES CONFIGURE_DEPENDS src/io/*.cpp src/scene/*.cpp src/render/*.cpp src/output/*.cpp)
add_library(bvhforge_tools STATIC ${BVHF_TOOLS_SOURCES})
add_library(bvhforge::tools ALIAS bvhforge_tools)
set_target_properties(bvhforge_tools PROPERTIES EXPORT_NAME tools)
target_include_directories(bvhforge_tools PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(bvhforge_tools PUBLIC bvhforge PRIVATE ZLIB::ZLIB PNG::PNG)
# gzip meshes inflated whole by libdeflate (Debian's libdeflate-dev, scripts/install-deps.sh), several
# times zlib's speed; without it zlib inflates them all (src/io/file_bytes.cpp).
set(BVHF_LIBDEFLATE AUTO CACHE STRING "Inflate gzip meshes with libdeflate: AUTO (where found), ON, OFF")
set(BVHF_HAVE_LIBDEFLATE OFF)
if(NOT BVHF_LIBDEFLATE STREQUAL "OFF")
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(LIBDEFLATE QUIET IMPORTED_TARGET libdeflate)
  endif()
  if(LIBDEFLATE_FOUND)
    set(BVHF_HAVE_LIBDEFLATE ON)
  elseif(BVHF_LIBDEFLATE STREQUAL "ON")
    message(FATAL_ERROR "BVHF_LIBDEFLATE=ON but libdeflate is missing (scripts/install-deps.sh installs libdeflate-dev)")
  endif()
endif()
message(STATUS "bvhforge: libdeflate ${BVHF_HAVE_LIBDEFLATE}")
if(BVHF_HAVE_LIBDEFLATE)
  target_link_libraries(bvhforge_tools PRIVATE PkgConfig::LIBDEFLATE)
  target_compile_definitions(bvhforge_tools PRIVATE BVHF_HAVE_LIBDEFLATE=1)
endif()
# glTF through tinygltf (its JSON through nlohmann-json) and EXT_meshopt_compression through
# meshoptimizer, all Debian packages (scripts/install-deps.sh). AUTO reads glTF where all three are
# found; without them load_mesh refuses glTF files, saying why.
set(BVHF_GLTF AUTO CACHE STRING "Read glTF files: AUTO (where tinygltf, nlohmann-json and meshoptimizer are found), ON, OFF")
set(BVHF_HAVE_GLTF OFF)
if(NOT BVHF_GLTF STREQUAL "OFF")
  find_package(TinyGLTF CONFIG QUIET)
  find_package(nlohmann_json CONFIG QUIET)
  find_package(meshoptimizer CONFIG QUIET)
  if(TinyGLTF_FOUND AND nlohmann_json_FOUND AND meshoptimizer_FOUND)
    set(BVHF_HAVE_GLTF ON)
  elseif(BVHF_GLTF STREQUAL "ON")
    message(FATAL_ERROR "BVHF_GLTF=ON but tinygltf, nlohmann-json or meshoptimizer is missing "
                        "(scripts/install-deps.sh installs libtinygltf-dev, nlohmann-json3-dev, libmeshoptimizer-dev)")
  endif()
endif()
message(STATUS "bvhforge: glTF ${BVHF_HAVE_GLTF}")
if(BVHF_HAVE_GLTF)
  target_link_libraries(bvhforge_tools PRIVATE TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json meshoptimizer::meshoptimizer)
  target_compile_definitions(bvhforge_tools PRIVATE BVHF_HAVE_GLTF=1)
endif()
target_compile_options(bvhforge_tools PRIVATE ${BVHF_HOST_FLAGS} ${BVHF_SANITIZE_FLAGS})

# ---- the bvhforge command -----------------------------------------------------------------------
# The commit the binaries were built from, refreshed on every build (for benchmark records).
set(BVHF_VERSION_HEADER ${CMAKE_BINARY_DIR}/generated/bvhf_git_version.h)
add_custom_target(bvhf_git_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${BVHF_VERSION_HEADER} -P ${PROJECT_SOURCE_DIR}/cmake/git_version.cmake
  BYPRODUCTS ${BVHF_VERSION_HEADER} COMMENT "Recording the git commit")

if(BVHF_BUILD_CLI)
  file(GLOB BVHF_CLI_SOURCES CONFIGURE_DEPENDS apps/cli/*.cpp)
  add_executable(bvhforge_cli ${BVHF_CLI_SOURCES})
  set_target_properties(bvhforge_cli PROPERTIES OUTPUT_NAME bvhforge)
  target_link_libraries(bvhforge_cli PRIVATE bvhforge_tools)
  add_dependencies(bvhforge_cli bvhf_git_version)
  # The CLI includes the public headers, its own folder, and of src/ only the timers (util/) and
  # the JSON writer (report/), never a backend's internals.
  target_include_directories(bvhforge_cli PRIVATE ${PROJECT_SOURCE_DIR}/apps ${PROJECT_SOURCE_DIR}/src
                             ${CMAKE_BINARY_DIR}/generated)
  target_compile_definitions(bvhforge_cli PRIVATE BVHF_VERSION="${PROJECT_VERSION}"
    BVHF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(bvhforge_cli PRIVATE ${BVHF_HOST_FLAGS} ${BVHF_SANITIZE_FLAGS})
endif()

if(BVHF_BUILD_CLI)
  add_subdirectory(bench)
endif()

# ---- Python (nanobind) --------------------------------------------------------------------------
set(BVHF_HAVE_PYTHON OFF)
if(NOT BVHF_PYTHON STREQUAL "OFF")
  include(cmake/find_nanobind.cmake)
  if(BVHF_NANOBIND_FOUND)
    set(BVHF_HAVE_PYTHON ON)
    add_subdirectory(python)
  elseif(BVHF_PYTHON STREQUAL "ON")
    message(FATAL_ERROR "BVHF_PYTHON=ON but Python's development files or nanobind were not found")
  endif()
endif()
message(STATUS "bvhforge: Python module ${BVHF_HAVE_PYTHON}")

# ---- install and the CMake package --------------------------------------------------------------
if(BVHF_INSTALL)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(TARGETS bvhforge bvhforge_tools EXPORT bvhforgeTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
  install(DIRECTORY include/bvhforge DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT dev)
  if(BVHF_BUILD_CLI)
    install(TARGETS bvhforge_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT cli)
  endif()
  set(BVHF_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/bvhforge)
  install(EXPORT bvhforgeTargets NAMESPACE bvhforge:: DESTINATION ${BVHF_CMAKE_DIR} COMPONENT dev)
  configure_package_config_file(cmake/bvhforgeConfig.cmake.in ${CMAKE_BINARY_DIR}/bvhforgeConfig.cmake
                                INSTALL_DESTINATION ${BVHF_CMAKE_DIR})
  write_basic_package_version_file(${CMAKE_BINARY_DIR}/bvhforgeConfigVersion.cmake COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_BINARY_DIR}/bvhforgeConfig.cmake ${CMAKE_BINARY_DIR}/bvhforgeConfigVersion.cmake
          DESTINATION ${BVHF_CMAKE_DIR} COMPONENT dev)
endif()

if(BVHF_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(BVHF_FUZZ)
  add_subdirectory(fuzz)
endif()
