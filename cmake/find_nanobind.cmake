# Finds Python's development files and nanobind (from the interpreter's site-packages, where
# `pip install nanobind` or scikit-build-core's build environment puts it). Sets
# BVHF_NANOBIND_FOUND.
set(BVHF_NANOBIND_FOUND OFF)
if(SKBUILD)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
else()
  find_package(Python 3.9 QUIET COMPONENTS Interpreter Development.Module)
endif()
if(Python_FOUND)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                  OUTPUT_VARIABLE BVHF_NANOBIND_DIR OUTPUT_STRIP_TRAILING_WHITESPACE
                  RESULT_VARIABLE BVHF_NANOBIND_RC ERROR_QUIET)
  if(BVHF_NANOBIND_RC EQUAL 0 AND EXISTS "${BVHF_NANOBIND_DIR}")
    list(APPEND CMAKE_PREFIX_PATH "${BVHF_NANOBIND_DIR}")
    find_package(nanobind CONFIG QUIET)
    if(nanobind_FOUND)
      set(BVHF_NANOBIND_FOUND ON)
    endif()
  endif()
endif()
if(NOT BVHF_NANOBIND_FOUND)
  message(STATUS "bvhforge: no Python module (Python development files or nanobind not found: "
                 "scripts/install-deps.sh installs them)")
endif()
