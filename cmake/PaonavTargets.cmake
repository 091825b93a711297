# Warning and sanitizer flags are applied per target, never globally.
add_library(paonav_build_flags INTERFACE)
target_compile_options(paonav_build_flags INTERFACE
  -Wall -Wextra -Wpedantic $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local> -Wnon-virtual-dtor -Wcast-align
  -Woverloaded-virtual -Wnull-dereference -Wimplicit-fallthrough
  $<$<BOOL:${PAONAV_WERROR}>:-Werror>)
if(PAONAV_SANITIZE)
  target_compile_options(paonav_build_flags INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(paonav_build_flags INTERFACE -fsanitize=address,undefined)
endif()
if(PAONAV_FUZZ)
  # Coverage for libFuzzer in every project library; the fuzzers themselves
  # link -fsanitize=fuzzer (fuzz/CMakeLists.txt). UB aborts, so libFuzzer
  # keeps the input that caused it.
  target_compile_options(paonav_build_flags INTERFACE
    -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
    -fsanitize-coverage-ignorelist=${PROJECT_SOURCE_DIR}/fuzz/coverage_ignore.txt)
  target_link_options(paonav_build_flags INTERFACE -fsanitize=address,undefined)
endif()
target_compile_definitions(paonav_build_flags INTERFACE
  PAONAV_VERSION="${PROJECT_VERSION}")

# paonav_add_test(NAME name SOURCES ... LIBS ... LABEL unit|integration|hil [TIMEOUT s])
# One GoogleTest executable registered test by test, so CTest labels and
# timeouts apply per case and `ctest -L hil` runs the loopback suite alone.
function(paonav_add_test)
  cmake_parse_arguments(T "" "NAME;LABEL;TIMEOUT" "SOURCES;LIBS" ${ARGN})
  if(NOT T_LABEL)
    set(T_LABEL unit)
  endif()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 120)
  endif()
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main
                        GTest::gmock paonav_build_flags)
  target_compile_definitions(${T_NAME} PRIVATE
    PAONAV_BINARY_DIR="${PROJECT_BINARY_DIR}"
    PAONAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set(env "")
  if(PAONAV_SANITIZE)
    set(env ENVIRONMENT "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/tests/lsan.supp")
  endif()
  gtest_discover_tests(${T_NAME}
    PROPERTIES LABELS ${T_LABEL} TIMEOUT ${T_TIMEOUT} ${env}
    DISCOVERY_TIMEOUT 60)
endfunction()
