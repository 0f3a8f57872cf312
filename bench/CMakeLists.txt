# Benchmarks (not tests): accel_bench, the C++ side of the library-API benchmarks on a GPU; the
# Python ones (python_overhead.py, python_peers.py) run against the built package.
if(BVHF_HAVE_CUDA)
  add_executable(accel_bench accel_bench.cpp)
  target_link_libraries(accel_bench PRIVATE bvhforge_tools CUDA::cudart_static)
  target_compile_definitions(accel_bench PRIVATE BVHF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(accel_bench PRIVATE ${BVHF_HOST_FLAGS})
endif()

# The watertightness proof (CPU or GPU, so built without CUDA too): closed meshes, rays aimed at
# vertices and edges, misses counted per case for both triangle tests.
add_executable(watertight_proof watertight_proof.cpp ${PROJECT_SOURCE_DIR}/tests/support/closed_meshes.cpp)
target_link_libraries(watertight_proof PRIVATE bvhforge_tools)
target_include_directories(watertight_proof PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/tests
                           ${CMAKE_BINARY_DIR}/generated)
add_dependencies(watertight_proof bvhf_git_version)
target_compile_definitions(watertight_proof PRIVATE BVHF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(watertight_proof PRIVATE ${BVHF_HOST_FLAGS})

if(BVHF_HAVE_CUDA AND BVHF_OPTIX_INCLUDE)
  add_subdirectory(peers/optix)
endif()

# What making one AO ray costs on the CPU, apart from tracing it (issue 15).
add_executable(ao_ray_cost ao_ray_cost.cpp)
target_link_libraries(ao_ray_cost PRIVATE bvhforge_tools)
target_include_directories(ao_ray_cost PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_BINARY_DIR}/generated)
add_dependencies(ao_ray_cost bvhf_git_version)
target_compile_options(ao_ray_cost PRIVATE ${BVHF_HOST_FLAGS})

# The CPU's primary rays, AO rays and frames on the standard scenes, the C++ driver for comparing
# two builds (issue 15; bench/peers/embree_frame.py runs Embree on the same rays).
add_executable(cpu_rays cpu_rays.cpp)
target_link_libraries(cpu_rays PRIVATE bvhforge_tools)
target_include_directories(cpu_rays PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/apps ${CMAKE_BINARY_DIR}/generated)
add_dependencies(cpu_rays bvhf_git_version)
target_compile_definitions(cpu_rays PRIVATE BVHF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(cpu_rays PRIVATE ${BVHF_HOST_FLAGS})
