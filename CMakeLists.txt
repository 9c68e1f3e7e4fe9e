cmake_minimum_required(VERSION 3.20)
project(drydem VERSION 0.1.0 LANGUAGES C CXX)

set(DRYDEM_OFFLOAD "OFF" CACHE STRING "Kernel backend: OFF (host OpenMP threads), X86 (emulated device with its own memory), NVPTX (NVIDIA GPU)")
set_property(CACHE DRYDEM_OFFLOAD PROPERTY STRINGS OFF X86 NVPTX)
set(DRYDEM_PRECISION "double" CACHE STRING "Floating-point type of the particle store and kernels: double or float")
set_property(CACHE DRYDEM_PRECISION PROPERTY STRINGS double float)
set(DRYDEM_NVPTX_ARCH "sm_90" CACHE STRING "GPU architecture of the NVPTX build")
set(DRYDEM_CUDA_PATH "/usr/local/cuda" CACHE PATH "CUDA toolkit that provides ptxas for the NVPTX build")
set(DRYDEM_HOST_ARCH "x86-64-v3" CACHE STRING "Host CPU target for -march (x86-64-v3: AVX2 and FMA; empty: compiler default)")
option(DRYDEM_TESTS "Build the GoogleTest suite" ON)
option(DRYDEM_BENCHMARKS "Build the benchmark programs" ON)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT DRYDEM_PRECISION MATCHES "^(double|float)$")
  message(FATAL_ERROR "DRYDEM_PRECISION must be double or float, not '${DRYDEM_PRECISION}'")
endif()
if(NOT DRYDEM_OFFLOAD MATCHES "^(OFF|X86|NVPTX)$")
  message(FATAL_ERROR "DRYDEM_OFFLOAD must be OFF, X86 or NVPTX, not '${DRYDEM_OFFLOAD}'")
endif()

find_package(OpenMP REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)
# Debian's libxxhash-dev: the checkpoints' checksum (XXH3-64).
find_path(XXHASH_INCLUDE_DIR xxhash.h REQUIRED)
find_library(XXHASH_LIBRARY xxhash REQUIRED)

# One set of flags decides the backend; kernels/ is compiled with them, host/ links the result.
set(DRYDEM_OMP_FLAGS -fopenmp)
set(DRYDEM_OMP_LINK -fopenmp)
if(DRYDEM_OFFLOAD STREQUAL "X86")
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DRYDEM_OFFLOAD=X86 needs clang (configure with -DCMAKE_CXX_COMPILER=clang++-19)")
  endif()
  list(APPEND DRYDEM_OMP_FLAGS -fopenmp-targets=x86_64-pc-linux-gnu)
  list(APPEND DRYDEM_OMP_LINK -fopenmp-targets=x86_64-pc-linux-gnu)
elseif(DRYDEM_OFFLOAD STREQUAL "NVPTX")
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DRYDEM_OFFLOAD=NVPTX needs clang (configure with -DCMAKE_CXX_COMPILER=clang++-19)")
  endif()
  get_filename_component(_llvm_lib "${CMAKE_CXX_COMPILER}" REALPATH)
  get_filename_component(_llvm_lib "${_llvm_lib}" DIRECTORY)
  set(_llvm_lib "${_llvm_lib}/../lib")
  set(_nv -fopenmp-targets=nvptx64-nvidia-cuda --offload-arch=${DRYDEM_NVPTX_ARCH}
          --cuda-path=${DRYDEM_CUDA_PATH} --libomptarget-nvptx-bc-path=${_llvm_lib})
  list(APPEND DRYDEM_OMP_FLAGS ${_nv})
  list(APPEND DRYDEM_OMP_LINK ${_nv})
endif()

if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  # libomp/libomptarget of the same LLVM as the compiler, found at run time without LD_LIBRARY_PATH.
  get_filename_component(_cxx_real "${CMAKE_CXX_COMPILER}" REALPATH)
  get_filename_component(_cxx_dir "${_cxx_real}" DIRECTORY)
  get_filename_component(DRYDEM_LLVM_LIBDIR "${_cxx_dir}/../lib" ABSOLUTE)
  set(CMAKE_BUILD_RPATH "${DRYDEM_LLVM_LIBDIR}")
  set(CMAKE_INSTALL_RPATH "${DRYDEM_LLVM_LIBDIR}")
endif()

string(TOUPPER "${DRYDEM_OFFLOAD}" _off)
set(DRYDEM_DEFS DRYDEM_REAL_IS_$<IF:$<STREQUAL:${DRYDEM_PRECISION},float>,FLOAT,DOUBLE>=1
                DRYDEM_BACKEND_NAME="${DRYDEM_OFFLOAD}"
                DRYDEM_VERSION="${PROJECT_VERSION}")
