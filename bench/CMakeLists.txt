# Benchmarks (not tests): accel_bench, the C++ side of the library-API benchmarks on a GPU; the
# Python ones (python_overhead.py, python_peers.py) run against the built package.
if(BVHF_HAVE_CUDA)
  add_executable(accel_bench accel_bench.cpp)
  target_link_libraries(accel_bench PRIVATE bvhforge_tools CUDA::cudart_static)
  target_compile_definitions(accel_bench PRIVATE BVHF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(accel_bench PRIVATE ${BVHF_HOST_FLAGS})
endif()
