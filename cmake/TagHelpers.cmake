# tag_cc_library / tag_cc_test: one target per component, explicit sources, an
# ALIAS tag::<name>, and the project's warning flags.  (Modelled on Abseil's
# absl_cc_library.)
include_guard(GLOBAL)

set(TAG_WARNING_FLAGS -Wall -Wextra -Wpedantic -Wno-unused-parameter)

# tag_cc_library(NAME n SRCS a.cc ... DEPS tag::x ... [PRIVATE_DEPS ...] [COPTS ...])
# A library without SRCS becomes an INTERFACE (header-only) target.
function(tag_cc_library)
  cmake_parse_arguments(TAG "" "NAME" "HDRS;SRCS;DEPS;PRIVATE_DEPS;COPTS" ${ARGN})
  if(TAG_SRCS)
    add_library(tag_${TAG_NAME} STATIC ${TAG_SRCS} ${TAG_HDRS})
    target_include_directories(tag_${TAG_NAME} PUBLIC ${PROJECT_SOURCE_DIR})
    target_link_libraries(tag_${TAG_NAME} PUBLIC ${TAG_DEPS} PRIVATE ${TAG_PRIVATE_DEPS})
    target_compile_options(tag_${TAG_NAME} PRIVATE ${TAG_WARNING_FLAGS} ${TAG_COPTS})
  else()
    add_library(tag_${TAG_NAME} INTERFACE)
    target_include_directories(tag_${TAG_NAME} INTERFACE ${PROJECT_SOURCE_DIR})
    target_link_libraries(tag_${TAG_NAME} INTERFACE ${TAG_DEPS})
  endif()
  add_library(tag::${TAG_NAME} ALIAS tag_${TAG_NAME})
endfunction()

# tag_cc_binary(NAME n SRCS main.cc DEPS ...): an executable that only links libraries.
function(tag_cc_binary)
  cmake_parse_arguments(TAG "" "NAME;OUTPUT_NAME" "SRCS;DEPS" ${ARGN})
  add_executable(${TAG_NAME} ${TAG_SRCS})
  target_link_libraries(${TAG_NAME} PRIVATE ${TAG_DEPS})
  target_compile_options(${TAG_NAME} PRIVATE ${TAG_WARNING_FLAGS})
  if(TAG_OUTPUT_NAME)
    set_target_properties(${TAG_NAME} PROPERTIES OUTPUT_NAME ${TAG_OUTPUT_NAME})
  endif()
endfunction()

# tag_cc_test(NAME n SRCS x_test.cc DEPS ... LABELS unit|integration|system [TIMEOUT s]
#             [SERIAL])   SERIAL: never alongside other tests (multi-process tests)
function(tag_cc_test)
  if(NOT TAG_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(TAG "SERIAL" "NAME;TIMEOUT" "SRCS;DEPS;LABELS" ${ARGN})
  set(TAG_RUN_SERIAL FALSE)
  if(TAG_SERIAL)
    set(TAG_RUN_SERIAL TRUE)
  endif()
  if(NOT TAG_TIMEOUT)
    set(TAG_TIMEOUT 120)
  endif()
  add_executable(${TAG_NAME} ${TAG_SRCS})
  target_link_libraries(${TAG_NAME} PRIVATE ${TAG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_options(${TAG_NAME} PRIVATE ${TAG_WARNING_FLAGS})
  target_compile_definitions(${TAG_NAME} PRIVATE
    TAG_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TAG_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${TAG_NAME}
    DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "${TAG_LABELS}" TIMEOUT ${TAG_TIMEOUT} RUN_SERIAL ${TAG_RUN_SERIAL})
endfunction()

# tag_cc_benchmark(NAME n SRCS x_benchmark.cc DEPS ...)
function(tag_cc_benchmark)
  if(NOT TAG_BUILD_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(TAG "" "NAME" "SRCS;DEPS" ${ARGN})
  add_executable(${TAG_NAME} ${TAG_SRCS})
  target_link_libraries(${TAG_NAME} PRIVATE ${TAG_DEPS} benchmark::benchmark)
endfunction()
