# combmap::testkit — StageRunner and the conformance check, for plugin authors' tests.
add_library(combmap_testkit SHARED src/stage_runner.cpp src/conformance.cpp)
add_library(combmap::testkit ALIAS combmap_testkit)
target_include_directories(combmap_testkit PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(combmap_testkit PUBLIC combmap::framework doctest::doctest)
target_compile_definitions(combmap_testkit PRIVATE COMBMAP_TEST_PLUGIN_DIR="${COMBMAP_TEST_PLUGIN_OUTPUT_DIR}")
