cmake_minimum_required(VERSION 3.24)
project(bvhforge VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Real-time BVH construction and ray queries on CUDA GPUs and multi-core CPUs")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# CUDA: AUTO enables it when a CUDA compiler is found (CI compiles the kernels it cannot run).
set(BVHF_CUDA AUTO CACHE STRING "Build the CUDA backend: AUTO, ON or OFF")
set_property(CACHE BVHF_CUDA PROPERTY STRINGS AUTO ON OFF)
set(BVHF_SANITIZE "" CACHE STRING "Sanitizers for host code, e.g. address,undefined")
option(BVHF_BUILD_TESTS "Build the test suite" ${PROJECT_IS_TOP_LEVEL})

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
    # Device code is C++17 (CMake before 3.26 knows no CUDA20 dialect for nvcc); headers that
    # .cu files include stay C++17-clean.
    set(CMAKE_CUDA_STANDARD 17)
    set(CMAKE_CUDA_STANDARD_REQUIRED ON)
    find_package(CUDAToolkit REQUIRED)
    set(BVHF_HAVE_CUDA ON)
  elseif(BVHF_CUDA STREQUAL "ON")
    message(FATAL_ERROR "BVHF_CUDA=ON but no CUDA compiler was found")
  endif()
endif()
message(STATUS "bvhforge: CUDA backend ${BVHF_HAVE_CUDA}")

find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)

# Host code never contracts a*b+c into an FMA: the shared core must give the same bits on the
# CPU and the GPU (device code uses explicitly rounded intrinsics, see src/core/math/fp.h).
set(BVHF_HOST_FLAGS -ffp-contract=off -Wall -Wextra)
set(BVHF_SANITIZE_FLAGS "")
if(BVHF_SANITIZE)
  set(BVHF_SANITIZE_FLAGS -fsanitize=${BVHF_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
endif()

file(GLOB BVHF_LIB_SOURCES CONFIGURE_DEPENDS
     src/cpu/*.cpp src/io/*.cpp src/render/*.cpp src/report/*.cpp src/scene/*.cpp)
if(BVHF_HAVE_CUDA)
  file(GLOB BVHF_CUDA_SOURCES CONFIGURE_DEPENDS src/cuda/*.cu src/cuda/*.cpp)
else()
  set(BVHF_CUDA_SOURCES src/cuda_stub/cuda_stub.cpp)
endif()

add_library(bvhforge STATIC ${BVHF_LIB_SOURCES} ${BVHF_CUDA_SOURCES})
target_include_directories(bvhforge PUBLIC ${PROJECT_SOURCE_DIR}/include PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(bvhforge PUBLIC OpenMP::OpenMP_CXX PRIVATE ZLIB::ZLIB PNG::PNG)
target_compile_options(bvhforge PRIVATE
  $<$<COMPILE_LANGUAGE:CXX>:${BVHF_HOST_FLAGS} ${BVHF_SANITIZE_FLAGS}>)
target_link_options(bvhforge PUBLIC ${BVHF_SANITIZE_FLAGS})
if(BVHF_HAVE_CUDA)
  target_compile_definitions(bvhforge PUBLIC BVHF_HAVE_CUDA=1)
  target_link_libraries(bvhforge PUBLIC CUDA::cudart_static)
  set_target_properties(bvhforge PROPERTIES CUDA_SEPARABLE_COMPILATION OFF)
  target_compile_options(bvhforge PRIVATE
    $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr --extended-lambda -Xcompiler=-ffp-contract=off,-fopenmp -lineinfo>)
endif()

# The commit the binaries were built from, refreshed on every build (for benchmark records).
set(BVHF_VERSION_HEADER ${CMAKE_BINARY_DIR}/generated/bvhf_git_version.h)
add_custom_target(bvhf_git_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${BVHF_VERSION_HEADER} -P ${PROJECT_SOURCE_DIR}/cmake/git_version.cmake
  BYPRODUCTS ${BVHF_VERSION_HEADER} COMMENT "Recording the git commit")

file(GLOB BVHF_CLI_SOURCES CONFIGURE_DEPENDS apps/cli/*.cpp)
add_executable(bvhforge_cli ${BVHF_CLI_SOURCES})
set_target_properties(bvhforge_cli PROPERTIES OUTPUT_NAME bvhforge)
target_link_libraries(bvhforge_cli PRIVATE bvhforge)
add_dependencies(bvhforge_cli bvhf_git_version)
target_include_directories(bvhforge_cli PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/apps ${CMAKE_BINARY_DIR}/generated)
target_compile_definitions(bvhforge_cli PRIVATE BVHF_VERSION="${PROJECT_VERSION}"
  BVHF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(bvhforge_cli PRIVATE ${BVHF_HOST_FLAGS} ${BVHF_SANITIZE_FLAGS})

if(BVHF_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
