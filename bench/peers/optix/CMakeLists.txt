# optix_bench: the OptiX 9.0 peer benchmark (README.md). Built only with CUDA and with
# BVHF_OPTIX_INCLUDE naming a folder of OptiX 9.0 headers (their license keeps them out of this
# repository); bench/CMakeLists.txt adds this folder only then.
#
# The programs (optix_programs.cu) are compiled by nvcc to OptiX IR at build time and embedded into
# the executable as a C array (bin2c, beside nvcc). OptiX IR rather than PTX: nvcc 13 checks --ptx
# output with ptxas, which rejects the OptiX intrinsics.
# As a PATH, a relative -DBVHF_OPTIX_INCLUDE=.carry/optix/include is taken from the current folder.
set(BVHF_OPTIX_INCLUDE "${BVHF_OPTIX_INCLUDE}" CACHE PATH "Folder of the OptiX 9.0 headers (optix.h)")
if(NOT EXISTS "${BVHF_OPTIX_INCLUDE}/optix.h")
  message(FATAL_ERROR "BVHF_OPTIX_INCLUDE=${BVHF_OPTIX_INCLUDE} holds no optix.h")
endif()
set(BVHF_OPTIX_ARCH compute_90 CACHE STRING "Virtual architecture of the OptiX IR (nvcc -arch)")
get_filename_component(bvhf_cuda_bin "${CMAKE_CUDA_COMPILER}" DIRECTORY)
find_program(BVHF_BIN2C bin2c HINTS "${bvhf_cuda_bin}" REQUIRED)

set(ir "${CMAKE_CURRENT_BINARY_DIR}/optix_programs.optixir")
set(ir_header "${CMAKE_CURRENT_BINARY_DIR}/generated/optix_programs_ir.h")
add_custom_command(
  OUTPUT "${ir}"
  COMMAND "${CMAKE_CUDA_COMPILER}" -optix-ir "-arch=${BVHF_OPTIX_ARCH}" -std=c++20 --expt-relaxed-constexpr
          "-I${BVHF_OPTIX_INCLUDE}" "-I${PROJECT_SOURCE_DIR}/src" "-I${PROJECT_SOURCE_DIR}/include"
          "-I${CMAKE_CURRENT_SOURCE_DIR}" -MD -MF "${ir}.d"
          "${CMAKE_CURRENT_SOURCE_DIR}/optix_programs.cu" -o "${ir}"
  DEPENDS optix_programs.cu optix_params.h
  DEPFILE "${ir}.d"
  COMMENT "Compiling the OptiX programs to OptiX IR"
  VERBATIM)
add_custom_command(
  OUTPUT "${ir_header}"
  COMMAND "${CMAKE_COMMAND}" -E make_directory "${CMAKE_CURRENT_BINARY_DIR}/generated"
  COMMAND "${BVHF_BIN2C}" --const --name optix_programs_ir "${ir}" > "${ir_header}"
  DEPENDS "${ir}"
  COMMENT "Embedding the OptiX IR")

add_executable(optix_bench optix_bench.cpp "${ir_header}")
target_link_libraries(optix_bench PRIVATE bvhforge_tools CUDA::cudart_static ${CMAKE_DL_LIBS})
target_include_directories(optix_bench SYSTEM PRIVATE "${BVHF_OPTIX_INCLUDE}")
target_include_directories(optix_bench PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/generated" "${CMAKE_BINARY_DIR}/generated"
                           "${PROJECT_SOURCE_DIR}/src")  # src/report/json.h, as the bvhforge command uses it
add_dependencies(optix_bench bvhf_git_version)
target_compile_definitions(optix_bench PRIVATE BVHF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(optix_bench PRIVATE ${BVHF_HOST_FLAGS})