if(NOT DRYDEM_OFFLOAD STREQUAL "OFF")
  list(APPEND DRYDEM_DEFS DRYDEM_OFFLOAD=1)
endif()
# Every host access to a device array's stale host copy throws (device_array.hpp): on in debug
# builds and on the X86 emulated device, whose tests are the host-equals-device check in CI.
if(CMAKE_BUILD_TYPE STREQUAL "Debug" OR DRYDEM_OFFLOAD STREQUAL "X86")
  set(_check_default ON)
else()
  set(_check_default OFF)
endif()
option(DRYDEM_CHECK_HOST_COPIES "Throw on a host access to a device array's stale host copy" ${_check_default})
if(DRYDEM_CHECK_HOST_COPIES)
  list(APPEND DRYDEM_DEFS DRYDEM_CHECK_HOST_COPIES=1)
endif()

# Shared vocabulary of host and kernels: includes, definitions, the OpenMP link flags.
add_library(drydem_core INTERFACE)
target_include_directories(drydem_core INTERFACE include kernels)
target_compile_definitions(drydem_core INTERFACE ${DRYDEM_DEFS})
target_compile_options(drydem_core INTERFACE -fopenmp)
target_link_options(drydem_core INTERFACE ${DRYDEM_OMP_LINK})

# Kernels: device code, one pipeline stage a file, compiled with the offload flags. An
# OBJECT library: clang-19's linker wrapper does not register device images that arrive
# inside a static archive, so the objects go straight into each executable (see below).
add_library(drydem_kernels OBJECT
  kernels/device_memory.cpp
  kernels/integrate.cpp
  kernels/cell_sort.cpp
  kernels/neighbor_build.cpp
  kernels/pair_forces.cpp
  kernels/reorder.cpp
  kernels/rigid_body.cpp)
target_link_libraries(drydem_kernels PUBLIC drydem_core)
# -fno-math-errno: sqrt and friends become single instructions that can be shared.
target_compile_options(drydem_kernels PRIVATE ${DRYDEM_OMP_FLAGS} -fno-math-errno -Wall -Wextra)
if(DRYDEM_HOST_ARCH AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  # Host code only: the offload device pass gets its own target.
  target_compile_options(drydem_kernels PRIVATE -Xarch_host -march=${DRYDEM_HOST_ARCH})
endif()

# Host driver: CLI, config, scenes, output, time step.
add_library(drydem_host STATIC
  host/config.cpp
  host/scene_file.cpp
  host/shapes.cpp
  host/diagnostics.cpp
  host/start_config.cpp
  host/densify.cpp
  host/cell_list.cpp
  host/checkpoint.cpp
  host/folder_lock.cpp
  host/engine.cpp
  host/output.cpp
  host/run.cpp
  host/info.cpp
  host/build_scene.cpp
  host/lammps.cpp
  host/sweep.cpp)
set_source_files_properties(host/run.cpp PROPERTIES COMPILE_OPTIONS "-Wno-unused-label")
target_include_directories(drydem_host PUBLIC host ${HDF5_INCLUDE_DIRS})
target_link_libraries(drydem_host PUBLIC drydem_core Eigen3::Eigen CLI11::CLI11
                      nlohmann_json::nlohmann_json spdlog::spdlog ${HDF5_C_LIBRARIES} ${XXHASH_LIBRARY})
# Every executable that links drydem_host gets the kernel objects linked in directly.
target_sources(drydem_host INTERFACE $<TARGET_OBJECTS:drydem_kernels>)
add_dependencies(drydem_host drydem_kernels)

# The commit of the source, for run.h5's root attributes: generated/drydem_commit.hpp is
# rewritten at every build where the commit changed (a configure-time stamp went stale when a
# build folder was rebuilt after a commit without configuring); only output.cpp includes it.
set(DRYDEM_COMMIT_HEADER "${CMAKE_BINARY_DIR}/generated/drydem_commit.hpp")
add_custom_target(drydem_commit ALL
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${DRYDEM_COMMIT_HEADER}
          -P ${PROJECT_SOURCE_DIR}/cmake/commit.cmake
  BYPRODUCTS ${DRYDEM_COMMIT_HEADER}
  COMMENT "the source's commit")
add_dependencies(drydem_host drydem_commit)
set_source_files_properties(host/output.cpp PROPERTIES INCLUDE_DIRECTORIES "${CMAKE_BINARY_DIR}/generated")

add_executable(drydem host/main.cpp)
target_link_libraries(drydem PRIVATE drydem_host)
# The host binary ends up at build/drydem whatever the build folder's layout.
set_target_properties(drydem PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")

if(DRYDEM_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DRYDEM_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
