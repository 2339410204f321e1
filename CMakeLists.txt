cmake_minimum_required(VERSION 3.22)
project(tag_mappo VERSION 0.1.0 LANGUAGES CXX)

# TAG-MAPPO: resilient topology-aware coordination of a UAV swarm, as a
# distributed actor-learner service over Fast DDS.  See README.md.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TAG_BUILD_TESTS "Build the GoogleTest suites" ON)
option(TAG_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(TAG_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
# The simulator's Python module alone (what `pip install .` builds): the
# pure simulator library and tagenv, without DDS, protobuf, LibTorch, the
# services, the tests or the benchmarks.
option(TAG_PYTHON_ONLY "Build only the tagenv Python module" OFF)
if(TAG_PYTHON_ONLY)
  set(TAG_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(TAG_BUILD_BENCHMARKS OFF CACHE BOOL "" FORCE)
endif()

# ccache and a fast linker: LibTorch translation units are slow on 2 cores.
find_program(TAG_CCACHE ccache)
if(TAG_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${TAG_CCACHE})
endif()
include(CheckLinkerFlag)
check_linker_flag(CXX "-fuse-ld=lld" TAG_HAS_LLD)
if(TAG_HAS_LLD)
  add_link_options(-fuse-ld=lld)
endif()
if(TAG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(TagHelpers)

# Every dependency of the design, found from day one (Debian 12 packages; see
# deploy/setup.sh for the package names).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
if(NOT TAG_PYTHON_ONLY)
  find_package(CLI11 REQUIRED)
  find_package(fastcdr REQUIRED)
  find_package(fastrtps 2.9 REQUIRED)
  find_package(Protobuf REQUIRED)
  find_package(Torch REQUIRED)
endif()

if(TAG_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  enable_testing()
endif()
if(TAG_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

if(NOT TAG_PYTHON_ONLY)
  add_subdirectory(idl)
endif()
add_subdirectory(common)
add_subdirectory(services/envsim)
if(NOT TAG_PYTHON_ONLY)
  add_subdirectory(services/learner)
  add_subdirectory(services/actor)
  add_subdirectory(services/monitor)
endif()
if(TAG_BUILD_TESTS)
  add_subdirectory(tests)
endif()
