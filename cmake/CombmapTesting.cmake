# How combmap's tests are registered with ctest (docs/testing.md).
#
# combmap_discover_tests(<target> PREFIX <name> [LABELS ...] [WORKING_DIRECTORY dir]
#                        [ENVIRONMENT VAR=value ...] [TIMEOUT s])
#
# Registers every doctest case of the test executable <target> as its own ctest test,
# "<name>: <case>", so a failure names its case, `ctest -R` picks cases, and ctest -j spreads
# them. The cases are listed after each build (a post-build step runs `<target>
# --list-test-cases`), so adding a case needs no re-configure. Labels: the LABELS given (e.g.
# plugin) plus, per case, from its doctest test suite: `* doctest::test_suite("slow")` labels it
# slow, `* doctest::test_suite("ros")` labels it ros; every other case is labelled unit, so
# `ctest -L unit` runs the quick ones. A case that cannot run here says so with COMBMAP_SKIP
# (combmap/testing/skip.hpp) and ctest reports it as skipped, not passed.
set(COMBMAP_DISCOVER_SCRIPT ${CMAKE_CURRENT_LIST_DIR}/CombmapDoctestCases.cmake)
# What COMBMAP_SKIP prints; ctest counts a test whose output has it as skipped.
set(COMBMAP_SKIP_MARKER "COMBMAP_SKIPPED: ")

function(combmap_discover_tests target)
  cmake_parse_arguments(D "" "PREFIX;WORKING_DIRECTORY;TIMEOUT" "LABELS;ENVIRONMENT" ${ARGN})
  if(NOT D_PREFIX)
    message(FATAL_ERROR "combmap_discover_tests(${target}): PREFIX is required")
  endif()
  if(NOT D_WORKING_DIRECTORY)
    set(D_WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  endif()
  if(NOT D_TIMEOUT)
    set(D_TIMEOUT 600)
  endif()
  set(base ${CMAKE_CURRENT_BINARY_DIR}/${target})
  # What the post-build step needs, written at configure time (generator expressions resolved).
  file(GENERATE OUTPUT ${base}_settings.cmake CONTENT
"set(TEST_EXECUTABLE [==[$<TARGET_FILE:${target}>]==])
set(TEST_PREFIX [==[${D_PREFIX}]==])
set(TEST_LABELS [==[${D_LABELS}]==])
set(TEST_WORKING_DIRECTORY [==[${D_WORKING_DIRECTORY}]==])
set(TEST_ENVIRONMENT [==[${D_ENVIRONMENT}]==])
set(TEST_TIMEOUT [==[${D_TIMEOUT}]==])
set(TEST_SKIP_MARKER [==[${COMBMAP_SKIP_MARKER}]==])
set(CTEST_FILE [==[${base}_cases.cmake]==])
")
  add_custom_command(TARGET ${target} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -D SETTINGS=${base}_settings.cmake -P ${COMBMAP_DISCOVER_SCRIPT}
    BYPRODUCTS ${base}_cases.cmake
    COMMENT "Listing the test cases of ${target}"
    VERBATIM)
  # ctest reads the cases when they exist; before the first build one test says what is missing.
  file(WRITE ${base}_include.cmake
"if(EXISTS [==[${base}_cases.cmake]==])
  include([==[${base}_cases.cmake]==])
else()
  add_test([==[${D_PREFIX}: NOT BUILT]==] ${target}_NOT_BUILT)
endif()
")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${base}_include.cmake)
endfunction()

# combmap_add_script_test(<name> COMMAND ... LABELS ... [TIMEOUT s]) — a test that is a script
# (training smoke tests): exit 77 means skipped (a tool is missing), reported as such.
function(combmap_add_script_test name)
  cmake_parse_arguments(S "" "TIMEOUT" "COMMAND;LABELS" ${ARGN})
  if(NOT S_TIMEOUT)
    set(S_TIMEOUT 600)
  endif()
  add_test(NAME ${name} COMMAND ${S_COMMAND})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT ${S_TIMEOUT} LABELS "${S_LABELS}")
endfunction()

# combmap_add_library_tests(<library> PREFIX <name> [LINK target ...] [WORKING_DIRECTORY dir])
#
# The doctest suite of a top-level library: every tests/*_test.cpp beside its CMakeLists.txt in
# one executable combmap_test_<name>, linked to <library> (and LINK), registered as "<name>: <case>".
function(combmap_add_library_tests library)
  cmake_parse_arguments(T "" "PREFIX;WORKING_DIRECTORY" "LINK" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*_test.cpp)
  set(target combmap_test_${T_PREFIX})
  add_executable(${target} ${sources} ${CMAKE_SOURCE_DIR}/tests/framework/main_test.cpp)
  target_link_libraries(${target} PRIVATE ${library} doctest::doctest ${T_LINK})
  # An empty WORKING_DIRECTORY is combmap_discover_tests' default (the build folder).
  combmap_discover_tests(${target} PREFIX ${T_PREFIX} WORKING_DIRECTORY "${T_WORKING_DIRECTORY}")
endfunction()
